"""Certainty equivalence: the phases' ``P`` and ``K`` from the integral least-squares model.

Off-policy iteration fits ``n(n+1)/2 + mn`` unknowns to quadratic functions of the samples,
so a measurement noise enters its regression squared and through a poorly conditioned
regressor; the integral least-squares model (:mod:`~intuitive_control.method.estimate`) fits
``n + m`` regressors per state to linear ones. Under noise the second is often the far more
precise route to the same ``P``: on the diesel engine of Jiang & Jiang (2012) at noise 1e-3 of
the state RMS, 60 s of the stabilize stage's windows gave off-policy evaluations of the LQR
gain 30-40 % off at every test-function span from 2 to 128 windows, while the Riccati solution
of the model of the same windows was within 3.1e-3 (span 16). Both are consistent and both
come from measurements alone; a noisy phase keeps the one with the smaller standard error
(:func:`~.phase.learn`).

The standard errors are those of the model propagated to first order. Row ``i`` of the
estimate ``[A B]`` has the covariance ``sigma_i^2 H`` (rows independent; ``H`` is
:attr:`~.estimate.LinearEstimate.unit_covariance`).
For a gain ``K`` with cost matrix ``P`` on the model (``Ac'P + P Ac = -(Q + K'RK)``,
``Ac = A + shift I - B K``), a change ``E`` of ``[A B]`` changes ``Ac`` by ``E C`` with
``C = [I; -K]`` (``I`` when ``B`` is known), and ``dP`` solves ::

    Ac' dP + dP Ac = -(P E C + C'E'P).

For the Riccati solution the same equation holds with ``K = R^-1 B'P`` (the terms of ``dK``
cancel at the optimum), and ``dK = R^-1 (dB'P + B'dP)``.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lu_factor, lu_solve, solve_continuous_lyapunov

from .estimate import LinearEstimate, integral_least_squares
from .linalg import lyapunov_operator
from .optimize import IterationResult
from .riccati import riccati_near
from .windows import WindowData

__all__ = ["model_cost", "model_iteration"]


def model_cost(
    est: LinearEstimate,
    Q: np.ndarray,
    R: np.ndarray,
    K: np.ndarray,
    *,
    shift: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Cost matrix of ``K`` on the model ``est`` and its standard errors.

    Parameters
    ----------
    est : LinearEstimate
        The integral least-squares model.
    Q, R : ndarray
        LQR weights.
    K : ndarray, shape (m, n)
        The gain.
    shift : float
        Evaluate on ``(A + shift I, B)``.

    Returns
    -------
    tuple
        ``(P, se_P)``; ``P`` is not positive definite when ``K`` does not stabilize the model.
    """
    n = K.shape[1]
    Ac = est.A + shift * np.eye(n) - est.B @ K
    P = _cost(est, Q, R, K, shift)
    known_B = est.unit_covariance.shape[0] == n
    se_P, _ = _propagated(est, Ac, P, K, R, known_B=known_B, with_gain=False)
    return P, se_P


def _cost(est, Q, R, K, shift) -> np.ndarray:
    """Cost matrix of ``K`` on the model (:func:`model_cost` without its errors)."""
    Ac = est.A + shift * np.eye(K.shape[1]) - est.B @ K
    P = solve_continuous_lyapunov(Ac.T, -(Q + K.T @ R @ K))
    return 0.5 * (P + P.T)


