"""One number the seed reports beside ours and the truth: the rows of the report's tables.

:func:`compare` makes a :class:`Comparison` from a :class:`~.seed.Reported` value, ours and
the truth: the errors of both against the truth (Frobenius norm of the difference, the
absolute difference for a scalar) and their ratio. The seed's error is the one it states where
it states one (its ``P_i`` errors), otherwise that of its printed value, which carries the
rounding of its 4 decimals (up to ``0.5e-4`` per entry). :func:`comparison_table` lays rows
out as a document table; :meth:`Comparison.to_dict` is their plain-data form in
``results.json``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .document import Matrix, Table
from .seed import Reported

__all__ = ["COLUMNS", "Comparison", "compare", "comparison_table", "format_value"]

#: Columns of a comparison table.
COLUMNS = (
    "quantity",
    "seed",
    "ours",
    "truth",
    "‖seed − truth‖",
    "‖ours − truth‖",
    "ours / seed error",
    "seed line",
)

#: Format of the errors and their ratio.
ERROR_FORMAT = ".2e"

#: What an empty cell shows.
EMPTY = "—"


def _plain(value):
    if value is None:
        return None
    array = np.asarray(value, dtype=float)
    if array.ndim == 0:
        return float(array) if np.isfinite(array) else None
    return [_plain(v) for v in array]


def _error(value, truth) -> float | None:
    if value is None or truth is None:
        return None
    a, b = np.asarray(value, dtype=float), np.asarray(truth, dtype=float)
    if a.shape != b.shape:
        raise ValueError(f"shapes differ: {a.shape} against the truth's {b.shape}")
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        return None
    return float(np.linalg.norm(a - b))


@dataclass(frozen=True)
class Comparison:
    """A table row: a quantity the seed reports, ours, the truth and the errors.

    Parameters
    ----------
    quantity : str
        What it is, with its unit.
    seed : float or list, optional
        The seed's value (a matrix as nested lists).
    seed_line : int, optional
        Line of the seed's text that prints it.
    ours : float or list, optional
        Our value (``None`` where this run has none).
    truth : float or list, optional
        The true value (``None`` where there is none, e.g. a stage time).
    seed_error : float, optional
        The seed's error against the truth.
    seed_error_stated : bool
        Whether the seed states that error (at ``seed_error_line``) rather than it being
        computed from its printed value.
    seed_error_line : int, optional
        Line of the stated error.
    our_error : float, optional
        Our error against the truth.
    fmt : str
        Format of the values' entries (``".4f"``, the seed's 4 decimals, by default).
    """

    quantity: str
    seed: float | list | None
    seed_line: int | None
    ours: float | list | None
    truth: float | list | None
    seed_error: float | None
    seed_error_stated: bool
    seed_error_line: int | None
    our_error: float | None
    fmt: str = ".4f"

    @property
    def ratio(self) -> float | None:
        """``our_error / seed_error`` (``None`` without both, or for a zero seed error)."""
        if self.our_error is None or not self.seed_error:
            return None
        return self.our_error / self.seed_error

    def to_dict(self) -> dict:
        """The row as plain data (``results.json``)."""
        return {
            "quantity": self.quantity,
            "seed": self.seed,
            "seed_line": self.seed_line,
            "ours": self.ours,
            "truth": self.truth,
            "seed_error": self.seed_error,
            "seed_error_stated": self.seed_error_stated,
            "seed_error_line": self.seed_error_line,
            "our_error": self.our_error,
            "ratio": self.ratio,
            "format": self.fmt,
        }

    def cells(self) -> tuple:
        """The row's cells in the order of :data:`COLUMNS`."""
        seed_error = format_value(self.seed_error, ERROR_FORMAT)
        if self.seed_error_stated:
            seed_error += " (stated)"
        lines = [line for line in (self.seed_line, self.seed_error_line) if line is not None]
        return (
            self.quantity,
            format_value(self.seed, self.fmt),
            format_value(self.ours, self.fmt),
            format_value(self.truth, self.fmt),
            seed_error,
            format_value(self.our_error, ERROR_FORMAT),
            format_value(self.ratio, ERROR_FORMAT),
            "l. " + ", ".join(map(str, lines)) if lines else EMPTY,
        )


def compare(
    quantity: str,
    reported: Reported | None,
    ours,
    truth=None,
    *,
    our_error: float | None = None,
    fmt: str = ".4f",
) -> Comparison:
    """A :class:`Comparison` of the seed's ``reported`` value with ours and the truth.

    Parameters
    ----------
    quantity : str
        What it is, with its unit.
    reported : Reported, optional
        What the seed prints (``None``: nothing).
    ours : float or array_like, optional
        Our value (``None``: this run has none).
    truth : float or array_like, optional
        The true value (``None``: there is none).
    our_error : float, optional
        Our error as the run's record states it (computed from ``ours`` and ``truth`` by
        default).
    fmt : str
        Format of the entries of the values.
    """
    seed = None if reported is None else reported.value
    stated = reported is not None and reported.error is not None
    seed_error = reported.error if stated else _error(seed, truth)
    if our_error is None:
        our_error = _error(ours, truth)
    return Comparison(
        quantity=quantity,
        seed=_plain(seed),
        seed_line=None if reported is None else reported.line,
        ours=_plain(ours),
        truth=_plain(truth),
        seed_error=seed_error,
        seed_error_stated=stated,
        seed_error_line=reported.error_line if stated else None,
        our_error=our_error,
        fmt=fmt,
    )


def _number(value, fmt: str) -> str:
    if value is None or not np.isfinite(value):
        return EMPTY
    text = format(value, fmt)
    return text.lstrip("-") if float(text) == 0 else text


def format_value(value, fmt: str):
    """A scalar as text, a vector or matrix as a :class:`~.document.Matrix` of texts.

    Parameters
    ----------
    value : float or array_like, optional
        What to format (``None`` and non-finite entries show as a dash).
    fmt : str
        Format of each entry.
    """
    if value is None:
        return EMPTY
    array = np.asarray(value, dtype=float)
    if array.ndim == 0:
        return _number(float(array), fmt)
    rows = np.atleast_2d(array)
    return Matrix(tuple(tuple(_number(float(v), fmt) for v in row) for row in rows))


def comparison_table(rows: Sequence[Comparison]) -> Table:
    """The rows as a document table with the :data:`COLUMNS`.

    Parameters
    ----------
    rows : sequence of Comparison
        The table's rows, in order.
    """
    return Table(COLUMNS, [row.cells() for row in rows], name="comparison")
