"""Forward reachable sets and reach tubes of linear plants.

Two independent computations of the set of states that ``xdot = A x + B u`` can reach from an
initial set ``X0`` (a ball or a box) with the input in a box ``U`` during ``[0, T]``:

* **Hamilton-Jacobi level sets** (:func:`hj_reach_tube`), solved on a grid with
  ``hj_reachability`` (JAX on CPU). The value function starts as a level-set function of ``X0``
  and follows ``dV/dt = -max(H, 0)`` with ``H = max_u grad(V)'(A x + B u)``, so ``{V <= 0}``
  grows into the tube ``union over s <= T of X(s)``; the optimal input is bang-bang.
* **The exact reference** (:class:`ExactReach`), NumPy/SciPy only: the support function of
  ``X(t) = e^{At} X0 (+) int_0^t e^{As} B U ds`` (piecewise-quadratic interpolation of
  ``e^{As} B``, integrated exactly), and membership and signed distance of arbitrary points to
  ``X(t)`` and to the tube.

:func:`compare_models` computes the tubes of a true and an identified model on one grid, their
volumes and percentage difference, and the HJ error against the exact reference;
:func:`plot_reach` draws the figures. JAX, ``hj_reachability`` and scikit-image are optional
(``pip install 'intuitive-control[reach]'``) and imported only when needed.

Sign and time conventions (checked on ``A = 0, B = I``, where the tube is the Minkowski sum of
the initial ball and ``T U``): ``hj_reachability`` integrates ``V <- V - dt * post(H)`` forward
in time, so the growing tube needs ``post(H) = max(H, 0)`` with the control maximizing ``H``.
The helperOC form ``min(H, 0)`` belongs to the negated Hamiltonian of backward solves; used
literally with a forward solve it leaves the initial set unchanged.
"""

from __future__ import annotations

import itertools
import json
import math
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy.linalg import expm
from scipy.spatial import cKDTree
from scipy.special import ndtri

from ..checks import ConfigError

__all__ = [
    "ACCURACIES",
    "DISSIPATIONS",
    "INSTALL_HINT",
    "LAYOUTS",
    "Ball",
    "Box",
    "ExactReach",
    "GridSpec",
    "HJTube",
    "ReachSettings",
    "compare_hj_exact",
    "compare_models",
    "estimate_hj_bytes",
    "axis_speeds",
    "fit_grid",
    "generalized_volume",
    "hj_reach_tube",
    "initial_set_from_dict",
    "load_result",
    "plot_reach",
    "save_result",
    "volume_difference_percent",
]

INSTALL_HINT = "pip install 'intuitive-control[reach]'"

#: Accuracy names of ``hj_reachability.SolverSettings.with_accuracy``: spatial scheme and
#: Runge-Kutta order (first order + RK1, ENO2 + RK2, WENO3 + RK3, WENO5 + RK3).
ACCURACIES = ("low", "medium", "high", "very_high")


#: Lax-Friedrichs dissipation: "global" (the library default; the bound on |dH/dp| is taken
#: over all gradients on the grid), "local" (gradients at the point and its neighbours along
#: each axis) and "local_local" (only the point's one-sided gradients, the least dissipative).
DISSIPATIONS = ("global", "local", "local_local")

#: Ways to spread an int grid budget over the axes (see ``ReachSettings.layout``).
LAYOUTS = ("speed", "equal", "cube")

_HARRIER_STATES = ("v [ft/s]", "p [deg/s]", "r [deg/s]", "phi [deg]")


# --------------------------------------------------------------------------------------------
# Sets and settings
# --------------------------------------------------------------------------------------------


def _float_tuple(value, name: str, size: int | None = None) -> tuple[float, ...]:
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{name} must be a sequence of numbers, got {value!r}") from exc
    if size is not None and arr.size != size:
        raise ConfigError(f"{name} must have {size} entries, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} must be finite, got {arr.tolist()}")
    return tuple(float(v) for v in arr)


@dataclass(frozen=True)
class Ball:
    """Euclidean ball ``{x : |x - center| <= radius}``.

    Parameters
    ----------
    center : sequence of float, optional
        Center; ``None`` (default) means the origin of whatever dimension the plant has.
    radius : float, optional
        Radius, > 0 (default 1).

    Raises
    ------
    ConfigError
        If the radius is not a positive finite number or the center is not finite.
    """

    center: tuple[float, ...] | None = None
    radius: float = 1.0

    def __post_init__(self):
        r = float(self.radius)
        if not (math.isfinite(r) and r > 0):
            raise ConfigError(f"initial ball radius must be a positive finite number, got {r}")
        object.__setattr__(self, "radius", r)
        if self.center is not None:
            object.__setattr__(self, "center", _float_tuple(self.center, "initial ball center"))

    def resolved(self, n: int) -> Ball:
        """The same ball with an explicit center of dimension ``n``."""
        if self.center is None:
            return Ball((0.0,) * n, self.radius)
        if len(self.center) != n:
            raise ConfigError(
                f"initial ball center has {len(self.center)} entries but the plant has {n} states"
            )
        return self

    def to_dict(self) -> dict:
        """Plain-data form (``{"type": "ball", "center": ..., "radius": ...}``)."""
        return {"type": "ball", "center": self.center, "radius": self.radius}


@dataclass(frozen=True)
class Box:
    """Axis-aligned box ``{x : lo <= x <= hi}`` with ``lo < hi`` in every coordinate.

    Parameters
    ----------
    lo, hi : sequence of float
        Lower and upper corners.

    Raises
    ------
    ConfigError
        If ``lo`` and ``hi`` differ in length, are not finite, or ``lo >= hi`` somewhere.
    """

    lo: tuple[float, ...]
    hi: tuple[float, ...]

    def __post_init__(self):
        lo = _float_tuple(self.lo, "initial box lo")
        hi = _float_tuple(self.hi, "initial box hi")
        if len(lo) != len(hi):
            raise ConfigError(f"initial box lo has {len(lo)} entries but hi has {len(hi)}")
        bad = [i for i in range(len(lo)) if not lo[i] < hi[i]]
        if bad:
            i = bad[0]
            raise ConfigError(
                f"initial box needs lo < hi in every coordinate; coordinate {i} has "
                f"lo={lo[i]} >= hi={hi[i]}"
            )
        object.__setattr__(self, "lo", lo)
        object.__setattr__(self, "hi", hi)

    def resolved(self, n: int) -> Box:
        """Check the dimension against ``n`` and return ``self``."""
        if len(self.lo) != n:
            raise ConfigError(f"initial box has {len(self.lo)} coordinates but the plant has {n}")
        return self

    @property
    def center(self) -> tuple[float, ...]:
        return tuple((a + b) / 2 for a, b in zip(self.lo, self.hi, strict=True))

    def to_dict(self) -> dict:
        """Plain-data form (``{"type": "box", "lo": ..., "hi": ...}``)."""
        return {"type": "box", "lo": self.lo, "hi": self.hi}


def initial_set_from_dict(data: Mapping) -> Ball | Box:
    """Build a :class:`Ball` or :class:`Box` from the plain data of ``to_dict``.

    Parameters
    ----------
    data : mapping
        ``{"type": "ball", "center": ..., "radius": ...}`` or ``{"type": "box", "lo", "hi"}``.
    """
    kind = str(data.get("type", "ball")).lower()
    if kind == "ball":
        return Ball(data.get("center"), data.get("radius", 1.0))
    if kind == "box":
        return Box(data["lo"], data["hi"])
    raise ConfigError(f"initial set type must be 'ball' or 'box', got {kind!r}")


