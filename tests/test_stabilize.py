"""MRAC: the derived adaptive laws make V fall; the seed's K(Ts) is reproduced; exit rules."""

import numpy as np
import pytest

from intuitive_control import ControllerSettings, HybridController, ReferenceModel, simulate
from intuitive_control.method.stabilize import MRAC, StabilizeSettings
from intuitive_control.plants import HARRIER_A, HARRIER_B, LinearPlant

from .conftest import HARRIER_AM, HARRIER_BM

SEED_K_TS = np.array([[0.0049, 2.1728, 0.3314, 3.1665], [0.2112, 0.5760, -1.9938, 1.9219]])


def _matched_problem(seed):
    """A plant that satisfies the matching conditions A - B K* = Am, B L* = Bm exactly."""
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    n, m = 3, 2
    Am = np.array([[-1.0, 0.5, 0.0], [0.0, -2.0, 1.0], [0.2, 0.0, -1.5]])
    Bm = rng.normal(size=(n, m))
    L = np.array([[2.0, 0.5], [0.5, 1.0]])  # symmetric positive definite: sgn(L*) = +1
    B = Bm @ np.linalg.inv(L)
    K_star = rng.normal(size=(m, n))
    A = Am + B @ K_star
    return A, B, Am, Bm, L, K_star


def _lyapunov_history(A, B, adapt, K_star, weight, gamma, x0, sign=1.0, t_end=2.0, h=4e-4):
    """Integrate plant + continuous-time adaptive law by RK4; return V along the way."""
    ref = ReferenceModel(np.asarray(A - B @ K_star), None)
    mrac = MRAC(ref, sign * adapt, StabilizeSettings(gamma=gamma))
    P = ref.P
    n, m = B.shape
    zero_r = np.zeros(m)

    def f(z):
        x, xm, K = z[:n], z[n : 2 * n], z[2 * n :].reshape(m, n)
        e = x - xm
        dK, _ = mrac.gain_rates(e, x, zero_r)
        return np.concatenate([A @ x - B @ K @ x, ref.Am @ xm, dK.ravel()])

    def V(z):
        e = z[:n] - z[n : 2 * n]
        Kt = z[2 * n :].reshape(m, n) - K_star
        return e @ P @ e + np.trace(Kt.T @ weight @ Kt) / gamma

    z = np.concatenate([x0, np.zeros(n), np.zeros(m * n)])
    out = [V(z)]
    for _ in range(int(t_end / h)):
        k1 = f(z)
        k2 = f(z + h / 2 * k1)
        k3 = f(z + h / 2 * k2)
        k4 = f(z + h * k3)
        z = z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        out.append(V(z))
    return np.array(out)


@pytest.mark.parametrize("seed", [0, 1])
def test_lyapunov_function_never_rises_known_B(seed):
    A, B, Am, Bm, L, K_star = _matched_problem(seed)
    V = _lyapunov_history(A, B, B, K_star, np.eye(B.shape[1]), 2.0, np.array([1.0, -1.0, 0.5]))
    assert np.all(np.diff(V) <= 1e-9 * V[0])
    assert V[-1] < 0.9 * V[0]


@pytest.mark.parametrize("seed", [0, 1])
def test_lyapunov_function_never_rises_unknown_B(seed):
    A, B, Am, Bm, L, K_star = _matched_problem(seed)
    # V = e'Pe + tr(K~' Lambda K~)/gamma with Lambda = L*^-1; the law uses only Bm and sgn(L*)
    V = _lyapunov_history(A, B, Bm, K_star, np.linalg.inv(L), 2.0, np.array([1.0, -1.0, 0.5]))
    assert np.all(np.diff(V) <= 1e-9 * V[0])
    assert V[-1] < 0.9 * V[0]


def test_printed_seed_sign_makes_V_rise():
    """The check above can fail: the seed's printed sign (Eq. 4.4) increases V."""
    A, B, Am, Bm, L, K_star = _matched_problem(1)
    V = _lyapunov_history(
        A, B, Bm, K_star, np.linalg.inv(L), 2.0, np.array([1.0, -1.0, 0.5]), sign=-1.0, t_end=1.0
    )
    assert np.diff(V).max() > 1e-4 * V[0]
    assert V[-1] > V[0]


