"""Cheap proof that a running Gram matrix is too poorly conditioned: Rayleigh quotients.

A phase tests at every closed window whether its column-scaled regression is conditioned
within ``max_condition`` (:meth:`~.phase.PhaseLearner.decide`). From the running Gram matrix
that is an eigenvalue problem of size ``n(n+1)/2 + mn`` per window: 585 unknowns for
``n = 30``, ``m = 4``, where the eigenvalues cost far more than the window's sampling. While
the data are far from that limit one product with the eigenvectors kept from the last full
test proves it: for unit vectors ``v`` and ``w`` and the scaled Gram matrix ``G``,
``lambda_min(G) <= v'Gv`` and ``lambda_max(G) >= max(1, w'Gw)`` (its diagonal is one), so
``w'Gw / v'Gv > limit^2`` shows ``cond > limit``. The proof is kept only with a factor
:data:`MARGIN` to spare, far beyond what rounding changes in the eigenvalues, so it never
answers otherwise than the full test would; when it does not hold, the caller runs the full
test and keeps its eigenvectors for the next windows (:class:`ConditionBound`).
"""

from __future__ import annotations

import numpy as np

__all__ = ["MARGIN", "ConditionBound"]

#: Factor by which the Rayleigh bound must clear the limit on the eigenvalue ratio: the
#: eigenvalues' rounding, about ``p eps lambda_max``, is 1e-12 of the ratio ``limit^-2 =
#: 1e-8`` at the default ``max_condition``.
MARGIN = 2.0


class ConditionBound:
    """Extreme eigenvectors of a column-scaled Gram matrix, kept to bound its later condition
    numbers from below (see the module's docstring).
    """

    def __init__(self):
        self.low: np.ndarray | None = None
        self.high: np.ndarray | None = None

    def exceeds(self, G: np.ndarray, limit: float) -> bool:
        """Whether the kept vectors prove that ``G``, scaled to a unit diagonal, has a
        condition number (of the data matrix, the square root of the eigenvalue ratio) above
        ``limit``; ``False`` when they prove nothing.

        Parameters
        ----------
        G : ndarray, shape (p, p)
            Gram matrix ``M'M`` of a data matrix ``M``.
        limit : float
            The condition limit.
        """
        if self.low is None or self.low.shape[0] != G.shape[0] or not np.isfinite(limit):
            return False
        d = np.sqrt(np.diag(G))
        if np.any(d == 0) or not np.all(np.isfinite(d)):
            return False
        lo, hi = self.low / d, self.high / d
        smallest = float(lo @ G @ lo)
        largest = max(1.0, float(hi @ G @ hi))
        return MARGIN * smallest * limit**2 < largest

    def keep(self, G: np.ndarray) -> None:
        """Keep the extreme eigenvectors of ``G`` scaled to a unit diagonal.

        Parameters
        ----------
        G : ndarray, shape (p, p)
            Gram matrix ``M'M`` (every diagonal entry finite and > 0; otherwise nothing is
            kept).
        """
        d = np.sqrt(np.diag(G))
        if np.any(d == 0) or not np.all(np.isfinite(d)):
            self.low = self.high = None
            return
        _, vectors = np.linalg.eigh(G / np.outer(d, d))
        self.low, self.high = vectors[:, 0].copy(), vectors[:, -1].copy()
