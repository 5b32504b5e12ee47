"""Settings of the hybrid controller: weight pairs and every tuning value, immutable.

``ControllerSettings`` groups the settings of each stage (:class:`StabilizeSettings`,
:class:`OptimizeSettings`, :class:`ExcitationSettings`) with those of the state machine.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..checks import ConfigError, as_matrix, check_positive_definite, check_positive_semidefinite
from .optimize import OptimizeSettings
from .stabilize import StabilizeSettings

__all__ = [
    "ControllerSettings",
    "ExcitationSettings",
    "OptimizeSettings",
    "StabilizeSettings",
    "WeightPair",
]


@dataclass(frozen=True)
class WeightPair:
    """LQR weights of one optimize phase.

    Parameters
    ----------
    Q : array_like, shape (n, n)
        State weight, symmetric positive semidefinite.
    R : array_like, shape (m, m)
        Input weight, symmetric positive definite.
    """

    Q: np.ndarray
    R: np.ndarray

    def __post_init__(self):
        Q = check_positive_semidefinite(as_matrix(self.Q, "Q"), "Q")
        R = check_positive_definite(as_matrix(self.R, "R"), "R")
        object.__setattr__(self, "Q", Q)
        object.__setattr__(self, "R", R)


@dataclass(frozen=True)
class ExcitationSettings:
    """Exploration signal of the optimize stage (see :class:`SumOfSines`).

    Parameters
    ----------
    amplitude : float
        Amplitude of each sine (seed: 0.1).
    n_sines : int
        Sines per input channel (seed: 200).
    max_frequency : float
        Frequencies are drawn in ``[-max_frequency, max_frequency]`` hertz (seed: 25).
    seed : int
        Seed of the ``numpy.random.SeedSequence`` that draws the frequencies.
    """

    amplitude: float = 0.1
    n_sines: int = 200
    max_frequency: float = 25.0
    seed: int = 0


@dataclass(frozen=True)
class ControllerSettings:
    """Everything that tunes the hybrid controller.

    Parameters
    ----------
    sample_rate : float
        Samples per second at which :meth:`HybridController.step` is called (for the
        simulation; the controller itself uses the times it is given).
    stabilize : StabilizeSettings
        MRAC gains and exit test.
    optimize : OptimizeSettings
        Data collection and iteration.
    excitation : ExcitationSettings
        Exploration signal.
    max_extra_phases : int
        Weight pairs the controller may add itself when identification lacks rank.
    max_restarts : int
        Returns to stabilization allowed before the controller gives up (FAILED).
    """

    sample_rate: float = 1000.0
    stabilize: StabilizeSettings = field(default_factory=StabilizeSettings)
    optimize: OptimizeSettings = field(default_factory=OptimizeSettings)
    excitation: ExcitationSettings = field(default_factory=ExcitationSettings)
    max_extra_phases: int = 2
    max_restarts: int = 3

    def __post_init__(self):
        if not self.sample_rate > 0:
            raise ConfigError("sample_rate must be > 0")
        if self.max_extra_phases < 0 or self.max_restarts < 0:
            raise ConfigError("max_extra_phases and max_restarts must be >= 0")
