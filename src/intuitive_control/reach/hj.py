"""Hamilton-Jacobi reach tubes of linear plants, solved with ``hj_reachability`` (JAX, CPU).

The value function starts as a level-set function of ``X0`` and follows
``dV/dt = -max(H, 0)`` with ``H = max_u grad(V)'(A x + B u)``, so ``{V <= 0}`` grows into the
tube ``union over s <= T of X(s)``; the optimal input is bang-bang. ``hj_reachability``
integrates ``V <- V - dt * post(H)`` forward in time, so the growing tube needs
``post(H) = max(H, 0)`` (:func:`grow_only`) with the control maximizing ``H``.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..checks import ConfigError
from .dynamics import linear_dynamics, require_jax
from .exact import ExactReach
from .grid import GridSpec, axis_speeds, check_memory, fit_grid
from .progress import make_progress
from .sets import Ball, Box
from .settings import ReachSettings, check_against_plant, check_plant
from .volume import generalized_volume

__all__ = ["HJTube", "grow_only", "hj_reach_tube", "initial_values"]


def grow_only(hamiltonian):
    """Hamiltonian postprocessor of the growing forward tube: ``max(H, 0)``.

    Parameters
    ----------
    hamiltonian : jax.Array
        Hamiltonian values on the grid.
    """
    import jax.numpy as jnp

    return jnp.maximum(hamiltonian, 0.0)


def initial_values(grid: GridSpec, initial_set: Ball | Box, squared: bool = False):
    """Level-set function of the initial set on the grid (float64).

    The signed distance, or for a ball with ``squared`` ``(|x - c|^2 - r^2) / (2 r)``, which has
    the same zero level set and unit gradient there but no cone point at the center.

    Parameters
    ----------
    grid : GridSpec
        The grid.
    initial_set : Ball or Box
        The initial set, resolved to the grid's dimension.
    squared : bool, optional
        Use the smooth squared form for a ball.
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


def _steps(horizon: float, time_step: float) -> int:
    return int(math.ceil(horizon / time_step - 1e-9))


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
        """Final time ``T``."""
        return self.settings.horizon

    @property
    def steps(self) -> int:
        """Number of solver time steps (from the CFL step)."""
        return _steps(self.horizon, self.time_step)

    def volume(self, *, subcell: bool | None = None) -> float:
        """Generalized volume of ``{V <= 0}`` (see :func:`generalized_volume`).

        Parameters
        ----------
        subcell : bool, optional
            Sub-cell volume; default ``settings.subcell``.
        """
        sub = self.settings.subcell if subcell is None else subcell
        return generalized_volume(self.values, self.grid.spacings, subcell=sub)

    def projection(self, axes: Sequence[int] = (0, 1, 2)) -> np.ndarray:
        """Projection of the tube onto ``axes``: the minimum of ``V`` over the other axes.

        Parameters
        ----------
        axes : sequence of int, optional
            The axes kept, in the order of the result's axes.
        """
        axes = tuple(int(a) for a in axes)
        other = tuple(i for i in range(self.grid.ndim) if i not in axes)
        out = self.values.min(axis=other) if other else self.values
        return np.transpose(out, [sorted(axes).index(a) for a in axes])

    def slice(self, axes: Sequence[int] = (1, 2), at: Sequence[float] | None = None) -> np.ndarray:
        """``V`` on the plane of ``axes`` through the point ``at`` (linear interpolation).

        Parameters
        ----------
        axes : sequence of int, optional
            The two axes of the plane.
        at : sequence of float, optional
            A point of the plane (default: the grid's center).
        """
        return _slice_values(self.values, self.grid, axes, at)

    def optimal_control(self, points) -> np.ndarray:
        """Bang-bang input ``argmax_u grad(V)' B u`` at points inside the grid.

        Parameters
        ----------
        points : array_like, shape (N, n) or (n,)
            States.
        """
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
        On invalid settings, or before allocating anything for a grid whose estimated memory
        exceeds ``max_memory_bytes`` or a solve of more than ``max_steps`` CFL steps.
    ImportError
        If JAX or ``hj_reachability`` is missing (``pip install 'intuitive-control[reach]'``).
    """
    settings = settings or ReachSettings()
    A, B = check_plant(A, B)
    n, m = B.shape
    initial = check_against_plant(settings, n, m)
    if grid is None:
        bbox = ExactReach.from_settings(A, B, settings.replace(initial_set=initial)).bounding_box()
        speeds = axis_speeds(A, B, settings.u_lo, settings.u_hi, *bbox)
        grid = fit_grid(*bbox, settings, speeds=speeds)
    if grid.ndim != n:
        raise ConfigError(f"grid has {grid.ndim} axes but the plant has {n} states")
    check_memory(grid, settings)
    dt = _time_step(A, B, np.array(settings.u_lo), np.array(settings.u_hi), grid, settings.cfl)
    if _steps(settings.horizon, dt) > settings.max_steps:
        raise ConfigError(
            f"horizon {settings.horizon:g} s needs up to {settings.horizon / dt:.3g} CFL steps of "
            f"{dt:.3g} s on this grid, more than max_steps = {settings.max_steps}; use a shorter "
            "horizon, a coarser grid or raise the limit"
        )
    jax, jnp, hj = require_jax()
    report = make_progress(progress)
    with jax.enable_x64(bool(settings.float64)):
        dtype = jnp.float64 if settings.float64 else jnp.float32
        box = hj.sets.Box(jnp.asarray(grid.lo, dtype), jnp.asarray(grid.hi, dtype))
        hj_grid = hj.Grid.from_lattice_parameters_and_boundary_conditions(box, grid.shape)
        v0 = initial_values(grid, initial, squared=settings.initial_value == "squared")
        values = jnp.asarray(v0, dtype)
        del v0
        tight = settings.dissipation != "global"
        dynamics = linear_dynamics(A, B, settings.u_lo, settings.u_hi, dtype, tight)
        scheme = {
            "global": hj.artificial_dissipation.global_lax_friedrichs,
            "local": hj.artificial_dissipation.local_lax_friedrichs,
            "local_local": hj.artificial_dissipation.local_local_lax_friedrichs,
        }[settings.dissipation]
        solver = hj.SolverSettings.with_accuracy(
            settings.accuracy,
            hamiltonian_postprocessor=grow_only,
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
        time_step=dt,
    )
