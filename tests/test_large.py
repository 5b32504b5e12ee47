"""Solves that scale with the state count: the cheap condition proof of the phases and the
structured fresh regression of validation give what the full computations give."""

import numpy as np
import pytest

from intuitive_control.method.rayleigh import ConditionBound
from intuitive_control.method.regression import gram_condition


def _data_matrix(rng, rows, cols, cond):
    """A data matrix with unit-norm-ish columns and about the given condition number."""
    U, _ = np.linalg.qr(rng.standard_normal((rows, cols)))
    V, _ = np.linalg.qr(rng.standard_normal((cols, cols)))
    s = np.geomspace(1.0, 1.0 / cond, cols)
    return (U * s) @ V.T * rng.uniform(0.1, 10.0, cols)


@pytest.mark.parametrize("seed", range(6))
def test_condition_bound_never_contradicts_the_eigenvalues(seed):
    rng = np.random.default_rng(np.random.SeedSequence(2112, spawn_key=(seed,)))
    limit, later = 1e4, 0
    for cond in np.geomspace(1e3, 1e6, 13):
        M = _data_matrix(rng, 400, 40, cond)
        G = M.T @ M
        bound = ConditionBound()
        bound.keep(G)
        _, exact = gram_condition(G)
        # on the matrix it was kept from, the proof holds from sqrt(MARGIN) times the limit
        if not 1.3 * limit < exact < 1.6 * limit:
            assert bound.exceeds(G, limit) == (exact > 1.45 * limit)
        # more rows, as the windows that arrive after the eigenvectors were kept
        more = M + 1e-9 * rng.standard_normal(M.shape) * np.linalg.norm(M, axis=0)
        G2 = G + more.T @ more
        _, exact = gram_condition(G2)
        if bound.exceeds(G2, limit):
            later += 1
            assert exact > limit
        else:
            assert exact < 10 * limit
    assert later >= 4


def test_condition_bound_proves_nothing_without_vectors_or_beyond_the_gram():
    M = np.array([[1.0, 1.0], [0.0, 1e-6]])  # nearly parallel columns: cond 2e6
    G = M.T @ M
    bound = ConditionBound()
    assert not bound.exceeds(G, 1e4)
    bound.keep(G)
    assert bound.exceeds(G, 1e4)
    assert not bound.exceeds(np.diag([1.0, 0.0]), 1e4)  # a zero column: the full test
    assert not bound.exceeds(np.eye(3), 1e4)  # another size
