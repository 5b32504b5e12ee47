"""Bad input gets a clear ConfigError naming what is wrong."""

import numpy as np
import pytest

from intuitive_control import ConfigError, LinearPlant, ReferenceModel, WeightPair
from intuitive_control.checks import pbh_singular_values
from intuitive_control.plants import HARRIER_A, HARRIER_B


def test_plant_shapes_and_values():
    with pytest.raises(ConfigError, match="square"):
        LinearPlant(np.ones((2, 3)), np.ones((2, 1)))
    with pytest.raises(ConfigError, match="same number of rows"):
        LinearPlant(np.eye(3), np.ones((2, 1)))
    with pytest.raises(ConfigError, match="NaN"):
        LinearPlant([[np.nan, 0], [0, 1]], [[0], [1]])
    with pytest.raises(ConfigError, match="matrix of numbers"):
        LinearPlant([["a", 0], [0, 1]], [[0], [1]])


def test_unstabilizable_pair_is_rejected_stable_uncontrollable_mode_is_not():
    # unstable mode at +1 not reachable from the input
    with pytest.raises(ConfigError, match="not stabilizable"):
        LinearPlant([[1.0, 0.0], [0.0, -1.0]], [[0.0], [1.0]])
    # an uncontrollable but stable mode is fine
    LinearPlant([[-1.0, 0.0], [0.0, 1.0]], [[0.0], [1.0]])
    LinearPlant(HARRIER_A, HARRIER_B)


def test_reference_model_must_be_hurwitz():
    with pytest.raises(ConfigError, match="Hurwitz"):
        ReferenceModel(np.array([[0.1, 0.0], [0.0, -1.0]]))
    ref = ReferenceModel(-np.eye(2))
    assert np.allclose(ref.Am.T @ ref.P + ref.P @ ref.Am, -np.eye(2))


def test_weights():
    with pytest.raises(ConfigError, match="positive semidefinite"):
        WeightPair(np.diag([1.0, -1.0]), np.eye(1))
    with pytest.raises(ConfigError, match="positive definite"):
        WeightPair(np.eye(2), np.zeros((1, 1)))
    with pytest.raises(ConfigError, match="symmetric"):
        WeightPair(np.array([[1.0, 1.0], [0.0, 1.0]]), np.eye(1))
    WeightPair(np.zeros((2, 2)), np.eye(1))  # Q = 0 is semidefinite


def test_scenario_reference_in_the_docs_is_generated_from_the_schema():
    from pathlib import Path

    from intuitive_control.config.schema.markdown import schema_markdown

    doc = (Path(__file__).resolve().parents[1] / "docs" / "scenarios.md").read_text()
    block = doc.split("<!-- schema:begin -->\n", 1)[1].split("<!-- schema:end -->", 1)[0]
    assert block == schema_markdown()


