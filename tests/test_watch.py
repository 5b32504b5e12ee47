"""Plant changes in the simulation (truth only) and the watch that notices them."""

from __future__ import annotations

import dataclasses
from dataclasses import replace

import numpy as np
import pytest

from intuitive_control.checks import ConfigError
from intuitive_control.config import load_scenario, parse_scenario, read_toml
from intuitive_control.config.spec import ControllerSpec
from intuitive_control.experiments import run_scenario
from intuitive_control.experiments.record import result_to_dict
from intuitive_control.method.reference import zoh_discretize
from intuitive_control.method.watch import WatchSettings, cusum_threshold
from intuitive_control.sim import PlantChange, plant_in_force, simulate


def _harrier(t_final: float, changes=(), **table) -> dict:
    data = read_toml("harrier-unknown-ab", "scenarios", "scenario")[0]
    data["t_final"] = t_final
    if changes:
        data["change"] = list(changes)
    data.update(table)
    return data


@pytest.fixture(scope="module")
def aileron_loss():
    """The Harrier whose aileron keeps 30 % of its effect from 8 s on (identified at 2.9 s)."""
    sc = parse_scenario(_harrier(20.0, [{"t": 8.0, "input": "aileron", "effectiveness": 0.3}]))
    return run_scenario(sc)


def test_a_change_scales_one_input_or_replaces_a_matrix():
    A, B = np.array([[0.0, 1.0], [-2.0, -1.0]]), np.array([[1.0, 0.0], [0.5, 2.0]])
    changes = [
        PlantChange(2.0, input=1, effectiveness=0.3),
        PlantChange(1.0, A=-np.eye(2)),
    ]
    A1, B1 = plant_in_force(A, B, changes, 1.5)
    assert np.array_equal(A1, -np.eye(2)) and np.array_equal(B1, B)
    A2, B2 = plant_in_force(A, B, changes, 2.0)
    assert np.array_equal(B2[:, 0], B[:, 0]) and np.allclose(B2[:, 1], [0.0, 0.6])
    with pytest.raises(ConfigError, match="exactly one"):
        PlantChange(1.0, A=A, B=B)
    with pytest.raises(ConfigError, match="both"):
        PlantChange(1.0, input=0)
    with pytest.raises(ConfigError, match="beyond"):
        plant_in_force(A, B, [PlantChange(0.0, input=2, effectiveness=0.5)], 1.0)


class _Zero:
    """A controller that applies nothing (the open-loop plant)."""

    class settings:  # noqa: N801 - what simulate reads
        sample_rate = 100.0
        input_delay = 0

    def step(self, t, y):
        return np.ones(1)


def test_the_simulation_switches_to_the_changed_plant_at_its_sample():
    from intuitive_control.plants.linear import LinearPlant

    A, B = np.array([[0.0, 1.0], [-2.0, -1.0]]), np.array([[0.0], [1.0]])
    A_new = np.array([[0.0, 1.0], [-5.0, -0.2]])
    plant = LinearPlant(A, B)
    res = simulate(plant, _Zero(), [1.0, 0.0], t_final=2.0, changes=[PlantChange(1.0, A=A_new)])
    Phi, Gam = zoh_discretize(A, B, 0.01)
    Phi2, Gam2 = zoh_discretize(A_new, B, 0.01)
    x = np.array([1.0, 0.0])
    for k in range(200):
        x = (Phi2 if k >= 100 else Phi) @ x + (Gam2 if k >= 100 else Gam) @ np.ones(1)
    assert np.allclose(res.x[-1], x, rtol=1e-12, atol=1e-14)
    unchanged = simulate(plant, _Zero(), [1.0, 0.0], t_final=2.0)
    assert np.array_equal(unchanged.x[:101], res.x[:101])
    assert not np.allclose(unchanged.x[-1], res.x[-1], rtol=1e-3)


