"""The command line: a readable run, its JSON and figures, and one-line errors for bad input."""

import json

import numpy as np
import pytest

from intuitive_control.cli import main
from intuitive_control.plants import HARRIER_A, HARRIER_B

from .conftest import HARRIER_AM, HARRIER_BM, scenario_dict, to_toml


def test_run_builtin_prints_summary_and_writes_json_and_plots(tmp_path, capsys):
    out_json = tmp_path / "r.json"
    rc = main(
        [
            "run",
            "harrier-unknown-ab",
            "--json",
            str(out_json),
            "--plot",
            str(tmp_path / "fig"),
            "--series",
            str(tmp_path / "s.npz"),
        ]
    )
    text = capsys.readouterr().out
    assert rc == 0
    for needle in (
        "stages:",
        "stabilizing gain",
        "phase 1",
        "phase 2",
        "A_hat",
        "B_hat",
        "||A_hat - A||_F",
        "final stage: identified",
    ):
        assert needle in text
    d = json.loads(out_json.read_text())
    assert d["identified"]["A_error"] < 1e-3
    for name in ("states.png", "inputs.png", "P_error_phase1.png", "P_error_phase2.png"):
        assert (tmp_path / "fig" / name).stat().st_size > 10_000
    series = np.load(tmp_path / "s.npz")
    assert series["x"].shape[1] == 4 and len(series["t"]) == len(series["u"])


def _good():
    return scenario_dict("user", HARRIER_A, HARRIER_B, [0, 0, 0, 2.0], HARRIER_AM, Bm=HARRIER_BM)


def _bad(mutate):
    d = _good()
    mutate(d)
    return d


BAD = {
    "wrong-shape": (lambda d: d["plant"].update(B=[[1.0, 0.0], [0.0, 1.0]]), "rows"),
    "nan": (lambda d: d["plant"].update(A=[[float("nan")] * 4] * 4), "NaN"),
    "non-hurwitz-Am": (lambda d: d["reference"].update(Am=np.eye(4).tolist()), "Hurwitz"),
    "Q-not-psd": (
        lambda d: d["weights"][0].update(Q=[-1.0, 1.0, 1.0, 1.0]),
        "positive semidefinite",
    ),
    "R-not-pd": (lambda d: d["weights"][0].update(R=[[1.0, 0.0], [0.0, 0.0]]), "positive definite"),
    "unstabilizable": (
        lambda d: d["plant"].update(
            A=np.diag([1.0, -1.0, -1.0, -1.0]).tolist(),
            B=[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.0, 0.0]],
        ),
        "not stabilizable",
    ),
    "bad-case": (lambda d: d.update(case="unknown"), "case must be"),
    "x0-size": (lambda d: d["plant"].update(x0=[1.0, 2.0]), "x0"),
}


@pytest.mark.parametrize("key", list(BAD))
def test_bad_scenario_file_gives_one_line_error(tmp_path, capsys, key):
    mutate, needle = BAD[key]
    path = tmp_path / f"{key}.toml"
    path.write_text(to_toml(_bad(mutate)))
    rc = main(["run", str(path)])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith("icf: error:") and needle in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


@pytest.mark.parametrize(
    "args,needle",
    [
        (["run", "no/such/file.toml"], "not found"),
        (["run", "no-such-scenario"], "unknown scenario"),
    ],
)
def test_missing_file_and_unknown_name(capsys, args, needle):
    assert main(args) == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1


def test_invalid_toml(tmp_path, capsys):
    path = tmp_path / "broken.toml"
    path.write_text("name = [unclosed\n")
    assert main(["run", str(path)]) == 2
    assert "not valid TOML" in capsys.readouterr().err


def test_list(capsys):
    assert main(["list"]) == 0
    assert "harrier-unknown-ab" in capsys.readouterr().out


def test_reach_from_a_saved_result(tmp_path, capsys):
    pytest.importorskip("hj_reachability", reason="HJ reach tubes need the reach extra")
    run_json = tmp_path / "run.json"
    assert main(["run", "harrier-unknown-ab", "-q", "--json", str(run_json)]) == 0
    out = tmp_path / "reach.json"
    rc = main(
        [
            "reach",
            str(run_json),
            "--grid",
            "11",
            "-q",
            "--json",
            str(out),
            "--plot",
            str(tmp_path / "fig"),
        ]
    )
    assert rc == 0
    d = json.loads(out.read_text())
    for key in (
        "volume_true",
        "volume_identified",
        "volume_difference_percent",
        "exact_volume_true",
        "hj_error_percent",
        "grid",
        "wall_seconds",
    ):
        assert key in d
    assert abs(d["volume_difference_percent"]) < 0.2  # seed: 0.2 %
    assert (tmp_path / "fig" / "reach_projection.png").stat().st_size > 10_000


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--horizon", "-1"], "horizon"),
        (["--radius", "0"], "radius"),
        (["--u-lo", "1", "0", "--u-hi", "0", "1"], "u_lo"),
    ],
)
def test_reach_bad_input(tmp_path, capsys, args, needle):
    run_json = tmp_path / "run.json"
    assert main(["run", "harrier-unknown-ab", "-q", "--json", str(run_json)]) == 0
    capsys.readouterr()
    assert main(["reach", str(run_json), "-q", *args]) == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1