@dataclass(frozen=True)
class ReachSettings:
    """Immutable settings of a reach-tube computation.

    The defaults are the seed's Harrier settings (unit ball around the origin, horizon 0.3 s,
    ``|delta_a| <= 0.5``, ``|delta_r| <= 5``) with solver settings tuned for about 1 % volume
    accuracy in under a minute on two cores (see ``docs/reachability.md``). Named factories:
    :meth:`harrier`, :meth:`with_accuracy`, :meth:`baseline`, :meth:`quick`.

    Parameters
    ----------
    horizon : float
        Final time ``T`` > 0 in seconds.
    u_lo, u_hi : sequence of float
        Input box ``u_lo <= u <= u_hi`` (one entry per input; ``u_lo <= u_hi``).
    initial_set : Ball or Box
        Initial set ``X0``.
    grid : int or sequence of int
        With ``layout`` "equal" or "speed" an int ``N`` is a budget of ``N**n`` grid points;
        with "cube" it is ``N`` points per axis. A sequence gives the points per axis.
    layout : {"speed", "equal", "cube"}
        How an int ``grid`` is spread over the axes: spacing proportional to the inverse of
        the largest characteristic speed ``|A x| + |B| max|u|`` on each axis ("speed", which
        balances the numerical dissipation of the axes), equal spacing ("equal"), or the same
        number of points on every axis ("cube").
    fit_domain : bool
        Fit the grid to the tube's bounding box (default). ``False``: a cube centered on the
        box, 25 % larger than its widest side (untuned use, for benchmarks).
    initial_value : {"squared", "distance"}
        Level-set function of a ball ``X0``: ``(|x - c|^2 - r^2) / (2 r)`` (smooth, default) or
        the signed distance ``|x - c| - r`` (a cone point at the center). Boxes always use the
        signed distance.
    margin_cells : float
        Cells between the tube's bounding box and the edge of the fitted grid (>= 1).
    domain : pair of sequences, optional
        Explicit grid box ``(lo, hi)`` instead of the fitted one.
    accuracy : {"low", "medium", "high", "very_high"}
        ``hj_reachability`` scheme (see :data:`ACCURACIES`).
    dissipation : {"local_local", "local", "global"}
        Lax-Friedrichs dissipation (see :data:`DISSIPATIONS`); "local_local" (default) bounds
        ``|dH/dp|`` with the point's own one-sided gradients, fixing the inputs whose
        switching function keeps its sign there.
    cfl : float
        CFL number in (0, 1].
    float64 : bool
        Solve in double precision (default single).
    subcell : bool
        Volume from the linearly interpolated level set inside each cell (default) rather
        than the count of grid points with ``V <= 0``.
    max_memory_bytes : int
        Refuse grids whose estimated HJ memory exceeds this.
    progress_segments : int
        Number of pieces the horizon is solved in when a progress callback is given.
    exact_samples : int
        Points per randomized quasi-Monte Carlo replicate for the exact volume (power of 2).
    exact_replicates : int
        Independent replicates (for the standard error).
    seed : int
        Seed of all randomness (direction sets and quasi-Monte Carlo scrambling).
    """

    horizon: float = 0.3
    u_lo: tuple[float, ...] = (-0.5, -5.0)
    u_hi: tuple[float, ...] = (0.5, 5.0)
    initial_set: Ball | Box = field(default_factory=Ball)
    grid: int | tuple[int, ...] = 25
    layout: str = "speed"
    fit_domain: bool = True
    initial_value: str = "squared"
    margin_cells: float = 3.0
    domain: tuple[tuple[float, ...], tuple[float, ...]] | None = None
    accuracy: str = "high"
    dissipation: str = "local_local"
    cfl: float = 0.9
    float64: bool = False
    subcell: bool = True
    max_memory_bytes: int = 6 * 2**30
    progress_segments: int = 10
    exact_samples: int = 2**16
    exact_replicates: int = 4
    seed: int = 0

    def __post_init__(self):
        T = float(self.horizon)
        if not (math.isfinite(T) and T > 0):
            raise ConfigError(f"horizon must be a positive finite number of seconds, got {T}")
        object.__setattr__(self, "horizon", T)
        lo = _float_tuple(self.u_lo, "u_lo")
        hi = _float_tuple(self.u_hi, "u_hi")
        if len(lo) != len(hi):
            raise ConfigError(
                f"control set must be a box: u_lo has {len(lo)} entries, u_hi has {len(hi)}"
            )
        bad = [j for j in range(len(lo)) if lo[j] > hi[j]]
        if bad:
            j = bad[0]
            raise ConfigError(
                f"control set must be a box with u_lo <= u_hi; input {j} has "
                f"u_lo={lo[j]} > u_hi={hi[j]}"
            )
        object.__setattr__(self, "u_lo", lo)
        object.__setattr__(self, "u_hi", hi)
        if not isinstance(self.initial_set, (Ball, Box)):
            if isinstance(self.initial_set, Mapping):
                object.__setattr__(self, "initial_set", initial_set_from_dict(self.initial_set))
            else:
                raise ConfigError(
                    f"initial_set must be a Ball or a Box, got {type(self.initial_set).__name__}"
                )
        g = self.grid
        if isinstance(g, (int, np.integer)):
            g = int(g)
            if g < 7:
                raise ConfigError(f"grid must have at least 7 points per axis, got {g}")
        else:
            g = tuple(int(v) for v in g)
            if not g or min(g) < 7:
                raise ConfigError(f"grid must have at least 7 points per axis, got {g}")
        object.__setattr__(self, "grid", g)
        if not (math.isfinite(self.margin_cells) and self.margin_cells >= 1):
            raise ConfigError(f"margin_cells must be >= 1, got {self.margin_cells}")
        if self.domain is not None:
            dlo = _float_tuple(self.domain[0], "domain lo")
            dhi = _float_tuple(self.domain[1], "domain hi", len(dlo))
            if any(a >= b for a, b in zip(dlo, dhi, strict=True)):
                raise ConfigError(f"domain needs lo < hi in every coordinate, got {dlo}, {dhi}")
            object.__setattr__(self, "domain", (dlo, dhi))
        if self.accuracy not in ACCURACIES:
            raise ConfigError(f"accuracy must be one of {ACCURACIES}, got {self.accuracy!r}")
        if self.layout not in LAYOUTS:
            raise ConfigError(f"layout must be one of {LAYOUTS}, got {self.layout!r}")
        if self.initial_value not in ("squared", "distance"):
            raise ConfigError(
                f"initial_value must be 'squared' or 'distance', got {self.initial_value!r}"
            )
        if self.dissipation not in DISSIPATIONS:
            raise ConfigError(
                f"dissipation must be one of {DISSIPATIONS}, got {self.dissipation!r}"
            )
        if not (0 < float(self.cfl) <= 1):
            raise ConfigError(f"cfl must be in (0, 1], got {self.cfl}")
        if int(self.max_memory_bytes) <= 0:
            raise ConfigError("max_memory_bytes must be positive")
        if int(self.progress_segments) < 1:
            raise ConfigError("progress_segments must be >= 1")
        s = int(self.exact_samples)
        if s < 64 or s & (s - 1):
            raise ConfigError(f"exact_samples must be a power of 2 >= 64, got {s}")
        if int(self.exact_replicates) < 2:
            raise ConfigError("exact_replicates must be >= 2 (for a standard error)")

    # -- named factories ---------------------------------------------------------------------

    @classmethod
    def harrier(cls, **overrides) -> ReachSettings:
        """The seed's Harrier settings with the tuned solver (same as ``ReachSettings()``)."""
        return cls(**overrides)

    @classmethod
    def with_accuracy(cls, accuracy: str, **overrides) -> ReachSettings:
        """Settings using ``hj_reachability``'s scheme ``accuracy`` (see :data:`ACCURACIES`).

        ``"medium"`` (ENO2 + RK2) keeps the library's CFL number 0.75: it loses accuracy
        quickly at larger ones.
        """
        if accuracy not in ACCURACIES:
            raise ConfigError(f"accuracy must be one of {ACCURACIES}, got {accuracy!r}")
        base = {"accuracy": accuracy}
        if accuracy in ("low", "medium"):
            base["cfl"] = 0.75
        base.update(overrides)
        return cls(**base)

    @classmethod
    def baseline(cls, **overrides) -> ReachSettings:
        """Untuned ``hj_reachability`` usage, for benchmarks.

        Library default accuracy ``"medium"`` and CFL 0.75, double precision, ``grid`` points
        on every axis of a cube that is 25 % larger than the tube in its widest coordinate
        (no fitting to the tube), and the plain count of grid points for the volume.
        """
        base = {
            "accuracy": "medium",
            "cfl": 0.75,
            "float64": True,
            "layout": "cube",
            "fit_domain": False,
            "initial_value": "distance",
            "dissipation": "global",
            "subcell": False,
            "grid": 31,
        }
        base.update(overrides)
        return cls(**base)

    @classmethod
    def quick(cls, **overrides) -> ReachSettings:
        """A coarse grid (budget ``17**n``) for smoke tests; volume errors of a few %."""
        base = {"grid": 17, "exact_samples": 2**14}
        base.update(overrides)
        return cls(**base)

    def replace(self, **changes) -> ReachSettings:
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)

    def to_dict(self) -> dict:
        """Plain-data form (JSON-serializable)."""
        d = asdict(self)
        d["initial_set"] = self.initial_set.to_dict()
        d["grid"] = self.grid if isinstance(self.grid, int) else list(self.grid)
        return d

    @classmethod
    def from_dict(cls, data: Mapping) -> ReachSettings:
        """Inverse of :meth:`to_dict` (unknown keys raise ``ConfigError``)."""
        data = dict(data)
        known = set(cls.__dataclass_fields__)
        unknown = sorted(set(data) - known)
        if unknown:
            raise ConfigError(f"unknown reach settings: {unknown}")
        if "initial_set" in data and isinstance(data["initial_set"], Mapping):
            data["initial_set"] = initial_set_from_dict(data["initial_set"])
        if "domain" in data and data["domain"] is not None:
            data["domain"] = (tuple(data["domain"][0]), tuple(data["domain"][1]))
        if isinstance(data.get("grid"), list):
            data["grid"] = tuple(data["grid"])
        return cls(**data)


def _check_plant(A, B) -> tuple[np.ndarray, np.ndarray]:
    try:
        A = np.array(A, dtype=float, ndmin=2)
        B = np.array(B, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ConfigError("A and B must be numeric matrices") from exc
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise ConfigError(f"A must be a square matrix, got shape {A.shape}")
    n = A.shape[0]
    if B.ndim == 1 and B.size == n:
        B = B.reshape(n, 1)
    if B.ndim != 2 or B.shape[0] != n:
        raise ConfigError(f"B must have {n} rows like A, got shape {B.shape}")
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B))):
        raise ConfigError("A and B must be finite")
    return A, B


def _check_against_plant(settings: ReachSettings, n: int, m: int) -> Ball | Box:
    if len(settings.u_lo) != m:
        raise ConfigError(
            f"control set must be a box in R^{m} (B has {m} columns); u_lo/u_hi have "
            f"{len(settings.u_lo)} entries"
        )
    if not isinstance(settings.grid, int) and len(settings.grid) != n:
        raise ConfigError(f"grid gives {len(settings.grid)} axes but the plant has {n} states")
    if settings.domain is not None and len(settings.domain[0]) != n:
        raise ConfigError(
            f"domain has {len(settings.domain[0])} coordinates but the plant has {n} states"
        )
    return settings.initial_set.resolved(n)


# --------------------------------------------------------------------------------------------
# Exact reference (support functions)
# --------------------------------------------------------------------------------------------


def _sobol(d: int, seed_seq: np.random.SeedSequence):
    from scipy.stats import qmc

    gen = np.random.default_rng(seed_seq)
    try:
        return qmc.Sobol(d, scramble=True, rng=gen)
    except TypeError:  # SciPy < 1.15
        return qmc.Sobol(d, scramble=True, seed=gen)


def _sphere_directions(n: int, count: int, seed_seq: np.random.SeedSequence) -> np.ndarray:
    """About ``count`` quasi-uniform unit vectors in R^n, always including ``+-e_i``."""
    eye = np.eye(n)
    axes = np.vstack([eye, -eye])
    if n == 1:
        return axes
    if n == 2:
        ang = (np.arange(count) + 0.5) * (2 * np.pi / count)
        dirs = np.column_stack([np.cos(ang), np.sin(ang)])
    else:
        m = 1 << max(1, math.ceil(math.log2(count)))
        u = _sobol(n, seed_seq).random(m)
        g = ndtri(np.clip(u, 1e-12, 1 - 1e-12))
        dirs = g / np.linalg.norm(g, axis=1, keepdims=True)
    return np.vstack([axes, dirs])


def _stage_sizes(n: int) -> tuple[int, int, int, int]:
    """(coarse count, fine count, fine neighbours, coarse-to-fine seeds) by dimension."""
    if n <= 1:
        return 2, 2, 1, 1
    if n == 2:
        return 64, 2048, 2, 64
    if n == 3:
        return 256, 8192, 12, 64
    if n == 4:
        return 512, 16384, 24, 64
    return 1024, 32768, 32, 64


def _rowdot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", a, b)


