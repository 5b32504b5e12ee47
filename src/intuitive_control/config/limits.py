"""Limits on what a configuration file may ask for, checked before anything is allocated."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..checks import ConfigError

__all__ = ["LIMITS", "Limits", "check_array", "check_magnitude"]


@dataclass(frozen=True)
class Limits:
    """Sizes beyond which a file is refused before anything is allocated.

    Parameters
    ----------
    max_states : int
        Largest state dimension ``n`` of a matrix in a file.
    max_inputs : int
        Largest input dimension ``m``.
    max_samples : int
        Largest number of samples one run may simulate (``(t_final or t_max) * sample_rate``);
        2e7 samples take several minutes of wall time.
    max_series_bytes : int
        Largest memory of the recorded time series of one run.
    max_sines : int
        Largest number of excitation sines over all input channels.
    max_file_bytes : int
        Largest TOML file read.
    max_depth : int
        Deepest nesting of arrays and tables in a file.
    max_entry : float
        Largest magnitude of an entry of a matrix or vector (and of a number of a rig's
        ``[plant]`` table): products of a few dozen such entries stay far inside the float
        range, so no eigen-decomposition or solve of the controller or the plant overflows.
    """

    max_states: int = 64
    max_inputs: int = 32
    max_samples: int = 20_000_000
    max_series_bytes: int = 2 * 1024**3
    max_sines: int = 100_000
    max_file_bytes: int = 1024**2
    max_depth: int = 8
    max_entry: float = 1e15


#: The limits in force.
LIMITS = Limits()


def check_array(raw, where: str) -> None:
    """Raise unless ``raw`` is a number or (nested) list of numbers of a sane size.

    Booleans and strings are refused (NumPy would silently take ``true`` as 1.0), nesting
    deeper than a matrix is refused, and so is any dimension beyond :data:`LIMITS` and any
    entry beyond ``LIMITS.max_entry`` in magnitude.

    Parameters
    ----------
    raw : object
        A parsed TOML value (or an array given from Python).
    where : str
        Dotted key of the value, used in messages.
    """
    if hasattr(raw, "tolist") and not isinstance(raw, bool):
        raw = raw.tolist()
    if isinstance(raw, bool) or isinstance(raw, str):
        raise ConfigError(f"{where} must be numbers, got {raw!r}")
    if isinstance(raw, int | float):
        _check_entry(raw, where)
        return
    if not isinstance(raw, list | tuple):
        raise ConfigError(f"{where} must be a number or an array of numbers")
    limit = max(LIMITS.max_states, LIMITS.max_inputs)
    if len(raw) > limit:
        raise ConfigError(f"{where} has {len(raw)} rows; at most {limit} are supported")
    rows = [len(r) for r in raw if isinstance(r, list | tuple)]
    if rows and (len(rows) != len(raw) or len(set(rows)) > 1):
        raise ConfigError(f"{where} must have rows of equal length, got lengths {rows}")
    for row in raw:
        if isinstance(row, list | tuple):
            if len(row) > limit:
                raise ConfigError(f"{where} has a row of {len(row)} entries; at most {limit}")
            for v in row:
                if isinstance(v, list | tuple | Mapping):
                    raise ConfigError(f"{where} is nested too deeply (a matrix is a list of rows)")
                _check_entry(v, where)
        else:
            _check_entry(row, where)


def check_magnitude(values, where: str) -> None:
    """Raise unless every entry of the finite array ``values`` is at most ``LIMITS.max_entry``
    in magnitude.

    Parameters
    ----------
    values : array_like
        Finite numbers.
    where : str
        Dotted key of the values, used in messages.
    """
    arr = np.asarray(values, dtype=float).ravel()
    if arr.size and np.abs(arr).max() > LIMITS.max_entry:
        raise _too_large(where, f"{arr[np.abs(arr).argmax()]:.4g}")


def _too_large(where: str, entry: str) -> ConfigError:
    return ConfigError(
        f"{where} has an entry of {entry}; entries of at most {LIMITS.max_entry:g} in "
        "magnitude are supported (rescale the units)"
    )


def _check_entry(v, where: str) -> None:
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise ConfigError(f"{where} must contain numbers only, got {v!r}")
    if isinstance(v, float) and not math.isfinite(v):
        raise ConfigError(f"{where} contains NaN or infinite entries")
    if abs(v) > LIMITS.max_entry:
        raise _too_large(where, f"{v:.4g}" if isinstance(v, float) else str(v))
