"""The watch after identification: a sequential test that notices a changed plant.

Once a model ``(A_hat, B_hat)`` is verified, the controller applies its LQR gain with a small
persistent exploration of its own (a sum of slow sines) and keeps recording windows. Every
block of windows (``block`` seconds, from ``t_0`` over ``D``) is tested (docs/method.md,
"Watching the identified plant"):

* ``count = 2 (n + m)`` test functions ``phi_k``, ``sin(k pi (t - t_0) / D)`` interpolated
  linearly inside each window, turn ``xdot = A x + B u`` into exact rows
  ``-int phi_k' x = A int phi_k x + B int phi_k u`` of the windows' integrals; the residuals
  ``r_k = -int phi_k' y - A_hat int phi_k y - B_hat int phi_k u`` are noise while the model is
  right. Each row is scaled by its noise shape ``sqrt(int phi_k'^2)``: white measurement noise
  then gives every row of a state the same variance, independent between rows;
* per state ``i`` the residuals are projected on ``q`` instruments that the noise does not
  enter: the exploration ``d`` and the model's closed-loop response to it, under the same
  test functions. A changed plant puts ``dA int phi x + dB int phi u`` into the residuals,
  which correlates with the exploration; the noise (and the feedback's echo of it in ``u``
  and ``x``) does not. ``E_i`` is the explained energy, the rest ``RSS_i`` (``count - q``
  degrees of freedom) estimates the noise per row;
* ``c = sum_i E_i / s_i^2 / (n q)`` with ``s_i^2`` the pooled ``RSS_i / dof`` of the earlier
  blocks that looked unchanged (at least ``floor^2 |pred_i|^2 / q`` on clean samples), plus
  the misfit the calibration found: under the null ``c`` is at most as heavy-tailed as
  ``F(n q, dof)``;
* its normal score ``w = Phi^-1(F(c))`` drives Page's CUSUM ``S = max(0, S + w - k)``, which
  signals "plant changed" above ``h = ln(3600 / (block rate)) / (2 k)``: with increments
  ``N(-k, 1)`` under the null, ``E exp(2k (w - k)) = 1``, so each block starts an excursion
  that reaches ``h`` with probability at most ``exp(-2 k h)`` and false alarms come at most
  ``rate`` times per hour.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..checks import ConfigError
from .excitation import SampledSines, SumOfSines
from .recorder import WindowRecorder
from .reference import zoh_discretize
from .watch_score import ROWS_PER_INSTRUMENT, block_score
from .windows import WindowData

__all__ = [
    "CALIBRATION_MARGIN",
    "PULSE_ENTRIES",
    "WATCH_SINES",
    "IdentifiedModel",
    "Watch",
    "WatchSettings",
    "WatchStage",
    "cusum_threshold",
]

#: Factor on the explained energy beyond noise of the calibration blocks (a misfit the
#: verified model already has: a plant that no linear model fits exactly, or the error of a
#: model learned from noisy samples): the misfit may grow twofold before a block scores its
#: null mean.
CALIBRATION_MARGIN = 4.0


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
        Seconds (whole blocks) after verification that only calibrate: a misfit the model
        already shows then is the plant's, not a change (:data:`CALIBRATION_MARGIN`).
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


#: Largest matrix of pulse responses a block's instruments are computed with at once.
PULSE_ENTRIES = 1_000_000


def _pulse_responses(F: np.ndarray, G: np.ndarray, L: int) -> tuple:
    """``F^j`` for ``j`` = 0 to ``L``, and the matrix that maps ``L`` inputs ``d_i`` to the
    states ``sum_{i<j} F^(j-1-i) G d_i`` at ``j`` = 0 to ``L``."""
    n, m = G.shape
    powers = [np.eye(n)]
    for _ in range(L):
        powers.append(F @ powers[-1])
    powers = np.array(powers)
    lag = np.arange(L + 1)[:, None] - 1 - np.arange(L)[None, :]
    pulse = (powers[np.maximum(lag, 0)] @ G) * (lag >= 0)[..., None, None]
    return powers, pulse.transpose(0, 2, 1, 3).reshape((L + 1) * n, L * m)


def _sines_at(sines: SumOfSines, ts: np.ndarray) -> np.ndarray:
    """``sines`` at an array of times, shape ``(len, n_channels)``."""
    return sines.amplitude * np.sin(sines.omega * ts[:, None, None]).sum(axis=-1)


class WatchStage:
    """The identified model's gain with a small exploration, and the CUSUM on its residuals.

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
    instrument : callable, optional
        ``instrument(times)``: at an array of times, the exploration and a placebo of the same
        spectrum that is never applied, shape ``(len, 2 m)``; the test's instruments are the
        first and the model's closed-loop response to it, the placebos the same of the
        second (without one, a block determines nothing).

    Attributes
    ----------
    statistic : float
        The CUSUM ``S`` after the last block.
    threshold : float
        ``h``.
    blocks : int
        Blocks tested (the calibration's included).
    misfit : ndarray or None
        Each state's misfit energy per instrument found while calibrating (zero where the
        model fit within its noise), added to the noise of later blocks.
    """

    def __init__(
        self,
        recorder: WindowRecorder,
        model: IdentifiedModel,
        exploration,
        settings,
        instrument=None,
    ):
        self.recorder, self.model, self._exploration = recorder, model, exploration
        self.settings, self._instrument = settings, instrument
        n, m = model.B.shape
        self._count = ROWS_PER_INSTRUMENT * (n + m)
        self._windows = max(self._count, int(round(settings.block / recorder.window)))
        self.statistic, self.threshold = 0.0, cusum_threshold(settings)
        self.blocks = 0
        self._calibrating = int(np.ceil(settings.calibration / settings.block - 1e-9))
        self.misfit: np.ndarray | None = None
        self._calibration: list = []
        self._pooled: tuple | None = None  # residual sums of squares beyond the instruments
        self._u = np.zeros(m)
        self._negative_K = -model.K  # the control in one product
        F, G = zoh_discretize(model.A - model.B @ model.K, model.B, recorder.window)
        self._response = F, G, np.zeros((n, 2))  # the model's response to both signals
        self._powers: tuple | None = None  # F^j and F^j G over a block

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

    def _instruments(self, data: WindowData) -> tuple[np.ndarray, np.ndarray]:
        """Per window, the exploration and the model's closed-loop response to it, at the
        window's middle: signals the noise does not enter; and the same of the placebo
        exploration, which the plant never sees (:func:`block_score`)."""
        n, m = self.model.B.shape
        if self._instrument is None:
            return np.zeros((data.n_windows, m + n)), np.zeros((data.n_windows, m + n))
        both = self._instrument(data.t0 + 0.5 * data.duration)
        F, G, z0 = self._response
        L = both.shape[0]
        if (L + 1) * n * L * m > PULSE_ENTRIES:  # long blocks: the recursion itself
            z = np.empty((L + 1, n, 2))
            z[0] = z0
            for j, dj in enumerate(both):
                z[j + 1] = F @ z[j] + G @ dj.reshape(2, m).T
        else:
            if self._powers is None or self._powers[0].shape[0] != L + 1:
                self._powers = _pulse_responses(F, G, L)
            # z_j = F^j z_0 + sum_{i<j} F^(j-1-i) G d_i, every window's start and the end
            powers, pulse = self._powers
            d2 = both.reshape(L, 2, m).transpose(0, 2, 1).reshape(L * m, 2)
            z = powers @ z0 + (pulse @ d2).reshape(L + 1, n, 2)
        self._response = F, G, z[-1]
        mid = 0.5 * (z[:-1] + z[1:])
        return np.hstack([both[:, :m], mid[..., 0]]), np.hstack([both[:, m:], mid[..., 1]])

    def _calibrated(self) -> np.ndarray:
        """:data:`CALIBRATION_MARGIN` times each state's explained energy per instrument in
        the calibration blocks beyond its noise, where that excess is significant (beyond
        three standard deviations of the noise's own mean energy)."""
        rss, dof = self._pooled
        noise = rss / dof
        energy = np.mean(self._calibration, axis=0)
        p = (self.model.A.shape[0] + self.model.B.shape[1]) * len(self._calibration)
        excess = energy - noise * (1.0 + 3.0 * math.sqrt(2.0 / p))
        return CALIBRATION_MARGIN * np.maximum(excess, 0.0)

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

    def step(self, t: float, x: np.ndarray, u_held: np.ndarray) -> tuple[np.ndarray, str]:
        """Record the sample, test a completed block; return the input and, when the plant
        changed, the evidence (else ``""``).

        Parameters
        ----------
        t : float
            Sample time.
        x : ndarray
            Measured state.
        u_held : ndarray
            The input that acted since the last sample.
        """
        rec = self.recorder
        if rec.add(t, x, u_held) and rec.n_windows >= self._windows:
            data = rec.data()
            rec.start(t, x)  # the next block begins where this one closed
            c, w, energy, rss, dof = block_score(
                data,
                self.model.A,
                self.model.B,
                self.settings.floor,
                *self._instruments(data),
                self._count,
                self._pooled,
                self.misfit,
            )
            self.blocks += 1
            calibrating = self.blocks <= self._calibrating
            if dof and (calibrating or self.statistic + w - self.settings.reference <= 0):
                p = self._pooled  # the noise of blocks that look unchanged
                self._pooled = (rss, dof) if p is None else (p[0] + rss, p[1] + dof)
            if calibrating:
                if energy is not None:  # the model's own misfit, not a change
                    self._calibration.append(energy)
                if self.blocks == self._calibrating and self._calibration:
                    self.misfit = self._calibrated()
                return self.input(t, x), ""
            self.statistic = max(0.0, self.statistic + w - self.settings.reference)
            if self.statistic > self.threshold:
                return self.input(t, x), (
                    f"plant changed: the CUSUM of the watch's residual scores reached "
                    f"{self.statistic:.3g} > threshold {self.threshold:.3g} (at most "
                    f"{self.settings.false_alarm_rate:g} false alarms per hour) after "
                    f"{self.blocks} blocks; last block F = {c:.3g}, score {w:.3g}"
                )
        return self.input(t, x), ""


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

    Attributes
    ----------
    models : list of IdentifiedModel
        Every verified model, in order.
    stage : WatchStage or None
        The watch on the last model, while it holds.
    """

    def __init__(self, settings: WatchSettings, *, linear: bool, sample_interval: float):
        self.settings, self._linear, self._h = settings, linear, sample_interval
        self.models: list[IdentifiedModel] = []
        self.stage: WatchStage | None = None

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
        placebo = replace(own, seed=sines.seed + 1)  # never applied: the noise's yardstick
        signal = SampledSines(own, 1.0 / self._h)
        self.stage = WatchStage(
            recorder,
            model,
            lambda s: scale() * signal(s),
            self.settings,
            lambda ts: np.hstack([scale() * _sines_at(own, ts), scale() * _sines_at(placebo, ts)]),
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
