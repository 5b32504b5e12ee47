"""Volumes of level sets ``{V <= 0}`` on a grid and relative volume differences."""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np

from ..checks import ConfigError

__all__ = ["generalized_volume", "volume_difference_percent"]


def _subcell_fractions(values: np.ndarray, spacings: Sequence[float]) -> np.ndarray:
    """Fraction of each point's cell where the linear model of ``values`` is <= 0."""
    V = np.asarray(values, dtype=float)
    n = V.ndim
    h = np.asarray(spacings, dtype=float)
    grads = np.gradient(V, *h) if n > 1 else [np.gradient(V, h[0])]
    a = np.stack([np.abs(gi) * hi for gi, hi in zip(grads, h, strict=True)], axis=-1)
    frac = (V <= 0).astype(float)
    near = np.abs(V) < a.sum(-1) / 2
    if not near.any():
        return frac
    an = a[near]
    vn = V[near]
    an = np.maximum(an, 1e-4 * an.max(-1, keepdims=True) + 1e-300)
    z = an.sum(-1) / 2 - vn
    # P(sum a_i U_i <= z), U_i uniform on [0, 1]: inclusion-exclusion over the corners
    tot = np.zeros_like(z)
    for corner in itertools.product((0, 1), repeat=n):
        c = np.array(corner)
        tot += (-1) ** int(c.sum()) * np.clip(z - an @ c, 0, None) ** n
    frac[near] = np.clip(tot / (math.factorial(n) * an.prod(-1)), 0.0, 1.0)
    return frac


def generalized_volume(values, spacings: Sequence[float], *, subcell: bool = True) -> float:
    """Volume of ``{V <= 0}`` from grid values.

    Parameters
    ----------
    values : array_like
        Values on a uniform grid (one array axis per state).
    spacings : sequence of float
        Grid spacing per axis.
    subcell : bool, optional
        With ``True`` (default) each point contributes the fraction of its cell (the box of
        half a spacing around it) where the linear interpolation of ``V`` (central-difference
        gradient) is <= 0, computed exactly as the distribution of a sum of uniforms. With
        ``False``: the number of points with ``V <= 0`` times the cell volume.

    Returns
    -------
    float
    """
    V = np.asarray(values, dtype=float)
    if V.ndim != len(spacings):
        raise ConfigError(f"values have {V.ndim} axes but {len(spacings)} spacings were given")
    cell = float(np.prod(spacings))
    if not subcell:
        return float(np.count_nonzero(V <= 0)) * cell
    return float(_subcell_fractions(V, spacings).sum()) * cell


def volume_difference_percent(volume_identified: float, volume_true: float) -> float:
    """``100 (V_identified - V_true) / V_true``.

    Parameters
    ----------
    volume_identified, volume_true : float
        Tube volumes.
    """
    if not volume_true > 0:
        raise ConfigError(f"the true volume must be positive, got {volume_true}")
    return 100.0 * (float(volume_identified) - float(volume_true)) / float(volume_true)
