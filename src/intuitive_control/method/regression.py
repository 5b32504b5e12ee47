"""Conditioning and error bars of the windows' regressions: the rank test of the seed on the
column-scaled ``[I_xx, I_xu]``, the column-scaled least squares of the optimize stage's steps,
and the batch covariance of a least-squares solution whose rows share end points.
"""

from __future__ import annotations

import numpy as np

from .linalg import thin_svd
from .windows import WindowData, reduced_coeffs

__all__ = [
    "GRAM_RESOLVED",
    "batch_covariance",
    "gram_condition",
    "regression_condition",
    "singular_condition",
    "regressors",
    "scaled_lstsq",
]


def regressors(Ixx: np.ndarray, Iux: np.ndarray, with_input: bool) -> np.ndarray:
    """Rows of ``[I_xx (reduced), I_xu]`` for the rank test (batch over windows).

    Parameters
    ----------
    Ixx : ndarray, shape (l, n, n)
        ``integral x x' dt`` per window.
    Iux : ndarray, shape (l, m, n)
        ``integral u x' dt`` per window.
    with_input : bool
        Include the ``I_xu`` columns.
    """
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


#: Largest condition number that :func:`gram_condition` resolves with a margin: an eigenvalue
#: ratio of ``1e-12`` in the Gram matrix, ``1e4`` above its rounding. Beyond it (or at a
#: deficient rank) :meth:`~.recorder.WindowRecorder.condition` asks the singular values of the
#: data matrix (:func:`regression_condition`), so that no decision against a condition limit
#: (the certificate's ``1e8``) rests on rounding.
GRAM_RESOLVED = 1e6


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
    """Rank and condition number of the column-scaled ``[I_xx, I_xu]`` (seed's rank test),
    from its singular values.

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
    (enough when B is known). Ranks count singular values above ``max(N, p) eps`` of the
    largest (NumPy's rule). The singular values resolve condition numbers to about ``1e15``,
    the Gram matrix's eigenvalues (:func:`gram_condition`) only to about ``1e7``.
    """
    M = regressors(data.Ixx, data.Iux, with_input)
    return singular_condition(M, M.shape[0])


def singular_condition(M: np.ndarray, rows: int) -> tuple[int, float]:
    """Rank and condition number of a data matrix after scaling its columns to unit norm,
    from the singular values of ``M`` or of a triangular factor ``R`` of it (``M = Q R``:
    the same singular values and column norms, from ``p x p`` numbers instead of ``N x p``).

    Parameters
    ----------
    M : ndarray, shape (r, p)
        The data matrix, or its triangular factor.
    rows : int
        Rows ``N`` of the data matrix (NumPy's rank rule counts singular values above
        ``max(N, p) eps`` of the largest).
    """
    norms = np.linalg.norm(M, axis=0)
    if np.any(norms == 0) or not np.all(np.isfinite(norms)):
        return int(np.sum(norms > 0)), np.inf
    s = np.linalg.svd(M / norms, compute_uv=False)
    rank = int(np.sum(s > s[0] * max(rows, M.shape[1]) * np.finfo(float).eps))
    cond = float(s[0] / s[-1]) if len(s) == M.shape[1] and s[-1] > 0 else np.inf
    return rank, cond


def scaled_lstsq(
    Theta: np.ndarray, Xi: np.ndarray, *, windows: bool = True, rows: int | None = None
) -> tuple[np.ndarray, float, np.ndarray | None]:
    """Column-scaled least squares ``min |Theta p - Xi|``.

    Returns ``(solution, condition, covariance of the solution)``; with ``rows``, of the
    compressed rows of a regression of that many (:mod:`~.compressed`), without covariance.

    Parameters
    ----------
    Theta : ndarray, shape (rows, p)
        The regressor.
    Xi : ndarray, shape (rows,)
        The regressand.
    windows : bool
        Whether the rows are the windows' own equations (see below).
    rows : int or None
        The number of rows the compressed rows stand for, or ``None`` for the rows themselves.

    With ``windows`` (rows that are the windows' own equations) the covariance is the batch
    sandwich ``(A'A)^-1 (sum_g s_g s_g') (A'A)^-1`` with ``s_g = sum_{j in g} a_j r_j`` over
    contiguous batches ``g`` of about ``sqrt(l)`` rows (``a_j`` the rows of the scaled
    regressor, ``r_j`` the residuals): consecutive windows share an end point, so the noise of
    their ``delta_xx`` is a differenced white noise that the usual ``sigma^2 (A'A)^-1``
    misstates. Test-function rows (``windows=False``) average the noise over their support
    and keep the textbook figure: on 30 seeded noisy Harrier batches of 2000 windows its 95 %
    intervals held the true ``P`` in 95 % of cases, the batch sandwich over their ~250 rows
    (16 batches for 18 unknowns) in 82 %. Fewer rows than unknowns give infinite errors.
    """
    compressed = rows is not None
    rows, cols = (Theta.shape[0] if rows is None else rows), Theta.shape[1]
    if rows == 0:
        return np.full(cols, np.nan), np.inf, np.full((cols, cols), np.inf)
    norms = np.linalg.norm(Theta, axis=0)
    norms[norms == 0] = 1.0
    A = Theta / norms
    U, sv, Vt = thin_svd(A)
    keep = sv > sv[0] * max(rows, cols) * np.finfo(float).eps
    z = Vt[keep].T @ ((U[:, keep].T @ Xi) / sv[keep])
    cond = float(sv[0] / sv[-1]) if rows >= cols and sv[-1] > 0 else np.inf
    if compressed:
        return z / norms, cond, None
    resid = Theta @ (z / norms) - Xi
    dof = rows - int(keep.sum())
    W = Vt[keep].T / sv[keep]  # (A'A)^-1 A' = V S^-1 U'
    if windows:
        cov = batch_covariance(U[:, keep], resid, W, dof)
    else:
        cov = (W @ W.T) * (resid @ resid / dof if dof > 0 else np.inf)
    return z / norms, cond, cov / np.outer(norms, norms)
