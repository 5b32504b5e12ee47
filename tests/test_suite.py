"""The seeded suite of random plants (``experiments.suite``): the generator meets its class,
cases repeat from their seed, and the benchmark's classification and transient figures.

Nothing here runs the controller; 50 plants are generated once for the module.
"""

from __future__ import annotations

import importlib.util
import math
from argparse import Namespace
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from intuitive_control.config import parse_scenario
from intuitive_control.experiments.suite import (
    AB_TOLERANCE,
    CLASSES,
    P_TOLERANCE,
    PBH_MARGIN,
    case_seed,
    classify,
    pbh_margin,
    plant_suite,
    random_plant_case,
    run_metrics,
)

SEED = 20261216
N_PLANTS = 50


@pytest.fixture(scope="module")
def suite():
    return plant_suite(N_PLANTS, SEED)


def _arrays(d):
    A = np.array(d["plant"]["A"])
    B = np.array(d["plant"]["B"])
    return A, B, np.array(d["reference"]["Am"]), np.array(d["reference"]["Bm"])


def test_sizes_norms_and_eigenvalues_are_in_the_class(suite):
    for d in suite:
        A, B, _, _ = _arrays(d)
        n, m = B.shape
        assert 2 <= n <= 8 and 1 <= m <= min(3, n) and A.shape == (n, n)
        assert 0.1 <= np.linalg.norm(A, 2) <= 20.0
        re = np.linalg.eigvals(A).real
        assert re.min() >= -3.0 - 1e-9 and re.max() <= 1.5 + 1e-9
        assert 0.5 - 1e-12 <= np.linalg.norm(d["plant"]["x0"]) <= 2.0 + 1e-12
    assert {np.shape(d["plant"]["A"])[0] for d in suite} >= {2, 5, 8}
    assert {np.shape(d["plant"]["B"])[1] for d in suite} == {1, 2, 3}


def test_about_half_unstable_some_stiff_some_lightly_damped(suite):
    unstable = stiff = light = 0
    for d in suite:
        e = np.linalg.eigvals(_arrays(d)[0])
        traits = d["description"].split(": ", 1)[1].split(", ")
        is_unstable = e.real.max() > 0
        is_stiff = np.abs(e).max() / np.abs(e).min() > 100
        pairs = e[np.abs(e.imag) > 0]
        is_light = pairs.size > 0 and np.min(np.abs(pairs.real / np.abs(pairs))) < 0.1
        # the description's traits are the plant's
        assert ("unstable" in traits) == is_unstable and ("stable" in traits) != is_unstable
        assert ("stiff" in traits) == is_stiff and ("lightly-damped" in traits) == is_light
        unstable += is_unstable
        stiff += is_stiff
        light += is_light
    assert 0.3 <= unstable / N_PLANTS <= 0.7
    assert 0.1 <= stiff / N_PLANTS <= 0.45
    assert 0.1 <= light / N_PLANTS <= 0.55


def test_every_pair_is_controllable_with_margin(suite):
    for d in suite:
        A, B, _, _ = _arrays(d)
        assert pbh_margin(A, B) >= PBH_MARGIN
        rank = np.linalg.matrix_rank(
            np.hstack([np.linalg.matrix_power(A, k) @ B for k in range(A.shape[0])])
        )
        assert rank == A.shape[0]


def test_pbh_margin_is_zero_for_an_uncontrollable_mode_and_scale_free():
    A = np.diag([-1.0, 2.0])
    assert pbh_margin(A, np.array([[1.0], [0.0]])) < 1e-15
    A = np.array([[0.0, 1.0], [-2.0, -0.3]])
    B = np.array([[0.0], [1.0]])
    assert pbh_margin(A, B) > 0.1
    assert math.isclose(pbh_margin(A, B), pbh_margin(7.0 * A, 7.0 * B), rel_tol=1e-9)


def test_reference_is_the_plant_under_a_gain_exact_matching(suite):
    for d in suite:
        A, B, Am, Bm = _arrays(d)
        assert np.array_equal(Bm, B) and d["reference"]["sign_L"] == 1
        K = np.linalg.lstsq(B, A - Am, rcond=None)[0]
        assert np.linalg.norm(A - B @ K - Am) <= 1e-10 * np.linalg.norm(A)
        assert np.linalg.eigvals(Am).real.max() < 0


def test_weights_known_b_share_and_defaults(suite):
    known_b = 0
    for d in suite:
        n = np.shape(d["plant"]["A"])[0]
        assert d["case"] in ("known-b", "unknown-ab")
        known_b += d["case"] == "known-b"
        w1, w2 = d["weights"]
        assert w1 == {"Q": 1.0, "R": 1.0} and w2["R"] == 0.5
        q2 = np.array(w2["Q"])
        assert q2.shape == (n,) and q2.min() > 0 and q2.max() / q2.min() >= 2
        # every setting but the plant, the reference model and the weights at its default
        known = {"known"} if d["case"] == "known-b" else set()
        assert set(d) == {"name", "case", "description", "plant", "reference", "weights", *known}
        assert not known or d["known"] == {"B": d["plant"]["B"]}
        assert set(d["plant"]) == {"A", "B", "x0"}
        assert set(d["reference"]) == {"Am", "Bm", "sign_L"}
        sc = parse_scenario(d)
        assert sc.spec.case == d["case"] and sc.simulation.t_max == 120.0
        assert len(sc.spec.weights) == 2
    assert 2 <= known_b <= 15


