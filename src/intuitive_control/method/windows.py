"""Data windows of the optimize stage: integrals of ``x x'`` and ``u x'`` from samples.

Every window of length ``T`` gives one row of the learning regression (seed Eqs. 4.24-4.26):
``delta_xx`` (the change of ``x'Px`` in reduced coordinates), ``I_xx`` and ``I_xu``. The
recorder integrates its own samples with the closed Newton-Cotes rule that is exact over the
input hold (trapezoid for hold 1, Simpson for hold 2, Boole for hold 4).
"""

from __future__ import annotations

import bisect
import copy
from dataclasses import dataclass, field

import numpy as np

from ..checks import ConfigError

__all__ = [
    "MODULATION_SPAN",
    "NEWTON_COTES",
    "NOISE_FLOOR",
    "batch_covariance",
    "WindowData",
    "WindowRecorder",
    "gram_condition",
    "local_derivative",
    "recorder_for",
    "reduced_coeffs",
    "regression_condition",
    "sym_from_reduced",
]


def _triu(n: int):
    return np.triu_indices(n)


def sym_from_reduced(pbar: np.ndarray, n: int) -> np.ndarray:
    """Symmetric ``P`` from ``Pbar = [p11, 2 p12, ..., p22, 2 p23, ..., pnn]`` (Eq. 4.22).

    Parameters
    ----------
    pbar : ndarray, shape (n(n+1)/2,)
        Reduced representation.
    n : int
        Size of ``P``.
    """
    iu = _triu(n)
    P = np.zeros((n, n))
    P[iu] = pbar
    off = ~np.eye(n, dtype=bool)
    P[off] *= 0.5
    return np.triu(P) + np.triu(P, 1).T


def reduced_coeffs(M: np.ndarray) -> np.ndarray:
    """Coefficients ``c`` with ``sum(P * M) = c . Pbar`` for symmetric ``P`` (batch of M).

    Parameters
    ----------
    M : ndarray, shape (..., n, n)
        Matrices (or a batch of them).
    """
    n = M.shape[-1]
    iu = _triu(n)
    S = 0.5 * (M + np.swapaxes(M, -1, -2))
    return S[..., iu[0], iu[1]]


