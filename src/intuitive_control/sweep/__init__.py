"""Sweeps: repeated seeded experiments over a grid of settings, in parallel and resumable.

:mod:`~.spec` reads and checks a sweep spec, :mod:`~.plan` turns it into seeded runs,
:mod:`~.execute` runs them on an executor, :mod:`~.store` keeps each finished run (record and
time series) in ``DIR/results.sqlite``, :mod:`~.summary` computes the statistics per setting
and :mod:`~.plots` draws the figures from the stored runs.
"""

from .execute import START_METHOD, SweepResult, make_executor, run_sweep, run_task
from .plan import RunTask, plan_runs, run_seeds, scenario_data
from .plots import shown_run, write_sweep_plots
from .progress import Progress
from .spec import (
    MAX_RANDOMIZE,
    MAX_RUNS,
    MAX_SAMPLES,
    MAX_SETTINGS,
    SweepSetting,
    SweepSpec,
    builtin_sweeps,
    load_spec,
    parse_spec,
)
from .store import RESULTS_FILE, ResultStore, pack_series, read_records, read_series
from .summary import summarize, summary_markdown, write_summary_json

__all__ = [
    "MAX_RANDOMIZE",
    "MAX_RUNS",
    "MAX_SAMPLES",
    "MAX_SETTINGS",
    "RESULTS_FILE",
    "START_METHOD",
    "Progress",
    "ResultStore",
    "RunTask",
    "SweepResult",
    "SweepSetting",
    "SweepSpec",
    "builtin_sweeps",
    "load_spec",
    "make_executor",
    "pack_series",
    "parse_spec",
    "plan_runs",
    "read_records",
    "read_series",
    "run_seeds",
    "run_sweep",
    "run_task",
    "scenario_data",
    "shown_run",
    "summarize",
    "summary_markdown",
    "write_summary_json",
    "write_sweep_plots",
]
