"""The 2-DOF helicopter: constants, Eq. 8.2-8.4, rig effects, the [plant] table, scenarios.

Numbers quoted in ``docs/helicopter.md`` are asserted here, within about ten times the quoted
error or to the quoted digits.
"""

from __future__ import annotations

import copy
import json
import math
import re
import tomllib
from importlib import resources

import numpy as np
import pytest
from scipy.linalg import solve_continuous_are

from intuitive_control.checks import ConfigError
from intuitive_control.config import parse_scenario
from intuitive_control.config.helicopter import parse_plant
from intuitive_control.config.plants import plant_parser
from intuitive_control.experiments import build_controller, run_scenario
from intuitive_control.plants.helicopter import (
    Encoders,
    FeedforwardPitchRig,
    Helicopter2DOF,
    HelicopterConstants,
    RateFilter,
    RealTimeLoop,
    RigSensors,
    RigSettings,
    VoltageNoise,
    feedforward_voltages,
    published_constants,
    quanser_constants,
)
from intuitive_control.sim import simulate

from .conftest import to_toml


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


def test_quanser_constants_are_the_documented_table():
    c = quanser_constants()
    table = {
        "K_pp": 0.2041335,
        "K_yy": 0.0719880,
        "K_yp": 0.0219277,
        "K_py": 0.0068125,
        "m": 1.3872,
        "l_cm": 0.1856701,
        "J_eq_p": 0.0384310,
        "J_eq_y": 0.0431517,
        "B_p": 0.8,
        "B_y": 0.318,
        "g": 9.81,
    }
    for name, documented in table.items():
        assert getattr(c, name) == pytest.approx(documented, abs=1e-7), name
    assert c.ml2 == pytest.approx(0.0478215, abs=1e-7)
    assert c.J_pitch == pytest.approx(0.0862525, abs=1e-7)
    assert c.B_p / c.J_pitch == pytest.approx(9.27510, abs=5e-6)
    assert c.K_pp / c.J_pitch == pytest.approx(2.36670, abs=5e-6)


def test_rounded_table_does_not_reproduce_eq_8_4():
    c = published_constants()
    assert c.J_pitch == pytest.approx(0.0863916, abs=1e-7)
    assert c.B_p / c.J_pitch == pytest.approx(9.2602, abs=5e-5)
    assert c.K_pp / c.J_pitch == pytest.approx(2.3613, abs=5e-5)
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
def test_feedforward_solves_eq_8_3():
    c = quanser_constants()
    torques = np.array([[c.K_pp, c.K_py], [c.K_yp, c.K_yy]])
    for theta, theta_dot, psi_dot in ((0.0, 0.0, 0.0), (0.4, -1.5, 2.0), (-0.6, 2.5, -3.0)):
        sc = math.sin(theta) * math.cos(theta)
        tau = [
            c.ml2 * psi_dot**2 * sc + c.m * c.g * c.l_cm * math.cos(theta),
            -c.ml2 * theta_dot * psi_dot * sc,
        ]
        u_ff = feedforward_voltages(c, theta, theta_dot, psi_dot)
        np.testing.assert_allclose(torques @ u_ff, tau, rtol=1e-12, atol=1e-14)
    # at rest at theta = 0: 12.5 V on the pitch motor (m g l / K_pp = 12.4 V without the cross
    # torques) and -3.81 V on the yaw motor, cancelling the pitch motor's torque about yaw
    assert c.m * c.g * c.l_cm / c.K_pp == pytest.approx(12.4, abs=0.05)
    np.testing.assert_allclose(feedforward_voltages(c, 0.0, 0.0, 0.0), [12.50, -3.81], atol=5e-3)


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
        # about the yaw axis only the pitch motor's v1 and the damping remain
        yaw = (c.K_yp * v1 - c.B_y * x[3]) / (c.J_eq_y + c.ml2 * math.cos(x[0]) ** 2)
        assert xd[3] == pytest.approx(yaw, rel=1e-10, abs=1e-10)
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
        # a 50 Hz contact on the pitch inertia: 0.02 deg under the full gravity torque m g l,
        # and at rest on the stop the static share m g l cos(40 deg) of it
        gravity = c.m * c.g * c.l_cm
        stiffness = c.J_pitch * (2 * math.pi * 50.0) ** 2
        assert math.degrees(gravity / stiffness) == pytest.approx(0.02, abs=5e-3)
        rest = -limit - gravity * math.cos(limit) / stiffness
        assert sim.x[-1, 0] == pytest.approx(rest, abs=1e-2 * (-limit - rest))
        assert sim.x[:, 0].min() > -limit - math.radians(0.05)
        assert abs(sim.x[-1, 2]) < 1e-6
    else:
        assert sim.x[-1, 0] < -limit - math.radians(5.0)


