"""Controller specs: what the controller is told, apart from any simulated plant.

A spec without a plant builds a controller (from a file and from a dict); sizes come from the
reference model or the known B; input limits, a reference input and the loop's settings from
a file reach the controller; the scenario without a plant has nothing to simulate.
"""

from dataclasses import replace

import numpy as np
import pytest

from intuitive_control import (
    ConfigError,
    HybridController,
    ReferenceModel,
    WeightPair,
    build_controller,
    load_spec,
)
from intuitive_control.config import (
    ControllerSpec,
    ReferenceInput,
    Scenario,
    load_scenario,
    parse_scenario,
)
from intuitive_control.experiments import run_scenario
from intuitive_control.plants import HARRIER_A, HARRIER_B
from intuitive_control.signals import SignalNames

from .conftest import HARRIER_AM, HARRIER_BM, scenario_dict, to_toml


def _spec_dict(**changes) -> dict:
    """The Harrier's controller spec without a plant."""
    d = scenario_dict("rig", HARRIER_A, HARRIER_B, [0, 0, 0, 2.0], HARRIER_AM, Bm=HARRIER_BM)
    del d["plant"]
    d.update(changes)
    return d


def _steps(controller, k: int, x=None) -> np.ndarray:
    """The first ``k`` inputs of ``controller`` at 1 kHz for a constant state."""
    x = np.zeros(controller.n) if x is None else x
    return np.array([controller.step(i * 1e-3, x) for i in range(k)])


def test_a_plant_free_spec_file_builds_a_controller(tmp_path):
    path = tmp_path / "rig.toml"
    path.write_text(to_toml(_spec_dict()))
    scenario = load_scenario(str(path))
    assert scenario.simulation is None
    spec = load_spec(str(path))
    assert isinstance(spec, ControllerSpec) and spec.names == scenario.spec.names
    assert (spec.n_states, spec.n_inputs, spec.source) == (4, 2, str(path))
    ctl = build_controller(spec)
    assert isinstance(ctl, HybridController) and (ctl.n, ctl.m) == (4, 2)
    assert ctl.known_B is None and ctl.known_A is None
    u = _steps(ctl, 50, np.array([0.0, 0.0, 0.0, 2.0]))
    assert u.shape == (50, 2) and np.all(np.isfinite(u)) and np.abs(u[-1]).max() > 0
    with pytest.raises(ConfigError, match="there is nothing to simulate") as info:
        run_scenario(scenario)
    assert "\n" not in str(info.value)
    with pytest.raises(ConfigError, match="nothing to simulate"):
        scenario.with_run(t_final=1.0)


def test_a_plant_free_spec_from_a_dict_and_its_sizes():
    spec = parse_scenario(_spec_dict()).spec
    assert (spec.n_states, spec.n_inputs) == (4, 2)
    assert spec.names == SignalNames.numbered(4, 2)
    # known-b: m from the known B, Bm defaults to it
    d = _spec_dict(case="known-b", known={"B": HARRIER_B.tolist()})
    del d["reference"]["Bm"]
    spec = parse_scenario(d).spec
    np.testing.assert_array_equal(spec.known_B, HARRIER_B)
    np.testing.assert_array_equal(spec.reference.Bm, HARRIER_B)
    np.testing.assert_array_equal(build_controller(spec).known_B, HARRIER_B)
    # rigid body: 3 x 3, A = 0 known, everything else by default
    spec = parse_scenario({"name": "rb", "case": "rigid-body"}).spec
    assert (spec.n_states, spec.n_inputs) == (3, 3)
    np.testing.assert_array_equal(build_controller(spec).known_A, np.zeros((3, 3)))
    # lipschitz: alpha from [known] goes into the reference model
    spec = parse_scenario(_spec_dict(case="lipschitz", known={"alpha": 0.01})).spec
    assert spec.reference.alpha == 0.01 and build_controller(spec).alpha == 0.01


def test_the_plant_must_have_the_spec_sizes():
    d = scenario_dict("x", HARRIER_A, HARRIER_B, [0, 0, 0, 2.0], HARRIER_AM, Bm=HARRIER_BM)
    d["plant"]["B"] = HARRIER_B[:, :1].tolist()
    with pytest.raises(ConfigError, match=r"simulated plant has 4 states and 1 inputs.*4 and 2"):
        parse_scenario(d)


