"""Reach-tube results as JSON files."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path

__all__ = ["load_result", "save_result"]


def save_result(result: Mapping, path) -> None:
    """Write a :func:`~intuitive_control.reach.compare_models` result as JSON.

    Parameters
    ----------
    result : mapping
        What ``compare_models`` returned.
    path : str or Path
        Output file.
    """
    Path(path).write_text(json.dumps(result, indent=1, allow_nan=True))


def load_result(path) -> dict:
    """Read a result written by :func:`save_result`.

    Parameters
    ----------
    path : str or Path
        The JSON file.
    """
    return json.loads(Path(path).read_text())
