"""``icf run`` and ``icf list``."""

from __future__ import annotations

import sys
from dataclasses import replace

from ..checks import ConfigError
from ..config.files import builtin_names
from ..config.scenario import load_scenario
from ..experiments.run import run_scenario
from ..report.figures import write_plots
from ..report.results import write_json, write_series
from ..report.text import summary

__all__ = ["EXIT_STATUS", "cmd_list", "cmd_run"]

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
        sc = load_scenario(name)
        print(f"{name:24s} {sc.description}")
    return 0


def cmd_run(args) -> int:
    """``icf run``: run a scenario, print its summary and write what was asked.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed command-line arguments.
    """

    scenario = load_scenario(args.scenario)
    changes = {}
    if args.t_final is not None:
        if not args.t_final > 0:
            raise ConfigError("--t-final must be > 0")
        changes["t_final"] = args.t_final
    if args.sample_rate is not None:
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
    ctl = result.controller
    status = EXIT_STATUS[ctl.outcome]
    if status:
        reason = ctl.events[-1].reason
        if ctl.outcome == "incomplete":
            reason = f"the run ended at t = {result.simulation.t[-1]:.3f} s in stage '{ctl.stage}'"
        print(f"icf: outcome {ctl.outcome}: {reason}", file=sys.stderr)
    return status
