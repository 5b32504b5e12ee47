"""Monte Carlo sweeps: spec validation, seeds, streaming and resume, executors, summaries."""

from __future__ import annotations

import argparse
import copy
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from importlib import resources

import numpy as np
import pytest

from intuitive_control import sweep
from intuitive_control.checks import ConfigError
from intuitive_control.cli.sweep import add_sweep_parser


def small_spec(**changes) -> dict:
    """Two settings x two runs of the ideal helicopter, a few seconds each."""
    data = {
        "name": "small",
        "scenario": "helicopter-ideal",
        "runs": 2,
        "seed": 7,
        "randomize": ["excitation.seed"],
        "overrides": {"stabilize": {"T": 1.0}},
        "settings": [
            {"label": "short windows", "N": 100, "Ts": 0.01},
            {"label": "long windows", "N": 50, "Ts": 0.02},
        ],
    }
    data.update(changes)
    return data


def learned(records) -> dict:
    """run_id -> every learned number of the run (no wall times)."""
    out = {}
    for r in records:
        res = r["result"]
        out[r["run_id"]] = (
            [(p["K"], p["P"], p["iterations"]) for p in res["optimize"]],
            res.get("identified", {}).get("A"),
            res.get("identified", {}).get("B"),
            r["seeds"],
        )
    return out


# ----------------------------------------------------------------------------- spec
def test_builtin_spec_is_table_8_1():
    assert "helicopter-sampling" in sweep.builtin_sweeps()
    spec = sweep.load_spec("helicopter-sampling")
    assert spec.runs == 10 and spec.base_source == "helicopter-pitch"
    assert [(s.N, s.Ts) for s in spec.settings] == [
        (2000, 0.01),
        (1000, 0.02),
        (4000, 0.005),
        (1000, 0.01),
        (3000, 0.01),
    ]
    assert set(spec.randomize) == {"excitation.seed", "plant.noise.seed"}
    assert sweep.load_spec("helicopter-sampling", runs=3).runs == 3


@pytest.mark.parametrize(
    "change, message",
    [
        ({"colour": "red"}, r"unknown key\(s\) at the top level: colour"),
        (
            {"settings": [{"label": "a", "N": 10, "Ts": 0.01, "M": 3}]},
            r"unknown key\(s\) in settings 1",
        ),
        ({"settings": [{"label": "a", "N": 0, "Ts": 0.01}]}, "N must be a whole number >= 1"),
        ({"settings": [{"label": "a", "N": -5, "Ts": 0.01}]}, "N must be a whole number >= 1"),
        ({"settings": [{"label": "a", "N": 2.5, "Ts": 0.01}]}, "N must be a whole number >= 1"),
        ({"settings": [{"label": "a", "N": 10, "Ts": 0.0}]}, "Ts must be a number > 0"),
        ({"settings": [{"label": "a", "N": 10, "Ts": -0.01}]}, "Ts must be a number > 0"),
        ({"settings": [{"label": "a", "N": 10}]}, "settings 1 needs 'Ts'"),
        ({"settings": [{"label": "a", "N": 10, "Ts": 0.0015}]}, "whole number of samples"),
        (
            {"settings": [{"label": "a", "N": 1, "Ts": 0.01}, {"label": "a", "N": 2, "Ts": 0.01}]},
            "labels must be unique",
        ),
        ({"settings": []}, "at least one"),
        ({"scenario": "no-such-scenario"}, "unknown base scenario 'no-such-scenario'"),
        ({"scenario": "missing/base.toml"}, "base scenario file not found"),
        ({"runs": 0}, "runs must be a whole number >= 1"),
        ({"seed": -1}, "seed must be a whole number >= 0"),
        ({"randomize": "excitation.seed"}, "randomize must be a list"),
        ({"overrides": {"optimize": {"windw": 0.1}}}, r"unknown key\(s\) in \[optimize\]"),
        ({"randomize": ["plant.nosie.seed"]}, r"unknown key\(s\) in \[plant\]"),
    ],
)
def test_bad_specs_get_a_clear_config_error(change, message):
    with pytest.raises(ConfigError, match=message):
        sweep.parse_spec(small_spec(**change), source="bad.toml")


