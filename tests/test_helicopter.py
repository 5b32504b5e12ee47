"""The 2-DOF helicopter: constants, Eq. 8.2-8.4, rig effects, the [plant] table, scenarios."""

from __future__ import annotations

import copy
import json
import math
import tomllib
from importlib import resources

import numpy as np
import pytest
from scipy.linalg import solve_continuous_are

from intuitive_control.checks import ConfigError
from intuitive_control.config import parse_scenario
from intuitive_control.config.helicopter import parse_plant
from intuitive_control.experiments import build_controller, run_scenario
from intuitive_control.plants.helicopter import (
    FeedforwardPitchRig,
    Helicopter2DOF,
    HelicopterConstants,
    RigMeasurement,
    RigSettings,
    published_constants,
    quanser_constants,
)
from intuitive_control.sim import simulate


def scenario_data(name: str) -> dict:
    res = resources.files("intuitive_control.config") / "scenarios" / f"{name}.toml"
    return tomllib.loads(res.read_text(encoding="utf-8"))


# ----------------------------------------------------------------------------- constants
def test_quanser_constants_reproduce_eq_8_4():
    truth = quanser_constants().pitch_model()
    # seed Eq. 8.4: A = [[0, 1], [0, -9.2751]], B = [[0], [2.3667]]
    assert truth.A[1, 1] == pytest.approx(-9.2751, abs=5e-5)
    assert truth.B[1, 0] == pytest.approx(2.3667, abs=5e-5)
    assert truth.A[0, 1] == 1.0 and truth.A[0, 0] == 0.0 and truth.A[1, 0] == 0.0


def test_rounded_table_does_not_reproduce_eq_8_4():
    c = published_constants()
    assert c.B_p / (c.J_eq_p + c.m * c.l_cm**2) == pytest.approx(9.260, abs=1e-3)
    assert abs(c.pitch_model().A[1, 1] + 9.2751) > 1e-2


def test_lqr_of_the_truth_is_eq_8_6_and_8_7():
    truth = quanser_constants().pitch_model()
    for Q, K_seed in (
        (np.diag([500.0, 100.0]), [70.7107, 28.8699]),
        (np.diag([250.0, 50.0]), [50.0000, 19.6948]),
    ):
        R = np.array([[0.1]])
        P = solve_continuous_are(truth.A, truth.B, Q, R)
        K = np.linalg.solve(R, truth.B.T @ P)
        np.testing.assert_allclose(K.ravel(), K_seed, atol=2e-3)


def test_constants_validate():
    with pytest.raises(ConfigError, match="m must be > 0"):
        HelicopterConstants(**{**quanser_constants().__dict__, "m": 0.0})
    with pytest.raises(ConfigError, match="singular"):
        HelicopterConstants(
            **{
                **quanser_constants().__dict__,
                "K_py": 0.204133,
                "K_yp": 0.071988,
                "K_pp": 0.204133,
                "K_yy": 0.071988,
            }
        )


# ----------------------------------------------------------------------------- Eq. 8.2 / 8.3
def test_rigid_body_gravity_and_coupling():
    c = quanser_constants()
    body = Helicopter2DOF(c)
    # at rest, horizontal, motors off: gravity pulls the nose down with m g l / J_pitch
    xd = body.dynamics(0.0, np.zeros(4), np.zeros(2))
    assert xd[2] == pytest.approx(-c.m * c.g * c.l_cm / c.J_pitch, rel=1e-12)
    assert xd[3] == 0.0
    # the pitch motor also turns the body about the yaw axis (K_yp)
    xd = body.dynamics(0.0, np.zeros(4), np.array([1.0, 0.0]))
    assert xd[3] == pytest.approx(c.K_yp / (c.J_eq_y + c.ml2), rel=1e-12)


def test_feedforward_linearizes_the_pitch_axis():
    c = quanser_constants()
    rig = FeedforwardPitchRig(c, RigSettings.ideal())
    truth = c.pitch_model()
    rng = np.random.default_rng(np.random.SeedSequence(11))
    for _ in range(20):
        x = np.array(
            [rng.uniform(-0.6, 0.6), rng.uniform(-3, 3), rng.normal(0, 2), rng.normal(0, 3)]
        )
        v1 = rng.normal(0, 5)
        xd = rig.dynamics(0.0, x, np.array([v1]))
        expected = truth.A @ x[[0, 2]] + truth.B[:, 0] * v1
        np.testing.assert_allclose(xd[[0, 2]], expected, rtol=1e-10, atol=1e-10)
    # without the feedforward the same voltage gives a different (nonlinear) pitch motion
    body = Helicopter2DOF(c)
    xd_open = body.dynamics(0.0, x, np.array([v1, 0.0]))
    assert abs(xd_open[2] - expected[1]) > 1e-3


