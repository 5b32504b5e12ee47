"""What the controller sees of a simulated plant: white noise and quantization of the state.

A :class:`MeasurementModel` is a factory: each call returns a fresh ``measure(t, x) -> y`` with
its own random stream, drawn from ``numpy.random.SeedSequence(seed)``, so that every run of a
scenario sees the same noise and runs in parallel do not share a generator. The truth (the
simulated state, the errors against it) never passes through it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..checks import ConfigError

__all__ = ["MeasurementModel"]


@dataclass(frozen=True)
class MeasurementModel:
    """``y = q(x + v)``: white Gaussian noise ``v``, then rounding to a quantization step.

    Parameters
    ----------
    noise : ndarray, shape (n,)
        Standard deviation of ``v`` per state (absolute units of the state).
    quantization : ndarray, shape (n,)
        Quantization step per state; 0 leaves that state unquantized.
    seed : int
        Seed of the ``SeedSequence`` of the noise.
    base : callable, optional
        Factory of a measurement applied first (a rig's own sensors); the noise and
        quantization act on its output.
    """

    noise: np.ndarray
    quantization: np.ndarray
    seed: int = 0
    base: Callable | None = field(default=None, compare=False)

    def __post_init__(self):
        for name in ("noise", "quantization"):
            v = np.asarray(getattr(self, name), dtype=float)
            if v.ndim != 1 or not np.all(np.isfinite(v)) or np.any(v < 0):
                raise ConfigError(f"measurement {name} must be finite and >= 0 per state")
            object.__setattr__(self, name, v)
        if self.noise.shape != self.quantization.shape:
            raise ConfigError("measurement noise and quantization need one entry per state")

    def __call__(self) -> Callable[[float, np.ndarray], np.ndarray]:
        """A fresh ``measure(t, x) -> y`` with its own noise stream."""
        rng = np.random.default_rng(np.random.SeedSequence(self.seed))
        inner = None if self.base is None else self.base()
        sigma, q = self.noise, self.quantization
        noisy, quantized = bool(np.any(sigma > 0)), bool(np.any(q > 0))
        step = np.where(q > 0, q, 1.0)

        def measure(t: float, x: np.ndarray) -> np.ndarray:
            y = np.asarray(x if inner is None else inner(t, x), dtype=float)
            if noisy:
                y = y + sigma * rng.standard_normal(y.shape)
            if quantized:
                y = np.where(q > 0, step * np.round(y / step), y)
            return y

        return measure
