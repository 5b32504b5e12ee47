"""The hybrid controller as a state machine: what it may know, how it recovers, its log."""

import inspect
import tomllib
from importlib import resources

import numpy as np
import pytest

from intuitive_control import ConfigError, HybridController, Stage, load_scenario, simulate
from intuitive_control.config import Simulation, builtin_names, parse_scenario
from intuitive_control.experiments import build_controller
from intuitive_control.plants import HARRIER_A, HARRIER_B, LinearPlant, RigidBodyPlant
from intuitive_control.plants.helicopter.rig import FeedforwardPitchRig

from .conftest import HARRIER_AM, HARRIER_BM, run_dict, scenario_dict


def _objects(obj, seen=None):
    """Every object reachable from ``obj`` through attributes and containers."""
    seen = set() if seen is None else seen
    if id(obj) in seen:
        return
    seen.add(id(obj))
    yield obj
    if isinstance(obj, np.ndarray):
        return
    if isinstance(obj, dict):
        items = list(obj.values())
    elif isinstance(obj, list | tuple):
        items = list(obj)
    elif hasattr(obj, "__dict__"):
        items = list(vars(obj).values())
    elif hasattr(obj, "__dataclass_fields__"):
        items = [getattr(obj, f) for f in obj.__dataclass_fields__]
    else:
        return
    for item in items:
        yield from _objects(item, seen)


def _arrays(obj):
    """Every ndarray reachable from ``obj``."""
    return [a for a in _objects(obj) if isinstance(a, np.ndarray)]


def _holds(arrays, M) -> bool:
    return any(a.shape == M.shape and np.allclose(a, M) for a in arrays)


def test_the_controller_factory_takes_only_a_spec():
    sc = load_scenario("harrier-unknown-ab")
    params = list(inspect.signature(build_controller).parameters.values())
    assert [p.name for p in params] == ["spec"] and params[0].annotation == "ControllerSpec"
    for other in (sc, sc.simulation, sc.simulation.plant, sc.simulation.truth, None):
        with pytest.raises(TypeError, match="ControllerSpec"):
            build_controller(other)
    assert isinstance(build_controller(sc.spec), HybridController)


@pytest.mark.parametrize("name", builtin_names())
def test_no_spec_can_reach_its_plant(name):
    """The information rule by construction: nothing reachable from a spec is a plant, a
    truth or a simulation, and no array of it is a matrix its case does not know."""
    sc = load_scenario(name)
    reachable = list(_objects(sc.spec))
    plants = (LinearPlant, RigidBodyPlant, FeedforwardPitchRig, Simulation)
    assert not [o for o in reachable if isinstance(o, plants) or hasattr(o, "dynamics")]
    assert not [o for o in reachable if o is sc.simulation.plant or o is sc.simulation.truth]
    arrays = [o for o in reachable if isinstance(o, np.ndarray)]
    truth = sc.simulation.truth
    assert sc.spec.case == "rigid-body" or not _holds(arrays, truth.A)
    assert _holds(arrays, truth.B) == (sc.spec.case == "known-b")


def test_unknown_ab_controller_is_built_without_the_plant_matrices():
    sc = load_scenario("harrier-unknown-ab")
    ctl = build_controller(sc.spec)
    params = inspect.signature(HybridController).parameters
    assert "A" not in params and "plant" not in params
    arrays = _arrays(ctl)
    assert not _holds(arrays, HARRIER_A) and not _holds(arrays, HARRIER_B)
    # and the same controller object does its job on the real plant
    simulate(sc.simulation.plant, ctl, sc.simulation.x0)
    assert ctl.stage == Stage.IDENTIFIED


def test_known_b_controller_holds_the_told_B_never_the_plants():
    data = tomllib.loads(
        (
            resources.files("intuitive_control.config") / "scenarios" / "harrier-known-b.toml"
        ).read_text(encoding="utf-8")
    )
    ctl = build_controller(parse_scenario(data).spec)
    arrays = _arrays(ctl)
    assert _holds(arrays, HARRIER_B) and not _holds(arrays, HARRIER_A)
    told = 1.01 * HARRIER_B  # a B that differs from the simulated plant's
    data["known"]["B"] = told.tolist()
    arrays = _arrays(build_controller(parse_scenario(data).spec))
    assert _holds(arrays, told) and not _holds(arrays, HARRIER_B)
    del data["known"]  # the plant's B is never a fallback
    with pytest.raises(ConfigError, match=r"case 'known-b' needs \[known\] B"):
        parse_scenario(data)


def test_stage_log_has_times_and_reasons(harrier_unknown_ab):
    _, d = harrier_unknown_ab
    stages = [e["stage"] for e in d["stages"]]
    assert stages == ["stabilize", "optimize", "optimize", "validate", "identified"]
    times = [e["t"] for e in d["stages"]]
    assert times == sorted(times)
    assert all(e["reason"] for e in d["stages"])