def _quadratic_roots(a0: np.ndarray, a1: np.ndarray, a2: np.ndarray):
    """The sign-changing roots in (0, 1) of ``a0 + a1 t + a2 t^2``, sorted (NaN if absent)."""
    size = np.abs(a0) + np.abs(a1) + np.abs(a2)
    quad = np.abs(a2) > 1e-12 * size
    disc = a1 * a1 - 4 * a2 * a0
    qq = -0.5 * (a1 + np.copysign(np.sqrt(np.maximum(disc, 0.0)), a1))
    ok = quad & (disc > 0) & (qq != 0)
    lin = ~quad & (a1 != 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        r1 = np.where(ok, qq / np.where(ok, a2, 1.0), np.nan)
        r2 = np.where(ok, a0 / np.where(ok, qq, 1.0), np.nan)
        r1 = np.where(quad, r1, np.where(lin, -a0 / np.where(lin, a1, 1.0), np.nan))
    r2 = np.where(quad, r2, np.nan)
    r1 = np.where((r1 > 0) & (r1 < 1), r1, np.nan)
    r2 = np.where((r2 > 0) & (r2 < 1), r2, np.nan)
    both = ~(np.isnan(r1) | np.isnan(r2))
    return np.fmin(r1, r2), np.where(both, np.fmax(r1, r2), np.nan)


_MEAN_POWERS = np.array([1.0, 0.5, 1 / 3])


def _abs_quadratic(a: np.ndarray, smooth: np.ndarray | None = None):
    """``int_0^1 |q|`` for quadratics ``q = a0 + a1 t + a2 t^2`` (coefficients on the last axis).

    Returns the integrals, the moments ``w_d = int_0^1 sign(q) t^d`` (d = 0, 1, 2), and the
    sign-changing roots as ``(index, t)`` with ``index`` a tuple of arrays into the leading
    axes. With ``smooth`` (same shape as the integrals), panels without roots use
    ``sqrt(I^2 + smooth^2)`` for ``|I|`` (``I = int q``) and the matching moments.
    """
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    total = a0 + a1 / 2 + a2 / 3
    q1 = a0 + a1 + a2
    with np.errstate(divide="ignore", invalid="ignore"):
        tv = -a1 / (2 * a2)
        inner = (tv > 0) & (tv < 1)
        qv = a0 + np.where(inner, tv * (a1 + a2 * tv), 0.0)
    has = (a0 * q1 < 0) | (inner & (a0 * qv < 0))
    if smooth is None:
        integral = np.abs(total)
        ratio = np.sign(total)
    else:
        root = np.sqrt(total**2 + smooth**2)
        integral = root
        ratio = np.where(root > 0, total / np.where(root > 0, root, 1.0), 0.0)
    moments = ratio[..., None] * _MEAN_POWERS
    idx = np.nonzero(has)
    roots = []
    if idx[0].size:
        b0, b1_, b2_ = a0[idx], a1[idx], a2[idx]
        ra, rb = _quadratic_roots(b0, b1_, b2_)
        b1 = np.where(np.isnan(ra), 1.0, ra)
        b2 = np.where(np.isnan(rb), 1.0, rb)
        h0, h1, h2 = b0, b1_ / 2, b2_ / 3
        g1 = b1 * (h0 + b1 * (h1 + b1 * h2))  # antiderivative at the breakpoints
        g2 = b2 * (h0 + b2 * (h1 + b2 * h2))
        s1, s2, s3 = g1, g2 - g1, (h0 + h1 + h2) - g2
        integral[idx] = np.abs(s1) + np.abs(s2) + np.abs(s3)
        z1, z2, z3 = np.sign(s1), np.sign(s2), np.sign(s3)
        d1, d2 = z1 - z2, z2 - z3
        moments[idx] = np.stack(
            [
                d1 * b1 + d2 * b2 + z3,
                (d1 * b1**2 + d2 * b2**2 + z3) / 2,
                (d1 * b1**3 + d2 * b2**3 + z3) / 3,
            ],
            axis=-1,
        )
        for r in (ra, rb):
            keep = ~np.isnan(r)
            roots.append((tuple(i[keep] for i in idx), r[keep]))
    return integral, moments, roots, has


@dataclass
class _SliceData:
    h_coarse: np.ndarray
    h_fine: np.ndarray
    beta_coarse: float = math.nan
    beta_fine: float = math.nan


class ExactReach:
    """Exact reachable sets of ``xdot = A x + B u`` from support functions.

    ``X(t) = e^{At} X0 (+) int_0^t e^{As} B U ds``: the support function of ``e^{At} X0`` is
    ``l' M c + r |M' l|`` for a ball and ``l' M c + sum_i |(M' l)_i| w_i`` for a box
    (``M = e^{At}``); that of the integral is ``int_0^t (l' e^{As} B u_c + sum_j
    |l' e^{As} b_j| w_j) ds`` (``u_c`` and ``w`` the center and half-widths of ``U``). On
    each of ``panels`` panels ``e^{As} B`` is interpolated by a quadratic (error about
    ``(|A| T / panels)^3 / 400`` relative) and ``|l' e^{As} b_j|`` is then integrated exactly,
    kinks included, so support values, support points and the Hessian of the support function
    are consistent. The reach tube is the union of ``X(s)`` over the panel ends ``s``.

    Signed distances ``sd(x) = max_{|l| = 1} (l' x - h(l))`` (exact for a convex set, negative
    inside) are found in three stages: a coarse set of directions for every point, a hill
    climb on a fine direction set for points near the boundary, and a safeguarded Newton
    iteration on the sphere (exact Hessian of the support function, smoothed with
    continuation where the support function has kinks) for the points whose sign is still in
    doubt. The bands between stages are calibrated on exact boundary points.

    Parameters
    ----------
    A, B : array_like
        Plant matrices, shapes (n, n) and (n, m).
    u_lo, u_hi : sequence of float
        Input box.
    initial_set : Ball or Box
        Initial set.
    horizon : float
        Final time ``T``.
    panels : int, optional
        Number of panels (slices of the tube); default ``max(32, 16 |A| T)``.
    seed : int, optional
        Seed of the direction sets (default 0).
    """

    @classmethod
    def from_settings(cls, A, B, settings: ReachSettings) -> ExactReach:
        """The exact reach set of ``(A, B)`` for the input box, initial set, horizon and seed
        of ``settings``.

        Parameters
        ----------
        A, B : array_like
            Plant matrices.
        settings : ReachSettings
            Where the input box, initial set, horizon and seed come from.
        """
        return cls(
            A,
            B,
            u_lo=settings.u_lo,
            u_hi=settings.u_hi,
            initial_set=settings.initial_set,
            horizon=settings.horizon,
            seed=settings.seed,
        )

    def __init__(
        self,
        A,
        B,
        *,
        u_lo: Sequence[float],
        u_hi: Sequence[float],
        initial_set: Ball | Box,
        horizon: float,
        panels: int | None = None,
        seed: int = 0,
    ):
        A, B = _check_plant(A, B)
        n, m = B.shape
        settings = ReachSettings(horizon=horizon, u_lo=u_lo, u_hi=u_hi, initial_set=initial_set)
        self.initial_set = _check_against_plant(settings, n, m)
        T = settings.horizon
        if panels is None:
            panels = int(min(1024, max(32, math.ceil(16 * np.linalg.norm(A, 2) * T))))
        if int(panels) < 1:
            raise ConfigError("panels must be a positive integer")
        self.A, self.B = A, B
        self.n, self.m = n, m
        self.horizon = T
        self.u_lo = np.array(settings.u_lo)
        self.u_hi = np.array(settings.u_hi)
        self._uc = (self.u_lo + self.u_hi) / 2
        self._uw = (self.u_hi - self.u_lo) / 2
        if isinstance(self.initial_set, Ball):
            self._c0 = np.array(self.initial_set.center)
            self._r0 = self.initial_set.radius
            self._w0 = None
        else:
            lo, hi = np.array(self.initial_set.lo), np.array(self.initial_set.hi)
            self._c0, self._w0, self._r0 = (lo + hi) / 2, (hi - lo) / 2, None
        P = self.panels = int(panels)
        d = self._dt = T / P
        self.slice_times = np.arange(P + 1) * d
        E = expm(A[None] * (np.arange(2 * P + 1) * (d / 2))[:, None, None])
        self._phi = E[::2]  # e^{A s_k}, (P + 1, n, n)
        F = np.einsum("tij,jm->tmi", E, B)  # e^{A t} b_j, (2P + 1, m, n)
        f0, fh, f1 = F[0:-1:2], F[1::2], F[2::2]
        # quadratic in the panel coordinate t in [0, 1]: c0 + c1 t + c2 t^2, shape (P, m, 3, n)
        self._C = np.stack([f0, -3 * f0 + 4 * fh - f1, 2 * f0 - 4 * fh + 2 * f1], axis=2)
        self._Cflat = self._C.reshape(P * m * 3, n)
        self._Iphi = self._C[:, :, 0] + self._C[:, :, 1] / 2 + self._C[:, :, 2] / 3  # (P, m, n)
        self._Inorm = np.linalg.norm(self._Iphi, axis=-1)  # (P, m)
        cum = np.cumsum(d * np.einsum("pmn,m->pn", self._Iphi, self._uc), axis=0)
        self._Uc = np.vstack([np.zeros(n), cum])  # int_0^{s_k} e^{As} B u_c ds, (P + 1, n)
        self._seed = int(seed)
        self._dirs_built = False
        self._slices: dict[int, _SliceData] = {}
        axes = np.vstack([np.eye(n), -np.eye(n)])
        h_axes = self._support_all_slices(axes)  # (2n, P + 1)
        self._bbox_slices = (-h_axes[n:], h_axes[:n])  # lo, hi, each (n, P + 1)
        self._scale = 1.0 + float(np.max(np.abs(h_axes)))

    # -- support functions ---------------------------------------------------------------------

    def _initial_support(self, V: np.ndarray) -> np.ndarray:
        """Support of X0 in directions ``V = l' M`` (last axis n)."""
        if self._w0 is None:
            return V @ self._c0 + self._r0 * np.linalg.norm(V, axis=-1)
        return V @ self._c0 + np.abs(V) @ self._w0

    def _support_all_slices(self, L: np.ndarray, chunk: int = 8192) -> np.ndarray:
        """Support values of every slice ``X(s_k)``, shape (D, P + 1)."""
        L = np.asarray(L, dtype=float)
        P, m = self.panels, self.m
        out = np.empty((len(L), P + 1))
        for a in range(0, len(L), chunk):
            Lc = L[a : a + chunk]
            coef = (Lc @ self._Cflat.T).reshape(len(Lc), P, m, 3)
            integral = _abs_quadratic(coef)[0]
            hu = np.cumsum(self._dt * (integral @ self._uw), axis=1)
            V = np.einsum("dn,knj->dkj", Lc, self._phi)
            out[a : a + chunk] = self._initial_support(V) + Lc @ self._Uc.T
            out[a : a + chunk, 1:] += hu
        return out

    def _evaluate(self, L: np.ndarray, k: int, *, hessian: bool = True, eps: float = 0.0):
        """Support value, support point and Hessian of ``h_{X(s_k)}`` at unit rows of ``L``.

        With ``eps > 0`` the terms ``|z|`` that are kinks of the support function (a panel
        whose ``l' e^{As} b_j`` keeps its sign, an axis of a box ``X0``) are smoothed to
        ``sqrt(z^2 + (eps |g|)^2)`` for the generator ``g`` they multiply, which raises ``h`` by
        at most ``eps`` times the set's size.
        """
        n, m = self.n, self.m
        N = len(L)
        M = self._phi[k]
        V = L @ M
        H = np.zeros((N, n, n)) if hessian else None
        if self._w0 is None:
            nv = np.linalg.norm(V, axis=1)
            u = V / nv[:, None]
            Mu = u @ M.T
            h = V @ self._c0 + self._r0 * nv
            s = self._c0 @ M.T + self._r0 * Mu
            if hessian:
                H += (self._r0 / nv)[:, None, None] * (
                    (M @ M.T)[None] - Mu[:, :, None] * Mu[:, None, :]
                )
        elif eps > 0:
            e = eps * np.linalg.norm(M, axis=0)
            sq = np.sqrt(V**2 + e**2)
            h = V @ self._c0 + sq @ self._w0
            s = (self._c0 + self._w0 * (V / sq)) @ M.T
            if hessian:
                H += np.einsum("ji,ni,ki->njk", M, self._w0 * e**2 / sq**3, M)
        else:
            h = V @ self._c0 + np.abs(V) @ self._w0
            s = (self._c0 + self._w0 * np.sign(V)) @ M.T
        h = h + L @ self._Uc[k]
        s = s + self._Uc[k]
        if k == 0:
            return (h, s, H) if hessian else (h, s)
        C = self._C[:k]
        coef = (L @ self._Cflat[: k * m * 3].T).reshape(N, k, m, 3)
        smooth = eps * self._Inorm[:k] if eps > 0 else None
        integral, moments, roots, has = _abs_quadratic(coef, smooth)
        wd = self._dt * self._uw
        h = h + (integral @ wd).sum(axis=1)
        s = s + (moments * wd[:, None]).reshape(N, k * m * 3) @ self._Cflat[: k * m * 3]
        if not hessian:
            return h, s
        if eps > 0:
            tot = coef @ _MEAN_POWERS
            curv = np.where(has, 0.0, smooth**2 / np.sqrt(tot**2 + smooth**2) ** 3) * wd
            Iphi = self._Iphi[:k].reshape(k * m, n)
            H += np.einsum("nq,qi,qj->nij", curv.reshape(N, k * m), Iphi, Iphi)
        # at a root t* of q = l' phi (sign change) d sign(q)/dl is a delta: the Hessian gets
        # 2 w_j dt phi(t*) phi(t*)' / |q'(t*)| (panel coordinates)
        for (pi, pp, jj), t in roots:
            if pi.size == 0:
                continue
            c = C[pp, jj]  # (K, 3, n)
            ph = c[:, 0] + c[:, 1] * t[:, None] + c[:, 2] * (t * t)[:, None]
            a = coef[pi, pp, jj]
            slope = np.abs(a[:, 1] + 2 * a[:, 2] * t)
            wgt = 2 * wd[jj] / np.maximum(slope, 1e-300)
            np.add.at(H, pi, wgt[:, None, None] * (ph[:, :, None] * ph[:, None, :]))
        return h, s, H

    def _slice_index(self, t: float | None) -> int | None:
        if t is None:
            return self.panels
        t = float(t)
        if not (0 <= t <= self.horizon * (1 + 1e-12)):
            raise ConfigError(f"time must be in [0, horizon={self.horizon}], got {t}")
        k = int(round(t / self.horizon * self.panels))
        if abs(self.slice_times[k] - t) <= 1e-12 * max(1.0, self.horizon):
            return k
        return None

    def _at_time(self, t: float) -> ExactReach:
        return ExactReach(
            self.A,
            self.B,
            u_lo=self.u_lo,
            u_hi=self.u_hi,
            initial_set=self.initial_set,
            horizon=t,
            panels=self.panels,
            seed=self._seed,
        )

    def support(self, directions, *, time: float | None = None, points: bool = False):
        """Support function of ``X(time)`` (default: the horizon).

        Parameters
        ----------
        directions : array_like, shape (D, n) or (n,)
            Directions (need not be unit vectors; the support function is homogeneous).
        time : float, optional
            Time in ``[0, horizon]``.
        points : bool, optional
            Also return the support points (maximizers of ``l' x`` over ``X(time)``).

        Returns
        -------
        h : ndarray, shape (D,)
            Support values.
        s : ndarray, shape (D, n)
            Support points (only with ``points=True``).
        """
        L = np.atleast_2d(np.asarray(directions, dtype=float))
        if L.shape[1] != self.n:
            raise ConfigError(f"directions must have {self.n} columns, got {L.shape[1]}")
        if time is not None and float(time) == 0.0:
            k = 0
        else:
            k = self._slice_index(time)
        if k is None:
            return self._at_time(float(time)).support(L, points=points)
        norm = np.linalg.norm(L, axis=1)
        safe = np.where(norm > 0, norm, 1.0)
        h, s = self._evaluate(L / safe[:, None], k, hessian=False)
        h = h * norm
        s = np.where(norm[:, None] > 0, s, np.nan)
        return (h, s) if points else h

    def bounding_box(self, *, tube: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Bounding box from the support function in the ``+-e_i`` directions.

        Parameters
        ----------
        tube : bool, optional
            Box of the tube (union over the slice times, default) or of ``X(horizon)``.

        Returns
        -------
        lo, hi : ndarray, shape (n,)
        """
        lo, hi = self._bbox_slices
        if tube:
            return lo.min(axis=1), hi.max(axis=1)
        return lo[:, -1].copy(), hi[:, -1].copy()

    # -- signed distance -----------------------------------------------------------------------

    def _kink_generators(self) -> np.ndarray:
        """Generators whose ``|l' g|`` terms make the support function kinked.

        Inputs with ``A b_j = 0`` (their integral is a segment, e.g. ``A = 0``) and the axes of a
        box ``X0`` mapped to the horizon; their orthogonal complements are sampled densely.
        """
        gens = []
        scaleA = 1.0 + np.linalg.norm(self.A)
        for j in range(self.m):
            b = self.B[:, j]
            nb = np.linalg.norm(b)
            if self._uw[j] > 0 and nb > 0 and np.linalg.norm(self.A @ b) <= 1e-12 * scaleA * nb:
                gens.append(b / nb)
        if self._w0 is not None:
            M = self._phi[-1]
            gens.extend((M / np.linalg.norm(M, axis=0)).T)
        unique: list[np.ndarray] = []
        for g in gens:
            if all(abs(g @ u) < 1 - 1e-9 for u in unique):
                unique.append(g)
        return np.array(unique).reshape(-1, self.n)

    def _strata_directions(self, gens: np.ndarray, fine: bool, seed_seq) -> list[np.ndarray]:
        n = self.n
        out = []
        subsets = [
            S
            for size in range(1, min(len(gens), n - 1) + 1)
            for S in itertools.combinations(range(len(gens)), size)
        ]
        seeds = seed_seq.spawn(max(1, len(subsets)))
        seen = set()
        for S, child in zip(subsets, seeds, strict=False):
            G = gens[list(S)]
            _, sv, vt = np.linalg.svd(G)
            rank = int(np.sum(sv > 1e-9))
            if rank < len(S):
                continue
            null = vt[rank:]  # orthonormal basis of the complement, (n - rank, n)
            key = tuple(np.round(np.abs(null.T @ null).ravel(), 9))
            if key in seen:
                continue
            seen.add(key)
            dsub = n - rank
            count = _stage_sizes(dsub)[1 if fine else 0]
            out.append(_sphere_directions(dsub, count, child) @ null)
        return out

    def _build_directions(self):
        if self._dirs_built:
            return
        n = self.n
        dA, dB, kB, kAB = _stage_sizes(n)
        ss = np.random.SeedSequence(self._seed)
        sA, sB, sT, sKA, sKB = ss.spawn(5)
        gens = self._kink_generators()
        self._eps_phases = (1e-2, 1e-4, 1e-6, 1e-8) if len(gens) else (0.0,)
        strata_a = self._strata_directions(gens, False, sKA) if len(gens) else []
        strata_b = self._strata_directions(gens, True, sKB) if len(gens) else []
        LA = np.vstack([_sphere_directions(n, dA, sA), *strata_a])
        LB = np.vstack([_sphere_directions(n, dB, sB), *strata_b])
        self._LA, self._LB = LA, LB
        self._LA_aug = np.hstack([LA, np.zeros((len(LA), 1))])
        treeB = cKDTree(LB)
        kB = min(kB, len(LB) - 1)
        kAB = min(max(kAB, 2 * len(LB) // len(LA)), len(LB))
        self._nbrB = treeB.query(LB, k=kB + 1)[1].reshape(len(LB), kB + 1)
        self._nbrAB = treeB.query(LA, k=kAB)[1].reshape(len(LA), kAB)
        self._calib_seed = sT
        self._HA = self._support_all_slices(LA)
        self._HB = self._support_all_slices(LB)
        excess = (self._HB - self._HB[:, -1:]).max(axis=0)
        self._excess = np.maximum(excess, 0.0)
        self._dirs_built = True

    def _slice(self, k: int) -> _SliceData:
        self._build_directions()
        sd = self._slices.get(k)
        if sd is None:
            sd = _SliceData(self._HA[:, k].copy(), self._HB[:, k].copy())
            if k == self.panels:
                self._calibrate(k, sd)
            else:  # earlier slices are smaller copies of the same shape: reuse the bands
                ref = self._slice(self.panels)
                sd.beta_coarse, sd.beta_fine = ref.beta_coarse, ref.beta_fine
            self._slices[k] = sd
        return sd

    def _calibrate(self, k: int, sd: _SliceData, count: int = 2048):
        """Set the stage bands from the stage errors at exact boundary points.

        Boundary points come from two sources: support points of quasi-random normals (they
        cover the strictly convex parts) and nearest boundary points of quasi-random points of
        the bounding box, computed with the full pipeline (they also land on flat faces, whose
        normals have measure zero).
        """
        n = self.n
        s1, s2 = np.random.SeedSequence(self._calib_seed.entropy, spawn_key=(k,)).spawn(2)
        LT = _sphere_directions(n, count, s1)
        _, S1 = self._evaluate(LT, k, hessian=False)
        lo, hi = self._bbox_slices[0][:, k], self._bbox_slices[1][:, k]
        Y = lo + _sobol(n, s2).random(count) * (hi - lo)
        _, iA = self._stage_coarse(Y, sd.h_coarse)
        _, jB = self._stage_fine(Y, iA, sd.h_fine)
        f, ell = self._newton(Y, self._LB[jB], k)
        S = np.vstack([S1, Y - f[:, None] * ell])
        fA, iA = self._stage_coarse(S, sd.h_coarse)
        fB, _ = self._stage_fine(S, iA, sd.h_fine)
        tol = 1e-9 * self._scale
        sd.beta_coarse = 2.0 * float(np.max(-fA)) + tol
        sd.beta_fine = 2.0 * float(np.max(-fB)) + tol

    def _stage_coarse(self, Y: np.ndarray, h: np.ndarray, chunk: int = 8192):
        LA = self._LA_aug.copy()
        LA[:, -1] = -h
        f = np.empty(len(Y))
        idx = np.empty(len(Y), dtype=np.int64)
        ones = np.ones((min(chunk, len(Y)), 1))
        for a in range(0, len(Y), chunk):
            Yc = Y[a : a + chunk]
            F = np.hstack([Yc, ones[: len(Yc)]]) @ LA.T
            i = np.argmax(F, axis=1)
            idx[a : a + chunk] = i
            f[a : a + chunk] = F[np.arange(len(Yc)), i]
        return f, idx

    def _stage_fine(self, Y: np.ndarray, iA: np.ndarray, h: np.ndarray, chunk: int = 32768):
        LB = self._LB
        f = np.empty(len(Y))
        j = np.empty(len(Y), dtype=np.int64)
        for a in range(0, len(Y), chunk):
            Yc = Y[a : a + chunk]
            cand = self._nbrAB[iA[a : a + chunk]]
            F = np.einsum("nd,nkd->nk", Yc, LB[cand]) - h[cand]
            b = np.argmax(F, axis=1)
            r = np.arange(len(Yc))
            jc, fc = cand[r, b], F[r, b]
            act = r
            for _ in range(500):
                cand = self._nbrB[jc[act]]
                F = np.einsum("nd,nkd->nk", Yc[act], LB[cand]) - h[cand]
                b = np.argmax(F, axis=1)
                rr = np.arange(len(act))
                fn = F[rr, b]
                up = fn > fc[act]
                if not up.any():
                    break
                sel = act[up]
                jc[sel] = cand[rr[up], b[up]]
                fc[sel] = fn[up]
                act = sel
            f[a : a + chunk] = fc
            j[a : a + chunk] = jc
        return f, j

    def _newton(
        self, Y: np.ndarray, L0: np.ndarray, k: int, *, iterations: int = 16, within: float = 0.0
    ):
        """Maximize ``l' y - h(l)`` over unit ``l`` from ``L0`` (trust-region Newton on the sphere).

        The Riemannian Hessian of ``F = l' y - h(l)`` is ``-(P H P + F P)`` (``H`` the Hessian
        of ``h``, ``P`` the tangent projector); where it is not negative definite (deep inside)
        the shift ``F`` is limited to half the smallest tangent eigenvalue of ``P H P``. Where
        the support function has kinks the iteration runs on smoothed versions with a
        decreasing ``eps`` (continuation). Points deeper inside than ``within`` stop once the
        model promises less than 1e-3 of their depth. Returns the unsmoothed value at the
        final direction (a valid lower bound of the signed distance) and the direction.
        """
        n = self.n
        tol = 1e-12 * self._scale
        mu = 1e-9 * self._scale
        ell = L0.copy()
        eye = np.eye(n)
        for eps in self._eps_phases:
            h, s, H = self._evaluate(ell, k, eps=eps)
            F = _rowdot(ell, Y) - h
            radius = np.full(len(Y), 0.3)
            act = np.arange(len(Y))
            for _ in range(iterations):
                if act.size == 0:
                    break
                la, ya = ell[act], Y[act]
                g = ya - s[act]
                gt = g - _rowdot(g, la)[:, None] * la
                Pm = eye[None] - la[:, :, None] * la[:, None, :]
                PHP = Pm @ H[act] @ Pm
                big = np.trace(PHP, axis1=1, axis2=2) + 1.0
                lam = np.linalg.eigvalsh(PHP + big[:, None, None] * la[:, :, None] * la[:, None, :])
                shift = np.maximum(F[act], -0.5 * np.maximum(lam[:, 0], 0.0)) + mu
                K = PHP + shift[:, None, None] * Pm + la[:, :, None] * la[:, None, :]
                xi = np.linalg.solve(K, gt[:, :, None])[:, :, 0]
                pred = 0.5 * _rowdot(gt, xi)
                # done when the quadratic model promises less than tol, or (inside) a
                # small fraction of the distance to zero
                keep = (pred > tol) & ~((F[act] < -within) & (pred < 1e-3 * -F[act]))
                act, la, ya, xi, gt, pred = (v[keep] for v in (act, la, ya, xi, gt, pred))
                if act.size == 0:
                    break
                nrm = np.linalg.norm(xi, axis=1)
                fac = np.minimum(1.0, radius[act] / np.maximum(nrm, 1e-300))
                trial = la + fac[:, None] * xi
                trial /= np.linalg.norm(trial, axis=1, keepdims=True)
                ht, st, Ht = self._evaluate(trial, k, eps=eps)
                Ft = _rowdot(trial, ya) - ht
                gain = Ft - F[act]
                acc = gain >= -tol
                ia = act[acc]
                ell[ia], s[ia], H[ia], F[ia] = trial[acc], st[acc], Ht[acc], Ft[acc]
                good = acc & (gain >= 0.5 * fac * (2 - fac) * pred)
                radius[act[good]] = np.minimum(2 * radius[act[good]], 0.5)
                radius[act[~acc]] = 0.25 * fac[~acc] * nrm[~acc]
                done = (acc & (gain <= tol) & (fac * nrm < 1e-12)) | (radius[act] < 1e-12)
                act = act[~done]
        h, _ = self._evaluate(ell, k, hessian=False)
        return _rowdot(ell, Y) - h, ell

    def _slice_signed_distance(self, Y: np.ndarray, k: int, within: float = 0.0) -> np.ndarray:
        sd = self._slice(k)
        f, iA = self._stage_coarse(Y, sd.h_coarse)
        tol = 1e-9 * self._scale
        within = max(float(within), 0.0)
        todo = np.nonzero((f <= max(tol, within)) & (f >= -sd.beta_coarse - within))[0]
        if todo.size:
            fB, jB = self._stage_fine(Y[todo], iA[todo], sd.h_fine)
            f[todo] = np.maximum(f[todo], fB)
            band = (fB <= max(tol, within)) & (fB >= -sd.beta_fine - within)
            if band.any():
                sel = todo[band]
                fN, _ = self._newton(Y[sel], self._LB[jB[band]], k, within=within)
                f[sel] = np.maximum(f[sel], fN)
        return f

    def signed_distance(
        self,
        points,
        *,
        tube: bool = True,
        accurate_within: float = 0.0,
        chunk: int = 262144,
    ) -> np.ndarray:
        """Signed distance of points to the tube (default) or to ``X(horizon)``.

        Signs are always right (up to the quadrature error of the support function). Values
        are lower bounds of the signed distance; they are exact (to about 1e-9 of the set's
        size for smooth support functions, 1e-5 where it has kinks, e.g. ``A = 0``) where the
        sign needed refining and wherever ``|value| <= accurate_within``.
        For the tube the value is the minimum over the slices: the exact distance outside the
        tube, and a bound of the depth inside.

        Parameters
        ----------
        points : array_like, shape (N, n) or (n,)
        tube : bool, optional
        accurate_within : float, optional
            Refine every value within this distance of zero (default 0: signs only).
        chunk : int, optional
            Points processed at a time (memory).

        Returns
        -------
        ndarray, shape (N,)
        """
        Y = np.atleast_2d(np.asarray(points, dtype=float))
        if Y.shape[1] != self.n:
            raise ConfigError(f"points must have {self.n} columns, got {Y.shape[1]}")
        out = np.empty(len(Y))
        for a in range(0, len(Y), chunk):
            out[a : a + chunk] = self._signed_distance(Y[a : a + chunk], tube, accurate_within)
        return out

    def _signed_distance(self, Y: np.ndarray, tube: bool, within: float = 0.0) -> np.ndarray:
        P = self.panels
        f = self._slice_signed_distance(Y, P, within)
        if not tube:
            return f
        self._build_directions()
        excess = self._excess
        tol = 1e-9 * self._scale
        # X(s_k) lies within excess_k (sampled, with 10 % margin) of X(T) in every direction
        reach = 1.1 * excess + tol
        order = [k for k in np.argsort(-excess) if k != P and excess[k] > 0]
        for k in order:
            cand = np.nonzero((f > 0) & (f <= reach[k]))[0]
            if cand.size == 0:
                continue
            fk = self._slice_signed_distance(Y[cand], int(k), within)
            f[cand] = np.minimum(f[cand], fk)
        return f

    def contains(self, points, *, tube: bool = True) -> np.ndarray:
        """Boolean membership of points in the tube (default) or in ``X(horizon)``."""
        return self.signed_distance(points, tube=tube) <= 0

    def grid_signed_distance(self, coordinates: Sequence[np.ndarray], *, tube: bool = True):
        """Signed distance on the tensor grid of ``coordinates`` (one 1-D array per axis)."""
        coords = [np.asarray(c, dtype=float) for c in coordinates]
        if len(coords) != self.n:
            raise ConfigError(f"need {self.n} coordinate vectors, got {len(coords)}")
        shape = tuple(len(c) for c in coords)
        out = np.empty(shape)
        rest = coords[1:]
        mesh = np.stack(np.meshgrid(*rest, indexing="ij"), axis=-1).reshape(-1, self.n - 1)
        block = max(1, 262144 // max(1, len(mesh)))
        for a in range(0, shape[0], block):
            x0 = coords[0][a : a + block]
            pts = np.hstack([np.repeat(x0, len(mesh))[:, None], np.tile(mesh, (len(x0), 1))])
            out[a : a + block] = self._signed_distance(pts, tube).reshape((len(x0),) + shape[1:])
        return out

    def volume(
        self,
        *,
        tube: bool = True,
        samples: int = 2**17,
        replicates: int = 4,
        seed: int | None = None,
    ) -> tuple[float, float]:
        """Volume by randomized quasi-Monte Carlo in the bounding box.

        Parameters
        ----------
        tube : bool, optional
            Volume of the tube (default) or of ``X(horizon)``.
        samples : int, optional
            Scrambled Sobol points per replicate (power of 2).
        replicates : int, optional
            Independent scramblings; the spread gives the standard error.
        seed : int, optional
            Seed (default: the object's seed).

        Returns
        -------
        volume, standard_error : float
        """
        lo, hi = self.bounding_box(tube=tube)
        pad = 1e-9 * self._scale
        lo, hi = lo - pad, hi + pad
        box = float(np.prod(hi - lo))
        ss = np.random.SeedSequence(self._seed if seed is None else seed).spawn(replicates)
        fr = []
        for child in ss:
            u = _sobol(self.n, child).random(int(samples))
            fr.append(np.mean(self.contains(lo + u * (hi - lo), tube=tube)))
        v = box * np.array(fr)
        return float(v.mean()), float(v.std(ddof=1) / math.sqrt(replicates))


# --------------------------------------------------------------------------------------------
# Grids, memory, volumes
# --------------------------------------------------------------------------------------------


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
        object.__setattr__(self, "lo", _float_tuple(self.lo, "grid lo"))
        object.__setattr__(self, "hi", _float_tuple(self.hi, "grid hi", len(self.lo)))
        object.__setattr__(self, "shape", tuple(int(s) for s in self.shape))
        if len(self.shape) != len(self.lo) or min(self.shape) < 2:
            raise ConfigError(f"grid shape {self.shape} does not fit a box of {len(self.lo)} axes")

    @property
    def ndim(self) -> int:
        return len(self.shape)

    @property
    def points(self) -> int:
        return int(np.prod(self.shape, dtype=np.int64))

    @property
    def spacings(self) -> tuple[float, ...]:
        return tuple(
            (b - a) / (k - 1) for a, b, k in zip(self.lo, self.hi, self.shape, strict=True)
        )

    @property
    def cell_volume(self) -> float:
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
    symmetry with the settings.
    """
    n = len(shape)
    points = int(np.prod(shape, dtype=np.int64))
    item = 8 if float64 else 4
    values = 12 + 9 * n + (7 * n if dissipation != "global" else 0)
    return int(points * (item * values + 8))


def _check_memory(grid: GridSpec, settings: ReachSettings) -> None:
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
    blo = np.array(_float_tuple(bbox_lo, "bounding box lo"))
    bhi = np.array(_float_tuple(bbox_hi, "bounding box hi", len(blo)))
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
    A, B = _check_plant(A, B)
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


def _initial_values(grid: GridSpec, initial_set: Ball | Box, squared: bool = False):
    """Level-set function of the initial set on the grid (float64).

    The signed distance, or for a ball with ``squared`` ``(|x - c|^2 - r^2) / (2 r)``, which has
    the same zero level set and unit gradient there but no cone point at the center.
    """
    coords = grid.coordinates()
    n = grid.ndim
    shape1 = [[1] * n for _ in range(n)]
    for i in range(n):
        shape1[i][i] = -1
    if isinstance(initial_set, Ball):
        sq = sum(
            (c - x0).reshape(s) ** 2
            for c, x0, s in zip(coords, initial_set.center, shape1, strict=True)
        )
        r = initial_set.radius
        return (sq - r * r) / (2 * r) if squared else np.sqrt(sq) - r
    lo, hi = np.array(initial_set.lo), np.array(initial_set.hi)
    mid, half = (lo + hi) / 2, (hi - lo) / 2
    q = [
        (np.abs(c - m_) - w).reshape(s)
        for c, m_, w, s in zip(coords, mid, half, shape1, strict=True)
    ]
    outside = np.sqrt(sum(np.maximum(qi, 0) ** 2 for qi in q))
    inside = np.minimum(np.maximum.reduce(np.broadcast_arrays(*q)), 0)
    return outside + inside


def _time_step(A, B, u_lo, u_hi, grid: GridSpec, cfl: float) -> float:
    """CFL time step of the solver (the dissipation bound is largest at a corner)."""
    umax = np.maximum(np.abs(u_lo), np.abs(u_hi))
    bw = np.abs(B) @ umax
    h = np.array(grid.spacings)
    corners = np.array(list(itertools.product(*zip(grid.lo, grid.hi, strict=True))))
    rate = ((np.abs(corners @ A.T) + bw) / h).sum(axis=1).max()
    return float(cfl / rate)


# --------------------------------------------------------------------------------------------
# Hamilton-Jacobi tubes (hj_reachability)
# --------------------------------------------------------------------------------------------


def _require_jax():
    try:
        import hj_reachability as hj
        import jax
        import jax.numpy as jnp
    except ImportError as exc:
        raise ImportError(
            "Hamilton-Jacobi reach tubes need JAX, flax and hj_reachability, which are not "
            f"installed; install them with:  {INSTALL_HINT}"
        ) from exc
    return jax, jnp, hj


def _grow_only(hamiltonian):
    """Hamiltonian postprocessor of the growing forward tube: ``max(H, 0)``."""
    import jax.numpy as jnp

    return jnp.maximum(hamiltonian, 0.0)


_DYNAMICS_CLASS = None


def _linear_dynamics(A, B, u_lo, u_hi, dtype, tight=False):
    """``hj_reachability`` dynamics of ``xdot = A x + B u`` with the control maximizing ``H``."""
    global _DYNAMICS_CLASS
    _, jnp, hj = _require_jax()
    if _DYNAMICS_CLASS is None:

        class LinearDynamics(hj.ControlAndDisturbanceAffineDynamics):
            """``xdot = A x + B u``, ``u`` in a box; ``H = p'A x + max_u p'B u`` (bang-bang)."""

            def __init__(self, A, B, u_lo, u_hi, dtype, tight):
                A = np.asarray(A, dtype=float)
                B = np.asarray(B, dtype=float)
                lo = np.asarray(u_lo, dtype=float)
                hi = np.asarray(u_hi, dtype=float)
                self._key = (
                    A.tobytes(),
                    B.tobytes(),
                    lo.tobytes(),
                    hi.tobytes(),
                    A.shape,
                    B.shape,
                    str(jnp.dtype(dtype)),
                    bool(tight),
                )
                self.A = jnp.asarray(A, dtype)
                self.B = jnp.asarray(B, dtype)
                self._uc = jnp.asarray((lo + hi) / 2, dtype)
                self._uw = jnp.asarray((hi - lo) / 2, dtype)
                self._bw = jnp.asarray(np.abs(B) @ np.maximum(np.abs(lo), np.abs(hi)), dtype)
                self._n = A.shape[0]
                self._u_lo = jnp.asarray(lo, dtype)
                self._u_hi = jnp.asarray(hi, dtype)
                self._tight = bool(tight)
                zero = jnp.zeros(1, dtype)
                super().__init__(
                    "max",
                    "min",
                    hj.sets.Box(jnp.asarray(lo, dtype), jnp.asarray(hi, dtype)),
                    hj.sets.Box(zero, zero),
                )

            def open_loop_dynamics(self, state, time):
                return self.A @ state

            def control_jacobian(self, state, time):
                return self.B

            def disturbance_jacobian(self, state, time):
                return jnp.zeros((self._n, 1), self.A.dtype)

            def hamiltonian(self, state, time, value, grad_value):
                pb = grad_value @ self.B
                return grad_value @ (self.A @ state) + pb @ self._uc + jnp.abs(pb) @ self._uw

            def partial_max_magnitudes(self, state, time, value, grad_value_box):
                if not self._tight:
                    return jnp.abs(self.A @ state) + self._bw
                # |dH/dp_i| over the box of gradients: inputs whose switching function
                # p'b_j keeps its sign on the box are fixed at their bang-bang value
                lo, hi = grad_value_box.lo, grad_value_box.hi
                s_lo = jnp.minimum(lo[:, None] * self.B, hi[:, None] * self.B).sum(0)
                s_hi = jnp.maximum(lo[:, None] * self.B, hi[:, None] * self.B).sum(0)
                u_min = jnp.where(s_lo > 0, self._u_hi, self._u_lo)
                u_max = jnp.where(s_hi < 0, self._u_lo, self._u_hi)
                bu_lo = jnp.minimum(self.B * u_min, self.B * u_max).sum(1)
                bu_hi = jnp.maximum(self.B * u_min, self.B * u_max).sum(1)
                ax = self.A @ state
                return jnp.maximum(jnp.abs(ax + bu_lo), jnp.abs(ax + bu_hi))

            def __hash__(self):
                return hash(self._key)

            def __eq__(self, other):
                return type(other) is type(self) and other._key == self._key

        _DYNAMICS_CLASS = LinearDynamics
    return _DYNAMICS_CLASS(A, B, u_lo, u_hi, dtype, tight)


ProgressCallback = Callable[[str, float], None]


def _make_progress(progress) -> ProgressCallback | None:
    """``None``/``False``: silent; a callable ``(stage, fraction)``; ``True``: a bar on stderr."""
    if progress is None or progress is False:
        return None
    if callable(progress):
        return progress
    if progress is True:
        try:
            import tqdm  # noqa: F401
        except ImportError:
            state = {"last": -1}

            def _text(stage: str, fraction: float):
                pct = int(100 * fraction)
                if pct != state["last"]:
                    state["last"] = pct
                    print(f"\r{stage}: {pct:3d} %", end="", file=sys.stderr, flush=True)
                    if fraction >= 1:
                        print(file=sys.stderr)

            return _text
        import tqdm

        bar = tqdm.tqdm(total=100, unit="%", file=sys.stderr)

        def _tqdm(stage: str, fraction: float):
            bar.set_description(stage)
            bar.update(max(0, int(round(100 * fraction)) - bar.n))
            if fraction >= 1:
                bar.close()

        return _tqdm
    raise ConfigError("progress must be None, True or a callable (stage, fraction)")


@dataclass(frozen=True, eq=False)
class HJTube:
    """An HJ reach tube: the value function at the horizon on a grid (``{V <= 0}``).

    Attributes
    ----------
    values : ndarray
        ``V(x, T)`` on the grid (float64 copy of the solver's output).
    grid : GridSpec
    A, B : ndarray
        The plant.
    settings : ReachSettings
    wall_seconds : float
        Solve time after compilation.
    compile_seconds : float
        JIT compilation (and first-call) time.
    time_step : float
        The solver's CFL time step.
    """

    values: np.ndarray
    grid: GridSpec
    A: np.ndarray
    B: np.ndarray
    settings: ReachSettings
    wall_seconds: float
    compile_seconds: float
    time_step: float

    @property
    def horizon(self) -> float:
        return self.settings.horizon

    @property
    def steps(self) -> int:
        """Number of solver time steps (from the CFL step)."""
        return int(math.ceil(self.horizon / self.time_step - 1e-9))

    def volume(self, *, subcell: bool | None = None) -> float:
        """Generalized volume of ``{V <= 0}`` (see :func:`generalized_volume`)."""
        sub = self.settings.subcell if subcell is None else subcell
        return generalized_volume(self.values, self.grid.spacings, subcell=sub)

    def projection(self, axes: Sequence[int] = (0, 1, 2)) -> np.ndarray:
        """Projection of the tube onto ``axes``: the minimum of ``V`` over the other axes."""
        axes = tuple(int(a) for a in axes)
        other = tuple(i for i in range(self.grid.ndim) if i not in axes)
        out = self.values.min(axis=other) if other else self.values
        return np.transpose(out, [sorted(axes).index(a) for a in axes])

    def slice(self, axes: Sequence[int] = (1, 2), at: Sequence[float] | None = None) -> np.ndarray:
        """``V`` on the plane of ``axes`` through the point ``at`` (linear interpolation)."""
        return _slice_values(self.values, self.grid, axes, at)

    def optimal_control(self, points) -> np.ndarray:
        """Bang-bang input ``argmax_u grad(V)' B u`` at points inside the grid."""
        X = np.atleast_2d(np.asarray(points, dtype=float))
        grads = np.gradient(self.values, *self.grid.spacings)
        idx = [
            np.clip(np.round((X[:, i] - lo) / h).astype(int), 0, s - 1)
            for i, (lo, h, s) in enumerate(
                zip(self.grid.lo, self.grid.spacings, self.grid.shape, strict=True)
            )
        ]
        p = np.stack([g[tuple(idx)] for g in grads], axis=1)
        pb = p @ self.B
        return np.where(pb < 0, self.settings.u_lo, self.settings.u_hi)


def _slice_values(values: np.ndarray, grid: GridSpec, axes, at) -> np.ndarray:
    axes = tuple(int(a) for a in axes)
    n = grid.ndim
    if at is None:
        at = [(a + b) / 2 for a, b in zip(grid.lo, grid.hi, strict=True)]
    out = np.asarray(values, dtype=float)
    for i in sorted((i for i in range(n) if i not in axes), reverse=True):
        pos = (float(at[i]) - grid.lo[i]) / grid.spacings[i]
        j = int(np.clip(np.floor(pos), 0, grid.shape[i] - 2))
        w = float(np.clip(pos - j, 0.0, 1.0))
        out = (1 - w) * np.take(out, j, axis=i) + w * np.take(out, j + 1, axis=i)
    return out if axes == tuple(sorted(axes)) else out.T


def hj_reach_tube(
    A,
    B,
    *,
    settings: ReachSettings | None = None,
    grid: GridSpec | None = None,
    progress=None,
) -> HJTube:
    """Forward reach tube of ``xdot = A x + B u`` by Hamilton-Jacobi level sets.

    Solves ``dV/dt = -max(H(x, grad V), 0)``, ``H = max_u grad(V)'(A x + B u)``, from the
    signed distance to the initial set, with ``hj_reachability`` on the CPU; ``{V(., T) <= 0}``
    is the tube (the union of the reachable sets up to ``T``).

    Parameters
    ----------
    A, B : array_like
        Plant matrices.
    settings : ReachSettings, optional
        Defaults to ``ReachSettings()`` (the seed's Harrier settings).
    grid : GridSpec, optional
        Grid to use; by default fitted to the exact tube's bounding box (:func:`fit_grid`).
    progress : callable or bool, optional
        ``progress(stage, fraction)`` after each of ``settings.progress_segments`` pieces of
        the horizon, or ``True`` for a bar on stderr.

    Returns
    -------
    HJTube

    Raises
    ------
    ConfigError
        On invalid settings, a grid whose estimated memory exceeds the limit, etc.
    ImportError
        If JAX or ``hj_reachability`` is missing (``pip install 'intuitive-control[reach]'``).
    """
    settings = settings or ReachSettings()
    A, B = _check_plant(A, B)
    n, m = B.shape
    initial = _check_against_plant(settings, n, m)
    if grid is None:
        bbox = ExactReach.from_settings(A, B, settings.replace(initial_set=initial)).bounding_box()
        speeds = axis_speeds(A, B, settings.u_lo, settings.u_hi, *bbox)
        grid = fit_grid(*bbox, settings, speeds=speeds)
    if grid.ndim != n:
        raise ConfigError(f"grid has {grid.ndim} axes but the plant has {n} states")
    _check_memory(grid, settings)
    jax, jnp, hj = _require_jax()
    report = _make_progress(progress)
    with jax.enable_x64(bool(settings.float64)):
        dtype = jnp.float64 if settings.float64 else jnp.float32
        box = hj.sets.Box(jnp.asarray(grid.lo, dtype), jnp.asarray(grid.hi, dtype))
        hj_grid = hj.Grid.from_lattice_parameters_and_boundary_conditions(box, grid.shape)
        v0 = _initial_values(grid, initial, squared=settings.initial_value == "squared")
        values = jnp.asarray(v0, dtype)
        del v0
        tight = settings.dissipation != "global"
        dynamics = _linear_dynamics(A, B, settings.u_lo, settings.u_hi, dtype, tight)
        scheme = {
            "global": hj.artificial_dissipation.global_lax_friedrichs,
            "local": hj.artificial_dissipation.local_lax_friedrichs,
            "local_local": hj.artificial_dissipation.local_local_lax_friedrichs,
        }[settings.dissipation]
        solver = hj.SolverSettings.with_accuracy(
            settings.accuracy,
            hamiltonian_postprocessor=_grow_only,
            artificial_dissipation_scheme=scheme,
            CFL_number=float(settings.cfl),
        )
        t0 = time.perf_counter()
        zero = jnp.asarray(0.0, dtype)
        # a zero-length step compiles the same program as the real ones
        hj.step(solver, dynamics, hj_grid, zero, values, zero, progress_bar=False)
        t1 = time.perf_counter()
        segments = int(settings.progress_segments) if report else 1
        times = np.linspace(0.0, settings.horizon, segments + 1)
        for i in range(segments):
            values = hj.step(
                solver,
                dynamics,
                hj_grid,
                jnp.asarray(times[i], dtype),
                values,
                jnp.asarray(times[i + 1], dtype),
                progress_bar=False,
            )
            if report:
                values.block_until_ready()
                report("hj", (i + 1) / segments)
        out = np.asarray(values, dtype=float)
        t2 = time.perf_counter()
    del values, hj_grid
    return HJTube(
        values=out,
        grid=grid,
        A=A,
        B=B,
        settings=settings,
        wall_seconds=t2 - t1,
        compile_seconds=t1 - t0,
        time_step=_time_step(
            A, B, np.array(settings.u_lo), np.array(settings.u_hi), grid, settings.cfl
        ),
    )


# --------------------------------------------------------------------------------------------
# Comparisons
# --------------------------------------------------------------------------------------------


def compare_hj_exact(
    tube: HJTube,
    exact: ExactReach,
    *,
    exact_volume: tuple[float, float] | None = None,
    signed_distance: np.ndarray | None = None,
) -> dict:
    """Error of an HJ tube against the exact reference.

    Parameters
    ----------
    tube : HJTube
    exact : ExactReach
        The same plant, input box, initial set and horizon.
    exact_volume : (float, float), optional
        ``exact.volume(...)`` if already computed (volume, standard error).
    signed_distance : ndarray, optional
        Exact signed distance on the tube's grid if already computed.

    Returns
    -------
    dict
        ``hj_volume``, ``exact_volume`` (randomized quasi-Monte Carlo), its
        ``exact_volume_stderr``, ``volume_error_percent`` (HJ vs exact),
        ``exact_grid_volume`` (grid points inside the exact tube times the cell volume),
        ``misclassified_volume`` (cells whose center HJ and the exact tube classify
        differently), ``missed_volume`` (exact-inside, HJ-outside), ``extra_volume`` (the
        converse) and ``misclassified_percent`` (of the exact volume).
    """
    s = tube.settings
    if exact_volume is None:
        exact_volume = exact.volume(
            samples=s.exact_samples, replicates=s.exact_replicates, seed=s.seed
        )
    if signed_distance is None:
        signed_distance = exact.grid_signed_distance(tube.grid.coordinates())
    inside_exact = signed_distance <= 0
    inside_hj = tube.values <= 0
    cell = tube.grid.cell_volume
    missed = float(np.count_nonzero(inside_exact & ~inside_hj)) * cell
    extra = float(np.count_nonzero(~inside_exact & inside_hj)) * cell
    v_exact, v_se = exact_volume
    v_hj = tube.volume()
    return {
        "hj_volume": v_hj,
        "exact_volume": v_exact,
        "exact_volume_stderr": v_se,
        "volume_error_percent": volume_difference_percent(v_hj, v_exact),
        "exact_grid_volume": float(np.count_nonzero(inside_exact)) * cell,
        "misclassified_volume": missed + extra,
        "missed_volume": missed,
        "extra_volume": extra,
        "misclassified_percent": 100.0 * (missed + extra) / v_exact,
    }


def _round_list(a: np.ndarray, digits: int = 4):
    return np.round(np.asarray(a, dtype=float), digits).tolist()


def compare_models(
    A_true,
    B_true,
    A_id,
    B_id,
    *,
    settings: ReachSettings | None = None,
    progress=None,
    exact: bool = True,
    plot_data: bool = True,
    state_names: Sequence[str] | None = None,
) -> dict:
    """Reach tubes of a true and an identified model on one grid, and their difference.

    Both HJ tubes are solved on the same grid, fitted to the union of the two exact bounding
    boxes, so that grid effects largely cancel in the volume difference. With ``exact`` the
    true (and identified) tube volumes are also computed exactly, and the HJ tube of the true
    model is compared with the exact one (:func:`compare_hj_exact`).

    Parameters
    ----------
    A_true, B_true, A_id, B_id : array_like
        True and identified plant matrices (same shapes).
    settings : ReachSettings, optional
        Defaults to ``ReachSettings()`` (the seed's Harrier settings).
    progress : callable or bool, optional
        ``progress(stage, fraction)`` with the overall fraction done, or ``True`` for a bar.
    exact : bool, optional
        Compute the exact reference (default ``True``).
    plot_data : bool, optional
        Include the arrays :func:`plot_reach` needs (rounded to 4 decimals) under
        ``"plot_data"`` (default ``True``).
    state_names : sequence of str, optional
        Axis labels; default the Harrier's for 4 states, ``x1..xn`` otherwise.

    Returns
    -------
    dict
        Plain JSON-serializable data: ``volume_true``, ``volume_identified``,
        ``volume_difference_percent`` (HJ, identified vs true), ``exact_volume_true``,
        ``exact_volume_identified``, ``exact_volume_difference_percent``,
        ``hj_error_percent`` (HJ vs exact, true model), ``hj_vs_exact`` (the full
        :func:`compare_hj_exact` record), ``bounding_box``, ``grid``, ``settings``,
        ``timings`` and ``wall_seconds``; the exact entries are ``None`` without ``exact``.
    """
    t_start = time.perf_counter()
    settings = settings or ReachSettings()
    A_true, B_true = _check_plant(A_true, B_true)
    A_id, B_id = _check_plant(A_id, B_id)
    if A_true.shape != A_id.shape or B_true.shape != B_id.shape:
        raise ConfigError(
            f"true and identified models differ in shape: A {A_true.shape} vs {A_id.shape}, "
            f"B {B_true.shape} vs {B_id.shape}"
        )
    n, m = B_true.shape
    initial = _check_against_plant(settings, n, m)
    if state_names is None:
        state_names = _HARRIER_STATES if n == 4 else tuple(f"x{i + 1}" for i in range(n))
    state_names = [str(s_) for s_ in state_names]
    if len(state_names) != n:
        raise ConfigError(f"state_names has {len(state_names)} entries, the plant {n} states")
    report = _make_progress(progress)

    def sub(lo, hi, name):
        if report is None:
            return None
        return lambda stage, f: report(name, lo + (hi - lo) * f)

    ex_true = ExactReach.from_settings(A_true, B_true, settings)
    ex_id = ExactReach.from_settings(A_id, B_id, settings)
    (l1, h1), (l2, h2) = ex_true.bounding_box(), ex_id.bounding_box()
    blo, bhi = np.minimum(l1, l2), np.maximum(h1, h2)
    speeds = np.maximum(
        axis_speeds(A_true, B_true, settings.u_lo, settings.u_hi, blo, bhi),
        axis_speeds(A_id, B_id, settings.u_lo, settings.u_hi, blo, bhi),
    )
    grid = fit_grid(blo, bhi, settings, speeds=speeds)
    _check_memory(grid, settings)
    w_hj = 0.4 if exact else 0.5
    tube_true = hj_reach_tube(
        A_true, B_true, settings=settings, grid=grid, progress=sub(0.0, w_hj, "hj true")
    )
    tube_id = hj_reach_tube(
        A_id, B_id, settings=settings, grid=grid, progress=sub(w_hj, 2 * w_hj, "hj identified")
    )
    v_true, v_id = tube_true.volume(), tube_id.volume()
    timings = {
        "hj_true_seconds": tube_true.wall_seconds,
        "hj_identified_seconds": tube_id.wall_seconds,
        "compile_seconds": tube_true.compile_seconds + tube_id.compile_seconds,
    }
    record = None
    ev_true = ev_id = None
    sd_grid = None
    if exact:
        t0 = time.perf_counter()
        kw = {
            "samples": settings.exact_samples,
            "replicates": settings.exact_replicates,
            "seed": settings.seed,
        }
        ev_true = ex_true.volume(**kw)
        if report:
            report("exact", 2 * w_hj + 0.05)
        ev_id = ex_id.volume(**kw)  # same quasi-random points: the difference is precise
        if report:
            report("exact", 2 * w_hj + 0.1)
        sd_grid = ex_true.grid_signed_distance(grid.coordinates())
        record = compare_hj_exact(tube_true, ex_true, exact_volume=ev_true, signed_distance=sd_grid)
        timings["exact_seconds"] = time.perf_counter() - t0
    result = {
        "volume_true": v_true,
        "volume_identified": v_id,
        "volume_difference_percent": volume_difference_percent(v_id, v_true),
        "exact_volume_true": None if ev_true is None else ev_true[0],
        "exact_volume_true_stderr": None if ev_true is None else ev_true[1],
        "exact_volume_identified": None if ev_id is None else ev_id[0],
        "exact_volume_difference_percent": (
            None if ev_true is None else volume_difference_percent(ev_id[0], ev_true[0])
        ),
        "hj_error_percent": None if record is None else record["volume_error_percent"],
        "hj_vs_exact": record,
        "bounding_box": {"lo": blo.tolist(), "hi": bhi.tolist()},
        "grid": grid.to_dict(),
        "steps": tube_true.steps,
        "settings": settings.to_dict(),
        "state_names": state_names,
        "timings": timings,
    }
    if plot_data:
        result["plot_data"] = _plot_data(
            tube_true, tube_id, ex_true, initial, state_names, sd_grid is not None
        )
    result["wall_seconds"] = time.perf_counter() - t_start
    timings["total_seconds"] = result["wall_seconds"]
    if report:
        report("done", 1.0)
    return result


def _plot_data(
    tube_true: HJTube,
    tube_id: HJTube,
    ex_true: ExactReach,
    initial,
    names,
    with_exact: bool,
    exact_points: int = 121,
) -> dict:
    grid = tube_true.grid
    n = grid.ndim
    coords = grid.coordinates()
    data: dict[str, Any] = {"state_names": list(names)}
    if n >= 3:
        axes3 = (0, 1, 2)
        data["projection"] = {
            "axes": list(axes3),
            "coordinates": [_round_list(coords[i]) for i in axes3],
            "true": _round_list(tube_true.projection(axes3)),
            "identified": _round_list(tube_id.projection(axes3)),
        }
    if n >= 2:
        lo, hi = ex_true.bounding_box()
        ext = hi - lo
        axes2 = tuple(sorted(np.argsort(-ext)[:2].tolist()))
        center = np.array(initial.center, dtype=float)
        data["slice"] = {
            "axes": list(axes2),
            "at": center.tolist(),
            "coordinates": [_round_list(coords[i]) for i in axes2],
            "hj_true": _round_list(tube_true.slice(axes2, center)),
            "hj_identified": _round_list(tube_id.slice(axes2, center)),
        }
        if with_exact:
            pad = 0.05 * ext[list(axes2)]
            c2 = [
                np.linspace(lo[i] - p_, hi[i] + p_, exact_points)
                for i, p_ in zip(axes2, pad, strict=True)
            ]
            mesh = np.meshgrid(*c2, indexing="ij")
            pts = np.tile(center, (mesh[0].size, 1))
            pts[:, axes2[0]] = mesh[0].ravel()
            pts[:, axes2[1]] = mesh[1].ravel()
            step = max(float(c[1] - c[0]) for c in c2)
            sd = ex_true.signed_distance(pts, accurate_within=2 * step).reshape(mesh[0].shape)
            data["slice"]["exact_coordinates"] = [_round_list(c) for c in c2]
            data["slice"]["exact_true"] = _round_list(sd)
    return data


# --------------------------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------------------------


def plot_reach(result_or_arrays: Mapping, out_dir, *, prefix: str = "reach", dpi: int = 120):
    """Draw the reach-tube figures as PNG files.

    * ``{prefix}_projection.png``: the tube projected on the first three states (for the
      Harrier ``(v, p, r)``; the minimum of ``V`` over the others), true and identified model,
      as zero isosurfaces by marching cubes (scikit-image).
    * ``{prefix}_slice.png``: the plane of the two widest coordinates through the initial
      set's center: HJ boundaries of both models and the exact boundary of the true tube.

    Parameters
    ----------
    result_or_arrays : mapping
        A :func:`compare_models` result (its ``"plot_data"``), or that ``plot_data`` mapping
        itself, with lists or arrays.
    out_dir : str or Path
        Directory (created if missing).
    prefix : str, optional
    dpi : int, optional

    Returns
    -------
    list of str
        Paths of the files written.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    data = result_or_arrays.get("plot_data", result_or_arrays)
    if not isinstance(data, Mapping) or not ({"projection", "slice"} & set(data)):
        raise ConfigError(
            "nothing to plot: pass a compare_models result made with plot_data=True "
            "(or its 'plot_data' mapping)"
        )
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    names = list(data.get("state_names", []))
    written = []
    if "projection" in data:
        path = out / f"{prefix}_projection.png"
        _plot_projection(plt, data["projection"], names, path, dpi)
        written.append(str(path))
    if "slice" in data:
        path = out / f"{prefix}_slice.png"
        _plot_slice(plt, data["slice"], names, path, dpi)
        written.append(str(path))
    return written


def _plot_projection(plt, proj: Mapping, names, path: Path, dpi: int):
    try:
        from skimage.measure import marching_cubes
    except ImportError as exc:
        raise ImportError(
            f"the 3-D tube figure needs scikit-image; install it with:  {INSTALL_HINT}"
        ) from exc
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    axes = list(proj["axes"])
    coords = [np.asarray(c, dtype=float) for c in proj["coordinates"]]
    spacing = tuple(float(c[1] - c[0]) for c in coords)
    origin = np.array([c[0] for c in coords])
    labels = [names[i] if i < len(names) else f"x{i + 1}" for i in axes]
    fig = plt.figure(figsize=(11, 5.2))
    panels = [("true", "true model", "tab:blue"), ("identified", "identified model", "tab:orange")]
    for k, (key, title, color) in enumerate(panels):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        V = np.asarray(proj[key], dtype=float)
        if V.min() < 0 < V.max():
            verts, faces, _, _ = marching_cubes(V, level=0.0, spacing=spacing)
            mesh = Poly3DCollection(verts[faces] + origin, alpha=0.55, linewidth=0.1)
            mesh.set_facecolor(color)
            mesh.set_edgecolor("k")
            ax.add_collection3d(mesh)
        for i, setter in enumerate((ax.set_xlim, ax.set_ylim, ax.set_zlim)):
            setter(coords[i][0], coords[i][-1])
        ax.set_xlabel(labels[0])
        ax.set_ylabel(labels[1])
        ax.set_zlabel(labels[2])
        ax.set_title(f"reach tube, {title}")
        ax.set_box_aspect([float(c[-1] - c[0]) for c in coords])
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def _plot_slice(plt, sl: Mapping, names, path: Path, dpi: int):
    axes = list(sl["axes"])
    labels = [names[i] if i < len(names) else f"x{i + 1}" for i in axes]
    x, y = (np.asarray(c, dtype=float) for c in sl["coordinates"])
    fig, ax = plt.subplots(figsize=(6.4, 5.2))
    handles = []
    styles = [
        ("hj_true", "HJ, true model", "tab:blue", "-"),
        ("hj_identified", "HJ, identified model", "tab:orange", "--"),
    ]
    for key, label, color, ls in styles:
        V = np.asarray(sl[key], dtype=float)
        if V.min() < 0 < V.max():
            ax.contour(x, y, V.T, levels=[0.0], colors=color, linestyles=ls, linewidths=1.6)
            handles.append(plt.Line2D([], [], color=color, ls=ls, label=label))
    if "exact_true" in sl:
        ex_, ey = (np.asarray(c, dtype=float) for c in sl["exact_coordinates"])
        E = np.asarray(sl["exact_true"], dtype=float)
        if E.min() < 0 < E.max():
            ax.contour(ex_, ey, E.T, levels=[0.0], colors="k", linestyles=":", linewidths=1.6)
            handles.append(plt.Line2D([], [], color="k", ls=":", label="exact, true model"))
    at = sl.get("at")
    others = [i for i in range(len(at or [])) if i not in axes]
    where = ", ".join(
        f"{names[i].split()[0] if i < len(names) else f'x{i + 1}'} = {at[i]:g}" for i in others
    )
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    ax.set_title(f"tube slice at {where}" if where else "tube")
    ax.legend(handles=handles, loc="best", fontsize=9)
    ax.set_aspect("equal", adjustable="datalim")
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def save_result(result: Mapping, path) -> None:
    """Write a :func:`compare_models` result as JSON.

    Parameters
    ----------
    result : mapping
        What :func:`compare_models` returned.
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
