"""Safety: certified hand-off, bad samples, outcomes and their exit status, units."""

from __future__ import annotations

import numpy as np
import pytest

from intuitive_control.config import load_scenario, parse_scenario
from intuitive_control.experiments import result_to_dict, run_scenario
from intuitive_control.method.certify import certify_gain
from intuitive_control.method.recorder import WindowRecorder
from intuitive_control.plants import HARRIER_A, HARRIER_B
from intuitive_control.sim import simulate

from .conftest import HARRIER_AM, HARRIER_BM, scenario_dict, to_toml
from .test_fuzz import _builtin

# ------------------------------------------------------------------ the certificate


def _mrac_windows(run, t_end):
    """Windows of the stabilize stage of a finished run, recorded as the controller does."""
    sim, ctl = run.simulation, run.controller
    rec = WindowRecorder(ctl.n, ctl.m, 0.01, 1)
    ks = np.flatnonzero(sim.t <= t_end + 1e-12)
    rec.start(sim.t[0], sim.y[0])
    for k in ks[1:]:
        rec.add(sim.t[k], sim.y[k], sim.u[k - 1])
    return rec


@pytest.fixture(scope="module")
def harrier_run():
    return run_scenario(load_scenario("harrier-unknown-ab"))


def test_certificate_accepts_the_mrac_gain_and_refuses_a_destabilizing_one(harrier_run):
    """The same MRAC data prove K0 stabilizing and refuse K = 0 (the Harrier is unstable) and a
    gain that makes it unstable: P(K) is estimated for any K, applied or not."""
    ctl = harrier_run.controller
    rec = _mrac_windows(harrier_run, ctl.t_stabilized)
    Q, R = np.eye(4), np.eye(2)
    kw = {"n_unknowns": ctl.n_unknowns, "max_condition": 1e6}
    K0 = ctl.stabilizing_gain
    good = certify_gain(rec, K0, Q, R, **kw)
    assert good.certified and good.min_eigenvalue > 50 * good.standard_error
    for K in (np.zeros((2, 4)), -K0):
        assert np.linalg.eigvals(HARRIER_A - HARRIER_B @ K).real.max() > 0
        bad = certify_gain(rec, K, Q, R, **kw)
        assert not bad.certified
        assert np.linalg.eigvalsh(bad.P).min() < 0  # the data show it: no Lyapunov function
    # and the estimate of P(K0) is the true Lyapunov solution to about 1e-3
    from scipy.linalg import solve_continuous_lyapunov

    Acl = HARRIER_A - HARRIER_B @ K0
    P_true = solve_continuous_lyapunov(Acl.T, -(Q + K0.T @ R @ K0))
    assert np.linalg.norm(good.P - P_true) <= 9e-3 * np.linalg.norm(P_true)  # 9e-4


def test_certificate_needs_informative_data():
    rec = WindowRecorder(2, 1, 0.01, 1)
    rec.start(0.0, np.zeros(2))
    for k in range(1, 200):
        rec.add(k * 1e-3, np.zeros(2), np.zeros(1))
    cert = certify_gain(
        rec, np.zeros((1, 2)), np.eye(2), np.eye(1), n_unknowns=5, max_condition=1e6
    )
    assert not cert.certified and "not enough informative data" in cert.reason


def test_no_gain_the_data_refuse_is_ever_applied_from_rest():
    """From rest the exit test fires at once with K = 0; the controller explores under MRAC
    until a gain is certified, and the first gain it hands on stabilizes the true plant."""
    d = scenario_dict(
        "rest", HARRIER_A, HARRIER_B, [0, 0, 0, 0], HARRIER_AM, Bm=HARRIER_BM, t_final=12.0
    )
    d["reference"]["gamma"] = 10.0
    out = result_to_dict(run_scenario(parse_scenario(d)))
    assert "not enough informative data" in out["stages"][1]["reason"]
    assert out["certificate"]["certified"]
    eig = np.array(out["stabilize"]["true_closed_loop_eigenvalues"])
    assert eig[:, 0].max() < 0


# ------------------------------------------------------------------ bad measurements


class _Faulty:
    """A measurement that returns NaN (or an absurd value) on chosen samples."""

    def __init__(self, bad, value=np.nan):
        self.bad, self.value, self.k = set(bad), value, -1

    def __call__(self, t, x):
        self.k += 1
        return np.full_like(x, self.value) if self.k in self.bad else x


