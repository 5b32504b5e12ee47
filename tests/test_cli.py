"""The command line: a readable run, its JSON and figures, and one-line errors for bad input."""

import json
from pathlib import Path

import numpy as np
import pytest

from intuitive_control.cli import main
from intuitive_control.plants import HARRIER_A, HARRIER_B

from .conftest import HARRIER_AM, HARRIER_BM, scenario_dict, to_toml
from .test_figures import HARRIER_STAGES, svg_text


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
        "states: v [ft/s], p [deg/s], r [deg/s], phi [deg]; inputs: ",  # from the file
    ):
        assert needle in text
    d = json.loads(out_json.read_text())
    assert d["identified"]["A_error"] < 1e-3
    for name in ("states", "inputs", "P_error_phase1", "P_error_phase2"):
        for kind in ("png", "svg"):
            assert (tmp_path / "fig" / f"{name}.{kind}").stat().st_size > 10_000
            assert f"wrote {tmp_path / 'fig' / name}.{kind}" in text
    states = svg_text(tmp_path / "fig" / "states.svg")
    assert {"v [ft/s]", "phi [deg]", "time [s]", *HARRIER_STAGES} <= states
    series = np.load(tmp_path / "s.npz")
    rows = len(series["t"])
    assert series["x"].shape == series["y"].shape == (rows, 4)
    assert series["u"].shape == (rows, 2) and series["K"].shape == (rows, 2, 4)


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


#: The plant-free example spec for a rig owner.
EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "my-rig.toml"


def _spec_only(**changes):
    """The good scenario without its plant: a controller spec for a real plant."""
    d = _good()
    del d["plant"]
    d["states"] = {"names": ["v", "p", "r", "phi"], "units": ["ft/s", "deg/s", "deg/s", "deg"]}
    d["inputs"] = {"names": ["aileron", "rudder"], "limits": [[-1.0, 1.0], [-5.0, 5.0]]}
    d.update(changes)
    return d


def test_check_prints_what_the_controller_is_told(tmp_path, capsys):
    path = tmp_path / "rig.toml"
    path.write_text(to_toml(_spec_only()))
    assert main(["check", str(path)]) == 0
    text = capsys.readouterr().out
    for needle in (
        "spec user (unknown-ab)",
        "n = 4 states, m = 2 inputs",
        "loop: 1000 Hz; solves inline (on the sampling path); input delay 0 (each input acts "
        "at once)",
        "states: v [ft/s], p [deg/s], r [deg/s], phi [deg]",
        "inputs: aileron, rudder",
        "known: nothing about the plant (A and B unknown)",
        "input limits: aileron in [-1, 1], rudder in [-5, 5]",
        "1: Q = 1 I, R = 1 I",
        "no simulated plant",
    ):
        assert needle in text, needle
    assert main(["check", "harrier-known-b"]) == 0
    text = capsys.readouterr().out
    assert "known: B (A unknown)" in text and "B = [-0.0199 0.0934; 14.307" in text
    assert "simulated plant: LinearPlant" in text and "never told to the controller" in text


def test_check_prints_the_loop_settings_of_the_file(tmp_path, capsys):
    path = tmp_path / "rig.toml"
    loop = {"sample_rate": 500.0, "solves": "deferred", "solve_delay": 0.05, "input_delay": 1}
    path.write_text(to_toml(_spec_only(loop=loop)))
    assert main(["check", str(path)]) == 0
    assert (
        "loop: 500 Hz; solves deferred (in a worker thread, each answer applied 0.05 s = 25 "
        "samples after the request); input delay 1 (each input is written at the next sample "
        "time)"
    ) in capsys.readouterr().out


