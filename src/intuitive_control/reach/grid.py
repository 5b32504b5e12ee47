"""The HJ grid: its box and points per axis, fitted to the tube, and its memory estimate."""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..checks import ConfigError
from .sets import float_tuple
from .settings import ReachSettings, check_plant

__all__ = ["GridSpec", "axis_speeds", "check_memory", "estimate_hj_bytes", "fit_grid"]


@dataclass(frozen=True)
class GridSpec:
    """A uniform grid on the box ``[lo, hi]`` with ``shape`` points (ends included).

    Parameters
    ----------
    lo, hi : sequence of float
        Corners of the box.
    shape : sequence of int
        Points per axis (at least 2).
    """

    lo: tuple[float, ...]
    hi: tuple[float, ...]
    shape: tuple[int, ...]

    def __post_init__(self):
        object.__setattr__(self, "lo", float_tuple(self.lo, "grid lo"))
        object.__setattr__(self, "hi", float_tuple(self.hi, "grid hi", len(self.lo)))
        object.__setattr__(self, "shape", tuple(int(s) for s in self.shape))
        if len(self.shape) != len(self.lo) or min(self.shape) < 2:
            raise ConfigError(f"grid shape {self.shape} does not fit a box of {len(self.lo)} axes")

    @property
    def ndim(self) -> int:
        """Number of axes."""
        return len(self.shape)

    @property
    def points(self) -> int:
        """Number of grid points (an exact integer, however large)."""
        return math.prod(self.shape)

    @property
    def spacings(self) -> tuple[float, ...]:
        """Spacing per axis."""
        return tuple(
            (b - a) / (k - 1) for a, b, k in zip(self.lo, self.hi, self.shape, strict=True)
        )

    @property
    def cell_volume(self) -> float:
        """Volume of one grid cell."""
        return float(np.prod(self.spacings))

    def coordinates(self) -> tuple[np.ndarray, ...]:
        """One coordinate vector per axis."""
        return tuple(
            np.linspace(a, b, k) for a, b, k in zip(self.lo, self.hi, self.shape, strict=True)
        )

    def to_dict(self) -> dict:
        """Plain-data form (JSON-serializable)."""
        return {
            "lo": list(self.lo),
            "hi": list(self.hi),
            "shape": list(self.shape),
            "spacings": list(self.spacings),
            "points": self.points,
        }


def estimate_hj_bytes(
    shape: Sequence[int],
    *,
    accuracy: str = "high",
    float64: bool = False,
    dissipation: str = "global",
) -> int:
    """Estimated peak memory (bytes) of one HJ solve on a grid of ``shape``.

    Parameters
    ----------
    shape : sequence of int
        Grid points per axis.
    accuracy : str
        Spatial accuracy of the scheme.
    float64 : bool
        Double instead of single precision.
    dissipation : str
        Dissipation scheme (local schemes keep more arrays alive).

    Notes
    -----
    About ``12 + 9 n`` values per grid point are alive at once (value, Runge-Kutta stages,
    grid states, left and right gradients, dissipation and Hamiltonian terms per axis), ``7 n``
    more with local Lax-Friedrichs dissipation (the per-point gradient boxes), plus the
    float64 copy of the result. Fitted to the peak resident memory of 4-D solves of 0.2 to
    2.8 million points above the interpreter's baseline (about 360 MiB with JAX loaded),
    float32 and float64, within 15 %. ``accuracy`` matters little and is accepted for
    symmetry with the settings. The count is exact integer arithmetic, so that absurd grids
    are refused rather than overflowing.
    """
    n = len(shape)
    points = math.prod(int(s) for s in shape)
    item = 8 if float64 else 4
    values = 12 + 9 * n + (7 * n if dissipation != "global" else 0)
    return int(points * (item * values + 8))


def check_memory(grid: GridSpec, settings: ReachSettings) -> None:
    """Raise a :class:`ConfigError` if the HJ solve on ``grid`` would exceed the memory limit.

    Parameters
    ----------
    grid : GridSpec
        The grid of the solve.
    settings : ReachSettings
        Scheme, precision, dissipation and ``max_memory_bytes``.
    """
    need = estimate_hj_bytes(
        grid.shape,
        accuracy=settings.accuracy,
        float64=settings.float64,
        dissipation=settings.dissipation,
    )
    if need > settings.max_memory_bytes:
        raise ConfigError(
            f"grid {'x'.join(map(str, grid.shape))} ({grid.points:,} points) would need about "
            f"{need / 2**30:.2f} GiB for the HJ solve (estimate), more than max_memory_bytes = "
            f"{settings.max_memory_bytes / 2**30:.2f} GiB; use a smaller grid or raise the limit"
        )


