"""Robustness benchmark: the hybrid controller on a seeded suite of plants of one class.

Every case of ``intuitive_control.experiments.suite.plant_suite(N, S, CLASS)`` (every
controller setting at its default) is run with ``run_scenario`` in a process pool, each under
a wall-time budget, and sorted by ``suite.classify``:

* identified, accurate -- final stage ``identified``, relative P error <= 1e-4 in every phase,
  relative A (and, when unknown, B) error <= 1e-2;
* identified but wrong -- final stage ``identified`` and one of those bounds missed;
* unverified -- the controller refused its own model;
* unfinished -- still in ``stabilize``, ``optimize`` or ``validate`` at ``t_max`` (or stopped
  by the wall-time budget, counted apart);
* failed -- final stage ``failed``, or an exception.

The classes (``--class``, ``experiments/suite.py`` and ``experiments/classes.py``):
``default`` (random plants that meet the method's assumptions, n = 2..8), ``stiff`` (mode
magnitudes spanning a ratio of 1e3 to 1e4), ``scaled`` (the default plants in units spread
over 1e-3..1e3), ``slow`` (time constants 1e2..1e4 s), ``large`` (n = 10..30, m = 1..4), and
``published`` (the linearized models of ``plants/literature/``, ``experiments/published.py``;
``--plants`` and ``--seed`` do not apply).

For each run it also measures ``max |x| / |x0|``, the peak of ``|x|`` after the first hand-off
(the first stage change away from ``stabilize``) over its peak before, the simulated time to
identification and the wall time, and prints their medians and maxima, the number of runs
whose peak after the hand-off exceeds twice the peak while stabilizing, a breakdown by plant
trait, one line per run that is not identified and accurate with its reason (the errors
beyond their bounds, or the outcome and the last stage change or event of the run's log), and
the worst cases with their indices (rerun one with ``--only INDEX``). When the result dict
has an ``outcome`` key, the outcome is cross-tabulated with the class.

A run that reaches its wall-time budget stops at the next sample (the record then holds the
run so far); a solve that does not return within twice the budget is interrupted by a timer
and the run counts as failed without a record. Runs that stay unfinished simulate the whole
``t_max`` (120 s by default, 40 to 65 s of wall time each at 1 kHz; on a reference model
slower than 0.01 rad/s, 120 s times its time factor, ``method/timescale.py``); on two shared
cores the 200 default plants took about 17 minutes (2000 CPU seconds), over half of it in
those runs.
``--t-max`` shortens them but also turns the runs that identify late (up to 107 s, when the
data windows run to ``max_windows``) into unfinished ones, so compare only runs made with the
same value.

Usage: ``python benchmarks/bench_robustness.py [--class default] [--plants 200] [--seed 0]
[--workers 2] [--t-max T] [--budget 300] [--json PATH] [--only INDEX ...]``
"""

from __future__ import annotations

import os

# One BLAS thread per worker: the matrices are tiny and the pool already fills the cores.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import multiprocessing  # noqa: E402
import signal  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from concurrent.futures import ProcessPoolExecutor, as_completed  # noqa: E402

from intuitive_control.experiments.published import published_cases  # noqa: E402
from intuitive_control.experiments.suite import CLASSES, PLANT_CLASSES, suite_case  # noqa: E402

#: Largest accepted ratio of the peak after the first hand-off to the peak while stabilizing.
HANDOFF_RULE = 2.0


class WallBudgetExceeded(Exception):
    """Raised in a worker when a solve keeps a run beyond twice its wall-time budget."""


def _alarm(signum, frame):
    raise WallBudgetExceeded