@dataclass
class WindowData:
    """Data of ``l`` windows (seed Eqs. 4.24-4.26).

    Parameters
    ----------
    dxx : ndarray, shape (l, n(n+1)/2)
        ``xbar(t_j) - xbar(t_j-1)`` per window.
    Ixx : ndarray, shape (l, n, n)
        ``integral x x' dt`` per window.
    Iux : ndarray, shape (l, m, n)
        ``integral u x' dt`` per window.
    dx : ndarray, shape (l, n)
        ``x(t_j) - x(t_j-1)`` per window.
    Ix : ndarray, shape (l, n)
        ``integral x dt`` per window.
    Iu : ndarray, shape (l, m)
        ``integral u dt`` per window.
    noise : ndarray, shape (n, n)
        Measurement-noise covariance estimated from the samples
        (:meth:`WindowRecorder.noise_covariance`).
    window : float
        Nominal window length in seconds.
    moments : tuple of ndarray, optional
        First moments ``integral (t - t_j-1) f dt`` of ``x x'``, ``u x'``, ``x`` and ``u`` per
        window (shapes as ``Ixx``, ``Iux``, ``Ix``, ``Iu``), for :meth:`modulated`.
    t0, duration : ndarray, shape (l,), optional
        Start time and length of each window (of each test function's support when
        modulated).
    span : int
        ``0`` for the windows' own equations; else the number of windows per test function
        of :meth:`modulated` equations (one row each).
    """

    dxx: np.ndarray
    Ixx: np.ndarray
    Iux: np.ndarray
    dx: np.ndarray
    Ix: np.ndarray
    Iu: np.ndarray
    noise: np.ndarray
    window: float = 1.0
    moments: tuple | None = None
    t0: np.ndarray | None = None
    duration: np.ndarray | None = None
    span: int = 0
    _rows: WindowData | None = field(default=None, init=False, repr=False, compare=False)

    @property
    def n_windows(self) -> int:
        """Number of windows ``l``."""
        return self.dxx.shape[0]

    @classmethod
    def concatenate(cls, parts) -> WindowData:
        """The windows of several batches as one (the noise estimate of the first).

        Parameters
        ----------
        parts : sequence of WindowData
            Batches of the same plant.
        """
        parts = list(parts)
        fields = ("dxx", "Ixx", "Iux", "dx", "Ix", "Iu")
        joined = {f: np.concatenate([getattr(p, f) for p in parts]) for f in fields}
        if all(p.moments is not None for p in parts):
            joined["moments"] = tuple(
                np.concatenate([p.moments[i] for p in parts]) for i in range(4)
            )
            joined["t0"] = np.concatenate([p.t0 for p in parts])
            joined["duration"] = np.concatenate([p.duration for p in parts])
        return cls(**joined, noise=parts[0].noise, window=parts[0].window)

    @property
    def noisy(self) -> bool:
        """The estimated measurement noise is at least :data:`NOISE_FLOOR`."""
        return self.relative_noise >= NOISE_FLOOR

    def learning(self) -> WindowData:
        """The equations to learn from: these windows when clean, else :meth:`modulated`.

        Clean samples keep the windows' own rows, which are exact; noisy ones use test
        functions over :data:`MODULATION_SPAN` windows. Data already modulated (no moments)
        are returned as they are. The equations are made once per object (every learner of a
        decision asks for them).
        """
        if self.span or self.moments is None or not self.noisy:
            return self
        if self._rows is None:
            self._rows = self.modulated(MODULATION_SPAN)
        return self._rows

    def modulated(self, span: int) -> WindowData:
        """The equations of hat-shaped test functions over ``span`` windows, half overlapping.

        Multiplying ``d/dt f(x) = g(x, u)`` by a continuous test function ``phi`` that vanishes
        at both ends of its support and integrating by parts gives
        ``-integral phi' f(x) dt = integral phi g(x, u) dt``: the change of ``x'Px`` (or of
        ``x``) over a window, which rests on two end-point samples, becomes an average over
        every sample of the support. With ``phi`` linear in time inside each window (a hat
        rising over the first ``span/2`` windows and falling over the rest), ``phi'`` is
        constant per window, so each new row is a combination of the windows' integrals and
        their first moments; the equations stay exact and linear in the same unknowns, and
        white noise adds no bias to the left side (``integral phi' dt = 0``). Hats are laid
        only over runs of windows that follow each other without a gap. The result has no
        moments (it cannot be modulated again); its ``t0`` and ``duration`` are each hat's
        support.

        Parameters
        ----------
        span : int
            Windows per test function (even, >= 2).
        """
        if self.span or self.moments is None or span < 2 or span % 2:
            raise ValueError("modulated() needs the windows' moments and an even span >= 2")
        half = span // 2
        t_end = self.t0 + self.duration
        cuts = np.flatnonzero(np.abs(self.t0[1:] - t_end[:-1]) > 1e-6 * self.duration[1:]) + 1
        runs = zip(np.r_[0, cuts], np.r_[cuts, self.n_windows], strict=True)  # gap-free runs
        first = np.concatenate(
            [np.zeros(0, int)] + [lo + np.arange(0, hi - lo - span + 1, half) for lo, hi in runs]
        ).astype(int)
        idx = first[:, None] + np.arange(span)  # rows x span window indices
        t_lo = self.t0[idx]  # start time of every window of every hat
        ta, tc, tb = self.t0[first], self.t0[first + half], t_end[first + span - 1]
        rising = np.arange(span) < half
        slope = np.where(rising, 1.0 / (tc - ta)[:, None], -1.0 / (tb - tc)[:, None])
        phi = np.where(rising, (t_lo - ta[:, None]), (t_lo - tb[:, None])) * slope
        Mxx, Mux, Mx, Mu = self.moments

        def apply(W, a):
            return np.einsum("rs,rs...->r...", W, a[idx])

        return WindowData(
            -apply(slope, reduced_coeffs(self.Ixx)),
            apply(phi, self.Ixx) + apply(slope, Mxx),
            apply(phi, self.Iux) + apply(slope, Mux),
            -apply(slope, self.Ix),
            apply(phi, self.Ix) + apply(slope, Mx),
            apply(phi, self.Iu) + apply(slope, Mu),
            self.noise,
            0.5 * span * self.window,
            t0=ta,
            duration=tb - ta,
            span=span,
        )

    @property
    def relative_noise(self) -> float:
        """``sqrt(tr S / mean |y|^2)``: the estimated noise relative to the measured state."""
        trace_sum = float(np.einsum("lii->", self.Ixx))
        return _relative_noise(self.noise, trace_sum, self.n_windows, self.window)


