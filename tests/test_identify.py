"""Kronecker least squares recovers A, B from exact Riccati solutions; rank test works."""

import numpy as np
from scipy.linalg import solve_continuous_are

from intuitive_control.method.identify import (
    commutation_matrix,
    estimate_B,
    identify,
    riccati_operator,
)
from intuitive_control.plants import HARRIER_A, HARRIER_B


def _phases(A, B, weights):
    P = [solve_continuous_are(A, B, Q, R) for Q, R in weights]
    K = [np.linalg.solve(R, B.T @ Pi) for Pi, (Q, R) in zip(P, weights, strict=True)]
    return P, K, [w[0] for w in weights], [w[1] for w in weights]


def test_commutation_matrix_and_operator():
    rng = np.random.default_rng(np.random.SeedSequence(1))
    M = rng.normal(size=(4, 4))
    assert np.allclose(commutation_matrix(4) @ M.ravel(order="F"), M.T.ravel(order="F"))
    P = rng.normal(size=(4, 4))
    P = P @ P.T
    A = rng.normal(size=(4, 4))
    lhs = riccati_operator(P) @ A.ravel(order="F")
    assert np.allclose(lhs, (A.T @ P + P @ A).ravel(order="F"))


def test_identify_harrier_from_exact_solutions():
    weights = [(np.eye(4), np.eye(2)), (4 * np.eye(4), 0.5 * np.eye(2))]
    P, K, Q, R = _phases(HARRIER_A, HARRIER_B, weights)
    ident = identify(P, K, Q, R)
    assert ident.complete and ident.rank == 16
    assert np.linalg.norm(ident.A - HARRIER_A) < 5e-12  # 4.4e-13: rounding only
    assert np.linalg.norm(ident.B - HARRIER_B) < 2e-14  # 1.8e-15
    assert ident.residual < 1e-14  # 1.1e-15
    assert np.allclose(estimate_B(P, K, [np.eye(2), 0.5 * np.eye(2)]), HARRIER_B)


def test_proportional_weights_are_rank_deficient():
    # (cQ, cR) gives P2 = c P1: no new information
    weights = [(np.eye(4), np.eye(2)), (3 * np.eye(4), 3 * np.eye(2))]
    P, K, Q, R = _phases(HARRIER_A, HARRIER_B, weights)
    assert np.allclose(P[1], 3 * P[0])
    ident = identify(P, K, Q, R)
    assert not ident.complete
    assert ident.rank == 10  # n(n+1)/2 independent equations of one phase
