"""The optimize stage: its phases in order, one per weight pair.

A phase applies its starting gain plus exploration, records windows and asks, every few
windows, for a decision (:func:`~.conclude.phase_solve`), which is applied at a later sample.
An ended phase hands its learned gain to the next weight pair. After the last, the model
identified from every phase needs ``rank(H) = n^2`` and a condition within
:data:`MAX_IDENTIFICATION_CONDITION`; otherwise a weight pair is added
(:func:`~.design.extra_weights`, at most ``max_extra_phases``) and learned as one more phase.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .conclude import Conclusion, phase_solve
from .design import extra_weights
from .estimate import LinearEstimate
from .excitation import SumOfSines
from .phase import CHECK, PhaseLearner, PhaseStatus
from .recorder import WindowRecorder, recorder_for
from .settings import ControllerSettings, WeightPair
from .solver import Solver
from .stages import PhaseRecord, Stage
from .windows import WindowData

__all__ = ["MAX_IDENTIFICATION_CONDITION", "OptimizeStage"]


#: Identification conditioned worse than this adds a weight pair (when one may be added).
MAX_IDENTIFICATION_CONDITION = 1e8


class OptimizeStage:
    """The phases of the optimize stage, and what they learned.

    Parameters
    ----------
    settings : ControllerSettings
        The controller's settings.
    weights : list of WeightPair
        One pair per phase, in order; pairs added for the identification are appended to it.
    excitation : SumOfSines
        Exploration signal.
    solver : Solver
        Runs the phases' decisions.
    n, m : int
        State and input dimensions.
    B : ndarray, optional
        The known input matrix.
    A : ndarray, optional
        The known state matrix.
    shift : float
        The phases learn the LQR of ``(A + shift I, B)``.
    log : callable
        ``log(t, stage, phase, reason)``: enter a phase.

    Attributes
    ----------
    phases : list of PhaseRecord
        What each ended phase learned.
    baseline : LinearEstimate or None
        The integral least-squares model of every ended phase's windows.
    learner : PhaseLearner or None
        The current (or last) phase.
    explore : ndarray, shape (m,)
        Exploration scale of each input, from the hand-off on.
    min_windows : int
        Windows a phase collects before its first decision.
    K_last : ndarray or None
        The gain learned in the last phase, once it ended.
    """

    def __init__(
        self,
        settings: ControllerSettings,
        weights: list[WeightPair],
        excitation: SumOfSines,
        solver: Solver,
        n: int,
        m: int,
        *,
        B: np.ndarray | None = None,
        A: np.ndarray | None = None,
        shift: float = 0.0,
        log: Callable,
    ):
        self.settings, self.weights, self.excitation = settings, weights, excitation
        self._solver, self._log = solver, log
        self.n, self.m = n, m
        self._B, self._A, self._shift = B, A, shift
        opt = settings.optimize
        self._hold = opt.hold
        # With B known one batch evaluates every policy of the iteration, far from the applied
        # one, so it must be as rich in the input directions as an unknown-B batch: both
        # collect oversampling x (n(n+1)/2 + mn) windows.
        full = n * (n + 1) // 2 + m * n
        self.min_windows = max(opt.min_windows or 0, int(np.ceil(opt.oversampling * full)))
        self.phases: list[PhaseRecord] = []
        self._phase_data: list = []
        self.early_data: list = []  # noisy stabilize-stage windows, learned from by every phase
        self.baseline: LinearEstimate | None = None
        self.learner: PhaseLearner | None = None
        self.K_last: np.ndarray | None = None
        self.explore = np.ones(m)  # per-channel exploration scale after the hand-off
        self._phase_explore: dict[int, np.ndarray] = {}
        # windows between two phase decisions: every window inline, else about 50 ms
        self._decide_every = (
            1 if settings.solves == "inline" else max(1, int(round(0.05 / opt.window)))
        )
        self._next_decision = 0
        self._K = self._negative_K = None  # the phase's gain applied, and its negative

    def recorder(self, *, solved: bool = True) -> WindowRecorder:
        """A fresh recorder with the stage's input hold (``solved``: its windows go to the
        solver, :func:`~.recorder.recorder_for`)."""
        return recorder_for(self.settings, self.n, self.m, self._hold, solved=solved)

    def begin(self, t, x, K_start, reason, *, added=False, prior=None) -> None:
        """Begin the next phase at the sample ``(t, x)`` from the gain ``K_start``.

        Parameters
        ----------
        t : float
            Sample time.
        x : ndarray
            Measured state.
        K_start : ndarray, shape (m, n)
            The gain applied while the phase collects windows.
        reason : str
            Why, for the stage log.
        added : bool
            The phase's weight pair was added for the identification.
        prior : WindowData, optional
            Earlier windows to learn from with the phase's own; by default every earlier
            phase's (and the stabilize stage's noisy ones).
        """
        self._solver.cancel()  # a pending solve is for the phase being left
        index = len(self.phases) + 1
        if prior is None and (self.early_data or self._phase_data):
            prior = WindowData.concatenate(self.early_data + self._phase_data)
        self.learner = PhaseLearner(
            index,
            self.weights[index - 1],
            K_start,
            self.recorder(),
            self.settings.optimize,
            self.min_windows,
            B=self._B,
            A=self._A,
            shift=self._shift,
            prior=prior,
            noisy_max_windows=int(np.ceil(self.settings.optimize.max_windows / len(self.weights))),
        )
        self.learner.start(t, x)
        self._phase_explore[index] = self.explore.copy()  # what the phase starts exploring with
        self._next_decision = 0
        self._t_phase, self._added = float(t), added
        self._log(t, Stage.OPTIMIZE, index, reason)

    def again(self, t, x, K_start, reason: str) -> None:
        """Begin the current phase again at the sample ``(t, x)`` from the gain ``K_start``
        (``reason`` for the stage log); its windows so far are dropped."""
        self.begin(t, x, K_start, reason, added=self._added)

    def input(self, t: float, x: np.ndarray) -> np.ndarray:
        """The phase's gain plus exploration, updated at the start of each input block.

        Parameters
        ----------
        t : float
            Sample time.
        x : ndarray
            Measured state.
        """
        learner = self.learner
        if learner.recorder.block_start:
            if learner.K_apply is not self._K:  # a phase's gain, kept negated: one product
                self._K, self._negative_K = learner.K_apply, -learner.K_apply
            self._u_block = self._negative_K.dot(x) + self.explore * self.excitation(t)
        return self._u_block

    def step(self, t: float, x: np.ndarray, u_held: np.ndarray, answer: Callable) -> np.ndarray:
        """Record the sample; ask for a decision when one is due; return the input.

        Parameters
        ----------
        t : float
            Sample time.
        x : ndarray
            Measured state.
        u_held : ndarray
            The input that acted since the last sample.
        answer : callable
            ``answer(t, x, (status, conclusion)) -> u`` when the decision is due.
        """
        learner = self.learner
        status = learner.add(t, x, u_held)
        if self._solver.waiting:
            return self._solver.poll(t, x, self.input)
        if status is CHECK and learner.recorder.n_windows >= self._next_decision:
            # off the sampling path a decision every few windows is enough: the solver
            # thread shares the interpreter with the sampling thread
            self._next_decision = learner.recorder.n_windows + self._decide_every
            solve = phase_solve(
                learner,
                self._t_phase,
                t,
                self._added,
                self.phases,
                self._phase_data,
                self.early_data,
                last=learner.index >= len(self.weights),
                settings=self.settings.optimize,
                B=self._B,
                A=self._A,
                shift=self._shift,
            )
            return self._solver.request(solve, answer, t, x, self.input)
        return self.input(t, x)

    def restore_exploration(self, index: int) -> None:
        """Explore again as phase ``index`` did when it started.

        Parameters
        ----------
        index : int
            1-based phase number.
        """
        self.explore = self._phase_explore[index].copy()

    def finish(self, t, x, status: PhaseStatus, concluded: Conclusion) -> str | None:
        """Record an ended phase; begin the next one, or one with an added weight pair when
        the identification after the last is rank deficient or ill-conditioned.

        Parameters
        ----------
        t : float
            Sample time.
        x : ndarray
            Measured state.
        status : PhaseStatus
            The phase's decision.
        concluded : Conclusion
            What follows from it.

        Returns
        -------
        str or None
            ``None`` when a phase begins; else ``""`` when the identification is to be
            validated, or why it cannot be.
        """
        res, index = status.result, self.learner.index
        self.phases = concluded.phases
        self._phase_data = concluded.phase_data
        self.baseline = concluded.baseline
        ident = concluded.identification
        if ident is None:
            self.begin(
                t,
                x,
                res.K,
                f"phase {index} done after {res.iterations} iterations; next weights",
                prior=concluded.all_data,
            )
            return None
        self.K_last = res.K.copy()
        if not ident.complete or ident.condition > MAX_IDENTIFICATION_CONDITION:
            why = (
                f"rank(H) = {ident.rank} < n^2 = {self.n**2}"
                if not ident.complete
                else f"cond(H) = {ident.condition:.3g} > {MAX_IDENTIFICATION_CONDITION:.0e}"
            )
            if self.add_weight_pair(t, x, why, prior=concluded.all_data):
                return None
            if not ident.complete:
                return f"{why} and no weight pair left to add"
        return ""

    def add_weight_pair(self, t, x, why: str, *, prior=None) -> bool:
        """Begin a phase with one more weight pair, from the last learned gain, if one may be
        added (``max_extra_phases``).

        Parameters
        ----------
        t : float
            Sample time.
        x : ndarray
            Measured state.
        why : str
            Why, for the stage log.
        prior : WindowData, optional
            Earlier windows to learn from (see :meth:`begin`).
        """
        extra = sum(p.added for p in self.phases)
        if extra >= self.settings.max_extra_phases:
            return False
        self.weights.append(extra_weights(self.weights[0], extra))
        self.begin(t, x, self.K_last, f"{why}: adding a weight pair", added=True, prior=prior)
        return True

    def unhold(self, t, x, K_safe: np.ndarray, what: str) -> bool:
        """Learn the phase again from ``K_safe`` with the input updated every sample, once.

        A loop stable at the sample rate can be unstable when the input is held over several
        samples: after a breach under a held input the phase starts again unheld.

        Parameters
        ----------
        t : float
            Sample time.
        x : ndarray
            Measured state.
        K_safe : ndarray
            The certified gain.
        what : str
            The breach, for the stage log.
        """
        if not self._hold > 1:
            return False
        hold, self._hold = self._hold, 1
        self.again(
            t,
            x,
            K_safe,
            f"{what} with the learning input held over {hold} samples; back to the "
            "certified gain, learning again with the input updated every sample",
        )
        return True
