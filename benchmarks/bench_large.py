"""Wall time against simulated time on large plants, against the code before.

Runs cases of the ``large`` class of ``bench_robustness.py`` (``n = 10..30``, ``m = 1..4``,
every setting at its default) one after the other, each in a fresh process with one BLAS
thread, through ``bench_robustness.run_case`` (its wall-time budget and its sorting of the
outcome), with each of two versions of the package:

1. the baseline: the package's ``src`` at ``--baseline`` (a git revision, by default the
   last commit before the solves of issue 21 item 5), extracted by ``git archive`` into a
   temporary directory;
2. this checkout's code.

The table gives, per case and version, the outcome, the simulated time reached, the wall
time, their ratio (below 1: faster than real time), the CPU time of the process (user and
system, the figure other jobs on a shared machine distort least), and this checkout's wall
and CPU time as ratios to the baseline's. A run that reaches the budget stops at the next
sample; its ratio compares the simulated time it reached.

Usage: ``python benchmarks/bench_large.py [--cases 49 20 34] [--budget 300] [--baseline REV]``;
``--baseline none`` times this checkout alone. ``--profile INDEX`` instead runs case ``INDEX``
with this checkout's code under ``cProfile`` (in this process, one BLAS thread, timed by the
process's CPU time, which other jobs on a shared machine do not inflate) and prints the
functions that took the most time, cumulative and own. Cases 49, 20 and 34 of seed 0 have
``n = 10, 20, 30``; the figures measured are in docs/method.md, "Solves that scale with n".
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench_sweep import _extract  # the package source at a git revision

ROOT = Path(__file__).resolve().parents[1]

#: The last commit before the solves of issue 21 (item 5).
BASELINE = "3565179"

_DRIVER = """
import json, sys
sys.path.insert(0, {bench!r})
from bench_robustness import run_case
print(json.dumps(run_case("large", {index}, {seed}, None, {budget})))
"""


def _run(src: Path, index: int, seed: int, budget: float) -> dict:
    """``run_case`` of case ``index`` in a fresh process with the package at ``src``, with
    its wall and CPU time."""
    env = {**os.environ, "PYTHONPATH": str(src)}
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        env[var] = "1"
    code = _DRIVER.format(bench=str(ROOT / "benchmarks"), index=index, seed=seed, budget=budget)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-c", code], env=env, check=True, capture_output=True, text=True
    )
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    summary = json.loads(done.stdout.strip().splitlines()[-1])
    summary["process_wall"] = wall
    summary["cpu"] = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return summary


def _row(label: str, r: dict, base: dict | None) -> list[str]:
    t_end = r.get("t_end") or 0.0
    wall, cpu = r["process_wall"], r["cpu"]
    ratio = f"{wall / t_end:.2f}" if t_end > 0 else "-"
    versus = "-" if base is None else f"{wall / base['process_wall']:.2f}"
    versus_cpu = "-" if base is None else f"{cpu / base['cpu']:.2f}"
    outcome = r.get("outcome") or r["class"]
    if r.get("timed_out"):
        outcome += " (budget)"
    traits = r["description"].split(": ", 1)[1].split(",")[:2]
    return [
        str(r["index"]),
        ",".join(traits),
        label,
        outcome,
        f"{t_end:.1f}",
        f"{wall:.1f}",
        ratio,
        f"{cpu:.1f}",
        versus,
        versus_cpu,
    ]


def profile(index: int, seed: int, budget: float) -> None:
    """Run case ``index`` under ``cProfile`` and print its costliest functions."""
    import cProfile
    import pstats

    from threadpoolctl import threadpool_limits

    sys.path.insert(0, str(ROOT / "benchmarks"))
    from bench_robustness import run_case

    profiler = cProfile.Profile(time.process_time)
    start = time.perf_counter()
    # one BLAS thread (NumPy is loaded already: the environment would come too late); a
    # second one spinning on a busy machine inflates the CPU time of every small product
    with threadpool_limits(limits=1, user_api="blas"):
        summary = profiler.runcall(run_case, "large", index, seed, None, budget)
    wall = time.perf_counter() - start
    print(f"case {index}: {summary['description']}")
    stats = pstats.Stats(profiler)
    print(
        f"{summary['class']}, simulated {summary['t_end']} s in {wall:.1f} s of wall time, "
        f"{stats.total_tt:.1f} s of CPU time (the times below are CPU times)"
    )
    stats.sort_stats("cumulative").print_stats(40)
    stats.sort_stats("tottime").print_stats(20)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, nargs="+", default=[49, 20, 34])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--budget", type=float, default=300.0)
    ap.add_argument("--baseline", default=BASELINE, help="git revision, or 'none'")
    ap.add_argument("--profile", type=int, default=None, metavar="INDEX")
    args = ap.parse_args(argv)
    if args.profile is not None:
        profile(args.profile, args.seed, args.budget)
        return
    header = ["case", "plant", "code", "outcome", "simulated [s]", "wall [s]", "wall / simulated"]
    header += ["CPU [s]", "wall vs baseline", "CPU vs baseline"]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        base_src = None if args.baseline == "none" else _extract(args.baseline, Path(tmp))
        for index in args.cases:
            base = None
            if base_src is not None:
                base = _run(base_src, index, args.seed, args.budget)
                rows.append(_row(args.baseline, base, None))
                print(" | ".join(rows[-1]), flush=True, file=sys.stderr)
            now = _run(ROOT / "src", index, args.seed, args.budget)
            rows.append(_row("this", now, base))
            print(" | ".join(rows[-1]), flush=True, file=sys.stderr)
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    print(f"large class, seed {args.seed}, budget {args.budget:g} s of wall time per run")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
