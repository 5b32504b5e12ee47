"""Benchmark: HJ reach tubes of the 4-D Harrier against the exact reference.

For each grid size N (N**4 points) it runs, each in a fresh process (so that compile time and
peak memory are per run):

* ``baseline``: hj_reachability as it comes, ``ReachSettings.baseline()`` -- library default
  accuracy "medium", CFL 0.75, float64, N points per axis on a cube 25 % wider than the tube,
  signed-distance initial values, point count for the volume;
* ``tuned``: the package defaults, ``ReachSettings()`` -- "high" (WENO3 + RK3), CFL 0.9,
  float32, the N**4 points spread in proportion to the characteristic speed per axis on a
  grid fitted to the tube, smooth initial values, local Lax-Friedrichs dissipation and
  sub-cell volume.

The exact tube volume (randomized quasi-Monte Carlo over the exact signed distance) is
computed once; every run reports its volume error against it, the volume of misclassified
cells (grid points the HJ tube and the exact tube put on different sides) and the time of the
exact classification of its grid. Ratios are baseline / tuned at the same N.

Usage::

    python benchmarks/bench_reachability.py            # N = 21, 31, 41 (about 8 min)
    python benchmarks/bench_reachability.py --quick    # N = 15, 21 (about 1 min)
    python benchmarks/bench_reachability.py --grids 21 31 41 51 --baseline-grids 21 31
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time

import numpy as np

from intuitive_control.plants import HARRIER_A, HARRIER_B
from intuitive_control.reach import (
    ExactReach,
    ReachSettings,
    axis_speeds,
    estimate_hj_bytes,
    fit_grid,
    hj_reach_tube,
)
from intuitive_control.reach.dynamics import linear_dynamics
from intuitive_control.reach.hj import grow_only, initial_values


def _peak_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


#: Cumulative changes from the baseline towards the tuned settings (run at one N); the last
#: step to the tuned settings is the speed-proportional layout.
ABLATION = {
    "a1-float32": {"float64": False},
    "a2-fitted": {"fit_domain": True, "layout": "equal"},
    "a3-subcell": {"subcell": True},
    "a4-high": {"accuracy": "high", "cfl": 0.9},
    "a5-llf": {"dissipation": "local_local"},
    "a6-smooth": {"initial_value": "squared"},
}


def _ablation(kind: str) -> dict:
    """The changes of ``kind`` and of all the steps before it (cumulative)."""
    out: dict = {}
    for name, change in ABLATION.items():
        out.update(change)
        if name == kind:
            return out
    raise KeyError(kind)


def _settings(kind: str, n_grid: int) -> ReachSettings:
    if kind == "baseline":
        return ReachSettings.baseline(grid=n_grid)
    if kind in ABLATION:
        return ReachSettings.baseline(grid=n_grid, **_ablation(kind))
    return ReachSettings(grid=n_grid)


def profile_step(n_grid: int) -> None:
    """Split one Euler step of the tuned solver into its parts (compiled separately)."""
    import hj_reachability as hj
    import jax
    import jax.numpy as jnp
    from hj_reachability import time_integration

    st = ReachSettings(grid=n_grid)
    ex = ExactReach.from_settings(HARRIER_A, HARRIER_B, st)
    bbox = ex.bounding_box()
    grid = fit_grid(*bbox, st, speeds=axis_speeds(HARRIER_A, HARRIER_B, st.u_lo, st.u_hi, *bbox))
    box = hj.sets.Box(jnp.asarray(grid.lo, jnp.float32), jnp.asarray(grid.hi, jnp.float32))
    g = hj.Grid.from_lattice_parameters_and_boundary_conditions(box, grid.shape)
    v = jnp.asarray(initial_values(grid, st.initial_set.resolved(4), squared=True), jnp.float32)
    parts = {}
    for name, diss, tight in (
        ("global", hj.artificial_dissipation.global_lax_friedrichs, False),
        ("local_local", hj.artificial_dissipation.local_local_lax_friedrichs, True),
    ):
        dyn = linear_dynamics(HARRIER_A, HARRIER_B, st.u_lo, st.u_hi, jnp.float32, tight)
        solver = hj.SolverSettings.with_accuracy(
            "high", hamiltonian_postprocessor=grow_only, artificial_dissipation_scheme=diss
        )
        parts[f"euler step, {name} LF"] = jax.jit(
            lambda v, solver=solver, dyn=dyn: time_integration.euler_step(
                solver, dyn, g, jnp.float32(0.0), v, max_time_step=jnp.float32(1.0)
            )[1]
        )
    parts["upwind gradients (WENO3)"] = jax.jit(
        lambda v: g.upwind_grad_values(hj.finite_differences.upwind_first.WENO3, v)
    )
    print(f"one Euler step on the tuned N={n_grid} grid {grid.shape} ({grid.points} points):")
    for name, fn in parts.items():
        jax.block_until_ready(fn(v))
        t0 = time.perf_counter()
        for _ in range(5):
            jax.block_until_ready(fn(v))
        dt = (time.perf_counter() - t0) / 5
        print(f"  {name:28s} {1e3 * dt:7.1f} ms  ({1e9 * dt / grid.points:5.0f} ns/point)")


def worker(kind: str, n_grid: int, exact_volume: float) -> dict:
    """One HJ run and the exact classification of its grid (in this process)."""
    base_mib = _peak_mib()
    st = _settings(kind, n_grid)
    ex = ExactReach.from_settings(HARRIER_A, HARRIER_B, st)
    bbox = ex.bounding_box()
    speeds = axis_speeds(HARRIER_A, HARRIER_B, st.u_lo, st.u_hi, *bbox)
    grid = fit_grid(*bbox, st, speeds=speeds)
    t0 = time.perf_counter()
    tube = hj_reach_tube(HARRIER_A, HARRIER_B, settings=st, grid=grid)
    t_hj = time.perf_counter() - t0
    hj_mib = _peak_mib()
    volume = tube.volume()
    t1 = time.perf_counter()
    sd = ex.grid_signed_distance(grid.coordinates())
    t_exact = time.perf_counter() - t1
    inside_exact = sd <= 0
    inside_hj = tube.values <= 0
    mis = np.count_nonzero(inside_exact != inside_hj) * grid.cell_volume
    return {
        "kind": kind,
        "N": n_grid,
        "shape": list(grid.shape),
        "points": grid.points,
        "steps": tube.steps,
        "compile_s": tube.compile_seconds,
        "solve_s": tube.wall_seconds,
        "hj_total_s": t_hj,
        "per_point_step_ns": 1e9 * tube.wall_seconds / (grid.points * tube.steps),
        "peak_mib": hj_mib,
        "process_base_mib": base_mib,
        "estimate_mib": estimate_hj_bytes(
            grid.shape, accuracy=st.accuracy, float64=st.float64, dissipation=st.dissipation
        )
        / 2**20,
        "volume": volume,
        "error_percent": 100 * (volume / exact_volume - 1),
        "misclassified_percent": 100 * mis / exact_volume,
        "exact_grid_s": t_exact,
    }


def run_child(kind: str, n_grid: int, exact_volume: float) -> dict:
    cmd = [
        sys.executable,
        os.path.abspath(__file__),
        "--worker",
        kind,
        str(n_grid),
        repr(exact_volume),
    ]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="N = 15, 21 only")
    ap.add_argument("--grids", type=int, nargs="+", help="N of the tuned runs")
    ap.add_argument("--baseline-grids", type=int, nargs="+", help="N of the baseline runs")
    ap.add_argument(
        "--ablation",
        type=int,
        default=None,
        help="N of the one-change-at-a-time runs (default 21; 0 to skip)",
    )
    ap.add_argument("--profile", action="store_true", help="time the parts of one step")
    ap.add_argument("--json", help="also write the rows as JSON here")
    ap.add_argument("--worker", nargs=3, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        kind, n_grid, vol = args.worker
        print(json.dumps(worker(kind, int(n_grid), float(vol))))
        return 0
    grids = args.grids or ([15, 21] if args.quick else [21, 31, 41])
    base_grids = args.baseline_grids or ([15, 21] if args.quick else [21, 31, 41])
    st = ReachSettings()
    t0 = time.perf_counter()
    ex = ExactReach.from_settings(HARRIER_A, HARRIER_B, st)
    exact_volume, stderr = ex.volume(samples=2**16, replicates=4)
    t_exact = time.perf_counter() - t0
    print(
        f"exact tube volume {exact_volume:.3f} +- {stderr:.3f} (RQMC 4 x 2^16 points, "
        f"{t_exact:.1f} s)"
    )
    print(
        f"cpus: {os.cpu_count()}, load average at start: "
        f"{', '.join(f'{x:.1f}' for x in os.getloadavg())}"
    )
    rows = []
    n_abl = args.ablation if args.ablation is not None else (0 if args.quick else 21)
    if n_abl:
        for kind in ("baseline", *ABLATION, "tuned"):
            row = run_child(kind, n_abl, exact_volume)
            rows.append(row)
            print(
                f"  {kind:10s} N={n_abl}: {row['solve_s']:.1f} s solve, "
                f"{row['error_percent']:+.2f} % volume",
                flush=True,
            )
    for n_grid in sorted(set(grids) | set(base_grids)):
        for kind in ("baseline", "tuned"):
            if (kind == "tuned" and n_grid not in grids) or (
                kind == "baseline" and n_grid not in base_grids
            ):
                continue
            if n_grid == n_abl:
                continue  # measured above
            st_k = _settings(kind, n_grid)
            need = estimate_hj_bytes(
                (n_grid,) * 4, float64=st_k.float64, dissipation=st_k.dissipation
            )
            if need > _settings(kind, n_grid).max_memory_bytes:
                print(f"skip {kind} N={n_grid}: needs about {need / 2**30:.1f} GiB")
                continue
            row = run_child(kind, n_grid, exact_volume)
            rows.append(row)
            print(
                f"  {kind:8s} N={n_grid}: {row['solve_s']:.1f} s solve, "
                f"{row['error_percent']:+.2f} % volume",
                flush=True,
            )
    hdr = (
        f"{'run':10s} {'N':>3s} {'shape':>16s} {'points':>9s} {'steps':>5s} {'compile':>7s} "
        f"{'solve':>7s} {'ns/pt/step':>10s} {'peak MiB':>8s} {'est MiB':>7s} "
        f"{'vol err':>8s} {'miscl.':>7s} {'exact':>6s}"
    )
    print()
    print(hdr)
    print("-" * len(hdr))
    for r in rows:
        shape = "x".join(map(str, r["shape"]))
        print(
            f"{r['kind']:10s} {r['N']:3d} {shape:>16s} {r['points']:9d} {r['steps']:5d} "
            f"{r['compile_s']:6.1f}s {r['solve_s']:6.1f}s {r['per_point_step_ns']:10.0f} "
            f"{r['peak_mib']:8.0f} {r['estimate_mib']:7.0f} {r['error_percent']:+7.2f}% "
            f"{r['misclassified_percent']:6.2f}% {r['exact_grid_s']:5.1f}s"
        )
    print()
    by = {(r["kind"], r["N"]): r for r in rows}
    for n_grid in sorted(set(grids) & set(base_grids)):
        b, t = by.get(("baseline", n_grid)), by.get(("tuned", n_grid))
        if b and t:
            print(
                f"N={n_grid}: baseline/tuned solve time x{b['solve_s'] / t['solve_s']:.2f}, "
                f"steps x{b['steps'] / t['steps']:.2f}, per point-step "
                f"x{b['per_point_step_ns'] / t['per_point_step_ns']:.2f}, peak memory "
                f"x{b['peak_mib'] / t['peak_mib']:.2f}; |volume error| "
                f"{abs(b['error_percent']):.2f} % -> {abs(t['error_percent']):.2f} %"
            )
    if rows:
        print(
            f"(peaks include the interpreter with NumPy/SciPy, about "
            f"{rows[0]['process_base_mib']:.0f} MiB, and JAX itself, about 150 MiB)"
        )
    if args.profile:
        profile_step(grids[0])
    print(f"total {time.perf_counter() - t0:.0f} s")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(
                {"exact_volume": exact_volume, "exact_stderr": stderr, "rows": rows}, fh, indent=1
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
