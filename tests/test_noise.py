"""Measurement noise: the measurement model, instrumental variables, error bars, baseline."""

import numpy as np
import pytest
from scipy.linalg import solve_continuous_lyapunov

from intuitive_control.config import load_scenario, parse_scenario
from intuitive_control.experiments import result_to_dict, run_scenario
from intuitive_control.method.estimate import integral_least_squares
from intuitive_control.method.optimize import off_policy_evaluation
from intuitive_control.plants import HARRIER_A, HARRIER_B
from intuitive_control.sim import MeasurementModel

from .conftest import HARRIER_AM, HARRIER_BM, scenario_dict
from .test_optimize import K0, Q, R, collect

SIGMA = 5e-5  # noise of each measured state (about 4e-4 of its RMS in these windows)


@pytest.fixture(scope="module")
def noisy():
    return collect(1000.0, windows=2000, window=0.01, sigma=SIGMA).data()


@pytest.fixture(scope="module")
def exact():
    return collect(1000.0, windows=2000, window=0.01).data()


def _P0():
    Ak = HARRIER_A - HARRIER_B @ K0
    return solve_continuous_lyapunov(Ak.T, -(Q + K0.T @ R @ K0))


def _rel(P, P0):
    return np.linalg.norm(P - P0) / np.linalg.norm(P0)


def test_least_squares_is_biased_by_noise_and_instrumental_variables_are_not(noisy):
    """The end points of each window carry noise into the regressor (errors in variables):
    least squares is off by 44 %, instrumental variables by 0.23 %."""
    P0 = _P0()
    P_ls = off_policy_evaluation(noisy, Q, R, K0)[0]
    P_iv, _, _, se = off_policy_evaluation(noisy, Q, R, K0, instrumental=True)
    assert _rel(P_ls, P0) > 0.2  # 0.44
    assert _rel(P_iv, P0) < 1e-2  # 2.3e-3
    # the batch-sandwich standard error is of the size of the actual error
    ratio = np.linalg.norm(se) / np.linalg.norm(P_iv - P0)
    assert 0.5 < ratio < 10  # 2.2


def test_instrumental_variables_change_nothing_on_exact_data(exact):
    P0 = _P0()
    P_ls = off_policy_evaluation(exact, Q, R, K0)[0]
    P_iv = off_policy_evaluation(exact, Q, R, K0, instrumental=True)[0]
    assert _rel(P_ls, P0) < 4e-9 and _rel(P_iv, P0) < 4e-9  # 3.7e-10 both


def test_the_hausman_test_finds_the_noise(noisy, exact):
    assert needs_instruments(noisy, Q, R, K0)
    assert not needs_instruments(exact, Q, R, K0)


def test_noise_covariance_from_second_differences(noisy, exact):
    assert np.sqrt(np.diag(noisy.noise)) == pytest.approx(np.full(4, SIGMA), rel=0.05)
    assert np.sqrt(np.diag(exact.noise)).max() < 0.2 * SIGMA  # the curvature floor, 5e-6


def test_the_integral_least_squares_baseline_is_consistent_under_noise(noisy):
    """Noise enters ``x(t_j) - x(t_j-1)``, the regressand, so the linear regression stays
    unbiased: A within 1e-3 of its norm at this noise."""
    est = integral_least_squares(noisy)
    err = np.linalg.norm(est.A - HARRIER_A)
    assert err <= 3e-3 * np.linalg.norm(HARRIER_A)  # 1.2e-3 / 1.64
    # the textbook standard errors are conservative under this differenced noise
    assert np.linalg.norm(est.se_A) > err


# ------------------------------------------------------------------ the measurement model


def test_measurement_model_is_seeded_and_never_touches_the_truth():
    model = MeasurementModel(np.array([0.1, 0.0]), np.array([0.0, 0.25]), seed=7)
    a, b = model(), model()
    x = np.array([1.0, 0.6])
    ya = np.array([a(0.0, x) for _ in range(4000)])
    yb = np.array([b(0.0, x) for _ in range(4000)])
    assert np.array_equal(ya, yb)  # a fresh stream per run, the same seed
    assert ya[:, 0].std() == pytest.approx(0.1, rel=0.05)
    assert np.all(ya[:, 1] == 0.5)  # quantized to the step 0.25, no noise on that state
    assert np.array_equal(x, [1.0, 0.6])


def test_measurement_table_relative_to_a_scale_reaches_only_the_controller():
    d = scenario_dict(
        "noisy", HARRIER_A, HARRIER_B, [0, 0, 0, 1], HARRIER_AM, Bm=HARRIER_BM, t_final=0.5
    )
    d["measurement"] = {"noise": 1e-2, "scale": [1.0, 2.0, 3.0, 4.0], "seed": 2}
    run = run_scenario(parse_scenario(d))
    sim = run.simulation
    v = sim.y - sim.x
    assert np.std(v, axis=0) == pytest.approx([0.01, 0.02, 0.03, 0.04], rel=0.1)
    from intuitive_control.config.scenario import ConfigError

    d["measurement"] = {"noise": -1.0}
    with pytest.raises(ConfigError, match="measurement.noise"):
        parse_scenario(d)


def test_the_record_reports_error_bars_and_the_baseline():
    d = result_to_dict(run_scenario(load_scenario("harrier-unknown-ab")))
    phase = d["optimize"][0]
    assert phase["estimator"] == "least squares"
    assert np.max(phase["P_se"]) < 1e-7  # 8.1e-9; the error is 1.7e-8 in the Frobenius norm
    base = d["baseline"]
    assert base["A_error"] < 1.5e-11 and base["B_error"] < 4e-13  # 1.4e-12, 3.7e-14
