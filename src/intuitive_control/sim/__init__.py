"""Sampled closed-loop simulation, and what the controller sees of the plant."""

from .changes import PlantChange, plant_in_force
from .measurement import MeasurementModel
from .simulate import SimulationResult, simulate

__all__ = ["MeasurementModel", "PlantChange", "SimulationResult", "plant_in_force", "simulate"]
