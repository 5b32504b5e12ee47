"""Exploration signals added to the input while learning (seed Eq. 4.42)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..checks import ConfigError

__all__ = ["SumOfSines"]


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
