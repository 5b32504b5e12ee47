"""Command-line interface ``icf``.

``icf run SCENARIO`` runs a built-in scenario (by name) or a TOML file and prints a summary;
``icf list`` names the built-in scenarios; ``icf reach`` computes reach tubes of the identified
and the true model; ``icf sweep`` runs repeated seeded experiments. Bad input ends with a
one-line error and exit status 2; a run whose controller fails ends with status 1.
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


def _identified_models(source: str, args):
    """``(A_true, B_true, A_id, B_id, label)`` from a scenario (run now) or an ``icf run`` JSON."""
    import json
    from pathlib import Path

    import numpy as np

    path = Path(source)
    if path.suffix == ".json":
        if not path.is_file():
            raise ConfigError(f"result file not found: {source}")
        try:
            d = json.loads(path.read_text(encoding="utf-8"))
            ident = d["identified"]
            mats = [np.array(ident[k], dtype=float) for k in ("A_true", "B_true", "A", "B")]
        except (json.JSONDecodeError, KeyError, TypeError, ValueError):
            raise ConfigError(
                f"{source} is not the --json result of an identified 'icf run'"
            ) from None
        return (*mats, d.get("scenario", {}).get("name", source))
    from .experiments import load_scenario, run_scenario

    scenario = load_scenario(source)
    if not args.quiet:
        print(f"running {scenario.name} to identify the model ...", file=sys.stderr)
    result = run_scenario(scenario)
    ident = result.controller.identification
    if ident is None:
        raise ConfigError(
            f"{scenario.name} ended in stage '{result.controller.stage.value}' "
            "without an identified model"
        )
    return scenario.truth.A, scenario.truth.B, ident.A, ident.B, scenario.name


def _cmd_reach(args) -> int:
    try:
        from .reachability import Ball, Box, ReachSettings, compare_models, plot_reach, save_result
    except ImportError as exc:  # pragma: no cover - the module itself imports JAX lazily
        raise ConfigError(str(exc)) from None

    A, B, A_id, B_id, label = _identified_models(args.source, args)
    kw = {}
    if args.horizon is not None:
        kw["horizon"] = args.horizon
    if args.grid is not None:
        kw["grid"] = args.grid
    if args.u_lo is not None:
        kw["u_lo"] = tuple(args.u_lo)
    if args.u_hi is not None:
        kw["u_hi"] = tuple(args.u_hi)
    if args.box_lo is not None or args.box_hi is not None:
        if args.box_lo is None or args.box_hi is None:
            raise ConfigError("give both --box-lo and --box-hi for a box of initial states")
        kw["initial_set"] = Box(tuple(args.box_lo), tuple(args.box_hi))
    elif args.radius is not None or args.center is not None:
        kw["initial_set"] = Ball(
            center=None if args.center is None else tuple(args.center),
            radius=1.0 if args.radius is None else args.radius,
        )
    if args.accuracy is not None:  # the factory also picks a CFL number that suits the scheme
        settings = ReachSettings.with_accuracy(args.accuracy, **kw)
    else:
        settings = ReachSettings(**kw)
    try:
        result = compare_models(A, B, A_id, B_id, settings=settings, progress=not args.quiet)
    except ImportError as exc:
        raise ConfigError(str(exc)) from None
    shape = "x".join(str(k) for k in result["grid"]["shape"])
    print(f"reach tube of {label}: horizon {settings.horizon:g} s, grid {shape}")
    for key in (
        "volume_true",
        "volume_identified",
        "volume_difference_percent",
        "exact_volume_true",
        "hj_error_percent",
        "wall_seconds",
    ):
        if key in result:
            print(f"  {key:28s} {result[key]:.6g}")
    if args.json:
        save_result(result, args.json)
        print(f"wrote {args.json}")
    if args.plot:
        for path in plot_reach(result, args.plot) or []:
            print(f"wrote {path}")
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
    p.add_argument("--plot", metavar="DIR", help="write the figures as PNG into DIR")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress display")
    p.set_defaults(func=_cmd_reach)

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
