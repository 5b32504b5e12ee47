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

    @property
    def rms(self) -> float:
        """Root mean square of one channel over a long time (``amplitude * sqrt(n_sines/2)``)."""
        return float(self.amplitude * np.sqrt(self.n_sines / 2))


class SampledSines:
    """A :class:`SumOfSines` evaluated at the samples of a fixed-rate loop, cheaply.

    Two hundred sines per channel cost 400 evaluations of ``sin`` (10 us) at every input
    block. Here each sine is a phasor ``exp(i (omega t + phase))`` turned on by
    ``exp(i omega j h)`` when the time advanced ``j`` = 1 to 4 sample periods ``h`` (a
    complex product and one dot product, 2-3 us), and evaluated afresh at any other step, at
    the first call and every :data:`RESYNC` periods, so that rounding never accumulates
    beyond about 1e-13 of the signal. Between those the signal is that of the nominal sample
    times (a real-time loop's microseconds of jitter do not enter it; the windows record the
    input applied, whatever it is).

    Parameters
    ----------
    sines : SumOfSines
        The signal.
    sample_rate : float
        Samples per second of the loop.
    """

    #: Sample periods between two evaluations afresh.
    RESYNC = 1024

    def __init__(self, sines: SumOfSines, sample_rate: float):
        self.sines = sines
        self.rms = sines.rms
        self._rate, self._h = float(sample_rate), 1.0 / float(sample_rate)
        turn = np.exp(1j * sines.omega * self._h)
        self._turns = [turn]
        for _ in range(3):
            self._turns.append(self._turns[-1] * turn)
        self._t = None  # the sample time of the phasors
        self._value = None
        shape = sines.omega.shape
        self._z = np.zeros(shape, complex)
        self._parts = self._z.view(np.float64)  # real and imaginary parts side by side
        self._imag = np.tile([0.0, sines.amplitude], shape[1])  # picks and scales sin
        self._steps = 0

    def __call__(self, t: float) -> np.ndarray:
        """Signal value at the sample time ``t`` (shape ``(n_channels,)``)."""
        if self.sines.amplitude == 0:
            return np.zeros(self.sines.n_channels)
        if self._t is not None:
            j = round((t - self._t) * self._rate)
            if j == 0:
                return self._value.copy()
            if 0 < j <= 4 and self._steps + j < self.RESYNC:
                self._steps += j
                self._t += j * self._h
                np.multiply(self._z, self._turns[j - 1], out=self._z)
                self._value = self._parts.dot(self._imag)  # a fresh array
                return self._value
        angle = self.sines.omega * t
        if self.sines.random_phase:
            angle += self.sines.phase
        self._z.real, self._z.imag = np.cos(angle), np.sin(angle)
        self._t, self._steps = float(t), 0
        self._value = self.sines(t)  # a fresh array
        return self._value