def test_voltage_limits_saturate_the_total_voltage():
    c = quanser_constants()
    s = RigSettings(feedforward="true", quantization=False, rate_filter=False, hard_stops=False)
    rig = FeedforwardPitchRig(c, s)
    x = np.array([0.1, 0.0, 0.0, 0.0])
    Vp, _ = rig.voltages(0.0, x, 0.0)
    big = rig.dynamics(0.0, x, np.array([1000.0]))
    at_limit = rig.dynamics(0.0, x, np.array([s.max_voltage_pitch - Vp]))
    np.testing.assert_allclose(big, at_limit, rtol=1e-12)
    unlimited = FeedforwardPitchRig(c, RigSettings.ideal()).dynamics(0.0, x, np.array([1000.0]))
    assert unlimited[2] > 10 * big[2]


@pytest.mark.parametrize("stops", [True, False])
def test_hard_stop_holds_the_resting_rig(stops):
    c = quanser_constants()
    limit = math.radians(40.0)
    body = Helicopter2DOF(c, pitch_limit=limit if stops else None)

    class Off:  # motors off: gravity pushes the nose onto the lower stop
        settings = None

        def step(self, t, y):
            return np.zeros(2)

    x0 = np.array([-limit, 0.0, 0.0, 0.0])
    sim = simulate(body, Off(), x0, t_final=1.0, sample_rate=1000.0, substeps=2)
    if stops:
        assert sim.x[:, 0].min() > -limit - math.radians(0.05)
        assert abs(sim.x[-1, 2]) < 1e-6
    else:
        assert sim.x[-1, 0] < -limit - math.radians(5.0)


# ----------------------------------------------------------------------------- measurement
def _drive(measure, thetas, dt=1e-3, psi_dot=0.0):
    out = []
    for k, th in enumerate(thetas):
        out.append(measure(k * dt, np.array([th, 0.0, 0.0, psi_dot])))
    return np.array(out)


def test_encoder_quantization():
    rig = FeedforwardPitchRig(settings=RigSettings(rate_filter=False))
    m = RigMeasurement(rig)
    q = 2 * math.pi / 4096
    thetas = np.linspace(-0.5, 0.5, 777)
    y = _drive(m, thetas)
    counts = y[:, 0] / q
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-9)
    assert np.abs(y[:, 0] - thetas).max() <= q / 2 + 1e-15
    assert np.abs(y[:, 0] - thetas).max() > q / 4  # it really quantizes
    exact = _drive(
        RigMeasurement(
            FeedforwardPitchRig(settings=RigSettings(quantization=False, rate_filter=False))
        ),
        thetas,
    )
    np.testing.assert_array_equal(exact[:, 0], thetas)


def test_rate_filter_matches_eq_8_1():
    s = RigSettings(quantization=False)
    m = RigMeasurement(FeedforwardPitchRig(settings=s))
    f, amp, dt = 2.0, 0.1, 1e-3
    t = np.arange(0, 4.0, dt)
    y = _drive(m, amp * np.sin(2 * np.pi * f * t), dt)
    late = t > 2.0
    w, wf, z = 2 * np.pi * f, 2 * np.pi * s.filter_frequency, s.filter_damping
    H = wf**2 / (wf**2 - w**2 + 2j * z * wf * w)  # Eq. 8.1 at s = j w
    rate = np.imag(H * amp * 1j * w * np.exp(1j * w * t))
    # forward Euler at 1 kHz is close to the continuous filter at 2 Hz
    assert np.abs(y[late, 1] - rate[late]).max() < 0.02 * amp * w
    # and it lags the true rate visibly
    true_rate = amp * w * np.cos(w * t)
    assert np.abs(y[late, 1] - true_rate[late]).max() > 0.1 * amp * w


def test_rate_filter_euler_stability_is_checked():
    m = RigMeasurement(FeedforwardPitchRig(settings=RigSettings(filter_frequency=400.0)))
    m(0.0, np.zeros(4))
    with pytest.raises(ConfigError, match="forward Euler is unstable"):
        m(1e-3, np.zeros(4))


