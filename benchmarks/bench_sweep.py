"""Wall time of ``icf sweep helicopter-sampling`` (seed Table 8.1), against the code before.

Runs one scenario (``icf run helicopter-pitch``) and the same sweep through the command line
with each of two versions of the package, one after the other, each in its own fresh output
directory and as a user would run them (``python -m intuitive_control.cli.main sweep SPEC
--runs R --workers W``, process start, imports and worker start-up included):

1. the baseline: the package's ``src`` at ``--baseline`` (a git revision, by default the
   commit before the last pass over the sweep's speed), extracted by ``git archive`` into a
   temporary directory;
2. this checkout's code.

Both draw the same seeds (run ``r`` of every setting, ``docs/helicopter.md``), so their
figures are comparable run by run. The tables give each one's wall time and CPU time (user
and system time of every process, the figure a machine shared with other jobs distorts least)
with their ratios to the baseline, the run's outcome, and the sweep's figures of Table 8.1
over all settings: runs identified, the largest
relative bias of the mean phase-1 ``K`` and ``P`` over the settings (against ``K_lqr1``,
``P_lqr1``), the largest spread of ``K`` relative to ``K_lqr1``, and the largest relative
Frobenius error of the mean identified ``A`` and ``B``.

Usage: ``python benchmarks/bench_sweep.py [--runs 10] [--workers 2] [--baseline REV]
[--spec helicopter-sampling]``; ``--baseline none`` times this checkout alone. ``--parts``
instead splits the CPU time of one run of ``--scenario`` as a sweep's worker runs it (in this
process, this checkout's code, one BLAS thread): timers of thread CPU time around the rig's
integration, its real-time loop (sensors, feedforward, noise), the controller's ``step()`` and,
within it, each stage, the recorders and the solves (certificates, phase conclusions with the
bootstrap, validation); the simulator's own loop is the rest of the run's CPU
time measured without timers (each part is net of its timers' own cost, calibrated on an empty
call, and of the timers nested in them). The full sweep
(10 runs per setting, 50 runs) took 301 s on two cores before; the ratios measured are in
docs/helicopter.md, "Sweep wall time".
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

#: The main branch before the third pass over the sweep's runs (issue 23, item 3); the first
#: pass started from ecd65c3, the second from d535e94.
BASELINE = "95405fd"


def _extract(rev: str, into: Path) -> Path:
    """The package source at ``rev``, extracted under ``into``."""
    archive = into / "src.tar"
    with open(archive, "wb") as out:
        subprocess.run(["git", "-C", str(ROOT), "archive", rev, "src"], stdout=out, check=True)
    with tarfile.open(archive) as tar:
        tar.extractall(into, filter="data")
    return into / "src"


def _timed(command: list, src: Path, work: Path) -> tuple[float, float]:
    """Wall time and CPU time (user + system, every process it started) of ``command`` run
    with the package at ``src``."""
    env = {**os.environ, "PYTHONPATH": str(src)}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(command, env=env, check=True, stdout=subprocess.DEVNULL, cwd=work)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def _run(src: Path, scenario: str, work: Path) -> tuple[float, float, dict]:
    """Wall and CPU time and the ``--json`` record of ``icf run scenario``."""
    record = work / "run.json"
    command = [sys.executable, "-m", "intuitive_control.cli.main", "run", scenario]
    wall, cpu = _timed(command + ["--json", str(record)], src, work)
    return wall, cpu, json.loads(record.read_text())


def _sweep(src: Path, spec: str, runs: int, workers: int, work: Path) -> tuple[float, float, dict]:
    """Wall and CPU time and the JSON summary of one sweep with the package at ``src``."""
    summary = work / "summary.json"
    command = [
        sys.executable,
        "-m",
        "intuitive_control.cli.main",
        "sweep",
        spec,
        "--runs",
        str(runs),
        "--workers",
        str(workers),
        "--quiet",
        "--out",
        str(work / "out"),
        "--json",
        str(summary),
    ]
    wall, cpu = _timed(command, src, work)
    return wall, cpu, json.loads(summary.read_text())


def _relative(mean, true) -> float:
    mean, true = np.asarray(mean, dtype=float), np.asarray(true, dtype=float)
    return float(np.linalg.norm(mean - true) / np.linalg.norm(true))


def figures(summary: dict) -> dict:
    """Table 8.1's figures over all settings (worst setting for each)."""
    truth = summary["truth"]
    K1, P1 = (np.array(truth["phases"][0][k]) for k in ("K", "P"))
    rows = summary["settings"]
    worst = {"identified": 0, "runs": 0, "K bias": 0.0, "P bias": 0.0, "K spread": 0.0}
    worst.update({"A error": 0.0, "B error": 0.0})
    for s in rows:
        worst["runs"] += s["runs"]
        worst["identified"] += s["outcomes"]["identified"]
        if s["K_mean"] is None:
            worst["K bias"] = worst["P bias"] = worst["K spread"] = np.inf
            continue
        worst["K bias"] = max(
            worst["K bias"], float(np.max(np.abs(np.array(s["K_mean"]) / K1 - 1)))
        )
        worst["P bias"] = max(
            worst["P bias"], float(np.max(np.abs(np.array(s["P_mean"]) / P1 - 1)))
        )
        std = np.array(s["K_std"], dtype=float)  # None (one run) reads as NaN
        if np.all(np.isfinite(std)):
            worst["K spread"] = max(worst["K spread"], float(np.max(std / np.abs(K1))))
        else:
            worst["K spread"] = np.nan
        for key in ("A", "B"):
            if s[f"{key}_mean"] is not None:
                err = _relative(s[f"{key}_mean"], truth[key])
                worst[f"{key} error"] = max(worst[f"{key} error"], err)
    return worst


