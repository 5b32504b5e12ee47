"""Tie rules: choices between candidates whose figures may differ only by rounding.

The controller chooses between candidates by figures it computes from the data: the
standard errors of two estimates of one ``P``, or how well each phase's windows determine the
least-squares model. On clean windows such figures are rounding residue (relative standard
errors near ``1e-13``), and which candidate is smaller then depends on the BLAS kernel that
summed them, not on the data. So every such choice has a fixed order of preference, and a
later candidate displaces an earlier one only when its figure is smaller by
:data:`TIE_FACTOR`: a factor that the same computation on another kernel does not produce
(kernels move these figures by 1.5 to 14 %; the choices they decide differ by factors of
3.5 to 6e7 on the built-in and benchmark plants, docs/method.md, "Decisions and rounding").
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["TIE_FACTOR", "displaces", "preferred"]

#: A candidate displaces a preferred one only when its figure is smaller by this factor.
TIE_FACTOR = 2.0


def displaces(candidate: float, incumbent: float, *, factor: float = TIE_FACTOR) -> bool:
    """Whether ``candidate`` is smaller than ``incumbent`` by more than ``factor``.

    Parameters
    ----------
    candidate, incumbent : float
        Figures where smaller is better (``nan`` and ``inf`` never displace).
    factor : float
        The margin that rounding cannot produce.
    """
    return bool(np.isfinite(candidate) and factor * candidate < incumbent)


def preferred(figures: Sequence[float], *, factor: float = TIE_FACTOR) -> int:
    """Index of the first figure within ``factor`` of the smallest finite one (``0`` when
    none is finite): candidates come in order of preference, and a later one wins only by
    more than ``factor``.

    Parameters
    ----------
    figures : sequence of float
        One figure per candidate, smaller is better.
    factor : float
        The margin that rounding cannot produce.
    """
    values = np.asarray(figures, dtype=float)
    finite = np.isfinite(values)
    if not np.any(finite):
        return 0
    return int(np.flatnonzero(finite & (values <= factor * values[finite].min()))[0])
