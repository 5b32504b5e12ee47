"""Measurement noise: the measurement model, test-function equations, error bars, baseline."""

from dataclasses import replace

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


def _windows_only(data):
    """The windows' own equations, never modulated (no moments)."""
    return replace(data, moments=None)


def test_window_equations_are_biased_by_noise_and_test_functions_are_not(noisy):
    """Each window's change of ``x'Px`` rests on two noisy end points: least squares on the
    windows is off by 48 %; the test-function equations (the default for noisy data) by 9e-5,
    with a standard error of the size of the error."""
    P0 = _P0()
    P_windows = off_policy_evaluation(_windows_only(noisy), Q, R, K0)[0]
    P, _, _, se = off_policy_evaluation(noisy, Q, R, K0)
    assert _rel(P_windows, P0) > 0.2  # 0.48
    assert _rel(P, P0) < 1e-3  # 9.0e-5
    ratio = np.linalg.norm(se) / np.linalg.norm(P - P0)
    assert 0.3 < ratio < 30  # 10.5 on this draw; coverage over draws: next test


def test_error_bars_of_test_function_equations_cover_the_truth():
    """Over 12 seeded noisy batches the 95 % intervals of the 10 entries of P hold the true
    value in 95 % of 120 cases (measured 0.953 over 30 batches); a standard error 3x too small
    would cover about 50 %."""
    P0 = _P0()
    iu = np.triu_indices(4)
    z = []
    for seed in range(12):
        d = collect(1000.0, windows=1000, window=0.01, sigma=SIGMA, seed=100 + seed).data()
        P, _, _, se = off_policy_evaluation(d, Q, R, K0)
        z.append(((P - P0) / se)[iu])
    coverage = np.mean(np.abs(np.concatenate(z)) < 1.96)
    assert 0.85 <= coverage <= 1.0


def test_bootstrap_error_bars_of_a_noisy_run_cover_the_truth():
    """The block bootstrap the controller uses for noisy runs (``method/bootstrap.py``): over
    10 seeded noisy batches (noise about 1e-3 of the state RMS; both phases learned as the LQR
    of the least-squares model, the more precise estimate here) its 95 % intervals of both
    phases' ``P`` and of the identified ``A`` and ``B`` hold the truth in 97.3 % of the 440
    entries, and in 95.0 % of those of ``P_2`` and ``B``."""
    from scipy.linalg import solve_continuous_are

    from intuitive_control.method.bootstrap import bootstrap_errors
    from intuitive_control.method.identify import identify
    from intuitive_control.method.optimize import OptimizeSettings
    from intuitive_control.method.phase import learn
    from intuitive_control.method.settings import WeightPair

    weights = [WeightPair(Q, R), WeightPair(4.0 * Q, 0.5 * R)]
    truth_P = [solve_continuous_are(HARRIER_A, HARRIER_B, w.Q, w.R) for w in weights]
    settings = OptimizeSettings()
    iu = np.triu_indices(4)
    z = []
    for seed in range(10):
        d = collect(1000.0, windows=1000, window=0.01, sigma=1.2e-4, seed=200 + seed).data()
        res = [learn(d, w, K0, settings, model_based=None) for w in weights]
        assert all(r.model_based for r in res)
        ident = identify(
            [r.P for r in res], [r.K for r in res], [w.Q for w in weights], [w.R for w in weights]
        )
        how = [r.model_based for r in res]
        errs = bootstrap_errors(d, weights, [K0, K0], settings, model_based=how, seed=seed)
        for r, P, se in zip(res, truth_P, errs.P_se, strict=True):
            z.append(((r.P - P) / se)[iu])
        z.append(((ident.A - HARRIER_A) / errs.se_A).ravel())
        z.append(((ident.B - HARRIER_B) / errs.se_B).ravel())
    coverage = np.mean(np.abs(np.concatenate(z)) < 1.96)
    hard = np.mean(np.abs(np.concatenate(z[1::4] + z[3::4])) < 1.96)  # P_2 and B
    assert 0.90 <= coverage <= 0.995
    assert 0.90 <= hard <= 0.995


