"""The hybrid controller: a small state machine that stabilizes, optimizes and identifies.

``HybridController.step(t, x) -> u`` is the whole interface. It is called once per sample with
the measured state; the returned input is held until the next call. The same object runs in a
simulation (:func:`intuitive_control.sim.simulate`) and in a real-time loop.

Stages (every change is logged in :attr:`HybridController.events` with its time and reason)::

    STABILIZE --exit test and certificate--> OPTIMIZE(phase 1) --> ... OPTIMIZE(phase p)
        ^                                         |                          |
        +--- the data refuse a gain ---------------+                  identify, collect
                                                                      fresh windows
    VALIDATE --model fits the fresh data--> IDENTIFIED                       |
       |   --it does not (and no weight pair is left to add)--> UNVERIFIED  <+
    STABILIZE --error never settles, or no gain can be certified--> FAILED

The MRAC gain is handed on only when the data recorded while it adapted prove it stabilizing
(:mod:`~intuitive_control.method.certify`). A supervisor watches every sample: a state beyond
the envelope set while stabilizing switches at once to the last certified gain, and unusable
samples (NaN, infinite, absurd) are logged and answered with a safe input; too many in a row
stop the controller (FAILED). Every run therefore ends with one :attr:`~HybridController.outcome`:
``identified`` (a verified model), ``unverified``, ``incomplete`` or ``failed``.

A controller for unknown A and B is built from what the user may know: the reference model,
``sgn(L*)``, the weights and the settings -- never the plant's matrices.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from ..checks import ConfigError, as_matrix, check_input_limits
from .conclude import Conclusion, Verdict, conclude_phase, validate_identified
from .design import extra_weights
from .estimate import LinearEstimate
from .excitation import SumOfSines
from .handoff import StabilizeStage
from .identify import Identification
from .phase import CHECK, PhaseLearner
from .recorder import WindowRecorder, recorder_for
from .reference import ReferenceModel
from .settings import ControllerSettings, WeightPair
from .solver import Solver
from .stabilize import MRAC
from .stages import FINAL_STAGES, PhaseRecord, Stage, StageEvent
from .supervisor import Supervisor
from .validate import ValidateStage, Validation
from .windows import WindowData

__all__ = ["FINAL_STAGES", "Stage", "StageEvent", "PhaseRecord", "HybridController"]


#: Identification conditioned worse than this adds a weight pair (when one may be added).
MAX_IDENTIFICATION_CONDITION = 1e8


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
    input_limits : array_like, shape (m, 2), optional
        ``[low, high]`` of each input. Every input the controller returns (MRAC, exploration,
        learned and final gains, the supervisor's safe input) is clipped to them, and the
        windows record the clipped input, which is the one the plant received: the identities
        the learning rests on hold for any input, so saturation biases nothing.
    on_event : callable or sequence of callable, optional
        Called with each :class:`StageEvent` as it is logged (stage changes and notes such as
        an unusable sample); more can be added with :meth:`subscribe`.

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
        input_limits=None,
        on_event=None,
    ):
        self._arguments = dict(
            reference=reference,
            weights=weights,
            settings=settings,
            B=B,
            sign_L=sign_L,
            known_A=known_A,
            reference_input=reference_input,
            input_limits=input_limits,
        )
        if on_event is None:
            self._listeners: list[Callable] = []
        else:
            self._listeners = [on_event] if callable(on_event) else list(on_event)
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
        self.n, self.m = n, m = adapt.shape
        if any(max(pair) >= n for pair in self.settings.derivatives):
            raise ConfigError(f"settings.derivatives name a state beyond the {n} states")
        self.input_limits = (
            None if input_limits is None else check_input_limits(input_limits, "input_limits", m)
        )
        if self.input_limits is not None:
            self._u_low, self._u_high = self.input_limits.T.copy()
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
        s = self.settings
        mrac = MRAC(
            reference,
            adapt,
            s.stabilize,
            sample_rate=s.sample_rate,
            reference_input=reference_input,
        )
        ex = s.excitation
        self.excitation = SumOfSines(
            self.m,
            amplitude=1.0 if ex.amplitude is None else ex.amplitude,
            n_sines=ex.n_sines,
            max_frequency=ex.max_frequency,
            seed=ex.seed,
        )
        self._stab = StabilizeStage(
            mrac, self.excitation, s, pairs[0], self.n_unknowns, B=self.known_B, shift=self.alpha
        )
        self.certificates = self._stab.certificates
        self.supervisor = Supervisor(s.supervisor, self.m)
        opt = s.optimize
        self._hold = opt.hold
        # With B known one batch evaluates every policy of the iteration, far from the applied
        # one, so it must be as rich in the input directions as an unknown-B batch: both
        # collect oversampling x (n(n+1)/2 + mn) windows.
        full = self.n * (self.n + 1) // 2 + self.m * self.n
        self._min_windows = max(opt.min_windows or 0, int(np.ceil(opt.oversampling * full)))
        self.stage = Stage.STABILIZE
        self.events: list[StageEvent] = []
        self.phases: list[PhaseRecord] = []
        self._phase_data: list = []
        self._early_data: list = []  # noisy stabilize-stage windows, learned from by every phase
        #: Direct integral least squares of ``[A B]`` on the windows of every phase
        #: (:func:`~intuitive_control.method.estimate.integral_least_squares`), reported beside
        #: the model identified from the learned ``P_i``.
        self.baseline: LinearEstimate | None = None
        #: Where the identified model comes from: ``"riccati"`` (the learned ``P_i``, the
        #: method's own) or ``"integral least squares"`` (the baseline, when only it passed
        #: validation).
        self.model_source = "riccati"
        self.identification: Identification | None = None
        self.validation: Validation | None = None
        self.K_identified: np.ndarray | None = None
        self.K_final: np.ndarray | None = None
        self.stabilizing_gain: np.ndarray | None = None
        self.t_stabilized: float | None = None
        self._restarts = 0
        self._t = None
        self._gap = False
        self._delay = s.input_delay
        self._u = np.zeros(self.m)  # the input returned at the last sample
        self._u_before = np.zeros(self.m)  # the one returned at the sample before
        self._u_held = self._u  # the input that acted since the last sample
        self._explore = np.ones(self.m)  # per-channel exploration scale after the hand-off
        self._explore_cut = -np.inf
        self._phase_explore: dict[int, np.ndarray] = {}
        delay = max(1, int(round(s.solve_delay * s.sample_rate)))
        self._solver = Solver(s.solves, delay)
        #: Windows between two phase decisions: every window inline, else about 50 ms.
        self._decide_every = (
            1 if s.solves == "inline" else max(1, int(round(0.05 / s.optimize.window)))
        )
        self._next_decision = 0
        self._job = None  # the solve whose answer the controller waits for

    # ------------------------------------------------------------------ interface
    def reset(self) -> None:
        """Forget every sample: back to the state right after construction.

        The settings, the weights as given (not those added since) and the listeners are kept;
        the excitation starts its seeded sequence again, so a reset controller repeats a run.
        """
        listeners = self._listeners
        self._solver.close()
        self.__init__(**self._arguments)
        self._listeners = listeners

    def subscribe(self, callback: Callable) -> None:
        """Call ``callback(event)`` with every :class:`StageEvent` logged from now on.

        Parameters
        ----------
        callback : callable
            Takes one :class:`StageEvent`; ``event.changed`` tells a stage change from a note.
        """
        if not callable(callback):
            raise TypeError("callback must be callable")
        self._listeners.append(callback)

    @property
    def n_unknowns(self) -> int:
        """Unknowns of one regression: ``n(n+1)/2`` (+ ``mn`` when B is unknown)."""
        nr = self.n * (self.n + 1) // 2
        return nr if self.known_B is not None else nr + self.m * self.n

    @property
    def outcome(self) -> str:
        """``identified``, ``unverified`` or ``failed`` once final, else ``incomplete``."""
        return self.stage.value if self.stage in FINAL_STAGES else "incomplete"

    @property
    def gain(self) -> np.ndarray:
        """The feedback gain currently applied (``u = -K x`` plus exploration)."""
        gains = {
            Stage.STABILIZE: lambda: self._stab.mrac.K,
            Stage.OPTIMIZE: lambda: self._learner.K_apply,
            Stage.VALIDATE: lambda: self._validating.K,
            Stage.IDENTIFIED: lambda: self.K_final,
            Stage.UNVERIFIED: lambda: self.K_final,
        }
        get = gains.get(self.stage)
        return np.full((self.m, self.n), np.nan) if get is None else get().copy()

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
            Always finite: an unusable sample gets the supervisor's safe input.
        """
        x = np.asarray(x, dtype=float)
        if x.shape != (self.n,):
            raise ValueError(f"state must have shape ({self.n},), got {x.shape}")
        if self._t is not None and not t > self._t:
            raise ValueError(f"sample times must increase (got {t} after {self._t})")
        self._u_held = self._u_before if self._delay else self._u
        xn = math.sqrt(x.dot(x))  # what np.linalg.norm computes, at a third of the cost
        bad = self.supervisor.screen(x, xn)
        if bad and self.stage != Stage.FAILED:
            u = self._bad_sample(t, bad)
        elif self._t is None:
            self.supervisor.accept(x)
            self._stab.restart(t, x)
            self._log(t, Stage.STABILIZE, None, "start: adapting the gain (MRAC)")
            u = self._stab.input(t, x)
        else:
            self.supervisor.accept(x)
            if self._gap:  # windows spanning unusable samples are dropped
                self._gap = False
                self._current_recorder().reopen(t, x)
            u = self._dispatch(t, x, xn)
        if not (bad and self._t is None):  # time starts with the first usable sample
            self._t = t
        if self.input_limits is not None:
            u = np.minimum(np.maximum(u, self._u_low), self._u_high)
        self._u_before, self._u = self._u, u
        return u.copy()

    # ------------------------------------------------------------------ supervision
    def _log(self, t, stage, phase, reason):
        changed = not self.events or stage != self.stage or phase != self.events[-1].phase
        self.stage = stage
        event = StageEvent(float(t), stage, phase, reason, changed)
        self.events.append(event)
        for callback in self._listeners:
            callback(event)

    def _bad_sample(self, t, reason):
        first = self.supervisor.bad_in_a_row == 0
        self._gap = True
        if self.supervisor.reject():
            n_bad = self.settings.supervisor.max_bad_samples
            self._log(t, Stage.FAILED, None, f"stopped: {n_bad} unusable samples in a row")
            return np.zeros(self.m)
        if first:
            phase = self._learner.index if self.stage == Stage.OPTIMIZE else None
            self._log(t, self.stage, phase, f"unusable sample ({reason}); holding a safe input")
        return self.supervisor.safe_input()

    def _current_recorder(self) -> WindowRecorder:
        if self.stage == Stage.OPTIMIZE:
            return self._learner.recorder
        if self.stage == Stage.VALIDATE:
            return self._validating.recorder
        return self._stab.recorder

    def _dispatch(self, t, x, xn):
        if self.stage == Stage.STABILIZE:
            return self._stabilize_step(t, x, xn)
        if self.stage in (Stage.OPTIMIZE, Stage.VALIDATE, Stage.IDENTIFIED):
            if self.supervisor.breached(xn):
                return self._breach(t, x, xn)
            if (
                xn > self.settings.supervisor.explore_fraction * self.supervisor.envelope
                and t >= self._explore_cut + self.settings.optimize.window
            ):
                self._explore = 0.5 * self._explore  # applies from the next input block on
                self._explore_cut = t
        if self.stage == Stage.OPTIMIZE:
            return self._optimize_step(t, x)
        if self.stage == Stage.VALIDATE:
            return self._validate_step(t, x)
        if self.stage in (Stage.IDENTIFIED, Stage.UNVERIFIED):
            return -self.K_final.dot(x)
        return np.zeros(self.m)

    def _breach(self, t, x, xn):
        what = (
            f"|x| = {xn:.3g} left the envelope {self.supervisor.envelope:.3g} "
            f"({self.settings.supervisor.envelope:g} x the largest |x| while stabilizing)"
        )
        if self.stage == Stage.OPTIMIZE:
            what += f" under the gain of phase {self._learner.index}"
            if self._hold > 1:
                # A loop stable at the sample rate can be unstable when the input is held over
                # several samples: retry once from the certified gain, input updated every sample.
                hold, self._hold = self._hold, 1
                self._begin_phase(
                    t,
                    x,
                    self.supervisor.K_safe,
                    f"{what} with the learning input held over {hold} samples; back to the "
                    "certified gain, learning again with the input updated every sample",
                    added=self._phase_added,
                )
                return self._optimize_input(t, x)
            return self._restabilize(t, x, what)
        self._job = None
        self.K_final = self.supervisor.K_safe.copy()
        stage = "validating" if self.stage == Stage.VALIDATE else "the identified model's gain"
        self._log(t, Stage.UNVERIFIED, None, f"{what} while {stage}; back to the certified gain")
        return -self.K_final @ x

    def _restabilize(self, t, x, reason):
        self._job = None  # a pending solve is for the stage being left
        self._restarts += 1
        if self._restarts > self.settings.max_restarts:
            self._log(
                t,
                Stage.FAILED,
                None,
                f"{reason}; gave up after {self.settings.max_restarts} restarts",
            )
            return np.zeros(self.m)
        self._stab.restart(t, x)
        self._log(t, Stage.STABILIZE, None, f"{reason}; back to the certified gain, stabilizing")
        return self._stab.input(t, x)

    # ------------------------------------------------------------------ solves
    def _request(self, solve, apply, t, x, hold):
        """Ask the solver for ``solve()``; hold the current law until ``apply`` is due."""
        self._job = self._solver.submit(solve, apply)
        return self._poll(t, x, hold)

    def _poll(self, t, x, hold):
        """``apply(t, x, answer)`` when the pending solve is due, else ``hold(t, x)``."""
        job = self._job
        if not job.due():
            return hold(t, x)
        self._job = None
        return job.apply(t, x, job.answer())

    # ------------------------------------------------------------------ stabilize
    def _stabilize_step(self, t, x, xn):
        self.supervisor.watch_stabilizing(xn)
        stab = self._stab
        status = stab.step(t, x, self._u_held)
        if status.kind == "failed":
            self._job = None
            self._log(t, Stage.FAILED, None, status.reason)
            return np.zeros(self.m)
        if self._job is not None:
            return self._poll(t, x, stab.input)
        if status.kind == "check":
            return self._request(stab.check(t), self._checked, t, x, stab.input)
        return stab.input(t, x)

    def _checked(self, t, x, status):
        """Act on the certificate check's answer."""
        stab = self._stab
        if status.kind == "failed":
            self._log(t, Stage.FAILED, None, status.reason)
            return np.zeros(self.m)
        if status.kind == "explore":
            stab.explore_on()
            self._log(t, Stage.STABILIZE, None, status.reason)
        if status.kind != "certified":
            return stab.input(t, x)
        K0 = stab.certified_gain.copy()
        if status.data is not None:
            self._early_data.append(status.data)
        self.stabilizing_gain, self.t_stabilized = K0, float(t)
        self.supervisor.K_safe = K0
        self._explore = (stab.explore if stab.exploring else stab.scale_exploration()).copy()
        stab.exploring = False
        self._begin_phase(t, x, K0, status.reason)
        return self._optimize_input(t, x)

    # ------------------------------------------------------------------ optimize
    def _recorder(self) -> WindowRecorder:
        return recorder_for(self.settings, self.n, self.m, self._hold)

    def _begin_phase(self, t, x, K_start, reason, *, added=False, prior=None):
        self._job = None  # a pending solve is for the phase being left
        index = len(self.phases) + 1
        opt = self.settings.optimize
        if prior is None and (self._early_data or self._phase_data):
            prior = WindowData.concatenate(self._early_data + self._phase_data)
        self._learner = PhaseLearner(
            index,
            self.weights[index - 1],
            K_start,
            self._recorder(),
            opt,
            self._min_windows,
            B=self.known_B,
            A=self.known_A,
            shift=self.alpha,
            prior=prior,
        )
        self._learner.start(t, x)
        self._phase_explore[index] = self._explore.copy()  # what the phase starts exploring with
        self._next_decision = 0
        self._t_phase, self._phase_added = float(t), added
        self._log(t, Stage.OPTIMIZE, index, reason)

    def _optimize_input(self, t, x):
        if self._learner.recorder.block_start:
            self._u_block = -self._learner.K_apply.dot(x) + self._explore * self.excitation(t)
        return self._u_block

    def _optimize_step(self, t, x):
        status = self._learner.add(t, x, self._u_held)
        if self._job is not None:
            return self._poll(t, x, self._optimize_input)
        if status is CHECK and self._learner.recorder.n_windows >= self._next_decision:
            # off the sampling path a decision every few windows is enough: the solver
            # thread shares the interpreter with the sampling thread
            self._next_decision = self._learner.recorder.n_windows + self._decide_every
            solve = self._phase_solve(t, self._learner)
            return self._request(solve, self._phase_answer, t, x, self._optimize_input)
        return self._optimize_input(t, x)

    def _phase_solve(self, t, learner):
        """The phase's decision and, when it ends, everything that follows from it, as a
        solve that touches no state of the controller (:meth:`_phase_answer` applies it)."""
        decide = learner.decide()
        t_start, added = self._t_phase, self._phase_added
        phases, phase_data = list(self.phases), list(self._phase_data)
        earlier = list(self._early_data)
        last = learner.index >= len(self.weights)
        told = dict(B=self.known_B, A=self.known_A, shift=self.alpha)

        def solve():
            status = decide()
            if status.result is None:
                return status, None
            record = PhaseRecord(
                learner.index,
                learner.weights,
                learner.K_start,
                status.result,
                t_start,
                float(t),
                status.n_windows,
                status.condition,
                added,
                sum(d.n_windows for d in earlier + phase_data) + status.data.n_windows,
            )
            conclusion = conclude_phase(
                record,
                status.data,
                phases,
                phase_data,
                earlier=earlier,
                last=last,
                settings=self.settings.optimize,
                **told,
            )
            return status, conclusion

        return solve

    def _phase_answer(self, t, x, answer):
        status, concluded = answer
        if status.refused:
            return self._restabilize(t, x, status.refused)
        if concluded is None:
            return self._optimize_input(t, x)
        return self._finish_phase(t, x, status, concluded)

    def _finish_phase(self, t, x, status, concluded: Conclusion):
        res, index = status.result, self._learner.index
        self.phases = concluded.phases
        self._phase_data = concluded.phase_data
        self.baseline = concluded.baseline
        ident = concluded.identification
        if ident is None:
            self._begin_phase(
                t,
                x,
                res.K,
                f"phase {index} done after {res.iterations} iterations; next weights",
                prior=concluded.all_data,
            )
            return self._optimize_input(t, x)
        self._K_last = res.K.copy()
        if not ident.complete or ident.condition > MAX_IDENTIFICATION_CONDITION:
            why = (
                f"rank(H) = {ident.rank} < n^2 = {self.n**2}"
                if not ident.complete
                else f"cond(H) = {ident.condition:.3g} > {MAX_IDENTIFICATION_CONDITION:.0e}"
            )
            if self._add_weight_pair(t, x, why, prior=concluded.all_data):
                return self._optimize_input(t, x)
            if not ident.complete:
                self.identification = ident
                return self._unverified(t, x, f"{why} and no weight pair left to add")
        self.identification = ident
        what = (
            f"identified B from {len(self.phases)} phase(s) (A known)"
            if self.known_A is not None
            else f"identified A{'' if self.known_B is not None else ', B'} from "
            f"{len(self.phases)} phases (rank(H) = {ident.rank}, cond {ident.condition:.3g})"
        )
        rec = self._recorder()
        rec.start(t, x)
        # the gain and exploration of the phase whose windows determined the model best: the
        # fresh estimate rests on the same response to exploration (under the stiff learned
        # gains of the helicopter rig, with the exploration the supervisor had cut, it was
        # 3-17 % off after 2000 windows; on the noisy Harrier the learned gains are the better)
        chosen = self.phases[concluded.informative]
        self._explore = self._phase_explore[chosen.index].copy()
        self._validating = ValidateStage(
            rec,
            max(10, self._min_windows // 2),
            chosen.K_start.copy(),
            tol=self.settings.supervisor.validation_tol,
            max_windows=self.settings.optimize.max_windows,
        )
        self._log(
            t,
            Stage.VALIDATE,
            None,
            f"{what}; validating on fresh data under the gain of phase {chosen.index}",
        )
        return self._validate_input(t, x)

    def _add_weight_pair(self, t, x, why, *, prior=None) -> bool:
        extra = sum(p.added for p in self.phases)
        if extra >= self.settings.max_extra_phases:
            return False
        self.weights.append(extra_weights(self.weights[0], extra))
        self._begin_phase(
            t, x, self._K_last, f"{why}: adding a weight pair", added=True, prior=prior
        )
        return True

    # ------------------------------------------------------------------ validate
    def _validate_input(self, t, x):
        if self._validating.recorder.block_start:  # the exploration only where it is used
            self._u_block = self._validating.input(t, x, self._explore * self.excitation(t))
        return self._u_block

    def _validate_step(self, t, x):
        check = self._validating.add(t, x, self._u_held)
        if self._job is not None:
            return self._poll(t, x, self._validate_input)
        if check:
            solve = self._validation_solve()
            return self._request(solve, self._validated, t, x, self._validate_input)
        return self._validate_input(t, x)

    def _validation_solve(self):
        """Validation of the identified model on the fresh windows, and the final LQR, as a
        solve that touches no state of the controller (:meth:`_validated` applies it)."""
        decide = self._validating.decide()
        ident, base, phases = self.identification, self.baseline, list(self.phases)
        weights, tol = self.weights[0], self.settings.supervisor.validation_tol

        def solve():
            data = decide()
            if data is None:
                return None
            return validate_identified(
                data,
                ident,
                base,
                phases,
                weights,
                tol=tol,
                shift=self.alpha,
                known_A=self.known_A is not None,
            )

        return solve

    def _validated(self, t, x, verdict: Verdict | None):
        if verdict is None:
            return self._validate_input(t, x)
        val = self.validation = verdict.validation
        self.identification, self.model_source = verdict.model, verdict.source
        if not val.passed:
            # more weights give A more equations; with A known they cannot help
            if self.known_A is None and self._add_weight_pair(t, x, val.reason):
                return self._optimize_input(t, x)
            return self._unverified(t, x, val.reason)
        if verdict.error:
            return self._unverified(t, x, verdict.error)
        self.K_identified = self.K_final = verdict.K
        reason = f"{val.reason}; LQR of the identified model for the first weights"
        if self.alpha:
            reason += f" (worst case A + {self.alpha:g} I)"
        self._log(t, Stage.IDENTIFIED, None, reason)
        return -self.K_final @ x

    def _unverified(self, t, x, reason):
        self.K_final = self._K_last
        self._log(t, Stage.UNVERIFIED, None, f"{reason}; keeping the last learned gain")
        return -self.K_final @ x
