"""Measurement noise estimated from the samples: second differences inside the windows, the
covariance of the noise they leave after the plant's curvature is fitted away, and the floor
from which data count as noisy.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "NOISE_FLOOR",
    "covariance_from_moments",
    "noise_to_signal",
    "second_difference_moments",
]

#: Estimated measurement noise, relative to the measured state, from which data count as noisy
#: (:attr:`~.windows.WindowData.noisy`). Second differences of noise-free samples at 1 kHz put
#: the estimate near 1e-7; below the floor the windows' exact rows are the more precise.
NOISE_FLOOR = 1e-6


def second_difference_moments(
    T: np.ndarray,
    X: np.ndarray,
    U: np.ndarray,
    starts: np.ndarray,
    L: int,
    continues: np.ndarray,
    hold: int,
) -> tuple[np.ndarray, int]:
    """Moments of the second differences inside windows of ``L`` samples and their regressors.

    With ``hold >= 2`` they are taken inside each block, where the input is constant; with
    ``hold = 1`` at every sample whose neighbours are both in the run, the input being
    ``u_before`` up to the sample and ``u_after`` from it on.

    Parameters
    ----------
    T : ndarray, shape (N,)
        Sample times.
    X : ndarray, shape (N, n)
        States.
    U : ndarray, shape (N, m)
        Input held over the interval ending at each sample.
    starts : ndarray of int
        First sample of each window.
    L : int
        Samples per window after its first.
    continues : ndarray of bool
        Per window: it continues a run (the sample before its first is in the run).
    hold : int
        Samples per input block.

    Returns
    -------
    moments : ndarray, shape (2n + 2m, 2n + 2m)
        ``Y'Y`` of the rows ``Y = [d_k, y_k, u_after, u_before]``.
    count : int
        Number of second differences.
    """
    q = hold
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
    return Y.T @ Y, len(c)


def covariance_from_moments(moments: np.ndarray, count: int, n: int) -> np.ndarray:
    """Covariance of white measurement noise from the moments of the second differences.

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
    moments : ndarray, shape (2n + 2m, 2n + 2m)
        Summed :func:`second_difference_moments`.
    count : int
        Summed number of second differences.
    n : int
        State dimension.
    """
    k = moments.shape[0] - n
    if count <= k:
        return np.zeros((n, n))
    S = moments
    Sdz, Szz = S[:n, n:], S[n:, n:]
    fit = Sdz @ np.linalg.pinv(Szz, rcond=1e-12, hermitian=True) @ Sdz.T
    w, V = np.linalg.eigh(0.5 * (S[:n, :n] - fit + (S[:n, :n] - fit).T))
    # the nearest positive semidefinite matrix (rounding can leave exact data slightly below)
    return (V * np.maximum(w, 0.0)) @ V.T / (6.0 * (count - k))


def noise_to_signal(S: np.ndarray, trace_sum: float, n_windows: int, window: float) -> float:
    """``sqrt(tr S / mean |y|^2)`` with ``mean |y|^2`` from the summed traces of ``I_xx``.

    Parameters
    ----------
    S : ndarray, shape (n, n)
        Noise covariance.
    trace_sum : float
        Sum over the windows of ``tr I_xx``.
    n_windows : int
        Number of windows.
    window : float
        Window length in seconds.
    """
    power = trace_sum / (n_windows * window) if n_windows else 0.0
    return float(np.sqrt(np.trace(S) / power)) if power > 0 else 0.0
