"""Command-line interface ``icf``.

``icf run SCENARIO`` runs a built-in scenario (by name) or a TOML file and prints a summary;
``icf check FILE`` validates a controller spec or scenario file and prints what the controller
is told; ``icf list`` names the built-in scenarios; ``icf reach`` computes reach tubes of the
identified and the true model; ``icf sweep`` runs repeated seeded experiments; ``icf reproduce``
regenerates the seed dissertation's figures and tables beside its numbers. Bad input ends
with a one-line error and exit status 2; a run whose controller fails ends with status 1.
"""

from __future__ import annotations

import argparse
import os
import sys

from threadpoolctl import threadpool_limits

from .. import __version__
from ..checks import ConfigError
from ..method.worker import BLAS_THREAD_VARIABLES
from .reach import cmd_reach
from .reproduce import add_reproduce_parser
from .run import cmd_check, cmd_list, cmd_run
from .sweep import add_sweep_parser

__all__ = ["main"]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``icf``."""
    parser = argparse.ArgumentParser(
        prog="icf",
        description="Stabilize, optimize and identify unknown plants (intuitive control).",
    )
    parser.add_argument("--version", action="version", version=f"icf {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser(
        "run",
        help="simulate a scenario (built-in name or TOML file with a [plant])",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="exit status, one per outcome:\n"
        "  0  identified: the model was verified on fresh data\n"
        "  1  failed: the controller stopped (no certified gain, too many bad samples, ...)\n"
        "  2  bad input: the scenario or an option is invalid, or it has no [plant] to "
        "simulate\n"
        "  3  unverified: a model was identified but failed validation\n"
        "  4  incomplete: the run ended before the controller reached a final stage",
    )
    p.add_argument("scenario", help="built-in scenario name (see 'icf list') or a .toml path")
    p.add_argument("--json", metavar="PATH", help="write the result as JSON")
    p.add_argument(
        "--series",
        metavar="PATH",
        help="write the time series (state, measured signal, input, stage, gain) as .npz",
    )
    p.add_argument(
        "--plot",
        metavar="DIR",
        help="write the figures as PNG and SVG into DIR (signals named with their units, "
        "stage changes labelled)",
    )
    p.add_argument("--t-final", type=float, help="simulate exactly this many seconds")
    p.add_argument("--sample-rate", type=float, help="controller sample rate in Hz")
    p.add_argument("-q", "--quiet", action="store_true", help="do not print the summary")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser(
        "check",
        help="validate a controller spec or scenario file; print what the controller is told",
        description="Validate a controller spec (a scenario file, [plant] optional) and print "
        "what its controller is told: sizes, the loop (sample rate, solves, input delay), "
        "case, what is known, names and units, input limits, reference model and input, "
        "weights. Exit status 0, or 2 with a one-line "
        "error. A spec without [plant] is run in a real-time loop: "
        "build_controller(load_spec(FILE)).step(t, x).",
    )
    p.add_argument("spec", help="built-in scenario name (see 'icf list') or a .toml path")
    p.set_defaults(func=cmd_check)

    p = sub.add_parser("list", help="list the built-in scenarios")
    p.set_defaults(func=cmd_list)

    p = sub.add_parser(
        "reach",
        help="reach tubes of the identified and the true model (Hamilton-Jacobi and exact)",
    )
    p.add_argument(
        "source", help="a scenario (name or .toml, run first) or an 'icf run --json' file"
    )
    p.add_argument("--horizon", type=float, help="seconds (default 0.3)")
    p.add_argument("--grid", type=int, help="grid budget: about GRID**n points (default 25)")
    p.add_argument("--u-lo", type=float, nargs="+", help="lower input bounds, one per input")
    p.add_argument("--u-hi", type=float, nargs="+", help="upper input bounds, one per input")
    p.add_argument("--radius", type=float, help="radius of the ball of initial states (1)")
    p.add_argument("--center", type=float, nargs="+", help="center of that ball (origin)")
    p.add_argument("--box-lo", type=float, nargs="+", help="a box of initial states: lower")
    p.add_argument("--box-hi", type=float, nargs="+", help="a box of initial states: upper")
    p.add_argument("--accuracy", help="HJ spatial accuracy (low, medium, high, very_high)")
    p.add_argument("--json", metavar="PATH", help="write the result as JSON")
    p.add_argument("--plot", metavar="DIR", help="write the figures as PNG and SVG into DIR")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress display")
    p.set_defaults(func=cmd_reach)

    add_sweep_parser(sub)
    add_reproduce_parser(sub)
    return parser


def main(argv=None) -> int:
    """Entry point of ``icf``; returns the exit status.

    Parameters
    ----------
    argv : list of str, optional
        Arguments (``sys.argv[1:]`` by default).
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    # Where no BLAS thread count is set, a command's linear algebra runs on one thread: its
    # matrices are small (a few hundred rows at most), where a second thread costs more than
    # it gives, and a BLAS thread waiting for a busy core spins (docs/method.md, "Issue 23").
    limits = None if any(v in os.environ for v in BLAS_THREAD_VARIABLES) else 1
    try:
        with threadpool_limits(limits=limits, user_api="blas"):
            return args.func(args)
    except ConfigError as exc:
        print(f"icf: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"icf: error: {exc}", file=sys.stderr)
        return 2
    except FloatingPointError as exc:
        print(f"icf: error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