def test_a_non_stabilizing_gain_is_never_handed_on():
    """From rest the exit test would hand on K = 0, which does not stabilize the Harrier: the
    certificate refuses it, MRAC explores until a gain is proven stabilizing, and no gain that
    the data refuse is ever applied (no return to stabilizing is needed)."""
    d = scenario_dict(
        "rest",
        HARRIER_A,
        HARRIER_B,
        [0, 0, 0, 0],
        HARRIER_AM,
        Bm=HARRIER_BM,
        weights=[{"Q": 1.0, "R": 1.0}, {"Q": 4.0, "R": 0.5}],
    )
    d["reference"]["gamma"] = 10.0
    out = run_dict(d)
    reasons = [e["reason"] for e in out["stages"]]
    assert "at rest" in reasons[1] and "not enough informative data" in reasons[1]
    assert not any("back to" in r for r in reasons)
    assert out["outcome"] == "identified"
    eig = np.array(out["stabilize"]["true_closed_loop_eigenvalues"])
    assert eig[:, 0].max() < 0
    assert all(p["P_error"] < 1e-6 for p in out["optimize"])


def test_controller_adds_a_weight_pair_when_identification_lacks_rank():
    d = scenario_dict(
        "proportional",
        HARRIER_A,
        HARRIER_B,
        [0, 0, 0, 2.0],
        HARRIER_AM,
        Bm=HARRIER_BM,
        weights=[{"Q": 1.0, "R": 1.0}, {"Q": 3.0, "R": 3.0}],
    )
    d["reference"]["gamma"] = 10.0
    out = run_dict(d)
    assert len(out["optimize"]) == 3 and out["optimize"][2]["added_by_controller"]
    assert any("adding a weight pair" in e["reason"] for e in out["stages"])
    assert out["identified"]["rank"] == 16
    assert out["identified"]["A_error"] < 1e-3


def test_step_checks_its_input():
    ctl = build_controller(load_scenario("harrier-unknown-ab").spec)
    ctl.step(0.0, np.zeros(4))
    with pytest.raises(ValueError, match="shape"):
        ctl.step(0.001, np.zeros(3))
    with pytest.raises(ValueError, match="increase"):
        ctl.step(0.0, np.zeros(4))


def test_real_time_loop_with_jittered_sample_times():
    """step() uses the times it is given, so an uneven real-time loop still works."""
    sc = load_scenario("harrier-unknown-ab")
    plant = LinearPlant(HARRIER_A, HARRIER_B)
    ctl = build_controller(sc.spec)
    rng = np.random.default_rng(np.random.SeedSequence(11))
    x, t = sc.simulation.x0.copy(), 0.0
    from intuitive_control.method.reference import zoh_discretize

    while t < 3.0:
        u = ctl.step(t, x)
        h = 1e-3 * (1 + 0.05 * rng.uniform(-1, 1))
        Phi, Gam = zoh_discretize(plant.A, plant.B, h)
        x, t = Phi @ x + Gam @ u, t + h
    assert ctl.stage in (Stage.OPTIMIZE, Stage.VALIDATE, Stage.IDENTIFIED)
    assert ctl.phases and np.all(
        np.linalg.eigvals(plant.A - plant.B @ ctl.phases[0].result.K).real < 0
    )


def test_parse_rejects_unknown_keys():
    d = scenario_dict("typo", HARRIER_A, HARRIER_B, [0, 0, 0, 1.0], HARRIER_AM, Bm=HARRIER_BM)
    d["optimize"] = {"windw": 0.02}
    with pytest.raises(ConfigError, match="windw"):
        parse_scenario(d)


def test_the_sampled_exploration_is_the_sum_of_sines_at_the_nominal_sample_times():
    # a table of the next 256 sample values read by index (method/excitation.py): across
    # its tables, a resync, a time stamp jittered off the grid and a jump back in time
    from intuitive_control.method.excitation import SampledSines, SumOfSines

    sines = SumOfSines(2, amplitude=0.1, n_sines=200, max_frequency=25.0, seed=4)
    sampled = SampledSines(sines, 1000.0)
    worst = 0.0
    for k in [*range(0, 1300, 2), 1299, 1300, 700, 701]:  # 2 ms blocks, then back in time
        t = 0.123 + k * 1e-3
        jitter = 3e-7 if k % 5 == 1 else 0.0  # read at the nearest sample time
        worst = max(worst, np.abs(sampled(t + jitter) - sines(t)).max())
    assert worst <= 1e-13 * sines.rms  # 3.5e-14 measured
    assert not sampled(0.5).flags.writeable  # a table's row: read only
