"""The Quanser 2-DOF helicopter of seed Ch. 8, one module per concept.

* :mod:`.model`: the physical constants and the rigid body of Eq. 8.2;
* :mod:`.feedforward`: the feedforward of Eq. 8.3, which leaves the pitch model of Eq. 8.4;
* :mod:`.sensors`: what the rig measures (encoders, the rate filter of Eq. 8.1) and the noise
  on its motor voltages;
* :mod:`.rig`: the rig's settings and the simulated plant with its limits, stops and held
  voltages;
* :mod:`.loop`: the real-time loop that runs each sample: measure, compute the feedforward from
  the measurement, hand the held voltages to the plant.
"""

from .feedforward import feedforward_voltages
from .loop import RealTimeLoop
from .model import (
    GRAVITY,
    Helicopter2DOF,
    HelicopterConstants,
    published_constants,
    quanser_constants,
)
from .rig import FeedforwardPitchRig, RigSettings
from .sensors import Encoders, RateFilter, RigSensors, SensorReading, VoltageNoise

__all__ = [
    "GRAVITY",
    "Encoders",
    "FeedforwardPitchRig",
    "Helicopter2DOF",
    "HelicopterConstants",
    "RateFilter",
    "RealTimeLoop",
    "RigSensors",
    "RigSettings",
    "SensorReading",
    "VoltageNoise",
    "feedforward_voltages",
    "published_constants",
    "quanser_constants",
]
