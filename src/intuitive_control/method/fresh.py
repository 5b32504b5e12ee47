"""The fresh regression of validation from its Kronecker structure.

Validation regresses every fresh window's change of ``x x'`` on ``(A, B)``
(:func:`~.validate.fresh_regression`): with ``Theta = [A B]`` and ``Z = [I_xx; I_xu]`` of a
window, its rows are the upper triangle of ``L = X + X'``, ``X = Theta Z``. That matrix has
``n(n+1)/2`` rows per window and ``n(n+m)`` columns (for ``n = 30``, ``m = 4``: 465 rows a
window, 1020 columns), and its singular values cost far more than the windows' sampling.
Its Gram matrix needs only the sum over windows of ``vec Z vec Z'``: with ``T[c,j,c',j'] =
sum Z[c,j] Z[c',j']``, ``sum_{i<=j} L_ij^2 = |X|^2 + tr(X X) + 2 sum_i X_ii^2`` gives ::

    G[(a,c),(a',c')] = delta_aa' (sum_j T[c,j,c',j] + 2 T[c,a,c',a]) + T[c,a',c',a]

and the regression's right side is ``2 sum Y Z'`` for the symmetric ``Y`` whose upper
triangle holds the rows' targets (off the diagonal halved). Where the Gram matrix resolves
the column-scaled condition number (:data:`~.regression.GRAM_RESOLVED`, 1e6, far inside
:data:`~.validate.DETERMINED`'s 1e10) it decides that the fresh windows determine ``(A, B)``
and its normal equations, refined twice on the residuals of the structured rows (each step
shrinks the error by about ``cond^2 eps``), give their least-squares estimate. Elsewhere the
singular values come from a triangular factor of the full regression beside its target
(:class:`FreshFactor`), updated with the windows closed since the last check rather than
refactored: each window's rows are built from their structure (:func:`regression_rows`: row
``(i, j)`` holds ``Z[:, j]`` in the block of row ``i`` of ``Theta`` and ``Z[:, i]`` in that of row
``j``), a few windows at a time, and a QR of the factor above them replaces it (LAPACK's
``dtpqrt``, which skips the triangle's zeros: a quarter less time than a QR of the stacked
rows at ``n = 30``, ``m = 4``). Over a validation the rows are factored once, whatever the
number of checks.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg.lapack import dtpqrt

from .regression import GRAM_RESOLVED, gram_condition
from .windows import WindowData

__all__ = [
    "CHUNK_ROWS",
    "REFINEMENTS",
    "TPQRT_BLOCK",
    "FreshFactor",
    "gram_determines",
    "regression_rows",
    "structured_estimate",
]

#: Refinement steps of the normal equations' solution on the structured residuals.
REFINEMENTS = 2

#: Rows of the full fresh regression built and factored together by :class:`FreshFactor`
#: (at least one window's): 8192 rows of 1021 columns (``n = 30``, ``m = 4``) are 67 MB.
CHUNK_ROWS = 8192

#: Block size of LAPACK's ``dtpqrt`` in :class:`FreshFactor` (its blocked reflectors).
TPQRT_BLOCK = 64


def _factors(data: WindowData) -> np.ndarray:
    """``Z = [I_xx; I_xu]`` of every window, shape ``(l, n + m, n)``."""
    return np.concatenate([data.Ixx, data.Iux], axis=1)


def _gram(Z: np.ndarray) -> np.ndarray:
    """Gram matrix of the fresh regression in the order of ``vec Theta`` (row by row)."""
    windows, N, n = Z.shape
    Y = Z.reshape(windows, N * n)
    T = (Y.T @ Y).reshape(N, n, N, n)
    G = np.ascontiguousarray(T.transpose(3, 0, 1, 2))  # [a, c, a', c'] = T[c, a', c', a]
    S = np.einsum("cjdj->cd", T)
    D = np.einsum("cada->acd", T)
    idx = np.arange(n)
    G[idx, :, idx, :] += S[None] + 2.0 * D
    return G.reshape(n * N, n * N)


def _rows(Z: np.ndarray, Theta: np.ndarray) -> np.ndarray:
    """The rows ``L[triu]`` that ``Theta = [A B]`` predicts, shape ``(l, n(n+1)/2)``."""
    X = Theta @ Z
    iu = np.triu_indices(Z.shape[-1])
    return (X + np.swapaxes(X, 1, 2))[:, iu[0], iu[1]]


def _transposed(Z: np.ndarray, r: np.ndarray) -> np.ndarray:
    """``H' r`` for rows ``r`` of shape ``(l, n(n+1)/2)``, as a matrix like ``Theta``."""
    n = Z.shape[-1]
    iu = np.triu_indices(n)
    Y = np.zeros((r.shape[0], n, n))
    Y[:, iu[0], iu[1]] = np.where(iu[0] == iu[1], 1.0, 0.5) * r
    Y = Y + np.swapaxes(np.triu(Y, 1), 1, 2)
    return 2.0 * np.einsum("lij,lcj->ic", Y, Z)