def test_names_and_units_from_the_file():
    d = _spec_dict(
        states={"names": ["v", "p", "r", "phi"], "units": ["ft/s", "deg/s", "deg/s", "deg"]},
        inputs={"units": ["rad", ""]},
    )
    names = parse_scenario(d).spec.names
    assert names.state_label(0) == "v [ft/s]" and names.state_label(3) == "phi [deg]"
    assert names.inputs == ("u_1", "u_2") and names.input_label(0) == "u_1 [rad]"
    assert names.input_label(1) == "u_2"


def test_input_limits_from_a_file_bound_every_input_of_a_run(tmp_path):
    data = load_scenario("harrier-unknown-ab")  # the built-in, with limits that bind
    limits = np.array([[-1.0, 1.0], [-0.5, 2.0]])
    d = scenario_dict(
        "limited",
        HARRIER_A,
        HARRIER_B,
        [0, 0, 0, 2.0],
        HARRIER_AM,
        Bm=HARRIER_BM,
        inputs={"limits": limits.tolist()},
        t_final=3.0,
    )
    d["reference"]["gamma"] = 10.0
    path = tmp_path / "limited.toml"
    path.write_text(to_toml(d))
    scenario = load_scenario(str(path))
    np.testing.assert_array_equal(scenario.spec.input_limits, limits)
    result = run_scenario(scenario)
    np.testing.assert_array_equal(result.controller.input_limits, limits)
    u = result.simulation.u
    assert np.all(u >= limits[:, 0]) and np.all(u <= limits[:, 1])
    # the limits bind: the same run without them leaves them
    free = run_scenario(data.with_run(t_final=3.0)).simulation.u
    assert np.any(free < limits[:, 0]) or np.any(free > limits[:, 1])
    for j in range(2):
        assert np.isclose(u[:, j, None], limits[j]).any()  # every input hits a bound


def test_a_constant_reference_input_from_a_file_reaches_the_mrac_stage():
    r = np.array([0.5, -0.2])
    spec = parse_scenario(_spec_dict(reference={**_spec_dict()["reference"], "r": r.tolist()})).spec
    np.testing.assert_array_equal(spec.reference_input(0.0), r)
    np.testing.assert_array_equal(spec.reference_input(7.0), r)
    told = _steps(build_controller(spec), 200)
    # the same controller built by hand with r(t) = r gives the same inputs ...
    plain = parse_scenario(_spec_dict()).spec
    kwargs = dict(reference=plain.reference, weights=plain.weights, settings=plain.settings)
    by_hand = _steps(HybridController(**kwargs, reference_input=lambda t: r), 200)
    np.testing.assert_array_equal(told, by_hand)
    # ... and without it the controller at rest stays at rest
    assert np.abs(told[1:]).max() > 0
    assert np.abs(_steps(build_controller(plain), 200)).max() == 0


def test_a_piecewise_constant_reference_input():
    r = ReferenceInput([1.0], [[0.5, -1.0], [2.0, 3.0]])
    assert [float(r(t)[0]) for t in (0.0, 0.49, 0.5, 1.9, 2.0, 10.0)] == [1, 1, -1, -1, 3, 3]
    r(0.0)[0] = 99.0  # a copy: the caller cannot change the input
    assert r(0.0)[0] == 1.0
    d = _spec_dict()
    d["reference"]["r_steps"] = [[1.0, 0.3, 0.4]]
    spec = parse_scenario(d).spec
    np.testing.assert_array_equal(spec.reference_input(0.5), [0.0, 0.0])
    np.testing.assert_array_equal(spec.reference_input(1.5), [0.3, 0.4])


