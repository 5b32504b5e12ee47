"""Sampled closed-loop simulation, what pushes the plant, and what the controller sees of it."""

from .changes import PlantChange, plant_in_force
from .disturbance import DisturbanceModel
from .measurement import MeasurementModel
from .simulate import SimulationResult, simulate

__all__ = [
    "DisturbanceModel",
    "MeasurementModel",
    "PlantChange",
    "SimulationResult",
    "plant_in_force",
    "simulate",
]
