"""Process disturbances: the simulated model (truth only), and learning and validation under it."""

from dataclasses import fields

import numpy as np
import pytest
from scipy.linalg import expm, solve_continuous_are

from intuitive_control.checks import ConfigError
from intuitive_control.config import parse_scenario
from intuitive_control.config.spec import ControllerSpec
from intuitive_control.method.estimate import integral_least_squares
from intuitive_control.method.excitation import SumOfSines
from intuitive_control.method.recorder import WindowRecorder
from intuitive_control.method.reference import zoh_discretize
from intuitive_control.method.validate import validate_model
from intuitive_control.plants import HARRIER_A, HARRIER_B
from intuitive_control.plants.linear import LinearPlant
from intuitive_control.sim import DisturbanceModel, simulate
from intuitive_control.sim.adapters import as_plant
from intuitive_control.sim.disturbance import discrete_covariance

from .conftest import HARRIER_AM, scenario_dict
from .test_optimize import K0

A2 = np.array([[0.0, 1.0], [-2.0, -0.5]])
B2 = np.array([[0.0], [1.0]])


def _harrier(windows: int, intensity: float, seed: int, sigma: float = 0.0):
    """Windows of the Harrier under ``u = -K0 y + d``, pushed by white noise of ``intensity``
    per state per sqrt(s) (exact increments), measured with white noise ``sigma``."""
    h = 1e-3
    Phi, Gam = zoh_discretize(HARRIER_A, HARRIER_B, h)
    d = SumOfSines(2, amplitude=0.1, seed=seed)
    push = DisturbanceModel(np.full(4, intensity), seed=seed)()
    rng = np.random.default_rng(np.random.SeedSequence([seed, 1]))
    plant = LinearPlant(HARRIER_A, HARRIER_B)
    x, t, u = np.array([0.1, 0.2, -0.1, 0.5]), 0.0, np.zeros(2)

    def measure(x):
        return x + sigma * rng.standard_normal(4) if sigma else x

    y = measure(x)
    rec = WindowRecorder(4, 2, 0.01, 2)
    rec.start(t, y)
    while rec.n_windows < windows:
        if rec.block_start:
            u = -K0 @ y + d(t)
        x = Phi @ x + Gam @ u + push.increments(plant.A, h, 1)[0]
        t += h
        y = measure(x)
        rec.add(t, y, u)
    return rec.data()


def test_discrete_covariance_is_the_integral_of_the_propagated_intensity():
    """Van Loan's ``Qd`` against the midpoint rule of ``int exp(As) W exp(A's) ds`` on 4000
    steps (agreement to 2e-8 relative; the midpoint rule's own error is about 1e-8)."""
    W = np.array([[0.3, 0.1], [0.1, 2.0]])
    h = 0.05
    s = (np.arange(4000) + 0.5) * h / 4000
    ref = sum(expm(A2 * si) @ W @ expm(A2.T * si) for si in s) * h / 4000
    Qd = discrete_covariance(A2, W, h)
    assert np.allclose(Qd, Qd.T)
    assert np.linalg.norm(Qd - ref) / np.linalg.norm(ref) < 1e-7


def test_increments_have_their_exact_covariance_and_are_seeded():
    """Linear plants get increments of covariance ``Qd`` (sampled within 3 %, 20000 draws);
    other plants ``S G sqrt(h/substeps) N(0, I)`` per substep; one seed, one stream."""
    G = np.array([[1.0], [0.5]])
    model = DisturbanceModel(np.array([0.2, 0.4]), G, seed=7)
    plant, h = LinearPlant(A2, B2), 0.01
    draws = np.array([model().increments(plant.A, h, 2)[0] for _ in range(3)])
    assert np.array_equal(draws[0], draws[1])  # every stream starts the same
    stream = model()
    e = np.array([stream.increments(plant.A, h, 2)[0] for _ in range(20000)])
    Qd = discrete_covariance(A2, model.diffusion @ model.diffusion.T, h)
    assert np.linalg.norm(np.cov(e.T) - Qd) / np.linalg.norm(Qd) < 0.03
    z = model().increments(None, h, 4)
    assert z.shape == (4, 2)
    assert np.allclose(z[:, 0], z[:, 1])  # one Wiener process through S G = [0.2, 0.2]'
    assert not np.allclose(z[0], z[1])