def test_measurement_is_fresh_and_seeded():
    rig = FeedforwardPitchRig(settings=RigSettings(voltage_noise=0.2, noise_seed=5))
    thetas = 0.3 * np.sin(np.linspace(0, 6, 300))

    def offsets(measure):
        out = []
        for k, th in enumerate(thetas):
            measure(k * 1e-3, np.array([th, 0.0, 0.0, 0.5]))
            out.append(rig._offset(k * 1e-3))
        return np.array(out)

    a, b = offsets(RigMeasurement(rig)), offsets(RigMeasurement(rig))
    np.testing.assert_array_equal(a, b)
    other = FeedforwardPitchRig(settings=RigSettings(voltage_noise=0.2, noise_seed=6))
    c = []
    m = RigMeasurement(other)
    for k, th in enumerate(thetas):
        m(k * 1e-3, np.array([th, 0.0, 0.0, 0.5]))
        c.append(other._offset(k * 1e-3))
    assert np.abs(a - np.array(c)).max() > 0.05
    # the held pitch voltage is the feedforward of the measured state plus the noise
    noise = a[:, 0] - np.array([rig.constants.feedforward(th, 0, 0)[0] for th in thetas])
    assert 0.1 < noise.std() < 0.3


def test_measured_feedforward_needs_the_measurement():
    rig = FeedforwardPitchRig()
    with pytest.raises(RuntimeError, match="measure"):
        rig.dynamics(0.0, np.zeros(4), np.zeros(1))
    m = RigMeasurement(rig)
    m(5.0, np.zeros(4))
    with pytest.raises(RuntimeError, match="fresh"):
        rig.dynamics(0.0, np.zeros(4), np.zeros(1))
    RigMeasurement(rig)  # a new run forgets the old sample
    with pytest.raises(RuntimeError, match="measure"):
        rig.dynamics(5.0, np.zeros(4), np.zeros(1))


def test_plant_pickles_without_its_held_state():
    import pickle

    rig = FeedforwardPitchRig(settings=RigSettings(voltage_noise=0.1))
    RigMeasurement(rig)(0.0, np.zeros(4))
    copy_ = pickle.loads(pickle.dumps(rig))
    assert copy_.settings == rig.settings and copy_.constants == rig.constants
    with pytest.raises(RuntimeError):
        copy_.dynamics(0.0, np.zeros(4), np.zeros(1))


# ----------------------------------------------------------------------------- [plant] table
def test_parse_plant_defaults_and_overrides():
    spec = parse_plant({"model": "helicopter"}, "unknown-ab")
    assert spec.plant.n_states == 4 and spec.plant.n_inputs == 1 and not spec.plant.is_linear
    assert spec.plant.settings == RigSettings()
    np.testing.assert_allclose(spec.x0, [math.radians(-40.0), 0, 0, 0])
    np.testing.assert_allclose(spec.truth.A, quanser_constants().pitch_model().A)
    assert spec.measure() is not spec.measure()
    spec = parse_plant(
        {
            "model": "helicopter",
            "ideal": True,
            "pitch0_deg": -20.0,
            "encoder": {"enabled": True, "counts_pitch": 1000},
            "constants": {"B_p": 1.0},
        },
        "unknown-ab",
    )
    s = spec.plant.settings
    assert s.quantization and s.counts_pitch == 1000 and not s.rate_filter
    assert s.feedforward == "true" and not s.hard_stops
    assert spec.truth.A[1, 1] == pytest.approx(-1.0 / quanser_constants().J_pitch)


@pytest.mark.parametrize(
    "table, message",
    [
        ({"modle": "x"}, "unknown key"),
        ({"encoder": {"count": 5}}, r"unknown key\(s\) in \[plant.encoder\]"),
        ({"encoder": {"counts_pitch": 0}}, "counts_pitch must be >= 1"),
        ({"encoder": {"counts_pitch": 10.5}}, "whole number"),
        ({"encoder": {"enabled": "yes"}}, "true or false"),
        ({"rate_filter": {"frequency_hz": -1.0}}, "frequency must be > 0"),
        ({"rate_filter": {"angle": "gyro"}}, "angle_source must be one of"),
        ({"feedforward": "guess"}, "feedforward must be one of"),
        ({"voltage_limits": {"pitch": 0}}, "voltage limits must be > 0"),
        ({"hard_stops": {"pitch_deg": 95}}, "pitch limit"),
        ({"pitch0_deg": -45.0}, "beyond the hard stops"),
        ({"noise": {"voltage_std": -0.1}}, "voltage_noise"),
        ({"noise": {"seed": "one"}}, "must be a number"),
        ({"constants": {"mass": 1.0}}, r"unknown key\(s\) in \[plant.constants\]"),
        ({"constants": {"l_cm": -0.1}}, "l_cm must be > 0"),
    ],
)
def test_parse_plant_rejects_bad_tables(table, message):
    with pytest.raises(ConfigError, match=message):
        parse_plant({"model": "helicopter", **table}, "unknown-ab")