def test_cases_repeat_from_their_seed(suite):
    assert plant_suite(3, SEED) == suite[:3]
    assert random_plant_case(case_seed(SEED, 7)) == suite[7]
    assert "spawn_key=(7,)" in suite[7]["description"] and str(SEED) in suite[7]["description"]
    assert random_plant_case(5) == random_plant_case(np.random.SeedSequence(5))
    assert "SeedSequence(5)" in random_plant_case(5)["description"]
    assert plant_suite(3, SEED + 1) != suite[:3]
    assert len({d["name"] for d in suite}) == N_PLANTS


def test_overrides_and_invalid_sizes():
    d = random_plant_case(3, n=5, m=3, case="known-b", name="x")
    assert np.shape(d["plant"]["B"]) == (5, 3) and d["case"] == "known-b" and d["name"] == "x"
    for kw in ({"n": 1}, {"n": 9}, {"n": 2, "m": 3}, {"m": 0}, {"case": "lipschitz"}):
        with pytest.raises(ValueError):
            random_plant_case(3, **kw)


def _result(stage="identified", p=(1e-9, 1e-9), a=1e-6, b=1e-6, b_known=False):
    d = {"final_stage": stage, "optimize": [{"P_error_relative": v} for v in p]}
    if stage == "identified":
        d["identified"] = {"A_error_relative": a, "B_error_relative": b, "B_known": b_known}
    return d


def test_classify():
    assert classify(_result()) == CLASSES[0] == "identified, accurate"
    assert classify(_result(p=(1e-9, 2 * P_TOLERANCE))) == "identified but wrong"
    assert classify(_result(a=2 * AB_TOLERANCE)) == "identified but wrong"
    assert classify(_result(b=2 * AB_TOLERANCE)) == "identified but wrong"
    # a known B is not identified, so its error is not counted
    assert classify(_result(b=2 * AB_TOLERANCE, b_known=True)) == "identified, accurate"
    # an error that could not be computed (None, NaN) is not accurate
    assert classify(_result(p=(None, 1e-9))) == "identified but wrong"
    assert classify(_result(a=float("nan"))) == "identified but wrong"
    assert classify(_result(p=())) == "identified but wrong"
    assert classify(_result("optimize")) == classify(_result("stabilize")) == "unfinished"
    assert classify(_result("failed")) == classify(None) == "failed"


def _fake_run(t, norms, events):
    x = np.zeros((len(t), 2))
    x[:, 0] = norms
    return SimpleNamespace(
        simulation=SimpleNamespace(t=np.asarray(t, dtype=float), x=x),
        controller=SimpleNamespace(events=[SimpleNamespace(t=te, stage=s) for te, s in events]),
    )


def test_run_metrics():
    t = [0.0, 1.0, 2.0, 3.0, 4.0]
    run = _fake_run(
        t,
        [1.0, 3.0, 2.0, 5.0, 1.0],
        [(0.0, "stabilize"), (2.0, "optimize"), (3.0, "optimize"), (3.5, "identified")],
    )
    m = run_metrics(run)
    assert m["peak_ratio"] == 5.0 and m["t_handoff"] == 2.0 and m["t_identified"] == 3.5
    assert m["handoff_ratio"] == pytest.approx(5.0 / 3.0)
    m = run_metrics(_fake_run(t, [2.0, 1.0, 1.0, 1.0, 1.0], [(0.0, "stabilize")]))
    assert m["peak_ratio"] == 1.0 and m["t_handoff"] is None and m["handoff_ratio"] is None
    assert m["t_identified"] is None


def test_benchmark_report_lists_classes_outcomes_and_rule_breakers():
    path = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_robustness.py"
    spec = importlib.util.spec_from_file_location("bench_robustness", path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)

    def run(i, cls, outcome, handoff):
        return {
            "index": i,
            "class": cls,
            "outcome": outcome,
            "handoff_ratio": handoff,
            "peak_ratio": 1.5,
            "t_handoff": 2.0,
            "t_identified": 5.0,
            "wall_seconds": 1.0,
            "timed_out": False,
            "final_stage": "identified",
            "error": None,
            "case": "unknown-ab",
            "traits": ["n=2", "m=1", "stable"],
            "description": f"case {i}",
            "P_error_relative": 1e-9,
            "A_error_relative": 1e-9,
            "B_error_relative": None,
            "name": f"random-{i}",
            "reason": "" if cls == CLASSES[0] else f"why {i}",
        }

    runs = [
        run(0, CLASSES[0], "identified", 0.5),
        run(1, CLASSES[1], "identified", 3.0),
        run(2, "unfinished", "identified", None),
    ]
    text = bench.report(
        runs, 1.0, Namespace(kind="default", seed=1, workers=2, budget=60.0, worst=4, t_max=None)
    )
    assert "| identified but wrong | 1 | 33.3 % |" in text
    assert "wrong answers reported as identified: 1" in text
    assert "unfinished runs with outcome identified: 1" in text
    assert "exceeds 2x the peak while stabilizing: 1" in text
    assert "--only    1" in text