def run_case(kind: str, index: int, seed: int, t_max: float | None, budget: float) -> dict:
    """Run case ``index`` of the suite of class ``kind`` and ``seed`` and summarize it (in a
    worker process).

    Parameters
    ----------
    kind : str
        Plant class (``suite.PLANT_CLASSES``).
    index : int
        Case number in the suite.
    seed : int
        Seed of the suite.
    t_max : float or None
        Longest simulated run in seconds, or ``None`` for the scenario's default.
    budget : float
        Wall-time budget of the run in seconds: the run stops at the first sample beyond it,
        and a ``SIGALRM`` timer interrupts a solve that holds it beyond twice the budget.
    """
    from intuitive_control.config import parse_scenario
    from intuitive_control.experiments import run_scenario
    from intuitive_control.experiments.suite import classify, not_identified_reason, run_metrics
    from intuitive_control.report import result_to_dict

    case = suite_case(kind, seed, index)
    summary = {
        "index": index,
        "name": case["name"],
        "description": case["description"],
        "case": case["case"],
        "traits": case["description"].split(": ", 1)[1].split(", "),
        "class": "failed",
        "outcome": None,
        "final_stage": None,
        "t_end": None,
        "error": None,
        "timed_out": False,
        "reason": "",
    }
    start = time.perf_counter()
    deadline = start + budget
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, 2.0 * budget)
    try:
        scenario = parse_scenario(case)
        if t_max is not None:
            scenario = scenario.with_run(t_max=t_max)
        result = run_scenario(scenario, stop=lambda _: time.perf_counter() > deadline)
        signal.setitimer(signal.ITIMER_REAL, 0)
        d = result_to_dict(result)
        summary.update(run_metrics(result))
        summary["class"] = classify(d)
        summary["outcome"] = d.get("outcome")
        summary["final_stage"] = d["final_stage"]
        summary["t_end"] = d["t_end"]
        ident = d.get("identified") or {}
        summary["P_error_relative"] = max(
            (p["P_error_relative"] for p in d["optimize"] if p.get("P_error_relative") is not None),
            default=None,
        )
        summary["A_error_relative"] = ident.get("A_error_relative")
        summary["B_error_relative"] = (
            None if ident.get("B_known", True) else ident.get("B_error_relative")
        )
        summary["last_reason"] = d["stages"][-1]["reason"] if d["stages"] else ""
        summary["reason"] = not_identified_reason(d)
        if summary["class"] == "unfinished" and time.perf_counter() > deadline:
            summary["timed_out"] = True
            summary["reason"] = f"wall-time budget ({budget:g} s) reached: {summary['reason']}"
    except WallBudgetExceeded:
        summary["error"] = f"a solve held the run beyond {2 * budget:g} s of wall time"
        summary["reason"] = summary["error"]
    except Exception as exc:  # every exception is a failed run, reported by its message
        summary["error"] = f"{type(exc).__name__}: {exc}"
        summary["reason"] = summary["error"]
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    summary["wall_seconds"] = time.perf_counter() - start
    return summary


def _values(runs, key):
    return [r[key] for r in runs if r.get(key) is not None and math.isfinite(r[key])]


def _fmt(v, spec=".3g"):
    return "-" if v is None else format(v, spec)


def _table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def report(runs: list[dict], wall: float, args) -> str:
    """The printed report of a finished benchmark.

    Parameters
    ----------
    runs : list of dict
        Summaries from :func:`run_case`.
    wall : float
        Wall time of the whole benchmark in seconds.
    args : argparse.Namespace
        The command-line arguments.
    """
    total = len(runs)
    out = [
        f"robustness suite, class {args.kind}: {total} plants, seed {args.seed}, "
        f"{args.workers} workers, "
        f"t_max {'default' if args.t_max is None else f'{args.t_max:g} s'}, "
        f"budget {args.budget:g} s per run, wall {wall:.1f} s",
        "",
    ]
    counts = {c: sum(r["class"] == c for r in runs) for c in CLASSES}
    timed_out = sum(r["timed_out"] for r in runs)
    rows = [[c, counts[c], f"{100 * counts[c] / max(total, 1):.1f} %"] for c in CLASSES]
    out.append(_table(["class", "runs", "share"], rows))
    out.append(f"(unfinished includes {timed_out} stopped by the wall-time budget)")

    outcomes = sorted({str(r["outcome"]) for r in runs if r["outcome"] is not None})
    if outcomes:
        out += ["", "outcome reported by result_to_dict against class:"]
        rows = [
            [c, *(sum(r["class"] == c and r["outcome"] == o for r in runs) for o in outcomes)]
            for c in CLASSES
        ]
        out.append(_table(["class \\ outcome", *outcomes], rows))
        wrong = sum(r["class"] == CLASSES[1] and r["outcome"] == "identified" for r in runs)
        unfinished = sum(r["class"] == "unfinished" and r["outcome"] == "identified" for r in runs)
        out.append(f"wrong answers reported as identified: {wrong}")
        out.append(f"unfinished runs with outcome identified: {unfinished}")

    out += ["", "by trait (a plant counts in every trait it has):"]
    present = {t for r in runs for t in r["traits"]}
    sizes = sorted(
        (t for t in present if t.startswith(("n=", "m="))), key=lambda t: (t[0], int(t[2:]))
    )
    traits = [
        "all",
        "unknown-ab",
        "known-b",
        "stable",
        "unstable",
        "stiff",
        "lightly-damped",
        *sorted(t for t in present if "=" not in t and t not in ("stable", "unstable")),
        *sizes,
    ]
    traits = list(dict.fromkeys(traits))
    rows = []
    for trait in traits:
        sel = [r for r in runs if trait == "all" or trait == r["case"] or trait in r["traits"]]
        if sel:
            rows.append([trait, len(sel), *(sum(r["class"] == c for r in sel) for c in CLASSES)])
    out.append(_table(["trait", "runs", *CLASSES], rows))

    out += ["", "figures over the runs that have them:"]
    rows = []
    for key, label in (
        ("peak_ratio", "max |x| / |x0|"),
        ("handoff_ratio", "peak after hand-off / peak while stabilizing"),
        ("t_handoff", "simulated time of the first hand-off [s]"),
        ("t_identified", "simulated time to identification [s]"),
        ("wall_seconds", "wall time of a run [s]"),
    ):
        v = _values(runs, key)
        rows.append(
            [label, len(v), _fmt(statistics.median(v) if v else None), _fmt(max(v) if v else None)]
        )
    out.append(_table(["figure", "runs", "median", "max"], rows))
    broke = [r for r in runs if (r.get("handoff_ratio") or 0.0) > HANDOFF_RULE]
    out.append(
        f"runs whose peak after the first hand-off exceeds {HANDOFF_RULE:g}x the peak "
        f"while stabilizing: {len(broke)}"
    )

    missed = [r for r in runs if r["class"] != CLASSES[0]]
    out += ["", f"runs not identified and accurate ({len(missed)}), each with its reason:"]
    out += [f"  --only {r['index']:>4}  {r['name']} ({r['class']}): {r['reason']}" for r in missed]

    def line(r):
        errs = ", ".join(
            f"{k} {_fmt(r.get(f'{k}_error_relative'), '.1e')}" for k in ("P", "A", "B")
        )
        return (
            f"  --only {r['index']:>4}  {r['class']:<21} stage {r['final_stage']}, "
            f"outcome {r['outcome']}, peak {_fmt(r.get('peak_ratio'))}, "
            f"hand-off {_fmt(r.get('handoff_ratio'))}, {errs}, "
            f"wall {r['wall_seconds']:.1f} s; {r['description']}"
            + (f"; {r['error']}" if r["error"] else "")
            + (
                f"; last: {r['last_reason']}"
                if r.get("last_reason") and r["class"] != CLASSES[0]
                else ""
            )
        )

    k = args.worst
    out += [
        "",
        f"worst cases (rerun: python benchmarks/bench_robustness.py --class {args.kind} "
        f"--seed {args.seed} --only INDEX):",
    ]
    for title, sel in (
        ("identified but wrong", [r for r in runs if r["class"] == CLASSES[1]]),
        ("failed", [r for r in runs if r["class"] == "failed"]),
        ("unfinished", [r for r in runs if r["class"] == "unfinished"]),
        ("largest max |x| / |x0|", sorted(runs, key=lambda r: -(r.get("peak_ratio") or 0))),
        ("largest hand-off ratio", sorted(runs, key=lambda r: -(r.get("handoff_ratio") or 0))),
        ("slowest", sorted(runs, key=lambda r: -r["wall_seconds"])),
    ):
        if sel:
            out.append(f" {title} ({len(sel)}{', first ' + str(k) if len(sel) > k else ''}):")
            out += [line(r) for r in sel[:k]]
    return "\n".join(out)