def _timed_parts(scenario: str, repeat: int) -> list[tuple[str, float, int]]:
    """``(part, CPU seconds, calls)`` of one run of ``scenario``, the least over ``repeat``
    runs of each (see the module's ``--parts``)."""
    from time import thread_time_ns

    from intuitive_control.config.scenario import load_scenario
    from intuitive_control.experiments.record import result_to_dict
    from intuitive_control.experiments.run import run_scenario
    from intuitive_control.method import (
        conclude,
        controller,
        handoff,
        phases,
        recorder,
        sequence,
        solver,
        watch,
    )
    from intuitive_control.plants.helicopter import loop, rig
    from intuitive_control.sweep.store import pack_series

    spent: dict[str, list] = {}  # part: [ns, calls]

    def wrap(owner, name: str, part: str):
        inner = getattr(owner, name)
        tally = spent.setdefault(part, [0, 0])

        def timed(*args, **kwargs):
            start = thread_time_ns()
            try:
                return inner(*args, **kwargs)
            finally:
                tally[0] += thread_time_ns() - start
                tally[1] += 1

        setattr(owner, name, timed)
        return inner

    def cpu(fn):
        start = thread_time_ns()
        out = fn()
        return out, (thread_time_ns() - start) / 1e9

    def run():
        return run_scenario(load_scenario(scenario), gains=False)

    run()  # first-call costs (imports inside functions, caches) out of the way
    untimed = min(cpu(run)[1] for _ in range(repeat))

    class Empty:
        def call(self):
            return None

    wrap(Empty, "call", "calibration")
    empty = Empty()
    for _ in range(100_000):
        empty.call()
    cost = spent.pop("calibration")[0] / 100_000  # ns per timed call, timer included
    # Passes of parts whose per-sample timers are not nested in one another's (a timer inside
    # a timed part costs it more than the calibration says); the solves are a few calls.
    passes = [
        {
            "rig integration (advance)": (rig.FeedforwardPitchRig, "advance"),
            "rig loop (sensors, feedforward, noise)": (loop.RealTimeLoop, "__call__"),
            "controller step()": (controller.HybridController, "step"),
            "  of it, solves (inline)": (solver.Solver, "submit"),
            "    of them, hand-off certificates": (handoff.StabilizeStage, "_check"),
            "    of them, phase conclusions": (conclude, "_phase_conclusion"),
            "      of them, the bootstrap": (conclude, "bootstrap_errors"),
            "    of them, validation": (conclude, "_validation"),
        },
        {
            "  of it, stabilize stage": (sequence.StageSequence, "_stabilize_step"),
            "  of it, optimize stage": (phases.OptimizeStage, "step"),
            "  of it, validate stage": (sequence.StageSequence, "_validate_step"),
            "  of it, identified stage (watch)": (watch.WatchStage, "step"),
        },
        {"  of the stages, the recorders' add": (recorder.WindowRecorder, "add")},
    ]
    least: dict[str, tuple[float, int]] = {}
    for timed_parts in passes:
        kept = [
            (owner, name, wrap(owner, name, part)) for part, (owner, name) in timed_parts.items()
        ]
        for _ in range(repeat):
            for tally in spent.values():
                tally[:] = [0, 0]
            result, _ = cpu(run)
            for p, (ns, n) in spent.items():
                net = max(ns - cost * n, 0.0) / 1e9
                least[p] = min(least.get(p, (net, n)), (net, n))
        for owner, name, inner in kept:
            setattr(owner, name, inner)
        spent.clear()
    rows = [(p, t, n) for p, (t, n) in least.items()]
    top = sum(t for p, t, _ in rows if not p.startswith(" "))
    rows.append(("simulator loop (the rest)", untimed - top, len(result.simulation.t)))
    rows.append(("run, untimed", untimed, 1))
    _, record = cpu(lambda: result_to_dict(result))
    _, pack = cpu(lambda: pack_series(result.simulation))
    rows.append(("record and series (result_to_dict, pack_series)", record + pack, 1))
    return rows


