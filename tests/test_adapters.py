"""Plant adapters: a python-control ``StateSpace``, a function ``f(t, x, u)`` and a Gymnasium
environment run the controller; the identified model comes back as a ``StateSpace``; wrong
objects get one-line errors that name what is missing."""

import re
import sys
from pathlib import Path

import numpy as np
import pytest

from intuitive_control import ConfigError, LinearPlant, build_controller, load_scenario
from intuitive_control.method.reference import zoh_discretize
from intuitive_control.plants import HARRIER_A, HARRIER_B, RigidBodyPlant, harrier
from intuitive_control.sim import simulate
from intuitive_control.sim.adapters import FunctionPlant, as_plant
from intuitive_control.sim.environment import check_environment, run_environment
from intuitive_control.sim.statespace import identified_statespace, to_statespace

SCENARIO = load_scenario("harrier-unknown-ab")
X0 = SCENARIO.simulation.x0


def _controller():
    return build_controller(SCENARIO.spec)


def _one_line_error(match, call, *args, **kwargs):
    with pytest.raises(ConfigError, match=match) as info:
        call(*args, **kwargs)
    assert "\n" not in str(info.value)


@pytest.fixture(scope="module")
def exact_run():
    """The Harrier through the library's own linear plant (A and B unknown to the controller)."""
    controller = _controller()
    return controller, simulate(harrier(), controller, X0)


@pytest.fixture(scope="module")
def control():
    return pytest.importorskip("control")


@pytest.fixture(scope="module")
def linear_env():
    """A Gymnasium environment: a linear plant discretized exactly over its step ``dt``."""
    gym = pytest.importorskip("gymnasium")

    class LinearEnv(gym.Env):
        def __init__(self, A, B, x0, dt, *, limit=np.inf):
            self.Phi, self.Gam = zoh_discretize(A, B, dt)
            self.x0, self.dt, self.limit = np.asarray(x0, dtype=float), dt, limit
            n, m = np.shape(B)
            self.action_space = gym.spaces.Box(-np.inf, np.inf, (m,), np.float64)
            self.observation_space = gym.spaces.Box(-np.inf, np.inf, (n,), np.float64)

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            self.x = self.x0 * (1 + 0.1 * self.np_random.uniform(-1, 1, self.x0.shape))
            return self.x.copy(), {}

        def step(self, u):
            self.x = self.Phi @ self.x + self.Gam @ u
            terminated = bool(np.linalg.norm(self.x) > self.limit)
            return self.x.copy(), -float(self.x @ self.x), terminated, False, {}

    def make(dt=1e-3, **kwargs):
        return LinearEnv(HARRIER_A, HARRIER_B, X0, dt, **kwargs)

    return make


def test_statespace_runs_exactly_like_the_linear_plant(control, exact_run):
    controller, reference = exact_run
    system = control.ss(HARRIER_A, HARRIER_B, np.eye(4), 0)
    plant = as_plant(system)
    assert plant.is_linear and np.array_equal(plant.A, HARRIER_A)
    other = _controller()
    sim = simulate(system, other, X0)
    assert other.outcome == controller.outcome == "identified"
    # bit for bit: the StateSpace becomes the same LinearPlant, so both runs do the same
    # arithmetic in the same process (on any BLAS kernel)
    assert np.array_equal(sim.x, reference.x) and np.array_equal(sim.u, reference.u)
    assert np.array_equal(other.identification.A, controller.identification.A)


def test_function_plant_agrees_to_runge_kutta_accuracy(exact_run):
    controller, reference = exact_run
    plant = as_plant(lambda t, x, u: HARRIER_A @ x + HARRIER_B @ u, n_states=4, n_inputs=2)
    assert isinstance(plant, FunctionPlant) and not plant.is_linear
    other = _controller()
    sim = simulate(plant, other, X0)  # 2 RK4 steps per 1 ms sample
    assert other.outcome == "identified" and sim.x.shape == reference.x.shape
    # different arithmetic (RK4 against the exact discretization), so tolerances: measured
    # 1.4e-13 in the states and 1.5e-10 in the identified A with the default and the Prescott
    # kernel alike (RK4's own error; the kernels' rounding is 1e-15). Both runs make the same
    # decisions on every kernel, which the bounds need: with validation under another phase's
    # gain the states part by 1e-3 from 2.72 s on
    assert np.abs(sim.x - reference.x).max() < 1e-12
    assert np.abs(other.identification.A - controller.identification.A).max() < 1e-9


