"""Reports of a run: plain data (JSON, time series), text and figures; a controller spec as
text."""

from ..experiments.record import plain, result_to_dict
from .figures import write_plots
from .results import write_json, write_series
from .spec import spec_summary
from .text import summary

__all__ = [
    "plain",
    "result_to_dict",
    "spec_summary",
    "summary",
    "write_json",
    "write_plots",
    "write_series",
]
