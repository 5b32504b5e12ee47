"""One optimize phase: collect data windows under a gain plus exploration, then learn.

A :class:`PhaseLearner` is told each sample and answers with a :class:`PhaseStatus`: go on
collecting, the phase is learned (an :class:`IterationResult`), or the data show that the gain
it started from does not stabilize. Off-policy iteration (B unknown) learns from one batch of
windows; integral policy iteration (B known) evaluates each policy on fresh windows and stops
at the tolerance or at the noise floor of two independent evaluations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .design import is_positive_definite
from .optimize import IterationResult, OptimizeSettings, off_policy_iteration, policy_evaluation
from .settings import WeightPair
from .windows import WindowRecorder

__all__ = ["PhaseLearner", "PhaseStatus"]


@dataclass(frozen=True)
class PhaseStatus:
    """What a sample did to a phase.

    Attributes
    ----------
    result : IterationResult or None
        The learned solution when the phase is done.
    refused : str
        Why the data refuse the phase's gain (empty when they do not).
    n_windows : int
        Windows of the (last) evaluation.
    condition : float
        Condition number of the column-scaled data matrix.
    """

    result: IterationResult | None = None
    refused: str = ""
    n_windows: int = 0
    condition: float = np.nan


_GO_ON = PhaseStatus()


class PhaseLearner:
    """Data collection and learning of one optimize phase.

    Parameters
    ----------
    index : int
        1-based phase number (for messages).
    weights : WeightPair
        ``(Q, R)`` of the phase.
    K_start : ndarray, shape (m, n)
        Gain applied while collecting (the certified or previous phase's gain).
    recorder : WindowRecorder
        Fresh recorder (its hold fixes the input blocks).
    settings : OptimizeSettings
        Collection and iteration settings.
    min_windows : int
        Windows to collect before the first attempt.
    B : ndarray, optional
        The known input matrix (integral policy iteration); ``None`` for off-policy iteration.
    shift : float
        Learn the LQR of ``(A + shift I, B)``.
    """

    def __init__(
        self,
        index: int,
        weights: WeightPair,
        K_start: np.ndarray,
        recorder: WindowRecorder,
        settings: OptimizeSettings,
        min_windows: int,
        *,
        B: np.ndarray | None = None,
        shift: float = 0.0,
    ):
        self.index = index
        self.weights = weights
        self.K_start = np.array(K_start, dtype=float)
        self.K_apply = self.K_start.copy()
        self.recorder = recorder
        self.settings = settings
        self.min_windows = min_windows
        self.B = B
        self.shift = shift
        n, m = self.K_start.shape[1], self.K_start.shape[0]
        nr = n * (n + 1) // 2
        self.n_unknowns = nr if B is not None else nr + m * n
        self._P_hist: list[np.ndarray] = []
        self._se_hist: list[float] = []
        self._K_hist: list[np.ndarray] = [self.K_start.copy()]

    def start(self, t: float, x: np.ndarray) -> None:
        """Begin collecting at the sample ``(t, x)``.

        Parameters
        ----------
        t : float
            Sample time.
        x : ndarray
            Measured state.
        """
        self.recorder.start(t, x)

    def add(self, t: float, x: np.ndarray, u_held: np.ndarray) -> PhaseStatus:
        """Record the sample and learn when a window closes with enough informative data.

        Parameters
        ----------
        t : float
            Sample time.
        x : ndarray
            Measured state.
        u_held : ndarray
            Input applied since the previous sample.
        """
        closed = self.recorder.add(t, x, u_held)
        if not (closed and self.recorder.n_windows >= self.min_windows):
            return _GO_ON
        opt = self.settings
        rank, cond = self.recorder.condition(with_input=self.B is None)
        if not (rank == self.n_unknowns and cond <= opt.max_condition) and (
            self.recorder.n_windows < opt.max_windows
        ):
            return _GO_ON
        data = self.recorder.data()
        w = self.weights
        if self.B is None:
            res = off_policy_iteration(
                data,
                w.Q,
                w.R,
                self.K_start,
                tol=opt.tol,
                max_iterations=opt.max_iterations,
                shift=self.shift,
            )
            if not is_positive_definite(res.P_history[0]):
                return self._refuse("the starting gain", cond)
            if not is_positive_definite(res.P):
                # noisy data can lead the iteration to a non-stabilizing Riccati solution
                return PhaseStatus(
                    refused=f"the iteration of phase {self.index} ended at a P that is not "
                    "positive definite (not the stabilizing solution)",
                    condition=cond,
                )
            return PhaseStatus(result=res, n_windows=data.n_windows, condition=cond)
        P0, _, se = policy_evaluation(data, w.Q, w.R, self.K_apply, self.B, shift=self.shift)
        if not is_positive_definite(P0):
            return self._refuse(
                "the starting gain" if not self._P_hist else "an iterated gain", cond
            )
        # integral policy iteration: one evaluation per batch of fresh on-policy data
        self._P_hist.append(P0)
        self._se_hist.append(se)
        K_next = np.linalg.solve(w.R, self.B.T @ P0)
        self._K_hist.append(K_next)
        # Fresh data in every evaluation put a noise floor under ||P_k - P_k-1||: besides the
        # tolerance, the phase ends once a step is within three standard errors of the
        # difference of two independent estimates.
        converged = floor = False
        if len(self._P_hist) >= 2:
            step = float(np.linalg.norm(P0 - self._P_hist[-2]))
            converged = step <= opt.tol * np.linalg.norm(P0)
            floor = step <= 3.0 * float(np.hypot(se, self._se_hist[-2]))
        if converged or floor or len(self._P_hist) >= opt.max_iterations:
            res = IterationResult(
                P=P0,
                K=K_next,
                P_history=list(self._P_hist),
                K_history=list(self._K_hist),
                converged=converged or floor,
                condition=cond,
            )
            return PhaseStatus(result=res, n_windows=data.n_windows, condition=cond)
        self.K_apply = K_next
        self.recorder.start(t, x)
        return _GO_ON

    def _refuse(self, what: str, cond: float) -> PhaseStatus:
        return PhaseStatus(
            refused=f"policy evaluation of {what} in phase {self.index} gave a P that is not "
            "positive definite (the gain does not stabilize)",
            condition=cond,
        )
