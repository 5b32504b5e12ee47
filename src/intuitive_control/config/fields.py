"""Typed values of configuration tables, each error one sentence that names the key."""

from __future__ import annotations

import math
from collections.abc import Mapping

from ..checks import ConfigError

__all__ = ["check_keys", "value"]


def check_keys(table, allowed, where: str) -> None:
    """Raise unless ``table`` is a mapping whose keys all lie in ``allowed``.

    Parameters
    ----------
    table : object
        A parsed TOML table.
    allowed : collection of str
        Keys the table may have.
    where : str
        Name of the table in messages, shown as ``[where]``.
    """
    if not isinstance(table, Mapping):
        raise ConfigError(f"[{where}] must be a table")
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise ConfigError(
            f"unknown key(s) in [{where}]: {', '.join(unknown)} (allowed: "
            f"{', '.join(sorted(allowed))})"
        )


def value(
    value,
    kind: str,
    where: str,
    *,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
):
    """``value`` checked as ``kind`` (``"bool"``, ``"str"``, ``"int"`` or ``"float"``).

    Parameters
    ----------
    value : object
        A parsed TOML value.
    kind : str
        Expected kind.
    where : str
        Dotted key of the value, used in messages.
    low, high : float, optional
        Inclusive bounds for numbers (``low`` exclusive with ``low_open``).
    low_open : bool
        Require ``value > low``.
    """
    if kind == "bool":
        if not isinstance(value, bool):
            raise ConfigError(f"{where} must be true or false")
        return value
    if kind == "str":
        if not isinstance(value, str):
            raise ConfigError(f"{where} must be a string")
        return value
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(f"{where} must be a number")
    if not math.isfinite(value):
        raise ConfigError(f"{where} must be finite")
    if kind == "int":
        if float(value) != int(value):
            raise ConfigError(f"{where} must be a whole number")
        value = int(value)
    else:
        value = float(value)
    if low is not None and (value <= low if low_open else value < low):
        raise ConfigError(f"{where} must be {'>' if low_open else '>='} {low:g}, got {value:g}")
    if high is not None and value > high:
        raise ConfigError(f"{where} must be <= {high:g}, got {value:g}")
    return value