def test_own_plants_pass_unchanged():
    for plant in (harrier(), RigidBodyPlant(np.diag([5.0, 4.0, 3.0]))):
        assert as_plant(plant) is plant
    _one_line_error("n_states = 3, but the plant has 4", as_plant, harrier(), n_states=3)


def test_function_plant_checks_its_derivative():
    plant = as_plant(lambda t, x, u: x[:3], n_states=4, n_inputs=2)
    _one_line_error(
        r"f\(t, x, u\) returned shape \(3,\), expected \(4,\)",
        plant.dynamics,
        0.0,
        np.zeros(4),
        np.zeros(2),
    )
    _one_line_error("n_inputs must be a positive integer", as_plant, np.sin, n_states=1, n_inputs=0)


def test_identified_model_as_statespace(control, exact_run):
    controller, _ = exact_run
    system = identified_statespace(controller)
    assert isinstance(system, control.StateSpace) and system.dt == 0
    assert np.array_equal(system.A, controller.identification.A)
    assert np.array_equal(system.B, controller.identification.B)
    assert np.array_equal(system.C, np.eye(4)) and not np.any(system.D)
    # measured: 1.7e-6 (README), the model of the run that the statespace carries
    assert np.linalg.norm(system.A - HARRIER_A) < 3e-6
    fresh = _controller()
    _one_line_error(
        r"no verified identified model \(outcome: incomplete\)", identified_statespace, fresh
    )
    _one_line_error("B has 3 rows", to_statespace, np.eye(2), np.ones((3, 1)))


def test_missing_extras_name_the_install_command(monkeypatch, exact_run):
    monkeypatch.setitem(sys.modules, "control", None)
    _one_line_error(
        r"needs python-control, which is not installed: pip install 'intuitive-control\[control\]'",
        identified_statespace,
        exact_run[0],
    )
    monkeypatch.setitem(sys.modules, "gymnasium", None)
    monkeypatch.setitem(sys.modules, "gymnasium.spaces", None)
    _one_line_error(
        r"needs Gymnasium, which is not installed: pip install 'intuitive-control\[gym\]'",
        check_environment,
        None,
        4,
        2,
    )


def test_wrong_plants_name_what_is_missing(control):
    class DynamicsOnly:
        def dynamics(self, t, x, u):
            return x

    def f(t, x, u):
        return x

    eye = np.eye(4)
    cases = [
        ({"A": HARRIER_A}, r"plant has no dynamics\(t, x, u\), is not a control.StateSpace"),
        (DynamicsOnly(), "has dynamics.* but no n_states, n_inputs, is_linear"),
        (f, "needs n_states and n_inputs"),
        (control.ss(HARRIER_A, HARRIER_B, eye, 0, dt=0.001), r"discrete-time \(dt = 0.001\)"),
        (control.ss(HARRIER_A, HARRIER_B, eye[:2], 0), "full state .*its C is 2x4"),
        (control.ss(HARRIER_A, HARRIER_B, eye[::-1], 0), "C = I.* not the identity"),
        (control.ss(HARRIER_A, HARRIER_B, eye, np.ones((4, 2))), "D = 0"),
        (control.tf([1.0], [1.0, 1.0]), "control.TransferFunction is not a plant"),
    ]
    for obj, match in cases:
        _one_line_error(match, as_plant, obj)
    _one_line_error("needs n_inputs", as_plant, f, n_states=4)
    _one_line_error(
        r"as_plant\(f, n_states=..., n_inputs=...\)", simulate, f, _controller(), eye[0]
    )


def test_environment_run_identifies_the_plant(linear_env):
    env = linear_env()
    controller = _controller()
    check_environment(env, 4, 2, sample_rate=controller.settings.sample_rate)
    run = run_environment(env, controller, seed=0)
    assert controller.outcome == "identified" and run.ended == "settled"
    # measured: 2.2e-6 (float64 observations)
    assert np.linalg.norm(controller.identification.A - HARRIER_A) < 5e-6
    assert np.isnan(run.reward[-1]) and np.all(run.reward[:-1] < 0)
    # the same series as the simulation of the same plant from the same state, bit for bit:
    # the environment steps with the same zero-order-hold matrices as the simulation
    other = _controller()
    sim = simulate(LinearPlant(HARRIER_A, HARRIER_B), other, env.reset(seed=0)[0])
    assert np.array_equal(run.x, sim.x) and np.array_equal(run.y, sim.y)
    assert np.array_equal(run.u, sim.u) and np.array_equal(run.stage, sim.stage)
    assert np.array_equal(run.t, sim.t) and np.array_equal(run.K, sim.K, equal_nan=True)


