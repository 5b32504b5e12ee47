"""Evaluation: every use of the truth (optimal solutions, errors, stability checks)."""

from .truth import (
    inertia_estimate,
    relative_error,
    scenario_true_P,
    stabilizes,
    true_gain,
    true_P,
)

__all__ = [
    "inertia_estimate",
    "relative_error",
    "scenario_true_P",
    "stabilizes",
    "true_gain",
    "true_P",
]
