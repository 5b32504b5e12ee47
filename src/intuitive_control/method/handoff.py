"""The stabilize stage up to its hand-off: MRAC, the certificate of its gain, and exploration.

MRAC adapts until its exit test holds; from then on the gain it would hand on is offered to the
certificate every check interval (:mod:`~intuitive_control.method.certify`) with all windows
recorded since the stage (re)started. A refusal keeps MRAC adapting, with exploration added to
its input so that the next windows are informative. MRAC's gain need not converge to a
stabilizing one (without persistent excitation it only makes the error vanish along the
trajectory taken), so once MRAC's gains have been refused for ``replacement_after`` seconds
each check also offers a second candidate: the LQR gain, for the first weight pair, of the
least-squares model of the same windows (:mod:`~intuitive_control.method.estimate`). Each
candidate is tried with the model-free certificate first and with the model's error-bar
certificate second; the first that is proved stabilizing is handed on. ``max_time`` without a
certificate ends the stage in failure.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

import numpy as np

from .certify import Certificate, certify_from_model, certify_gain
from .design import lqr_gain
from .estimate import integral_least_squares
from .excitation import SumOfSines
from .recorder import WindowRecorder, recorder_for
from .samples import SquareSum
from .settings import ControllerSettings, WeightPair
from .stabilize import MRAC
from .transient import gentler_gain
from .windows import WindowData

__all__ = ["Checked", "HandOff", "StabilizeStage"]


@dataclass(frozen=True)
class HandOff:
    """What one sample of the stabilize stage decided.

    Attributes
    ----------
    kind : str
        ``"go on"``, ``"check"`` (a certificate is due: :meth:`StabilizeStage.check`),
        ``"explore"`` (a refused certificate, logged once; exploration starts),
        ``"restart"`` (the error grew; MRAC starts again with a smaller gain, logged),
        ``"certified"`` or ``"failed"``.
    reason : str
        One sentence for the stage log.
    data : WindowData or None
        With ``"certified"`` and noisy samples: the stage's windows, which every phase then
        learns from as well (clean phases keep their own exact equations).
    """

    kind: str
    reason: str = ""
    data: WindowData | None = None


@dataclass(frozen=True)
class Checked:
    """The answer of a certificate check (:meth:`StabilizeStage.check`).

    Attributes
    ----------
    handoff : HandOff
        What the check decided.
    certificates : list of Certificate
        Every certificate it made, in order.
    certified_gain : ndarray or None
        The gain it proved stabilizing, if any.
    """

    handoff: HandOff
    certificates: list
    certified_gain: np.ndarray | None


_GO_ON = HandOff("go on")
_CHECK = HandOff("check")


def _noisy(recorder: WindowRecorder) -> WindowData | None:
    """The recorder's windows when their samples are noisy, else ``None``."""
    data = recorder.data()
    return data if data.noisy else None


