"""The iterations' regressions compressed to one triangular factor: pseudo-windows.

Every step of :func:`~.optimize.off_policy_iteration` and of
:func:`~.optimize.known_b_iteration` solves a least-squares problem over all windows whose
matrix depends on the gain ``K`` (``Theta(K) = [dxx, -2 R (I_ux + K I_xx)]`` without ``B``,
``dxx - 2 sym((I_ux' + I_xx K') B')`` with it) and whose right side is ``-<Q + K'RK, I_xx>``.
Both are linear in one row per window, ``z_l = [dxx_l, vec I_ux,l, I_xx,l (upper
triangle)]``: ``Theta(K) = Z T(K)`` and ``Xi(K) = Z t(K)`` for the ``l x q`` matrix ``Z`` of
those rows (``q = n(n+1) + mn``). With ``Z = Q_Z R_Z`` (one QR per iteration), ``Q_Z`` has
orthonormal columns, so the ``q`` rows of ``R_Z T(K)`` and ``R_Z t(K)`` have the same
singular values, column norms and least-squares solution as the ``l`` rows of the windows.
Read as the integrals of ``q`` pseudo-windows (:class:`CompressedRows`), the rows of
``R_Z`` give those compressed rows through the very formulas of the windows: each step
solves a ``q x p`` problem instead of an ``l x p`` one (``p`` unknowns; 5000 windows against
``q = 1050`` for ``n = 30``, ``m = 4``). The steps' standard errors need the windows' own
residuals (a batch sandwich): the iterations ask them of their last step only, from the
windows themselves.
"""

from __future__ import annotations

import numpy as np

from .windows import WindowData

__all__ = ["CompressedRows"]


class CompressedRows:
    """Pseudo-windows whose regressions are those of a batch of windows, compressed.

    Parameters
    ----------
    data : WindowData
        The rows learned from (:meth:`~.windows.WindowData.learning`).

    Attributes
    ----------
    dxx, Ixx, Iux : ndarray
        The pseudo-windows' integrals (``q`` of them), as :class:`~.windows.WindowData`'s.
    rows : int
        Windows of ``data``: the regression's rows, for its rank rule.
    span : int
        ``data.span`` (``0`` for windows' own rows).
    """

    def __init__(self, data: WindowData):
        windows, m, n = data.Iux.shape
        i, j = np.triu_indices(n)
        nr = i.size
        Z = np.hstack([data.dxx, data.Iux.reshape(windows, m * n), data.Ixx[:, i, j]])
        Rz = np.linalg.qr(Z, mode="r")
        self.rows, self.span = windows, data.span
        self.dxx = Rz[:, :nr]
        self.Iux = Rz[:, nr : nr + m * n].reshape(-1, m, n)
        self.Ixx = np.zeros((Rz.shape[0], n, n))
        self.Ixx[:, i, j] = Rz[:, nr + m * n :]
        self.Ixx[:, j, i] = Rz[:, nr + m * n :]

    @property
    def n_windows(self) -> int:
        """Number of pseudo-windows."""
        return self.dxx.shape[0]

    @staticmethod
    def worthwhile(data: WindowData) -> bool:
        """Whether the windows outnumber the pseudo-windows ``n(n+1) + mn``.

        Parameters
        ----------
        data : WindowData
            The rows learned from.
        """
        windows, m, n = data.Iux.shape
        return windows > n * (n + 1) + m * n
