"""One optimize phase: collect data windows under a gain plus exploration, then learn.

A :class:`PhaseLearner` is told each sample and answers with a :class:`PhaseStatus`: go on
collecting, the phase is learned (an :class:`IterationResult`), or the data show that the gain
it started from does not stabilize. Both variants learn from one batch of windows: off-policy
iteration when B is unknown, integral policy iteration with the known B otherwise; noisy or
poorly conditioned data may instead give the LQR of their least-squares model
(:mod:`~intuitive_control.method.certainty`), whichever is the more precise. The batch
includes the windows of earlier phases (and, for noisy samples, the stabilize stage's): the
identities they rest on hold for any input, so data collected under an earlier gain serve
every later weight pair.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from .certainty import model_cost, model_iteration
from .design import is_positive_definite
from .estimate import LinearEstimate, integral_least_squares
from .noise import NOISE_FLOOR
from .optimize import (
    IterationResult,
    OptimizeSettings,
    known_b_iteration,
    off_policy_evaluation,
    off_policy_iteration,
    policy_evaluation,
)
from .recorder import WindowRecorder, exceeds
from .scaling import equilibrated
from .settings import WeightPair
from .ties import displaces
from .windows import WindowData

__all__ = ["CHECK", "MAX_SE_CONDITION", "PhaseLearner", "PhaseStatus", "learn", "relative_se"]


def learn(
    data: WindowData,
    weights: WeightPair,
    K_start: np.ndarray,
    settings: OptimizeSettings,
    *,
    B: np.ndarray | None = None,
    A: np.ndarray | None = None,
    shift: float = 0.0,
    model_based: bool | None = False,
    estimate: LinearEstimate | None = None,
    errors: bool = True,
    near: np.ndarray | None = None,
) -> IterationResult:
    """One phase learned from ``data``: off-policy iteration, policy iteration with the known B,
    or the LQR of the windows' least-squares model (:mod:`~intuitive_control.method.certainty`).

    Parameters
    ----------
    data : WindowData
        Windows under any input.
    weights : WeightPair
        ``(Q, R)`` of the phase.
    K_start : ndarray, shape (m, n)
        Stabilizing gain that starts the iteration.
    settings : OptimizeSettings
        Its ``tol`` and ``max_iterations``.
    B : ndarray, optional
        The known input matrix.
    A : ndarray, optional
        The known ``A`` (a rigid body's zero): the phase is always learned by the iteration.
    shift : float
        Learn the LQR of ``(A + shift I, B)``; a Lipschitz plant's worst-case design
        (``shift > 0``) is always learned by the iteration.
    model_based : bool or None
        ``False`` (default) the iteration, ``True`` the model's LQR. ``None`` (what a phase
        asks for, :meth:`PhaseLearner.decide`): the iteration when the relative standard
        error of its ``P`` is at most ``settings.se_tol`` (clean, well-conditioned windows,
        where it is exact to rounding), else the model's LQR when it gives ``P`` a relative
        standard error smaller by :data:`~intuitive_control.method.ties.TIE_FACTOR` (clean
        windows too poorly conditioned for the iteration to be exact), else the iteration.
        Noisy windows (:attr:`~.windows.WindowData.noisy`) prefer the model's LQR and keep
        the iteration only when its error is smaller by that factor: the iteration's
        quadratic regression carries measurement noise squared, and a process disturbance
        sits in its change of ``x'Px``, the regressor of ``P`` (errors in variables), so it
        is biased behind a small standard error (on the Harrier pushed by 1 % of its states'
        RMS per square root of a second, a second phase's iteration was 4.3e-2 off behind a
        standard error below the model's).
    estimate, errors, near : optional
        For the model's LQR (``model_based=True``): the model of ``data`` when the caller has
        it, whether to propagate its errors, and a gain near the answer to solve its Riccati
        equation from (:func:`~intuitive_control.method.certainty.model_iteration`).
    """
    common = dict(tol=settings.tol, max_iterations=settings.max_iterations, shift=shift)
    if model_based and A is None and not shift:
        return model_iteration(
            data,
            weights.Q,
            weights.R,
            K_start,
            B=B,
            shift=shift,
            estimate=estimate,
            errors=errors,
            near=near,
        )
    if B is None:
        res = off_policy_iteration(data, weights.Q, weights.R, K_start, **common)
    else:
        res = known_b_iteration(data, weights.Q, weights.R, K_start, B, **common)
    own = relative_se(res.P, res.P_se)
    if model_based is None and A is None and not shift and not own <= settings.se_tol:
        alt = model_iteration(data, weights.Q, weights.R, K_start, B=B, shift=shift)
        model = relative_se(alt.P, alt.P_se)
        if data.noisy:  # noisy windows prefer the model (see the docstring)
            return res if displaces(own, model) else alt
        if displaces(model, own):
            return alt
    return res


def relative_se(P: np.ndarray, se: np.ndarray | None) -> float:
    """``||se||_F / ||P||_F`` where ``P`` has a unit diagonal (:func:`~.scaling.equilibrated`:
    the same figure in any units); ``inf`` without finite errors or with ``P = 0``.

    Parameters
    ----------
    P : ndarray
        An estimate.
    se : ndarray or None
        Its standard errors, entry by entry.
    """
    norm = float(np.linalg.norm(equilibrated(P, P))) if np.all(np.isfinite(P)) else 0.0
    if se is None or not np.all(np.isfinite(se)) or not norm > 0:
        return np.inf
    return float(np.linalg.norm(equilibrated(se, P))) / norm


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
    data : WindowData or None
        The windows this phase collected (when done; the learning also used earlier phases').
    next_se_check : int or None
        Of a decision (:meth:`PhaseLearner.decide`): the window count from which the
        standard errors are tried again (:meth:`PhaseLearner.decided` keeps it).
    """

    result: IterationResult | None = None
    refused: str = ""
    n_windows: int = 0
    condition: float = np.nan
    data: WindowData | None = None
    next_se_check: int | None = None


_GO_ON = PhaseStatus()
#: What :meth:`PhaseLearner.add` says when a window closed and :meth:`PhaseLearner.decide` is due.
CHECK = PhaseStatus(n_windows=-1)

#: Largest condition number of the column-scaled regression at which its standard errors are
#: trusted to end a phase's collection (``PhaseLearner.decide``).
MAX_SE_CONDITION = 1e10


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
    A : ndarray, optional
        The known ``A`` (a rigid body's zero; see :func:`learn`).
    shift : float
        Learn the LQR of ``(A + shift I, B)``.
    prior : WindowData, optional
        Windows of earlier phases, learned from together with this phase's.
    noisy_max_windows : int, optional
        The most windows of a phase whose samples are noisy: every noisy phase learns from
        the windows of all phases, so ``max_windows`` bounds the batch they share, split
        evenly among the weight pairs (:class:`~.phases.OptimizeStage`).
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
        A: np.ndarray | None = None,
        shift: float = 0.0,
        prior: WindowData | None = None,
        noisy_max_windows: int | None = None,
    ):
        self.index = index
        self.weights = weights
        self.K_start = np.array(K_start, dtype=float)
        self.K_apply = self.K_start.copy()
        self.recorder = recorder
        self.settings = settings
        self.min_windows = min_windows
        self.B = B
        self.A = A
        self.shift = shift
        n, m = self.K_start.shape[1], self.K_start.shape[0]
        nr = n * (n + 1) // 2
        self.n_unknowns = nr if B is not None else nr + m * n
        self.prior = prior
        self._next_se_check = min_windows
        self.noisy_max_windows = noisy_max_windows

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
        """Record the sample; say when a window closed with enough windows to try to learn.

        Parameters
        ----------
        t : float
            Sample time.
        x : ndarray
            Measured state.
        u_held : ndarray
            Input applied since the previous sample.

        Returns
        -------
        PhaseStatus
            :data:`CHECK` when :meth:`decide` is due, else one that says go on.
        """
        closed = self.recorder.add(t, x, u_held)
        if not (closed and self.recorder.n_windows >= self.min_windows):
            return _GO_ON
        return CHECK

    def decide(self) -> Callable[[], PhaseStatus]:
        """Whether the windows closed so far end the phase, and what it learned, as a solve.

        The returned function may run in another thread or, pickled, in another process while
        samples keep arriving: it is a method of a copy of the learner that reads a frozen view
        of the recorder. Its answer is ``go on``, a refusal or the result; hand it to
        :meth:`decided` when it is used.
        """
        snapshot = copy.copy(self)
        snapshot.recorder = self.recorder.frozen()
        return snapshot._decision

    def decided(self, status: PhaseStatus) -> None:
        """Keep what a decision of :meth:`decide` found out about the collection.

        Parameters
        ----------
        status : PhaseStatus
            The decision's answer.
        """
        if status.next_se_check is not None:
            self._next_se_check = status.next_se_check

    def _decision(self) -> PhaseStatus:
        return replace(self._decide(), next_se_check=self._next_se_check)

    def _decide(self) -> PhaseStatus:
        recorder, opt = self.recorder, self.settings
        n_windows = recorder.n_windows
        clean = None  # the noise estimate only once it can matter

        def is_clean():
            nonlocal clean
            if clean is None:
                clean = recorder.relative_noise() < NOISE_FLOOR
            return clean

        cap = self.noisy_max_windows
        full = n_windows >= opt.max_windows or (
            cap is not None and n_windows >= cap and not is_clean()
        )
        with_input, limit = self.B is None, opt.max_condition
        if not full and n_windows < self._next_se_check:
            if exceeds(recorder, with_input=with_input, limit=limit):
                return _GO_ON  # what the condition number below would answer, without it
        rank, cond = recorder.condition(with_input=with_input, limit=limit)
        conditioned = rank == self.n_unknowns and cond <= limit
        ready = conditioned and is_clean()
        if not ready and not full:
            if n_windows < self._next_se_check:
                return _GO_ON
            self._next_se_check = int(np.ceil(1.25 * n_windows))
            tolerance = opt.se_tol if is_clean() else opt.se_limit
            data = self._data(recorder)
            if self._relative_standard_error(data) > tolerance:
                return _GO_ON
        else:
            data = self._data(recorder)
        res = learn(
            data,
            self.weights,
            self.K_start,
            opt,
            B=self.B,
            A=self.A,
            shift=self.shift,
            model_based=None,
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
        return PhaseStatus(result=res, n_windows=n_windows, condition=cond, data=recorder.data())

    def _data(self, recorder: WindowRecorder) -> WindowData:
        """``recorder``'s windows, after those of earlier phases."""
        own = recorder.data()
        return own if self.prior is None else WindowData.concatenate([self.prior, own])

    def _relative_standard_error(self, data: WindowData) -> float:
        """``||se(P)||_F / ||P||_F`` of the applied gain's evaluation on ``data`` (the phase's
        windows after the earlier ones), or the model's when it displaces the iteration's:
        the estimator :func:`learn` would keep, for noisy and for clean windows alike (on a
        stiff plant the clean iteration's error stays near 1e-6 while the model's LQR is
        determined to 2e-10 from the first windows).

        The iteration's is ``inf`` while its regression's condition number exceeds
        :data:`MAX_SE_CONDITION`, beyond which rounding, not the residual, limits the
        precision of ``P``.
        """
        w = self.weights
        if self.B is None:
            P, _, cond, se = off_policy_evaluation(data, w.Q, w.R, self.K_apply, shift=self.shift)
        else:
            P, cond, se = policy_evaluation(
                data, w.Q, w.R, self.K_apply, self.B, shift=self.shift, entrywise=True
            )
        own = relative_se(P, se) if cond <= MAX_SE_CONDITION else np.inf
        if self.A is not None or self.shift:
            return own
        if not data.noisy and own <= self.settings.se_tol:
            return own  # learn() keeps the iteration
        est = integral_least_squares(data, self.B)
        if not (np.all(np.isfinite(est.A)) and np.all(np.isfinite(est.B))):
            return own
        P_model, se_model = model_cost(est, w.Q, w.R, self.K_apply, shift=self.shift)
        model = relative_se(P_model, se_model)
        return model if displaces(model, own) else own

    def _refuse(self, what: str, cond: float) -> PhaseStatus:
        return PhaseStatus(
            refused=f"policy evaluation of {what} in phase {self.index} gave a P that is not "
            "positive definite (the gain does not stabilize)",
            condition=cond,
        )
