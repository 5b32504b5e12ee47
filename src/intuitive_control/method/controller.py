"""The hybrid controller: a small state machine that stabilizes, optimizes and identifies.

``HybridController.step(t, x) -> u`` is the whole interface. It is called once per sample with
the measured state; the returned input is held until the next call. The same object runs in a
simulation (:func:`intuitive_control.simulation.simulate`) and in a real-time loop.

Stages (every change is logged in :attr:`HybridController.events` with its time and reason)::

    STABILIZE --exit test--> OPTIMIZE(phase 1) --> ... OPTIMIZE(phase p) --identify--> IDENTIFIED
        ^                        |
        +--- gain found not stabilizing (state grows, or first P not positive definite)

    STABILIZE --error never settles--> FAILED

A controller for unknown A and B is built from what the user may know: the reference model,
``sgn(L*)``, the weights and the settings -- never the plant's matrices.
"""

from __future__ import annotations

import enum
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..checks import ConfigError, as_matrix
from .design import extra_weights, identified_lqr, is_positive_definite
from .excitation import SumOfSines
from .identify import Identification, identify
from .optimize import IterationResult, off_policy_iteration, policy_evaluation
from .reference import ReferenceModel
from .settings import ControllerSettings, WeightPair
from .stabilize import MRAC
from .windows import WindowRecorder

__all__ = ["Stage", "StageEvent", "PhaseRecord", "HybridController"]


class Stage(enum.StrEnum):
    """Stages of the hybrid controller."""

    STABILIZE = "stabilize"
    OPTIMIZE = "optimize"
    IDENTIFIED = "identified"
    FAILED = "failed"


@dataclass(frozen=True)
class StageEvent:
    """One stage change of the controller.

    Parameters
    ----------
    t : float
        Time of the change.
    stage : Stage
        The stage entered.
    phase : int or None
        1-based optimize phase, ``None`` outside the optimize stage.
    reason : str
        Why the controller changed stage.
    """

    t: float
    stage: Stage
    phase: int | None
    reason: str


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


