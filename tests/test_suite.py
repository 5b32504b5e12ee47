"""The seeded suites of random plants (``experiments.suite``, ``experiments.classes``) and the
published models (``experiments.published``): every generator meets its class, cases repeat
from their seed, the default class is today's, and the benchmark's classification, reasons
and transient figures.

One test runs the controller, twice, for about a second of wall time each; 50 default plants
and 20 of each other class are generated once for the module.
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
from intuitive_control.experiments.classes import (
    SAMPLES_PER_RADIAN,
    fastest_mode,
    sample_rate_for,
)
from intuitive_control.experiments.draw import input_margin
from intuitive_control.experiments.published import published_cases, reference_L
from intuitive_control.experiments.suite import (
    AB_TOLERANCE,
    CLASSES,
    P_TOLERANCE,
    PBH_MARGIN,
    PLANT_CLASSES,
    case_seed,
    classify,
    not_identified_reason,
    pbh_margin,
    plant_suite,
    random_plant_case,
    run_metrics,
    suite_case,
)
from intuitive_control.plants.literature import PUBLISHED_MODELS, published_model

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
        assert sc.spec.case == d["case"] and sc.simulation.t_max is None
        assert sc.longest_run == 120.0  # the default time scale's run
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


@pytest.fixture(scope="module")
def bench():
    path = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_robustness.py"
    spec = importlib.util.spec_from_file_location("bench_robustness", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_benchmark_report_lists_classes_outcomes_and_rule_breakers(bench):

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
    assert "runs not identified and accurate (2), each with its reason:" in text
    assert "random-2 (unfinished): why 2" in text


# -- the default class is today's ------------------------------------------------------------


def test_default_class_is_the_suite_of_before_the_classes():
    # entries of case 0 and 1 of seed 0 as the suite drew them before the classes were added
    # (commit db0d10f); plant_suite(200, s) for s in (0, 1, 2026, 20261216) was compared there
    # in full, bit for bit
    suite = plant_suite(2, 0)
    assert suite == plant_suite(2, 0, "default") == [suite_case("default", 0, i) for i in (0, 1)]
    assert suite[0]["description"] == (
        "random plant, seed SeedSequence(0, spawn_key=(0,)): n=7, m=3, stable, stiff"
    )
    a0 = [-1.230324698843819, 0.548839908326028, 0.4532893063985569, -0.2866591470199068]
    x0 = [0.9122602822185422, -0.641738721018487, 0.4325378917520927, 0.5446849664413772]
    b1 = [0.4293224269020243, 0.18490626243546882, -0.2999296029734842]
    np.testing.assert_allclose(suite[0]["plant"]["A"][0][:4], a0, rtol=1e-12)
    np.testing.assert_allclose(suite[0]["plant"]["x0"][:4], x0, rtol=1e-12)
    np.testing.assert_allclose(suite[1]["plant"]["B"][0], b1, rtol=1e-12)
    assert "simulation" not in suite[0]


# -- the hard classes --------------------------------------------------------------------------


def _class_suite(kind):
    return plant_suite(20, SEED, kind)


@pytest.fixture(scope="module")
def stiff():
    return _class_suite("stiff")


@pytest.fixture(scope="module")
def scaled():
    return _class_suite("scaled")


@pytest.fixture(scope="module")
def slow():
    return _class_suite("slow")


@pytest.fixture(scope="module")
def large():
    return _class_suite("large")


def _gain_from(A, B, Am):
    """``K`` with ``Am = A - B K`` when there is one (else the residual shows it)."""
    K = np.linalg.lstsq(B, A - Am, rcond=None)[0]
    return K, np.linalg.norm(A - B @ K - Am) / np.linalg.norm(A)


def _check_construction(d, margin, margin_floor=PBH_MARGIN):
    """The rules every class shares: margin, Am = A - B K Hurwitz, Bm = B, sign_L = 1, two
    weight pairs, the sample rate of the rule, nothing else set; the scenario parses."""
    A, B, Am, Bm = _arrays(d)
    assert margin(A, B) >= margin_floor
    _, residual = _gain_from(A, B, Am)
    assert residual <= 1e-9 and np.linalg.eigvals(Am).real.max() < 0
    assert np.array_equal(Bm, B) and d["reference"]["sign_L"] == 1
    assert len(d["weights"]) == 2
    known = {"known"} if d["case"] == "known-b" else set()
    rate = sample_rate_for(A, B, Am, d["weights"])
    extra = {"simulation"} if rate is not None else set()
    keys = {"name", "case", "description", "plant", "reference", "weights"}
    assert set(d) == keys | known | extra
    if rate is not None:
        assert d["simulation"] == {"sample_rate": rate}
        assert rate >= SAMPLES_PER_RADIAN * fastest_mode(A, B, Am, d["weights"]) > 1000
    sc = parse_scenario(d)
    assert sc.spec.case == d["case"] and sc.simulation.t_max is None
    assert sc.longest_run >= 120.0  # 120 s at the defaults' time scale, longer on slow plants


def test_stiff_class_spans_1e3_to_1e4_and_keeps_the_rules(stiff):
    rates = set()
    for d in stiff:
        A = np.array(d["plant"]["A"])
        e = np.linalg.eigvals(A)
        mags = np.abs(e)
        assert 1e3 * (1 - 1e-6) <= mags.max() / mags.min() <= 1e4 * (1 + 1e-6)
        assert e[np.argmax(mags)].real < 0  # the fastest mode is stable
        assert e.real.max() <= 1.5 + 1e-9
        assert "stiff" in d["description"] and "spread=" in d["description"]
        _check_construction(d, input_margin)
        rates.add(d.get("simulation", {}).get("sample_rate", 1000.0))
    assert len(rates) >= 2 and max(rates) > 1000.0  # the fast ones are sampled faster
    assert {np.shape(d["plant"]["B"])[1] for d in stiff} == {1, 2, 3}


def test_scaled_class_is_the_default_class_in_other_units(scaled):
    spread = []
    for i, d in enumerate(scaled):
        base = random_plant_case(case_seed(SEED, i))
        A, B, Am, _ = _arrays(base)
        A2, B2, Am2, _ = _arrays(d)
        tx = np.array(d["plant"]["x0"]) / np.array(base["plant"]["x0"])
        k = np.argmax(np.abs(B), axis=0)  # per input, the row with B's largest entry
        tu = tx[k] * B[k, range(B.shape[1])] / B2[k, range(B.shape[1])]
        factors = np.concatenate([tx, tu])
        assert factors.min() >= 1e-3 and factors.max() <= 1e3
        spread.append(factors.max() / factors.min())
        np.testing.assert_allclose(A2, tx[:, None] * A / tx, rtol=1e-9, atol=0)
        np.testing.assert_allclose(B2, tx[:, None] * B / tu, rtol=1e-9, atol=0)
        np.testing.assert_allclose(Am2, tx[:, None] * Am / tx, rtol=1e-9, atol=0)
        # the same cost in the new units: Q' = Q / tx^2, R' = R / tu^2
        n, m = B.shape
        for w, w2 in zip(base["weights"], d["weights"], strict=True):
            np.testing.assert_allclose(w2["Q"], np.broadcast_to(w["Q"], (n,)) / tx**2)
            np.testing.assert_allclose(w2["R"], np.broadcast_to(w["R"], (m,)) / tu**2)
        assert d["case"] == base["case"]
        assert np.array_equal(np.array(d.get("known", {}).get("B", B2)), B2)
        assert np.array_equal(_arrays(d)[3], B2) and d["reference"]["sign_L"] == 1
        # a change of units keeps the modes
        np.testing.assert_allclose(
            np.sort_complex(np.linalg.eigvals(A2)),
            np.sort_complex(np.linalg.eigvals(A)),
            rtol=1e-6,
            atol=1e-9,
        )
    assert max(spread) > 1e4 and min(spread) > 1.0


def test_slow_class_has_time_constants_1e2_to_1e4_s(slow):
    for d in slow:
        A = np.array(d["plant"]["A"])
        mags = np.abs(np.linalg.eigvals(A))
        assert mags.min() >= 1e-4 * (1 - 1e-9) and mags.max() <= 1e-2 * (1 + 1e-9)
        assert "stiff" not in d["description"] and "tau=" in d["description"]
        assert d["weights"][0] == {"Q": 1.0, "R": 1.0} and d["weights"][1]["R"] == 0.5
        _check_construction(d, pbh_margin)
        assert "simulation" not in d  # slow plants keep the default 1 kHz


def test_large_class_has_10_to_30_states_and_1_to_4_inputs(large):
    sizes = [np.shape(d["plant"]["B"]) for d in large]
    assert all(10 <= n <= 30 and 1 <= m <= 4 for n, m in sizes)
    assert max(n for n, _ in sizes) >= 25 and min(n for n, _ in sizes) <= 15
    assert {m for _, m in sizes} == {1, 2, 3, 4}
    for d in large:
        _check_construction(d, input_margin)


def test_classes_repeat_from_their_seed_and_differ_from_each_other(stiff, scaled, slow, large):
    for kind, suite in (("stiff", stiff), ("scaled", scaled), ("slow", slow), ("large", large)):
        assert suite_case(kind, SEED, 3) == suite[3]
        assert kind in suite[3]["name"] and "spawn_key=(3,)" in suite[3]["description"]
        assert len({d["name"] for d in suite}) == len(suite)
    assert set(PLANT_CLASSES) == {"default", "stiff", "scaled", "slow", "large", "published"}
    with pytest.raises(ValueError, match="plant class"):
        suite_case("huge", SEED, 0)


# -- the published models ----------------------------------------------------------------------


@pytest.fixture(scope="module")
def published():
    return published_cases()


def test_published_models_cite_their_source_and_cover_the_kinds():
    assert len(PUBLISHED_MODELS) >= 10
    assert {m.kind for m in PUBLISHED_MODELS} >= {
        "aircraft",
        "helicopter",
        "flexible structure",
        "engine",
        "process",
    }
    for model in PUBLISHED_MODELS:
        n, m = model.B.shape
        assert 2 <= n <= 30 and 1 <= m <= 4 and model.A.shape == (n, n)
        assert any(str(year) in model.source for year in range(1960, 2010))
        assert published_model(model.key.lower()) is model
    assert len({m.key for m in PUBLISHED_MODELS}) == len(PUBLISHED_MODELS)
    # spot checks against COMPleib.m
    assert published_model("HE1").A[1, 3] == -4.0208
    assert published_model("BDT1").B[10, 1] == 0.00046
    assert published_model("TG1").A[3, 9] == 1054.85
    with pytest.raises(KeyError):
        published_model("AC99")


def test_published_models_are_scenarios_written_as_the_readme_teaches(published):
    assert [d["name"] for d in published] == [m.name for m in PUBLISHED_MODELS]
    for d, model in zip(published, PUBLISHED_MODELS, strict=True):
        A, B, Am, Bm = _arrays(d)
        assert np.array_equal(A, model.A) and np.array_equal(B, model.B)
        n, m = B.shape
        # controllable with margin: every mode reached with >= 1e-4 of the inputs' gain
        assert input_margin(A, B) >= 1e-4
        assert d["case"] == "unknown-ab" and "known" not in d
        _, residual = _gain_from(A, B, Am)
        assert residual <= 1e-9 and np.linalg.eigvals(Am).real.max() < 0
        L = np.linalg.lstsq(B, Bm, rcond=None)[0]
        np.testing.assert_allclose(L, reference_L(m), atol=1e-9)
        assert np.allclose(L, L.T) and np.linalg.eigvalsh(L).min() > 0
        assert d["weights"][0] == {"Q": 1.0, "R": 1.0} and len(d["weights"]) == 2
        assert np.isclose(np.linalg.norm(d["plant"]["x0"]), 1.0)
        rate = sample_rate_for(A, B, Am, d["weights"])
        assert d.get("simulation") == (None if rate is None else {"sample_rate": rate})
        sc = parse_scenario(d)
        assert sc.spec.case == "unknown-ab" and sc.spec.known_B is None
        assert model.key in d["description"]
    assert plant_suite(3, 0, "published") == published[:3]


# -- reasons and the benchmark's runs ----------------------------------------------------------


def test_not_identified_reason():
    assert not_identified_reason(_result()) == ""
    assert not_identified_reason(None) == "no result"
    wrong = not_identified_reason(_result(p=(1e-9, 3e-3), a=0.2))
    assert wrong.startswith("identified, but") and "P error 3.0e-03 (phase 2) > 0.0001" in wrong
    assert "A error 2.0e-01 > 0.01" in wrong and "B error" not in wrong
    d = _result("optimize")
    d.update(
        outcome="incomplete",
        t_end=120.0,
        stages=[
            {"t": 0.0, "stage": "stabilize", "reason": "start"},
            {"t": 4.0, "stage": "optimize", "reason": "rank(H) = 41 < n^2 = 49"},
        ],
    )
    assert not_identified_reason(d) == (
        "incomplete in optimize at t = 120.0 s; last: optimize at 4.0 s: rank(H) = 41 < n^2 = 49"
    )


def test_benchmark_runs_a_stiff_case_and_stops_at_its_budget(bench):
    # case 0 of the stiff suite of seed 0 identifies in about a second of wall time
    run = bench.run_case("stiff", 0, 0, None, 60.0)
    assert run["class"] == CLASSES[0] and run["reason"] == "" and not run["timed_out"]
    # a slow plant stopped by a 0.5 s budget keeps its record and says why
    run = bench.run_case("slow", 0, 0, None, 0.5)
    assert run["class"] == "unfinished" and run["timed_out"]
    assert run["reason"].startswith("wall-time budget (0.5 s) reached: incomplete in stabilize")
    assert run["t_end"] < 120.0 and run["wall_seconds"] < 5.0
