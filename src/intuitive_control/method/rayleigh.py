"""Cheap proof that a running Gram matrix is too poorly conditioned: Rayleigh quotients.

A phase tests at every closed window whether its column-scaled regression is conditioned
within ``max_condition`` (:meth:`~.phase.PhaseLearner.decide`). From the running Gram matrix
that is an eigenvalue problem of size ``n(n+1)/2 + mn`` per window: 585 unknowns for
``n = 30``, ``m = 4``, where the eigenvalues cost far more than the window's sampling. While
the data are far from that limit a product with eigenvectors kept from the last full test
proves it. With ``D`` the column norms when the vectors were kept and ``A = D^-1 G D^-1``
for the Gram matrix ``G`` now, a unit vector ``w`` and ``V`` with :data:`KEPT` orthonormal
columns, ``lambda_max(A) >= max(max_i A_ii, w'Aw)`` and ``lambda_min(A) <=
lambda_min(V'AV)`` (Rayleigh-Ritz); the scaling to today's unit diagonal, ``S A S`` with
``S = D / d``, moves the eigenvalue ratio by at most ``(max S / min S)^2``, so the bound
beyond ``limit^2`` shows ``cond > limit``. The new windows raise ``V'AV`` by updates of low
rank, whose smallest eigenvalue stays at most the old ``(r + 1)``-th after ``r`` of them
(interlacing): kept from the smallest eigenvectors, ``V`` proves the limit exceeded for as
many windows as the old spectrum has eigenvalues beyond it. The proof is kept only with a
factor :data:`MARGIN` to spare, far beyond what rounding changes in the eigenvalues, so it
never answers otherwise than the full test would; when it does not hold, the caller runs the
full test and keeps its eigenvectors for the next windows (:class:`ConditionBound`).
"""

from __future__ import annotations

import numpy as np

__all__ = ["KEPT", "MARGIN", "ConditionBound"]

#: Factor by which the Rayleigh bound must clear the limit on the eigenvalue ratio: the
#: eigenvalues' rounding, about ``p eps lambda_max``, is 1e-12 of the ratio ``limit^-2 =
#: 1e-8`` at the default ``max_condition``.
MARGIN = 2.0

#: Eigenvectors of the smallest eigenvalues kept for the proof.
KEPT = 32


class ConditionBound:
    """Eigenvectors of a column-scaled Gram matrix (its :data:`KEPT` smallest and its
    largest), kept to bound its later condition numbers from below (see the module's
    docstring).
    """

    def __init__(self):
        self.low: np.ndarray | None = None
        self.high: np.ndarray | None = None
        self.scale: np.ndarray | None = None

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
        # in the scaling of the kept vectors, then to the new one (the module's docstring)
        lo, hi = self.low / self.scale[:, None], self.high / self.scale
        smallest = float(np.linalg.eigvalsh(lo.T @ G @ lo)[0])
        largest = max(float(np.max((d / self.scale) ** 2)), float(hi @ G @ hi))
        drift = self.scale / d
        return MARGIN * smallest * limit**2 < largest * (drift.min() / drift.max()) ** 2

    def keep(self, G: np.ndarray) -> None:
        """Keep the eigenvectors of ``G`` scaled to a unit diagonal (the :data:`KEPT`
        smallest and the largest).

        Parameters
        ----------
        G : ndarray, shape (p, p)
            Gram matrix ``M'M`` (every diagonal entry finite and > 0; otherwise nothing is
            kept).
        """
        d = np.sqrt(np.diag(G))
        if np.any(d == 0) or not np.all(np.isfinite(d)):
            self.low = self.high = self.scale = None
            return
        _, vectors = np.linalg.eigh(G / np.outer(d, d))
        self.low, self.high = vectors[:, :KEPT].copy(), vectors[:, -1].copy()
        self.scale = d
