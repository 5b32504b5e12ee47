"""``icf reach``: reach tubes of an identified model beside the true one."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from ..checks import ConfigError
from ..config.scenario import load_scenario
from ..experiments.run import run_scenario

__all__ = ["cmd_reach"]


def _identified_models(source: str, args):
    """``(A_true, B_true, A_id, B_id, label)`` from a scenario (run now) or an ``icf run`` JSON."""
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
    scenario = load_scenario(source)
    if not args.quiet:
        print(f"running {scenario.spec.name} to identify the model ...", file=sys.stderr)
    result = run_scenario(scenario)
    ident = result.controller.identification
    if ident is None:
        raise ConfigError(
            f"{scenario.spec.name} ended in stage '{result.controller.stage.value}' "
            "without an identified model"
        )
    truth = result.scenario.simulation.truth
    return truth.A, truth.B, ident.A, ident.B, scenario.spec.name


def _settings(args):
    """The ``ReachSettings`` of the command-line flags (checked before anything runs)."""
    from ..reach import Ball, Box, ReachSettings

    kw = {}
    if args.horizon is not None:
        kw["horizon"] = args.horizon
    if args.grid is not None:
        kw["grid"] = args.grid
    if args.u_lo is not None:
        kw["u_lo"] = tuple(args.u_lo)
    if args.u_hi is not None:
        kw["u_hi"] = tuple(args.u_hi)
    box = args.box_lo is not None or args.box_hi is not None
    if box and (args.radius is not None or args.center is not None):
        raise ConfigError("give either --box-lo/--box-hi or --radius/--center, not both")
    if box:
        if args.box_lo is None or args.box_hi is None:
            raise ConfigError("give both --box-lo and --box-hi for a box of initial states")
        kw["initial_set"] = Box(tuple(args.box_lo), tuple(args.box_hi))
    elif args.radius is not None or args.center is not None:
        kw["initial_set"] = Ball(
            center=None if args.center is None else tuple(args.center),
            radius=1.0 if args.radius is None else args.radius,
        )
    if args.accuracy is not None:  # the factory also picks a CFL number that suits the scheme
        return ReachSettings.with_accuracy(args.accuracy, **kw)
    return ReachSettings(**kw)


def cmd_reach(args) -> int:
    """``icf reach``: reach tubes of the identified and the true model.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed command-line arguments.
    """
    try:
        from ..reach import compare_models, plot_reach, save_result
    except ImportError as exc:  # pragma: no cover - the module itself imports JAX lazily
        raise ConfigError(str(exc)) from None

    settings = _settings(args)
    A, B, A_id, B_id, label = _identified_models(args.source, args)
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