def test_environment_end_flags_end_the_run(linear_env):
    from gymnasium.wrappers import TimeLimit

    run = run_environment(TimeLimit(linear_env(), max_episode_steps=300), _controller(), seed=0)
    assert run.ended == "truncated" and len(run.t) == 301
    run = run_environment(linear_env(limit=3.0), _controller(), seed=0)
    norms = np.linalg.norm(run.x, axis=1)
    assert run.ended == "terminated" and norms[-1] > 3.0 and np.all(norms[:-1] <= 3.0)
    run = run_environment(linear_env(), _controller(), seed=0, t_final=0.2)
    assert run.ended == "t_final" and len(run.t) == 201


def test_wrong_environments_name_what_is_missing(linear_env):
    from gymnasium import spaces

    controller = _controller()
    _one_line_error(
        "steps dt = 0.01 s but the controller samples every 0.001 s: set the controller's "
        "sample_rate to 100 Hz",
        run_environment,
        linear_env(dt=0.01),
        controller,
        seed=0,
    )
    replaced = [
        ("action_space", spaces.Discrete(3), "action_space is a Discrete of int64; a continuous"),
        ("action_space", spaces.Box(-1, 1, (2,), np.int64), "Box of int64; a continuous"),
        ("action_space", None, "has no action_space"),
        ("observation_space", spaces.Box(-1, 1, (5,)), r"has shape \(5,\); 4 states"),
    ]
    for attribute, space, match in replaced:
        env = linear_env()
        setattr(env, attribute, space)
        _one_line_error(match, run_environment, env, controller, seed=0)
        _one_line_error(match, check_environment, env, 4, 2)

    env = linear_env()
    env.action_space = spaces.Box(-1.0, 1.0, (2,), np.float64)
    _one_line_error(
        r"bounds the inputs to low \[-1.0, -1.0\], high \[1.0, 1.0\]: the controller's "
        r"input_limits must lie within them \(they are none\)",
        run_environment,
        env,
        controller,
        seed=0,
    )
    check_environment(env, 4, 2, input_limits=[[-1.0, 1.0], [-0.5, 0.5]])
    _one_line_error(
        r"must lie within them \(they are \[\[-2.0, 2.0\]",
        check_environment,
        env,
        4,
        2,
        input_limits=[[-2.0, 2.0], [-1.0, 1.0]],
    )

    env = linear_env()
    env.step = lambda u: (np.zeros(4), 0.0, False, {})
    _one_line_error(
        r"returned 4 values; Gymnasium returns \(observation, reward, terminated, truncated",
        check_environment,
        env,
        4,
        2,
    )
    env.reset = lambda seed=None: np.zeros(4)
    _one_line_error(r"must return \(observation, info\)", check_environment, env, 4, 2)
    env.reset = lambda seed=None: (np.zeros(3), {})
    _one_line_error(
        r"observed shape \(3,\); the controller needs the full state", check_environment, env, 4, 2
    )


def test_interop_examples_print_what_the_page_quotes(control, capsys):
    pytest.importorskip("gymnasium")
    page = (Path(__file__).resolve().parents[1] / "docs" / "interop.md").read_text()
    examples = re.findall(r"```python\n(.*?)```", page, flags=re.S)
    assert len(examples) == 3
    for i, code in enumerate(examples, 1):
        exec(compile(code, f"docs/interop.md example {i}", "exec"), {"__name__": "example"})
    printed = capsys.readouterr().out.splitlines()
    assert len(printed) == 6
    missing = [line for line in printed if f"`{line}`" not in page]
    assert not missing, f"docs/interop.md does not quote {missing}"


def test_a_diverged_state_stops_the_run_and_a_huge_finite_one_does_not():
    """The simulator raises at the first sample whose state is not finite, with its time, and
    runs on with finite states whose sum of entries overflows (without warnings)."""

    class Hold:
        def step(self, t, y):
            return np.zeros(1)

    big = as_plant(lambda t, x, u: np.zeros(2), n_states=2, n_inputs=1)
    with np.errstate(all="raise"):
        run = simulate(big, Hold(), [1.7e308, 1.7e308], t_final=0.01, sample_rate=1000.0)
    assert run.x.shape == (11, 2) and np.all(run.x == 1.7e308)
    # x' = x^2 from 1 blows up at t = 1 s; one RK4 step per 10 ms overflows at 1.03 s
    blow = as_plant(lambda t, x, u: x * x, n_states=1, n_inputs=1)
    with np.errstate(over="ignore", invalid="ignore"):
        with pytest.raises(FloatingPointError, match=r"diverged at t = 1\.030 s"):
            simulate(blow, Hold(), [1.0], t_final=2.0, sample_rate=100.0, substeps=1)