def regression_rows(Z: np.ndarray) -> np.ndarray:
    """The full fresh regression of windows ``Z = [I_xx; I_xu]`` (shape ``(l, n + m, n)``):
    a row per window and upper-triangle entry ``(i, j)`` of ``L = X + X'``, ``X = Theta Z``,
    a column per entry of ``A`` and then of ``B`` (row by row), as
    :func:`~.validate.fresh_regression` builds them one column at a time.

    Parameters
    ----------
    Z : ndarray, shape (l, n + m, n)
        The windows' ``I_xx`` above their ``I_xu``.
    """
    windows, N, n = Z.shape
    i, j = np.triu_indices(n)
    r = np.arange(i.size)
    H = np.zeros((windows, i.size, n, N))
    H[:, r, i, :] = np.swapaxes(Z[:, :, j], 1, 2)  # dL_ij / dTheta[i, c] = Z[c, j]
    H[:, r, j, :] += np.swapaxes(Z[:, :, i], 1, 2)  # dL_ij / dTheta[j, c] = Z[c, i]
    H = H.reshape(windows * i.size, n, N)
    return np.hstack([H[:, :, :n].reshape(-1, n * n), H[:, :, n:].reshape(-1, n * (N - n))])


class FreshFactor:
    """Triangular factor ``R`` of the full fresh regression beside its target, ``[H, y] =
    Q R``, over a recorder's first windows, updated as windows arrive (see the module's
    docstring).

    ``R`` has the singular values and the column norms of ``[H, y]`` and solves its
    least-squares problem. The columns are not scaled before the QR (Householder's QR is
    column by column backward stable, so ``R D^-1`` is the factor of ``H D^-1`` to rounding):
    the scaling changes as windows arrive, the factor does not.
    """

    def __init__(self):
        self.R: np.ndarray | None = None
        self.windows = 0
        self._last: np.ndarray | None = None  # the last factored window's target row

    def update(self, data: WindowData) -> np.ndarray:
        """``R`` over every window of ``data``, whose first windows must be those factored
        already (else it is made afresh).

        Parameters
        ----------
        data : WindowData
            The fresh windows, as learned from (clean: their own rows).
        """
        Z = _factors(data)
        windows, nr = Z.shape[0], data.dxx.shape[1]
        if self.windows and not (
            self.windows <= windows and np.array_equal(data.dxx[self.windows - 1], self._last)
        ):
            self.R, self.windows = None, 0
        chunk, p = max(1, CHUNK_ROWS // nr), Z.shape[1] * Z.shape[2]
        for lo in range(self.windows, windows, chunk):
            hi = min(windows, lo + chunk)
            square = self.R is not None and self.R.shape[0] == p + 1
            top = 0 if self.R is None or square else self.R.shape[0]
            M = np.empty((top + (hi - lo) * nr, p + 1), order="F")  # [R; new windows' rows]
            if top:
                M[:top] = self.R
            M[top:, :p] = regression_rows(Z[lo:hi])
            M[top:, p] = data.dxx[lo:hi].ravel()
            if square:  # LAPACK's QR of a triangle above a block, which skips its zeros
                R, _, _, info = dtpqrt(0, min(TPQRT_BLOCK, p + 1), self.R, M)
                if info != 0:
                    raise np.linalg.LinAlgError(f"dtpqrt failed (info {info})")
                self.R = np.asfortranarray(np.triu(R))
            else:
                self.R = np.asfortranarray(np.linalg.qr(M, mode="r"))
        if windows > self.windows:
            self.windows, self._last = windows, data.dxx[windows - 1].copy()
        return self.R


def _resolved(data: WindowData):
    """``(Z, G)`` when the Gram matrix resolves the regression as determined, else ``None``."""
    Z = _factors(data)
    windows, N, n = Z.shape
    finite = np.all(np.isfinite(Z)) and np.all(np.isfinite(data.dxx))
    if windows * n * (n + 1) // 2 < n * N or not finite:
        return None
    G = _gram(Z)
    rank, cond = gram_condition(G)
    return (Z, G) if rank == G.shape[0] and cond <= GRAM_RESOLVED else None


def gram_determines(data: WindowData) -> bool:
    """Whether the Gram matrix of the fresh windows' regression shows ``(A, B)`` determined
    (column-scaled condition within :data:`~.regression.GRAM_RESOLVED`); ``False`` also
    where it cannot tell (the caller asks the full regression's singular values).

    Parameters
    ----------
    data : WindowData
        The fresh windows, as learned from (clean: their own rows).
    """
    return _resolved(data) is not None


def structured_estimate(data: WindowData) -> tuple[np.ndarray, np.ndarray] | None:
    """The fresh windows' least-squares ``(A, B)`` where :func:`gram_determines` holds, else
    ``None``.

    Parameters
    ----------
    data : WindowData
        The fresh windows, as learned from (clean: their own rows).
    """
    resolved = _resolved(data)
    if resolved is None:
        return None
    Z, G = resolved
    n, N = Z.shape[2], Z.shape[1]
    d = np.sqrt(np.diag(G))
    Gs = G / np.outer(d, d)
    Theta = np.zeros((n, N))
    r = data.dxx
    for _ in range(REFINEMENTS + 1):
        step = np.linalg.solve(Gs, _transposed(Z, r).ravel() / d) / d
        Theta = Theta + step.reshape(n, N)
        r = data.dxx - _rows(Z, Theta)
    return Theta[:, :n], Theta[:, n:]