def test_missing_required_key():
    data = small_spec()
    del data["scenario"]
    with pytest.raises(ConfigError, match="missing required key 'scenario'"):
        sweep.parse_spec(data)


def test_spec_file_paths(tmp_path):
    base = tmp_path / "base.toml"
    res = resources.files("intuitive_control.config") / "scenarios" / "helicopter-ideal.toml"
    base.write_text(res.read_text(encoding="utf-8"))
    spec_path = tmp_path / "spec.toml"
    spec_path.write_text(
        'name = "f"\nscenario = "base.toml"\nruns = 1\nseed = 1\n'
        '[[settings]]\nlabel = "x"\nN = 10\nTs = 0.01\n'
    )
    spec = sweep.load_spec(str(spec_path))
    assert spec.base_source == str(base)
    with pytest.raises(ConfigError, match="sweep spec file not found"):
        sweep.load_spec(str(tmp_path / "nope.toml"))
    with pytest.raises(ConfigError, match="unknown sweep"):
        sweep.load_spec("no-such-sweep")
    spec_path.write_text("name = [")
    with pytest.raises(ConfigError, match="not valid TOML"):
        sweep.load_spec(str(spec_path))


def test_seeds_and_plan():
    spec = sweep.parse_spec(small_spec(randomize=["excitation.seed", "plant.noise.seed"]))
    tasks = sweep.plan_runs(spec)
    assert len(tasks) == 4
    by = {(t.setting_index, t.repeat): t for t in tasks}
    # common random numbers: run r of every setting draws the same seeds; runs differ
    assert by[0, 0].seeds == by[1, 0].seeds != by[0, 1].seeds
    ex = dict(by[0, 0].seeds)
    assert ex["excitation.seed"] != ex["plant.noise.seed"]
    scen = json.loads(by[1, 1].scenario_json)
    assert scen["optimize"]["window"] == 0.02
    assert scen["optimize"]["min_windows"] == scen["optimize"]["max_windows"] == 50
    assert scen["excitation"]["seed"] == dict(by[1, 1].seeds)["excitation.seed"]
    assert scen["stabilize"]["T"] == 1.0
    # repeatable, and more runs keep the first runs as they were
    assert [t.run_id for t in sweep.plan_runs(spec)] == [t.run_id for t in tasks]
    more = {t.run_id for t in sweep.plan_runs(spec.with_runs(3))}
    assert {t.run_id for t in tasks} < more and len(more) == 6
    other = sweep.parse_spec(small_spec(seed=8))
    assert {t.run_id for t in sweep.plan_runs(other)}.isdisjoint(t.run_id for t in tasks)
    assert len({t.run_id for t in tasks}) == 4


# ----------------------------------------------------------------------------- running
@pytest.fixture(scope="module")
def reference_run(tmp_path_factory):
    """The small sweep run once, uninterrupted, on a process pool."""
    spec = sweep.parse_spec(small_spec())
    out = tmp_path_factory.mktemp("reference")
    with ProcessPoolExecutor(max_workers=2) as pool:
        result = sweep.run_sweep(spec, out, executor=pool, progress=False)
    return spec, out, result


def test_uninterrupted_run(reference_run):
    spec, out, result = reference_run
    assert result.ran == 4 and result.skipped == 0 and result.lost == 0
    assert [r["status"] for r in result.records] == ["ok"] * 4
    lines = (out / sweep.RESULTS_FILE).read_text().splitlines()
    assert len(lines) == 4
    # every run learned something close to the truth (the ideal rig)
    for r in result.records:
        K = np.array(r["result"]["optimize"][0]["K"])
        np.testing.assert_allclose(K.ravel(), [70.7107, 28.8699], rtol=1e-2)
    # a rerun finds everything on disk
    again = sweep.run_sweep(spec, out, progress=False, log=lambda m: None)
    assert again.ran == 0 and again.skipped == 4
    assert learned(again.records) == learned(result.records)


