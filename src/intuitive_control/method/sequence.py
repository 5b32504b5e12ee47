"""Which stage follows which: the transitions of the hybrid controller's stages.

:class:`~.controller.HybridController` screens every sample and hands the usable ones to its
:class:`StageSequence`, which runs the stage the controller is in: MRAC until its gain is
certified (:class:`~.handoff.StabilizeStage`), the optimize phases
(:class:`~.phases.OptimizeStage`), the fresh windows that validate the identified model
(:class:`~.validate_stage.ValidateStage`) and the final gain -- the LQR of the verified model
(``identified``), watched on fresh windows (:class:`~.watch.WatchStage`), or the last learned
gain (``unverified``). A watch that finds the plant changed learns again from the model's gain
(after stabilizing, when the change drove the state out of the envelope). The heavy decisions
are solves (:mod:`~intuitive_control.method.conclude`) whose answers are applied at a later
sample. A state beyond the supervisor's envelope drops back to the certified gain; a phase
that refuses a gain, back to stabilizing.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

import numpy as np

from .conclude import Conclusion, Verdict, validation_solve
from .handoff import StabilizeStage
from .identify import Identification
from .phases import OptimizeStage
from .settings import ControllerSettings, WeightPair
from .solver import Solver
from .stages import Stage
from .supervisor import Supervisor
from .validate import Validation, first_check
from .validate_stage import ValidateStage
from .watch import Watch

__all__ = ["MAX_SOLVE_FAILURES", "StageSequence"]

#: Failed solves in a row (a worker process that died, raised or took too long) after which
#: the controller stops learning: ``unverified`` under the last certified gain (``failed``
#: before any).
MAX_SOLVE_FAILURES = 3


class StageSequence:
    """The stages of one controller from its first sample on, and what they concluded.

    Parameters
    ----------
    settings : ControllerSettings
        The controller's settings.
    weights : list of WeightPair
        One pair per optimize phase, in order.
    stabilize : StabilizeStage
        The stabilize stage (its exploration signal serves every later stage).
    supervisor : Supervisor
        Its envelope bounds every stage after the hand-off; its certified gain is the way back.
    solver : Solver
        Runs the heavy solves, one at a time.
    B : ndarray, optional
        The known input matrix.
    A : ndarray, optional
        The known state matrix.
    shift : float
        The phases learn the LQR of ``(A + shift I, B)``.
    log : callable
        ``log(t, stage, phase, reason)``: enter ``stage`` (or note an event in it).

    Attributes
    ----------
    optimize : OptimizeStage
        The optimize phases and what they learned.
    validating : ValidateStage or None
        The collection of fresh windows, once a model is identified.
    watch : Watch
        Every verified model of the run, and the watch on the one that holds.
    """

    def __init__(
        self,
        settings: ControllerSettings,
        weights: list[WeightPair],
        stabilize: StabilizeStage,
        supervisor: Supervisor,
        solver: Solver,
        *,
        B: np.ndarray | None = None,
        A: np.ndarray | None = None,
        shift: float = 0.0,
        log: Callable,
    ):
        self.settings, self.stabilize, self.supervisor = settings, stabilize, supervisor
        self._solver, self._log = solver, log
        self.m = stabilize.m
        self._B, self._A, self._shift = B, A, shift
        self._pairs = list(weights)
        self._new_optimize = partial(
            OptimizeStage,
            settings=settings,
            excitation=stabilize.excitation,
            solver=solver,
            n=stabilize.n,
            m=stabilize.m,
            B=B,
            A=A,
            shift=shift,
            log=log,
        )
        self.optimize = self._new_optimize(weights=weights)
        self.validating: ValidateStage | None = None
        self.watch = Watch.of(settings, solver, linear=not shift and A is None)
        self.stabilizing_gain: np.ndarray | None = None
        self.t_stabilized: float | None = None
        self.model_source = "riccati"
        self.identification: Identification | None = None
        self.validation: Validation | None = None
        self.K_identified: np.ndarray | None = None
        self.K_final: np.ndarray | None = None
        self._restarts = 0
        self._explore_cut = -np.inf
        self._stage = Stage.STABILIZE
        self._failures = 0  # failed solves in a row
        solver.on_failure = self._solve_failed

    def step(
        self, stage: Stage, t: float, x: np.ndarray, xn: float, u_held: np.ndarray
    ) -> np.ndarray:
        """The input at the sample ``(t, x)`` of ``stage``.

        Parameters
        ----------
        stage : Stage
            The controller's stage.
        t : float
            Sample time.
        x : ndarray
            Measured state.
        xn : float
            Its norm.
        u_held : ndarray
            The input that acted since the last sample.
        """
        self._stage = stage
        if stage == Stage.STABILIZE:
            return self._stabilize_step(t, x, xn, u_held)
        if stage == Stage.FAILED:
            return np.zeros(self.m)
        sup = self.supervisor
        if stage != Stage.UNVERIFIED and xn > sup.explore_limit:  # explore_limit < envelope
            if sup.breached(xn):
                return self._breach(stage, t, x, xn)
            if t >= self._explore_cut + self.settings.optimize.window:
                # applies from the next input block on
                self.optimize.explore = 0.5 * self.optimize.explore
                self._explore_cut = t
        if stage == Stage.OPTIMIZE:
            return self.optimize.step(t, x, u_held, self._phase_answer)
        if stage == Stage.VALIDATE:
            return self._validate_step(t, x, u_held)
        if self.watch.stage is not None:
            u, changed = self.watch.stage.step(t, x, u_held)
            return self._plant_changed(t, x, changed) if changed else u
        return -self.K_final.dot(x)

    def _plant_changed(self, t, x, reason, *, breach=False):
        """Drop the watched model; learn again from its gain, or after stabilizing."""
        K = self.watch.changed(t, reason)
        explore = self.optimize.explore
        self.optimize = self._new_optimize(weights=list(self._pairs))  # old windows are stale
        self.optimize.explore = explore.copy()
        if breach:
            return self._restabilize(t, x, reason)
        self._log(t, Stage.IDENTIFIED, None, reason)
        self.optimize.begin(t, x, K, "learning again from the identified model's gain")
        return self.optimize.input(t, x)

    def _breach(self, stage, t, x, xn):
        what = _left_envelope(xn, self.supervisor, self.settings)
        if self.watch.stage is not None:
            return self._plant_changed(t, x, f"plant changed: {what}", breach=True)
        if stage == Stage.OPTIMIZE:
            what += f" under the gain of phase {self.optimize.learner.index}"
            if self.optimize.unhold(t, x, self.supervisor.K_safe, what):
                return self.optimize.input(t, x)
            return self._restabilize(t, x, what)
        self._solver.cancel()
        self.K_final = self.supervisor.K_safe.copy()
        where = "validating" if stage == Stage.VALIDATE else "the identified model's gain"
        self._log(t, Stage.UNVERIFIED, None, f"{what} while {where}; back to the certified gain")
        return -self.K_final @ x

    def _restabilize(self, t, x, reason):
        self._solver.cancel()  # a pending solve is for the stage being left
        self._restarts += 1
        if self._restarts > self.settings.max_restarts:
            n = self.settings.max_restarts
            self._log(t, Stage.FAILED, None, f"{reason}; gave up after {n} restarts")
            return np.zeros(self.m)
        self.stabilize.restart(t, x)
        self._log(t, Stage.STABILIZE, None, f"{reason}; back to the certified gain, stabilizing")
        return self.stabilize.input(t, x)

    def _solve_failed(self, t, x, why, hold):
        """A solve gave no answer (its worker process died, raised or took too long): an
        event; the stage asks again when its next decision is due, a phase from the last
        certified gain, until :data:`MAX_SOLVE_FAILURES` in a row end the learning."""
        self._failures += 1
        K_safe = self.supervisor.K_safe
        if self._failures >= MAX_SOLVE_FAILURES:
            what = f"{why}; {self._failures} solves in a row gave no answer"
            if K_safe is None:
                self._log(t, Stage.FAILED, None, f"{what} before any gain was certified")
                return np.zeros(self.m)
            self.K_final = K_safe.copy()
            self._log(t, Stage.UNVERIFIED, None, f"{what}; holding the last certified gain")
            return -self.K_final @ x
        if self._stage == Stage.OPTIMIZE:
            why = f"a solve of phase {self.optimize.learner.index} gave no answer ({why})"
            self.optimize.again(t, x, K_safe, f"{why}; the phase again from the certified gain")
            return self.optimize.input(t, x)
        self._log(t, self._stage, None, f"a solve gave no answer ({why}); asking again")
        return hold(t, x)

    # ------------------------------------------------------------------ stabilize
    def _stabilize_step(self, t, x, xn, u_held):
        self.supervisor.watch_stabilizing(xn)
        stab = self.stabilize
        status = stab.step(t, x, u_held, xn)
        kind = status.kind
        if kind == "go on" and not self._solver.waiting:  # nearly every sample
            return stab.input(t, x)
        if kind in ("failed", "restart"):
            self._solver.cancel()
            failed = status.kind == "failed"
            self._log(t, Stage.FAILED if failed else Stage.STABILIZE, None, status.reason)
            if failed:
                return np.zeros(self.m)
        if self._solver.waiting:
            return self._solver.poll(t, x, stab.input)
        if status.kind == "check":
            check = stab.check(t, x, self.supervisor.envelope)
            return self._solver.request(check, self._checked, t, x, stab.input)
        return stab.input(t, x)

    def _checked(self, t, x, answer):
        """Act on the certificate check's answer: hand the certified gain on."""
        stab, self._failures = self.stabilize, 0
        status = stab.checked(answer)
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
            self.optimize.early_data.append(status.data)
        self.stabilizing_gain, self.t_stabilized = K0, float(t)
        self.supervisor.K_safe = K0
        self.optimize.explore = (
            stab.explore if stab.exploring else stab.scale_exploration()
        ).copy()
        stab.exploring = False
        self.optimize.begin(t, x, K0, status.reason)
        return self.optimize.input(t, x)

    # ------------------------------------------------------------------ optimize
    def _phase_answer(self, t, x, answer):
        (status, concluded), self._failures = answer, 0
        self.optimize.learner.decided(status)
        if status.refused:
            return self._restabilize(t, x, status.refused)
        if concluded is None:
            return self.optimize.input(t, x)
        why = self.optimize.finish(t, x, status, concluded)
        if why is None:
            return self.optimize.input(t, x)
        self.identification = concluded.identification
        if why:
            return self._unverified(t, x, why)
        return self._validate(t, x, concluded)

    # ------------------------------------------------------------------ validate
    def _validate(self, t, x, concluded: Conclusion):
        what = _identified(concluded.identification, len(self.optimize.phases), self._A, self._B)
        self.validating, chosen = _validation_stage(self.optimize, concluded, self.settings, t, x)
        why = f"{what}; validating on fresh data under the gain of phase {chosen}"
        self._log(t, Stage.VALIDATE, None, why)
        return self._validate_input(t, x)

    def _validate_input(self, t, x):
        if self.validating.recorder.block_start:  # the exploration only where it is used
            explore = self.optimize.explore * self.stabilize.excitation(t)
            self._u_block = self.validating.input(t, x, explore)
        return self._u_block

    def _validate_step(self, t, x, u_held):
        check = self.validating.add(t, x, u_held)
        if self._solver.waiting:
            return self._solver.poll(t, x, self._validate_input)
        if check:
            solve = validation_solve(
                self.validating,
                self.identification,
                self.optimize.baseline,
                self.optimize.phases,
                self.optimize.weights[0],
                tol=self.settings.supervisor.validation_tol,
                shift=self._shift,
                known_A=self._A is not None,
            )
            return self._solver.request(solve, self._validated, t, x, self._validate_input)
        return self._validate_input(t, x)

    def _validated(self, t, x, answer: tuple[Verdict | None, int]):
        (verdict, next_check), self._failures = answer, 0
        self.validating.decided(next_check)
        if verdict is None:
            return self._validate_input(t, x)
        val = self.validation = verdict.validation
        self.identification, self.model_source = verdict.model, verdict.source
        if not val.passed:
            # more weights give A more equations; with A known they cannot help
            if self._A is None and self.optimize.add_weight_pair(t, x, val.reason):
                return self.optimize.input(t, x)
            return self._unverified(t, x, val.reason)
        if verdict.error:
            return self._unverified(t, x, verdict.error)
        self.K_identified = self.K_final = verdict.K
        reason = f"{val.reason}; LQR of the identified model for the first weights"
        if self._shift:
            reason += f" (worst case A + {self._shift:g} I)"
        self._log(t, Stage.IDENTIFIED, None, reason)
        opt, watched = self.optimize, (self.identification, self.K_final, self.model_source)
        watched += (opt.recorder(solved=False), lambda: opt.explore, opt.excitation)
        return self.watch.verified(t, x, *watched)  # the scale read later: halved as it is

    def _unverified(self, t, x, reason):
        self.K_final = self.optimize.K_last
        self._log(t, Stage.UNVERIFIED, None, f"{reason}; keeping the last learned gain")
        return -self.K_final @ x


