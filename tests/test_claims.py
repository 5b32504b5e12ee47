"""The numbers README.md and docs/method.md quote, asserted on the runs that produce them.

Each built-in scenario runs once per test run (fixtures in ``conftest.py``). A quoted error
``e`` is asserted as ``<= 10 e``; a quoted error that the method cannot remove (the Lipschitz
perturbation's) is asserted from both sides; a quoted bound ("within 1e-6") is asserted as
stated.
"""

import re

import numpy as np
import pytest

from intuitive_control import ControllerSettings, ReferenceModel
from intuitive_control.method.identify import identify
from intuitive_control.method.optimize import OptimizeSettings
from intuitive_control.method.stabilize import MRAC, StabilizeSettings
from intuitive_control.plants import HARRIER_A, HARRIER_B

from .conftest import HARRIER_AM, HARRIER_BM

ALPHA = 0.01


def _errors(d):
    return [p["P_error"] for p in d["optimize"]], d["identified"]


# --------------------------------------------------------------------------- README.md


def test_readme_harrier_unknown_ab(harrier_unknown_ab):
    """`icf run harrier-unknown-ab`: stages at 2.0, 2.36, 2.72 s, verified at 2.9 s; 1.7e-8,
    1.0e-8, 1.7e-6, 5.6e-10."""
    _, d = harrier_unknown_ab
    stages = [e["stage"] for e in d["stages"]]
    assert stages == ["stabilize", "optimize", "optimize", "validate", "identified"]
    assert [e["t"] for e in d["stages"]] == pytest.approx([0.0, 2.0, 2.36, 2.72, 2.9], abs=1e-9)
    assert d["outcome"] == "identified"
    assert d["t_end"] == pytest.approx(4.9)  # "4.9 s simulated" (docs/method.md, Speed)
    P_err, ident = _errors(d)
    assert P_err[0] <= 1.7e-7
    assert P_err[1] <= 1.0e-7
    assert ident["A_error"] <= 1.7e-5
    assert ident["B_error"] <= 5.6e-9


def test_readme_harrier_known_b(harrier_known_b):
    """`icf run harrier-known-b`: 6.0e-9, 3.5e-8, 9.3e-7."""
    _, d = harrier_known_b
    assert d["final_stage"] == "identified"
    P_err, ident = _errors(d)
    assert P_err[0] <= 6.0e-8
    assert P_err[1] <= 3.5e-7
    assert ident["A_error"] <= 9.3e-6


def test_readme_harrier_lipschitz(harrier_lipschitz):
    """`icf run harrier-lipschitz`: A error 9.97e-3, nearly all of it forced by alpha; B 2.6e-6."""
    _, d = harrier_lipschitz
    ident = d["identified"]
    assert d["outcome"] == "identified"
    assert ident["A_error"] == pytest.approx(9.97e-3, rel=0.01)
    assert ident["B_error"] <= 2.6e-5


def test_readme_spacecraft(spacecraft):
    """`icf run spacecraft`: J error 6.0e-12, symmetric positive definite, one phase."""
    _, d = spacecraft
    ident = d["identified"]
    assert d["final_stage"] == "identified" and len(d["optimize"]) == 1
    assert ident["J_error"] <= 6.0e-11
    assert ident["J_asymmetry"] <= 1.3e-11  # 1.3e-12 (docs/method.md)
    assert ident["J_positive_definite"]


def test_readme_helicopter_ideal(helicopter_ideal):
    """`icf run helicopter-ideal`: K within 1e-6 of K_lqr1, A within 0.016 %, B within 0.002 %."""
    _, d = helicopter_ideal
    assert d["final_stage"] == "identified"
    phase, ident = d["optimize"][0], d["identified"]
    B, R = np.array(ident["B_true"]), np.array(phase["R"])
    K_lqr1 = np.linalg.solve(R, B.T @ np.array(phase["P_star"]))
    np.testing.assert_allclose(K_lqr1.ravel(), [70.7107, 28.8699], atol=1e-4)  # Eq. 8.6
    K = np.array(phase["K"])
    assert np.linalg.norm(K - K_lqr1) <= 1e-6 * np.linalg.norm(K_lqr1)  # 8.3e-7
    assert ident["A_error_relative"] <= 1.6e-3  # 1.60e-4
    assert ident["B_error_relative"] <= 2e-5  # 1.93e-5


