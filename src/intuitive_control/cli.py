"""Command-line interface ``icf``.

``icf run SCENARIO`` runs a built-in scenario (by name) or a TOML file and prints a summary;
``icf list`` names the built-in scenarios. Bad input ends with a one-line error and exit
status 2; a run whose controller fails ends with status 1.
"""

from __future__ import annotations

import argparse
import sys

from . import __version__
from .sweep import add_sweep_parser
from .validation import ConfigError

__all__ = ["main"]


def _cmd_list(args) -> int:
    from .experiments import builtin_names, load_scenario

    for name in builtin_names():
        sc = load_scenario(name)
        print(f"{name:24s} {sc.description}")
    return 0


def _cmd_run(args) -> int:
    from .experiments import load_scenario, run_scenario
    from .reports import summary, write_json, write_plots, write_series

    scenario = load_scenario(args.scenario)
    changes = {}
    if args.t_final is not None:
        if not args.t_final > 0:
            raise ConfigError("--t-final must be > 0")
        changes["t_final"] = args.t_final
    if args.sample_rate is not None:
        from dataclasses import replace

        if not args.sample_rate > 0:
            raise ConfigError("--sample-rate must be > 0")
        changes["settings"] = replace(scenario.settings, sample_rate=args.sample_rate)
    if changes:
        scenario = scenario.with_settings(**changes)
    result = run_scenario(scenario)
    if not args.quiet:
        print(summary(result))
    if args.json:
        print(f"wrote {write_json(result, args.json)}")
    if args.series:
        print(f"wrote {write_series(result, args.series)}")
    if args.plot:
        for path in write_plots(result, args.plot):
            print(f"wrote {path}")
    if result.controller.stage.value == "failed":
        print(f"icf: the controller failed: {result.controller.events[-1].reason}", file=sys.stderr)
        return 1
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``icf``."""
    parser = argparse.ArgumentParser(
        prog="icf",
        description="Stabilize, optimize and identify unknown plants (intuitive control).",
    )
    parser.add_argument("--version", action="version", version=f"icf {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("run", help="run a scenario (built-in name or TOML file)")
    p.add_argument("scenario", help="built-in scenario name (see 'icf list') or a .toml path")
    p.add_argument("--json", metavar="PATH", help="write the result as JSON")
    p.add_argument("--series", metavar="PATH", help="write the time series as .npz")
    p.add_argument("--plot", metavar="DIR", help="write the figures as PNG into DIR")
    p.add_argument("--t-final", type=float, help="simulate exactly this many seconds")
    p.add_argument("--sample-rate", type=float, help="controller sample rate in Hz")
    p.add_argument("-q", "--quiet", action="store_true", help="do not print the summary")
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("list", help="list the built-in scenarios")
    p.set_defaults(func=_cmd_list)

    add_sweep_parser(sub)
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
    try:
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
