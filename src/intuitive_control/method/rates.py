"""Derived rates: a rate the rig synthesizes from a measured angle through a filter, whose lag
would bias every learned matrix, is replaced in the windows by the slope of a cubic fitted to
the angle around each sample, which has no lag.
"""

from __future__ import annotations

import bisect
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