def main(argv=None):
    """Run the benchmark.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments (default: ``sys.argv[1:]``).
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--class",
        dest="kind",
        choices=PLANT_CLASSES,
        default="default",
        help="plant class of the suite",
    )
    parser.add_argument(
        "--plants",
        type=int,
        default=None,
        help="cases in the suite (default: 200 for default, 50 for the other classes, every "
        "published model)",
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the suite")
    parser.add_argument("--workers", type=int, default=2, help="worker processes")
    parser.add_argument(
        "--budget", type=float, default=300.0, help="wall-time budget of one run in seconds"
    )
    parser.add_argument(
        "--t-max",
        type=float,
        default=None,
        help="longest simulated run in seconds (default: the scenario's)",
    )
    parser.add_argument("--json", metavar="PATH", help="write every run's summary here")
    parser.add_argument(
        "--only", type=int, nargs="+", metavar="INDEX", help="run only these cases of the suite"
    )
    parser.add_argument("--worst", type=int, default=8, help="worst cases listed per kind")
    args = parser.parse_args(argv)
    if args.plants is None:
        args.plants = {"default": 200, "published": len(published_cases())}.get(args.kind, 50)
    indices = args.only if args.only else list(range(args.plants))
    start = time.perf_counter()
    runs = []
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(["intuitive_control.experiments", "intuitive_control.report"])
    with ProcessPoolExecutor(max_workers=args.workers, mp_context=ctx) as pool:
        futures = [
            pool.submit(run_case, args.kind, i, args.seed, args.t_max, args.budget) for i in indices
        ]
        for done, future in enumerate(as_completed(futures), 1):
            runs.append(future.result())
            if done % 20 == 0 or done == len(futures):
                print(
                    f"  {done}/{len(futures)} runs, {time.perf_counter() - start:.0f} s",
                    file=sys.stderr,
                    flush=True,
                )
    wall = time.perf_counter() - start
    runs.sort(key=lambda r: r["index"])
    print(report(runs, wall, args))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(
                {
                    "class": args.kind,
                    "plants": len(runs),
                    "seed": args.seed,
                    "workers": args.workers,
                    "budget": args.budget,
                    "wall_seconds": wall,
                    "runs": runs,
                },
                fh,
                indent=1,
            )


if __name__ == "__main__":
    main()
