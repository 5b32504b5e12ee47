"""Built-in scenarios meet the seed's accuracy targets; user files for other plants work.

The bounds here are the seed's; the library's own numbers (README.md, docs/method.md) are
asserted in ``test_claims.py`` on the same session runs.
"""

import numpy as np
import pytest

from intuitive_control.config import builtin_names, load_scenario
from intuitive_control.experiments import run_scenario
from intuitive_control.plants import HARRIER_A, HARRIER_B
from intuitive_control.report import result_to_dict

from .conftest import HARRIER_AM, HARRIER_BM, scenario_dict, to_toml


def test_builtins_are_listed():
    assert {"harrier-known-b", "harrier-unknown-ab"} <= set(builtin_names())


def test_harrier_unknown_ab_targets(harrier_unknown_ab):
    _, d = harrier_unknown_ab
    assert d["final_stage"] == "identified"
    assert d["stabilize"]["t_end"] == pytest.approx(2.0)  # seed: T_s = 2 s
    assert [p["P_error"] <= 1e-5 for p in d["optimize"]] == [True, True]  # seed 2e-4, 6e-4
    assert d["identified"]["A_error"] <= 1e-3  # seed 0.016
    assert d["identified"]["B_error"] <= 1e-4  # seed 1.4e-4
    K0 = np.array(d["stabilize"]["K"])
    assert np.all(np.linalg.eigvals(HARRIER_A - HARRIER_B @ K0).real < 0)


def test_harrier_known_b_targets(harrier_known_b):
    _, d = harrier_known_b
    assert d["final_stage"] == "identified"
    assert d["stabilize"]["t_end"] == pytest.approx(1.0)  # seed: T_s = 1 s
    assert all(p["P_error"] <= 1e-5 for p in d["optimize"])
    assert d["identified"]["A_error"] <= 1e-3  # seed 0.055
    assert d["identified"]["B"] == HARRIER_B.tolist()


def test_json_schema(harrier_unknown_ab):
    _, d = harrier_unknown_ab
    assert {"t_end", "K"} <= set(d["stabilize"])
    for p in d["optimize"]:
        assert {"Q", "R", "P", "K", "iterations", "t_start", "t_end"} <= set(p)
        assert np.array(p["P"]).shape == (4, 4) and np.array(p["K"]).shape == (2, 4)
    assert np.array(d["identified"]["A"]).shape == (4, 4)
    assert np.array(d["identified"]["B"]).shape == (4, 2)


def _other_plants():
    """Plants unlike the Harrier: sizes, stability, time scales and units all differ."""
    rng = np.random.default_rng(np.random.SeedSequence(7))
    out = []
    A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, -2.0, 0.5]])  # unstable, 3 x 1
    B = np.array([[0.0], [0.0], [1.0]])
    Am = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-6.0, -11.0, -6.0]])
    out.append(("chain3", scenario_dict("chain3", A, B, [1.0, 0.0, 0.0], Am), True))
    M = rng.normal(size=(5, 5))  # stable and slow, 5 x 2
    A = -0.1 * np.eye(5) + 0.05 * (M - M.T)
    B = rng.normal(size=(5, 2))
    out.append(
        ("slow5", scenario_dict("slow5", A, B, [1.0, -1.0, 0.5, 0.0, 1.0], -np.eye(5)), False)
    )
    S = np.diag([100.0, 1.0, 0.01, 10.0])  # the Harrier, 5x faster, in other units
    Si = np.linalg.inv(S)
    Qs = Si.T @ Si
    d = scenario_dict(
        "harrier-scaled",
        5 * S @ HARRIER_A @ Si,
        5 * S @ HARRIER_B,
        (S @ [0, 0, 0, 2.0]).tolist(),
        5 * S @ HARRIER_AM @ Si,
        Bm=5 * S @ HARRIER_BM,
        weights=[{"Q": Qs.tolist(), "R": 1.0}, {"Q": (4 * Qs).tolist(), "R": 0.5}],
    )
    out.append(("harrier-scaled", d, True))
    w = 50.0  # a fast lightly damped oscillator, 2 x 1
    A = np.array([[0.0, 1.0], [-w * w, -0.2 * w]])
    B = np.array([[0.0], [w]])
    Am = np.array([[0.0, 1.0], [-4 * w * w, -4 * w]])
    out.append(("fast2", scenario_dict("fast2", A, B, [0.1, 0.0], Am), True))
    return out


CASES = [
    (name, case, d)
    for name, d, both in _other_plants()
    for case in (("unknown-ab", "known-b") if both else ("unknown-ab",))
]


@pytest.mark.parametrize("name,case,d", CASES, ids=[f"{n}-{c}" for n, c, _ in CASES])
def test_user_scenario_files_for_other_plants(tmp_path, name, case, d):
    d = dict(d, case=case)
    if case == "known-b":
        d["known"] = {"B": d["plant"]["B"]}
    path = tmp_path / f"{name}.toml"
    path.write_text(to_toml(d))
    out = result_to_dict(run_scenario(load_scenario(str(path))))
    assert out["final_stage"] == "identified", out["stages"]
    for p in out["optimize"]:
        assert p["P_error_relative"] <= 1e-4
    assert out["identified"]["A_error_relative"] <= 1e-2
