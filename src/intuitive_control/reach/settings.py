"""Settings of a reach-tube computation, and the checks of a plant against them."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from ..checks import ConfigError
from ..config.fields import check_keys
from .sets import Ball, Box, checked_value, float_tuple, initial_set_from_dict

__all__ = [
    "ACCURACIES",
    "DISSIPATIONS",
    "LAYOUTS",
    "MAX_AXIS_POINTS",
    "ReachSettings",
    "check_against_plant",
    "check_plant",
]

#: Accuracy names of ``hj_reachability.SolverSettings.with_accuracy``: spatial scheme and
#: Runge-Kutta order (first order + RK1, ENO2 + RK2, WENO3 + RK3, WENO5 + RK3).
ACCURACIES = ("low", "medium", "high", "very_high")

#: Lax-Friedrichs dissipation: "global" (the library default; the bound on ``|dH/dp|`` is taken
#: over all gradients on the grid), "local" (gradients at the point and its neighbours along
#: each axis) and "local_local" (only the point's one-sided gradients, the least dissipative).
DISSIPATIONS = ("global", "local", "local_local")

#: Ways to spread an int grid budget over the axes (see ``ReachSettings.layout``).
LAYOUTS = ("speed", "equal", "cube")

#: Largest ``grid`` entry: a million points on one axis already needs about 0.1 GiB in 1-D,
#: and more than any memory in two or more dimensions.
MAX_AXIS_POINTS = 10**6


def _choice(raw, key: str, choices: tuple[str, ...]) -> str:
    if not (isinstance(raw, str) and raw in choices):
        raise ConfigError(f"{key} must be one of {choices}, got {raw!r}")
    return raw


def _grid(raw) -> int | tuple[int, ...]:
    bounds = {"low": 7, "high": MAX_AXIS_POINTS}
    if isinstance(raw, (list, tuple, np.ndarray)):
        if len(raw) == 0:
            raise ConfigError("grid must give at least one axis")
        return tuple(checked_value(v, "int", f"grid[{i}]", **bounds) for i, v in enumerate(raw))
    return checked_value(raw, "int", "grid", **bounds)


def _input_box(u_lo, u_hi) -> tuple[tuple[float, ...], tuple[float, ...]]:
    lo = float_tuple(u_lo, "u_lo")
    hi = float_tuple(u_hi, "u_hi")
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
    return lo, hi


def _domain(raw) -> tuple[tuple[float, ...], tuple[float, ...]]:
    if not (isinstance(raw, (list, tuple)) and len(raw) == 2):
        raise ConfigError(f"domain must be a pair (lo, hi), got {raw!r}")
    dlo = float_tuple(raw[0], "domain lo")
    dhi = float_tuple(raw[1], "domain hi", len(dlo))
    if any(a >= b for a, b in zip(dlo, dhi, strict=True)):
        raise ConfigError(f"domain needs lo < hi in every coordinate, got {dlo}, {dhi}")
    return dlo, dhi


@dataclass(frozen=True)
class ReachSettings:
    """Immutable settings of a reach-tube computation.

    The defaults are the seed's Harrier settings (unit ball around the origin, horizon 0.3 s,
    ``|delta_a| <= 0.5``, ``|delta_r| <= 5``) with solver settings tuned for about 1 % volume
    accuracy in under a minute on two cores (see ``docs/reachability.md``). Named factories:
    :meth:`harrier`, :meth:`with_accuracy`, :meth:`baseline`, :meth:`quick`. Every invalid
    value raises a one-line :class:`ConfigError` that names its field.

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
        with "cube" it is ``N`` points per axis. A sequence gives the points per axis. Each
        entry lies in ``[7, MAX_AXIS_POINTS]``.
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
        Cells between the tube's bounding box and the edge of the fitted grid (1 to 1000).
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
    max_steps : int
        Refuse HJ solves that would take more CFL time steps than this (a long horizon, a
        tiny CFL number); the defaults take about 60.
    progress_segments : int
        Number of pieces (1 to 1000) the horizon is solved in when a progress callback is
        given.
    exact_samples : int
        Points per randomized quasi-Monte Carlo replicate for the exact volume (a power of 2
        from 64 to 2**24).
    exact_replicates : int
        Independent replicates (2 to 64, for the standard error).
    seed : int
        Seed (>= 0) of all randomness (direction sets and quasi-Monte Carlo scrambling).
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
    max_steps: int = 1000
    progress_segments: int = 10
    exact_samples: int = 2**16
    exact_replicates: int = 4
    seed: int = 0

    def __post_init__(self):
        def put(name, checked):
            object.__setattr__(self, name, checked)

        put("horizon", checked_value(self.horizon, "float", "horizon", low=0, low_open=True))
        lo, hi = _input_box(self.u_lo, self.u_hi)
        put("u_lo", lo)
        put("u_hi", hi)
        if isinstance(self.initial_set, Mapping):
            put("initial_set", initial_set_from_dict(self.initial_set))
        elif not isinstance(self.initial_set, (Ball, Box)):
            raise ConfigError(
                f"initial_set must be a Ball or a Box, got {type(self.initial_set).__name__}"
            )
        put("grid", _grid(self.grid))
        put("layout", _choice(self.layout, "layout", LAYOUTS))
        put("fit_domain", checked_value(self.fit_domain, "bool", "fit_domain"))
        put("initial_value", _choice(self.initial_value, "initial_value", ("squared", "distance")))
        put(
            "margin_cells",
            checked_value(self.margin_cells, "float", "margin_cells", low=1, high=1000),
        )
        if self.domain is not None:
            put("domain", _domain(self.domain))
        put("accuracy", _choice(self.accuracy, "accuracy", ACCURACIES))
        put("dissipation", _choice(self.dissipation, "dissipation", DISSIPATIONS))
        put("cfl", checked_value(self.cfl, "float", "cfl", low=0, low_open=True, high=1))
        put("float64", checked_value(self.float64, "bool", "float64"))
        put("subcell", checked_value(self.subcell, "bool", "subcell"))
        put(
            "max_memory_bytes",
            checked_value(self.max_memory_bytes, "int", "max_memory_bytes", low=1),
        )
        put("max_steps", checked_value(self.max_steps, "int", "max_steps", low=1))
        put(
            "progress_segments",
            checked_value(self.progress_segments, "int", "progress_segments", low=1, high=1000),
        )
        s = checked_value(self.exact_samples, "int", "exact_samples", low=64, high=2**24)
        if s & (s - 1):
            raise ConfigError(f"exact_samples must be a power of 2, got {s}")
        put("exact_samples", s)
        put(
            "exact_replicates",
            checked_value(self.exact_replicates, "int", "exact_replicates", low=2, high=64),
        )
        put("seed", checked_value(self.seed, "int", "seed", low=0))

    # -- named factories ---------------------------------------------------------------------

    @classmethod
    def harrier(cls, **overrides) -> ReachSettings:
        """The seed's Harrier settings with the tuned solver (same as ``ReachSettings()``).

        Parameters
        ----------
        **overrides
            Fields to change.
        """
        return cls(**overrides)

    @classmethod
    def with_accuracy(cls, accuracy: str, **overrides) -> ReachSettings:
        """Settings using ``hj_reachability``'s scheme ``accuracy`` (see :data:`ACCURACIES`).

        ``"medium"`` (ENO2 + RK2) keeps the library's CFL number 0.75: it loses accuracy
        quickly at larger ones.

        Parameters
        ----------
        accuracy : str
            One of :data:`ACCURACIES`.
        **overrides
            Fields to change.
        """
        base = {"accuracy": _choice(accuracy, "accuracy", ACCURACIES)}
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

        Parameters
        ----------
        **overrides
            Fields to change.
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
        """A coarse grid (budget ``17**n``) for smoke tests; volume errors of a few %.

        Parameters
        ----------
        **overrides
            Fields to change.
        """
        base = {"grid": 17, "exact_samples": 2**14}
        base.update(overrides)
        return cls(**base)

    def replace(self, **changes) -> ReachSettings:
        """A copy with some fields changed (validated again).

        Parameters
        ----------
        **changes
            Fields to change.
        """
        return replace(self, **changes)

    def to_dict(self) -> dict:
        """Plain-data form (JSON-serializable)."""
        d = asdict(self)
        d["initial_set"] = self.initial_set.to_dict()
        d["grid"] = self.grid if isinstance(self.grid, int) else list(self.grid)
        return d

    @classmethod
    def from_dict(cls, data: Mapping) -> ReachSettings:
        """Inverse of :meth:`to_dict`; unknown keys raise a :class:`ConfigError`.

        Parameters
        ----------
        data : mapping
            Plain data as written by :meth:`to_dict` (missing fields take their defaults).
        """
        check_keys(data, cls.__dataclass_fields__, "reach settings")
        data = dict(data)
        domain = data.get("domain")
        if isinstance(domain, (list, tuple)) and len(domain) == 2:
            data["domain"] = (tuple(domain[0]), tuple(domain[1]))
        if isinstance(data.get("grid"), list):
            data["grid"] = tuple(data["grid"])
        return cls(**data)


def check_plant(A, B) -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` as float arrays of shapes (n, n) and (n, m), or a :class:`ConfigError`.

    Parameters
    ----------
    A, B : array_like
        Plant matrices; a 1-D ``B`` of ``n`` entries is one input column.
    """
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


def check_against_plant(settings: ReachSettings, n: int, m: int) -> Ball | Box:
    """Check the sizes in ``settings`` against a plant; return the resolved initial set.

    Parameters
    ----------
    settings : ReachSettings
        The settings to check.
    n, m : int
        Numbers of states and inputs of the plant.
    """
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
