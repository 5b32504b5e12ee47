"""``icf run``, ``icf check`` and ``icf list``."""

from __future__ import annotations

import sys
from dataclasses import replace

from ..checks import ConfigError
from ..config.files import builtin_names
from ..config.scenario import Scenario, load_scenario
from ..experiments.run import run_scenario
from ..report.figures import write_plots
from ..report.results import write_json, write_series
from ..report.spec import spec_summary
from ..report.text import summary

__all__ = ["EXIT_STATUS", "cmd_check", "cmd_list", "cmd_run"]

#: Exit status of ``icf run`` for each outcome (2 is a bad input: a one-line error).
EXIT_STATUS = {"identified": 0, "failed": 1, "unverified": 3, "incomplete": 4}


def cmd_list(args) -> int:
    """``icf list``: the built-in scenarios with their descriptions.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed command-line arguments.
    """

    for name in builtin_names():
        print(f"{name:24s} {load_scenario(name).spec.description}")
    return 0


def cmd_check(args) -> int:
    """``icf check``: validate a controller spec or scenario file and print what the controller
    is told.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed command-line arguments.
    """
    print(spec_summary(load_scenario(args.spec)))
    return 0


def cmd_run(args) -> int:
    """``icf run``: run a scenario, print its summary and write what was asked.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed command-line arguments.
    """

    scenario = load_scenario(args.scenario)
    spec, run = scenario.spec, scenario.require_simulation()
    if args.t_final is not None:
        if not args.t_final > 0:
            raise ConfigError("--t-final must be > 0")
        run = replace(run, t_final=args.t_final)
    if args.sample_rate is not None:
        if not args.sample_rate > 0:
            raise ConfigError("--sample-rate must be > 0")
        spec = replace(spec, settings=replace(spec.settings, sample_rate=args.sample_rate))
    result = run_scenario(Scenario(spec, run))
    if not args.quiet:
        print(summary(result))
    if args.json:
        print(f"wrote {write_json(result, args.json)}")
    if args.series:
        print(f"wrote {write_series(result, args.series)}")
    if args.plot:
        for path in write_plots(result, args.plot):
            print(f"wrote {path}")
    ctl = result.controller
    status = EXIT_STATUS[ctl.outcome]
    if status:
        reason = ctl.events[-1].reason
        if ctl.outcome == "incomplete":
            reason = f"the run ended at t = {result.simulation.t[-1]:.3f} s in stage '{ctl.stage}'"
        print(f"icf: outcome {ctl.outcome}: {reason}", file=sys.stderr)
    return status
