"""Monte Carlo sweeps: spec validation and limits, seeds, the SQLite store, resume after a
kill, spawned workers, summaries and figures drawn from the stored series."""

from __future__ import annotations

import argparse
import copy
import io
import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
import types
import zipfile
from importlib import resources

import numpy as np
import pytest

from intuitive_control import sweep
from intuitive_control.checks import ConfigError
from intuitive_control.cli.sweep import add_sweep_parser
from intuitive_control.evaluation.truth import stabilizes, true_gain, true_P

from .test_figures import both, svg_text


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
        ({"colour": "red"}, r"unknown key\(s\) in \[top level\]: colour"),
        (
            {"settings": [{"label": "a", "N": 10, "Ts": 0.01, "M": 3}]},
            r"unknown key\(s\) in \[settings 1\]: M",
        ),
        ({"settings": [{"label": "a", "N": 0, "Ts": 0.01}]}, "settings 1.N must be >= 1, got 0"),
        ({"settings": [{"label": "a", "N": -5, "Ts": 0.01}]}, "settings 1.N must be >= 1"),
        ({"settings": [{"label": "a", "N": 2.5, "Ts": 0.01}]}, "settings 1.N must be a whole"),
        ({"settings": [{"label": "a", "N": "9", "Ts": 0.01}]}, "settings 1.N must be a number"),
        ({"settings": [{"label": "a", "N": 10, "Ts": 0.0}]}, "settings 1.Ts must be > 0"),
        ({"settings": [{"label": "a", "N": 10, "Ts": -0.01}]}, "settings 1.Ts must be > 0"),
        ({"settings": [{"label": " ", "N": 10, "Ts": 0.01}]}, "settings 1.label must not be"),
        ({"settings": [{"label": "a", "N": 10}]}, "settings 1 needs 'Ts'"),
        ({"settings": [{"label": "a", "N": 10, "Ts": 0.0015}]}, "whole number of samples"),
        (
            {"settings": [{"label": "a", "N": 1, "Ts": 0.01}, {"label": "a", "N": 2, "Ts": 0.01}]},
            "labels must be unique",
        ),
        ({"settings": []}, "at least one"),
        ({"scenario": "no-such-scenario"}, "unknown base scenario 'no-such-scenario'"),
        ({"scenario": "missing/base.toml"}, "base scenario file not found"),
        ({"runs": 0}, "runs must be >= 1, got 0"),
        ({"seed": -1}, "seed must be >= 0"),
        ({"name": 3}, "name must be a string"),
        ({"randomize": "excitation.seed"}, "randomize must be a list"),
        ({"overrides": {"optimize": {"windw": 0.1}}}, r"unknown key\(s\) in \[optimize\]"),
        ({"randomize": ["plant.nosie.seed"]}, r"unknown key\(s\) in \[plant\]"),
    ],
)
def test_bad_specs_get_a_clear_config_error(change, message):
    with pytest.raises(ConfigError, match=message):
        sweep.parse_spec(small_spec(**change), source="bad.toml")


def _settings(count: int) -> list[dict]:
    return [{"label": f"s{i}", "N": 10, "Ts": 0.01} for i in range(count)]


@pytest.mark.parametrize(
    "change, message, parses_scenarios",
    [
        ({"runs": 1e9}, r"runs must be <= 100000, got 1e\+09", False),
        ({"runs": 2.0**70}, r"runs must be <= 100000", False),
        ({"settings": _settings(sweep.MAX_SETTINGS + 1)}, "1001 tables; at most 1000", False),
        ({"runs": 200, "settings": _settings(501)}, "100200 runs; at most 100000", False),
        ({"randomize": [f"k{i}" for i in range(65)]}, "65 keys; at most 64", False),
        (
            {"settings": [{"label": "a", "N": 1e300, "Ts": 0.01}]},
            r"settings 1.N must be <= 1e\+09, got 1e\+300",
            False,
        ),
        ({"settings": [{"label": "a", "N": 10, "Ts": 1e-300}]}, "1e-300 s", True),
        # 1e5 runs of up to 120 s at 1000 Hz: 1.2e10 samples
        ({"runs": 50_000}, r"up to 1.2e\+10 samples; at most 1e\+09", True),
    ],
)
def test_sweeps_too_large_are_refused_before_anything_is_allocated(
    change, message, parses_scenarios, monkeypatch
):
    if not parses_scenarios:  # refused before any scenario of a setting is even parsed

        def no_parse(*args, **kwargs):
            raise AssertionError("parsed a scenario")

        monkeypatch.setattr("intuitive_control.config.scenario.parse_scenario", no_parse)
    start = time.perf_counter()
    with pytest.raises(ConfigError, match=message) as info:
        sweep.parse_spec(small_spec(**change), source="big.toml")
    assert time.perf_counter() - start < 2.0
    assert "\n" not in str(info.value) and str(info.value).startswith("sweep big.toml: ")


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
    keys = ["excitation.seed", "plant.noise.seed"]
    spec = sweep.parse_spec(small_spec(randomize=keys))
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
    more = {t.run_id for t in sweep.plan_runs(sweep.parse_spec(small_spec(randomize=keys, runs=3)))}
    assert {t.run_id for t in tasks} < more and len(more) == 6
    other = sweep.parse_spec(small_spec(seed=8))
    assert {t.run_id for t in sweep.plan_runs(other)}.isdisjoint(t.run_id for t in tasks)
    assert len({t.run_id for t in tasks}) == 4