class HybridController:
    """Stabilize, optimize and identify an unknown linear plant from sampled states.

    Parameters
    ----------
    reference : ReferenceModel
        Reference model of the MRAC stage (``Bm`` required when ``B`` is not given).
    weights : sequence of WeightPair or (Q, R)
        One pair per optimize phase, in order.
    settings : ControllerSettings, optional
        Tuning; defaults work on plants of different scales.
    B : array_like, optional
        The input matrix when it is known (seed Ch. 3). Without it the controller treats A and
        B as unknown (Ch. 4) and uses only ``Bm`` and ``sign_L``.
    sign_L : {1, -1}
        ``sgn(L*)`` where ``B L* = Bm`` (unknown-B case).
    known_A : array_like, optional
        A state matrix known from physics (``A = 0`` for rigid-body rates, seed Ch. 6): the
        identification estimates only ``B`` and one phase suffices.
    reference_input : callable, optional
        ``r(t)`` for the MRAC stage; zero (regulation) by default.

    Notes
    -----
    For a plant with a Lipschitz perturbation of known constant ``alpha`` (seed Ch. 5) pass a
    reference model built with ``alpha``: the controller then learns the worst-case LQR of
    ``(A + alpha I, B)`` (Eq. 5.23), identifies ``A`` as the solution minus ``alpha I``
    (Sec. 5.6) and finally applies the worst-case LQR of the identified model.
    """

    def __init__(
        self,
        *,
        reference: ReferenceModel,
        weights: Sequence,
        settings=None,
        B=None,
        sign_L: float = 1.0,
        known_A=None,
        reference_input: Callable | None = None,
    ):
        self.settings = settings or ControllerSettings()
        n = reference.n_states
        self.known_B = None if B is None else as_matrix(B, "B", (n, None))
        self.known_A = None if known_A is None else as_matrix(known_A, "known A", (n, n))
        self.alpha = reference.alpha
        if self.known_B is None:
            if reference.Bm is None:
                raise ConfigError("the unknown-B adaptive law needs the reference model's Bm")
            if sign_L not in (1, -1, 1.0, -1.0):
                raise ConfigError("sign_L must be +1 or -1")
            adapt = float(sign_L) * reference.Bm
        else:
            adapt = self.known_B
        self.n, self.m = adapt.shape
        pairs = [w if isinstance(w, WeightPair) else WeightPair(*w) for w in weights]
        if not pairs:
            raise ConfigError("at least one weight pair (Q, R) is needed")
        for i, w in enumerate(pairs, 1):
            if w.Q.shape != (self.n, self.n) or w.R.shape != (self.m, self.m):
                raise ConfigError(
                    f"weights {i}: Q must be {self.n}x{self.n} and R {self.m}x{self.m}, got "
                    f"{w.Q.shape[0]}x{w.Q.shape[1]} and {w.R.shape[0]}x{w.R.shape[1]}"
                )
        self.weights: list[WeightPair] = pairs
        self.reference = reference
        self._mrac = MRAC(
            reference,
            adapt,
            self.settings.stabilize,
            sample_rate=self.settings.sample_rate,
            reference_input=reference_input,
        )
        ex = self.settings.excitation
        self.excitation = SumOfSines(
            self.m,
            amplitude=ex.amplitude,
            n_sines=ex.n_sines,
            max_frequency=ex.max_frequency,
            seed=ex.seed,
        )
        opt = self.settings.optimize
        self._recorder = WindowRecorder(self.n, self.m, opt.window, opt.hold)
        self._min_windows = max(
            opt.min_windows or 0, int(np.ceil(opt.oversampling * self.n_unknowns))
        )
        self.stage = Stage.STABILIZE
        self.events: list[StageEvent] = []
        self.phases: list[PhaseRecord] = []
        self.identification: Identification | None = None
        self.K_identified: np.ndarray | None = None
        self.stabilizing_gain: np.ndarray | None = None
        self.t_stabilized: float | None = None
        self._restarts = 0
        self._t = None
        self._u = np.zeros(self.m)
        self._x_scale = 0.0

    # ------------------------------------------------------------------ interface
    @property
    def n_unknowns(self) -> int:
        """Unknowns of one regression: ``n(n+1)/2`` (+ ``mn`` when B is unknown)."""
        nr = self.n * (self.n + 1) // 2
        return nr if self.known_B is not None else nr + self.m * self.n

    @property
    def gain(self) -> np.ndarray:
        """The feedback gain currently applied (``u = -K x`` plus exploration)."""
        if self.stage == Stage.STABILIZE:
            return self._mrac.K.copy()
        if self.stage == Stage.OPTIMIZE:
            return self._K_apply.copy()
        if self.stage == Stage.IDENTIFIED:
            return self.K_identified.copy()
        return np.full((self.m, self.n), np.nan)

    def step(self, t: float, x) -> np.ndarray:
        """Take the sample ``x`` measured at time ``t``; return the input to hold until the next.

        Parameters
        ----------
        t : float
            Sample time in seconds; must increase from call to call.
        x : array_like, shape (n,)
            Measured state.

        Returns
        -------
        ndarray, shape (m,)
        """
        x = np.asarray(x, dtype=float)
        if x.shape != (self.n,):
            raise ValueError(f"state must have shape ({self.n},), got {x.shape}")
        if self._t is None:
            self._mrac.reset(t, x)
            self._log(t, Stage.STABILIZE, None, "start: adapting the gain (MRAC)")
            u = self._mrac.control(t, x)
        else:
            if not t > self._t:
                raise ValueError(f"sample times must increase (got {t} after {self._t})")
            if self.stage == Stage.STABILIZE:
                u = self._stabilize_step(t, x)
            elif self.stage == Stage.OPTIMIZE:
                u = self._optimize_step(t, x)
            elif self.stage == Stage.IDENTIFIED:
                u = self._identified_step(t, x)
            else:
                u = np.zeros(self.m)
        self._t = t
        self._u = u
        return u.copy()

    # ------------------------------------------------------------------ stages
    def _log(self, t, stage, phase, reason):
        self.stage = stage
        self.events.append(StageEvent(float(t), stage, phase, reason))

    def _stabilize_step(self, t, x):
        self._x_scale = max(self._x_scale, float(np.linalg.norm(x)))
        reason = self._mrac.advance(t, x)
        if reason is not None:
            if reason.startswith("failed"):
                self._log(t, Stage.FAILED, None, reason)
                return np.zeros(self.m)
            self.stabilizing_gain = self._mrac.K.copy()
            self.t_stabilized = float(t)
            self._begin_phase(t, x, self.stabilizing_gain, reason)
            return self._optimize_input(t, x)
        return self._mrac.control(t, x)

    def _identified_step(self, t, x):
        xn = float(np.linalg.norm(x))
        if xn > self.settings.optimize.divergence_factor * self._x_scale:
            self._log(
                t,
                Stage.FAILED,
                None,
                f"state grew to |x| = {xn:.3g} under the identified model's LQR gain",
            )
            return np.zeros(self.m)
        return -self.K_identified @ x

    def _restabilize(self, t, x, reason):
        self._restarts += 1
        if self._restarts > self.settings.max_restarts:
            self._log(
                t,
                Stage.FAILED,
                None,
                f"{reason}; gave up after {self.settings.max_restarts} restarts",
            )
            return np.zeros(self.m)
        self._mrac.reset(t, x)
        self._log(t, Stage.STABILIZE, None, f"{reason}; back to stabilizing")
        return self._mrac.control(t, x)

    def _begin_phase(self, t, x, K_start, reason, *, added=False):
        index = len(self.phases) + 1
        if index > len(self.weights):
            raise RuntimeError(f"no weight pair for phase {index}")
        self._phase_index = index
        self._phase_added = added
        self._K_start = np.array(K_start, dtype=float)
        self._K_apply = self._K_start.copy()
        self._t_phase = float(t)
        self._P_hist: list[np.ndarray] = []
        self._se_hist: list[float] = []
        self._K_hist: list[np.ndarray] = [self._K_start.copy()]
        self._phase_scale = self._x_scale
        self._recorder.start(t, x)
        self._log(t, Stage.OPTIMIZE, index, reason)

    def _optimize_input(self, t, x):
        if self._recorder.block_start:
            self._u_block = -self._K_apply @ x + self.excitation(t)
        return self._u_block

    def _optimize_step(self, t, x):
        rec = self._recorder
        closed = rec.add(t, x, self._u)
        xn = float(np.linalg.norm(x))
        if rec.n_windows <= 1:
            self._phase_scale = max(self._phase_scale, xn)
        elif xn > self.settings.optimize.divergence_factor * self._phase_scale:
            what = f"state grew to |x| = {xn:.3g} under the gain of phase {self._phase_index}"
            if rec.hold > 1:
                # A loop stable at the sample rate can be unstable when the input is held over
                # several samples: retry once with the input updated every sample.
                self._recorder = WindowRecorder(self.n, self.m, self.settings.optimize.window, 1)
                self._begin_phase(
                    t,
                    x,
                    self._K_start,
                    f"{what} with the learning input held over {rec.hold} "
                    "samples; learning again with the input updated every sample",
                    added=self._phase_added,
                )
                return self._optimize_input(t, x)
            return self._restabilize(t, x, what)
        self._x_scale = max(self._x_scale, xn)
        if closed and rec.n_windows >= self._min_windows:
            done = self._try_learn(t, x)
            if done is not None:
                return done
        return self._optimize_input(t, x)

    def _try_learn(self, t, x):
        """At a window boundary with enough data: learn if the data are informative."""
        opt = self.settings.optimize
        rank, cond = self._recorder.condition(with_input=self.known_B is None)
        if not (rank == self.n_unknowns and cond <= opt.max_condition) and (
            self._recorder.n_windows < opt.max_windows
        ):
            return None
        data = self._recorder.data()
        w = self.weights[self._phase_index - 1]
        if self.known_B is None:
            res = off_policy_iteration(
                data,
                w.Q,
                w.R,
                self._K_start,
                tol=opt.tol,
                max_iterations=opt.max_iterations,
                shift=self.alpha,
            )
            P0 = res.P_history[0]
        else:
            P0, _, se = policy_evaluation(
                data, w.Q, w.R, self._K_apply, self.known_B, shift=self.alpha
            )
        if not is_positive_definite(P0):
            what = "the starting gain" if not self._P_hist else "an iterated gain"
            return self._restabilize(
                t,
                x,
                f"policy evaluation of {what} in phase {self._phase_index} gave a P that "
                "is not positive definite (the gain does not stabilize)",
            )
        if self.known_B is None:
            if not is_positive_definite(res.P):
                # noisy data can lead the iteration to a non-stabilizing Riccati solution
                return self._restabilize(
                    t,
                    x,
                    f"the iteration of phase {self._phase_index} ended at a P that is not "
                    "positive definite (not the stabilizing solution)",
                )
            return self._finish_phase(t, x, res, data.n_windows, cond)
        # integral policy iteration: one evaluation per batch of fresh on-policy data
        self._P_hist.append(P0)
        self._se_hist.append(se)
        K_next = np.linalg.solve(w.R, self.known_B.T @ P0)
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
            return self._finish_phase(t, x, res, data.n_windows, cond)
        self._K_apply = K_next
        self._recorder.start(t, x)
        return None

    def _finish_phase(self, t, x, res: IterationResult, n_windows, cond):
        index = self._phase_index
        w = self.weights[index - 1]
        self.phases.append(
            PhaseRecord(
                index,
                w,
                self._K_start,
                res,
                self._t_phase,
                float(t),
                n_windows,
                cond,
                self._phase_added,
            )
        )
        if index < len(self.weights):
            self._begin_phase(
                t, x, res.K, f"phase {index} done after {res.iterations} iterations; next weights"
            )
            return self._optimize_input(t, x)
        ident = identify(
            [p.result.P for p in self.phases],
            [p.result.K for p in self.phases],
            [p.weights.Q for p in self.phases],
            [p.weights.R for p in self.phases],
            B=self.known_B,
            A=self.known_A,
            shift=self.alpha,
        )
        if not ident.complete:
            extra = sum(p.added for p in self.phases)
            if extra < self.settings.max_extra_phases:
                self.weights.append(extra_weights(self.weights[0], extra))
                self._begin_phase(
                    t,
                    x,
                    res.K,
                    f"rank(H) = {ident.rank} < n^2 = {self.n**2}: adding a weight pair",
                    added=True,
                )
                return self._optimize_input(t, x)
        self.identification = ident
        w0 = self.weights[0]
        if self.known_A is not None:
            reason = f"identified B from {len(self.phases)} phase(s) (A known)"
        else:
            reason = (
                f"identified A{'' if self.known_B is not None else ', B'} from "
                f"{len(self.phases)} phases (rank(H) = {ident.rank}, cond {ident.condition:.3g})"
            )
        try:
            if not ident.complete:
                raise ValueError("rank deficient")
            self.K_identified = identified_lqr(ident.A, ident.B, w0, self.alpha)
            reason += "; LQR of the identified model for the first weights"
            if self.alpha:
                reason += f" (worst case A + {self.alpha:g} I)"
        except (ValueError, np.linalg.LinAlgError) as exc:
            self.K_identified = res.K.copy()
            reason += f"; the identified model gives no LQR ({exc}), keeping the learned gain"
        self._log(t, Stage.IDENTIFIED, None, reason)
        return -self.K_identified @ x
