"""Certainty equivalence: the LQR of the windows' least-squares model, its error bars, and
when a noisy phase keeps it."""

import numpy as np
import pytest
from scipy.linalg import solve_continuous_are, solve_continuous_lyapunov

from intuitive_control.method.certainty import model_cost, model_iteration
from intuitive_control.method.estimate import integral_least_squares
from intuitive_control.method.optimize import OptimizeSettings
from intuitive_control.method.phase import learn, relative_se
from intuitive_control.method.settings import WeightPair
from intuitive_control.plants import HARRIER_A, HARRIER_B

from .test_optimize import K0, Q, R, collect

SIGMA = 1.2e-4  # about 1e-3 of the state RMS in these windows


def _P0():
    Ak = HARRIER_A - HARRIER_B @ K0
    return solve_continuous_lyapunov(Ak.T, -(Q + K0.T @ R @ K0))


@pytest.fixture(scope="module")
def noisy():
    return collect(1000.0, windows=1000, window=0.01, sigma=SIGMA, seed=40).data()


def test_model_iteration_is_exact_on_clean_windows():
    """On exact samples the model is exact to rounding, and so are its LQR and the cost of
    the starting gain."""
    res = model_iteration(collect(1000.0).data(), Q, R, K0)
    P_star = solve_continuous_are(HARRIER_A, HARRIER_B, Q, R)
    assert res.model_based and res.converged
    assert np.linalg.norm(res.P - P_star) <= 1e-9 * np.linalg.norm(P_star)  # 2.4e-12
    K_star = np.linalg.solve(R, HARRIER_B.T @ P_star)
    assert np.linalg.norm(res.K - K_star) <= 1e-9 * np.linalg.norm(K_star)
    P0 = _P0()
    assert np.linalg.norm(res.P_history[0] - P0) <= 1e-9 * np.linalg.norm(P0)


def test_model_cost_errors_match_the_spread_of_models_drawn_from_the_estimate(noisy):
    """The first-order errors of the model's ``P`` agree within 10 % with the spread of ``P``
    over 400 models drawn from the estimate's own error distribution."""
    est = integral_least_squares(noisy)
    P, se = model_cost(est, Q, R, K0)
    rng = np.random.default_rng(np.random.SeedSequence(1))
    L = np.linalg.cholesky(est.unit_covariance)
    draws = []
    for _ in range(400):
        E = (L @ rng.standard_normal((6, 4))) * np.sqrt(est.residual_variance)  # p x n
        Ak = (est.A + E[:4].T) - (est.B + E[4:].T) @ K0
        draws.append(solve_continuous_lyapunov(Ak.T, -(Q + K0.T @ R @ K0)))
    spread = np.std(np.array(draws), axis=0, ddof=1)
    assert np.linalg.norm(se) == pytest.approx(np.linalg.norm(spread), rel=0.1)
    assert np.abs(se / spread - 1).max() < 0.25


def test_error_bars_of_the_model_lqr_cover_the_truth():
    """Over 12 seeded noisy batches the 95 % intervals of the model LQR's ``P`` and ``K`` hold
    the truth in 85-100 % of the 216 entries (one third of the errors would cover about 50 %)."""
    P_star = solve_continuous_are(HARRIER_A, HARRIER_B, Q, R)
    K_star = np.linalg.solve(R, HARRIER_B.T @ P_star)
    iu = np.triu_indices(4)
    z = []
    for seed in range(12):
        d = collect(1000.0, windows=1000, window=0.01, sigma=SIGMA, seed=300 + seed).data()
        res = model_iteration(d, Q, R, K0)
        z.append(((res.P - P_star) / res.P_se)[iu])
        z.append(((res.K - K_star) / res.K_se).ravel())
    coverage = np.mean(np.abs(np.concatenate(z)) < 1.96)
    assert 0.85 <= coverage <= 1.0