def test_scenario_files_declare_changes_for_the_simulation_only():
    sc = parse_scenario(_harrier(10.0, [{"t": 6.0, "input": "rudder", "effectiveness": 0.5}]))
    (change,) = sc.simulation.changes
    assert (change.t, change.input, change.effectiveness) == (6.0, 1, 0.5)
    truth = sc.simulation.truth
    assert np.allclose(sc.simulation.truth_at(7.0).B[:, 1], 0.5 * truth.B[:, 1])
    assert sc.simulation.truth_at(5.0) is truth
    # what the controller is told has no field for a change, and is the same as without one
    assert not any("change" in f.name for f in dataclasses.fields(ControllerSpec))
    plain = parse_scenario(_harrier(10.0))
    assert repr(sc.spec) == repr(plain.spec)
    with pytest.raises(ConfigError, match="not an input name"):
        parse_scenario(_harrier(10.0, [{"t": 6.0, "input": "flap", "effectiveness": 0.5}]))
    with pytest.raises(ConfigError, match="exactly one"):
        parse_scenario(_harrier(10.0, [{"t": 6.0}]))
    with pytest.raises(ConfigError, match="linear plant"):
        data = read_toml("harrier-lipschitz", "scenarios", "scenario")[0]
        parse_scenario({**data, "change": [{"t": 1.0, "input": "aileron", "effectiveness": 1}]})


def test_the_controller_is_not_told_of_a_change(aileron_loss):
    """Until the change acts, every input is the one of the unchanged run, bit for bit."""
    plain = run_scenario(parse_scenario(_harrier(20.0)))
    before = aileron_loss.simulation.t <= 8.0
    assert np.array_equal(aileron_loss.simulation.u[before], plain.simulation.u[before])
    assert not [e for e in plain.controller.events if e.reason.startswith("plant changed")]


def test_the_watch_finds_the_change_and_the_new_plant_is_identified(aileron_loss):
    ctl, sim = aileron_loss.controller, aileron_loss.scenario.simulation
    alarms = [e.t for e in ctl.events if e.reason.startswith("plant changed")]
    assert len(alarms) == 1 and 8.0 <= alarms[0] <= 8.0 + 1.5  # the first block after it
    old, new = ctl.models
    assert old.t_replaced == alarms[0] and "threshold" in old.reason and new.t_replaced is None
    truth = sim.truth_at(20.0)
    assert ctl.outcome == "identified" and new.t < alarms[0] + 3.0
    assert np.linalg.norm(new.B - truth.B) / np.linalg.norm(truth.B) < 1e-8
    assert np.linalg.norm(new.A - truth.A) / np.linalg.norm(truth.A) < 1e-5
    d = result_to_dict(aileron_loss)
    assert d["identified"]["B_error_relative"] < 1e-8  # against the plant in force at the end
    assert [m["t_replaced"] for m in d["models"]] == [alarms[0], None]
    assert d["changes"] == [{"t": 8.0, "kind": "effectiveness", "input": 0, "effectiveness": 0.3}]
    assert d["models"][0]["B_error_relative"] < 1e-8  # the first model was right when verified


def test_the_watch_raises_no_alarm_on_an_unchanged_plant():
    res = run_scenario(parse_scenario(_harrier(60.0)))
    watch = res.controller._sequence.watch.stage
    assert watch is not None and watch.blocks == 38
    assert not [e for e in res.controller.events if e.reason.startswith("plant changed")]
    assert watch.statistic == 0.0  # clean blocks sit far below the drift


def test_without_the_watch_the_identified_stage_applies_the_gain_alone():
    res = run_scenario(
        parse_scenario(
            _harrier(
                8.0,
                [{"t": 5.0, "input": "aileron", "effectiveness": 0.3}],
                watch={"enabled": False},
            )
        )
    )
    ctl, sim = res.controller, res.simulation
    after = sim.stage == "identified"
    assert np.allclose(sim.u[after], -(sim.x[after] @ ctl.K_final.T), rtol=0, atol=1e-12)
    assert len(ctl.models) == 1 and ctl.models[0].t_replaced is None