def test_simulated_stationary_variance_matches_the_lyapunov_solution():
    """An uncontrolled stable plant pushed by white noise reaches the covariance ``X`` of
    ``A X + X A' + W = 0``: exact increments (linear) and Euler-Maruyama substeps (the same
    plant as a function) both within 10 % over 1000 s (a sampling error of about 5 %)."""
    from scipy.linalg import solve_continuous_lyapunov

    class Zero:
        settings = type("S", (), {"sample_rate": 50.0, "input_delay": 0})()

        def step(self, t, x):
            return np.zeros(1)

    A = np.array([[0.0, 1.0], [-2.0, -3.0]])
    W = np.diag([0.04, 0.09])
    X = solve_continuous_lyapunov(A, -W)
    model = DisturbanceModel(np.sqrt(np.diag(W)), seed=3)
    for plant in (
        LinearPlant(A, B2),
        as_plant(lambda t, x, u: A @ x + B2 @ u, n_states=2, n_inputs=1),
    ):
        res = simulate(plant, Zero(), [0.0, 0.0], t_final=1000.0, substeps=4, disturbance=model)
        C = np.cov(res.x[500:].T)
        assert np.linalg.norm(C - X) / np.linalg.norm(X) < 0.1


def test_a_changed_plant_is_pushed_with_the_covariance_of_its_new_dynamics():
    """After a change of ``A`` the sampled plant's stationary covariance is that of the new
    ``A``'s exact increments (within 10 % over 4000 s at 2 Hz; a sampling error of about 3 %),
    not of increments with the old ``A``'s covariance (48 % off at this sample interval)."""
    from scipy.linalg import expm, solve_discrete_lyapunov

    from intuitive_control.sim import PlantChange

    class Zero:
        settings = type("S", (), {"sample_rate": 2.0, "input_delay": 0})()

        def step(self, t, x):
            return np.zeros(1)

    A_old = np.array([[0.0, 1.0], [-0.5, -0.6]])
    A_new = np.array([[0.0, 1.0], [-2.0, -3.0]])
    W = np.diag([0.04, 0.09])
    h, Phi = 0.5, expm(A_new * 0.5)
    X_new, X_stale = (
        solve_discrete_lyapunov(Phi, discrete_covariance(A, W, h)) for A in (A_new, A_old)
    )
    assert np.linalg.norm(X_stale - X_new) > 0.4 * np.linalg.norm(X_new)
    model = DisturbanceModel(np.sqrt(np.diag(W)), seed=3)
    res = simulate(
        LinearPlant(A_old, B2),
        Zero(),
        [0.0, 0.0],
        t_final=4005.0,
        disturbance=model,
        changes=[PlantChange(t=5.0, A=A_new)],
    )
    C = np.cov(res.x[res.t >= 10.0].T)
    assert np.linalg.norm(C - X_new) / np.linalg.norm(X_new) < 0.1


def _dist_scenario(**disturbance):
    d = scenario_dict("pushed", HARRIER_A, HARRIER_B, [0.1, 0.2, -0.1, 0.5], HARRIER_AM)
    d["disturbance"] = disturbance
    return d


def test_the_disturbance_table_reaches_only_the_simulation():
    """``[disturbance]`` becomes the simulation's model, relative to a scale when given; the
    controller spec has no field for it and is the same with or without it."""
    scale = [0.1, 1.0, 0.3, 0.5]
    sc = parse_scenario(_dist_scenario(intensity=0.01, scale=scale, seed=4))
    assert np.allclose(sc.simulation.disturbance.intensity, 0.01 * np.array(scale))
    assert np.allclose(sc.simulation.disturbance.G, np.eye(4))
    plain = _dist_scenario()
    del plain["disturbance"]
    with np.printoptions(threshold=10**6, precision=17):
        assert repr(parse_scenario(plain).spec) == repr(sc.spec)
    assert parse_scenario(plain).simulation.disturbance is None
    names = {f.name for f in fields(ControllerSpec)} | {
        f.name for f in fields(type(sc.spec.settings))
    }
    assert not any("disturb" in name or "noise" in name for name in names)
    G = parse_scenario(
        _dist_scenario(intensity=[1.0, 2.0, 0.0, 0.0], G=[[1.0], [1.0], [0.0], [0.0]])
    )
    assert G.simulation.disturbance.diffusion.tolist() == [[1.0], [2.0], [0.0], [0.0]]


