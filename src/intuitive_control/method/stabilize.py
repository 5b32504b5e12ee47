"""Stage 1, Stabilize: model reference adaptive control (MRAC) with a data-driven exit test.

Plant ``xdot = A x + B u``, control ``u = -K_hat x + L_hat r``, reference model
``xm' = Am xm + Bm r``, error ``e = x - xm``. With ``Am = A - B K*`` and ``Bm = B L*`` the error
obeys ``e' = Am e - B (K_hat - K*) x + B (L_hat - L*) r``.

Adaptive laws (derived here, not copied from the seed, whose printed signs are wrong)
------------------------------------------------------------------------------------
*B known* (seed Ch. 3). ``V = e'P e + tr(K~' Gamma^-1 K~)`` with ``K~ = K_hat - K*`` and
``Am' P + P Am = -N``. Then ``V' = -e'N e - 2 tr(K~' B'P e x') + 2 tr(K~' Gamma^-1 K~')``,
and the choice ::

    dK_hat/dt = +Gamma B' P e x'

cancels the cross term, leaving ``V' = -e'N e <= 0``.

*B unknown* (seed Ch. 4). Write ``B = Bm Lambda`` with ``Lambda = L*^-1``. When ``L*`` is
symmetric and sign definite, ``s Lambda`` is positive definite for ``s = sgn(L*)``, and
``V = e'P e + tr(K~' s Lambda K~)/gamma + tr(L~' s Lambda L~)/gamma`` is a Lyapunov function
for ::

    dK_hat/dt = +gamma s Bm' P e x'
    dL_hat/dt = -gamma s Bm' P e r'

again with ``V' = -e'N e``. Only ``Bm`` and ``s`` are used, never ``B``.

The sampled controller integrates these laws with the trapezoidal rule over each sample
interval (both ends' rates in one product); :meth:`MRAC.gain_rates` exposes the
continuous-time right-hand side for checks.

Exit test
---------
Every ``check_interval`` seconds the stage evaluates ``J = integral |e|^2 dt`` since it
started (seed Eq. 4.13) and ends when the first of these holds:

1. ``J >= sigma`` (the seed's test; only when ``sigma`` is set);
2. *settled*: the growth of ``J`` over the last interval is at most ``settle_ratio * J`` -- the
   error has decayed, so adaptation has effectively stopped (this is what ends an already
   stable plant, or an initial error too small to ever reach ``sigma``);
3. *at rest*: ``J`` is zero to rounding (no error to adapt on, e.g. ``x0 = 0``); the initial
   gain is handed on and the optimize stage's checks catch it if it does not stabilize;
4. *stationary*: with measurement noise ``J`` keeps growing at a steady rate and may never
   settle; after at least four checks the stage ends once the last three growths agree (the
   largest at most 1.25 times the smallest), show no upward trend (the latest at most 1.05
   times the one two intervals before), and the latest is below half of the first interval's
   (the error has decayed to its noise floor);
5. ``max_time`` has passed with ``J`` still growing, or ``|e|`` has grown beyond
   ``failure_factor`` times its initial size: stabilization has *failed*.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..checks import ConfigError
from .reference import ReferenceModel
from .reference_step import JITTER_REACH, ReferenceStep
from .stacked import StackedStep

__all__ = ["StabilizeSettings", "MRAC", "MAX_STEP_PHASE"]

MAX_STEP_PHASE = 0.5
"""Largest advance, in radians, of the adaptive loop over one adaptation step."""
_PHASE_SQ = MAX_STEP_PHASE**2


@dataclass(frozen=True)
class StabilizeSettings:
    """Settings of the MRAC stage.

    Parameters
    ----------
    gamma : float or None
        Adaptation gain (``Gamma = gamma I``). ``None`` chooses it at every (re)start from what
        the controller knows -- the reference model, the adaptation direction ``G`` (``B`` or
        ``sgn(L*) Bm``) and the current error -- so that the initial adaptation rate
        ``gamma * lambda_max(G'P G) * |e|^2`` is ``rate_ratio`` times the reference model's
        fastest mode, and at most ``max_rate_fraction`` of the sample rate. This keeps the
        sampled adaptive law stable when plants, units or time scales differ.
    rate_ratio : float
        Target adaptation rate relative to the reference bandwidth (``gamma=None`` only).
    max_rate_fraction : float
        Cap of the adaptation rate as a fraction of the sample rate (``gamma=None`` only).
    check_interval : float
        Seconds between exit tests (the seed's ``T``).
    sigma : float or None
        Threshold of the seed's exit test ``integral |e|^2 dt >= sigma``; ``None`` uses only the
        scale-free *settled* rule.
    settle_ratio : float
        The stage also ends once ``J`` grew by at most this fraction over the last interval.
    max_time : float
        Seconds after which a still-growing error means stabilization failed.
    failure_factor : float
        Stabilization has failed as soon as ``|e|`` exceeds this factor times its size when the
        stage (re)started.
    replacement_after : float
        Seconds after the stage (re)started from which a refused MRAC gain is followed by a
        second candidate, the LQR gain of the least-squares model of the stage's windows
        (:class:`~intuitive_control.method.handoff.StabilizeStage`).
    gain_cuts : int
        Restarts after the error grew ``failure_factor`` times: each starts MRAC again from
        its initial gain with the adaptation gain multiplied by ``gain_cut``; stabilization
        fails only at a growth with none left.
    gain_cut : float
        Factor, in (0, 1), applied to the adaptation gain at each such restart.
    """

    gamma: float | None = None
    rate_ratio: float = 3.0
    max_rate_fraction: float = 0.5
    check_interval: float = 1.0
    sigma: float | None = None
    settle_ratio: float = 0.05
    max_time: float = 60.0
    failure_factor: float = 1e3
    replacement_after: float = 15.0
    gain_cuts: int = 3
    gain_cut: float = 0.1

    def __post_init__(self):
        if self.gamma is not None and not self.gamma > 0:
            raise ConfigError("gamma must be > 0")
        if not self.rate_ratio > 0 or not 0 < self.max_rate_fraction <= 1:
            raise ConfigError("rate_ratio must be > 0 and max_rate_fraction in (0, 1]")
        if not self.check_interval > 0:
            raise ConfigError("the stabilization check interval T must be > 0")
        if self.sigma is not None and not self.sigma > 0:
            raise ConfigError("sigma must be > 0")
        if not 0 < self.settle_ratio < 1:
            raise ConfigError("settle_ratio must lie in (0, 1)")
        if not self.max_time >= self.check_interval:
            raise ConfigError("max_time must be at least one check interval")
        if not self.failure_factor > 1:
            raise ConfigError("failure_factor must be > 1")
        if not self.replacement_after >= 0:
            raise ConfigError("replacement_after must be >= 0")
        if self.gain_cuts < 0 or not 0 < self.gain_cut < 1:
            raise ConfigError("gain_cuts must be >= 0 and gain_cut in (0, 1)")


class MRAC:
    """Sampled model reference adaptive controller.

    Parameters
    ----------
    reference : ReferenceModel
        Reference model; its ``P`` is the Lyapunov matrix of the adaptive law.
    adapt_matrix : ndarray, shape (n, m)
        ``B`` when B is known, ``sgn(L*) Bm`` otherwise.
    settings : StabilizeSettings
        Gains and exit test.
    sample_rate : float
        Nominal sample rate, which caps the automatic adaptation gain.
    K0 : ndarray, shape (m, n), optional
        Initial feedback gain (zero by default).
    reference_input : callable, optional
        ``r(t) -> ndarray (m,)``; zero (regulation) by default.
    """

    def __init__(
        self,
        reference: ReferenceModel,
        adapt_matrix: np.ndarray,
        settings,
        *,
        sample_rate: float = 1000.0,
        K0=None,
        reference_input=None,
    ):
        n, m = adapt_matrix.shape
        if n != reference.n_states:
            raise ConfigError("the reference model and the input matrix disagree on n")
        self.reference = reference
        self.settings = settings
        self.sample_rate = sample_rate
        self._GP = adapt_matrix.T @ reference.P  # m x n
        self._lam = float(np.linalg.eigvalsh(self._GP @ adapt_matrix).max())
        self._bandwidth = float(np.abs(np.linalg.eigvals(reference.A_run)).max())
        self.gamma = settings.gamma
        self.gain_factor = 1.0
        self.K = np.zeros((m, n)) if K0 is None else K0
        self.L = np.zeros((m, m))
        self._r = reference_input
        self._zero = np.zeros(m)
        self._max_adapt_dt = 2.0 / sample_rate
        self._steps = ReferenceStep(reference, with_input=reference_input is not None)
        self._stacked = None
        if reference_input is None:  # a sample is one product
            steps = self._steps
            self._stacked = StackedStep(self._GP, steps.A_powers, JITTER_REACH, steps.A_norm)
            steps.on_discretized = self._stacked.nominal
        self.t_start = None
        self.diverged = False

    @property
    def xm(self) -> np.ndarray:
        """The reference model's state at the latest sample."""
        return self._xm if self._stacked is None else self._stacked.xm

    @property
    def K(self) -> np.ndarray:
        """The adapted gain ``K_hat`` (a copy: it is kept negated, the control one product)."""
        return -self._N

    @K.setter
    def K(self, value) -> None:
        self._N = -np.array(value, dtype=float)

    def gain_rates(self, e: np.ndarray, x: np.ndarray, r: np.ndarray):
        """Continuous-time adaptive laws ``(dK_hat/dt, dL_hat/dt)``; ``r = None`` stands for no
        reference input, and ``dL_hat/dt`` is then ``None`` (``L_hat`` stays zero)."""
        Ge = (self.gamma * self._GP.dot(e))[:, None]
        return Ge * x, (None if r is None else -(Ge * r))

    def _ref_input(self, t: float) -> np.ndarray:
        return self._zero if self._r is None else np.asarray(self._r(t), dtype=float)

    def reset(self, t: float, x: np.ndarray, *, cap: float = np.inf) -> None:
        """Start (or restart) adapting at time ``t`` from the current gains.

        Parameters
        ----------
        t : float
            Sample time.
        x : ndarray
            Measured state.
        cap : float
            Largest ``|e|^2`` tolerated (beside ``failure_factor`` times the error now).
        """
        self.t_start = t
        self.diverged = False
        self._next_check = t + self.settings.check_interval
        self._J = 0.0
        self._J_at_check = 0.0
        self._growths: list[float] = []
        self._t = t
        self._x = np.array(x, dtype=float)
        self._rv = self._ref_input(t)
        self._e = self._x - self.reference.xm0
        self._xx = float(self._x @ self._x)
        e0 = self._ee = float(self._e @ self._e)
        self._e_limit = min(self.settings.failure_factor**2 * e0 if e0 > 0 else np.inf, cap)
        gamma = self.settings.gamma
        self.gamma = self.gain_factor * (self.automatic_gamma(self._e) if gamma is None else gamma)
        # the trapezoid's two ends: rows (previous, current) of G e, x and r, written in turn
        m, n = self._GP.shape
        self._step = np.zeros((m, n))  # the step's buffer
        if self._stacked is not None:  # no reference input: one product per sample
            self._stacked.begin(self.reference.xm0, self._x)
            return
        self._xm = self.reference.xm0.copy()
        self._Ge, self._xs, self._rs = np.zeros((2, m)), np.zeros((2, n)), np.zeros((2, m))
        self._Ge[0], self._xs[0], self._rs[0] = self._GP.dot(self._e), self._x, self._rv
        self._GeT = self._Ge.T  # a view
        self._rows = tuple(zip(self._Ge, self._xs, self._rs, strict=True))  # each end's rows
        self._end = 1

    def automatic_gamma(self, e: np.ndarray) -> float:
        """The adaptation gain chosen for the error ``e`` when ``settings.gamma`` is ``None``."""
        s = self.settings
        rate = min(s.rate_ratio * self._bandwidth, s.max_rate_fraction * self.sample_rate)
        scale = self._lam * float(e @ e)
        return rate / scale if scale > 0 else 1.0

    def normalizer(self, da: float, regressor: float) -> float:
        """Divisor ``m^2 >= 1`` of one sampled adaptation step over ``da`` seconds.

        Linearized, the error and gain error form a second-order loop
        (``e' = Am e - B K~ x``, ``K~' = gamma G'P e x'``) whose frequency obeys
        ``omega^2 <= gamma lambda_max(G'P G) |x|^2``. Where a step would advance that loop by
        more than ``MAX_STEP_PHASE`` radians (``omega da > 0.5``) the step is scaled back to
        it (a normalized gradient step), so the sampled law stays resolved whatever the
        signals' scale; below it the law is the unnormalized one.

        Parameters
        ----------
        da : float
            Adaptation interval in seconds.
        regressor : float
            ``|x|^2`` (plus ``|r|^2`` with a reference input), the larger of the interval's
            two samples.
        """
        phase_sq = da * da * self.gamma * self._lam * regressor
        return max(1.0, phase_sq / _PHASE_SQ)

    @property
    def error_squared(self) -> float:
        """``|e|^2`` at the latest sample."""
        return self._ee

    @property
    def error_integral(self) -> float:
        """``integral |e|^2 dt`` since the stage (re)started."""
        return self._J

    def advance(self, t: float, x: np.ndarray, xn: float | None = None) -> str | None:
        """Take the sample ``x`` at time ``t``; return an exit reason, or ``None`` to go on.

        A reason starting with ``"failed"`` means the error never settled;
        :attr:`diverged` then says whether it grew ``failure_factor`` times.

        Parameters
        ----------
        t : float
            Sample time.
        x : ndarray
            Measured state.
        xn : float, optional
            ``|x|``, when the caller has it (the normalizer's regressor is its square).
        """
        dt = t - self._t
        stacked = self._stacked
        r = self._zero if stacked is not None else self._ref_input(t)
        da = dt if dt < self._max_adapt_dt else self._max_adapt_dt
        h = self._steps.h
        if stacked is not None and h is not None and abs(dt - h) <= 1e-9 * h:
            da = h  # the nominal interval, whose sample times differ by rounding: one scale
        xx = float(x.dot(x)) if xn is None else xn * xn
        regressor = max(self._xx, xx) + (0.0 if self._r is None else float(r.dot(r)))
        gamma = self.gamma
        phase_sq = da * da * gamma * self._lam * regressor  # normalizer(), without the call
        scale = 0.5 * da * gamma / (phase_sq / _PHASE_SQ if phase_sq > _PHASE_SQ else 1.0)
        # The trapezoid of gain_rates: the rates at both ends of the interval are
        # gamma (G e) x' and -gamma (G e) r', so one product of the two ends' rows sums them,
        # scaled back by the normalizer where the step would not be resolved.
        # Over a gap (a real-time loop's missed samples) it would step the gains far along
        # rates known only at its ends, and a few such steps made MRAC diverge within 0.2 s;
        # adapting over at most two nominal periods under-adapts instead.
        if stacked is None:
            e = self._rows_end(dt, x, r)
            step = self._GeT.dot(self._xs, out=self._step)
            step *= scale
        else:
            M = None if h is None else stacked.matrix(dt, scale)
            if M is not None:
                e = stacked.advance(M, x)
            else:  # the first interval, or one beyond the polynomial's reach
                self._xm = self._steps.advance(stacked.xm, dt, r)
                e = x - self._xm
                stacked.put(self._xm, e, scale, x)
            step = stacked.trapezoid(self._step)  # scaled already
        self._N -= step  # K_hat += step
        if self._r is not None:  # without a reference input L stays zero
            step = self._GeT.dot(self._rs)
            step *= scale
            self.L -= step
        self._xx = xx
        en = math.hypot(*e.tolist())  # |e| at a third of a dot product's cost
        ee = en * en
        self._J += 0.5 * dt * (self._ee + ee)
        self._t, self._x, self._e, self._rv, self._ee = t, x, e, r, ee
        if ee > self._e_limit:
            self.diverged = True
            return (
                f"failed: the tracking error grew to {np.sqrt(ee):.3g}, more than "
                f"{self.settings.failure_factor:g} times its initial size"
            )
        if t + 1e-9 < self._next_check:
            return None
        self._next_check += self.settings.check_interval
        return self._exit_reason(t)

    def _rows_end(self, dt: float, x: np.ndarray, r: np.ndarray) -> np.ndarray:
        """With a reference input: advance the reference model, write the trapezoid's new
        end (``G e``, ``x``, ``r``); return ``e``."""
        self._xm = self._steps.advance(self._xm, dt, self._rv)
        e = x - self._xm
        end = self._end
        Ge_end, xs_end, rs_end = self._rows[end]
        self._GP.dot(e, out=Ge_end)
        xs_end[:], rs_end[:] = x, r
        self._end = 1 - end
        return e

    def _exit_reason(self, t: float) -> str | None:
        s = self.settings
        J, growth = self._J, self._J - self._J_at_check
        self._J_at_check = J
        self._growths.append(growth)
        g = self._growths
        xm = self.xm
        scale = float(self._x @ self._x) + float(xm @ xm)
        if s.sigma is not None and J >= s.sigma:
            return f"integral |e|^2 = {J:.4g} >= sigma = {s.sigma:.4g}"
        if J <= 1e-24 * max(scale, 1e-300) or J == 0.0:
            return "no tracking error to adapt on (the plant is at rest); handing on the gain"
        if growth <= s.settle_ratio * J:
            return (
                f"tracking error settled: integral |e|^2 = {J:.4g} grew by "
                f"{growth / J:.2%} <= {s.settle_ratio:.0%} in the last interval"
            )
        if (
            len(g) >= 4
            and max(g[-3:]) <= 1.25 * min(g[-3:])
            and g[-1] <= 1.05 * g[-3]
            and g[-1] < 0.5 * g[0]
        ):
            return (
                "tracking error stationary: integral |e|^2 grows by a steady "
                f"{g[-1]:.3g} per interval, well below the first interval's {g[0]:.3g} "
                "(measurement noise floor)"
            )
        if t - self.t_start >= s.max_time - 1e-9:
            return f"failed: tracking error still growing after {s.max_time:g} s"
        return None

    def control(self, t: float, x: np.ndarray) -> np.ndarray:
        """Control ``u = -K_hat x + L_hat r`` for the current sample."""
        u = self._N.dot(x)
        return u if self._r is None else u + self.L.dot(self._rv)