def parts(scenario: str, repeat: int = 3) -> None:
    """Print the CPU split of one run of ``scenario`` (the least of ``repeat`` runs)."""
    from threadpoolctl import threadpool_limits

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    start = time.process_time()
    import intuitive_control  # noqa: F401  (the imports a worker pays once)

    imports = time.process_time() - start
    with threadpool_limits(limits=1):  # one BLAS thread, as in a sweep's worker
        rows = _timed_parts(scenario, repeat)
    samples = rows[-3][2]
    print(
        f"icf run {scenario} as a sweep runs it: {samples} samples, least of {repeat} runs; "
        f"{os.cpu_count()} cores, load average {load:.1f} at the start; package imports "
        f"{imports:.2f} s CPU"
    )
    print()
    print("| part | CPU (s) | us per sample | calls |")
    print("| --- | --- | --- | --- |")
    for part, seconds, calls in rows:
        print(f"| {part} | {seconds:.3f} | {seconds / samples * 1e6:.1f} | {calls} |")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=10, help="repeats per setting")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--baseline", default=BASELINE, help="git revision, or 'none'")
    ap.add_argument("--spec", default="helicopter-sampling")
    ap.add_argument("--scenario", default="helicopter-pitch", help="also timed by icf run")
    ap.add_argument(
        "--parts", action="store_true", help="split one run's CPU time instead (this checkout)"
    )
    args = ap.parse_args(argv)
    if args.parts:
        parts(args.scenario)
        return
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    sweeps, runs = [], []
    with tempfile.TemporaryDirectory() as tmp:
        codes = [] if args.baseline == "none" else [(f"baseline {args.baseline}", args.baseline)]
        codes.append(("this checkout", None))
        for name, rev in codes:
            work = Path(tmp) / ("baseline" if rev else "current")
            work.mkdir()
            src = _extract(rev, work) if rev else ROOT / "src"
            wall, cpu, record = _run(src, args.scenario, work)
            runs.append((name, wall, cpu, record))
            wall, cpu, summary = _sweep(src, args.spec, args.runs, args.workers, work)
            sweeps.append((name, wall, cpu, figures(summary)))
    print(
        f"icf run {args.scenario}, then icf sweep {args.spec} with {args.runs} runs per "
        f"setting and {args.workers} workers; {os.cpu_count()} cores, load average {load:.1f} "
        "at the start"
    )
    print()
    print("| code | outcome | simulated (s) | wall (s) | ratio | CPU (s) | ratio |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for name, wall, cpu, r in runs:
        print(
            f"| {name} | {r['outcome']} | {r['t_end']:.1f} | {wall:.1f} | {wall / runs[0][1]:.2f} "
            f"| {cpu:.1f} | {cpu / runs[0][2]:.2f} |"
        )
    print()
    print(
        "| code | runs | wall (s) | ratio | CPU (s) | ratio | identified | K bias | K spread | "
        "P bias | A error | B error |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for name, wall, cpu, f in sweeps:
        print(
            f"| {name} | {f['runs']} | {wall:.1f} | {wall / sweeps[0][1]:.2f} | {cpu:.1f} | "
            f"{cpu / sweeps[0][2]:.2f} | {f['identified']} | {f['K bias']:.2e} | "
            f"{f['K spread']:.2e} | {f['P bias']:.2e} | {f['A error']:.2e} | {f['B error']:.2e} |"
        )


if __name__ == "__main__":
    main()
