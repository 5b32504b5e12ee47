"""Design steps that need no data: gain checks, extra weights, the identified model's LQR."""

from __future__ import annotations

import numpy as np
from scipy.linalg import solve_continuous_are

from .scaling import equilibrated
from .settings import WeightPair

__all__ = ["extra_weights", "lqr_gain", "is_positive_definite"]


def lqr_gain(A: np.ndarray, B: np.ndarray, weights: WeightPair, alpha: float = 0.0):
    """LQR gain of ``(A, B)`` for ``weights``; worst case ``A + alpha I`` (Eq. 5.23).

    Parameters
    ----------
    A, B : ndarray
        The model (the identified one, in the controller).
    weights : WeightPair
        ``(Q, R)`` of the design.
    alpha : float
        Lipschitz constant of the plant's perturbation (0 for a linear plant).

    Raises
    ------
    ValueError, numpy.linalg.LinAlgError
        When the Riccati equation has no stabilizing solution.
    """
    A_design = A + alpha * np.eye(A.shape[0])
    P = solve_continuous_are(A_design, B, weights.Q, weights.R)
    return np.linalg.solve(weights.R, B.T @ P)


def is_positive_definite(P: np.ndarray) -> bool:
    """``True`` when the symmetric part of ``P`` has finite, positive eigenvalues.

    The eigenvalues are those of the equilibrated ``D^-1/2 S D^-1/2`` (``D = diag(S)``, a
    congruence that keeps the signs): the eigenvalues of ``S`` itself are resolved only to
    rounding of its largest, so the sign of a cost matrix in units spread over ``1e5`` would
    depend on those units.

    Parameters
    ----------
    P : ndarray
        Square matrix.
    """
    S = 0.5 * (P + P.T)
    if not (np.all(np.isfinite(S)) and np.all(np.diag(S) > 0)):
        return False
    lam = np.linalg.eigvalsh(equilibrated(S, S))
    return bool(np.all(np.isfinite(lam)) and lam.min() > 0)


def extra_weights(base: WeightPair, k: int) -> WeightPair:
    """A weight pair not proportional to ``base``: ``Q`` reshaped by a diagonal congruence.

    Parameters
    ----------
    base : WeightPair
        The first weight pair of the run.
    k : int
        How many pairs the controller has added before (0 for the first).
    """
    n = base.Q.shape[0]
    d = np.sqrt(np.geomspace(0.25, 4.0, n)[:: 1 if k % 2 == 0 else -1]) * (2.0 + k)
    return WeightPair(d[:, None] * base.Q * d[None, :], base.R)