@pytest.mark.parametrize("value", [np.nan, np.inf, 1e12])
def test_a_bad_sample_is_logged_and_the_input_stays_finite(value):
    sc = load_scenario("harrier-unknown-ab")
    from intuitive_control.experiments import build_controller

    ctl = build_controller(sc.spec)
    sim = simulate(
        sc.simulation.plant,
        ctl,
        sc.simulation.x0,
        t_final=6.0,
        measure=_Faulty({500, 2500, 2501}, value),
    )
    assert np.all(np.isfinite(sim.u))
    notes = [e for e in ctl.events if "unusable sample" in e.reason]
    assert [round(e.t, 3) for e in notes] == [0.5, 2.5]
    assert ctl.supervisor.bad_total == 3
    # the run goes on to a verified model, to the same accuracy
    assert ctl.outcome == "identified"
    A_err = np.linalg.norm(ctl.identification.A - HARRIER_A)
    assert A_err < 2e-5  # 1.8e-6 (2.0e-6 without the faults)


def test_too_many_bad_samples_stop_safely():
    sc = load_scenario("harrier-unknown-ab")
    from intuitive_control.experiments import build_controller

    ctl = build_controller(sc.spec)
    sim = simulate(
        sc.simulation.plant, ctl, sc.simulation.x0, t_final=3.0, measure=_Faulty(range(1000, 1100))
    )
    assert ctl.outcome == "failed" and "10 unusable samples in a row" in ctl.events[-1].reason
    assert np.all(np.isfinite(sim.u))
    assert np.all(sim.u[1010:] == 0.0)


def test_a_state_beyond_the_envelope_switches_to_the_certified_gain():
    """A learning gain that destabilizes (simulated by forcing phase 1's gain) is caught at the
    envelope: the input switches at once to the certified gain."""
    sc = load_scenario("harrier-unknown-ab")
    from intuitive_control.experiments import build_controller

    ctl = build_controller(sc.spec)
    forced = {}

    def measure(t, x):
        if ctl.stage.value == "optimize" and "done" not in forced:
            # a gain that destabilizes
            ctl._sequence.optimize.learner.K_apply = -ctl.stabilizing_gain
            forced["done"] = t
        return x

    sim = simulate(sc.simulation.plant, ctl, sc.simulation.x0, t_final=8.0, measure=measure)
    xn = np.linalg.norm(sim.x, axis=1)
    breach = next(e for e in ctl.events if "left the envelope" in e.reason)
    assert breach.t > forced["done"]
    peak_stab = xn[sim.t <= ctl.t_stabilized].max()
    assert xn[sim.t > ctl.t_stabilized].max() <= 2.05 * peak_stab  # the envelope is 2x
    assert np.all(np.isfinite(sim.u))


# ------------------------------------------------------------------ validation


def test_validation_refuses_a_model_that_the_riccati_equations_cannot_tell_apart(harrier_run):
    """A model 3 % off fails on fresh windows, one 0.3 % off passes (the tolerance is 1 % of an
    independent estimate from those windows); the test with the learned P_i alone would be
    blind to both."""
    from intuitive_control.method.validate import validate_model

    ctl, sim = harrier_run.controller, harrier_run.simulation
    rec = WindowRecorder(4, 2, 0.01, 2)
    t_id = next(e.t for e in ctl.events if e.stage.value == "identified")
    ks = np.flatnonzero((sim.t >= ctl.phases[-1].t_end - 1e-12) & (sim.t <= t_id + 1e-12))
    rec.start(sim.t[ks[0]], sim.y[ks[0]])
    for k in ks[1:]:
        rec.add(sim.t[k], sim.y[k], sim.u[k - 1])
    P = [p.result.P for p in ctl.phases]
    Q = [p.weights.Q for p in ctl.phases]
    R = [p.weights.R for p in ctl.phases]
    good = validate_model(rec.data(), HARRIER_A, HARRIER_B, P, Q, R, tol=1e-2)
    assert good.passed and good.window_misfit < 1.5e-8  # 1.5e-9
    rng = np.random.default_rng(np.random.SeedSequence(7))
    dA = rng.standard_normal((4, 4))
    dA *= np.linalg.norm(HARRIER_A) / np.linalg.norm(dA)
    for size, passes in ((0.003, True), (0.03, False)):
        check = validate_model(rec.data(), HARRIER_A + size * dA, HARRIER_B, P, Q, R, tol=1e-2)
        assert check.passed == passes
        assert check.window_misfit == pytest.approx(size, rel=0.05)


