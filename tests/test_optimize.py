"""Learning LQR solutions from sampled data: exactness, accuracy, and the convergence study."""

from dataclasses import replace

import numpy as np
import pytest
from scipy.linalg import solve_continuous_are, solve_continuous_lyapunov

from intuitive_control.config import load_scenario
from intuitive_control.experiments import run_scenario
from intuitive_control.method.excitation import SumOfSines
from intuitive_control.method.optimize import off_policy_iteration, policy_evaluation
from intuitive_control.method.recorder import WindowRecorder
from intuitive_control.method.reference import zoh_discretize
from intuitive_control.method.regression import regression_condition
from intuitive_control.method.windows import sym_from_reduced
from intuitive_control.plants import HARRIER_A, HARRIER_B
from intuitive_control.report import result_to_dict

K0 = np.array([[0.0049, 2.1728, 0.3314, 3.1665], [0.2112, 0.5760, -1.9938, 1.9219]])
Q, R = np.eye(4), np.eye(2)


def collect(rate, *, hold=2, windows=50, window=0.04, amplitude=0.1, K=K0, seed=3, sigma=0.0):
    """Run the Harrier under u = -K y + d with exact plant integration; return the recorder.

    The controller and the recorder see ``y = x + v``, white noise of standard deviation
    ``sigma`` on each state (none by default).
    """
    h = 1.0 / rate
    Phi, Gam = zoh_discretize(HARRIER_A, HARRIER_B, h)
    d = SumOfSines(2, amplitude=amplitude, seed=seed)
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    x, t = np.array([0.1, 0.2, -0.1, 0.5]), 0.0

    def measure(x):
        return x + sigma * rng.standard_normal(4) if sigma else x

    y = measure(x)
    rec = WindowRecorder(4, 2, window, hold)
    rec.start(t, y)
    u = np.zeros(2)
    while rec.n_windows < windows:
        if rec.block_start:
            u = -K @ y + d(t)
        x = Phi @ x + Gam @ u
        t += h
        y = measure(x)
        rec.add(t, y, u)
    return rec


def test_reduced_representation():
    rng = np.random.default_rng(np.random.SeedSequence(5))
    M = rng.normal(size=(4, 4))
    P = M @ M.T
    iu = np.triu_indices(4)
    pbar = np.where(iu[0] == iu[1], P[iu], 2 * P[iu])  # Eq. 4.22
    assert np.allclose(sym_from_reduced(pbar, 4), P)
    x = rng.normal(size=4)
    assert np.isclose(x @ P @ x, pbar @ np.outer(x, x)[iu])  # x'Px = Pbar . xbar


def test_recorder_condition_matches_full_svd():
    rec = collect(1000.0, windows=40)
    rank, cond = rec.condition()
    rank_svd, cond_svd = regression_condition(rec.data())
    assert rank == rank_svd == 18
    assert cond == pytest.approx(cond_svd, rel=1e-6)


def test_recorder_condition_beyond_the_gram_resolution_comes_from_the_singular_values():
    """Without exploration ``u = -K0 x`` makes the input columns dependent: the Gram matrix
    cannot tell that rank from rounding, so the recorder answers from the singular values."""
    rec = collect(1000.0, windows=40, amplitude=0.0)
    rank, cond = rec.condition()
    ref_rank, ref_cond = regression_condition(rec.data())
    # the recorder's figures come from its updated triangular factor; at a deficient rank the
    # condition numbers (beyond 1e14) are rounding in either computation
    assert rank == ref_rank
    assert cond > 1e14 and ref_cond > 1e14
    assert rank < 18 and cond > 1e12  # deficient, far beyond the certificate's 1e8
    assert rec.condition(with_input=False)[0] == 10  # the quadratic columns alone: full rank