def test_a_phase_asked_to_choose_keeps_the_more_precise_estimate(noisy):
    settings, w = OptimizeSettings(), WeightPair(Q, R)
    chosen = learn(noisy, w, K0, settings, model_based=None)
    iteration = learn(noisy, w, K0, settings)
    model = learn(noisy, w, K0, settings, model_based=True)
    assert not iteration.model_based and model.model_based
    best = min((iteration, model), key=lambda r: relative_se(r.P, r.P_se))
    assert chosen.model_based == best.model_based
    # a rigid body's known A and a Lipschitz plant's shifted design keep the iteration
    assert not learn(noisy, w, K0, settings, A=np.zeros((4, 4)), model_based=None).model_based
    assert not learn(noisy, w, K0, settings, shift=0.01, model_based=True).model_based


def test_clean_phases_that_end_conditioned_keep_the_iteration():
    """The built-in clean runs: phases whose windows end conditioned are learned by the
    iteration, which is exact to rounding there."""
    from intuitive_control.config import load_scenario
    from intuitive_control.experiments import run_scenario

    for name in ("harrier-unknown-ab", "harrier-known-b"):
        ctl = run_scenario(load_scenario(name)).controller
        assert ctl.outcome == "identified"
        assert not any(p.result.model_based for p in ctl.phases), name


def _random_models(count, n, m, seed):
    """Seeded stabilizable models with their LQR gain and a nearby model (a resample's)."""
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    for _ in range(count):
        A = rng.standard_normal((n, n))
        B = rng.standard_normal((n, m))
        Qr = np.diag(rng.uniform(0.1, 10.0, n))
        Rr = np.diag(rng.uniform(0.1, 10.0, m))
        P = solve_continuous_are(A, B, Qr, Rr)
        K = np.linalg.solve(Rr, B.T @ P)
        A2 = A + 0.02 * np.abs(A).max() * rng.standard_normal((n, n))
        yield A2, B, Qr, Rr, K


@pytest.mark.parametrize("n, m", [(2, 1), (4, 2), (6, 3)])
def test_riccati_by_newton_from_a_nearby_gain_is_scipys_solution(n, m):
    """From the LQR gain of a nearby model (a resample's), Newton's method gives the
    stabilizing solution to rounding (largest relative difference to SciPy's, over these 20
    models of each size: 4.5e-15, 1.0e-13, 2.8e-14; every one solved by Newton's method)."""
    from intuitive_control.method.riccati import riccati_near

    worst = 0.0
    for A, B, Qr, Rr, K in _random_models(20, n, m, seed=(23, n)):
        P = riccati_near(A, B, Qr, Rr, K)
        P_ref = solve_continuous_are(A, B, Qr, Rr)
        worst = max(worst, np.abs(P - P_ref).max() / np.abs(P_ref).max())
        assert np.all(np.linalg.eigvals(A - B @ np.linalg.solve(Rr, B.T @ P)).real < 0)
    assert worst <= 1e-12


def test_riccati_from_a_gain_that_does_not_stabilize_is_scipys():
    """A start that does not stabilize the model, a model beyond NEWTON_STATES and no start
    are all SciPy's answer, bit for bit."""
    from intuitive_control.method.riccati import NEWTON_STATES, riccati_near

    A, B, Qr, Rr, K = next(_random_models(1, 3, 1, seed=5))
    bad = -10 * K  # positive feedback of the LQR gain
    assert not np.all(np.linalg.eigvals(A - B @ bad).real < 0)
    P_ref = solve_continuous_are(A, B, Qr, Rr)
    assert np.array_equal(riccati_near(A, B, Qr, Rr, bad), P_ref)
    assert np.array_equal(riccati_near(A, B, Qr, Rr, None), P_ref)
    n = NEWTON_STATES + 1
    A, B, Qr, Rr, K = next(_random_models(1, n, 2, seed=6))
    assert np.array_equal(riccati_near(A, B, Qr, Rr, K), solve_continuous_are(A, B, Qr, Rr))
