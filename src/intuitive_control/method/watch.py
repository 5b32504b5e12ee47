"""The watch after identification: a sequential test that notices a changed plant.

Once a model ``(A_hat, B_hat)`` is verified, the controller applies its LQR gain with a small
persistent exploration of its own (a sum of slow sines) and keeps recording windows. Every
block of windows (``block`` seconds, from ``t_0`` over ``D``) is tested (docs/method.md,
"Watching the identified plant"):

* ``count = 3 (n + m)`` test functions ``phi_k``, ``sin(k pi (t - t_0) / D)`` interpolated
  linearly inside each window, turn ``xdot = A x + B u`` into exact rows
  ``-int phi_k' x = A int phi_k x + B int phi_k u`` of the windows' integrals; the residuals
  ``r_k = -int phi_k' y - A_hat int phi_k y - B_hat int phi_k u`` are the model's misfit and
  noise. Each row is scaled by its white-noise shape ``sqrt(int phi_k'^2)``;
* the noise is not flat over the rows (the model's ``A_hat int phi_k e`` and a process
  disturbance's ``int phi_k dw`` weigh the slow sines more): each row's covariance across
  the states is fitted as ``S_0 + S_1 / k^2`` over the reference blocks (each row counted
  over its blocks less its leverage in the reference's misfit), and the rows are whitened
  by it;
* per state ``i`` the whitened residuals are projected on ``q`` instruments that the noise
  does not enter: the exploration ``d`` and the model's closed-loop response to it, under
  the same test functions. Along them the residuals are ``W theta_i`` plus noise: ``theta``
  is the model's own misfit (``dA``, ``dB`` in the instruments' coordinates), the same in
  every block while the plant stays; a changed plant moves it;
* the first ``calibration`` seconds of blocks are the reference; each later block's
  departure from the reference's weighted least-squares ``theta``, ``E_i`` with the
  reference's own error counted (recursive residuals), makes ``c = sum_i E_i / (n q)``,
  about ``F(n q, dof)`` under the null; a block before which the CUSUM was at zero and whose
  score is below 3 joins the reference (each row's noise at least ``floor^2 |pred_i|^2 / q``
  on clean samples);
* its normal score ``w = Phi^-1(F(c))`` drives Page's CUSUM ``S = max(0, S + w - k)``, which
  signals "plant changed" above ``h = ln(3600 / (block rate)) / (2 k)``: with increments
  ``N(-k, 1)`` under the null, ``E exp(2k (w - k)) = 1``, so each block starts an excursion
  that reaches ``h`` with probability at most ``exp(-2 k h)`` and false alarms come at most
  ``rate`` times per hour.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import partial

import numpy as np

from ..checks import ConfigError
from .excitation import SampledSines, SumOfSines
from .recorder import WindowRecorder
from .reference import zoh_discretize
from .watch_block import WatchState, next_state
from .watch_score import ROWS_PER_INSTRUMENT

__all__ = [
    "WATCH_SINES",
    "IdentifiedModel",
    "Watch",
    "WatchSettings",
    "WatchStage",
    "cusum_threshold",
]

#: Sines per input of the watch's exploration.
WATCH_SINES = 50


@dataclass(frozen=True)
class WatchSettings:
    """The watch after identification (:class:`WatchStage`).

    Parameters
    ----------
    enabled : bool
        Watch the identified model; without it the identified stage applies the LQR gain
        alone and a breach of the envelope ends the run ``unverified``.
    excitation : float
        Exploration while watching, relative to the optimize stage's (its root mean square,
        times each input's scale); 0 explores nothing, and then no block is tested (the
        test's instruments are the exploration; a breach of the envelope is still caught).
    max_frequency : float
        Largest frequency of the watch's exploration in hertz: the test's sines over a block
        weigh the slow part of the input most.
    false_alarm_rate : float
        False alarms per hour of watching that the threshold allows at most (under white
        residuals; see the module docstring).
    block : float
        Seconds of windows per tested block (whole windows, at least one per test function).
    reference : float
        The CUSUM's drift ``k`` in normal scores: it is tuned to blocks whose score rises by
        ``2 k``.
    floor : float
        Relative model error that the statistic counts as its null mean on clean samples
        (rounding and quadrature errors far below it decide nothing).
    calibration : float
        Seconds (whole blocks) after verification that only form the reference: the misfit
        the model shows then is its own, not a change, and later blocks are tested against
        it (:func:`~.watch_score.departure_score`).
    """

    enabled: bool = True
    excitation: float = 0.001
    max_frequency: float = 1.5
    false_alarm_rate: float = 0.01
    block: float = 1.5
    reference: float = 1.0
    floor: float = 3e-3
    calibration: float = 3.0

    def __post_init__(self):
        if not (np.isfinite(self.excitation) and self.excitation >= 0):
            raise ConfigError("watch excitation must be a finite number >= 0")
        if not (np.isfinite(self.max_frequency) and self.max_frequency > 0):
            raise ConfigError("watch max_frequency must be a finite number > 0 Hz")
        if not 0 < self.false_alarm_rate < 3600:
            raise ConfigError("watch false_alarm_rate must lie in (0, 3600) per hour")
        if not self.block > 0:
            raise ConfigError("watch block must be > 0 s")
        if not self.reference > 0:
            raise ConfigError("watch reference must be > 0")
        if not self.floor > 0:
            raise ConfigError("watch floor must be > 0")
        if not self.calibration >= 0:
            raise ConfigError("watch calibration must be >= 0 s")


@dataclass
class IdentifiedModel:
    """One verified model of the run's history.

    Attributes
    ----------
    t : float
        When it was verified.
    A, B : ndarray
        The model.
    K : ndarray
        Its LQR gain, applied while it held.
    source : str
        ``"riccati"`` or ``"integral least squares"`` (see ``HybridController.model_source``).
    t_replaced : float or None
        When the watch found the plant changed (``None`` while it holds).
    reason : str
        Why it was dropped (the watch's evidence), ``""`` while it holds.
    """

    t: float
    A: np.ndarray
    B: np.ndarray
    K: np.ndarray
    source: str
    t_replaced: float | None = None
    reason: str = ""


def cusum_threshold(settings: WatchSettings) -> float:
    """``h`` of the CUSUM for at most ``false_alarm_rate`` false alarms per hour.

    Parameters
    ----------
    settings : WatchSettings
        Block length, drift and rate.
    """
    blocks_per_alarm = 3600.0 / (settings.block * settings.false_alarm_rate)
    return max(math.log(blocks_per_alarm), 0.0) / (2.0 * settings.reference)


class WatchStage:
    """The identified model's gain with a small exploration, and the CUSUM on its residuals.

    Each closed block is tested by :func:`~.watch_block.next_state`, a solve through
    ``solver`` like the stages' others: inline on the sampling path, or off it, its answer
    (the watch's next state) applied when it is due. The decisions are the same in every
    mode; off the sampling path the test is asked for at the sample after the block closed,
    and an alarm comes that many samples later, and as many as the answer takes. A block
    that closes while the one before is still in its test is not tested (nor its response
    carried: the next one starts from the state before).

    Parameters
    ----------
    recorder : WindowRecorder
        A fresh recorder (its hold fixes the input blocks).
    model : IdentifiedModel
        The verified model and its gain.
    exploration : callable
        ``exploration(t)``: the input added to ``-K x`` at the start of each input block.
    settings : WatchSettings
        Block, drift, false-alarm rate and floor.
    signals : SumOfSines, optional
        The exploration's sines (before ``scale``); the test's instruments are they and the
        model's closed-loop response to them (without them no block is tested).
    scale : callable, optional
        ``scale()``: each input's scale of the exploration, as it is when a block closes.
    solver : Solver, optional
        Where the blocks' tests run (inline without one).

    Attributes
    ----------
    state : WatchState
        The CUSUM, the reference and the pooled noise after the last tested block.
    threshold : float
        ``h``.
    """

    def __init__(
        self,
        recorder: WindowRecorder,
        model: IdentifiedModel,
        exploration,
        settings,
        signals=None,
        scale=None,
        solver=None,
    ):
        self.recorder, self.model, self._exploration = recorder, model, exploration
        self.settings, self._signals, self._solver = settings, signals, solver
        self._scale = scale or (lambda: np.ones(model.B.shape[1]))
        n, m = model.B.shape
        self._windows = max(
            ROWS_PER_INSTRUMENT * (n + m), int(round(settings.block / recorder.window))
        )
        self.threshold = cusum_threshold(settings)
        self.state = WatchState()
        self._u = np.zeros(m)
        self._negative_K = -model.K  # the control in one product
        self._loop = zoh_discretize(model.A - model.B @ model.K, model.B, recorder.window)
        self._alarm = ""
        self._next = None  # the test of the block closed at the last sample, to ask for

    #: The CUSUM ``S`` after the last tested block.
    statistic = property(lambda self: self.state.statistic)
    #: Blocks tested (the calibration's included).
    blocks = property(lambda self: self.state.blocks)

    @property
    def testing(self) -> bool:
        """``True`` while a closed block's test is still to be asked for or answered."""
        solver = self._solver
        return self._next is not None or (solver is not None and solver.waiting)

    def start(self, t: float, x: np.ndarray) -> None:
        """Begin watching at the sample ``(t, x)``.

        Parameters
        ----------
        t : float
            Sample time.
        x : ndarray
            Measured state.
        """
        self.recorder.start(t, x)

    def input(self, t: float, x: np.ndarray) -> np.ndarray:
        """``-K x`` plus the exploration, updated at the start of each input block.

        Parameters
        ----------
        t : float
            Sample time.
        x : ndarray
            Measured state.
        """
        if self.recorder.block_start:
            self._u = self._negative_K.dot(x) + self._exploration(t)
        return self._u

    def restart(self, statistic: float = 0.0) -> None:
        """Set the CUSUM to ``statistic`` (after an alarm that is let go on, as a Monte Carlo
        of the false-alarm rate does); the reference and the pooled noise stay.

        Parameters
        ----------
        statistic : float
            The new ``S``.
        """
        self.state = replace(self.state, statistic=float(statistic))

    def _tested(self, t: float, x: np.ndarray, state: WatchState) -> None:
        """Apply a block's answer: the next state, and the alarm if the CUSUM crossed ``h``."""
        self.state = state
        if state.statistic > self.threshold:
            c, w = state.last
            self._alarm = (
                f"plant changed: the CUSUM of the watch's residual scores reached "
                f"{state.statistic:.3g} > threshold {self.threshold:.3g} (at most "
                f"{self.settings.false_alarm_rate:g} false alarms per hour) after "
                f"{state.blocks} blocks; last block F = {c:.3g}, score {w:.3g}"
            )

    def _request(self):
        """The closed block's test, a function of data frozen now."""
        m, scale = self.model, np.asarray(self._scale(), float)
        args = (self.recorder.frozen(), m.A, m.B, *self._loop, self._signals, scale)
        return partial(next_state, *args, self.settings, self.state)

    def step(self, t: float, x: np.ndarray, u_held: np.ndarray) -> tuple[np.ndarray, str]:
        """Record the sample, test a completed block; return the input and, when the plant
        changed, the evidence (else ``""``).

        Off the sampling path the closing sample freezes the block and the next one asks for
        its test, so that neither spends more than one of the two on it.

        Parameters
        ----------
        t : float
            Sample time.
        x : ndarray
            Measured state.
        u_held : ndarray
            The input that acted since the last sample.
        """
        rec, solver, u = self.recorder, self._solver, None
        if rec.add(t, x, u_held) and rec.n_windows >= self._windows:
            request = self._request() if self._signals is not None and not self.testing else None
            rec.start(t, x)  # the next block begins where this one closed
            if request is not None and solver is None:
                self._tested(t, x, request())
            elif request is not None and solver.mode == "inline":
                u = solver.request(request, self._tested, t, x, _nothing)
            else:  # asked for at the next sample (none while the last block is in its test)
                self._next = request
        elif self._next is not None:
            request, self._next = self._next, None
            u = solver.request(request, self._tested, t, x, _nothing)
        elif solver is not None and solver.waiting:
            u = solver.poll(t, x, _nothing)
        alarm, self._alarm = self._alarm, ""
        return (self.input(t, x) if u is None else u), alarm


def _nothing(t, x) -> None:
    """The law held while a block is in its test: the watch's own (``None``)."""
    return None


class Watch:
    """Every verified model of a run, and the watch on the one that holds.

    Parameters
    ----------
    settings : WatchSettings
        The watch's settings.
    linear : bool
        The plant is modelled by ``(A, B)`` alone (no Lipschitz perturbation, no known
        gyroscopic ``A``), so residuals of a right model are noise: only then is it watched.
    sample_interval : float
        Seconds between samples.
    solver : Solver, optional
        Where the blocks' tests run (:class:`WatchStage`; inline without one).

    Attributes
    ----------
    models : list of IdentifiedModel
        Every verified model, in order.
    stage : WatchStage or None
        The watch on the last model, while it holds.
    """

    def __init__(
        self, settings: WatchSettings, *, linear: bool, sample_interval: float, solver=None
    ):
        self.settings, self._linear, self._h = settings, linear, sample_interval
        self._solver = solver
        self.models: list[IdentifiedModel] = []
        self.stage: WatchStage | None = None

    @classmethod
    def of(cls, settings, solver, *, linear: bool) -> Watch:
        """The watch of a controller.

        Parameters
        ----------
        settings : ControllerSettings
            The controller's settings (its ``watch`` and ``sample_rate``).
        solver : Solver
            The controller's solver, which runs the blocks' tests.
        linear : bool
            The plant is modelled by ``(A, B)`` alone.
        """
        return cls(
            settings.watch, linear=linear, sample_interval=1 / settings.sample_rate, solver=solver
        )

    def verified(self, t, x, ident, K, source, recorder, scale, excitation) -> np.ndarray:
        """Record a verified model and begin watching it; return the input at ``(t, x)``.

        Parameters
        ----------
        t : float
            Sample time.
        x : ndarray
            Measured state.
        ident : Identification
            The model (its ``A`` and ``B``).
        K : ndarray
            Its LQR gain.
        source : str
            Where the model comes from.
        recorder : WindowRecorder
            A fresh recorder for the watch.
        scale : callable
            ``scale()``: each input's exploration scale of the optimize stage, as it is when
            asked (the supervisor may halve it).
        excitation : SumOfSines or SampledSines
            The optimize stage's sum of sines: the watch explores with :data:`WATCH_SINES`
            sines of the same seed and root mean square times ``settings.excitation``, their
            frequencies within ``settings.max_frequency``.
        """
        model = IdentifiedModel(float(t), ident.A, ident.B, K, source)
        self.models.append(model)
        if not (self.settings.enabled and self._linear):
            return -K @ x
        sines = getattr(excitation, "sines", excitation)
        own = SumOfSines(
            sines.n_channels,
            amplitude=self.settings.excitation * sines.rms / math.sqrt(WATCH_SINES / 2),
            n_sines=WATCH_SINES,
            max_frequency=self.settings.max_frequency,
            seed=sines.seed,
        )
        signal = SampledSines(own, 1.0 / self._h)
        self.stage = WatchStage(
            recorder,
            model,
            lambda s: scale() * signal(s),
            self.settings,
            own,
            scale,
            self._solver,
        )
        self.stage.start(t, x)
        return self.stage.input(t, x)

    def changed(self, t: float, reason: str) -> np.ndarray:
        """Close the watched model (the plant changed); return its gain.

        Parameters
        ----------
        t : float
            Sample time.
        reason : str
            The evidence.
        """
        model, self.stage = self.stage.model, None
        model.t_replaced, model.reason = float(t), reason
        return model.K
