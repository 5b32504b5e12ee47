"""The record of one published plant model, and the publications several models share."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "DAVISON_1990",
    "HUNG_MACFARLANE_1982",
    "SKOGESTAD_POSTLETHWAITE_1996",
    "PublishedModel",
    "matrix",
]

HUNG_MACFARLANE_1982 = (
    'Y. S. Hung and A. G. J. MacFarlane, "Multivariable Feedback: A Quasi-Classical '
    'Approach", Lecture Notes in Control and Information Sciences 40, Springer, 1982'
)
DAVISON_1990 = (
    'E. J. Davison (ed.), "Benchmark Problems for Control System Design", Report of the IFAC '
    "Theory Committee, 1990"
)
SKOGESTAD_POSTLETHWAITE_1996 = (
    'S. Skogestad and I. Postlethwaite, "Multivariable Feedback Control: Analysis and '
    'Design", Wiley, 1996'
)


@dataclass(frozen=True)
class PublishedModel:
    """One published linearized plant.

    Attributes
    ----------
    key : str
        Its name in COMPleib (``AC1``, ``HE4``, ...).
    title : str
        What it models.
    kind : str
        ``aircraft``, ``helicopter``, ``flexible structure``, ``engine``, ``process`` or
        ``other``.
    source : str
        The original publication, as COMPleib cites it (authors, title, venue, year, pages).
    A : ndarray, shape (n, n)
        State matrix.
    B : ndarray, shape (n, m)
        Control input matrix.
    """

    key: str
    title: str
    kind: str
    source: str
    A: np.ndarray
    B: np.ndarray

    @property
    def name(self) -> str:
        """Scenario name: ``lit-<key>`` in lower case."""
        return f"lit-{self.key.lower()}"


def matrix(rows) -> np.ndarray:
    """A matrix written as its rows.

    Parameters
    ----------
    rows : list of list of float
        The matrix, row by row.
    """
    return np.array(rows, dtype=float)