# ----------------------------------------------------------------------------- store
def test_store_round_trip(tmp_path):
    assert sweep.read_records(tmp_path / "none") == [] and not (tmp_path / "none").exists()
    sim = types.SimpleNamespace(
        t=np.arange(5) * 0.01,
        x=np.random.default_rng(0).normal(size=(5, 3)),
        u=np.ones((5, 1)),
        stage=np.array(["stabilize"] * 3 + ["optimize"] * 2),
        y=np.zeros((5, 2)),
    )
    ok = {"run_id": "a1", "setting_index": 0, "repeat": 0, "status": "ok", "result": {"K": [1]}}
    bad = {"run_id": "b2", "setting_index": 1, "repeat": 0, "status": "error", "result": None}
    with sweep.ResultStore(tmp_path) as store:
        assert store.path == tmp_path / sweep.RESULTS_FILE == tmp_path / "results.sqlite"
        store.add(ok, sweep.pack_series(sim))
        store.add(bad)
        store.add({**ok, "status": "changed"})  # a run already stored is kept as it was
        assert store.run_ids() == {"a1", "b2"}
    assert sweep.read_records(tmp_path) == [ok, bad]
    assert sweep.read_records(tmp_path, {"b2"}) == [bad]
    series = sweep.read_series(tmp_path, "a1")
    for key in ("t", "x", "u", "stage", "y"):
        np.testing.assert_array_equal(series[key], getattr(sim, key))
    assert sweep.read_series(tmp_path, "b2") is None and sweep.read_series(tmp_path, "c") is None
    with sqlite3.connect(tmp_path / sweep.RESULTS_FILE) as db:
        assert db.execute("PRAGMA journal_mode").fetchone() == ("wal",)
        assert db.execute("SELECT status FROM runs WHERE run_id = 'a1'").fetchone() == ("ok",)
    with pytest.raises(ValueError):  # NaN is not JSON: refused, nothing written
        with sweep.ResultStore(tmp_path) as store:
            store.add({**ok, "run_id": "n", "result": float("nan")})
    assert len(sweep.read_records(tmp_path)) == 2


