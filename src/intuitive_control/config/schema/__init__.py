"""The scenario schema: every key of every table, its type, range, default and meaning.

One declaration serves three purposes: :func:`read_table` validates a parsed TOML table against
it (unknown keys, types, ranges, each error one sentence naming the key), the limits of
:data:`~intuitive_control.config.limits.LIMITS` refuse files that would exhaust memory or time
before anything is allocated, and :func:`~.markdown.schema_markdown` writes the reference tables of
``docs/scenarios.md`` (a test checks that the document and the schema agree)::

    python -m intuitive_control.config.schema

The tables are declared by concept: :mod:`~.spec` (what the controller is told),
:mod:`~.tuning` (the settings of its stages) and :mod:`~.simulation` (the simulated plant and
run); :mod:`~.markdown` writes the reference.
"""

from __future__ import annotations

from ...checks import ConfigError
from ..fields import Field, check_keys, value
from ..limits import check_array
from .simulation import SIMULATION_TABLES
from .spec import CASES, SPEC_TABLES
from .tuning import TUNING_TABLES

__all__ = [
    "CASES",
    "SCHEMA",
    "Field",
    "read_table",
]

#: Every table of a scenario file, by name, with its keys in the order of the reference.
SCHEMA: dict[str, dict[str, Field]] = {**SPEC_TABLES, **TUNING_TABLES, **SIMULATION_TABLES}

_SCALARS = {"number": "float", "integer": "int", "bool": "bool", "string": "str"}


def read_table(table, name: str, where: str | None = None, *, schema=None) -> dict:
    """Check ``table`` against the schema's table ``name``; return its scalar values converted.

    Unknown keys, values of the wrong type and numbers out of range raise a one-line
    :class:`ConfigError` naming the key. Matrices, vectors, weights and subtables are returned
    as given (after :func:`check_array` for the array kinds); the caller knows their shapes.

    Parameters
    ----------
    table : mapping
        A parsed TOML table.
    name : str
        A key of :data:`SCHEMA` (or of ``schema``).
    where : str, optional
        Name of the table in messages; ``name`` by default.
    schema : dict, optional
        Another schema of the same form (for plant models with their own tables).
    """
    fields = (schema or SCHEMA)[name]
    where = name if where is None else where
    check_keys(table, fields, where)
    out = {}
    for key, raw in table.items():
        f = fields[key]
        dotted = key if where == "top level" else f"{where}.{key}"
        if f.kind in _SCALARS:
            out[key] = value(
                raw, _SCALARS[f.kind], dotted, low=f.low, high=f.high, low_open=f.low_open
            )
        elif f.kind == "choice":
            if not isinstance(raw, str) or raw not in f.choices:
                raise ConfigError(f"{dotted} must be one of {', '.join(f.choices)}, got {raw!r}")
            out[key] = raw
        elif f.kind == "strings":
            if not isinstance(raw, list) or not all(isinstance(v, str) for v in raw):
                raise ConfigError(f"{dotted} must be a list of strings")
            out[key] = raw
        elif f.kind in ("matrix", "vector", "weight"):
            check_array(raw, dotted)
            out[key] = raw
        elif f.kind == "function":
            if not (isinstance(raw, str) or callable(raw)):
                raise ConfigError(f"{dotted} must be a name or 'module:function' string")
            out[key] = raw
        else:
            out[key] = raw
    return out
