"""Wall time of ``icf sweep helicopter-sampling`` (seed Table 8.1), against the code before.

Runs the same sweep twice through the command line, one after the other, each in its own
fresh output directory and as a user would run it (``python -m intuitive_control.cli.main
sweep SPEC --runs R --workers W``, process start, imports and worker start-up included):

1. the baseline: the package's ``src`` at ``--baseline`` (a git revision, by default the
   commit before the sweep was made fast), extracted by ``git archive`` into a temporary
   directory;
2. this checkout's code.

Both draw the same seeds (run ``r`` of every setting, ``docs/helicopter.md``), so their
figures are comparable run by run. The table gives each one's wall time, its ratio to the
baseline, and the figures of Table 8.1 over all settings: runs identified, the largest
relative bias of the mean phase-1 ``K`` and ``P`` over the settings (against ``K_lqr1``,
``P_lqr1``), the largest spread of ``K`` relative to ``K_lqr1``, and the largest relative
Frobenius error of the mean identified ``A`` and ``B``.

Usage: ``python benchmarks/bench_sweep.py [--runs 10] [--workers 2] [--baseline REV]
[--spec helicopter-sampling]``; ``--baseline none`` times this checkout alone. The full sweep
(10 runs per setting, 50 runs) took 301 s on two cores before and takes about a fifth of that
now (docs/helicopter.md, "Sweep wall time").
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

#: The last commit before the sweep work of issue 23 (item 3).
BASELINE = "ecd65c3"


def _extract(rev: str, into: Path) -> Path:
    """The package source at ``rev``, extracted under ``into``."""
    archive = into / "src.tar"
    with open(archive, "wb") as out:
        subprocess.run(["git", "-C", str(ROOT), "archive", rev, "src"], stdout=out, check=True)
    with tarfile.open(archive) as tar:
        tar.extractall(into, filter="data")
    return into / "src"


def _sweep(src: Path, spec: str, runs: int, workers: int, work: Path) -> tuple[float, dict]:
    """Wall time and JSON summary of one sweep with the package at ``src``."""
    env = {**os.environ, "PYTHONPATH": str(src)}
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
    start = time.perf_counter()
    subprocess.run(command, env=env, check=True, stdout=subprocess.DEVNULL, cwd=work)
    wall = time.perf_counter() - start
    return wall, json.loads(summary.read_text())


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
        worst["identified"] += s["identified"]
        if s["K_mean"] is None:
            worst["K bias"] = worst["P bias"] = worst["K spread"] = np.inf
            continue
        worst["K bias"] = max(
            worst["K bias"], float(np.max(np.abs(np.array(s["K_mean"]) / K1 - 1)))
        )
        worst["P bias"] = max(
            worst["P bias"], float(np.max(np.abs(np.array(s["P_mean"]) / P1 - 1)))
        )
        if s["K_std"] is not None:
            spread = float(np.max(np.array(s["K_std"]) / np.abs(K1)))
            worst["K spread"] = max(worst["K spread"], spread)
        for key in ("A", "B"):
            if s[f"{key}_mean"] is not None:
                err = _relative(s[f"{key}_mean"], truth[key])
                worst[f"{key} error"] = max(worst[f"{key} error"], err)
    return worst


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=10, help="repeats per setting")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--baseline", default=BASELINE, help="git revision, or 'none'")
    ap.add_argument("--spec", default="helicopter-sampling")
    args = ap.parse_args(argv)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        codes = [] if args.baseline == "none" else [(f"baseline {args.baseline}", args.baseline)]
        codes.append(("this checkout", None))
        for name, rev in codes:
            work = Path(tmp) / ("baseline" if rev else "current")
            work.mkdir()
            src = _extract(rev, work) if rev else ROOT / "src"
            wall, summary = _sweep(src, args.spec, args.runs, args.workers, work)
            results.append((name, wall, figures(summary)))
    print(
        f"sweep {args.spec}: {args.runs} runs per setting, {args.workers} workers, "
        f"{os.cpu_count()} cores, load average {load:.1f} at the start"
    )
    print()
    print(
        "| code | runs | wall (s) | ratio | identified | K bias | K spread | P bias | "
        "A error | B error |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    base = results[0][1]
    for name, wall, f in results:
        print(
            f"| {name} | {f['runs']} | {wall:.1f} | {wall / base:.2f} | {f['identified']} | "
            f"{f['K bias']:.2e} | {f['K spread']:.2e} | {f['P bias']:.2e} | "
            f"{f['A error']:.2e} | {f['B error']:.2e} |"
        )


if __name__ == "__main__":
    main()
