"""The Quanser 2-DOF helicopter of seed Ch. 8: model, rig effects and sensors."""

from .rig import (
    GRAVITY,
    FeedforwardPitchRig,
    Helicopter2DOF,
    HelicopterConstants,
    RigMeasurement,
    RigSettings,
    published_constants,
    quanser_constants,
)

__all__ = [
    "GRAVITY",
    "FeedforwardPitchRig",
    "Helicopter2DOF",
    "HelicopterConstants",
    "RigMeasurement",
    "RigSettings",
    "published_constants",
    "quanser_constants",
]
