"""Experiments: a scenario's controller run against its simulated plant."""

from .record import plain, result_to_dict
from .run import RunResult, build_controller, run_scenario

__all__ = ["RunResult", "build_controller", "plain", "result_to_dict", "run_scenario"]