def test_scenario_rejects_bad_plant_with_source():
    data = scenario_data("helicopter-pitch")
    data["plant"]["rate_filter"]["damping"] = 0.0
    with pytest.raises(ConfigError, match=r"helicopter-pitch.*damping must be > 0"):
        parse_scenario(data, source="helicopter-pitch")


# ----------------------------------------------------------------------------- scenarios
def test_builtin_scenarios_differ_only_in_the_rig_effects():
    pitch, ideal = scenario_data("helicopter-pitch"), scenario_data("helicopter-ideal")
    for key in ("reference", "weights", "stabilize", "optimize", "excitation", "simulation"):
        assert pitch[key] == ideal[key], key
    a = parse_scenario(pitch, source="p").plant.settings
    b = parse_scenario(ideal, source="i").plant.settings
    assert (a.quantization, a.rate_filter, a.voltage_limits, a.hard_stops) == (True,) * 4
    assert a.feedforward == "measured" and a.voltage_noise > 0
    assert b == RigSettings.ideal()


@pytest.mark.slow
def test_ideal_scenario_learns_k_lqr_and_identifies_eq_8_4():
    sc = parse_scenario(scenario_data("helicopter-ideal"), source="helicopter-ideal")
    result = run_scenario(sc)
    ctl = result.controller
    assert ctl.stage.value == "identified"
    truth = sc.truth
    P1 = solve_continuous_are(truth.A, truth.B, np.diag([500.0, 100.0]), np.array([[0.1]]))
    K1 = 10.0 * truth.B.T @ P1
    np.testing.assert_allclose(ctl.phases[0].result.K, K1, rtol=1e-2)
    np.testing.assert_allclose(ctl.phases[0].result.K.ravel(), [70.7107, 28.8699], rtol=1e-2)
    ident = ctl.identification
    assert np.linalg.norm(ident.A - truth.A) <= 1e-2 * np.linalg.norm(truth.A)
    assert np.linalg.norm(ident.B - truth.B) <= 1e-2 * np.linalg.norm(truth.B)
    # the feedforward lifted the rig off its stop and the MRAC ran for the first 10 s
    assert ctl.t_stabilized == pytest.approx(10.0)
    assert abs(result.simulation.x[-1, 0]) < math.radians(2.0)


def test_rig_scenario_measures_differently_from_the_truth():
    data = scenario_data("helicopter-pitch")
    data["t_final"] = 3.0
    sc = parse_scenario(data, source="helicopter-pitch")
    measure = sc.measure()
    seen = []

    def observed(t, x):
        y = measure(t, x)
        seen.append(y)
        return y

    sim = simulate(
        sc.plant,
        build_controller(sc),
        sc.x0,
        t_final=3.0,
        substeps=sc.substeps,
        measure=observed,
    )
    seen = np.array(seen)
    q = 2 * math.pi / 4096
    assert np.abs(seen[:, 0] - sim.x[:, 0]).max() <= q / 2 + 1e-12
    rate_error = np.abs(seen[:, 1] - sim.x[:, 2])
    assert rate_error.max() > 1e-3
    assert sim.x[:, 0].min() >= math.radians(-40.1)  # the stop holds
    assert sim.x[-1, 0] > math.radians(-39.0)  # and the MRAC lifts the nose


def test_cli_run_writes_json_in_the_existing_schema(tmp_path, capsys):
    from intuitive_control import cli

    out = tmp_path / "r.json"
    rc = cli.main(
        [
            "run",
            "helicopter-ideal",
            "--t-final",
            "2.5",
            "-q",
            "--json",
            str(out),
            "--plot",
            str(tmp_path / "plots"),
        ]
    )
    assert rc == 0
    d = json.loads(out.read_text())
    assert d["scenario"]["name"] == "helicopter-ideal"
    assert d["stages"][0]["stage"] == "stabilize"
    assert (tmp_path / "plots" / "states.png").stat().st_size > 0


def test_scenario_copy_is_independent():
    data = scenario_data("helicopter-pitch")
    clone = copy.deepcopy(data)
    a = parse_scenario(data, source="a")
    clone["plant"]["noise"]["seed"] = 3
    b = parse_scenario(clone, source="b")
    assert a.plant is not b.plant and a.plant.settings.noise_seed != b.plant.settings.noise_seed
