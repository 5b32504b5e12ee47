"""The method: reference model, stabilize, excitation, data windows, optimize, identify,
the design of the final LQR, the settings, and the controller that sequences them.

Nothing here does I/O or knows a plant's true matrices.
"""

from .controller import HybridController, PhaseRecord, Stage, StageEvent
from .reference import ReferenceModel
from .settings import (
    ControllerSettings,
    ExcitationSettings,
    OptimizeSettings,
    StabilizeSettings,
    WeightPair,
)

__all__ = [
    "ControllerSettings",
    "ExcitationSettings",
    "HybridController",
    "OptimizeSettings",
    "PhaseRecord",
    "ReferenceModel",
    "StabilizeSettings",
    "Stage",
    "StageEvent",
    "WeightPair",
]
