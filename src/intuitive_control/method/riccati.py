"""The continuous Riccati equation of a small model by Newton's method from a nearby gain.

A bootstrap resample (:mod:`~intuitive_control.method.bootstrap`) solves the LQR of a model
that differs from the other resamples' by the data's error bars, dozens of times per run.
SciPy's ``solve_continuous_are`` spends about 2 ms on a 2-state model, nearly all of it around
the few flops of the problem; Newton's method (Kleinman 1968: the cost matrix of ``K_k``, then
``K_(k+1) = R^-1 B'P_k``) from the gain of another resample's model converges quadratically in
three or four steps, each one Lyapunov equation solved as the ``n^2`` linear system of its
Kronecker form. Kleinman's theorem: from a stabilizing gain, every gain of the iteration
stabilizes and the cost matrices fall monotonically to the stabilizing solution. Where the
start does not stabilize the model, the model is larger than :data:`NEWTON_STATES`, or the
iteration has not settled in :data:`NEWTON_STEPS` steps, :func:`riccati_near` solves with SciPy.
Both answers are the stabilizing solution to rounding, so the choice between them decides
nothing.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import solve_continuous_are

from .linalg import lyapunov_operator

__all__ = ["NEWTON_STATES", "NEWTON_STEPS", "riccati_near"]

#: Largest state count solved by Newton's method (its Lyapunov systems have ``n^2`` unknowns).
NEWTON_STATES = 6

#: Most Newton steps before SciPy's solver is asked instead.
NEWTON_STEPS = 20

#: A step that changes ``P`` by at most this much of ``max |P|`` ends the iteration (its error
#: is then about the square of the step before, below rounding).
_SETTLED = 1e-12


def riccati_near(
    A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, K: np.ndarray | None
) -> np.ndarray:
    """The stabilizing solution ``P`` of ``A'P + PA - PBR^-1B'P + Q = 0``.

    Parameters
    ----------
    A, B : ndarray
        The model.
    Q, R : ndarray
        LQR weights.
    K : ndarray or None
        A gain near the LQR gain (another resample's): Newton's method starts from it where it
        stabilizes ``A - BK``; ``None`` solves with SciPy.

    Raises
    ------
    ValueError, numpy.linalg.LinAlgError
        From SciPy's solver, when the equation has no stabilizing solution.
    """
    n = A.shape[0]
    if K is not None and n <= NEWTON_STATES and np.all(np.isfinite(A)) and np.all(np.isfinite(B)):
        P = _newton(A, B, Q, R, K)
        if P is not None:
            return P
    return solve_continuous_are(A, B, Q, R)


def _newton(A, B, Q, R, K) -> np.ndarray | None:
    """Kleinman's iteration from ``K``; ``None`` where ``K`` does not stabilize the model or
    the iteration does not settle."""
    n = A.shape[0]
    if not np.all(np.linalg.eigvals(A - B @ K).real < 0):
        return None
    P_last = None
    for _ in range(NEWTON_STEPS):
        try:
            P = np.linalg.solve(
                lyapunov_operator(A - B @ K), -(Q + K.T @ R @ K).reshape(n * n)
            ).reshape(n, n)
        except np.linalg.LinAlgError:
            return None
        P = 0.5 * (P + P.T)
        K = np.linalg.solve(R, B.T @ P)
        if P_last is not None and np.abs(P - P_last).max() <= _SETTLED * np.abs(P).max():
            return P if np.all(np.isfinite(P)) else None
        P_last = P
    return None
