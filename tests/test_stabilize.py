"""MRAC: the derived adaptive laws make V fall; the seed's K(Ts) is reproduced; exit rules."""

import numpy as np
import pytest

from intuitive_control import ControllerSettings, HybridController, ReferenceModel, simulate
from intuitive_control.method.reference import zoh_discretize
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
    from .test_claims import _continuous_gain_at_2s

    assert np.abs(_continuous_gain_at_2s() - SEED_K_TS).max() < 2e-3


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
    """At rest there is nothing to adapt on: the exit test says so after one interval, and since
    no data can certify the (zero) gain of an unstable plant, MRAC goes on with exploration
    until a gain is certified."""
    ctl = _controller(gamma=10.0, sigma=100.0)
    simulate(LinearPlant(HARRIER_A, HARRIER_B), ctl, np.zeros(4), t_final=12.0)
    assert ctl.events[1].t == pytest.approx(1.0)
    assert (
        "at rest" in ctl.events[1].reason and "not enough informative data" in ctl.events[1].reason
    )
    assert ctl.events[1].stage.value == "stabilize"
    handoff = next(e for e in ctl.events if e.stage.value == "optimize")
    assert "certified" in handoff.reason and handoff.t <= 15.0  # 11 s


def test_stable_plant_with_tiny_error_ends_by_settling():
    A = np.array([[-1.0, 0.2], [0.0, -2.0]])
    B = np.array([[0.0], [1.0]])
    ctl = HybridController(
        reference=ReferenceModel(-2 * np.eye(2), B),
        weights=[(np.eye(2), np.eye(1))],
        settings=ControllerSettings(stabilize=StabilizeSettings(sigma=1e3)),
    )
    simulate(LinearPlant(A, B), ctl, [1e-6, 0.0], t_final=5.0)
    assert "settled" in ctl.events[1].reason


def test_wrong_sign_hands_on_only_a_certified_replacement():
    """With sgn(L*) wrong MRAC's error grows 1000x and its own gain is refused; the growth's
    windows certify the least-squares model's gain at the next sample, which stabilizes.
    (Where no gain can be certified the stage fails: ``test_hard_plants.py``.)"""
    A = np.array([[0.5, 1.0], [0.0, 0.3]])
    B = np.array([[0.0], [1.0]])
    ctl = HybridController(
        reference=ReferenceModel(np.array([[0.0, 1.0], [-4.0, -4.0]]), B),
        weights=[(np.eye(2), np.eye(1))],
        sign_L=-1,
        settings=ControllerSettings(stabilize=StabilizeSettings(gamma=1.0, max_time=3.0)),
    )
    simulate(LinearPlant(A, B), ctl, [1.0, 0.0], t_final=4.0)
    handed = next(e for e in ctl.events if e.stage.value == "optimize")
    assert "grew" in handed.reason and "MRAC's gain refused" in handed.reason
    assert np.linalg.eigvals(A - B @ ctl.stabilizing_gain).real.max() < -0.9  # -0.948
    assert ctl.stage.value == "identified"


# ------------------------------------------------------------------ reference input (L-hat)


def _reference_input(t):
    """A reference input that excites both inputs: two sines and an offset."""
    return np.array([np.sin(2.0 * t), np.cos(0.7 * t) + 0.5])


def _tracking_lyapunov_history(seed, sign_L_law=1.0, t_end=2.0, h=1e-3, gamma=2.0):
    """RK4 of a matched plant under both adaptive laws with r != 0; V along the way.

    ``V = e'Pe + tr(K~' Lambda K~)/gamma + tr(L~' Lambda L~)/gamma`` with ``Lambda = L*^-1``.
    ``sign_L_law = -1`` flips only the L-hat law.
    """
    A, B, Am, Bm, L, K_star = _matched_problem(seed)
    ref = ReferenceModel(Am, Bm)
    mrac = MRAC(ref, Bm, StabilizeSettings(gamma=gamma))
    P, Lam = ref.P, np.linalg.inv(L)
    n, m = B.shape

    def split(z):
        K = z[2 * n : 2 * n + m * n].reshape(m, n)
        return z[:n], z[n : 2 * n], K, z[2 * n + m * n :].reshape(m, m)

    def f(t, z):
        x, xm, K, Lh = split(z)
        r = _reference_input(t)
        dK, dL = mrac.gain_rates(x - xm, x, r)
        return np.concatenate(
            [A @ x + B @ (-K @ x + Lh @ r), Am @ xm + Bm @ r, dK.ravel(), sign_L_law * dL.ravel()]
        )

    def V(z):
        x, xm, K, Lh = split(z)
        e, Kt, Lt = x - xm, K - K_star, Lh - L
        return e @ P @ e + (np.trace(Kt.T @ Lam @ Kt) + np.trace(Lt.T @ Lam @ Lt)) / gamma

    z = np.concatenate([[1.0, -1.0, 0.5], np.zeros(n + m * n + m * m)])
    t, out = 0.0, [V(z)]
    for _ in range(int(round(t_end / h))):
        k1 = f(t, z)
        k2 = f(t + h / 2, z + h / 2 * k1)
        k3 = f(t + h / 2, z + h / 2 * k2)
        k4 = f(t + h, z + h * k3)
        z, t = z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4), t + h
        out.append(V(z))
    return np.array(out)


