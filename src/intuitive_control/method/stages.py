"""Stages of the hybrid controller, the events of its log, and what a phase learned."""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from .optimize import IterationResult
from .settings import WeightPair

__all__ = ["FINAL_STAGES", "PhaseRecord", "Stage", "StageEvent"]


class Stage(enum.StrEnum):
    """Stages of the hybrid controller."""

    STABILIZE = "stabilize"
    OPTIMIZE = "optimize"
    VALIDATE = "validate"
    IDENTIFIED = "identified"
    UNVERIFIED = "unverified"
    FAILED = "failed"


#: Stages a run ends in; each one is an outcome of the same name.
FINAL_STAGES = (Stage.IDENTIFIED, Stage.UNVERIFIED, Stage.FAILED)


@dataclass(frozen=True)
class StageEvent:
    """One stage change of the controller.

    Parameters
    ----------
    t : float
        Time of the change.
    stage : Stage
        The stage entered (the current stage, for an event that changes none, e.g. a bad
        sample).
    phase : int or None
        1-based optimize phase, ``None`` outside the optimize stage.
    reason : str
        Why the controller changed stage.
    changed : bool
        ``True`` when the stage (or the optimize phase) changed, ``False`` for a note that
        leaves it (an unusable sample, an exit test refused).
    """

    t: float
    stage: Stage
    phase: int | None
    reason: str
    changed: bool = True


@dataclass
class PhaseRecord:
    """What one optimize phase learned.

    Attributes
    ----------
    index : int
        1-based phase number.
    weights : WeightPair
        ``(Q, R)`` of the phase.
    K_start : ndarray
        Gain applied while collecting data (the previous phase's, or the MRAC gain).
    result : IterationResult
        ``P``, ``K``, iteration histories and convergence.
    t_start, t_end : float
        When data collection began and when the phase ended.
    n_windows : int
        Data windows used (of the last policy evaluation, for policy iteration).
    condition : float
        Condition number of the column-scaled data matrix ``[I_xx, I_xu]``.
    added : bool
        ``True`` when the controller added this weight pair itself for identification.
    learned_windows : int
        Windows ``result`` was learned from: the phase's own and earlier phases' while it ran,
        every phase's once a later one ended (the controller learns it again then).
    """

    index: int
    weights: WeightPair
    K_start: np.ndarray
    result: IterationResult
    t_start: float
    t_end: float
    n_windows: int
    condition: float
    added: bool = False
    learned_windows: int = 0