def test_advance_is_the_simulators_runge_kutta_step_on_floats():
    """A sample interval integrated on floats is the simulator's generic RK4 of ``dynamics``,
    bit for bit: with voltages held or the exact feedforward, on the stops and off them, in
    and beyond the voltage limits."""
    from intuitive_control.sim.simulate import _rk4_step

    rng = np.random.default_rng(np.random.SeedSequence(23))
    limit = math.radians(40.0)
    for feedforward in ("measured", "true"):
        rig = FeedforwardPitchRig(settings=RigSettings(feedforward=feedforward))
        body = Helicopter2DOF(voltage_limits=(24.0, 15.0), pitch_limit=limit)
        for trial in range(40):
            x = np.array([rng.uniform(-1.1, 1.1) * limit, rng.uniform(-3, 3), *rng.normal(0, 2, 2)])
            t, h, substeps = 0.01 * trial, 1e-3, 1 + trial % 3
            rig.hold(t, tuple(rng.normal(0, 10, 2)))
            for plant, u in ((rig, rng.normal(0, 20, 1)), (body, rng.normal(0, 20, 2))):
                ref, hs = x, h / substeps
                for j in range(substeps):
                    ref = _rk4_step(plant.dynamics, t + j * hs, ref, u, hs)
                assert np.array_equal(plant.advance(t, x, u, h, substeps), ref)


def test_plants_pickle_and_copy_with_their_integration():
    """The rigid body and the rig keep a function of their constants for the integration; a
    pickled or copied plant rebuilds it and integrates the same floats."""
    import copy
    import pickle

    x, u = np.array([0.1, 0.2, 0.3, 0.4]), np.array([30.0, -3.0])
    body = Helicopter2DOF(voltage_limits=(24.0, 15.0), pitch_limit=0.7)
    rig = FeedforwardPitchRig(settings=RigSettings(feedforward="true"))
    for plant, v in ((body, u), (rig, u[:1])):
        for other in (pickle.loads(pickle.dumps(plant)), copy.deepcopy(plant)):
            step = other.advance(0.0, x, v, 1e-3, 2)
            assert np.array_equal(step, plant.advance(0.0, x, v, 1e-3, 2))


# ----------------------------------------------------------------------------- sensors, loop
def _drive(measure, thetas, dt=1e-3, psi_dot=0.0):
    out = []
    for k, th in enumerate(thetas):
        out.append(measure(k * dt, np.array([th, 0.0, 0.0, psi_dot])))
    return np.array(out)


def test_encoder_quantization():
    encoders = Encoders(4096, 8192)
    np.testing.assert_allclose(np.degrees(encoders.resolution), [0.088, 0.044], atol=5e-4)
    rig = FeedforwardPitchRig(settings=RigSettings(rate_filter=False))
    m = RealTimeLoop(rig)
    q = 2 * math.pi / 4096
    thetas = np.linspace(-0.5, 0.5, 777)
    y = _drive(m, thetas)
    counts = y[:, 0] / q
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-9)
    assert np.abs(y[:, 0] - thetas).max() <= q / 2 + 1e-15
    assert np.abs(y[:, 0] - thetas).max() > q / 4  # it really quantizes
    exact = _drive(
        RealTimeLoop(
            FeedforwardPitchRig(settings=RigSettings(quantization=False, rate_filter=False))
        ),
        thetas,
    )
    np.testing.assert_array_equal(exact[:, 0], thetas)


