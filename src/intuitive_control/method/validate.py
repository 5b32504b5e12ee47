"""Validation of an identified model on data it was not fitted to.

Two tests, both needing only measurements:

* **fresh windows.** For any symmetric ``M``, along the plant's trajectories ::

      x'Mx |_t^{t+T} = int x'(A'M + MA)x + 2 int u'B'M x,

  so the model ``(A_hat, B_hat)`` predicts every window's ``delta(x'Mx)`` from its integrals
  ``I_xx``, ``I_ux``. The windows are recorded after identification, under the last learned
  gain plus exploration, and ``M`` runs over the learned ``P_i`` (for a rigid body the
  gyroscopic term vanishes exactly for ``M`` proportional to ``J``, which the ``P_i`` are).
  The misfit is the relative residual over all windows and all ``M``.
* **consistency.** Each phase's learned ``P_i`` against the Riccati solution of the identified
  model for the phase's weights (with the Lipschitz shift ``alpha``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_continuous_are

from .windows import WindowData, reduced_coeffs

__all__ = ["Validation", "validate_model"]


@dataclass(frozen=True)
class Validation:
    """Outcome of :func:`validate_model`.

    Attributes
    ----------
    passed : bool
        ``True`` when both misfits are within the tolerance.
    window_misfit : float
        Relative residual of the model's predictions of the fresh windows.
    phase_misfits : tuple of float
        ``||P_i - P_i(A_hat, B_hat)||_F / ||P_i||_F`` per phase (``inf`` without a solution).
    n_windows : int
        Fresh windows used.
    reason : str
        One sentence for the stage log.
    """

    passed: bool
    window_misfit: float
    phase_misfits: tuple
    n_windows: int
    reason: str


def validate_model(
    data: WindowData,
    A: np.ndarray,
    B: np.ndarray,
    P_list: Sequence[np.ndarray],
    Q_list: Sequence[np.ndarray],
    R_list: Sequence[np.ndarray],
    *,
    tol: float,
    shift: float = 0.0,
) -> Validation:
    """Test the identified ``(A, B)`` on fresh windows and against the learned ``P_i``.

    Parameters
    ----------
    data : WindowData
        Windows recorded after identification (not used to fit anything).
    A, B : ndarray
        The identified model.
    P_list, Q_list, R_list : sequence of ndarray
        Learned cost matrices and the weights of their phases.
    tol : float
        Largest relative misfit of each test.
    shift : float
        The phases learned the LQR of ``(A + shift I, B)``.
    """
    pred_M = 2.0 * reduced_coeffs(A @ data.Ixx + B @ data.Iux)  # rows: windows
    meas, pred = [], []
    for P in P_list:
        iu = np.triu_indices(P.shape[0])
        pbar = np.where(iu[0] == iu[1], 1.0, 2.0) * P[iu]
        meas.append(data.dxx @ pbar)
        pred.append(pred_M @ pbar)
    meas, pred = np.concatenate(meas), np.concatenate(pred)
    scale = float(np.linalg.norm(meas))
    window_misfit = float(np.linalg.norm(pred - meas) / scale) if scale > 0 else np.inf
    misfits = []
    A_design = A + shift * np.eye(A.shape[0])
    for P, Q, R in zip(P_list, Q_list, R_list, strict=True):
        try:
            P_model = solve_continuous_are(A_design, B, Q, R)
            misfits.append(float(np.linalg.norm(P - P_model) / np.linalg.norm(P)))
        except (ValueError, np.linalg.LinAlgError):
            misfits.append(np.inf)
    worst = max(misfits)
    passed = bool(window_misfit <= tol and worst <= tol)
    verdict = "verified" if passed else "not verified"
    reason = (
        f"model {verdict}: misfit {window_misfit:.2g} on {data.n_windows} fresh windows, "
        f"largest phase misfit {worst:.2g} (tolerance {tol:.2g})"
    )
    return Validation(passed, window_misfit, tuple(misfits), data.n_windows, reason)