def test_interrupted_sweep_resumes_with_identical_numbers(reference_run, tmp_path):
    spec, _, reference = reference_run
    out = tmp_path / "interrupted"

    class Stop(Exception):
        pass

    def stop_after_two(record, done, total):
        if done == 2:
            raise Stop

    with pytest.raises(Stop):
        sweep.run_sweep(spec, out, workers=1, progress=False, on_record=stop_after_two)
    first = (out / sweep.RESULTS_FILE).read_text()
    assert len(first.splitlines()) == 2
    # a kill while writing leaves half a line: it is cut, not parsed
    with (out / sweep.RESULTS_FILE).open("a") as fh:
        fh.write('{"run_id": "half')
    messages = []
    resumed = sweep.run_sweep(spec, out, workers=2, progress=False, log=messages.append)
    assert resumed.skipped == 2 and resumed.ran == 2
    assert any("2 of 4 runs already" in m for m in messages)
    text = (out / sweep.RESULTS_FILE).read_text()
    assert text.startswith(first) and len(text.splitlines()) == 4
    assert learned(resumed.records) == learned(reference.records)


def test_dask_cluster_gives_the_same_numbers(reference_run, tmp_path):
    distributed = pytest.importorskip("distributed")
    spec, _, reference = reference_run
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None
    ) as cluster:
        with sweep.make_executor(scheduler=cluster.scheduler_address) as executor:
            result = sweep.run_sweep(spec, tmp_path / "dask", executor=executor, progress=False)
    assert result.ran == 4
    assert learned(result.records) == learned(reference.records)


def test_missing_dask_is_a_clear_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(ConfigError, match=r"pip install 'intuitive-control\[dask\]'"):
        with sweep.make_executor(scheduler="tcp://127.0.0.1:1"):
            pass


def test_plain_progress_line_without_tqdm(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "tqdm", None)
    bar = sweep.core._Progress(4, 1, "demo")
    bar.update()
    bar.close()
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith("demo: 1/4 runs") and "ETA ?" in err[0]
    assert err[1].startswith("demo: 2/4 runs") and "ETA" in err[1] and "?" not in err[1]


def test_failed_runs_are_recorded_not_retried(monkeypatch, tmp_path):
    spec = sweep.parse_spec(small_spec(runs=1, settings=[{"label": "x", "N": 10, "Ts": 0.01}]))

    def broken(scenario):
        raise FloatingPointError("the simulation diverged at t = 1.000 s")

    monkeypatch.setattr("intuitive_control.experiments.run.run_scenario", broken)
    result = sweep.run_sweep(spec, tmp_path, executor=_InProcess(), progress=False)
    assert result.records[0]["status"] == "error"
    assert "diverged" in result.records[0]["error"]
    again = sweep.run_sweep(
        spec, tmp_path, executor=_InProcess(), progress=False, log=lambda m: None
    )
    assert again.ran == 0
    summary = sweep.summarize(spec, again.records)
    assert summary["settings"][0]["errors"] == 1 and summary["settings"][0]["completed"] == 0


class _InProcess:
    """A minimal concurrent.futures executor running each call at submission."""

    def submit(self, fn, *args):
        from concurrent.futures import Future

        fut = Future()
        try:
            fut.set_result(fn(*args))
        except Exception as exc:  # pragma: no cover - run_task catches its own errors
            fut.set_exception(exc)
        return fut