def test_off_policy_iteration_learns_the_riccati_solution():
    res = off_policy_iteration(collect(1000.0).data(), Q, R, K0)
    P_star = solve_continuous_are(HARRIER_A, HARRIER_B, Q, R)
    assert res.converged
    assert np.linalg.norm(res.P - P_star) < 1e-8  # 9.3e-10
    assert np.linalg.norm(res.K - np.linalg.solve(R, HARRIER_B.T @ P_star)) < 5e-9  # 5.4e-10
    # the first iterate evaluates K0: the Lyapunov solution of A - B K0
    Ak = HARRIER_A - HARRIER_B @ K0
    P0 = solve_continuous_lyapunov(Ak.T, -(Q + K0.T @ R @ K0))
    assert np.linalg.norm(res.P_history[0] - P0) < 2e-8  # 2.0e-9


def test_policy_evaluation_with_known_B_needs_its_correction_term():
    data = collect(1000.0).data()
    Ak = HARRIER_A - HARRIER_B @ K0
    P0 = solve_continuous_lyapunov(Ak.T, -(Q + K0.T @ R @ K0))
    P, cond, se = policy_evaluation(data, Q, R, K0, HARRIER_B)
    assert np.linalg.norm(P - P0) < 5e-8  # 5.3e-9
    assert se < 1e-7  # 9.3e-9
    # without the term 2 (u + Kx)'B'P x the exploring data give a biased answer
    P_biased, _, _ = policy_evaluation(data, Q, R, K0, np.zeros_like(HARRIER_B))
    assert np.linalg.norm(P_biased - P0) > 2.6  # 26, with ||P0||_F = 7.8


def _error(rate, hold):
    res = off_policy_iteration(collect(rate, hold=hold).data(), Q, R, K0)
    return np.linalg.norm(res.P - solve_continuous_are(HARRIER_A, HARRIER_B, Q, R))


def test_convergence_study_errors_fall_as_the_sample_rate_rises():
    """Second order with the input changing every sample; far smaller when it is held."""
    e1 = [_error(rate, 1) for rate in (500.0, 1000.0, 2000.0)]
    assert e1[0] > 3 * e1[1] > 9 * e1[2]
    e2 = [_error(rate, 2) for rate in (500.0, 1000.0)]
    assert e2[0] > 8 * e2[1]
    assert e2[1] < 1e-3 * e1[1]


def test_input_held_over_four_samples_on_the_harrier():
    """``[optimize] hold = 4`` (Boole's rule) on harrier-unknown-ab at 1 kHz: the convergence
    study's row for 1000 Hz and hold 4 (docs/method.md), every error within 10x."""
    sc = load_scenario("harrier-unknown-ab")
    settings = sc.spec.settings
    settings = replace(settings, optimize=replace(settings.optimize, hold=4))
    d = result_to_dict(run_scenario(sc.with_settings(settings)))
    assert d["final_stage"] == "identified"
    assert all("held over" not in e["reason"] for e in d["stages"])  # no fallback to hold 1
    P1, P2 = (p["P_error"] for p in d["optimize"])
    assert P1 <= 3.9e-12  # 3.87e-13
    assert P2 <= 2.3e-10  # 2.28e-11
    assert d["identified"]["A_error"] <= 3.3e-9  # 3.27e-10
    assert d["identified"]["B_error"] <= 2.7e-13  # 2.69e-14


def test_regressions_fall_back_when_divide_and_conquer_does_not_converge(monkeypatch):
    """LAPACK's divide-and-conquer SVD can fail on a finite matrix (it stopped a diesel
    engine run of ``benchmarks/bench_noise.py``); the regressions then use QR iteration."""
    from intuitive_control.method import linalg

    rng = np.random.default_rng(np.random.SeedSequence(11))
    A = rng.standard_normal((40, 6)) @ np.diag([1.0, 1e-2, 1e-4, 1e-5, 1e-6, 1e-7])
    expected = np.linalg.svd(A, full_matrices=False)

    def fails(*args, **kwargs):
        raise np.linalg.LinAlgError("SVD did not converge")

    monkeypatch.setattr(linalg.np.linalg, "svd", fails)
    U, s, Vt = linalg.thin_svd(A)
    np.testing.assert_allclose(s, expected[1], rtol=1e-9)
    np.testing.assert_allclose((U * s) @ Vt, A, atol=1e-13)