def test_check_and_run_the_example_rig_spec(capsys):
    path = str(EXAMPLE)
    assert main(["check", path]) == 0
    text = capsys.readouterr().out
    assert "input limits: voltage [V] in [-10, 10]" in text
    assert (
        "loop: 500 Hz; solves process (in a worker process, each answer applied at the first "
        "sample after it is back); input delay 1 (each input is written at the next sample "
        "time)"
    ) in text
    assert main(["run", path]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "there is nothing to simulate" in err[0]
    assert f"build_controller(load_spec({path!r})).step(t, x)" in err[0]


@pytest.mark.parametrize("extra", [[], ["--t-final", "1"], ["--sample-rate", "500"]])
def test_run_of_a_plant_free_spec_is_refused_in_one_line(tmp_path, capsys, extra):
    path = tmp_path / "rig.toml"
    path.write_text(to_toml(_spec_only()))
    assert main(["run", str(path), *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("icf: error: ") and "nothing to simulate" in err[0]


BAD_SPECS = {
    "state-names": (lambda d: d["states"].update(names=["v"]), "states.names needs 4 entries"),
    "input-units": (lambda d: d["inputs"].update(units=[1, 2]), "inputs.units must be a list"),
    "limits-shape": (lambda d: d["inputs"].update(limits=[[-1.0, 1.0]]), "inputs.limits"),
    "limits-order": (
        lambda d: d["inputs"].update(limits=[[1.0, -1.0], [-5.0, 5.0]]),
        "inputs.limits: each row is [low, high] with low < high",
    ),
    "limits-zero": (
        lambda d: d["inputs"].update(limits=[[0.5, 1.0], [-5.0, 5.0]]),
        "inputs.limits must hold u = 0",
    ),
    "r-size": (lambda d: d["reference"].update(r=[1.0]), "reference.r needs 2 entries"),
    "r-steps": (
        lambda d: d["reference"].update(r_steps=[[2.0, 0.0, 0.0], [1.0, 0.0, 0.0]]),
        "reference.r_steps: the times",
    ),
    "r-steps-shape": (lambda d: d["reference"].update(r_steps=[[1.0, 0.0]]), "reference.r_steps"),
    "known-B-unknown-ab": (lambda d: d.update(known={"B": HARRIER_B.tolist()}), "known.B belongs"),
    "known-alpha": (lambda d: d.update(known={"alpha": 0.1}), "known.alpha belongs"),
    "known-key": (lambda d: d.update(known={"A": 1.0}), r"unknown key(s) in [known]"),
    "known-b-without-B": (lambda d: d.update(case="known-b"), "needs [known] B"),
    "lipschitz-without-alpha": (lambda d: d.update(case="lipschitz"), "needs [known] alpha"),
    "no-Bm": (lambda d: d["reference"].pop("Bm"), "needs [reference] Bm"),
    "t-final": (lambda d: d.update(t_final=3.0), "t_final needs a [plant]"),
    "t-max": (lambda d: d.update(simulation={"t_max": 3.0}), "simulation.t_max needs a [plant]"),
    "measurement": (lambda d: d.update(measurement={"noise": 0.1}), "measurement needs a"),
    "rigid-body-size": (lambda d: d.update(case="rigid-body"), "3 angular rates and 3 torques"),
    "loop-table": (lambda d: d.update(loop=3), "[loop] must be a table"),
    "loop-key": (lambda d: d.update(loop={"rate": 100.0}), "unknown key(s) in [loop]: rate"),
    "loop-solves": (
        lambda d: d.update(loop={"solves": "fast"}),
        "loop.solves must be one of inline, deferred, background, process, got 'fast'",
    ),
    "loop-delay": (lambda d: d.update(loop={"input_delay": 2}), "loop.input_delay must be <= 1"),
    "loop-delay-half": (
        lambda d: d.update(loop={"input_delay": 0.5}),
        "loop.input_delay must be a whole number",
    ),
    "loop-rate": (lambda d: d.update(loop={"sample_rate": 0.0}), "loop.sample_rate must be > 0"),
    "loop-rate-high": (
        lambda d: d.update(loop={"sample_rate": 1e9}),
        "loop.sample_rate must be <= 1e+07",
    ),
    "loop-solve-delay-inline": (
        lambda d: d.update(loop={"solve_delay": 0.05}),
        "loop.solve_delay belongs to solves = \"deferred\", not 'inline'",
    ),
    "loop-solve-delay-short": (
        lambda d: d.update(loop={"solves": "deferred", "solve_delay": 1e-4}),
        "loop.solve_delay = 0.0001 s is shorter than one sample (0.001 s at 1000 Hz)",
    ),
    "loop-rate-twice": (
        lambda d: d.update(loop={"sample_rate": 500.0}, simulation={"sample_rate": 250.0}),
        "loop.sample_rate = 500 and simulation.sample_rate = 250 disagree",
    ),
    "entry-too-large": (
        lambda d: d["reference"]["Bm"][0].__setitem__(1, 1.7976931348623157e308),
        "reference.Bm has an entry of 1.798e+308; entries of at most 1e+15 in magnitude",
    ),
}


@pytest.mark.parametrize("key", list(BAD_SPECS))
def test_bad_plant_free_spec_gives_one_line_error_naming_the_key(tmp_path, capsys, key):
    mutate, needle = BAD_SPECS[key]
    d = _spec_only()
    mutate(d)
    path = tmp_path / f"{key}.toml"
    path.write_text(to_toml(d))
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"icf: error: {path}: ") and needle in err, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_help_names_check(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    assert "check" in out and "what the controller is told" in out
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    assert "no [plant] to simulate" in capsys.readouterr().out


def _blas_threads():
    from threadpoolctl import threadpool_info

    return [info["num_threads"] for info in threadpool_info() if info["user_api"] == "blas"]


@pytest.mark.parametrize("told", [None, "2"])
def test_a_command_runs_its_linear_algebra_on_one_thread_unless_told(monkeypatch, told):
    import importlib

    from intuitive_control.method.worker import BLAS_THREAD_VARIABLES

    cli = importlib.import_module("intuitive_control.cli.main")
    for variable in BLAS_THREAD_VARIABLES:
        monkeypatch.delenv(variable, raising=False)
    if told is not None:
        monkeypatch.setenv("OPENBLAS_NUM_THREADS", told)
    before = _blas_threads()
    seen = []
    monkeypatch.setattr(cli, "cmd_list", lambda args: seen.append(_blas_threads()) or 0)
    assert cli.main(["list"]) == 0
    assert seen == [[1] * len(before) if told is None else before]
    assert _blas_threads() == before  # the limit ends with the command
