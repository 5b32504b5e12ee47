"""Quadrature of the data windows: the integrals of ``x x'``, ``u x'``, ``x`` and ``u`` over
windows of samples, with the closed Newton-Cotes rule that is exact over the input hold.

Inside a block of ``hold`` samples the input is constant and the state smooth, so a block's
integrals use Simpson's rule for ``hold=2`` (on the block's actual sample times) and Boole's
for ``hold=4``, exact to fourth or sixth order in the sample time. With ``hold=1`` the input
changes at every sample and the state has a kink there; the rule is then the exact integral of
the product of the linear interpolants (second order).
"""

from __future__ import annotations

import numpy as np

__all__ = ["NEWTON_COTES", "window_integrals"]

#: Newton-Cotes weights (times the sample interval) for an input held over ``q`` samples.
NEWTON_COTES = {
    2: np.array([1.0, 4.0, 1.0]) / 3.0,
    4: np.array([7.0, 32.0, 12.0, 32.0, 7.0]) * 2.0 / 45.0,
}


def window_integrals(T: np.ndarray, X: np.ndarray, U: np.ndarray, hold: int) -> dict:
    """Integrals of windows of equal length, vectorized over the windows.

    Parameters
    ----------
    T : ndarray, shape (W, L+1)
        Sample times of each window (``L`` a multiple of ``hold``).
    X : ndarray, shape (W, L+1, n)
        States at those times.
    U : ndarray, shape (W, L+1, m)
        Input held over the interval ending at each sample.
    hold : int
        Samples per input block: 1, 2 or 4.

    Returns
    -------
    dict
        ``dxx``, ``Ixx``, ``Iux``, ``dx``, ``Ix``, ``Iu`` per window (as
        :class:`~.windows.WindowData`), their first ``moments`` about each window's start,
        ``t0`` and ``duration``.
    """
    q, L = hold, T.shape[1] - 1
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
    iu = np.triu_indices(X.shape[-1])
    dxx = _outer(x1, x1)[:, iu[0], iu[1]] - _outer(x0, x0)[:, iu[0], iu[1]]
    return dict(
        dxx=dxx, Ixx=Sxx, Iux=Sux, dx=x1 - x0, Ix=Sx, Iu=Su,
        moments=(Mxx, Mux, Mx, Mu), t0=T[:, 0], duration=T[:, -1] - T[:, 0],
    )  # fmt: skip


def _outer(a, b):
    """Batched outer products ``a_i b_j`` over the last axis."""
    return a[..., :, None] * b[..., None, :]


def _simpson(h1: float, h2: float) -> np.ndarray:
    """Simpson weights for three nodes spaced ``h1`` and ``h2`` (``h/3 [1, 4, 1]`` when equal).

    The exact integral of the parabola through the nodes, so that a real-time loop with
    jittered sample times keeps the fourth-order accuracy of the even grid.
    """
    H = h1 + h2
    return (
        np.stack([2.0 - h2 / h1, H * H / (h1 * h2), 2.0 - h1 / h2], axis=-1) * (H / 6.0)[..., None]
    )