def test_a_spec_built_in_python_is_checked_like_a_file():
    spec = parse_scenario(_spec_dict()).spec
    kw = dict(name="py", reference=spec.reference, weights=spec.weights)
    assert ControllerSpec(case="unknown-ab", **kw).n_inputs == 2
    for extra, needle in (
        ({"case": "known-b"}, r"needs \[known\] B"),
        ({"case": "unknown-ab", "known_B": HARRIER_B}, "known.B belongs"),
        ({"case": "unknown-ab", "input_limits": [[0.1, 1.0], [-1.0, 1.0]]}, "hold u = 0"),
        ({"case": "unknown-ab", "reference_input": ReferenceInput([1.0])}, "2 entries"),
        ({"case": "unknown-ab", "names": SignalNames.numbered(3, 2)}, "names are for 3 states"),
        ({"case": "rigid"}, "case must be one of"),
    ):
        with pytest.raises(ConfigError, match=needle):
            ControllerSpec(**kw, **extra)
    with pytest.raises(TypeError, match="Scenario.spec must be a ControllerSpec"):
        Scenario(load_scenario("harrier-unknown-ab"))
    with pytest.raises(TypeError, match="weights must be WeightPair"):
        ControllerSpec(name="py", case="unknown-ab", reference=spec.reference, weights=[(1, 1)])
    # entries beyond LIMITS.max_entry are refused before the controller decomposes them
    big = ReferenceModel(spec.reference.Am, 1e200 * spec.reference.Bm)
    with pytest.raises(ConfigError, match=r"reference\.Bm has an entry of 2\.954e\+201"):
        ControllerSpec(name="py", case="unknown-ab", reference=big, weights=spec.weights)
    heavy = (WeightPair(1e16 * np.eye(4), np.eye(2)),)
    with pytest.raises(ConfigError, match=r"Q1 has an entry of 1e\+16; entries of at most 1e\+15"):
        ControllerSpec(name="py", case="unknown-ab", reference=spec.reference, weights=heavy)


#: A rig's ``[loop]`` table with every key.
LOOP = {"sample_rate": 500.0, "solves": "deferred", "solve_delay": 0.05, "input_delay": 1}


def test_the_loop_table_sets_the_rate_the_solves_and_the_input_delay(tmp_path):
    path = tmp_path / "rig.toml"
    path.write_text(to_toml(_spec_dict(loop=LOOP)))
    spec = load_spec(str(path))
    s = spec.settings
    assert (s.sample_rate, s.solves, s.solve_delay, s.input_delay) == (500.0, "deferred", 0.05, 1)
    assert build_controller(spec).settings == s
    # without the table: the defaults of a simulation
    plain = parse_scenario(_spec_dict()).spec.settings
    assert (plain.sample_rate, plain.solves, plain.input_delay) == (1000.0, "inline", 0)
    # the Python route sets the same fields to the same settings
    assert replace(plain, **LOOP) == s


def test_the_older_simulation_sample_rate_is_read_as_the_loop_rate():
    d = _spec_dict(simulation={"sample_rate": 250.0})
    assert parse_scenario(d).spec.settings.sample_rate == 250.0
    d["loop"] = {"sample_rate": 250.0, "input_delay": 1}  # the same rate twice is no conflict
    assert parse_scenario(d).spec.settings.sample_rate == 250.0
    d["loop"]["sample_rate"] = 500.0
    with pytest.raises(ConfigError, match="give the rate once, in .loop.") as info:
        parse_scenario(d, source="rig.toml")
    assert str(info.value).startswith("rig.toml: loop.sample_rate = 500 and simulation.")


def test_a_loop_from_a_file_runs_a_simulation_as_the_python_route_does():
    loop = {"input_delay": 1, "solves": "deferred", "solve_delay": 0.02}
    data = _spec_dict(loop=loop)
    data["plant"] = {"A": HARRIER_A.tolist(), "B": HARRIER_B.tolist(), "x0": [0, 0, 0, 2.0]}
    from_file = parse_scenario(data).with_run(t_final=0.3)
    plain = parse_scenario({k: v for k, v in data.items() if k != "loop"}).with_run(t_final=0.3)
    by_hand = plain.with_settings(replace(plain.spec.settings, **loop))
    u_file, u_hand, u_plain = (run_scenario(sc).simulation.u for sc in (from_file, by_hand, plain))
    np.testing.assert_array_equal(u_file, u_hand)
    assert not np.array_equal(u_file, u_plain)  # the delay acts