def test_rate_filter_matches_eq_8_1():
    s = RigSettings(quantization=False)
    m = RealTimeLoop(FeedforwardPitchRig(settings=s))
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


def test_angle_source_picks_the_encoder_or_the_filter():
    step = [np.zeros(4)] + [np.array([0.2, 0.0, 0.0, 0.0])] * 50
    read = {}
    for source in ("encoder", "filter"):
        sensors = RigSensors(RigSettings(quantization=False, angle_source=source))
        read[source] = np.array([sensors.read(k * 1e-3, x).angle for k, x in enumerate(step)])
    np.testing.assert_array_equal(read["encoder"][1:], 0.2)
    # the filter's angle follows the step with the lag of Eq. 8.1 (no direct feedthrough)
    assert read["filter"][1] == 0.0 and 0.05 < read["filter"][10] < 0.09
    assert read["filter"][-1] == pytest.approx(0.2, abs=0.005)


def test_rate_filter_euler_stability_is_checked():
    s = RigSettings()
    # the default filter: |1 + h lambda| = 0.90 at 1 kHz, unstable below 74 Hz
    wf, z = 2 * math.pi * s.filter_frequency, s.filter_damping
    poles = np.roots([1.0, 2 * z * wf, wf * wf])
    assert np.abs(1 + 1e-3 * poles).max() == pytest.approx(0.90, abs=5e-3)
    rate_filter = RateFilter(s.filter_frequency, s.filter_damping)
    rate_filter.check_sample_rate(1000.0)
    rate_filter.check_sample_rate(75.0)
    with pytest.raises(ConfigError, match="forward Euler is unstable at 73 Hz"):
        rate_filter.check_sample_rate(73.0)
    # the loop checks the interval of its samples
    m = RealTimeLoop(FeedforwardPitchRig(settings=RigSettings(filter_frequency=400.0)))
    m(0.0, np.zeros(4))
    with pytest.raises(ConfigError, match="forward Euler is unstable"):
        m(1e-3, np.zeros(4))


def test_voltage_noise_is_seeded_white_noise():
    noise = VoltageNoise(0.2, 5)
    block = np.array([noise.draw() for _ in range(5000)])
    # drawn in blocks of 4096 samples of both motors from the seed's generator: the order of
    # the draws is part of every noisy run's numbers
    rng = np.random.default_rng(np.random.SeedSequence(5))
    expected = np.vstack([rng.normal(0.0, 0.2, (4096, 2)) for _ in range(2)])
    np.testing.assert_array_equal(block, expected[:5000])
    assert block.std(axis=0) == pytest.approx([0.2, 0.2], rel=0.05)
    assert abs(np.corrcoef(block[:-1, 0], block[1:, 0])[0, 1]) < 0.05
    other = np.array([VoltageNoise(0.2, 6).draw() for _ in range(300)])
    assert np.abs(block[:300] - other).max() > 0.05
    assert VoltageNoise(0.0, 5).draw() == (0.0, 0.0)


def test_loop_holds_the_feedforward_of_what_it_measured_plus_noise():
    s = RigSettings(voltage_noise=0.2, noise_seed=5)
    rig = FeedforwardPitchRig(settings=s)
    thetas = 0.3 * np.sin(np.linspace(0, 6, 300))

    def held(measure):
        sensors, noise, out, seen = RigSensors(s), VoltageNoise(0.2, 5), [], []
        for k, th in enumerate(thetas):
            t, x = k * 1e-3, np.array([th, 0.1, 0.0, 0.5])
            y = measure(t, x)
            out.append(rig.voltages(t, x, 0.0))
            r = sensors.read(t, x)
            ff, n = (
                feedforward_voltages(rig.constants, r.theta, r.theta_dot, r.psi_dot),
                noise.draw(),
            )
            seen.append((ff[0] + n[0], ff[1] + n[1]))
            np.testing.assert_array_equal(y, [r.angle, r.theta_dot])
        return np.array(out), np.array(seen)

    a, expected = held(RealTimeLoop(rig))
    np.testing.assert_array_equal(a, expected)
    b, _ = held(RealTimeLoop(rig))  # a fresh loop repeats the run
    np.testing.assert_array_equal(a, b)


