"""The linear least-squares model of the windows, its certificate, and known-B iteration."""

import numpy as np
import pytest
from scipy.linalg import solve_continuous_are

from intuitive_control.experiments.suite import case_seed, random_plant_case
from intuitive_control.method.certify import certify_from_model
from intuitive_control.method.design import lqr_gain
from intuitive_control.method.estimate import integral_least_squares
from intuitive_control.method.optimize import known_b_iteration
from intuitive_control.method.settings import WeightPair
from intuitive_control.plants import HARRIER_A, HARRIER_B

from .test_optimize import K0, Q, R, collect


def test_integral_least_squares_recovers_the_plant_from_closed_loop_data():
    """Data under ``u = -K0 x + d`` (hold 2, 1 kHz, exact sampled plant): ``[A B]`` to about
    1e-12, and the error is of the size of its standard error."""
    est = integral_least_squares(collect(1000.0).data())
    err_A = np.abs(est.A - HARRIER_A)
    err_B = np.abs(est.B - HARRIER_B)
    assert np.linalg.norm(err_A) <= 2e-11  # 2.3e-12
    assert np.linalg.norm(err_B) <= 1e-11  # 9.2e-13
    assert est.condition < 50  # 5.3: n + m columns only
    assert np.all(est.se_A > 0) and np.all(est.se_B > 0)
    # the residual-based standard errors are of the size of the actual errors
    ratio = np.linalg.norm(err_A) / np.linalg.norm(est.se_A)
    assert 0.3 < ratio < 3  # 1.1


def test_integral_least_squares_with_a_known_B_estimates_A_alone():
    est = integral_least_squares(collect(1000.0).data(), HARRIER_B)
    assert np.array_equal(est.B, HARRIER_B) and not est.se_B.any()
    assert np.linalg.norm(est.A - HARRIER_A) <= 2e-11  # 1.8e-12


def test_the_model_certificate_proves_the_lqr_gain_and_refuses_a_destabilizing_one():
    rec = collect(1000.0)
    est = integral_least_squares(rec.data())
    K = lqr_gain(est.A, est.B, WeightPair(Q, R))
    good = certify_from_model(rec, K, max_condition=1e8, margin=2.0)
    assert good.certified and good.kind == "model"
    assert good.min_eigenvalue > 1e10  # 1.6e11 standard errors
    for bad_K in (np.zeros((2, 4)), -K0):  # the Harrier is open-loop unstable
        bad = certify_from_model(rec, bad_K, max_condition=1e8, margin=2.0)
        assert not bad.certified and "does not stabilize" in bad.reason


def test_the_model_certificate_needs_more_windows_than_unknowns_per_row():
    rec = collect(1000.0, windows=5)
    cert = certify_from_model(rec, K0, max_condition=1e8)
    assert not cert.certified and "not enough windows" in cert.reason


def test_the_model_certificate_requires_its_margin():
    """Above the norm bound's robustness the ellipsoid of models decides; with a margin whose
    ellipsoid reaches an unstable model the same gain is refused."""
    rec = collect(1000.0)
    cert = certify_from_model(rec, K0, max_condition=1e8, margin=2.0)
    assert cert.certified and np.isnan(cert.worst_abscissa)  # the norm bound sufficed
    wider = certify_from_model(rec, K0, max_condition=1e8, margin=2.0 * cert.min_eigenvalue)
    est = integral_least_squares(rec.data())
    abscissa = np.linalg.eigvals(est.A - est.B @ K0).real.max()
    assert wider.certified and abscissa < wider.worst_abscissa < 0  # -0.055
    refused = certify_from_model(rec, K0, max_condition=1e8, margin=1e3 * cert.min_eigenvalue)
    assert not refused.certified and "does not prove" in refused.reason
    assert refused.worst_abscissa > 0  # 33


def test_the_worst_model_is_at_least_as_unstable_as_any_drawn_on_the_ellipsoid():
    """The search finds a model on the ellipsoid at least as unstable as the worst of 2000
    drawn on its surface, its figure grows with the radius, and at radius 0 it is the
    estimate's spectral abscissa."""
    from intuitive_control.method.certify import worst_abscissa

    rec = collect(1000.0, sigma=1e-3, windows=400, window=0.01)
    est = integral_least_squares(rec.data())
    C = np.vstack([np.eye(4), -K0])
    Ac = est.A - est.B @ K0
    s2, H = est.residual_variance, est.unit_covariance
    abscissa = np.linalg.eigvals(Ac).real.max()
    assert worst_abscissa(Ac, C, H, s2, 0.0) == pytest.approx(abscissa)
    radius = 3.0
    found = worst_abscissa(Ac, C, H, s2, radius)
    L = np.linalg.cholesky(H)
    rng = np.random.default_rng(np.random.SeedSequence(2))
    drawn = -np.inf
    for _ in range(2000):
        Z = rng.standard_normal((6, 4))
        Z *= radius / np.linalg.norm(Z)  # on the ellipsoid's surface (whitened)
        E = (L @ Z) * np.sqrt(s2)  # p x n: column i is row i's error
        drawn = max(drawn, np.linalg.eigvals(Ac + E.T @ C).real.max())
    assert abscissa < drawn <= found
    assert found < worst_abscissa(Ac, C, H, s2, 2 * radius)


def test_known_b_iteration_learns_the_riccati_solution_from_one_batch():
    """Every policy of the iteration is evaluated on the same exploring windows."""
    res = known_b_iteration(collect(1000.0).data(), Q, R, K0, HARRIER_B)
    P_star = solve_continuous_are(HARRIER_A, HARRIER_B, Q, R)
    assert res.converged and res.iterations >= 4
    assert np.linalg.norm(res.P - P_star) <= 4e-9 * np.linalg.norm(P_star)  # 4.4e-10


def test_mrac_gain_refused_then_the_model_gain_is_handed_on():
    """Suite case 19 of seed 0 (n = 8, m = 1, unstable): MRAC's gain never stabilizes the plant
    (its true closed loop keeps an eigenvalue near +0.2) and every certificate refuses it; after
    ``replacement_after`` the least-squares model's LQR gain is certified and handed on."""
    from intuitive_control.config import parse_scenario
    from intuitive_control.experiments import result_to_dict, run_scenario

    case = random_plant_case(case_seed(0, 19))
    sc = parse_scenario(case)
    sc = sc.with_run(t_max=20.0)
    d = result_to_dict(run_scenario(sc))
    assert "adapting on with exploration" in d["stages"][1]["reason"]  # the first refusal
    handoff = d["stages"][2]
    assert handoff["stage"] == "optimize"
    assert handoff["t"] == pytest.approx(15.0)
    assert "MRAC's gain refused" in handoff["reason"] and "its replacement" in handoff["reason"]
    eig = np.array(d["stabilize"]["true_closed_loop_eigenvalues"])
    assert eig[:, 0].max() < -0.05  # -0.19
