"""Reports of a run: plain data (JSON, time series), text and figures."""

from .figures import write_plots
from .results import plain, result_to_dict, write_json, write_series
from .text import summary

__all__ = ["plain", "result_to_dict", "summary", "write_json", "write_plots", "write_series"]