def _relative_se(ident) -> float:
    """The larger of ``||se_A||_F / ||A||_F`` and ``||se_B||_F / ||B||_F`` (0 when unknown)."""
    out = 0.0
    for M, se in ((ident.A, ident.se_A), (ident.B, ident.se_B)):
        norm = float(np.linalg.norm(M))
        if se is not None and norm > 0 and np.all(np.isfinite(se)):
            out = max(out, float(np.linalg.norm(se)) / norm)
    return out


def _identified(ident: Identification, n_phases: int, A, B) -> str:
    """What was identified, for the event that starts validation."""
    if A is not None:
        return f"identified B from {n_phases} phase(s) (A known)"
    return (
        f"identified A{'' if B is not None else ', B'} from {n_phases} phases "
        f"(rank(H) = {ident.rank}, cond {ident.condition:.3g})"
    )


def _left_envelope(xn: float, supervisor: Supervisor, settings: ControllerSettings) -> str:
    """The event of a state beyond the supervisor's envelope."""
    return (
        f"|x| = {xn:.3g} left the envelope {supervisor.envelope:.3g} "
        f"({settings.supervisor.envelope:g} x the largest |x| while stabilizing)"
    )


def _validation_stage(
    optimize: OptimizeStage, concluded: Conclusion, settings: ControllerSettings, t, x
) -> tuple[ValidateStage, int]:
    """The collection of fresh windows that validates ``concluded``'s model, started at
    ``(t, x)``, and the phase whose gain and exploration it records under."""
    rec = optimize.recorder()
    rec.start(t, x)
    # the gain and exploration of the phase whose windows determined the model best: the
    # fresh estimate rests on the same response to exploration (under the stiff learned
    # gains of the helicopter rig, with the exploration the supervisor had cut, it was
    # 3-17 % off after 2000 windows; on the noisy Harrier the learned gains are the better)
    chosen = optimize.phases[concluded.informative]
    optimize.restore_exploration(chosen.index)
    m, n = chosen.K_start.shape
    stage = ValidateStage(
        rec,
        first_check(n, m, optimize.min_windows, settings.optimize.min_windows),
        chosen.K_start.copy(),
        tol=settings.supervisor.validation_tol,
        max_windows=settings.optimize.max_windows,
        model_se=_relative_se(concluded.identification),
    )
    return stage, chosen.index