@pytest.mark.parametrize("seed", [0, 1])
def test_lyapunov_function_never_rises_with_a_reference_input(seed):
    """The L-hat law dL/dt = -gamma s Bm'P e r' keeps V' = -e'Ne <= 0 when r != 0."""
    V = _tracking_lyapunov_history(seed)
    assert np.all(np.diff(V) <= 1e-9 * V[0])
    assert V[-1] < 0.9 * V[0]


def test_wrong_sign_of_the_L_law_makes_V_rise():
    """The check above can fail: with the L-hat law's sign flipped (and only that) V rises."""
    V = _tracking_lyapunov_history(1, sign_L_law=-1.0, t_end=1.0)
    assert np.diff(V).max() > 1e-4 * V[0]  # 6e-4 in one step; the derived law: all < 0


def _sampled_tracking_error(sim, Am, Bm, r):
    """|x - xm| along a run, with xm propagated here (exactly, r held over each sample)."""
    h = sim.t[1] - sim.t[0]
    Phi, Gam = zoh_discretize(Am, Bm, h)
    xm, out = np.zeros(Am.shape[0]), []
    for t, x in zip(sim.t, sim.x, strict=True):
        out.append(np.linalg.norm(x - xm))
        xm = Phi @ xm + Gam @ r(t)
    return np.array(out)


def test_sampled_mrac_with_a_reference_input_never_raises_V():
    """The sampled laws (trapezoidal rule) at 1 kHz keep V from rising at every sample."""
    A, B, Am, Bm, L, K_star = _matched_problem(1)
    ref = ReferenceModel(Am, Bm)
    gamma, rate = 2.0, 1000.0
    mrac = MRAC(
        ref,
        Bm,
        StabilizeSettings(gamma=gamma, check_interval=10.0, max_time=10.0),
        reference_input=_reference_input,
    )
    Phi, Gam = zoh_discretize(A, B, 1.0 / rate)
    P, Lam = ref.P, np.linalg.inv(L)
    x = np.array([1.0, -1.0, 0.5])

    def V():
        e, Kt, Lt = x - mrac.xm, mrac.K - K_star, mrac.L - L
        return e @ P @ e + (np.trace(Kt.T @ Lam @ Kt) + np.trace(Lt.T @ Lam @ Lt)) / gamma

    mrac.reset(0.0, x)
    out = [V()]
    for k in range(1, int(4 * rate) + 1):
        x = Phi @ x + Gam @ mrac.control((k - 1) / rate, x)
        assert mrac.advance(k / rate, x) is None
        out.append(V())
    out = np.array(out)
    assert np.all(np.diff(out) <= 1e-9 * out[0])
    assert out[-1] < 0.5 * out[0]  # 0.45


def test_hybrid_controller_tracks_a_reference_input():
    """HybridController(..., reference_input=r): the plant follows the reference model."""
    A, B, Am, Bm, L, K_star = _matched_problem(1)
    ctl = HybridController(
        reference=ReferenceModel(Am, Bm),
        weights=[(np.eye(3), np.eye(2))],
        reference_input=_reference_input,
        settings=ControllerSettings(
            stabilize=StabilizeSettings(gamma=2.0, check_interval=20.0, max_time=20.0)
        ),
    )
    sim = simulate(LinearPlant(A, B), ctl, [1.0, -1.0, 0.5], t_final=10.0)
    assert ctl.stage.value == "stabilize"
    e = _sampled_tracking_error(sim, Am, Bm, _reference_input)
    rms_first, rms_last = np.sqrt(np.mean(e[:1000] ** 2)), np.sqrt(np.mean(e[-1000:] ** 2))
    assert rms_last < 0.4 * rms_first  # 0.77 -> 0.20