class StabilizeStage:
    """MRAC with a certified hand-off.

    Parameters
    ----------
    mrac : MRAC
        The adaptive controller.
    excitation : SumOfSines
        Exploration signal (unit amplitude when the settings ask for an automatic one).
    settings : ControllerSettings
        Stabilize, excitation and supervisor settings are used.
    weights : WeightPair
        Weights of the cost whose ``P`` certifies the gain.
    n_unknowns : int
        Unknowns of the certificate's regression.
    B : ndarray, optional
        The known input matrix.
    shift : float
        Certify ``A + shift I - B K`` (Lipschitz worst case).
    """

    def __init__(
        self,
        mrac: MRAC,
        excitation: SumOfSines,
        settings: ControllerSettings,
        weights: WeightPair,
        n_unknowns: int,
        *,
        B: np.ndarray | None = None,
        shift: float = 0.0,
    ):
        self.mrac = mrac
        self.excitation = excitation
        self.settings = settings
        n = weights.Q.shape[0]
        self._Q = weights.Q + 1e-6 * np.trace(weights.Q) / n * np.eye(n)  # Q + K'RK > 0
        self._R = weights.R
        self.n_unknowns = n_unknowns
        self.B = B
        self.shift = shift
        m = weights.R.shape[0]
        self.n, self.m = n, m
        self.recorder = recorder_for(settings, n, m, 1)
        self.certificates: list[Certificate] = []
        self.certified_gain: np.ndarray | None = None
        self.exploring = False
        self.explore = np.ones(m)
        self._u_sq = SquareSum(m)  # MRAC's inputs, for the exploration's scale
        self._reason: str | None = None
        self._K_initial = mrac.K.copy()
        self._cuts = 0
        self._cap = np.inf

    def restart(self, t: float, x: np.ndarray) -> None:
        """(Re)start adapting at the sample ``(t, x)`` from the current gain.

        Parameters
        ----------
        t : float
            Sample time.
        x : ndarray
            Measured state.
        """
        if self.certified_gain is not None:  # after a hand-off, adapt on from the safe gain
            self.mrac.K = self.certified_gain.copy()
        self.mrac.reset(t, x)
        self.recorder.start(t, x)
        self._reason = None
        # every gain cut together may let the error grow failure_factor^2 times
        self._cap = self.settings.stabilize.failure_factor**4 * self.mrac.error_squared

    def _cut_gain(self, t: float, x: np.ndarray, grew: str) -> HandOff:
        """Start MRAC again from its initial gain with a smaller adaptation gain.

        The recorder keeps its windows (the growth excited the plant: they serve the
        certificates, offered at the next sample and every check interval from then on).
        """
        self._cuts += 1
        cut = self.settings.stabilize.gain_cut
        self.mrac.gain_factor *= cut
        start = self.certified_gain if self.certified_gain is not None else self._K_initial
        self.mrac.K = start.copy()
        self.mrac.reset(t, x, cap=self._cap)
        self._reason, self._next = grew, t
        if not self.exploring:
            self.explore_on()
        return HandOff(
            "restart",
            f"{grew}; restarting MRAC from its initial gain with the adaptation gain x "
            f"{self.mrac.gain_factor:.3g} and exploration (cut {self._cuts} of "
            f"{self.settings.stabilize.gain_cuts})",
        )

    def input(self, t: float, x: np.ndarray) -> np.ndarray:
        """MRAC's input, plus exploration once a certificate was refused.

        Parameters
        ----------
        t : float
            Sample time.
        x : ndarray
            Measured state.
        """
        u = self.mrac.control(t, x)
        self._u_sq.add(u)
        return u + self.explore * self.excitation(t) if self.exploring else u

    def step(self, t: float, x: np.ndarray, u_held: np.ndarray, xn=None) -> HandOff:
        """Take the sample; say whether to go on, give up, or check the gain now.

        Parameters
        ----------
        t : float
            Sample time.
        x : ndarray
            Measured state.
        u_held : ndarray
            Input applied since the previous sample.
        xn : float, optional
            ``|x|``, when the caller has it.

        Returns
        -------
        HandOff
            ``"restart"`` when MRAC's error grew and a gain cut is left, ``"failed"`` when
            it grew with none left or never settled, ``"check"`` when a certificate is due
            (:meth:`check` makes it), else ``"go on"``.
        """
        self.recorder.add(t, x, u_held)
        reason = self.mrac.advance(t, x, xn)
        if self.mrac.diverged:
            if self.mrac.error_squared > self._cap:
                ff = self.settings.stabilize.failure_factor
                reason += f"; {ff**2:g} times its size when the stage started, over all restarts"
            elif self._cuts < self.settings.stabilize.gain_cuts:
                return self._cut_gain(t, x, reason)
        if reason is not None and reason.startswith("failed"):
            return HandOff("failed", reason)
        if reason is not None and self._reason is None:
            self._reason, self._next = reason, t
        if self._reason is None or t + 1e-9 < self._next:
            return _GO_ON
        self._next = t + self.settings.stabilize.check_interval
        return _CHECK

    def check(self, t: float, x=None, limit: float = np.inf) -> Callable[[], Checked]:
        """The certificate check at ``t``, on the windows and the gain of now, as a solve.

        The returned function may run in another thread or, pickled, in another process while
        samples keep arriving: it is a method of a copy of the stage (without MRAC and the
        exploration signal) that reads a frozen view of the recorder and a copy of MRAC's
        gain. It answers a :class:`Checked`; :meth:`checked` keeps its certificates and reads
        its hand-off:
        ``"certified"`` (:attr:`certified_gain` is set), ``"failed"`` (no gain within
        ``max_time``), ``"explore"`` (refused; :meth:`explore_on` starts the exploration) or
        ``"go on"``.

        Parameters
        ----------
        t : float
            Sample time of the check.
        x : ndarray, optional
            The state at ``t``: where the windows' model predicts that the certified gain's
            transient from it leaves ``limit``, a gentler certified gain is handed on
            (:meth:`_gentle`).
        limit : float
            The supervisor's envelope (infinite: no prediction).
        """
        snapshot = copy.copy(self)
        snapshot.mrac, snapshot.excitation, snapshot._u_sq = None, None, None  # not sent along
        snapshot.recorder = self.recorder.frozen()
        snapshot.certificates, snapshot.certified_gain = [], None
        return partial(
            snapshot._check, self.mrac.K.copy(), t - self.mrac.t_start, self._reason, x, limit
        )

    def checked(self, answer: Checked) -> HandOff:
        """Keep the certificates of a check's answer (and a certified gain); its hand-off.

        Parameters
        ----------
        answer : Checked
            What the solve of :meth:`check` answered.
        """
        self.certificates.extend(answer.certificates)
        if answer.certified_gain is not None:
            self.certified_gain = answer.certified_gain
        return answer.handoff

    def _check(self, K: np.ndarray, elapsed: float, why: str, x=None, limit=np.inf) -> Checked:
        handoff = self._hand_off(K, elapsed, why)
        if handoff.kind == "certified" and x is not None and np.isfinite(limit):
            what = self._gentle(self.certified_gain, x, limit)
            if what:
                handoff = HandOff("certified", f"{handoff.reason}; {what}", handoff.data)
        return Checked(handoff, self.certificates, self.certified_gain)

    def _gentle(self, K: np.ndarray, x: np.ndarray, limit: float) -> str:
        """A gentler certified gain than ``K`` where the model predicts ``K`` to leave
        ``limit`` (:func:`~.transient.gentler_gain`): what was done, or ``""``."""
        if self.recorder.n_windows <= self.n + self.m:
            return ""
        est = integral_least_squares(self.recorder.data(), self.B)
        period = self.settings.optimize.hold / self.settings.sample_rate  # the phases' hold
        args = (est.A, est.B, K, self._Q, self._R, x, limit, period, self.shift)
        (gain, peak, gentle), tried = gentler_gain(*args), len(self.certificates)
        cert = None if gain is None else self._certify(self.recorder, gain)
        if cert is not None and not cert.certified:
            cert = self._certify(self.recorder, gain, model=True, estimate=est)
        if cert is None or not cert.certified:
            del self.certificates[tried:]  # the last certificate is the handed-on gain's
            return ""
        return (
            f"its transient would reach |x| = {peak:.3g} (the envelope {limit:.3g}); handed on "
            f"instead the model's LQR gain for the norm of |x|, predicted to {gentle:.3g}: "
            f"{cert.reason}"
        )

    def _hand_off(self, K: np.ndarray, elapsed: float, why: str) -> HandOff:
        recorder, stab = self.recorder, self.settings.stabilize
        cert = self._certify(recorder, K)
        if cert.certified:
            return HandOff("certified", f"{why}; {cert.reason}", _noisy(recorder))
        late = self._cuts > 0 or elapsed >= stab.replacement_after - 1e-9
        alternative = self._certify_alternatives(recorder, K) if late else cert
        if alternative.certified:
            return HandOff(
                "certified",
                f"{why}; MRAC's gain refused ({cert.reason}), its replacement: "
                f"{alternative.reason}",
                _noisy(recorder),
            )
        if elapsed >= stab.max_time - 1e-9:
            return HandOff("failed", f"no gain could be certified: {cert.reason}")
        if self.exploring:
            return _GO_ON
        return HandOff("explore", f"{why}, but {cert.reason}; adapting on with exploration")

    def explore_on(self) -> None:
        """Add exploration to MRAC's input from now on (a certificate was refused)."""
        self.exploring = True
        self.scale_exploration()

    def _certify(
        self, recorder: WindowRecorder, K: np.ndarray, *, model: bool = False, estimate=None
    ) -> Certificate:
        """Offer ``K`` to one certificate on ``recorder``'s windows; remember a certified gain.

        ``model`` selects the least-squares model's certificate (``estimate``: that model of
        the recorder's windows, when already fitted).
        """
        sup = self.settings.supervisor
        common = dict(
            max_condition=sup.certificate_condition,
            B=self.B,
            shift=self.shift,
            margin=sup.certificate_margin,
        )
        if model:
            cert = certify_from_model(recorder, K, estimate=estimate, **common)
        else:
            cert = certify_gain(recorder, K, self._Q, self._R, n_unknowns=self.n_unknowns, **common)
        self.certificates.append(cert)
        if cert.certified:
            self.certified_gain = K
        return cert

    def _certify_alternatives(self, recorder: WindowRecorder, K: np.ndarray) -> Certificate:
        """MRAC's gain by the model's certificate, then the model's LQR gain by both."""
        if recorder.n_windows <= self.n + self.m:
            return self._certify(recorder, K, model=True)  # refused: too few windows
        est = integral_least_squares(recorder.data(), self.B)  # fitted once per check
        cert = self._certify(recorder, K, model=True, estimate=est)
        if cert.certified:
            return cert
        try:
            K_model = lqr_gain(est.A, est.B, WeightPair(self._Q, self._R), self.shift)
        except (ValueError, np.linalg.LinAlgError):
            return cert
        if not np.all(np.isfinite(K_model)):
            return cert
        first = self._certify(recorder, K_model)
        if first.certified:
            return first
        return self._certify(recorder, K_model, model=True, estimate=est)

    def scale_exploration(self) -> np.ndarray:
        """Scale the exploration to the input the plant took while stabilizing (units-free).

        Returns the per-channel scale (ones when the settings give an absolute amplitude).
        """
        ex = self.settings.excitation
        if ex.amplitude is None:
            rms = np.sqrt(self._u_sq.total / max(self._u_sq.count, 1))
            if not np.any(rms > 0):
                rms = np.ones_like(rms)
            rms = np.where(rms > 0, rms, rms[rms > 0].mean())
            self.explore = ex.relative_amplitude * rms / self.excitation.rms
        return self.explore