def test_every_settings_key_of_the_schema_reaches_its_settings():
    """A key documented in the schema changes the setting it names (none is ignored)."""
    from intuitive_control.config import parse_scenario
    from intuitive_control.config.schema import SCHEMA

    from .test_fuzz import _builtin

    values = {
        ("stabilize", "T"): 0.5,
        ("stabilize", "sigma"): 3.0,
        ("stabilize", "settle_ratio"): 0.1,
        ("stabilize", "max_time"): 30.0,
        ("stabilize", "replacement_after"): 10.0,
        ("optimize", "window"): 0.02,
        ("optimize", "oversampling"): 3.0,
        ("optimize", "min_windows"): 50,
        ("optimize", "max_condition"): 1e5,
        ("optimize", "max_windows"): 4000,
        ("optimize", "se_tol"): 1e-6,
        ("optimize", "se_limit"): 0.05,
        ("optimize", "tol"): 1e-7,
        ("optimize", "max_iterations"): 20,
        ("optimize", "hold"): 4,
        ("excitation", "amplitude"): 0.2,
        ("excitation", "relative_amplitude"): 0.5,
        ("supervisor", "envelope"): 3.0,
        ("supervisor", "explore_fraction"): 0.6,
        ("supervisor", "max_bad_samples"): 5,
        ("supervisor", "bad_sample_factor"): 100.0,
        ("supervisor", "validation_tol"): 0.02,
        ("supervisor", "certificate_margin"): 4.0,
        ("supervisor", "certificate_condition"): 1e7,
        ("excitation", "n_sines"): 100,
        ("excitation", "max_frequency"): 20.0,
        ("excitation", "seed"): 7,
        ("loop", "sample_rate"): 500.0,
        ("loop", "input_delay"): 1,
        ("loop", "solves"): "background",
        ("loop", "solve_delay"): 0.05,
        ("simulation", "sample_rate"): 500.0,
        ("simulation", "t_max"): 60.0,
        ("simulation", "settle_time"): 1.0,
        ("simulation", "substeps"): 3,
        ("watch", "enabled"): False,
        ("watch", "excitation"): 0.05,
        ("watch", "false_alarm_rate"): 0.1,
        ("watch", "block"): 2.0,
        ("watch", "max_frequency"): 3.0,
        ("watch", "reference"): 0.5,
        ("watch", "floor"): 0.01,
        ("watch", "calibration"): 1.0,
    }
    assert {
        (t, k)
        for t in (
            "stabilize",
            "optimize",
            "excitation",
            "supervisor",
            "watch",
            "loop",
            "simulation",
        )
        for k in SCHEMA[t]
    } == set(values)
    attr = {"T": "check_interval"}
    for (table, key), v in values.items():
        data = _builtin("scenarios", "harrier-unknown-ab")
        data.setdefault(table, {})[key] = v
        if key == "solve_delay":
            data[table]["solves"] = "deferred"  # the delay belongs to deferred solves
        sc = parse_scenario(data)
        if table == "loop":
            got = getattr(sc.spec.settings, key)
        elif table == "simulation":
            settings = sc.spec.settings
            got = settings.sample_rate if key == "sample_rate" else getattr(sc.simulation, key)
        else:
            got = getattr(getattr(sc.spec.settings, table), attr.get(key, key))
        assert got == v, (table, key)


def _units(rng, A, B):
    """``(A, B)`` in random units of states, inputs (1e-3..1e3) and time (1e-2..1e2)."""
    n, m = B.shape
    dx = np.exp(rng.uniform(np.log(1e-3), np.log(1e3), n))
    du = np.exp(rng.uniform(np.log(1e-3), np.log(1e3), m))
    tau = np.exp(rng.uniform(np.log(1e-2), np.log(1e2)))
    return (dx[:, None] * A / dx[None, :]) / tau, (dx[:, None] * B * du[None, :]) / tau


def test_stabilizability_does_not_depend_on_units():
    # an unstable mode (+0.5) hidden from the inputs by a random change of coordinates, and
    # the same pair with B perturbed by 1e-3 (stabilizable); each in three sets of units
    old_refusals = 0
    for seed in range(10):
        rng = np.random.default_rng(seed)
        n, m = int(rng.integers(3, 9)), int(rng.integers(1, 3))
        A = np.zeros((n, n))
        A[:-1, :] = rng.normal(size=(n - 1, n))
        A[-1, -1] = 0.5
        B = np.vstack([rng.normal(size=(n - 1, m)), np.zeros((1, m))])
        T = rng.normal(size=(n, n))
        hidden = (T @ A @ np.linalg.inv(T), T @ B)
        reached = (hidden[0], hidden[1] + 1e-3 * rng.normal(size=(n, m)))
        for _ in range(3):
            with pytest.raises(ConfigError, match="not stabilizable"):
                LinearPlant(*_units(rng, *hidden))
            A2, B2 = _units(rng, *reached)
            LinearPlant(A2, B2)
            lams = np.linalg.eigvals(A2)
            worst = pbh_singular_values(A2, B2, lams[lams.real > 0]).min()
            old_refusals += worst <= 1e-9 * max(np.linalg.norm(A2), np.linalg.norm(B2), 1.0)
    assert old_refusals > 0  # an absolute tolerance would refuse some of them