# ------------------------------------------------------------------ the stationary exit rule


def _noisy_stabilize(std, seed=0, x0=0.2):
    """Stabilize the Harrier from a small error while the sensor adds white noise."""
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    ctl = _controller(gamma=10.0)
    sim = simulate(
        LinearPlant(HARRIER_A, HARRIER_B),
        ctl,
        [0, 0, 0, x0],
        t_final=30.0,
        measure=lambda t, x: x + std * rng.standard_normal(4),
        stop=lambda c: c.stage.value != "stabilize",
    )
    return ctl, sim


def test_stationary_rule_ends_the_stage_at_the_noise_floor():
    """With sensor noise |e|^2 never decays below the noise variance: J grows by a steady
    amount per interval and the settled rule cannot fire, the stationary rule does."""
    ctl, sim = _noisy_stabilize(0.05)
    event = ctl.events[1]
    assert event.t == pytest.approx(4.0) and "stationary" in event.reason
    # J from what the controller saw (r = 0 and xm0 = 0, so e = y)
    ee = np.sum(sim.y**2, axis=1)
    J = np.concatenate([[0.0], np.cumsum(0.5 * (ee[1:] + ee[:-1]) * np.diff(sim.t))])
    J_checks = J[[1000, 2000, 3000, 4000]]
    growth = np.diff(np.concatenate([[0.0], J_checks]))
    assert growth[-1] > 0.05 * J_checks[-1]  # not settled: 0.0131 of 0.139
    assert growth[1:].max() <= 1.25 * growth[1:].min()  # the three last growths agree
    assert growth[-1] < 0.5 * growth[0]  # far below the initial transient's
    # the floor is the noise: 4 states x 0.05^2 per second
    assert growth[-1] == pytest.approx(4 * 0.05**2, rel=0.5)
    # the MRAC gain stabilizes the true plant; with noise of a quarter of the signal the data
    # cannot certify it, so it is not handed on
    assert np.linalg.eigvals(HARRIER_A - HARRIER_B @ ctl.gain).real.max() < -0.05
    assert ctl.stabilizing_gain is None and ctl.stage.value == "stabilize"


def test_same_start_without_noise_ends_by_settling():
    ctl, _ = _noisy_stabilize(0.0)
    assert ctl.events[1].t == pytest.approx(2.0) and "settled" in ctl.events[1].reason


def test_square_sums_in_batches_round_as_one_row_at_a_time():
    from intuitive_control.method.samples import SquareSum

    rng = np.random.default_rng(np.random.SeedSequence(11))
    rows = rng.normal(size=(1000, 3)) * 10.0 ** rng.uniform(-1, 1, size=(1000, 3))
    batched, one_at_a_time = SquareSum(3, batch=7), np.zeros(3)
    for k, row in enumerate(rows, 1):
        batched.add(row)
        one_at_a_time += row * row
        if k % 333 == 0:  # a read between batches changes nothing
            np.testing.assert_array_equal(batched.total, one_at_a_time)
    assert batched.count == 1000
    np.testing.assert_array_equal(batched.total, one_at_a_time)  # bit for bit
    pairwise = np.sum(np.ascontiguousarray((rows * rows).T), axis=1)
    assert not np.array_equal(pairwise, one_at_a_time)  # the order of the sum matters


def test_mrac_keeps_its_gain_negated_and_controls_with_it():
    ref = ReferenceModel(HARRIER_AM, HARRIER_BM)
    K0 = np.arange(8.0).reshape(2, 4) - 3.5
    mrac = MRAC(ref, HARRIER_BM, StabilizeSettings(gamma=10.0), K0=K0)
    np.testing.assert_array_equal(mrac.K, K0)
    x = np.array([0.3, -1.2, 2.0, 0.7])
    np.testing.assert_array_equal(mrac.control(0.0, x), -(K0 @ x))
    mrac.reset(0.0, x)
    mrac.advance(1e-3, 1.01 * x)
    assert not np.array_equal(mrac.K, K0)  # it adapted
    np.testing.assert_array_equal(mrac.control(1e-3, x), -(mrac.K @ x))
