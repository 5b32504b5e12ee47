"""Every use of the truth: optimal solutions of the true plant, errors and stability checks.

The controller never calls this module; simulations, reports and sweeps do, to compare what
the controller learned with the plant it was not allowed to see.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import solve_continuous_are

__all__ = [
    "inertia_estimate",
    "relative_error",
    "scenario_true_P",
    "scenario_truth",
    "stabilizes",
    "true_gain",
    "true_P",
]


def true_P(A, B, Q, R, *, alpha: float = 0.0) -> np.ndarray | None:
    """``P*`` of the true model for ``(Q, R)``, or ``None`` when there is no solution.

    Parameters
    ----------
    A, B : array_like
        The true model.
    Q, R : array_like
        Weights of the phase.
    alpha : float
        Lipschitz constant told to the controller: the worst-case Riccati equation of
        ``(A + alpha I, B)`` (seed Eq. 5.23), which is what the controller learns.
    """
    A = np.asarray(A, dtype=float)
    try:
        return solve_continuous_are(A + alpha * np.eye(A.shape[0]), B, Q, R)
    except (ValueError, np.linalg.LinAlgError):
        return None


def scenario_truth(scenario, t: float = np.inf):
    """The linear truth of a scenario in force at time ``t``: its plant after the
    ``[[change]]`` tables up to then (the plant in force at the end by default).

    Parameters
    ----------
    scenario : Scenario
        A scenario with a simulated plant.
    t : float
        Time in seconds.
    """
    return scenario.simulation.truth_at(t)


def scenario_true_P(scenario, Q, R, t: float = np.inf) -> np.ndarray | None:
    """:func:`true_P` of a scenario's truth in force at ``t``, with the alpha its controller
    is told.

    Parameters
    ----------
    scenario : Scenario
        A scenario with a simulated plant (its truth, :func:`scenario_truth`, and the
        ``spec.reference.alpha`` its controller is told are used).
    Q, R : array_like
        Weights of a phase.
    t : float
        Time in seconds (the plant in force at the end by default).
    """
    truth = scenario_truth(scenario, t)
    return true_P(truth.A, truth.B, Q, R, alpha=scenario.spec.reference.alpha)


def true_gain(B, R, P) -> np.ndarray:
    """``K* = R^-1 B' P*``.

    Parameters
    ----------
    B, R, P : array_like
        True input matrix, input weight and ``P*``.
    """
    return np.linalg.solve(np.asarray(R, dtype=float), np.asarray(B).T @ np.asarray(P))


def relative_error(estimate, truth) -> tuple[float, float | None]:
    """``||estimate - truth||_F`` and its ratio to ``||truth||_F`` (None for a zero truth).

    Parameters
    ----------
    estimate, truth : array_like
        Arrays of the same shape.
    """
    err = float(np.linalg.norm(np.asarray(estimate) - truth))
    scale = float(np.linalg.norm(truth))
    return err, (err / scale if scale > 0 else None)


def stabilizes(A, B, K, *, alpha: float = 0.0) -> bool:
    """``True`` when ``A + alpha I - B K`` is Hurwitz.

    Parameters
    ----------
    A, B, K : array_like
        True model and a gain.
    alpha : float
        Lipschitz constant: the gain must then stabilize the worst case ``A + alpha I``.
    """
    A = np.asarray(A, dtype=float)
    M = A + alpha * np.eye(A.shape[0]) - np.asarray(B) @ np.asarray(K, dtype=float)
    return bool(np.linalg.eigvals(M).real.max() < 0)


def inertia_estimate(B_hat: np.ndarray, J: np.ndarray) -> dict:
    """``J_hat = B_hat^-1`` (seed Eq. 6.35) with its symmetry and definiteness checked.

    Parameters
    ----------
    B_hat : ndarray, shape (3, 3)
        Identified input matrix of a rigid body.
    J : ndarray, shape (3, 3)
        True inertia tensor.
    """
    J_raw = np.linalg.inv(B_hat)
    J_hat = 0.5 * (J_raw + J_raw.T)
    err, rel = relative_error(J_hat, J)
    return {
        "J": J_hat.tolist(),
        "J_asymmetry": float(np.linalg.norm(J_raw - J_raw.T) / np.linalg.norm(J_raw)),
        "J_positive_definite": bool(np.linalg.eigvalsh(J_hat).min() > 0),
        "J_error": err,
        "J_error_relative": rel,
        "J_true": np.asarray(J, dtype=float).tolist(),
    }