def test_bootstrap_stops_once_its_error_bars_are_known_and_resamples_the_same(noisy, monkeypatch):
    """The stopping rule ends the resampling when every standard error is known to 12.5 %
    (normal-looking draws: at 40 or 60 resamples, not 100), and it only truncates the seeded
    sequence: without the rule, the same number of resamples gives the same error bars."""
    from intuitive_control.method import bootstrap
    from intuitive_control.method.optimize import OptimizeSettings
    from intuitive_control.method.settings import WeightPair

    weights = [WeightPair(Q, R), WeightPair(4.0 * Q, 0.5 * R)]
    args = (noisy, weights, [K0, K0], OptimizeSettings())
    errs = bootstrap.bootstrap_errors(*args, model_based=[True, True], seed=5)
    assert errs.replicates in (40, 60, 80)
    monkeypatch.setattr(bootstrap, "BOOTSTRAP_PRECISION", 0.0)  # never converged
    full = bootstrap.bootstrap_errors(
        *args, model_based=[True, True], seed=5, replicates=errs.replicates
    )
    assert full.replicates == errs.replicates
    mine, theirs = errs.P_se + (errs.se_A, errs.se_B), full.P_se + (full.se_A, full.se_B)
    for a, b in zip(mine, theirs, strict=True):
        np.testing.assert_array_equal(a, b)
    # without the rule every resample asked for is drawn
    assert bootstrap.bootstrap_errors(*args, model_based=[True, True], seed=5).replicates == 100


def test_spread_precision_of_normal_and_heavy_tailed_draws():
    """The relative standard error of a standard deviation: ``1/sqrt(2 k)`` for normal draws
    (within 15 % at k = 2000), larger for heavy tails (Student t with 5 degrees of freedom:
    kurtosis 9, ``sqrt(2/k)``)."""
    from intuitive_control.method.bootstrap import spread_precision

    rng = np.random.default_rng(np.random.SeedSequence(7))
    k = 2000
    normal = spread_precision(rng.standard_normal((k, 3)))
    assert normal == pytest.approx(1 / np.sqrt(2 * k), rel=0.15)
    heavy = spread_precision(rng.standard_t(5, (k, 1)))
    assert heavy > 1.6 * normal
    assert spread_precision(np.ones((k, 2))) == 0.0  # nothing varies
    assert spread_precision(np.zeros((3, 2))) == np.inf  # too few draws


def test_clean_samples_keep_the_window_equations(exact):
    P0 = _P0()
    assert not exact.noisy and exact.learning() is exact
    assert _rel(off_policy_evaluation(exact, Q, R, K0)[0], P0) < 4e-9  # 3.7e-10
    # the test-function equations are exact too, only less precise on clean data
    assert _rel(off_policy_evaluation(exact.modulated(16), Q, R, K0)[0], P0) < 3e-9  # 6.6e-10


def test_noise_covariance_from_second_differences(noisy, exact):
    assert noisy.noisy
    assert np.sqrt(np.diag(noisy.noise)) == pytest.approx(np.full(4, SIGMA), rel=0.05)
    # the curvature of the exact state is fitted away: 2e-13, where the raw second
    # differences read 5e-6
    assert np.sqrt(np.diag(exact.noise)).max() < 1e-11


@pytest.mark.parametrize("hold", [1, 2])
def test_noise_estimate_holds_for_every_input_hold(hold):
    rec = collect(1000.0, windows=200, sigma=1e-5, hold=hold)
    assert np.sqrt(np.diag(rec.noise_covariance())) == pytest.approx(np.full(4, 1e-5), rel=0.1)
    # far below the noise floor of 1e-6 (1.4e-9 with hold 1, 1.5e-13 with hold 2)
    assert collect(1000.0, windows=200, hold=hold).relative_noise() < 1e-8


def test_the_integral_least_squares_baseline_is_consistent_under_noise(noisy):
    """On test-function equations A is within 1e-4 of its norm at this noise (7e-4 on the
    windows' own equations)."""
    est = integral_least_squares(noisy)
    err = np.linalg.norm(est.A - HARRIER_A)
    assert err <= 3e-4 * np.linalg.norm(HARRIER_A)  # 9.6e-5 relative
    assert err < 2 * np.linalg.norm(est.se_A)  # 1.2 standard errors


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


def test_validation_records_under_the_gain_of_the_most_informative_phase():
    """Of two noisy batches, the one with ten times the exploration determines the model
    better per window, whatever their lengths."""
    from intuitive_control.method.conclude import most_informative_phase

    weak = collect(1000.0, windows=1200, window=0.01, amplitude=0.01, sigma=1e-4, seed=7)
    rich = collect(1000.0, windows=300, window=0.01, amplitude=0.1, sigma=1e-4, seed=8)
    assert most_informative_phase([weak.data(), rich.data()]) == 1
    assert most_informative_phase([rich.data(), weak.data()]) == 0
