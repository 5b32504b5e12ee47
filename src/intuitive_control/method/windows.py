"""Data windows of the optimize stage: integrals of ``x x'`` and ``u x'`` from samples.

Every window of length ``T`` gives one row of the learning regression (seed Eqs. 4.24-4.26):
``delta_xx`` (the change of ``x'Px`` in reduced coordinates), ``I_xx`` and ``I_xu``. The
recorder integrates its own samples with the closed Newton-Cotes rule that is exact over the
input hold (trapezoid for hold 1, Simpson for hold 2, Boole for hold 4).
"""

from __future__ import annotations

from dataclasses import dataclass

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
        Start time and length of each window.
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
        are returned as they are.
        """
        if self.span or self.moments is None or not self.noisy:
            return self
        return self.modulated(MODULATION_SPAN)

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
        moments (it cannot be modulated again).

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
    """Accumulates the integrals of Eqs. 4.24-4.26 from samples, window by window.

    The input is held constant over blocks of ``hold`` samples; inside a block the state is
    smooth, so the block's integrals use a closed Newton-Cotes rule (Simpson for ``hold=2``,
    on the block's actual sample times; Boole for ``hold=4``), exact to fourth or sixth order
    in the sample time. With ``hold=1``
    the input changes at every sample and the state has a kink there; the rule is then the
    exact integral of the product of the linear interpolants (second order). Measured on
    ``harrier-unknown-ab`` at 1 kHz (``python benchmarks/bench_convergence.py``, quoted in
    docs/method.md): ``||P1 - P1*||_F`` is 1.8e-3 with hold 1, 1.7e-8 with hold 2 and 3.9e-13
    with hold 4.

    Parameters
    ----------
    n, m : int
        State and input dimensions.
    window : float
        Window length in seconds (rounded to whole blocks).
    hold : int
        Samples per input block: 1, 2 or 4.
    """

    def __init__(self, n: int, m: int, window: float, hold: int = 2):
        if hold not in (1, 2, 4):
            raise ConfigError("the learning input hold must be 1, 2 or 4 samples")
        self.n, self.m, self.window, self.hold = n, m, window, hold
        self._iu = _triu(n)
        self._rows_dxx: list[np.ndarray] = []
        self._rows_xx: list[np.ndarray] = []
        self._rows_ux: list[np.ndarray] = []
        self._rows_lin: list[np.ndarray] = []
        self._rows_mom: list[tuple] = []
        self._rows_time: list[tuple] = []
        # moments of the second differences d and their regressors z = [y_k, u_after, u_before]
        self._dd_sum = np.zeros((2 * n + 2 * m, 2 * n + 2 * m))
        self._dd_count = 0
        self._previous = None  # (t, y, u) of the sample before the block (hold 1)
        self._trace_sum = 0.0
        nr = n * (n + 1) // 2
        self._gram = np.zeros((nr + n * m, nr + n * m))

    def start(self, t: float, x: np.ndarray) -> None:
        """Begin the first window at sample ``(t, x)``; discards earlier data."""
        self._rows_dxx.clear()
        self._rows_xx.clear()
        self._rows_ux.clear()
        self._rows_lin.clear()
        self._rows_mom.clear()
        self._rows_time.clear()
        self._gram[:] = 0.0
        self._dd_sum[:] = 0.0
        self._dd_count = 0
        self._previous = None
        self._trace_sum = 0.0
        self._open(t, np.array(x, dtype=float))

    def reopen(self, t: float, x: np.ndarray) -> None:
        """Drop the window in progress and begin a new one at ``(t, x)``; keeps completed ones.

        Parameters
        ----------
        t : float
            Sample time.
        x : ndarray
            Measured state.
        """
        self._previous = None
        self._open(t, np.array(x, dtype=float))

    def _open(self, t, x):
        self._t_window_start = t
        self._x0 = x
        self._xbar0 = np.outer(x, x)[self._iu]
        self._Sxx = np.zeros((self.n, self.n))
        self._Sux = np.zeros((self.m, self.n))
        self._Sx = np.zeros(self.n)
        self._Su = np.zeros(self.m)
        self._moments = [np.zeros((self.n, self.n)), np.zeros((self.m, self.n))]
        self._moments += [np.zeros(self.n), np.zeros(self.m)]
        self._block_x = [x]
        self._block_t0 = t
        self._block_t = [t]

    @property
    def block_start(self) -> bool:
        """``True`` when the next input may change (the last sample closed a block)."""
        return len(self._block_x) == 1

    def add(self, t: float, x: np.ndarray, u_held: np.ndarray) -> bool:
        """Add the sample ``(t, x)``; ``u_held`` was applied since the previous sample.

        Returns ``True`` when this sample closed a window.
        """
        x = np.array(x, dtype=float)
        if len(self._block_x) == 1 and t <= self._block_t0:
            return False  # the sample that (re)opened the window
        self._block_x.append(x)
        self._block_t.append(t)
        if len(self._block_x) <= self.hold:
            return False
        X = np.array(self._block_x)
        h = (t - self._block_t0) / self.hold
        tau = np.array(self._block_t) - self._t_window_start
        if self.hold == 1:
            a, b = X
            d = b - a
            bxx = 0.5 * h * (np.outer(a, a) + np.outer(b, b)) - h / 6.0 * np.outer(d, d)
            bux = 0.5 * h * np.outer(u_held, a + b)
            self._Sx += 0.5 * h * (a + b)
            wt = 0.5 * h * tau  # first moments by the trapezoid rule
            if self._previous is not None:  # the second difference around a, where u changed
                tp, yp, up = self._previous
                T = np.array([tp, self._block_t0, t])
                self._add_second_differences(T, np.array([yp, a, b]), u_held, up)
            self._previous = (self._block_t0, a, u_held)
        else:
            w = _simpson(*np.diff(self._block_t)) if self.hold == 2 else NEWTON_COTES[4] * h
            wt = w * tau
            wX = w @ X
            bxx = (X.T * w) @ X
            bux = np.outer(u_held, wX)
            self._Sx += wX
            self._add_second_differences(np.array(self._block_t), X, u_held, u_held)
        self._Sxx += bxx
        self._Sux += bux
        self._Su += (self.hold * h) * u_held
        wtX = wt @ X
        self._moments[0] += (X.T * wt) @ X
        self._moments[1] += np.outer(u_held, wtX)
        self._moments[2] += wtX
        self._moments[3] += wt.sum() * u_held
        self._block_x = [x]
        self._block_t0 = t
        self._block_t = [t]
        if t - self._t_window_start + 1e-6 * self.window < self.window:
            return False
        self._rows_dxx.append(np.outer(x, x)[self._iu] - self._xbar0)
        self._rows_xx.append(self._Sxx)
        self._trace_sum += float(np.trace(self._Sxx))
        self._rows_ux.append(self._Sux)
        self._rows_lin.append(np.concatenate([x - self._x0, self._Sx, self._Su]))
        self._rows_mom.append(tuple(self._moments))
        self._rows_time.append((self._t_window_start, t - self._t_window_start))
        row = _regressors(self._Sxx[None], self._Sux[None], True)[0]
        self._gram += np.outer(row, row)
        self._open(t, x)
        return True

    def _add_second_differences(self, T, X, u_after, u_before) -> None:
        """Moments of the second differences of samples ``X`` at times ``T`` (see
        :meth:`noise_covariance`); the input is ``u_before`` up to the second sample and
        ``u_after`` from it on (equal inside a block)."""
        h = (T[-1] - T[0]) / (len(T) - 1)
        dt = np.diff(T)[:, None] / h
        slopes = np.diff(X, axis=0) / dt
        # y_k-1 - 2 y_k + y_k+1 on an even grid, scaled to the mean step on an uneven one
        # (sample-time jitter is not noise)
        D = (slopes[1:] - slopes[:-1]) * (0.5 * (dt[1:] + dt[:-1]))
        k = D.shape[0]
        Y = np.hstack(
            [
                D,
                X[1:-1],
                np.broadcast_to(u_after, (k, self.m)),
                np.broadcast_to(u_before, (k, self.m)),
            ]
        )
        self._dd_sum += Y.T @ Y
        self._dd_count += k

    def relative_noise(self) -> float:
        """:attr:`WindowData.relative_noise` of the windows so far, in O(1)."""
        return _relative_noise(
            self.noise_covariance(), self._trace_sum, self.n_windows, self.window
        )

    def noise_covariance(self) -> np.ndarray:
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
        """
        n, k = self.n, self._dd_sum.shape[0] - self.n
        if self._dd_count <= k:
            return np.zeros((n, n))
        S = self._dd_sum
        Sdz, Szz = S[:n, n:], S[n:, n:]
        fit = Sdz @ np.linalg.pinv(Szz, rcond=1e-12, hermitian=True) @ Sdz.T
        w, V = np.linalg.eigh(0.5 * (S[:n, :n] - fit + (S[:n, :n] - fit).T))
        # the nearest positive semidefinite matrix (rounding can leave exact data slightly below)
        return (V * np.maximum(w, 0.0)) @ V.T / (6.0 * (self._dd_count - k))

    def condition(self, *, with_input: bool = True) -> tuple[int, float]:
        """:func:`regression_condition` of the windows so far, in O(1) per call."""
        k = self._gram.shape[0] if with_input else self.n * (self.n + 1) // 2
        return gram_condition(self._gram[:k, :k])

    @property
    def n_windows(self) -> int:
        """Number of completed windows."""
        return len(self._rows_dxx)

    def data(self) -> WindowData:
        """The completed windows as arrays."""
        n, m = self.n, self.m
        lin = np.array(self._rows_lin).reshape(-1, 2 * n + m)
        return WindowData(
            np.array(self._rows_dxx).reshape(-1, len(self._iu[0])),
            np.array(self._rows_xx).reshape(-1, n, n),
            np.array(self._rows_ux).reshape(-1, m, n),
            lin[:, :n],
            lin[:, n : 2 * n],
            lin[:, 2 * n :],
            self.noise_covariance(),
            self.window,
            tuple(
                np.array([r[i] for r in self._rows_mom]).reshape((-1,) + shape)
                for i, shape in enumerate([(n, n), (m, n), (n,), (m,)])
            ),
            *np.array(self._rows_time).reshape(-1, 2).T,
        )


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
    return np.array([2.0 - h2 / h1, H * H / (h1 * h2), 2.0 - h1 / h2]) * (H / 6.0)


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