def model_iteration(
    data: WindowData,
    Q: np.ndarray,
    R: np.ndarray,
    K0: np.ndarray,
    *,
    B: np.ndarray | None = None,
    shift: float = 0.0,
    estimate: LinearEstimate | None = None,
    errors: bool = True,
    near: np.ndarray | None = None,
) -> IterationResult:
    """The LQR of the integral least-squares model of ``data``, as a phase's result.

    Parameters
    ----------
    data : WindowData
        Windows under any input.
    Q, R : ndarray
        LQR weights of the phase.
    K0 : ndarray, shape (m, n)
        The phase's starting gain: ``P_history[0]`` is its cost on the model.
    B : ndarray, optional
        The known input matrix.
    shift : float
        Learn the LQR of ``(A + shift I, B)``.
    estimate : LinearEstimate, optional
        ``integral_least_squares(data, B)`` when the caller has it already (a bootstrap
        resample learns every phase and the baseline from one model).
    errors : bool
        Propagate the model's standard errors to ``P`` and ``K`` (a resample that keeps only
        ``P`` and ``K`` leaves them out: ``P_se``, ``K_se`` are then ``None``).
    near : ndarray, optional
        A gain near the answer (another bootstrap resample's): the Riccati equation is solved
        by Newton's method from it (:func:`~.riccati.riccati_near`).
    """
    rows = data.learning()
    est = integral_least_squares(rows, B) if estimate is None else estimate
    n = K0.shape[1]
    K0 = np.asarray(K0, dtype=float)
    if not (np.all(np.isfinite(est.A)) and np.all(np.isfinite(est.B))):
        nan = np.full((n, n), np.nan)
        return IterationResult(nan, K0.copy(), [nan], [K0.copy()], condition=est.condition)
    P0 = _cost(est, Q, R, K0, shift)
    A = est.A + shift * np.eye(n)
    try:
        P = riccati_near(A, est.B, Q, R, near)
    except (ValueError, np.linalg.LinAlgError):
        nan = np.full((n, n), np.nan)
        return IterationResult(nan, K0.copy(), [P0], [K0.copy()], condition=est.condition)
    P = 0.5 * (P + P.T)
    K = np.linalg.solve(R, est.B.T @ P)
    se_P = se_K = None
    if errors:
        se_P, se_K = _propagated(est, A - est.B @ K, P, K, R, known_B=B is not None)
    return IterationResult(
        P,
        K,
        [P0, P],
        [K0.copy(), K.copy()],
        converged=True,
        condition=est.condition,
        P_se=se_P,
        K_se=se_K,
        modulated=rows is not data,
        model_based=True,
    )


def _propagated(est, Ac, P, K, R, *, known_B: bool, with_gain: bool = True):
    """First-order standard errors of ``P`` (and of ``K = R^-1 B'P``) from those of the model
    (module docstring)."""
    n, m = K.shape[1], K.shape[0]
    C = np.eye(n) if known_B else np.vstack([np.eye(n), -K])
    p = C.shape[0]
    s2 = np.asarray(est.residual_variance, dtype=float)
    G = est.unit_covariance
    if not (np.all(np.isfinite(s2)) and np.all(np.isfinite(G))):
        return np.full((n, n), np.inf), np.full((m, n), np.inf)
    L = lyapunov_operator(Ac)
    M = np.einsum("ai,qb->iqab", P, C)  # M[i, q] = P[:, i] C[q, :]
    rhs = -(M + np.swapaxes(M, -1, -2))  # (n, p, n, n)
    dP = lu_solve(lu_factor(L), rhs.reshape(n * p, n * n).T).T.reshape(n, p, n, n)
    dP = np.swapaxes(dP, -1, -2)  # back from column-major vec
    var_P = np.einsum("i,iqab,qr,irab->ab", s2, dP, G, dP)
    se_P = np.sqrt(np.maximum(var_P, 0.0))
    if not with_gain:
        return se_P, None
    dK = np.einsum("mc,iqcb->iqmb", np.linalg.solve(R, est.B.T), dP)
    if not known_B:
        Rinv = np.linalg.inv(R)
        for i in range(n):
            for j in range(m):  # dB = e_i e_j': dB'P = e_j P[i, :]
                dK[i, n + j] += np.outer(Rinv[:, j], P[i, :])
    var_K = np.einsum("i,iqab,qr,irab->ab", s2, dK, G, dK)
    return se_P, np.sqrt(np.maximum(var_K, 0.0))