def test_the_threshold_bounds_the_false_alarm_rate():
    """Page's CUSUM on standard normal scores: alarms per block at most exp(-2 k h)."""
    settings = WatchSettings(false_alarm_rate=360.0, block=1.0)  # one per 10 blocks allowed
    h, k = cusum_threshold(settings), settings.reference
    assert h == pytest.approx(np.log(10.0) / 2.0)
    rng = np.random.default_rng(np.random.SeedSequence(2022))
    S, alarms, blocks = 0.0, 0, 400_000
    for w in rng.standard_normal(blocks):
        S = max(0.0, S + w - k)
        if S > h:
            alarms, S = alarms + 1, 0.0
    rate = alarms / blocks
    assert 0.1 / 10 < rate <= 0.1  # the bound holds, and is within 10x of what happens


def test_watch_settings_are_checked():
    with pytest.raises(ConfigError):
        WatchSettings(excitation=-1.0)
    with pytest.raises(ConfigError):
        WatchSettings(false_alarm_rate=0.0)
    sc = parse_scenario(_harrier(5.0, watch={"excitation": 0.0, "false_alarm_rate": 1e-3}))
    assert sc.spec.settings.watch == WatchSettings(excitation=0.0, false_alarm_rate=1e-3)
    assert load_scenario("harrier-unknown-ab").spec.settings.watch == WatchSettings()
    assert replace(WatchSettings(), enabled=False).enabled is False


def test_the_block_test_keeps_its_false_alarm_bound_on_noisy_samples():
    """A plant its model fits exactly, measured with white noise that the feedback echoes:
    the CUSUM of the block scores (noise scale pooled from the residuals) alarms at most as
    often as ``exp(-2 k h)`` per block, one per 10 blocks allowed here."""
    from intuitive_control.method.excitation import SumOfSines
    from intuitive_control.method.recorder import WindowRecorder
    from intuitive_control.method.watch import IdentifiedModel, WatchStage

    A, B = np.array([[-0.5, 1.0], [-1.0, -0.8]]), np.array([[0.0], [1.0]])
    K, rate, sigma = np.array([[0.4, 0.9]]), 50.0, 0.02
    sines = SumOfSines(1, amplitude=0.05, n_sines=20, max_frequency=2.0, seed=3)
    settings = WatchSettings(block=0.6, calibration=1.2, false_alarm_rate=3600 / (0.6 * 10))
    rec = WindowRecorder(2, 1, window=0.04, hold=2)
    model = IdentifiedModel(0.0, A, B, K, "riccati")
    stage = WatchStage(rec, model, sines, settings, sines)
    F, G = zoh_discretize(A, B, 1 / rate)
    rng = np.random.default_rng(np.random.SeedSequence(23))
    x, u, alarms = np.zeros(2), np.zeros(1), 0
    stage.start(0.0, x + sigma * rng.standard_normal(2))
    for k in range(1, 24_001):
        x = F @ x + G @ u
        u, changed = stage.step(k / rate, x + sigma * rng.standard_normal(2), u)
        if changed:
            alarms += 1
            stage.restart()
    blocks = stage.blocks - 2  # after the calibration
    assert blocks == 798
    assert 0.1 / 10 < alarms / blocks <= 0.1  # the bound holds, within 10x of what happens


def _toy_watch(solver=None, misfit=0.0, rate=3600 / (0.6 * 10), block=0.6):
    """The two-state plant of the Monte Carlo above, its model ``misfit`` off in A, with
    ``rate`` false alarms per hour allowed, blocks of ``block`` seconds."""
    from intuitive_control.method.excitation import SumOfSines
    from intuitive_control.method.recorder import WindowRecorder
    from intuitive_control.method.watch import IdentifiedModel, WatchStage

    A, B = np.array([[-0.5, 1.0], [-1.0, -0.8]]), np.array([[0.0], [1.0]])
    K = np.array([[0.4, 0.9]])
    sines = SumOfSines(1, amplitude=0.05, n_sines=20, max_frequency=2.0, seed=3)
    settings = WatchSettings(block=block, calibration=2 * block, false_alarm_rate=rate)
    model = IdentifiedModel(0.0, A + misfit * np.array([[0.3, -0.5], [0.8, 0.2]]), B, K, "riccati")
    stage = WatchStage(
        WindowRecorder(2, 1, window=0.04, hold=2), model, sines, settings, sines, solver=solver
    )
    return A, B, stage


