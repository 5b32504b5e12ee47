"""The hybrid controller as a state machine: what it may know, how it recovers, its log."""

import inspect
from dataclasses import replace

import numpy as np
import pytest

from intuitive_control import HybridController, Stage, load_scenario, simulate
from intuitive_control.config import parse_scenario
from intuitive_control.experiments import build_controller
from intuitive_control.plants import HARRIER_A, HARRIER_B, LinearPlant

from .conftest import HARRIER_AM, HARRIER_BM, run_dict, scenario_dict


class _Untouchable:
    """Stands in for the plant: any attribute access fails the test."""

    def __getattr__(self, name):
        raise AssertionError(f"the controller builder read plant.{name}")


def _arrays(obj, seen=None):
    """Every ndarray reachable from ``obj`` through attributes and containers."""
    seen = set() if seen is None else seen
    if id(obj) in seen:
        return
    seen.add(id(obj))
    if isinstance(obj, np.ndarray):
        yield obj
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
        yield from _arrays(item, seen)


def test_unknown_ab_controller_is_built_without_the_plant_matrices():
    sc = load_scenario("harrier-unknown-ab")
    # dataclasses.replace, not with_settings: the run-size check of with_settings reads the
    # truth's dimensions, and only the controller builder is under test here
    ctl = build_controller(replace(sc, plant=_Untouchable(), truth=_Untouchable()))
    params = inspect.signature(HybridController).parameters
    assert "A" not in params and "plant" not in params
    for arr in _arrays(ctl):
        for M in (HARRIER_A, HARRIER_B):
            assert not (arr.shape == M.shape and np.allclose(arr, M)), "found a plant matrix"
    # and the same controller object does its job on the real plant
    simulate(sc.plant, ctl, sc.x0)
    assert ctl.stage == Stage.IDENTIFIED


def test_known_b_controller_holds_B_but_never_A():
    sc = load_scenario("harrier-known-b")
    ctl = build_controller(replace(sc, plant=_Untouchable()))
    arrays = list(_arrays(ctl))
    assert any(a.shape == HARRIER_B.shape and np.allclose(a, HARRIER_B) for a in arrays)
    assert not any(a.shape == HARRIER_A.shape and np.allclose(a, HARRIER_A) for a in arrays)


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
    ctl = build_controller(load_scenario("harrier-unknown-ab"))
    ctl.step(0.0, np.zeros(4))
    with pytest.raises(ValueError, match="shape"):
        ctl.step(0.001, np.zeros(3))
    with pytest.raises(ValueError, match="increase"):
        ctl.step(0.0, np.zeros(4))


def test_real_time_loop_with_jittered_sample_times():
    """step() uses the times it is given, so an uneven real-time loop still works."""
    sc = load_scenario("harrier-unknown-ab")
    plant = LinearPlant(HARRIER_A, HARRIER_B)
    ctl = build_controller(sc)
    rng = np.random.default_rng(np.random.SeedSequence(11))
    x, t = sc.x0.copy(), 0.0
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
    from intuitive_control import ConfigError

    with pytest.raises(ConfigError, match="windw"):
        parse_scenario(d)