def test_measured_feedforward_needs_the_loop():
    rig = FeedforwardPitchRig()
    with pytest.raises(RuntimeError, match="measure"):
        rig.dynamics(0.0, np.zeros(4), np.zeros(1))
    m = RealTimeLoop(rig)
    m(5.0, np.zeros(4))
    with pytest.raises(RuntimeError, match="fresh"):
        rig.dynamics(0.0, np.zeros(4), np.zeros(1))
    RealTimeLoop(rig)  # a new run forgets the old sample
    with pytest.raises(RuntimeError, match="measure"):
        rig.dynamics(5.0, np.zeros(4), np.zeros(1))


def test_plant_pickles_without_its_held_state():
    import pickle

    rig = FeedforwardPitchRig(settings=RigSettings(voltage_noise=0.1))
    RealTimeLoop(rig)(0.0, np.zeros(4))
    copy_ = pickle.loads(pickle.dumps(rig))
    assert copy_.settings == rig.settings and copy_.constants == rig.constants
    with pytest.raises(RuntimeError):
        copy_.dynamics(0.0, np.zeros(4), np.zeros(1))


# ----------------------------------------------------------------------------- [plant] table
def test_helicopter_is_a_registered_plant_model():
    assert plant_parser("helicopter") is parse_plant
    sim = parse_scenario(scenario_data("helicopter-ideal"), source="i").simulation
    assert isinstance(sim.plant, FeedforwardPitchRig)
    assert isinstance(sim.measure(), RealTimeLoop)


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
    tables = ("reference", "weights", "stabilize", "optimize", "excitation", "loop", "simulation")
    for key in tables:
        assert pitch[key] == ideal[key], key
    a = parse_scenario(pitch, source="p").simulation.plant.settings
    b = parse_scenario(ideal, source="i").simulation.plant.settings
    assert (a.quantization, a.rate_filter, a.voltage_limits, a.hard_stops) == (True,) * 4
    assert a.feedforward == "measured" and a.voltage_noise > 0
    assert b == RigSettings.ideal()


@pytest.mark.slow
def test_ideal_scenario_learns_k_lqr_and_identifies_eq_8_4(helicopter_ideal):
    """The numbers ``docs/helicopter.md`` quotes for ``icf run helicopter-ideal``."""
    result, d = helicopter_ideal
    ctl = result.controller
    assert ctl.stage.value == "identified"
    truth = result.scenario.simulation.truth
    # the feedforward lifted the rig off its stop and the MRAC ran for the first 10 s
    assert ctl.t_stabilized == pytest.approx(10.0)
    np.testing.assert_allclose(d["stabilize"]["K"], [[1.328, -0.197]], atol=1e-3)
    eig = np.sort(np.linalg.eigvals(truth.A - truth.B @ np.array(d["stabilize"]["K"])).real)
    assert eig == pytest.approx([-8.44, -0.372], abs=5e-3)
    sim = result.simulation
    k10 = np.searchsorted(sim.t, 10.0)
    assert math.degrees(sim.x[k10, 0]) == pytest.approx(-1.3, abs=0.05)
    e2 = float(re.search(r"integral \|e\|\^2 = ([0-9.]+)", d["stages"][1]["reason"]).group(1))
    assert 0.8 < e2 < 1.3
    # phases 1 (10-30 s) and 2 (30-50 s) of 2000 windows learn K_lqr1 and K_lqr2
    for phase, (Q, K_seed, K_error, P_error) in zip(
        d["optimize"],
        (
            (np.diag([500.0, 100.0]), [70.7107, 28.8699], 1e-5, 1e-5),
            (np.diag([250.0, 50.0]), [50.0000, 19.6948], 5e-5, 6e-5),
        ),
        strict=True,
    ):
        assert phase["n_windows"] == 2000 and phase["t_end"] - phase["t_start"] == 20.0
        P_star = solve_continuous_are(truth.A, truth.B, Q, np.array([[0.1]]))
        K_star = 10.0 * (truth.B.T @ P_star).ravel()
        np.testing.assert_allclose(K_star, K_seed, atol=1e-4)
        np.testing.assert_allclose(np.ravel(phase["K"]), K_star, rtol=K_error)
        P = np.array(phase["P"])
        assert np.linalg.norm(P - P_star) <= P_error * np.linalg.norm(P_star)
    # A within 1 % (0.22 %), B within 0.02 % (0.002 %) of Eq. 8.4
    ident = ctl.identification
    assert np.linalg.norm(ident.A - truth.A) <= 1e-2 * np.linalg.norm(truth.A)
    assert np.linalg.norm(ident.B - truth.B) <= 2e-4 * np.linalg.norm(truth.B)
    assert abs(result.simulation.x[-1, 0]) < math.radians(2.0)


