"""Experiments: a scenario's controller run against its simulated plant."""

from .run import RunResult, build_controller, run_scenario

__all__ = ["RunResult", "build_controller", "run_scenario"]
