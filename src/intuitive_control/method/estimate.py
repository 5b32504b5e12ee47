"""Direct integral least squares of ``[A B]`` from the data windows (the plain baseline).

Integrating ``xdot = A x + B u`` over a window ``[t_j-1, t_j]`` gives ::

    x(t_j) - x(t_j-1) = A int x dt + B int u dt,

one linear equation per state and window in the ``n (n + m)`` entries of ``[A B]``, whatever
input was applied (the feedback and the exploration included). Stacking the windows gives an
ordinary least-squares problem with only ``n + m`` regressors, far better conditioned than the
``n(n+1)/2 + mn`` columns of the quadratic (off-policy) regression. The estimate serves two
purposes: it proposes a candidate gain while stabilizing (whose certificate still comes from
the model-free off-policy identity, :mod:`~intuitive_control.method.certify`), and it is
reported beside the model identified from the learned Riccati solutions, so that a user sees
which estimate to trust when.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .linalg import thin_svd
from .modulation import correlated_gram, hat_neighbours
from .windows import WindowData

__all__ = ["LinearEstimate", "integral_least_squares"]


@dataclass(frozen=True)
class LinearEstimate:
    """``[A B]`` estimated by :func:`integral_least_squares`.

    Attributes
    ----------
    A, B : ndarray
        The estimate (``B`` is the given matrix when it was known).
    se_A, se_B : ndarray
        Standard errors of the entries (zeros for a known ``B``).
    condition : float
        Condition number of the column-scaled regressor ``Z = [int x, int u]``.
    n_windows : int
        Windows (or test functions) used.
    unit_covariance : ndarray, shape (p, p)
        ``H``: row ``i`` of the estimated ``[A B]`` (``A`` alone when ``B`` is known,
        ``p = n``; else ``p = n + m``) has the covariance ``residual_variance[i] * H``, rows
        independent (:func:`integral_least_squares`).
    residual_variance : ndarray, shape (n,)
        Residual variance of each state's regression.
    """

    A: np.ndarray
    B: np.ndarray
    se_A: np.ndarray
    se_B: np.ndarray
    condition: float
    n_windows: int
    unit_covariance: np.ndarray
    residual_variance: np.ndarray


def integral_least_squares(data: WindowData, B: np.ndarray | None = None) -> LinearEstimate:
    """Least-squares ``[A B]`` from ``dx = A I_x + B I_u`` over the windows of ``data``.

    Parameters
    ----------
    data : WindowData
        Windows under any input.
    B : ndarray, shape (n, m), optional
        The known input matrix; then only ``A`` is estimated.

    Notes
    -----
    Each state's row of ``[A B]`` is an independent regression on the same regressor
    ``Z = [I_x, I_u]`` (``l`` windows by ``n + m``). Clean windows keep the textbook
    covariance ``sigma_i^2 (Z'Z)^-1`` (``sigma_i^2`` the residual variance of row ``i``).
    Noisy samples are fitted on their test-function equations
    (:meth:`~.windows.WindowData.learning`), whose left side averages the noise over every
    sample instead of differencing two. Neighbouring hats overlap by half, with slopes of
    opposite sign there, so under measurement noise the left side's noise is a differenced
    white noise, ``e_r = W_r+1 - W_r`` with ``W_k`` the noise summed over half ``k``
    (residuals of neighbouring rows correlate by -1/2); a process disturbance adds
    ``int phi_r dw``, which correlates by +1/4 with its neighbours'. A row's covariance is
    ``sigma_i^2 G Z' Omega Z G`` with ``G = (Z'Z)^-1`` and ``Omega`` tridiagonal with the
    residuals' lag-one correlation beside the unit diagonal, within each gap-free run of hats
    (:func:`~.modulation.correlated_gram`); with measurement noise alone that is
    ``(sigma_i^2 / 2) G dZ'dZ G``, ``dZ`` the differences of neighbouring rows. Over 40
    seeded noisy Harrier batches (1000 windows, ``collect`` of the tests) the ``-1/2`` form's
    95 % intervals held the truth in 94.5 % of the entries (A 94.8 %, B 93.8 %); the textbook
    figure held A in 99.5 % and B in 91.9 %.
    """
    data = data.learning()
    n, m = data.Ix.shape[1], data.Iu.shape[1]
    Y = data.dx if B is None else data.dx - data.Iu @ B.T
    Z = np.hstack([data.Ix, data.Iu]) if B is None else data.Ix
    rows, p = Z.shape
    if rows == 0:  # too few windows for one test function
        given = B is not None
        return LinearEstimate(
            np.full((n, n), np.nan),
            np.array(B, dtype=float) if given else np.full((n, m), np.nan),
            np.full((n, n), np.inf),
            np.zeros((n, m)) if given else np.full((n, m), np.inf),
            np.inf,
            0,
            np.full((p, p), np.inf),
            np.full(n, np.inf),
        )
    norms = np.linalg.norm(Z, axis=0)
    norms[norms == 0] = 1.0
    U, sv, Vt = thin_svd(Z / norms)
    keep = sv > sv[0] * max(Z.shape) * np.finfo(float).eps
    theta = (Vt[keep].T @ ((U[:, keep].T @ Y) / sv[keep][:, None])) / norms[:, None]  # p x n
    resid = Z @ theta - Y
    dof = rows - int(keep.sum())
    sigma2 = (resid * resid).sum(axis=0) / dof if dof > 0 else np.full(n, np.inf)
    V = Vt[keep].T / sv[keep] / norms[:, None]
    H = V @ V.T  # (Z'Z)^-1
    if data.span:
        H = H @ correlated_gram(Z, resid, hat_neighbours(data.t0, data.duration)) @ H
    se = np.sqrt(np.outer(np.diag(H), sigma2))  # p x n
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else np.inf
    if keep.sum() < p:
        theta = np.full_like(theta, np.nan)
    A_hat, se_A = theta[:n].T, se[:n].T
    if B is None:
        B_hat, se_B = theta[n:].T, se[n:].T
    else:
        B_hat, se_B = np.array(B, dtype=float), np.zeros((n, m))
    return LinearEstimate(A_hat, B_hat, se_A, se_B, cond, rows, H, sigma2)