# ----------------------------------------------------------------------------- output
def test_summary_statistics_and_json(reference_run, tmp_path):
    spec, _, result = reference_run
    summary = sweep.summarize(spec, result.records)
    assert [s["label"] for s in summary["settings"]] == ["short windows", "long windows"]
    for index, s in enumerate(summary["settings"]):
        Ks = [
            r["result"]["optimize"][0]["K"] for r in result.records if r["setting_index"] == index
        ]
        Ps = [
            r["result"]["optimize"][0]["P"] for r in result.records if r["setting_index"] == index
        ]
        np.testing.assert_allclose(s["K_mean"], np.mean(Ks, axis=0), rtol=1e-12)
        np.testing.assert_allclose(s["K_std"], np.std(Ks, axis=0, ddof=1), rtol=1e-9)
        np.testing.assert_allclose(s["P_mean"], np.mean(Ps, axis=0), rtol=1e-12)
        np.testing.assert_allclose(s["P_std"], np.std(Ps, axis=0, ddof=1), rtol=1e-9)
        assert s["N"] == spec.settings[index].N and s["Ts"] == spec.settings[index].Ts
        assert s["runs"] == 2 and s["completed"] == 2 and s["identified"] == 2
        assert s["stabilizing"] == 2 and s["errors"] == 0
    path = sweep.write_summary_json(summary, tmp_path / "s.json")
    data = json.loads(path.read_text())
    for s in data["settings"]:
        assert {"N", "Ts", "runs", "K_mean", "K_std", "P_mean", "P_std"} <= set(s)
    np.testing.assert_allclose(
        np.ravel(data["truth"]["phases"][0]["K"]), [70.7107, 28.8699], atol=1e-3
    )
    md = sweep.summary_markdown(summary)
    assert "| short windows | 100 | 0.01 | 2/2 | 2 |" in md and "long windows" in md


def test_summary_counts_gains_that_do_not_stabilize(reference_run):
    spec, _, result = reference_run
    records = copy.deepcopy(list(result.records))
    flipped = records[0]["result"]["optimize"][0]
    flipped["K"] = [[-flipped["K"][0][0], flipped["K"][0][1]]]  # the anti-stabilizing sign
    summary = sweep.summarize(spec, records)
    index = records[0]["setting_index"]
    first = summary["settings"][index]
    assert first["completed"] == 2 and first["stabilizing"] == 1
    same = [r for r in records if r["setting_index"] == index]
    kept = [r["result"]["optimize"][0]["K"] for r in same if r is not records[0]]
    every = [r["result"]["optimize"][0]["K"] for r in same]
    np.testing.assert_allclose(first["K_mean"], kept[0], rtol=1e-12)
    assert all(v is None for v in np.ravel(first["K_std"]))  # one run: no spread
    np.testing.assert_allclose(first["K_mean_all"], np.mean(every, axis=0), rtol=1e-12)


def test_figures(reference_run, tmp_path):
    spec, _, result = reference_run
    summary = sweep.summarize(spec, result.records)
    paths = sweep.write_sweep_plots(spec, summary, result.records, tmp_path)
    assert sorted(p.name for p in paths) == ["K_scatter.png", "inputs.png", "states.png"]
    assert all(p.stat().st_size > 1000 for p in paths)


def test_cli_subcommand(tmp_path, capsys):
    parser = argparse.ArgumentParser(prog="icf")
    sub = parser.add_subparsers(dest="command", required=True)
    add_sweep_parser(sub)
    spec_path = tmp_path / "tiny.toml"
    spec_path.write_text(
        'name = "tiny"\nscenario = "helicopter-ideal"\nruns = 3\nseed = 1\n'
        'randomize = ["excitation.seed"]\n[overrides]\nstabilize = { T = 1.0 }\n'
        '[[settings]]\nlabel = "only"\nN = 40\nTs = 0.01\n'
    )
    args = parser.parse_args(
        [
            "sweep",
            str(spec_path),
            "--runs",
            "1",
            "--workers",
            "1",
            "--out",
            str(tmp_path / "out"),
            "--json",
            str(tmp_path / "t.json"),
            "-q",
        ]
    )
    assert args.func(args) == 0
    printed = capsys.readouterr().out
    assert "| only | 40 | 0.01 | 1/1 | 1 |" in printed
    data = json.loads((tmp_path / "t.json").read_text())
    assert data["settings"][0]["runs"] == 1
    with pytest.raises(SystemExit):
        parser.parse_args(["sweep", str(spec_path), "--runs", "0"])
    with pytest.raises(ConfigError, match="workers must be >= 1"):
        with sweep.make_executor(workers=0):
            pass
