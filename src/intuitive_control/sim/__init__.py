"""Sampled closed-loop simulation."""

from .simulate import SimulationResult, simulate

__all__ = ["SimulationResult", "simulate"]