# ------------------------------------------------------------------ outcomes and exit status


def _run_cli(tmp_path, data, *extra):
    from intuitive_control.cli import main

    path = tmp_path / "s.toml"
    path.write_text(to_toml(data), encoding="utf-8")
    return main(["run", str(path), "-q", *extra])


def test_each_outcome_has_its_exit_status(tmp_path, capsys):
    data = _builtin("scenarios", "harrier-unknown-ab")
    assert _run_cli(tmp_path, data) == 0
    assert _run_cli(tmp_path, data, "--t-final", "1.5") == 4  # still stabilizing
    assert "outcome incomplete" in capsys.readouterr().err
    data["supervisor"] = {"validation_tol": 1e-12}
    assert _run_cli(tmp_path, data) == 3
    assert "outcome unverified" in capsys.readouterr().err
    data = _builtin("scenarios", "harrier-unknown-ab")
    data["reference"]["sign_L"] = -1  # the adaptive law pushes the wrong way
    data["stabilize"]["max_time"] = 5.0
    assert _run_cli(tmp_path, data) == 1
    data["optimize"] = {"window": -1.0}
    assert _run_cli(tmp_path, data) == 2


def test_unverified_keeps_the_learned_gain_and_says_why(tmp_path):
    data = _builtin("scenarios", "harrier-unknown-ab")
    data["supervisor"] = {"validation_tol": 1e-12}
    out = result_to_dict(run_scenario(parse_scenario(data)))
    assert out["outcome"] == "unverified"
    assert not out["identified"]["verified"]
    np.testing.assert_allclose(out["identified"]["K"], out["optimize"][-1]["K"])
    assert "not verified" in out["stages"][-1]["reason"]


# ------------------------------------------------------------------ units


@pytest.fixture(scope="module")
def rescaled_harrier():
    """The Harrier with its input rescaled (B' = s B, R' = s^2 R) and automatic exploration."""
    out = {}
    for s in (1e-3, 1.0, 1e3):
        data = _builtin("scenarios", "harrier-unknown-ab")
        data["plant"]["B"] = (s * np.array(data["plant"]["B"])).tolist()
        data["reference"]["Bm"] = (s * np.array(data["reference"]["Bm"])).tolist()
        data["reference"].pop("gamma")
        data["excitation"].pop("amplitude")
        for w in data["weights"]:
            w["R"] = w["R"] * s**2
        out[s] = result_to_dict(run_scenario(parse_scenario(data)))
    return out


def test_units_of_the_input_do_not_matter(rescaled_harrier):
    rel = {}
    for s, d in rescaled_harrier.items():
        assert d["outcome"] == "identified", s
        rel[s] = (
            max(p["P_error_relative"] for p in d["optimize"]),
            d["identified"]["A_error_relative"],
            d["identified"]["B_error_relative"],
        )
    for k in range(3):
        errs = [rel[s][k] for s in rel]
        assert max(errs) <= 2 * min(errs), (k, rel)
    assert rel[1.0][1] < 1e-5


# ------------------------------------------------------------------ random plants


@pytest.fixture(scope="module")
def quick_suite():
    """30 plants of the robustness suite (its own seed), each run to its end."""
    from intuitive_control.experiments.suite import (
        case_seed,
        classify,
        random_plant_case,
        run_metrics,
    )

    out = []
    for i in range(30):
        result = run_scenario(parse_scenario(random_plant_case(case_seed(2026, i))))
        d = result_to_dict(result)
        out.append((i, d, classify(d), run_metrics(result)))
    return out


def test_random_plants_give_no_silent_wrong_or_unfinished_answer(quick_suite):
    for i, d, cls, _ in quick_suite:
        assert cls != "identified but wrong", (i, d["stages"][-1])
        if cls == "unfinished":
            assert d["outcome"] == "incomplete", i
        assert (d["outcome"] == "identified") == (cls == "identified, accurate"), i


def test_random_plants_keep_the_state_in_the_envelope(quick_suite):
    for i, _, _, m in quick_suite:
        if m["handoff_ratio"] is not None:
            assert m["handoff_ratio"] <= 2.05, i


def test_random_plants_are_mostly_identified(quick_suite):
    accurate = sum(cls == "identified, accurate" for _, _, cls, _ in quick_suite)
    assert accurate >= 29  # of 30 (30 measured)