def test_continuous_law_reproduces_seed_gain_at_Ts():
    """Seed Eq. 4.41: K(Ts = 2 s) with N = I, gamma = 10, x0 = [0 0 0 2], r = 0."""
    ref = ReferenceModel(HARRIER_AM, HARRIER_BM)
    mrac = MRAC(ref, HARRIER_BM, StabilizeSettings(gamma=10.0))
    A, B = HARRIER_A, HARRIER_B

    def f(z):
        x, xm, K = z[:4], z[4:8], z[8:].reshape(2, 4)
        dK, _ = mrac.gain_rates(x - xm, x, np.zeros(2))
        return np.concatenate([A @ x - B @ K @ x, ref.Am @ xm, dK.ravel()])

    z = np.concatenate([[0, 0, 0, 2.0], np.zeros(4), np.zeros(8)])
    h = 1e-3
    for _ in range(2000):
        k1 = f(z)
        k2 = f(z + h / 2 * k1)
        k3 = f(z + h / 2 * k2)
        k4 = f(z + h * k3)
        z = z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert np.abs(z[8:].reshape(2, 4) - SEED_K_TS).max() < 2e-3


def test_sampled_controller_approaches_continuous_gain_as_rate_rises():
    errs = []
    for rate in (1000.0, 4000.0):
        ctl = HybridController(
            reference=ReferenceModel(HARRIER_AM, HARRIER_BM),
            weights=[(np.eye(4), np.eye(2))],
            settings=ControllerSettings(
                sample_rate=rate, stabilize=StabilizeSettings(gamma=10.0, check_interval=10)
            ),
        )
        simulate(LinearPlant(HARRIER_A, HARRIER_B), ctl, [0, 0, 0, 2.0], t_final=2.0)
        errs.append(np.abs(ctl.gain - SEED_K_TS).max())
    assert errs[1] < 0.5 * errs[0]
    assert errs[1] < 0.05


def _controller(**stab):
    return HybridController(
        reference=ReferenceModel(HARRIER_AM, HARRIER_BM),
        weights=[(np.eye(4), np.eye(2))],
        settings=ControllerSettings(stabilize=StabilizeSettings(**stab)),
    )


def test_exit_by_sigma_and_by_settling():
    plant = LinearPlant(HARRIER_A, HARRIER_B)
    ctl = _controller(gamma=10.0, sigma=4.0)
    simulate(plant, ctl, [0, 0, 0, 2.0], t_final=1.5)
    assert ctl.events[1].t == pytest.approx(1.0) and "sigma" in ctl.events[1].reason
    ctl = _controller(gamma=10.0)
    simulate(plant, ctl, [0, 0, 0, 2.0], t_final=2.5)
    assert ctl.events[1].t == pytest.approx(2.0) and "settled" in ctl.events[1].reason


def test_plant_at_rest_does_not_stabilize_forever():
    ctl = _controller(gamma=10.0, sigma=100.0)
    simulate(LinearPlant(HARRIER_A, HARRIER_B), ctl, np.zeros(4), t_final=1.2)
    assert ctl.stage.value == "optimize"
    assert "at rest" in ctl.events[1].reason


def test_stable_plant_with_tiny_error_ends_by_settling():
    A = np.array([[-1.0, 0.2], [0.0, -2.0]])
    B = np.array([[0.0], [1.0]])
    ctl = HybridController(
        reference=ReferenceModel(-2 * np.eye(2), B),
        weights=[(np.eye(2), np.eye(1))],
        settings=ControllerSettings(stabilize=StabilizeSettings(sigma=1e3)),
    )
    simulate(LinearPlant(A, B), ctl, [1e-6, 0.0], t_final=5.0)
    assert ctl.events[1].stage.value == "optimize"
    assert "settled" in ctl.events[1].reason


def test_wrong_sign_fails_instead_of_handing_on():
    """With sgn(L*) wrong the error never settles: the stage reports failure."""
    A = np.array([[0.5, 1.0], [0.0, 0.3]])
    B = np.array([[0.0], [1.0]])
    ctl = HybridController(
        reference=ReferenceModel(np.array([[0.0, 1.0], [-4.0, -4.0]]), B),
        weights=[(np.eye(2), np.eye(1))],
        sign_L=-1,
        settings=ControllerSettings(stabilize=StabilizeSettings(gamma=1.0, max_time=3.0)),
    )
    try:
        simulate(LinearPlant(A, B), ctl, [1.0, 0.0], t_final=4.0)
    except FloatingPointError:
        pass
    assert ctl.stage.value == "failed"
    assert ctl.stabilizing_gain is None
