"""Exploration signals added to the input while learning (seed Eq. 4.42)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..checks import ConfigError

__all__ = ["SampledSines", "SumOfSines"]


@dataclass(frozen=True)
class SumOfSines:
    """``d_j(t) = amplitude * sum_i sin(omega_ij t + phase_ij)`` for each input channel ``j``.

    Each channel has its own frequencies, drawn uniformly in ``[-max_frequency, max_frequency]``
    hertz (seed Eq. 4.42: 200 sines of amplitude 0.1 in [-25, 25] Hz, so an RMS near 1).

    Parameters
    ----------
    n_channels : int
        Number of inputs ``m``.
    amplitude : float
        Amplitude of each sine; 0 switches exploration off.
    n_sines : int
        Number of sines per channel.
    max_frequency : float
        Largest frequency in hertz.
    seed : int
        Seed of the ``numpy.random.SeedSequence`` that draws the frequencies.
    random_phase : bool
        Draw a phase per sine as well (the seed uses none, so the signal starts at zero).
    """

    n_channels: int
    amplitude: float = 0.1
    n_sines: int = 200
    max_frequency: float = 25.0
    seed: int = 0
    random_phase: bool = False
    omega: np.ndarray = field(init=False, repr=False)
    phase: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        if self.n_channels < 1:
            raise ConfigError("the exploration signal needs at least one channel")
        if not np.isfinite(self.amplitude) or self.amplitude < 0:
            raise ConfigError("excitation amplitude must be a finite number >= 0")
        if self.n_sines < 1:
            raise ConfigError("excitation needs at least one sine per channel")
        if not np.isfinite(self.max_frequency) or self.max_frequency <= 0:
            raise ConfigError("excitation max_frequency must be > 0 Hz")
        rng = np.random.default_rng(np.random.SeedSequence(self.seed))
        f = rng.uniform(-self.max_frequency, self.max_frequency, (self.n_channels, self.n_sines))
        ph = rng.uniform(0.0, 2 * np.pi, f.shape) if self.random_phase else np.zeros_like(f)
        object.__setattr__(self, "omega", 2 * np.pi * f)
        object.__setattr__(self, "phase", ph)

    def __call__(self, t: float) -> np.ndarray:
        """Signal value at time ``t`` (shape ``(n_channels,)``)."""
        if self.amplitude == 0:
            return np.zeros(self.n_channels)
        angle = self.omega * t
        if self.random_phase:  # the phases are zero otherwise
            angle += self.phase
        return self.amplitude * np.sin(angle, out=angle).sum(axis=1)

    def at(self, ts: np.ndarray) -> np.ndarray:
        """Signal values at an array of times, shape ``(len(ts), n_channels)``.

        Parameters
        ----------
        ts : ndarray
            Times in seconds.
        """
        angle = self.omega * np.asarray(ts, float)[:, None, None]
        if self.random_phase:
            angle += self.phase
        return self.amplitude * np.sin(angle, out=angle).sum(axis=-1)

    @property
    def rms(self) -> float:
        """Root mean square of one channel over a long time (``amplitude * sqrt(n_sines/2)``)."""
        return float(self.amplitude * np.sqrt(self.n_sines / 2))


class SampledSines:
    """A :class:`SumOfSines` evaluated at the samples of a fixed-rate loop, cheaply.

    Two hundred sines per channel cost 400 evaluations of ``sin`` (10 us) at every input
    block, and turning their phasors by a sample period still costs two NumPy calls. Here the
    signal is a table of its values at the next :data:`CHUNK` nominal sample times, read by
    index: with the phasors ``z_i = exp(i (omega_i t_0 + phase_i))`` at the table's first time
    ``t_0``, the value ``j`` periods ``h`` later is ``Im sum_i z_i exp(i omega_i j h)``, so a
    table is one product of the phasors' real and imaginary parts with a basis made once,
    ``[Im exp(i omega_i j h), Re exp(i omega_i j h)]`` over the sines ``i`` and the periods
    ``j``; the next table starts from the phasors turned by ``exp(i omega_i CHUNK h)``. The
    phasors are evaluated afresh (sines and cosines of the angles) at the first call, every
    :data:`RESYNC` periods, and at a time before the table's first or beyond that, so that
    rounding never accumulates beyond about 1e-15 of the signal. In between the signal is
    that of the nominal sample times: a time is read at the nearest one (a real-time loop's
    microseconds of jitter do not enter it; the windows record the input applied, whatever it
    is).

    Parameters
    ----------
    sines : SumOfSines
        The signal.
    sample_rate : float
        Samples per second of the loop.
    """

    #: Sample periods between two evaluations afresh.
    RESYNC = 1024
    #: Sample periods of one table.
    CHUNK = 256

    def __init__(self, sines: SumOfSines, sample_rate: float):
        self.sines = sines
        self.rms = sines.rms
        self._rate, self._h = float(sample_rate), 1.0 / float(sample_rate)
        m, k = sines.omega.shape
        self._t0 = None  # the time of the last evaluation afresh
        self._first = 0  # periods from it to the table's first time
        self._values = np.zeros((self.CHUNK, m))  # the table, one row per period
        if sines.amplitude == 0:
            return
        # exp(i omega j h) for j = 16 q + p: the products of two exponentials of 16 each (a
        # full table of exponentials took 1-10 ms, on the sample that starts the watch)
        angle = sines.omega[:, :, None] * self._h
        low = np.exp(1j * angle * np.arange(16))
        high = np.exp(1j * angle * np.arange(0, self.CHUNK, 16))
        w = (high[:, :, :, None] * low[:, :, None, :]).reshape(m, k, self.CHUNK)
        basis = np.empty((m, k, 2, self.CHUNK))
        basis[:, :, 0], basis[:, :, 1] = w.imag, w.real
        self._basis = (sines.amplitude * basis).reshape(m, 2 * k, self.CHUNK)
        self._turn = np.exp(1j * sines.omega * (self.CHUNK * self._h))
        self._z = np.zeros((m, 1, k), complex)  # the phasors at the table's first time
        self._parts = self._z.view(np.float64)  # (m, 1, 2 k): real and imaginary parts

    def __call__(self, t: float) -> np.ndarray:
        """Signal value at the sample time ``t`` (shape ``(n_channels,)``, read only)."""
        if self.sines.amplitude == 0:
            return np.zeros(self.sines.n_channels)
        if self._t0 is not None:
            j = round((t - self._t0) * self._rate) - self._first
            if 0 <= j < self.CHUNK:
                return self._values[j]
            if j >= self.CHUNK and self._first + j < self.RESYNC:
                while j >= self.CHUNK:
                    j -= self.CHUNK
                    self._first += self.CHUNK
                    self._z[:, 0] *= self._turn
                self._tabulate()
                return self._values[j]
        angle = self.sines.omega * t
        if self.sines.random_phase:
            angle += self.sines.phase
        self._z[:, 0].real, self._z[:, 0].imag = np.cos(angle), np.sin(angle)
        self._t0, self._first = float(t), 0
        self._tabulate()
        return self._values[0]

    def _tabulate(self) -> None:
        """The table of the :data:`CHUNK` periods from the phasors' time on (a new array, so
        that a row handed out keeps its values)."""
        self._values = np.matmul(self._parts, self._basis)[:, 0].T.copy()
        self._values.flags.writeable = False
