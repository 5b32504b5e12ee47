"""The off-policy iteration's regressions compressed to one triangular factor.

Every step of :func:`~.optimize.off_policy_iteration` solves a least-squares problem over all
windows whose matrix depends on the gain ``K``: ``Theta(K) = [dxx, -2 C(K)]`` with
``C_l = R (I_ux,l + K I_xx,l)`` and right side ``Xi(K) = -<Q + K'RK, I_xx,l>``. Both are
linear maps of one row per window, ``z_l = [dxx_l, vec I_ux,l, I_xx,l (upper triangle)]``:
``Theta(K) = Z T(K)`` and ``Xi(K) = Z t(K)`` for the ``l x q`` matrix ``Z`` of those rows
(``q = n(n+1) + mn``). With ``Z = Q_Z R_Z`` (one QR per iteration), ``Theta = Q_Z (R_Z T)``
and ``Xi = Q_Z (R_Z t)``, and ``Q_Z`` has orthonormal columns, so ``R_Z T(K)`` has the same
singular values, column norms and least-squares solution as ``Theta(K)``: each step solves a
``q x p`` problem instead of an ``l x p`` one (``p = n(n+1)/2 + mn``; 5000 windows against
``q = 1050`` for ``n = 30``, ``m = 4``). The steps' standard errors need the windows' own
residuals (a batch sandwich): the iteration asks them of its last step only, from the full
regression (:func:`~.optimize.off_policy_iteration`).
"""

from __future__ import annotations

import numpy as np

from .linalg import thin_svd
from .windows import WindowData, sym_from_reduced

__all__ = ["CompressedOffPolicy"]


class CompressedOffPolicy:
    """The windows' off-policy regressions through the triangular factor of their rows.

    Parameters
    ----------
    data : WindowData
        The rows learned from (:meth:`~.windows.WindowData.learning`).
    dxx : ndarray, shape (l, n(n+1)/2)
        Their regressor of ``P`` (``dxx``, with any shift's term added).
    """

    def __init__(self, data: WindowData, dxx: np.ndarray):
        l, m, n = data.Iux.shape
        self.n, self.m, self.rows = n, m, l
        self.iu = np.triu_indices(n)
        Z = np.hstack([dxx, data.Iux.reshape(l, m * n), data.Ixx[:, self.iu[0], self.iu[1]]])
        self.R = np.linalg.qr(Z, mode="r")

    @staticmethod
    def worthwhile(data: WindowData) -> bool:
        """Whether the windows outnumber the compressed rows ``n(n+1) + mn``.

        Parameters
        ----------
        data : WindowData
            The rows learned from.
        """
        l, m, n = data.Iux.shape
        return l > n * (n + 1) + m * n

    def step(self, Q: np.ndarray, R: np.ndarray, K: np.ndarray):
        """One evaluation of ``K``: ``(P, K_next, condition, None)`` (no standard errors).

        Parameters
        ----------
        Q, R : ndarray
            LQR weights.
        K : ndarray, shape (m, n)
            The gain evaluated.
        """
        n, m, (i, j) = self.n, self.m, self.iu
        nr = i.size
        RK = R @ K
        # C = R I_ux + (R K) I_xx, column (a, j) of vec C
        T_ux = np.kron(R.T, np.eye(n))  # rows (b, j'), columns (a, j)
        T_xx = np.zeros((nr, m, n))  # rows: upper-triangle entries (s, t) of I_xx
        r = np.arange(nr)
        T_xx[r, :, j] += RK[:, i].T  # entry (s, t) at (i = s, column j = t)
        off = i != j
        T_xx[r[off], :, i[off]] += RK[:, j[off]].T  # and at (i = t, column j = s)
        Rz = self.R
        C = Rz[:, nr : nr + m * n] @ T_ux + Rz[:, nr + m * n :] @ T_xx.reshape(nr, m * n)
        M = np.hstack([Rz[:, :nr], -2.0 * C])
        Qk = Q + K.T @ R @ K
        xi = -Rz[:, nr + m * n :] @ (np.where(off, 2.0, 1.0) * Qk[i, j])
        sol, cond = _solve(M, xi, self.rows)
        return sym_from_reduced(sol[:nr], n), sol[nr:].reshape(m, n), cond, None


def _solve(M: np.ndarray, xi: np.ndarray, rows: int) -> tuple[np.ndarray, float]:
    """Column-scaled least squares of :func:`~.optimize._lstsq` on the compressed rows of a
    regression with ``rows`` rows: the same truncation, solution and condition number."""
    cols = M.shape[1]
    norms = np.linalg.norm(M, axis=0)
    norms[norms == 0] = 1.0
    U, sv, Vt = thin_svd(M / norms)
    keep = sv > sv[0] * max(rows, cols) * np.finfo(float).eps
    z = Vt[keep].T @ ((U[:, keep].T @ xi) / sv[keep])
    cond = float(sv[0] / sv[-1]) if rows >= cols and sv[-1] > 0 else np.inf
    return z / norms, cond