# ------------------------------------------------------------- docs/method.md, stage 1

#: The sampled MRAC gain at 2 s of harrier-unknown-ab, as docs/method.md prints it.
K_SAMPLED_2S = np.array([[0.0049, 2.2541, 0.3566, 3.2969], [0.2160, 0.6220, -2.0155, 2.0002]])


def _continuous_gain_at_2s():
    """RK4 (dt = 1e-3) of the Harrier with the continuous-time adaptive law, K(2 s)."""
    ref = ReferenceModel(HARRIER_AM, HARRIER_BM)
    mrac = MRAC(ref, HARRIER_BM, StabilizeSettings(gamma=10.0))

    def f(z):
        x, xm, K = z[:4], z[4:8], z[8:].reshape(2, 4)
        dK, _ = mrac.gain_rates(x - xm, x, np.zeros(2))
        return np.concatenate([HARRIER_A @ x - HARRIER_B @ K @ x, ref.Am @ xm, dK.ravel()])

    z = np.concatenate([[0, 0, 0, 2.0], np.zeros(12)])
    h = 1e-3
    for _ in range(2000):
        k1 = f(z)
        k2 = f(z + h / 2 * k1)
        k3 = f(z + h / 2 * k2)
        k4 = f(z + h * k3)
        z = z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return z[8:].reshape(2, 4)


def test_method_sampled_mrac_gain(harrier_unknown_ab):
    """The printed gain at 2 s, 4 % from continuous time, and its true closed-loop poles."""
    _, d = harrier_unknown_ab
    K0 = np.array(d["stabilize"]["K"])
    assert d["stabilize"]["t_end"] == pytest.approx(2.0)
    assert np.abs(K0 - K_SAMPLED_2S).max() <= 5e-5  # printed to 4 decimals
    Kc = _continuous_gain_at_2s()
    assert np.linalg.norm(K0 - Kc) / np.linalg.norm(Kc) == pytest.approx(0.04, abs=0.005)
    eig = np.sort(np.linalg.eigvals(HARRIER_A - HARRIER_B @ K0).real)
    np.testing.assert_allclose(eig, [-32.1, -3.25, -1.41, -0.0748], rtol=5e-3)


def test_method_adaptation_rate_and_automatic_gamma():
    """gamma lambda_max(Bm'P Bm) |e0|^2 is about 1900 /s on the Harrier; without gamma the
    rate is min(3 omega_m, 0.5 f_s)."""
    ref = ReferenceModel(HARRIER_AM, HARRIER_BM)
    lam = np.linalg.eigvalsh(HARRIER_BM.T @ ref.P @ HARRIER_BM).max()
    e0 = np.array([0, 0, 0, 2.0])
    assert 10.0 * lam * (e0 @ e0) == pytest.approx(1900, rel=0.01)
    omega_m = np.abs(np.linalg.eigvals(HARRIER_AM)).max()
    for rate in (1000.0, 20.0):  # reference bandwidth or sample rate is the binding limit
        mrac = MRAC(ref, HARRIER_BM, StabilizeSettings(), sample_rate=rate)
        achieved = mrac.automatic_gamma(e0) * lam * (e0 @ e0)
        assert achieved == pytest.approx(min(3 * omega_m, 0.5 * rate), rel=1e-12)


def test_method_known_b_ends_by_sigma_at_1s(harrier_known_b):
    """sigma = 20: integral |e|^2 reaches 21.1 at 1 s, the seed's Ts."""
    _, d = harrier_known_b
    event = d["stages"][1]
    assert event["t"] == pytest.approx(1.0) and "sigma" in event["reason"]
    J = float(re.search(r"integral \|e\|\^2 = ([\d.]+) >=", event["reason"]).group(1))
    assert J == pytest.approx(21.1, abs=0.05)


