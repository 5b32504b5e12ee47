"""``icf sweep``: repeated seeded experiments of a scenario, in parallel and resumable."""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from ..sweep import (
    RESULTS_FILE,
    load_spec,
    make_executor,
    read_records,
    run_sweep,
    summarize,
    summary_markdown,
    write_summary_json,
    write_sweep_plots,
)

__all__ = ["add_sweep_parser"]


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def _cmd_sweep(args) -> int:
    spec = load_spec(args.spec, runs=args.runs)
    out = Path(args.out) if args.out else Path("out") / f"sweep-{spec.name}"

    def interrupted(signum, frame):
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, interrupted)  # `kill PID` stops as Ctrl-C does
    try:
        with make_executor(workers=args.workers, scheduler=args.scheduler) as executor:
            result = run_sweep(spec, out, executor=executor, progress=not args.quiet)
    except KeyboardInterrupt:
        done = len(read_records(out))
        print(
            f"icf: interrupted; {done} runs are in {out / RESULTS_FILE}, run the same "
            "command again to finish the others",
            file=sys.stderr,
        )
        return 130
    finally:
        signal.signal(signal.SIGTERM, previous)
    summary = summarize(spec, result.records)
    print(summary_markdown(summary))
    print(
        f"{len(result.records)} of {spec.runs * len(spec.settings)} runs in "
        f"{out / RESULTS_FILE} ({result.ran} run now, {result.skipped} already there) in "
        f"{result.wall_seconds:.1f} s"
    )
    if args.json:
        print(f"wrote {write_summary_json(summary, args.json)}")
    if args.plot:
        for path in write_sweep_plots(spec, summary, out, args.plot):
            print(f"wrote {path}")
    if result.lost:
        print(
            f"icf: {result.lost} runs were lost to crashed workers; run again to finish them",
            file=sys.stderr,
        )
        return 1
    return 0


def add_sweep_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``icf sweep SPEC`` on the ``subparsers`` of the ``icf`` parser.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        What ``ArgumentParser.add_subparsers()`` returned.

    Returns
    -------
    argparse.ArgumentParser
        The ``sweep`` subparser (its ``func`` default runs the sweep).
    """
    p = subparsers.add_parser(
        "sweep",
        help="run a Monte Carlo sweep (built-in spec name or TOML file)",
        description="Run a grid of settings times repeated seeded runs of a scenario in "
        "parallel; each finished run is saved in DIR/results.sqlite and a rerun resumes.",
    )
    p.add_argument("spec", help="built-in sweep name (e.g. helicopter-sampling) or a .toml path")
    p.add_argument(
        "--runs", type=_positive_int, metavar="R", help="repeats per setting (overrides the spec)"
    )
    p.add_argument("--json", metavar="PATH", help="write the summary table as JSON")
    p.add_argument(
        "--out", metavar="DIR", help="output directory of results.sqlite (default out/sweep-NAME)"
    )
    p.add_argument(
        "--workers",
        type=_positive_int,
        metavar="W",
        help="local worker processes (default: all cores)",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on the Dask cluster of this scheduler (needs dask.distributed)",
    )
    p.add_argument("--plot", metavar="DIR", help="write the figures as PNG and SVG into DIR")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress display")
    p.set_defaults(func=_cmd_sweep)
    return p