def fit_grid(
    bbox_lo: Sequence[float],
    bbox_hi: Sequence[float],
    settings: ReachSettings | None = None,
    *,
    speeds: Sequence[float] | None = None,
) -> GridSpec:
    """The HJ grid for a tube with bounding box ``[bbox_lo, bbox_hi]``.

    Parameters
    ----------
    bbox_lo, bbox_hi : sequence of float
        Bounding box of the tube.
    settings : ReachSettings, optional
        Grid budget, layout and margins (defaults: ``ReachSettings()``).
    speeds : sequence of float, optional
        Largest characteristic speed per axis, for the "speed" layout.

    Notes
    -----
    By default the grid covers the box plus ``settings.margin_cells`` cells on every side
    (``fit_domain=False``: a cube 25 % wider than the box's widest side; ``domain``: that box,
    which must contain the tube's). An int ``grid = N`` is spread over the axes according to
    ``settings.layout``; "speed" needs ``speeds``, the largest characteristic speed per axis
    (:func:`axis_speeds`), and falls back to "equal" without it.

    Raises
    ------
    ConfigError
        If an explicit domain does not contain the tube's box, or the grid is too coarse.
    """
    settings = settings or ReachSettings()
    blo = np.array(float_tuple(bbox_lo, "bounding box lo"))
    bhi = np.array(float_tuple(bbox_hi, "bounding box hi", len(blo)))
    n = len(blo)
    g = settings.grid
    layout = settings.layout
    weights = np.ones(n)
    if layout == "speed" and speeds is not None:
        sp = np.asarray(speeds, dtype=float)
        weights = 1.0 / np.maximum(sp, 1e-9 * max(sp.max(), 1e-300))
        weights /= weights.max()
    if settings.domain is not None or not settings.fit_domain:
        if settings.domain is not None:
            lo, hi = np.array(settings.domain[0]), np.array(settings.domain[1])
            if len(lo) != n:
                raise ConfigError(f"domain has {len(lo)} coordinates, the tube {n}")
            if np.any(blo < lo) or np.any(bhi > hi):
                raise ConfigError(
                    f"the tube's bounding box [{np.round(blo, 4).tolist()}, "
                    f"{np.round(bhi, 4).tolist()}] is not inside the domain "
                    f"[{list(lo)}, {list(hi)}]; the HJ tube would be cut at the grid's edge"
                )
        else:
            mid = (blo + bhi) / 2
            half = 1.25 * np.max(bhi - blo) / 2
            lo, hi = mid - half, mid + half
        if isinstance(g, int) and layout != "cube":
            shape = _budget_shape(hi - lo, g**n, 0.0, weights)
        else:
            shape = (g,) * n if isinstance(g, int) else tuple(g)
        return GridSpec(tuple(lo), tuple(hi), shape)
    margin = float(settings.margin_cells)
    ext = np.maximum(bhi - blo, 1e-12)
    if isinstance(g, int) and layout != "cube":
        shape = _budget_shape(ext, g**n, margin, weights)
    else:
        shape = (g,) * n if isinstance(g, int) else tuple(g)
        if min(shape) - 1 - 2 * margin < 2:
            raise ConfigError(
                f"grid {shape} leaves fewer than 2 cells inside a margin of {margin} cells"
            )
    h = ext / (np.array(shape) - 1 - 2 * margin)
    return GridSpec(tuple(blo - margin * h), tuple(bhi + margin * h), shape)


def axis_speeds(A, B, u_lo, u_hi, bbox_lo, bbox_hi) -> np.ndarray:
    """Largest ``|A x + B u|_i`` bound ``|A x|_i + |B|_i max|u|`` over the box, per axis.

    Parameters
    ----------
    A, B : array_like
        Plant matrices.
    u_lo, u_hi : sequence of float
        Input box.
    bbox_lo, bbox_hi : sequence of float
        The state box.
    """
    A, B = check_plant(A, B)
    umax = np.maximum(np.abs(np.asarray(u_lo, float)), np.abs(np.asarray(u_hi, float)))
    corners = np.array(list(itertools.product(*zip(bbox_lo, bbox_hi, strict=True))))
    return np.abs(corners @ A.T).max(axis=0) + np.abs(B) @ umax


def _budget_shape(
    ext: np.ndarray, budget: int, margin: float, weights: np.ndarray | None = None
) -> tuple[int, ...]:
    """Per-axis point counts, spacing ``h * weights``, at most ``budget`` points in all."""
    pad = math.ceil(2 * margin)
    w = np.ones(len(ext)) if weights is None else np.asarray(weights, dtype=float)

    def shape_for(h):
        return np.maximum(7, np.ceil(ext / (h * w) - 1e-9).astype(np.int64) + 1 + pad)

    lo_h, hi_h = 1e-9 * ext.max(), ext.max()
    for _ in range(100):
        mid = math.sqrt(lo_h * hi_h)
        if np.prod(shape_for(mid).astype(float)) > budget:
            lo_h = mid
        else:
            hi_h = mid
    return tuple(int(v) for v in shape_for(hi_h))