@pytest.mark.parametrize(
    "table, match",
    [
        ({"scale": [1.0] * 4}, "intensity is required"),
        ({"intensity": -1.0}, ">= 0"),
        ({"intensity": 1.0, "G": [[1.0], [1.0]]}, "4 rows"),
        ({"intensity": 1.0, "scale": 0.0}, "scale must be > 0"),
        ({"intensity": 1.0, "gust": 2.0}, "gust"),
    ],
)
def test_bad_disturbance_tables_are_one_line_errors(table, match):
    with pytest.raises(ConfigError, match=match):
        parse_scenario(_dist_scenario(**table))


def test_a_disturbance_needs_a_plant():
    d = _dist_scenario(intensity=0.01)
    del d["plant"]
    with pytest.raises(ConfigError, match="disturbance needs a \\[plant\\]"):
        parse_scenario(d)


def test_the_noise_estimate_notices_process_noise():
    """Second differences of a pushed state carry ``e_k+1 - Phi e_k``, of covariance about
    ``2 W h``, which the estimate reads as ``W h / 3``: at 1e-3 per sqrt(s) on the Harrier
    (about 1e-2 of these windows' RMS) the relative estimate is about 1e-4, 100x the floor;
    clean windows stay far below it."""
    pushed = _harrier(300, 1e-3, 0)
    assert pushed.noisy
    expected = np.sqrt(4 * 1e-6 * 1e-3 / 3 / np.mean(np.einsum("lii->l", pushed.Ixx) / 0.01))
    assert 0.5 < pushed.relative_noise / expected < 2.0
    assert not _harrier(300, 0.0, 0).noisy


def test_least_squares_error_bars_hold_under_process_noise():
    """The hat rows' noise ``int phi dw`` correlates by +1/4 with its neighbours'; the
    integral least-squares covariance takes the residuals' lag-one correlation, so its 95 %
    intervals hold the truth in 93 % of the 48 entries of 2 batches (93 % over 8, measured),
    where the differenced-noise form (-1/2) held far fewer."""
    z = []
    for seed in range(2):
        est = integral_least_squares(_harrier(1000, 1e-2, 100 + seed))
        z += [((est.A - HARRIER_A) / est.se_A).ravel(), ((est.B - HARRIER_B) / est.se_B).ravel()]
    coverage = np.mean(np.abs(np.concatenate(z)) < 1.96)
    assert 0.8 <= coverage <= 1.0


def test_validation_passes_within_both_error_bars_and_refuses_beyond():
    """Noisy fresh windows: a model 3 % off whose error bars say so passes (its distance from
    the fresh estimate is a chi-square of the size of its degrees of freedom); the same model
    claiming 0.1 % fails, and so does a model 30 % off with 3 % error bars."""
    data = _harrier(1500, 1e-2, 5)
    est = integral_least_squares(data)
    rng = np.random.default_rng(np.random.SeedSequence(11))
    se_A = 0.03 * np.abs(HARRIER_A) + 1e-3
    se_B = 0.03 * np.abs(HARRIER_B) + 1e-3
    A = HARRIER_A + se_A * rng.standard_normal(HARRIER_A.shape)
    B = HARRIER_B + se_B * rng.standard_normal(HARRIER_B.shape)
    I2, I4 = np.eye(2), np.eye(4)

    def check(A, B, se):
        P = solve_continuous_are(A, B, I4, I2)  # consistent with its model by construction
        return validate_model(data, A, B, [P], [I4], [I2], tol=1e-2, model_se=se)

    assert check(A, B, (se_A, se_B)).passed
    assert not check(A, B, (se_A / 30, se_B / 30)).passed
    wrong = HARRIER_A + 10 * se_A * np.sign(rng.standard_normal(HARRIER_A.shape))
    assert not check(wrong, B, (se_A, se_B)).passed
    assert np.linalg.norm(est.se_A) / np.linalg.norm(est.A) > 1e-2  # fresh data alone: > 1 %
