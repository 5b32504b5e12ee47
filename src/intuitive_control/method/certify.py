"""Certificates from data: a gain is handed on only when measurements prove it stabilizing.

For any gain ``K`` and any input ``u`` applied to ``xdot = A x + B u``, the cost matrix ``P`` of
``K`` (``(A - BK)'P + P(A - BK) = -(Q + K'RK)``) satisfies along the measured trajectories ::

    x'Px |_t^{t+T} = -int x'(Q + K'RK)x + 2 int (u + Kx)'R K' x,      K' = R^-1 B'P

(the off-policy identity of Jiang & Jiang 2012; with B known the last term is
``2 int (u + Kx)'B'P x``). The data of the stabilize stage, recorded while MRAC adapts its gain
(``u = -K_hat(t) x + L_hat r``), therefore determine ``P`` of the frozen candidate ``K`` before
``K`` is ever applied alone. If ``Q + K'RK > 0`` and the estimated ``P`` is positive definite,
``V = x'Px`` is a Lyapunov function of ``A - BK``: the gain stabilizes.

An estimate is not the truth, so the certificate asks for a margin: the regression must have
full rank and a condition number below ``max_condition`` (so that ``P`` is determined by the
data, not by rounding), and ``P`` must stay positive definite under any error within
``margin`` standard errors. The test is made in the scaled coordinates ``D^-1/2 P D^-1/2``
with ``D = diag(P)``, which have the inertia of ``P`` (Sylvester) and do not depend on the
units of the states: the smallest eigenvalue of the scaled ``P`` must exceed ``margin`` times
the Frobenius norm of the scaled standard errors (Weyl: an error ``E`` moves eigenvalues by at
most ``||E||_2 <= ||E||_F``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .optimize import off_policy_evaluation, policy_evaluation
from .windows import WindowRecorder

__all__ = ["Certificate", "certify_gain"]


@dataclass(frozen=True)
class Certificate:
    """Whether data prove a gain stabilizing, and why.

    Attributes
    ----------
    certified : bool
        ``True`` when the data prove ``A - B K`` Hurwitz.
    P : ndarray or None
        The estimated cost matrix of the gain (``None`` without enough data).
    min_eigenvalue : float
        Smallest eigenvalue of the scaled ``D^-1/2 P D^-1/2`` (``D = diag(P)``).
    standard_error : float
        Frobenius norm of the scaled standard errors of ``P``.
    rank, condition : int, float
        Rank and condition number of the column-scaled regression.
    reason : str
        One sentence for the stage log.
    """

    certified: bool
    P: np.ndarray | None
    min_eigenvalue: float
    standard_error: float
    rank: int
    condition: float
    reason: str


def certify_gain(
    recorder: WindowRecorder,
    K: np.ndarray,
    Q: np.ndarray,
    R: np.ndarray,
    *,
    n_unknowns: int,
    max_condition: float,
    B: np.ndarray | None = None,
    shift: float = 0.0,
    margin: float = 3.0,
) -> Certificate:
    """Certify (or refuse) the gain ``K`` from the windows of ``recorder``.

    Parameters
    ----------
    recorder : WindowRecorder
        Windows recorded under any input.
    K : ndarray, shape (m, n)
        The candidate gain.
    Q, R : ndarray
        Weights of the cost whose ``P`` is estimated (``Q > 0`` keeps the proof valid).
    n_unknowns : int
        Unknowns of the regression (``n(n+1)/2``, plus ``mn`` when ``B`` is unknown).
    max_condition : float
        Largest condition number of the column-scaled regression.
    B : ndarray, optional
        The known input matrix; ``None`` when B is unknown.
    shift : float
        Certify ``A + shift I - B K`` (Lipschitz worst case).
    margin : float
        Standard errors of ``P`` that its smallest eigenvalue must exceed.
    """
    rank, cond = recorder.condition(with_input=B is None)
    if recorder.n_windows < n_unknowns or rank < n_unknowns:
        return Certificate(
            False,
            None,
            np.nan,
            np.inf,
            rank,
            cond,
            f"not enough informative data to certify the gain (rank {rank} of {n_unknowns})",
        )
    data = recorder.data()
    if B is None:
        P, _, cond, se_P = off_policy_evaluation(data, Q, R, K, shift=shift)
    else:
        P, cond, se_P = policy_evaluation(data, Q, R, K, B, shift=shift, entrywise=True)
    d = np.diag(P)
    if not (np.all(np.isfinite(P)) and np.all(d > 0)):
        lam_min, se = -np.inf, np.inf
    else:
        s = 1.0 / np.sqrt(d)
        lam_min = float(np.linalg.eigvalsh(s[:, None] * P * s[None, :])[0])
        se = float(np.linalg.norm(s[:, None] * se_P * s[None, :]))
    if not cond <= max_condition:
        return Certificate(
            False,
            P,
            lam_min,
            se,
            rank,
            cond,
            f"the data are too poorly conditioned to certify the gain (condition {cond:.3g} "
            f"> {max_condition:.3g})",
        )
    if not lam_min > margin * se:
        return Certificate(
            False,
            P,
            lam_min,
            se,
            rank,
            cond,
            f"the data do not prove the gain stabilizing: smallest eigenvalue of its scaled P is "
            f"{lam_min:.3g}, standard error {se:.2g}",
        )
    return Certificate(
        True,
        P,
        lam_min,
        se,
        rank,
        cond,
        f"gain certified from {recorder.n_windows} windows: P > 0 (smallest scaled eigenvalue "
        f"{lam_min:.3g}, {lam_min / se if se > 0 else np.inf:.3g} standard errors; condition "
        f"{cond:.3g})",
    )