def test_series_that_do_not_compress_are_stored_as_they_are():
    """Noise-like series (a noisy run's states and inputs) are stored, regular ones (times,
    stages, zeros) deflated; all read back exactly, and the stored ones barely grow the file."""
    rng = np.random.default_rng(np.random.SeedSequence(23))
    k = 20000
    sim = types.SimpleNamespace(
        t=np.arange(k) * 1e-3,
        x=rng.normal(size=(k, 4)),
        u=rng.normal(size=(k, 1)),
        stage=np.array(["stabilize"] * (k // 2) + ["optimize"] * (k // 2)),
        y=np.zeros((k, 2)),
    )
    packed = sweep.pack_series(sim)
    kinds = {i.filename: i.compress_type for i in zipfile.ZipFile(io.BytesIO(packed)).infolist()}
    stored, deflated = zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED
    assert kinds == {
        "t.npy": deflated, "x.npy": stored, "u.npy": stored,
        "stage.npy": deflated, "y.npy": deflated,
    }  # fmt: skip
    with np.load(io.BytesIO(packed), allow_pickle=False) as data:
        for key in ("t", "x", "u", "stage", "y"):
            assert data[key].dtype == getattr(sim, key).dtype
            np.testing.assert_array_equal(data[key], getattr(sim, key))
    noise = sim.x.nbytes + sim.u.nbytes
    assert noise < len(packed) < 1.08 * noise  # the others add 7 % (the times' 28 %)


# ----------------------------------------------------------------------------- running
@pytest.fixture(scope="module")
def reference_run(tmp_path_factory):
    """The small sweep run once, uninterrupted, on the default (spawned) process pool."""
    spec = sweep.parse_spec(small_spec())
    out = tmp_path_factory.mktemp("reference")
    with sweep.make_executor(workers=2) as pool:
        result = sweep.run_sweep(spec, out, executor=pool, progress=False)
    return spec, out, result


def test_uninterrupted_run(reference_run):
    spec, out, result = reference_run
    assert result.ran == 4 and result.skipped == 0 and result.lost == 0
    assert [r["status"] for r in result.records] == ["ok"] * 4
    with sqlite3.connect(out / sweep.RESULTS_FILE) as db:
        assert db.execute("SELECT COUNT(*) FROM runs WHERE series IS NOT NULL").fetchone() == (4,)
    # every run learned something close to the truth (the ideal rig)
    for r in result.records:
        K = np.array(r["result"]["optimize"][0]["K"])
        np.testing.assert_allclose(K.ravel(), [70.7107, 28.8699], rtol=1e-2)
    # a rerun finds everything on disk
    again = sweep.run_sweep(spec, out, progress=False, log=lambda m: None)
    assert again.ran == 0 and again.skipped == 4
    assert learned(again.records) == learned(result.records)


def _imported(name: str) -> bool:
    """Whether module ``name`` is loaded in the calling process."""
    return name in sys.modules


def test_pool_workers_are_spawned_not_forked(monkeypatch):
    # a forked worker would inherit every module of the parent (JAX's threads included)
    monkeypatch.setitem(sys.modules, "only_in_the_parent", types.ModuleType("only_in_the_parent"))
    assert sweep.START_METHOD == "spawn"
    with sweep.make_executor(workers=1) as pool:
        assert pool.submit(_imported, "only_in_the_parent").result() is False
        assert pool.submit(_imported, "intuitive_control.sweep").result() is True
    with pytest.raises(ConfigError, match="workers must be >= 1"):
        with sweep.make_executor(workers=0):
            pass


def test_pool_workers_run_single_threaded_numerics(monkeypatch):
    # a BLAS thread per core in every worker spins on the cores the other workers hold
    monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
    monkeypatch.setenv("OMP_NUM_THREADS", "3")  # the user's choice is kept
    with sweep.make_executor(workers=1) as pool:
        assert pool.submit(os.getenv, "OPENBLAS_NUM_THREADS").result() == "1"
        assert pool.submit(os.getenv, "OMP_NUM_THREADS").result() == "3"
    assert "OPENBLAS_NUM_THREADS" not in os.environ  # the parent's environment is restored


# Runs the sweep on one thread and kills its own process (SIGKILL, no cleanup) in the middle of
# writing the third run's row: between the INSERT's first and last step inside SQLite.
_KILLED_SWEEP = r"""
import json, os, signal, sys
from concurrent.futures import ThreadPoolExecutor
from intuitive_control import sweep
from intuitive_control.sweep import store

original = store.ResultStore.add

def add(self, record, series=None):
    if len(self.run_ids()) == 2:
        inserting = []
        self._conn.set_trace_callback(lambda sql: inserting.append(sql.startswith("INSERT")))
        self._conn.set_progress_handler(
            lambda: inserting[-1:] == [True] and os.kill(os.getpid(), signal.SIGKILL), 1
        )
    original(self, record, series)

store.ResultStore.add = add
spec = sweep.parse_spec(json.loads(sys.argv[1]))
with ThreadPoolExecutor(1) as pool:
    sweep.run_sweep(spec, sys.argv[2], executor=pool, progress=False)
"""


def test_killed_sweep_resumes_with_identical_numbers(reference_run, tmp_path):
    spec, _, reference = reference_run
    out = tmp_path / "killed"
    proc = subprocess.run(
        [sys.executable, "-c", _KILLED_SWEEP, json.dumps(small_spec()), str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    with sqlite3.connect(out / sweep.RESULTS_FILE) as db:
        assert db.execute("PRAGMA integrity_check").fetchone() == ("ok",)
    first = sweep.read_records(out)
    assert len(first) == 2 and all(r["status"] == "ok" for r in first)
    messages = []
    resumed = sweep.run_sweep(spec, out, workers=2, progress=False, log=messages.append)
    assert resumed.skipped == 2 and resumed.ran == 2 and resumed.lost == 0
    assert any("2 of 4 runs already in" in m and "results.sqlite" in m for m in messages)
    assert sweep.read_records(out)[:2] == first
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
    bar = sweep.Progress(4, 1, "demo")
    bar.update()
    bar.close()
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith("demo: 1/4 runs") and "ETA ?" in err[0]
    assert err[1].startswith("demo: 2/4 runs") and "ETA" in err[1] and "?" not in err[1]


def test_progress_bar_with_tqdm(monkeypatch, capsys):
    calls = []

    class Bar:
        def __init__(self, **kwargs):
            calls.append(("open", kwargs["total"], kwargs["initial"], kwargs["desc"]))

        def update(self, n):
            calls.append(("update", n))

        def close(self):
            calls.append(("close",))

    monkeypatch.setitem(sys.modules, "tqdm", types.SimpleNamespace(tqdm=Bar))
    bar = sweep.Progress(4, 1, "demo")
    bar.update()
    bar.close()
    assert calls == [("open", 4, 1, "demo"), ("update", 1), ("close",)]
    assert capsys.readouterr().err == ""


def test_failed_runs_are_recorded_not_retried(monkeypatch, tmp_path):
    spec = sweep.parse_spec(small_spec(runs=3, settings=[{"label": "x", "N": 10, "Ts": 0.01}]))

    def broken(scenario, **options):
        raise FloatingPointError("the simulation diverged at t = 1.000 s")

    monkeypatch.setattr("intuitive_control.experiments.run.run_scenario", broken)

    class Stop(Exception):
        pass

    def stop_after_one(record, done, total):
        if done == 1:
            raise Stop

    # an exception of the hook stops the sweep after the record it was given is on disk
    with pytest.raises(Stop):
        sweep.run_sweep(spec, tmp_path, executor=_InProcess(), on_record=stop_after_one)
    assert len(sweep.read_records(tmp_path)) == 1
    result = sweep.run_sweep(
        spec, tmp_path, executor=_InProcess(), progress=False, log=lambda m: None
    )
    assert result.ran == 2 and result.skipped == 1
    assert [r["status"] for r in result.records] == ["error"] * 3
    assert "diverged" in result.records[0]["error"]
    assert sweep.read_series(tmp_path, result.records[0]["run_id"]) is None
    again = sweep.run_sweep(
        spec, tmp_path, executor=_InProcess(), progress=False, log=lambda m: None
    )
    assert again.ran == 0
    summary = sweep.summarize(spec, again.records)
    assert summary["settings"][0]["errors"] == 3 and summary["settings"][0]["completed"] == 0
    # without a finished run there is no history to draw, and nothing is rerun
    paths = sweep.write_sweep_plots(spec, summary, tmp_path, tmp_path / "figs")
    assert [p.name for p in paths] == both("K_scatter")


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
    truth = data["truth"]
    assert truth["alpha"] == 0.0
    np.testing.assert_allclose(np.ravel(truth["phases"][0]["K"]), [70.7107, 28.8699], atol=1e-3)
    # the truth is evaluation.truth's: P* of (A + alpha I, B) and K* = R^-1 B' P*
    for phase in truth["phases"]:
        P = true_P(truth["A"], truth["B"], phase["Q"], phase["R"], alpha=truth["alpha"])
        np.testing.assert_allclose(phase["P"], P, rtol=1e-12)
        np.testing.assert_allclose(phase["K"], true_gain(truth["B"], phase["R"], P), rtol=1e-12)
    md = sweep.summary_markdown(summary)
    assert "| short windows | 100 | 0.01 | 2/2 | 2 |" in md and "long windows" in md
    # every run's outcome is counted, and the counts add up to the runs
    for index, s in enumerate(summary["settings"]):
        outcomes = [r["result"]["outcome"] for r in result.records if r["setting_index"] == index]
        assert sum(s["outcomes"].values()) == len(outcomes) == 2
        assert all(s["outcomes"][o] == outcomes.count(o) for o in s["outcomes"])
    assert "| identified | unverified | incomplete | failed |" in md


def test_summary_stability_uses_the_scenarios_alpha():
    spec = sweep.parse_spec(
        {
            "name": "lipschitz",
            "scenario": "harrier-lipschitz",
            "runs": 2,
            "seed": 0,
            # a given N: the reference model need not search for the largest one (seconds)
            "overrides": {"reference": {"N": np.diag([0.01] * 4).tolist()}},
            "settings": [{"label": "a", "N": 10, "Ts": 0.01}],
        }
    )
    truth = sweep.summarize(spec, [])["truth"]
    assert truth["alpha"] == 0.01
    A, B = np.array(truth["A"]), np.array(truth["B"])
    # s K* with the slowest pole at -0.005: stabilizes A - B K, not A + 0.01 I - B K
    K_true = np.array(truth["phases"][0]["K"])
    lo, hi = 0.0, 1.0  # A is unstable; K* stabilizes A + 0.01 I
    for _ in range(60):
        mid = (lo + hi) / 2
        slowest = np.linalg.eigvals(A - mid * B @ K_true).real.max()
        lo, hi = (mid, hi) if slowest > -0.005 else (lo, mid)
    slow = hi * K_true
    assert stabilizes(A, B, slow) and not stabilizes(A, B, slow, alpha=0.01)
    records = [
        {
            "run_id": str(i),
            "setting_index": 0,
            "status": "ok",
            "result": {
                "optimize": [{"phase": 1, "K": np.asarray(K).tolist(), "P": P}],
                "stages": [],
            },
        }
        for i, (K, P) in enumerate(
            [(slow, truth["phases"][0]["P"]), (truth["phases"][0]["K"], truth["phases"][0]["P"])]
        )
    ]
    entry = sweep.summarize(spec, records)["settings"][0]
    assert entry["completed"] == 2 and entry["stabilizing"] == 1
    np.testing.assert_allclose(entry["K_mean"], truth["phases"][0]["K"], rtol=1e-12)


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


def test_series_are_stored_and_figures_never_rerun(reference_run, tmp_path, monkeypatch):
    spec, out, result = reference_run
    for r in result.records:
        series = sweep.read_series(out, r["run_id"])
        rows = len(series["t"])
        assert series["x"].shape == (rows, 4) and series["y"].shape == (rows, 2)
        assert series["u"].shape == (rows, 1) and series["stage"].shape == (rows,)
        assert series["t"][-1] == pytest.approx(r["result"]["t_end"], abs=1e-12)
        assert rows == round(r["result"]["t_end"] * r["result"]["sample_rate"]) + 1
        assert series["stage"][-1] == r["result"]["final_stage"] == "identified"

    def no_rerun(scenario):
        raise AssertionError("the figures reran a run")

    monkeypatch.setattr("intuitive_control.experiments.run.run_scenario", no_rerun)
    summary = sweep.summarize(spec, result.records)
    paths = sweep.write_sweep_plots(spec, summary, out, tmp_path)
    assert sorted(p.name for p in paths) == both("K_scatter", "inputs", "states")
    assert all(p.stat().st_size > 1000 for p in paths)
    states = svg_text(tmp_path / "states.svg")
    assert {"pitch [rad]", "pitch rate [rad/s]", "time [s]", "phase 1", "identified"} <= states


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
    out = tmp_path / "out"
    argv = ["sweep", str(spec_path), "--runs", "1", "--workers", "1", "--out", str(out), "-q"]
    argv += ["--json", str(tmp_path / "t.json"), "--plot", str(tmp_path / "figs")]
    args = parser.parse_args(argv)
    assert args.func(args) == 0
    printed = capsys.readouterr().out
    assert "| only | 40 | 0.01 | 1/1 | 1 |" in printed
    assert f"1 of 1 runs in {out / 'results.sqlite'} (1 run now, 0 already there)" in printed
    assert f"wrote {tmp_path / 'figs' / 'states.png'}" in printed
    data = json.loads((tmp_path / "t.json").read_text())
    assert data["settings"][0]["runs"] == 1
    with pytest.raises(SystemExit):
        parser.parse_args(["sweep", str(spec_path), "--runs", "0"])


def test_summary_counts_returns_to_stabilizing_not_notes():
    spec = sweep.parse_spec(
        {
            "name": "restarts",
            "scenario": "harrier-unknown-ab",
            "runs": 1,
            "seed": 0,
            "settings": [{"label": "a", "N": 10, "Ts": 0.01}],
        }
    )

    def stage(t, name, changed, phase=None):
        return {"t": t, "stage": name, "phase": phase, "reason": "", "changed": changed}

    stages = [
        stage(0.0, "stabilize", True),
        stage(1.0, "stabilize", False),  # a refused certificate: a note, no restart
        stage(2.0, "optimize", True, 1),
        stage(3.0, "stabilize", True),  # back to stabilizing: one restart
        stage(3.5, "stabilize", False),
    ]
    record = {
        "run_id": "0",
        "setting_index": 0,
        "status": "ok",
        "result": {"optimize": [], "stages": stages},
    }
    assert sweep.summarize(spec, [record])["settings"][0]["restarts"] == 1
