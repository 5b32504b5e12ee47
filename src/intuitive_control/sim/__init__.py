"""Sampled closed-loop simulation, and what the controller sees of the plant."""

from .measurement import MeasurementModel
from .simulate import SimulationResult, simulate

__all__ = ["MeasurementModel", "SimulationResult", "simulate"]