#: Estimated measurement noise, relative to the measured state, from which data count as
#: noisy (:attr:`WindowData.noisy`). Second differences of noise-free samples at 1 kHz put the
#: estimate near 1e-7; below the floor the windows' exact rows are the more precise.
NOISE_FLOOR = 1e-6

#: Windows per test function of noisy data (:meth:`WindowData.learning`).
MODULATION_SPAN = 16

#: Newton-Cotes weights (times the sample interval) for an input held over ``q`` samples.
NEWTON_COTES = {
    2: np.array([1.0, 4.0, 1.0]) / 3.0,
    4: np.array([7.0, 32.0, 12.0, 32.0, 7.0]) * 2.0 / 45.0,
}


class WindowRecorder:
    """Collects samples window by window and integrates them into the rows of Eqs. 4.24-4.26.

    The input is held constant over blocks of ``hold`` samples; inside a block the state is
    smooth, so the block's integrals use a closed Newton-Cotes rule (Simpson for ``hold=2``,
    on the block's actual sample times; Boole for ``hold=4``), exact to fourth or sixth order
    in the sample time. With ``hold=1``
    the input changes at every sample and the state has a kink there; the rule is then the
    exact integral of the product of the linear interpolants (second order). Measured on
    ``harrier-unknown-ab`` at 1 kHz (``python benchmarks/bench_convergence.py``, quoted in
    docs/method.md): ``||P1 - P1*||_F`` is 1.8e-3 with hold 1, 1.7e-8 with hold 2 and 3.9e-13
    with hold 4.

    :meth:`add`, called once per sample, only stores the sample and counts blocks and windows,
    so that it costs a few microseconds on the sampling path. The integrals of every window
    closed since the last request are computed together, vectorized over the windows, when
    the windows are asked for (:meth:`data`, :meth:`condition`, :meth:`noise_covariance`);
    a request for the first ``upto`` windows touches nothing :meth:`add` writes later, so it
    may run in another thread while samples keep arriving.

    Parameters
    ----------
    n, m : int
        State and input dimensions.
    window : float
        Window length in seconds (rounded to whole blocks).
    hold : int
        Samples per input block: 1, 2 or 4.
    delay : int
        Samples between the sample an input is computed at and the sample it acts from
        (``ControllerSettings.input_delay``): 0 or 1. With 1, a window (re)opens at the sample
        after :meth:`start` or :meth:`reopen`, so that every block is held by one input.
    derivatives : sequence of (int, int), optional
        Pairs ``(i, j)``: state ``i`` is the time derivative of state ``j`` (a rate
        synthesized by the rig from a measured angle, through a filter whose lag would bias
        every learned matrix). The windows replace the measured ``x_i`` by the derivative of
        a cubic fitted by least squares to ``x_j`` over ``span`` seconds either side of each
        sample (:func:`local_derivative`), which has no lag; a window therefore closes only
        once ``span`` seconds of samples follow it.
    span : float
        Half-width of the fit in seconds (> 0 when ``derivatives`` are given).
    """

    def __init__(
        self,
        n: int,
        m: int,
        window: float,
        hold: int = 2,
        delay: int = 0,
        *,
        derivatives=(),
        span: float = 0.0,
    ):
        if hold not in (1, 2, 4):
            raise ConfigError("the learning input hold must be 1, 2 or 4 samples")
        if delay not in (0, 1):
            raise ConfigError("the input delay must be 0 or 1 samples")
        self.n, self.m, self.window, self.hold, self.delay = n, m, window, hold, delay
        self.derivatives = tuple((int(i), int(j)) for i, j in derivatives)
        if self.derivatives and not span > 0:
            raise ConfigError("derived rates need a fit span > 0 seconds")
        self._lag = float(span) if self.derivatives else 0.0
        self._opening = False
        self._iu = _triu(n)
        self._clear()

    def _clear(self):
        # a fresh store, never cleared in place: a frozen view in another thread may hold it
        self._s = _Store(self.n, self.m)
        self._upto: int | None = None  # fixed window count of a frozen view

    def frozen(self) -> WindowRecorder:
        """A read-only view of the windows closed so far, for a solve in another thread.

        It reads the same store, but only the windows closed now: samples added later, and a
        later :meth:`start`, do not change what it returns.
        """
        view = copy.copy(self)
        view._upto = self.n_windows
        return view

    def start(self, t: float, x: np.ndarray) -> None:
        """Begin the first window at sample ``(t, x)`` (at the next sample with a delay);
        discards earlier data."""
        self._clear()
        self._open(t, x, continues=False)

    def reopen(self, t: float, x: np.ndarray) -> None:
        """Drop the window in progress and begin a new one at ``(t, x)``; keeps completed ones.

        Parameters
        ----------
        t : float
            Sample time.
        x : ndarray
            Measured state.
        """
        self._open(t, x, continues=False)

    def _open(self, t, x, *, continues):
        if self.delay and not continues and not self._opening:
            self._opening = True  # the input computed now acts from the next sample
            self._in_block = 0
            return
        self._opening = False
        self._first = len(self._s.t)
        if not continues:  # a new run of samples: windows still waiting for theirs are lost
            self._s.runs.append(self._first)
            self._s.pending.clear()
        self._continues = continues
        self._s.t.append(float(t))
        self._s.x.append(np.array(x, dtype=float))
        self._s.u.append(np.full(self.m, np.nan))  # no interval ends at an opening sample
        self._t_open = float(t)
        self._in_block = 0

    @property
    def block_start(self) -> bool:
        """``True`` when the input computed at the last sample acts from the start of a block
        (without a delay: the last sample closed a block)."""
        if self.delay:
            return self._opening or self._in_block == self.hold - 1
        return self._in_block == 0

    def add(self, t: float, x: np.ndarray, u_held: np.ndarray) -> bool:
        """Add the sample ``(t, x)``; ``u_held`` was applied since the previous sample.

        Returns ``True`` when this sample closed a window.
        """
        if self._opening:
            self._open(t, x, continues=False)
            return False
        if self._in_block == 0 and t <= self._s.t[-1]:
            return False  # the sample that (re)opened the window
        s = self._s
        s.t.append(float(t))
        s.x.append(np.array(x, dtype=float))
        s.u.append(np.array(u_held, dtype=float))
        settled = bool(s.pending) and t >= s.pending[0][3]
        if settled:  # derived rates: windows followed by enough samples for the fit
            while s.pending and t >= s.pending[0][3]:
                s.windows.append(s.pending.pop(0)[:3])
        self._in_block += 1
        if self._in_block < self.hold:
            return settled
        self._in_block = 0
        if t - self._t_open + 1e-6 * self.window < self.window:
            return settled
        last = len(s.t) - 1
        if self._lag:
            settle = float(t) + self._lag * (1 - 1e-9)  # times are sums: allow rounding
            s.pending.append((self._first, last, self._continues, settle))
        else:
            s.windows.append((self._first, last, self._continues))
        # the closing sample opens the next window, continuing the run
        self._first, self._continues, self._t_open = last, True, float(t)
        return settled or not self._lag

    @property
    def n_windows(self) -> int:
        """Number of completed windows (of a frozen view: when it was made)."""
        return len(self._s.windows) if self._upto is None else self._upto

    def _integrate(self, upto: int | None) -> int:
        """Integrate the windows closed before the first ``upto`` (by default all that this
        recorder or view can see) that are not integrated yet; return ``upto``."""
        s = self._s
        upto = self.n_windows if upto is None else min(upto, self.n_windows)
        if upto <= s.done:
            return upto
        todo = s.windows[s.done : upto]
        lo, hi = todo[0][0], todo[-1][1]
        lo_prev = max(lo - 1, 0)  # hold 1 differences reach one sample back
        T = np.array(s.t[lo_prev : hi + 1])
        X = self._states(lo_prev, hi)
        U = np.array(s.u[lo_prev : hi + 1])
        offset = lo_prev
        starts = np.array([w[0] for w in todo]) - offset
        ends = np.array([w[1] for w in todo]) - offset
        continues = np.array([w[2] for w in todo])
        lengths = ends - starts
        new: list[tuple] = []
        for L in np.unique(lengths):  # windows of equal sample counts, vectorized
            sel = np.flatnonzero(lengths == L)
            idx = starts[sel, None] + np.arange(L + 1)
            new += self._add_rows(sel, self._window_rows(T[idx], X[idx], U[idx]))
            self._second_differences(T, X, U, starts[sel], int(L), continues[sel])
        s.rows += sorted(new, key=lambda r: r[0])
        s.done = upto
        return upto

    def _states(self, lo: int, hi: int) -> np.ndarray:
        """The states of samples ``lo .. hi``, derived rates replaced (see the class)."""
        s = self._s
        X = np.array(s.x[lo : hi + 1])
        if not self.derivatives:
            return X
        # every sample the fits may reach: a settled window has ``span`` seconds after it
        reach = self._lag * (1 + 1e-9)  # as far as local_derivative looks
        far = bisect.bisect_right(s.t, s.t[hi] + reach, lo=hi)
        near = bisect.bisect_left(s.t, s.t[lo] - reach, hi=lo)
        t = np.array(s.t[near:far])
        x = np.array(s.x[near:far])
        run = np.searchsorted(np.array(s.runs), np.arange(near, far), side="right") - 1
        for i, j in self.derivatives:
            X[:, i] = local_derivative(t, x[:, j], run, self._lag)[lo - near : hi + 1 - near]
        return X

    def _window_rows(self, T, X, U):
        """Integrals of windows of equal length: ``T`` (W, L+1), ``X`` (W, L+1, n), ``U``."""
        q, L = self.hold, T.shape[1] - 1
        nb = L // q
        b0 = np.arange(nb) * q
        Tb = T[:, b0[:, None] + np.arange(q + 1)]  # W x blocks x (q + 1)
        Xb = X[:, b0[:, None] + np.arange(q + 1)]
        ub = U[:, b0 + q]  # the input held over each block (W x blocks x m)
        tau = Tb - T[:, :1, None]
        span = Tb[..., -1] - Tb[..., 0]
        if q == 1:
            h = span
            w = 0.5 * np.stack([h, h], axis=-1)
            a, b = Xb[..., 0, :], Xb[..., 1, :]
            d = b - a
            hh = h[..., None, None]
            bxx = 0.5 * hh * (_outer(a, a) + _outer(b, b)) - hh / 6.0 * _outer(d, d)
        else:
            if q == 2:
                dt = np.diff(Tb, axis=-1)
                w = _simpson(dt[..., 0], dt[..., 1])
            else:
                w = NEWTON_COTES[4] * (span / q)[..., None]
            bxx = np.einsum("wbs,wbsi,wbsj->wbij", w, Xb, Xb)
        wX = np.einsum("wbs,wbsi->wbi", w, Xb)
        wt = w * tau
        wtX = np.einsum("wbs,wbsi->wbi", wt, Xb)
        Sxx = bxx.sum(axis=1)
        Sux = np.einsum("wbj,wbi->wji", ub, wX)
        Sx = wX.sum(axis=1)
        Su = np.einsum("wb,wbj->wj", span, ub)
        Mxx = np.einsum("wbs,wbsi,wbsj->wij", wt, Xb, Xb)
        Mux = np.einsum("wbj,wbi->wji", ub, wtX)
        Mx = wtX.sum(axis=1)
        Mu = np.einsum("wb,wbj->wj", wt.sum(axis=-1), ub)
        x0, x1 = X[:, 0], X[:, -1]
        iu = self._iu
        dxx = _outer(x1, x1)[:, iu[0], iu[1]] - _outer(x0, x0)[:, iu[0], iu[1]]
        return dict(
            dxx=dxx, Ixx=Sxx, Iux=Sux, dx=x1 - x0, Ix=Sx, Iu=Su,
            moments=(Mxx, Mux, Mx, Mu), t0=T[:, 0], duration=T[:, -1] - T[:, 0],
        )  # fmt: skip

    def _add_rows(self, sel, r) -> list[tuple]:
        """Add windows ``sel`` (indices into the batch) to the sums; return their rows."""
        s = self._s
        s.trace_sum += float(np.einsum("wii->", r["Ixx"]))
        R = _regressors(r["Ixx"], r["Iux"], True)
        s.gram += R.T @ R
        fields = [r[f] for f in ("dxx", "Ixx", "Iux", "dx", "Ix", "Iu")]
        fields += list(r["moments"]) + [r["t0"], r["duration"]]
        return [(s.done + int(j),) + tuple(f[k] for f in fields) for k, j in enumerate(sel)]

    def _second_differences(self, T, X, U, starts, L, continues):
        """Moments of the second differences inside the windows (see :meth:`noise_covariance`).

        With ``hold >= 2`` they are taken inside each block, where the input is constant; with
        ``hold = 1`` at every sample whose neighbours are both in the run, the input being
        ``u_before`` up to the sample and ``u_after`` from it on.
        """
        q = self.hold
        if q == 1:
            centre = starts[:, None] + np.arange(L)  # sample k, between k - 1 and k + 1
            keep = np.ones(centre.shape, bool)
            keep[:, 0] = continues
            c = centre[keep]
            u_after, u_before = U[c + 1], U[c]
            h = 0.5 * (T[c + 1] - T[c - 1])
        else:
            first = np.repeat((starts[:, None] + np.arange(0, L, q)).reshape(-1), q - 1)
            c = first + np.tile(np.arange(1, q), len(first) // (q - 1))
            u_after = u_before = U[first + q]  # constant inside the block
            h = (T[first + q] - T[first]) / q
        tp, tk, tn = T[c - 1], T[c], T[c + 1]
        d1 = (tk - tp) / h
        d2 = (tn - tk) / h
        # a missed sample (a real-time overrun) makes one step twice the other: the fit of the
        # curvature on (y_k, u_k, u_k-1) assumes even steps, so such triples are left out
        even = np.abs(d1 - d2) <= 0.05 * (d1 + d2)
        c, d1, d2, u_after, u_before = c[even], d1[even], d2[even], u_after[even], u_before[even]
        slopes1 = (X[c] - X[c - 1]) / d1[:, None]
        slopes2 = (X[c + 1] - X[c]) / d2[:, None]
        # y_k-1 - 2 y_k + y_k+1 on an even grid, scaled to the mean step on an uneven one
        # (sample-time jitter is not noise)
        D = (slopes2 - slopes1) * (0.5 * (d1 + d2))[:, None]
        Y = np.hstack([D, X[c], u_after, u_before])
        self._s.dd_sum += Y.T @ Y
        self._s.dd_count += len(c)

    def relative_noise(self, upto: int | None = None) -> float:
        """:attr:`WindowData.relative_noise` of the first ``upto`` windows (all by default).

        Parameters
        ----------
        upto : int, optional
            Number of windows; by default every closed one.
        """
        self._integrate(upto)
        S = self.noise_covariance(upto)
        return _relative_noise(S, self._s.trace_sum, self._s.done, self.window)

    def noise_covariance(self, upto: int | None = None) -> np.ndarray:
        """Covariance of white measurement noise estimated from the samples so far.

        Second differences ``d_k = y_k-1 - 2 y_k + y_k+1`` inside the blocks of ``hold >= 2``
        samples, where the input is constant, are ``h^2 xddot = h^2 (A^2 x + A B u)`` for a
        linear plant, plus ``O(h^3)``, plus the noise's ``v_k-1 - 2 v_k + v_k+1``; with
        ``hold = 1`` the input changes at ``y_k`` and adds ``h B (u_k - u_k-1)``. Either way
        the rest is linear in ``(y_k, u_k, u_k-1)``, so the residuals of the least-squares fit
        of ``d_k`` on those keep only the noise, whose covariance ``S`` gives
        ``E[r r'] = 6 S``. Without the fit, the curvature of a fast-excited but exact state
        reads as noise of 1e-5 of the state at 1 kHz. Zeros until there are more second
        differences than regressors.

        Parameters
        ----------
        upto : int, optional
            Use the samples of the first ``upto`` windows; by default every closed one.
        """
        self._integrate(upto)
        st = self._s
        n, k = self.n, st.dd_sum.shape[0] - self.n
        if st.dd_count <= k:
            return np.zeros((n, n))
        S = st.dd_sum
        Sdz, Szz = S[:n, n:], S[n:, n:]
        fit = Sdz @ np.linalg.pinv(Szz, rcond=1e-12, hermitian=True) @ Sdz.T
        w, V = np.linalg.eigh(0.5 * (S[:n, :n] - fit + (S[:n, :n] - fit).T))
        # the nearest positive semidefinite matrix (rounding can leave exact data slightly below)
        return (V * np.maximum(w, 0.0)) @ V.T / (6.0 * (st.dd_count - k))

    def condition(self, *, with_input: bool = True, upto: int | None = None) -> tuple[int, float]:
        """:func:`regression_condition` of the first ``upto`` windows (all by default).

        Parameters
        ----------
        with_input : bool
            Include the ``I_xu`` columns.
        upto : int, optional
            Number of windows; by default every closed one.
        """
        self._integrate(upto)
        k = self._s.gram.shape[0] if with_input else self.n * (self.n + 1) // 2
        return gram_condition(self._s.gram[:k, :k])

    def data(self, upto: int | None = None) -> WindowData:
        """The first ``upto`` completed windows (all by default) as arrays.

        Parameters
        ----------
        upto : int, optional
            Number of windows; by default every closed one.
        """
        upto = self._integrate(upto)
        n, m, rows = self.n, self.m, self._s.rows[:upto]
        shapes = [(len(self._iu[0]),), (n, n), (m, n), (n,), (n,), (m,)]
        shapes += [(n, n), (m, n), (n,), (m,), (), ()]
        cols = [
            np.array([r[i + 1] for r in rows], dtype=float).reshape((-1,) + shape)
            for i, shape in enumerate(shapes)
        ]
        return WindowData(
            *cols[:6],
            self.noise_covariance(upto),
            self.window,
            tuple(cols[6:10]),
            cols[10],
            cols[11],
        )


def recorder_for(settings, n: int, m: int, hold: int) -> WindowRecorder:
    """A :class:`WindowRecorder` for a controller's ``settings``
    (:class:`~intuitive_control.method.settings.ControllerSettings`): its window length,
    input delay and derived rates, with ``hold`` samples per input block.

    Parameters
    ----------
    settings : ControllerSettings
        The controller's settings.
    n, m : int
        State and input dimensions.
    hold : int
        Samples per input block.
    """
    return WindowRecorder(
        n,
        m,
        settings.optimize.window,
        hold,
        settings.input_delay,
        derivatives=settings.derivatives,
        span=settings.derivative_span,
    )


class _Store:
    """What a recorder collects: samples, window bounds, integrated rows and their sums."""

    def __init__(self, n: int, m: int):
        self.t: list[float] = []
        self.x: list[np.ndarray] = []
        self.u: list[np.ndarray] = []  # input held over the interval ending at each sample
        self.windows: list[tuple[int, int, bool]] = []  # (first, last sample, continues a run)
        # windows waiting for the samples a derived rate's fit needs, with the time it ends
        self.pending: list[tuple[int, int, bool, float]] = []
        self.runs: list[int] = []  # first sample of every run of samples without a gap
        self.rows: list[tuple] = []  # integrated windows, in order
        self.done = 0  # windows integrated into rows
        # moments of the second differences d and their regressors z = [y_k, u_after, u_before]
        self.dd_sum = np.zeros((2 * n + 2 * m, 2 * n + 2 * m))
        self.dd_count = 0
        self.trace_sum = 0.0
        nr = n * (n + 1) // 2
        self.gram = np.zeros((nr + n * m, nr + n * m))


def local_derivative(t: np.ndarray, y: np.ndarray, run: np.ndarray, span: float) -> np.ndarray:
    """Derivative of ``y`` at every sample: the slope of a cubic fitted by least squares to the
    samples within ``span`` seconds of it that belong to the same run.

    A symmetric fit has no phase lag, unlike a causal rate filter; its errors are the
    smoothing of the signal's higher derivatives over the span and the noise of ``y``
    averaged over the fit. Near the ends of a run the fit is one-sided.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Increasing sample times.
    y : ndarray, shape (N,)
        Samples.
    run : ndarray of int, shape (N,)
        Run label of every sample; fits never cross from one run to another.
    span : float
        Half-width of the fit in seconds.
    """
    lo = np.searchsorted(t, t - span * (1 + 1e-9), side="left")
    hi = np.searchsorted(t, t + span * (1 + 1e-9), side="right")
    width = int((hi - lo).max())
    out = np.empty(len(t))
    step = max(1, 2_000_000 // width)  # rows per batch: a few tens of MB at most
    for a in range(0, len(t), step):
        rows = slice(a, a + step)
        idx = lo[rows, None] + np.arange(width)
        inside = idx < hi[rows, None]
        idx = np.minimum(idx, len(t) - 1)
        inside &= run[idx] == run[rows, None]
        tau = np.where(inside, (t[idx] - t[rows, None]) / span, 0.0)
        V = tau[..., None] ** np.arange(4) * inside[..., None]  # rows x width x 4
        G = np.einsum("nwi,nwj->nij", V, V)
        b = np.einsum("nwi,nw->ni", V, np.where(inside, y[idx], 0.0))
        out[rows] = np.einsum("nj,nj->n", np.linalg.pinv(G, hermitian=True)[:, 1], b) / span
    return out


def _outer(a, b):
    """Batched outer products ``a_i b_j`` over the last axis."""
    return a[..., :, None] * b[..., None, :]


def _relative_noise(S: np.ndarray, trace_sum: float, n_windows: int, window: float) -> float:
    """``sqrt(tr S / mean |y|^2)`` with ``mean |y|^2`` from the summed traces of ``I_xx``."""
    power = trace_sum / (n_windows * window) if n_windows else 0.0
    return float(np.sqrt(np.trace(S) / power)) if power > 0 else 0.0


def _simpson(h1: float, h2: float) -> np.ndarray:
    """Simpson weights for three nodes spaced ``h1`` and ``h2`` (``h/3 [1, 4, 1]`` when equal).

    The exact integral of the parabola through the nodes, so that a real-time loop with
    jittered sample times keeps the fourth-order accuracy of the even grid.
    """
    H = h1 + h2
    return (
        np.stack([2.0 - h2 / h1, H * H / (h1 * h2), 2.0 - h1 / h2], axis=-1) * (H / 6.0)[..., None]
    )


def _regressors(Ixx: np.ndarray, Iux: np.ndarray, with_input: bool) -> np.ndarray:
    """Rows of ``[I_xx (reduced), I_xu]`` for the rank test (batch over windows)."""
    cols = [reduced_coeffs(Ixx)]
    if with_input:
        cols.append(Iux.reshape(Iux.shape[0], -1))
    return np.hstack(cols)


def batch_covariance(U: np.ndarray, resid: np.ndarray, W: np.ndarray, dof: int) -> np.ndarray:
    """Covariance of a least-squares solution ``W U' y`` from its residuals, batch by batch.

    Consecutive windows share an end point, so their noise is correlated and the textbook
    ``sigma^2 (Z'Z)^-1`` misstates the error. The scores ``U_j r_j`` are summed over contiguous
    batches of about ``sqrt(l)`` windows, which captures any correlation shorter than a batch,
    and the covariance is the sum of the outer products of the projected batch sums (a batch
    sandwich).

    Parameters
    ----------
    U : ndarray, shape (l, k)
        Left singular vectors of the (scaled) regressor.
    resid : ndarray, shape (l,)
        Residuals of the regression.
    W : ndarray, shape (p, k)
        Map from the SVD basis to the solution (``V S^-1``, with any column scaling).
    dof : int
        Rows minus fitted unknowns.
    """
    rows = U.shape[0]
    size = int(np.ceil(np.sqrt(rows)))
    batches = np.add.reduceat(U * resid[:, None], np.arange(0, rows, size), axis=0)  # g x k
    g = batches.shape[0]
    if not (dof > 0 and g > 1):
        return np.full((W.shape[0], W.shape[0]), np.inf)
    S = batches @ W.T  # g x p
    return (S.T @ S) * (g / (g - 1)) * (rows / dof)


def gram_condition(G: np.ndarray) -> tuple[int, float]:
    """Rank and condition number of a data matrix ``M`` from its Gram matrix ``G = M'M``,
    after scaling every column of ``M`` to unit norm.

    Parameters
    ----------
    G : ndarray
        Gram matrix ``M'M``.
    """
    d = np.sqrt(np.diag(G))
    if np.any(d == 0) or not np.all(np.isfinite(d)):
        return int(np.sum(d > 0)), np.inf
    lam = np.linalg.eigvalsh(G / np.outer(d, d))
    rank = int(np.sum(lam > lam[-1] * len(lam) * np.finfo(float).eps))
    cond = float(np.sqrt(lam[-1] / lam[0])) if lam[0] > 0 else np.inf
    return rank, cond


def regression_condition(data: WindowData, *, with_input: bool = True) -> tuple[int, float]:
    """Rank and condition number of the column-scaled ``[I_xx, I_xu]`` (seed's rank test).

    Parameters
    ----------
    data : WindowData
        Collected windows.
    with_input : bool
        Include the ``I_xu`` columns.

    Notes
    -----
    The quadratic columns use the reduced ``n(n+1)/2`` representation (the full ``n^2``
    columns repeat by symmetry). With ``with_input=False`` only the quadratic part is checked
    (enough when B is known). Ranks count singular values above about ``1e-7`` of the largest.
    """
    M = _regressors(data.Ixx, data.Iux, with_input)
    return gram_condition(M.T @ M)
