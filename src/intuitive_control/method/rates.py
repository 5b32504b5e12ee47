"""Derived rates: a rate the rig synthesizes from a measured angle through a filter, whose lag
would bias every learned matrix, is replaced in the windows by the slope of a cubic fitted to
the angle around each sample, which has no lag.
"""

from __future__ import annotations

import bisect
import functools
from collections.abc import Sequence

import numpy as np

__all__ = ["derived_states", "local_derivative"]


def derived_states(
    t: Sequence[float],
    x: Sequence[np.ndarray],
    runs: Sequence[int],
    lo: int,
    hi: int,
    derivatives: Sequence[tuple[int, int]],
    span: float,
) -> np.ndarray:
    """The states of samples ``lo .. hi``, each derived rate replaced by the
    :func:`local_derivative` of its angle.

    Parameters
    ----------
    t : sequence of float
        Increasing times of every sample recorded.
    x : sequence of ndarray
        The measured states at those times.
    runs : sequence of int
        First sample of every run of samples without a gap.
    lo, hi : int
        First and last sample wanted.
    derivatives : sequence of (int, int)
        Pairs ``(i, j)``: state ``i`` is the time derivative of state ``j``.
    span : float
        Half-width of the fit in seconds; samples within ``span`` of ``lo`` and ``hi`` are
        read too.
    """
    X = np.array(x[lo : hi + 1])
    if not derivatives:
        return X
    # every sample the fits may reach: a settled window has ``span`` seconds after it
    reach = span * (1 + 1e-9)  # as far as local_derivative looks
    far = bisect.bisect_right(t, t[hi] + reach, lo=hi)
    near = bisect.bisect_left(t, t[lo] - reach, hi=lo)
    times = np.array(t[near:far])
    states = np.array(x[near:far])
    run = np.searchsorted(np.array(runs), np.arange(near, far), side="right") - 1
    for i, j in derivatives:
        X[:, i] = local_derivative(times, states[:, j], run, span)[lo - near : hi + 1 - near]
    return X


def local_derivative(t: np.ndarray, y: np.ndarray, run: np.ndarray, span: float) -> np.ndarray:
    """Derivative of ``y`` at every sample: the slope of a cubic fitted by least squares to the
    samples within ``span`` seconds of it that belong to the same run.

    A symmetric fit has no phase lag, unlike a causal rate filter; its errors are the
    smoothing of the signal's higher derivatives over the span and the noise of ``y``
    averaged over the fit. Near the ends of a run the fit is one-sided.

    A sample whose fit reaches ``M`` samples to each side on an even grid (every interval
    within :data:`EVEN_GRID` of the others) has the fixed weights of its ``M``
    (:func:`_even_weights`, a Savitzky-Golay filter: the fit does not change when its abscissa
    is scaled), applied to its window and divided by the window's mean interval; the others
    (run ends, jittered times) are fitted one by one. On sample times ``k h`` the two agree
    to rounding.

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
    t, y, run = np.asarray(t, dtype=float), np.asarray(y, dtype=float), np.asarray(run)
    lo = np.searchsorted(t, t - span * (1 + 1e-9), side="left")
    hi = np.searchsorted(t, t + span * (1 + 1e-9), side="right")
    out = np.empty(len(t))
    rows = np.arange(len(t))
    half = rows - lo
    done = np.zeros(len(t), dtype=bool)
    symmetric = (half >= 2) & (hi - 1 - rows == half)
    for M in np.unique(half[symmetric]).tolist():
        at = np.flatnonzero(symmetric & (half == M))
        d = np.diff(t[at[0] - M : at[-1] + M + 1])
        gaps = np.lib.stride_tricks.sliding_window_view(d, 2 * M)[at - at[0]]
        dmin, dmax = gaps.min(axis=1), gaps.max(axis=1)
        at = at[(dmin > 0) & (dmax - dmin <= EVEN_GRID * dmin) & (run[at - M] == run[at + M])]
        # a sum in a fixed order, term by term: a row's value does not depend on which rows
        # are computed with it (a matrix product's blocking would)
        slope = np.zeros(len(at))
        for j, w in enumerate(_even_weights(M).tolist()):
            slope += w * y[at + (j - M)]
        out[at] = slope / ((t[at + M] - t[at - M]) / (2 * M))
        done[at] = True
    rest = np.flatnonzero(~done)
    if rest.size:
        out[rest] = _fitted(t, y, run, span, lo, hi, rest)
    return out


#: Largest spread of the intervals, relative to the shortest, of a window fitted with the
#: fixed weights of an even grid: the slope is then the one-by-one fit's within about this
#: much of itself. Sample times ``k h`` are rounded to 1e-11 of a 1 ms interval at 100 s and
#: 4e-9 after 3 hours; a real-time loop's jitter (microseconds) is far above it.
EVEN_GRID = 1e-8


@functools.lru_cache(maxsize=16)
def _even_weights(M: int) -> np.ndarray:
    """Weights of the slope at the centre of a cubic fitted to ``2 M + 1`` samples one unit
    apart (multiply by the samples, divide by the interval)."""
    tau = np.arange(-M, M + 1, dtype=float)
    V = tau[:, None] ** np.arange(4)
    weights = np.linalg.pinv(V.T @ V, hermitian=True)[1] @ V.T
    weights.setflags(write=False)
    return weights


def _fitted(t, y, run, span, lo, hi, which) -> np.ndarray:
    """The fits of the samples ``which``, one by one (:func:`local_derivative`)."""
    width = int((hi[which] - lo[which]).max())
    out = np.empty(len(which))
    step = max(1, 2_000_000 // width)  # rows per batch: a few tens of MB at most
    for a in range(0, len(which), step):
        rows = which[a : a + step]
        idx = lo[rows, None] + np.arange(width)
        inside = idx < hi[rows, None]
        idx = np.minimum(idx, len(t) - 1)
        inside &= run[idx] == run[rows, None]
        tau = np.where(inside, (t[idx] - t[rows, None]) / span, 0.0)
        V = tau[..., None] ** np.arange(4) * inside[..., None]  # rows x width x 4
        G = np.einsum("nwi,nwj->nij", V, V)
        b = np.einsum("nwi,nw->ni", V, np.where(inside, y[idx], 0.0))
        out[a : a + step] = np.einsum("nj,nj->n", np.linalg.pinv(G, hermitian=True)[:, 1], b) / span
    return out