@pytest.mark.slow
def test_rig_scenario_reaches_identification():
    """``icf run helicopter-pitch``: with the rate learned as the angle's lag-free derivative
    (``[states] derivative_of``) the rig learns K_lqr1 to 1.1e-4 entry by entry (phase 2:
    1.5e-4), P to 1.0e-4, and identifies Eq. 8.4 to 0.044 % (A) and 0.10 % (B) (the rate
    filter's lag put P12 80-96 % off before)."""
    sc = parse_scenario(scenario_data("helicopter-pitch"), source="helicopter-pitch")
    result = run_scenario(sc)
    ctl = result.controller
    assert ctl.outcome == "identified"
    truth = sc.simulation.truth
    for phase in ctl.phases:
        w = phase.weights
        P_star = solve_continuous_are(truth.A, truth.B, w.Q, w.R)
        K_star = np.linalg.solve(w.R, truth.B.T @ P_star)
        np.testing.assert_allclose(phase.result.K, K_star, rtol=5e-4)
        assert np.linalg.norm(phase.result.P - P_star) <= 5e-4 * np.linalg.norm(P_star)
    ident = ctl.identification
    assert np.linalg.norm(ident.A - truth.A) <= 2.5e-3 * np.linalg.norm(truth.A)
    assert np.linalg.norm(ident.B - truth.B) <= 3e-3 * np.linalg.norm(truth.B)


def test_rig_scenario_measures_differently_from_the_truth():
    data = scenario_data("helicopter-pitch")
    data["t_final"] = 3.0
    data["optimize"].update(min_windows=100, max_windows=100)  # 1 s of windows fits in 3 s
    sc = parse_scenario(data, source="helicopter-pitch")
    run = sc.simulation
    measure = run.measure()
    seen = []

    def observed(t, x):
        y = measure(t, x)
        seen.append(y)
        return y

    sim = simulate(
        run.plant,
        build_controller(sc.spec),
        run.x0,
        t_final=3.0,
        substeps=run.substeps,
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

    data = scenario_data("helicopter-ideal")
    data["optimize"].update(min_windows=100, max_windows=100)  # 1 s of windows fits in 2.5 s
    path = tmp_path / "ideal.toml"
    path.write_text(to_toml(data))
    out = tmp_path / "r.json"
    rc = cli.main(
        [
            "run",
            str(path),
            "--t-final",
            "2.5",
            "-q",
            "--json",
            str(out),
            "--plot",
            str(tmp_path / "plots"),
        ]
    )
    assert rc == 4  # 2.5 s end the run before a final stage: outcome incomplete
    d = json.loads(out.read_text())
    assert d["outcome"] == "incomplete"
    assert d["scenario"]["name"] == "helicopter-ideal"
    assert d["stages"][0]["stage"] == "stabilize"
    assert (tmp_path / "plots" / "states.png").stat().st_size > 0


def test_scenario_copy_is_independent():
    data = scenario_data("helicopter-pitch")
    clone = copy.deepcopy(data)
    a = parse_scenario(data, source="a").simulation.plant
    clone["plant"]["noise"]["seed"] = 3
    b = parse_scenario(clone, source="b").simulation.plant
    assert a is not b and a.settings.noise_seed != b.settings.noise_seed
