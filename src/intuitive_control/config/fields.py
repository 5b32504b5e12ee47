"""The keys of configuration tables: their declaration (:class:`Field`) and typed values, each
error one sentence that names the key."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from ..checks import ConfigError

__all__ = ["Field", "check_keys", "value"]


@dataclass(frozen=True)
class Field:
    """One key of a table.

    Parameters
    ----------
    kind : str
        ``"number"``, ``"integer"``, ``"bool"``, ``"string"``, ``"choice"`` (a string from
        ``choices``), ``"strings"`` (a list of strings), ``"matrix"``, ``"vector"``,
        ``"weight"`` (number, diagonal list or matrix), ``"function"`` (a built-in name or
        ``"module:function"``) or ``"table"``.
    doc : str
        Meaning, for the reference table.
    default : str
        Default as shown in the reference table (``"required"`` for required keys).
    low, high : float, optional
        Inclusive bounds of a number (``low`` exclusive with ``low_open``).
    low_open : bool
        Require ``value > low``.
    choices : tuple of str
        Allowed strings of a ``"choice"``.
    """

    kind: str
    doc: str
    default: str = ""
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    choices: tuple[str, ...] = ()

    @property
    def required(self) -> bool:
        """``True`` when the key has no default."""
        return self.default == "required"

    def range_text(self) -> str:
        """The allowed values in words (for the reference table)."""
        if self.kind == "choice":
            return " or ".join(f'`"{c}"`' for c in self.choices)
        if self.low is None and self.high is None:
            return {"integer": "whole number", "number": "number"}.get(self.kind, self.kind)
        parts = []
        if self.low is not None:
            parts.append(f"{'>' if self.low_open else '>='} {self.low:g}")
        if self.high is not None:
            parts.append(f"<= {self.high:g}")
        return ("whole number " if self.kind == "integer" else "") + ", ".join(parts)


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