def test_the_block_test_decides_the_same_off_the_sampling_path():
    """Through a deferred solver each block's test is asked for at the sample after it
    closed and applied ``delay`` samples later: the same states, the same alarms, later."""
    from intuitive_control.method.solver import Solver

    runs = []
    for solver in (None, Solver("deferred", delay=3)):
        A, B, stage = _toy_watch(solver, misfit=0.2)
        F, G = zoh_discretize(A, B, 1 / 50.0)
        rng = np.random.default_rng(np.random.SeedSequence(5))
        x, u, alarms, states = np.zeros(2), np.zeros(1), [], []
        stage.start(0.0, x)
        for k in range(1, 3001):
            x = F @ x + G @ u
            blocks = stage.blocks
            u, changed = stage.step(k / 50.0, x + 0.02 * rng.standard_normal(2), u)
            if stage.blocks > blocks:
                states.append((stage.state.statistic, stage.state.last))
            if changed:
                alarms.append(k)
                stage.restart()
        runs.append((alarms, states))
    (alarms, states), (alarms2, states2) = runs
    assert len(states) == 100 and len(states2) == 99  # the last answer still to come
    assert states2 == states[:99] and alarms
    assert alarms2 == [k + 4 for k in alarms]  # the next sample asks, 3 samples later applied


def _watched(stage, A, B, *, push=None, sensor=None, rate=50.0, samples=24_000):
    """Run ``stage`` on the exactly sampled plant ``(A, B)`` from rest for ``samples``
    samples, the state pushed by ``push()`` after each step and measured with ``sensor()``
    added; returns the alarms and each closed block's score."""
    F, G = zoh_discretize(A, B, 1 / rate)
    x, u, alarms, scores = np.zeros(2), np.zeros(1), 0, []
    stage.start(0.0, x)
    for k in range(1, samples + 1):
        x = F @ x + G @ u
        if push is not None:
            x = x + push()
        blocks = stage.blocks
        u, changed = stage.step(k / rate, x if sensor is None else x + sensor(), u)
        if stage.blocks > blocks and stage.state.last:
            scores.append(stage.state.last[1])
        alarms += bool(changed)
    return alarms, np.array(scores)


def test_a_model_off_by_its_misfit_raises_no_alarm_on_the_unchanged_plant():
    """A model 20 % off in A, watched on noisy samples of the unchanged plant for 800 blocks:
    the reference takes the misfit for the model's own, so the block scores stay standard
    normal and no alarm comes at the default rate (0.01 per hour); compared with zero, as
    the test did before, the misfit scores every block far above the drift."""
    A, B, stage = _toy_watch(misfit=0.2, rate=WatchSettings().false_alarm_rate)
    rng = np.random.default_rng(np.random.SeedSequence(11))
    alarms, scores = _watched(stage, A, B, sensor=lambda: 0.02 * rng.standard_normal(2))
    assert alarms == 0 and len(scores) == 798
    assert abs(scores.mean()) < 0.25 and abs(scores.std() - 1.0) < 0.12


def test_a_process_disturbance_and_a_biased_model_raise_no_alarm():
    """The two-state plant pushed by white noise on both states (exact increments), measured
    exactly, its model 20 % off in A, 400 blocks of 1.2 s: the disturbance's noise lies in
    the slow rows, where the reference's misfit took degrees of freedom; counted, the block
    scores stay standard normal and no alarm comes at the default rate (counted over the
    rows' full blocks, as before, the scores read mean 0.18-0.28 and spread 1.19-1.21 and
    three alarms came on two seeds of three)."""
    from intuitive_control.sim.disturbance import discrete_covariance

    A, B, stage = _toy_watch(misfit=0.2, rate=WatchSettings().false_alarm_rate, block=1.2)
    root = np.linalg.cholesky(discrete_covariance(A, 0.05**2 * np.eye(2), 1 / 50.0))
    rng = np.random.default_rng(np.random.SeedSequence(13))
    alarms, scores = _watched(stage, A, B, push=lambda: root @ rng.standard_normal(2))
    assert alarms == 0 and len(scores) == 398
    assert abs(scores.mean()) < 0.15 and abs(scores.std() - 1.0) < 0.08