def test_method_defaults():
    """The defaults docs/method.md names: exit test, guards, data collection, identification."""
    stab, opt, ctl = StabilizeSettings(), OptimizeSettings(), ControllerSettings()
    assert (stab.settle_ratio, stab.failure_factor, stab.rate_ratio) == (0.05, 1e3, 3.0)
    assert stab.max_rate_fraction == 0.5 and stab.sigma is None
    assert (opt.oversampling, opt.max_condition, opt.hold, opt.tol) == (2.0, 1e4, 2, 1e-8)
    assert (ctl.max_restarts, ctl.max_extra_phases) == (3, 2)
    assert np.array_equal(ReferenceModel(HARRIER_AM).N, np.eye(4))  # N = I by default
    # rank(H) counts singular values above 1e-10 of the largest: a second phase that differs
    # from the first by delta adds a singular value of about delta
    I2 = [np.eye(2)] * 2
    for delta, rank in ((1e-9, 4), (1e-11, 3)):
        P = [np.eye(2), np.diag([1.0, 1.0 + delta])]
        assert identify(P, I2, I2, I2, B=np.eye(2)).rank == rank


# ------------------------------------------------------------ docs/method.md, Ch. 5


def test_method_lipschitz_reference_model():
    """||(sI - Am)^-1||_inf = 2.21, so nu + alpha^2 < 0.204; N = nu I / 2 with nu = 0.2042."""
    w = np.concatenate([[0.0], np.logspace(-2, 2, 401)])  # the peak is near 0.67 rad/s
    gains = [np.linalg.norm(np.linalg.inv(1j * wi * np.eye(4) - HARRIER_AM), 2) for wi in w]
    hinf = max(gains)
    assert hinf == pytest.approx(2.21, abs=0.005)
    nu = 2 * ReferenceModel(HARRIER_AM, alpha=ALPHA).N
    np.testing.assert_allclose(nu, 0.2042 * np.eye(4), atol=5e-5)
    assert nu[0, 0] + ALPHA**2 < 1 / hinf**2


def test_method_lipschitz_table(harrier_lipschitz):
    """The table and text of the Lipschitz section of docs/method.md."""
    r, d = harrier_lipschitz
    ident = d["identified"]
    assert ident["A_unshifted_error"] == pytest.approx(2.64e-2, rel=0.01)
    assert ident["A_unshifted_error"] == pytest.approx(ALPHA * np.sqrt(7), rel=0.03)
    P_err = [p["P_error"] for p in d["optimize"]]
    assert P_err == pytest.approx([2.5e-2, 6.1e-2, 7.7e-2], rel=0.02)
    # from rest: K = 0 refused, MRAC explores, K0 certified at 8.0 s; validation adds a pair
    reasons = [e["reason"] for e in d["stages"]]
    assert "at rest" in reasons[1] and "not enough informative data" in reasons[1]
    assert not any("back to" in s for s in reasons)
    assert d["stabilize"]["t_end"] == pytest.approx(8.0)
    assert "not verified" in reasons[5] and d["optimize"][2]["added_by_controller"]
    assert np.linalg.norm(r.simulation.x, axis=1).max() < 1.5  # 1.46


# ------------------------------------------------------------------ the safety stages


def _margin(d):
    c = d["certificate"]
    return c["min_eigenvalue"] / c["standard_error"]


def test_method_certificates_and_validation_misfits(
    harrier_unknown_ab, harrier_known_b, harrier_lipschitz, spacecraft
):
    """README and docs/method.md: K0 certified with 329 (unknown-ab) and 61 (known-b) standard
    errors at 2.0 s and 1.0 s; the rigid body and the Harrier at rest certified at 4.0 s and
    8.0 s; validation misfits 1.05e-6, 5.6e-7, 2.6e-3, 1.7e-11."""
    expected = [
        (harrier_unknown_ab[1], 2.0, 329, 1.05e-6),
        (harrier_known_b[1], 1.0, 61, 5.6e-7),
        (harrier_lipschitz[1], 8.0, None, 2.6e-3),
        (spacecraft[1], 4.0, None, 1.7e-11),
    ]
    for d, t_cert, margin, misfit in expected:
        assert d["certificate"]["certified"]
        assert d["stabilize"]["t_end"] == pytest.approx(t_cert)
        if margin is not None:
            assert margin / 10 <= _margin(d) <= 10 * margin
        v = d["identified"]["validation"]
        assert v["passed"] and v["window_misfit"] <= 2 * misfit
