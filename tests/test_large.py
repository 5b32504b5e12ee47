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


def _fresh_windows(rng, n, m, count, apart):
    """Windows whose integrals look like a plant's (Ixx positive semidefinite); the last
    state differs from the first by ``apart`` of its size."""
    from intuitive_control.method.validate import fresh_regression

    X = rng.standard_normal((count, n, 3 * n)) * np.geomspace(1.0, 10.0, n)[:, None]
    X[:, -1] = X[:, 0] + apart * rng.standard_normal((count, 3 * n))
    Ixx = X @ np.swapaxes(X, 1, 2)
    Iux = rng.standard_normal((count, m, 3 * n)) @ np.swapaxes(X, 1, 2)
    A, B = rng.standard_normal((n, n)), rng.standard_normal((n, m))

    class Data:
        pass

    data = Data()
    data.Ixx, data.Iux = Ixx, Iux
    H, predict = fresh_regression(data, n, m)
    rows = predict(A, B)
    data.dxx = (rows * (1 + 1e-6 * rng.standard_normal(rows.size))).reshape(count, -1)
    return data, H


@pytest.mark.parametrize("seed", range(4))
def test_structured_fresh_estimate_is_the_full_least_squares(seed):
    from intuitive_control.method.fresh import gram_determines, structured_estimate
    from intuitive_control.method.validate import is_determined

    rng = np.random.default_rng(np.random.SeedSequence(2113, spawn_key=(seed,)))
    n, m = 4 + seed, 1 + seed % 3
    data, H = _fresh_windows(rng, n, m, 3 * n, 1.0)
    theta = np.linalg.lstsq(H, data.dxx.ravel(), rcond=None)[0]
    A, B = structured_estimate(data)
    assert gram_determines(data) and is_determined(H)
    scale = np.linalg.norm(theta)
    assert np.linalg.norm(np.concatenate([A.ravel(), B.ravel()]) - theta) <= 1e-12 * scale
    # two states 1e-7 apart: the Gram matrix cannot resolve it, the full regression decides
    data, H = _fresh_windows(rng, n, m, 3 * n, 1e-7)
    assert structured_estimate(data) is None and not gram_determines(data)


@pytest.mark.parametrize("apart", [1e-3, 1e-7, 1e-13])
def test_full_fresh_solution_is_lstsq_and_its_determination(apart):
    from intuitive_control.method.validate import _determined_solution, is_determined

    rng = np.random.default_rng(np.random.SeedSequence(2114))
    data, H = _fresh_windows(rng, 5, 2, 12, apart)
    theta, determined = _determined_solution(H, data.dxx.ravel())
    assert determined == is_determined(H) == (apart > 1e-10)
    if determined:
        expected = np.linalg.lstsq(H, data.dxx.ravel(), rcond=None)[0]
        norms = np.linalg.norm(H, axis=0)
        s = np.linalg.svd(H / norms, compute_uv=False)
        # the two solves agree to their rounding, about cond * eps (4.6e3 and 4.6e7 here)
        bound = 30 * s[0] / s[-1] * np.finfo(float).eps
        assert np.linalg.norm(theta - expected) <= bound * np.linalg.norm(expected)
    else:
        assert np.all(np.isnan(theta))


def test_condition_bound_survives_new_rows_while_the_spectrum_has_small_eigenvalues():
    rng = np.random.default_rng(np.random.SeedSequence(2115))
    s = np.r_[np.ones(25), np.full(15, 1e-6)]  # 15 directions barely excited
    U, _ = np.linalg.qr(rng.standard_normal((400, 40)))
    V, _ = np.linalg.qr(rng.standard_normal((40, 40)))
    M = (U * s) @ V.T
    bound = ConditionBound()
    bound.keep(M.T @ M)
    for rows in range(1, 15):
        more = np.vstack([M, 0.05 * rng.standard_normal((rows, 40))])
        G = more.T @ more
        assert gram_condition(G)[1] > 1e4
        assert bound.exceeds(G, 1e4)  # up to 14 new rows: 15 - 14 small eigenvalues left
    more = np.vstack([M, 0.05 * rng.standard_normal((15, 40))])
    assert not bound.exceeds(more.T @ more, 1e4)  # every small direction lifted


