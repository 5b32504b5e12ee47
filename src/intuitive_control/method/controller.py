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

The controller screens the samples, clips and delays the inputs, keeps the log and shows what
was learned; which stage follows which is :class:`~.sequence.StageSequence`, the optimize
phases :class:`~.phases.OptimizeStage`.

A controller for unknown A and B is built from what the user may know: the reference model,
``sgn(L*)``, the weights and the settings -- never the plant's matrices.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import replace
from operator import attrgetter

import numpy as np

from ..checks import ConfigError, as_matrix, check_input_limits
from .excitation import SampledSines, SumOfSines
from .handoff import StabilizeStage
from .recorder import WindowRecorder
from .reference import ReferenceModel
from .sequence import StageSequence
from .settings import ControllerSettings, weight_pairs
from .solver import Solver
from .stabilize import MRAC
from .stages import FINAL_STAGES, PhaseRecord, Stage, StageEvent
from .supervisor import Supervisor
from .timescale import TimeScale

__all__ = ["FINAL_STAGES", "Stage", "StageEvent", "PhaseRecord", "HybridController"]


class HybridController:
    """Stabilize, optimize and identify an unknown linear plant from sampled states.

    Parameters
    ----------
    reference : ReferenceModel
        Reference model of the MRAC stage (``Bm`` required when ``B`` is not given).
    weights : sequence of WeightPair or (Q, R)
        One pair per optimize phase, in order.
    settings : ControllerSettings, optional
        Tuning; defaults work on plants of different scales, and those of its
        ``time_scaled`` list follow the reference model's time scale (:attr:`time_scale`).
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
        self.time_scale = TimeScale.of(settings or ControllerSettings(), reference.Am)
        self.settings = s = self.time_scale.settings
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
        if any(max(pair) >= n for pair in s.derivatives):
            raise ConfigError(f"settings.derivatives name a state beyond the {n} states")
        self.input_limits = lim = (
            None if input_limits is None else check_input_limits(input_limits, "input_limits", m)
        )
        self._u_low, self._u_high = (None, None) if lim is None else lim.T.copy()
        pairs = weight_pairs(weights, n, m)
        self.reference = reference
        mrac = MRAC(
            reference,
            adapt,
            s.stabilize,
            sample_rate=s.sample_rate,
            reference_input=reference_input,
        )
        ex = s.excitation
        self.excitation = SumOfSines(
            m,
            amplitude=1.0 if ex.amplitude is None else ex.amplitude,
            n_sines=ex.n_sines,
            max_frequency=ex.max_frequency,
            seed=ex.seed,
        )
        self._stab = StabilizeStage(
            mrac,
            SampledSines(self.excitation, s.sample_rate),
            s,
            pairs[0],
            self.n_unknowns,
            B=self.known_B,
            shift=self.alpha,
        )
        self.certificates = self._stab.certificates
        self.supervisor = Supervisor(s.supervisor, m)
        self.stage = Stage.STABILIZE
        self.events: list[StageEvent] = []
        self._t = None
        self._gap = False
        self._delay = s.input_delay
        self._u = np.zeros(m)  # the input returned at the last sample
        self._u_before = np.zeros(m)  # the one returned at the sample before
        self._u_held = self._u  # the input that acted since the last sample
        self._solver = Solver(s.solves, max(1, int(round(s.solve_delay * s.sample_rate))))
        self._sequence = StageSequence(
            s,
            pairs,
            self._stab,
            self.supervisor,
            self._solver,
            B=self.known_B,
            A=self.known_A,
            shift=self.alpha,
            log=self._log,
        )

    # ------------------------------------------------------------------ interface
    def reset(self, *, solves: str | None = None) -> None:
        """Forget every sample: back to the state right after construction.

        The settings, the weights as given (not those added since) and the listeners are kept;
        the excitation starts its seeded sequence again, so a reset controller repeats a run.

        Parameters
        ----------
        solves : str, optional
            Run the heavy solves in this mode from now on
            (:data:`~intuitive_control.method.solver.SOLVE_MODES`).
        """
        if solves is not None:
            given = self._arguments["settings"] or ControllerSettings()  # not time-scaled
            self._arguments["settings"] = replace(given, solves=solves)
        listeners = self._listeners
        self._solver.close()
        self.__init__(**self._arguments)
        self._listeners = listeners

    def close(self) -> None:
        """Stop the solver's worker (also on leaving ``with controller:``)."""
        self._solver.close()

    def __enter__(self) -> HybridController:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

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
        return _gain_in(self.stage, self._sequence, self._stab, (self.m, self.n))

    # what the stages concluded (read only)
    #: The weight pairs (:class:`WeightPair`) of the phases, those added since included.
    weights = property(attrgetter("_sequence.optimize.weights"))
    #: What each ended optimize phase learned (:class:`PhaseRecord`), in order.
    phases = property(attrgetter("_sequence.optimize.phases"))
    #: Direct integral least squares of ``[A B]`` on the windows of every phase
    #: (:func:`~intuitive_control.method.estimate.integral_least_squares`), reported beside
    #: the model identified from the learned ``P_i``.
    baseline = property(attrgetter("_sequence.optimize.baseline"))
    #: Where the identified model comes from: ``"riccati"`` (the learned ``P_i``, the
    #: method's own) or ``"integral least squares"`` (the baseline, when only it passed
    #: validation).
    model_source = property(attrgetter("_sequence.model_source"))
    #: The identified model (:class:`~.identify.Identification`).
    identification = property(attrgetter("_sequence.identification"))
    #: The identified model's check on fresh windows (:class:`~.validate.Validation`).
    validation = property(attrgetter("_sequence.validation"))
    #: The LQR gain of the verified model for the first weights.
    K_identified = property(attrgetter("_sequence.K_identified"))
    #: Every verified model of the run (:class:`~.watch.IdentifiedModel`), in order: a watch
    #: that finds the plant changed closes one and learns the next.
    models = property(attrgetter("_sequence.watch.models"))
    #: The gain applied once the run is final.
    K_final = property(attrgetter("_sequence.K_final"))
    #: The certified gain handed on last (``None`` before the first hand-off).
    stabilizing_gain = property(attrgetter("_sequence.stabilizing_gain"))
    #: When it was handed on.
    t_stabilized = property(attrgetter("_sequence.t_stabilized"))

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
        t_last, sup = self._t, self.supervisor
        if t_last is not None and not t > t_last:
            raise ValueError(f"sample times must increase (got {t} after {self._t})")
        u_held = self._u_held = self._u_before if self._delay else self._u
        xn = math.hypot(*x.tolist())  # |x| at a fifth of np.linalg.norm's cost
        if xn < sup.limit and t_last is not None and not self._gap:  # nearly every sample
            sup.accept(x)
            u = self._sequence.step(self.stage, t, x, xn, u_held)
            self._t = t
        else:
            u = self._unusual(t, x, xn)
        if self._u_low is not None:
            u = np.minimum(np.maximum(u, self._u_low), self._u_high)
        self._u_before, self._u = self._u, u
        return u.copy()

    def _unusual(self, t, x, xn):
        """The input at an unusable sample, the first, or the first after unusable ones."""
        bad = self.supervisor.screen(x, xn)
        if bad and self.stage != Stage.FAILED:
            u = self._bad_sample(t, bad)
        elif self._t is None:
            self.supervisor.accept(x)
            self._stab.restart(t, x)
            why = "start: adapting the gain (MRAC)" + self.time_scale.note
            self._log(t, Stage.STABILIZE, None, why)
            u = self._stab.input(t, x)
        else:
            self.supervisor.accept(x)
            if self._gap:  # windows spanning unusable samples are dropped
                self._gap = False
                _recorder_in(self.stage, self._sequence, self._stab).reopen(t, x)
            u = self._sequence.step(self.stage, t, x, xn, self._u_held)
        if not (bad and self._t is None):  # time starts with the first usable sample
            self._t = t
        return u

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
            optimizing = self.stage == Stage.OPTIMIZE
            phase = self._sequence.optimize.learner.index if optimizing else None
            self._log(t, self.stage, phase, f"unusable sample ({reason}); holding a safe input")
        return self.supervisor.safe_input()


def _gain_in(stage: Stage, sequence: StageSequence, stab: StabilizeStage, shape) -> np.ndarray:
    """A copy of the gain that ``stage`` applies (NaN in ``failed``)."""
    if stage == Stage.STABILIZE:
        return stab.mrac.K.copy()
    if stage == Stage.OPTIMIZE:
        return sequence.optimize.learner.K_apply.copy()
    if stage == Stage.VALIDATE:
        return sequence.validating.K.copy()
    if stage == Stage.IDENTIFIED or stage == Stage.UNVERIFIED:
        return sequence.K_final.copy()
    return np.full(shape, np.nan)


def _recorder_in(stage: Stage, sequence: StageSequence, stab: StabilizeStage) -> WindowRecorder:
    """The recorder that the samples of ``stage`` go to."""
    if stage == Stage.OPTIMIZE:
        return sequence.optimize.learner.recorder
    if stage == Stage.VALIDATE:
        return sequence.validating.recorder
    if stage == Stage.IDENTIFIED and sequence.watch.stage is not None:
        return sequence.watch.stage.recorder
    return stab.recorder