@pytest.mark.parametrize("n, m", [(4, 2), (9, 3)])
def test_compressed_rows_give_the_windows_least_squares(n, m):
    from intuitive_control.method.compressed import CompressedRows
    from intuitive_control.method.optimize import _known_b_regression, _off_policy_step

    rng = np.random.default_rng(np.random.SeedSequence(2116, spawn_key=(n,)))
    count = 4 * (n * (n + 1) + m * n)

    class Data:
        span = 0

    data = Data()
    X = rng.standard_normal((count, n, 2 * n))
    data.Ixx, data.Iux = X @ np.swapaxes(X, 1, 2), rng.standard_normal((count, m, n))
    data.dxx, data.n_windows = rng.standard_normal((count, n * (n + 1) // 2)), count
    Q, R = np.eye(n), np.diag(rng.uniform(0.5, 2.0, m))
    K, B = rng.standard_normal((m, n)), rng.standard_normal((n, m))
    assert CompressedRows.worthwhile(data)
    pseudo = CompressedRows(data)
    assert pseudo.n_windows == n * (n + 1) + m * n
    full = _off_policy_step(data, data.dxx, Q, R, K)
    fast = _off_policy_step(pseudo, pseudo.dxx, Q, R, K, rows=count)
    assert fast[3] is None and fast[2] == pytest.approx(full[2], rel=1e-12)
    for a, b in zip(full[:2], fast[:2], strict=True):
        assert np.linalg.norm(a - b) <= 1e-12 * np.linalg.norm(a)
    full = _known_b_regression(data, Q, R, K, B, 0.3)
    fast = _known_b_regression(pseudo, Q, R, K, B, 0.3, rows=count)
    assert np.linalg.norm(full[0] - fast[0]) <= 1e-12 * np.linalg.norm(full[0])


def test_first_fresh_check_keeps_small_plants_and_caps_large_ones():
    from intuitive_control.method.validate import first_check

    for n in range(1, 9):  # the built-ins and the default class keep half the phases' count
        for m in range(1, 5):
            unknowns = n * (n + 1) // 2 + n * m
            assert first_check(n, m, 2 * unknowns) == max(10, unknowns)
    # 30 states, 4 inputs: 71 windows (33 000 rows for 1020 unknowns), not 585
    assert first_check(30, 4, 2 * 585) == 71
    assert first_check(20, 2, 2 * 250) == 68
    # windows the settings ask for (the seed's N of the helicopter) keep their half
    assert first_check(2, 1, 2000, 2000) == 1000 and first_check(30, 4, 2000, 2000) == 1000


def _kleinman_with_floor(rng, floor):
    """Kleinman's steps on a fixed plant with a noise of relative size ``floor`` on each ``P``
    (the rounding floor of an ill-conditioned regression)."""
    from scipy.linalg import solve_continuous_lyapunov

    A = np.array([[0.0, 1.0], [2.0, -1.0]])
    B = np.array([[0.0], [1.0]])
    Q, R = np.eye(2), np.eye(1)

    def step(K):
        Ac = A - B @ K
        P = solve_continuous_lyapunov(Ac.T, -(Q + K.T @ R @ K))
        noise = floor * np.linalg.norm(P) * rng.standard_normal((2, 2))
        P = P + (noise + noise.T) / 2
        return P, np.linalg.solve(R, B.T @ P), 1.0, (np.zeros((2, 2)), np.zeros_like(K), None)

    return step, np.array([[10.0, 10.0]])


def test_iteration_ends_at_its_precision_on_the_same_step_whatever_the_floor_noise():
    from intuitive_control.method.optimize import _iterate

    counts, errors = set(), []
    for seed in range(10):
        rng = np.random.default_rng(np.random.SeedSequence(2117, spawn_key=(seed,)))
        step, K0 = _kleinman_with_floor(rng, 1e-6)
        result = _iterate(step, K0, 1e-8, 50)
        exact = _iterate(_kleinman_with_floor(rng, 0.0)[0], K0, 1e-8, 50)
        assert exact.converged and not result.converged
        counts.add(result.iterations)
        errors.append(np.linalg.norm(result.P - exact.P) / np.linalg.norm(exact.P))
    # exact changes 0.44, 0.17, 2.1e-2, 3.0e-4, 6.2e-8: the 6th evaluation lands on the floor
    # (0.9e-6..6.4e-6 by seed), predicts a change far below tol, and the 7th ends it
    assert counts == {7}
    assert max(errors) <= 3e-6


def test_iteration_that_never_shrinks_ends_by_the_stall_rule():
    from intuitive_control.method.optimize import STALLED, _iterate

    rng = np.random.default_rng(np.random.SeedSequence(2118))
    P_star = np.diag([2.0, 3.0])

    def step(K):  # at its precision from the start: changes of 1e-6 that only jitter
        noise = 1e-6 * rng.standard_normal((2, 2))
        P = P_star + (noise + noise.T) / 2
        return P, K, 1.0, (np.zeros((2, 2)), np.zeros_like(K), np.eye(3))

    result = _iterate(step, np.zeros((1, 2)), 1e-8, 50)
    assert not result.converged
    assert 2 + STALLED <= result.iterations < 2 + 3 * STALLED
    assert np.linalg.norm(result.P - P_star) <= 3e-6 * np.linalg.norm(P_star)


def test_newton_steps_far_from_the_solution_are_not_a_stall():
    """Kleinman's steps from a gain 2000x too strong for a plant of 1e-4 rad/s (slow case 5
    of seed 0) halve P for 10 steps; each change relative to its own P stays near 1, which
    ended the iteration after 8 steps with P 1.58 off."""
    from scipy.linalg import solve_continuous_are, solve_continuous_lyapunov

    from intuitive_control.method.optimize import _iterate

    A = np.array([[3.0714e-05, 2.0963e-04], [-1.3072e-04, -1.4885e-05]])
    B = np.array([[1.5098e-05], [6.4151e-07]])
    Q, R = np.eye(2), np.eye(1)

    def step(K):  # the exact policy evaluation and improvement
        Ak = A - B @ K
        P = solve_continuous_lyapunov(Ak.T, -(Q + K.T @ R @ K))
        return P, np.linalg.solve(R, B.T @ P), 1.0, (np.zeros((2, 2)), np.zeros_like(K), None)

    result = _iterate(step, np.array([[1468.0, 165.4]]), 1e-8, 50)
    P_star = solve_continuous_are(A, B, Q, R)
    assert result.converged and result.iterations > 12
    assert np.linalg.norm(result.P - P_star) <= 1e-10 * np.linalg.norm(P_star)


@pytest.mark.parametrize("n, m", [(3, 1), (6, 2)])
def test_structured_rows_are_the_fresh_regression(n, m):
    from intuitive_control.method.fresh import regression_rows

    rng = np.random.default_rng(np.random.SeedSequence(2118, spawn_key=(n,)))
    data, H = _fresh_windows(rng, n, m, 2 * n, 1.0)
    Z = np.concatenate([data.Ixx, data.Iux], axis=1)
    assert np.array_equal(regression_rows(Z), H)


@pytest.mark.parametrize("apart", [1e-3, 1e-7, 1e-13])
def test_updated_fresh_factor_is_the_one_of_all_windows(apart, monkeypatch):
    from intuitive_control.method import fresh
    from intuitive_control.method.validate import _determined_solution, _full_solution

    rng = np.random.default_rng(np.random.SeedSequence(2119))
    n, m = 5, 2
    data, H = _fresh_windows(rng, n, m, 24, apart)
    monkeypatch.setattr(fresh, "CHUNK_ROWS", 30)  # two windows of 15 rows a QR
    factor = fresh.FreshFactor()
    for count in (3, 7, 16, 24):  # checks as windows arrive, the factor updated
        part, _ = _fresh_windows(np.random.default_rng(0), n, m, 1, 1.0)
        part.Ixx, part.Iux, part.dxx = data.Ixx[:count], data.Iux[:count], data.dxx[:count]
        R = factor.update(part)
        assert factor.windows == count
    # the singular values of the full regression, column-scaled, to its rounding
    M = np.column_stack([H, data.dxx.ravel()])
    norms = np.linalg.norm(M, axis=0)
    s_full = np.linalg.svd(M / norms, compute_uv=False)
    s_factor = np.linalg.svd(R / np.linalg.norm(R, axis=0), compute_uv=False)
    assert np.max(np.abs(s_full - s_factor)) <= 5e-15 * s_full[0]  # measured 6.5e-16
    estimate = _full_solution(data, factor)
    theta, determined = _determined_solution(H, data.dxx.ravel())
    assert determined == (estimate is not None) == (apart > 1e-10)
    if determined:
        got = np.concatenate([a.ravel() for a in estimate])
        norms = np.linalg.norm(H, axis=0)
        s = np.linalg.svd(H / norms, compute_uv=False)
        bound = 30 * s[0] / s[-1] * np.finfo(float).eps
        assert np.linalg.norm(got - theta) <= bound * np.linalg.norm(theta)
    # other windows than those factored: made afresh
    other, H2 = _fresh_windows(rng, n, m, 24, 1.0)
    R2 = factor.update(other)
    assert factor.windows == 24
    one = np.linalg.qr(np.column_stack([H2, other.dxx.ravel()]), mode="r")
    signs = np.sign(np.diag(R2)) * np.sign(np.diag(one))  # the triangle up to row signs
    assert np.linalg.norm(R2 * signs[:, None] - one) <= 1e-13 * np.linalg.norm(one)
