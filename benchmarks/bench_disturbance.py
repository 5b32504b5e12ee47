"""Disturbance benchmark: learning while white process noise pushes the plant.

The two plants of ``bench_noise.py`` (the Harrier of ``harrier-unknown-ab`` and the diesel
engine of Jiang & Jiang 2012), both with A and B unknown. Every row pushes the simulated plant
with white noise on every state (``[disturbance] intensity = REL``, ``scale`` = that state's
RMS in the disturbance-free run: Wiener increments of ``REL`` times the RMS per square root of
a second), optionally with white measurement noise of ``NOISE`` times the RMS on top
(``[measurement]``), one seed per run (``SeedSequence(seed, spawn_key=(case, row, run))``,
spawned into the disturbance's and the measurement's seeds). A run has ``t_max`` = 120 s
(Harrier) or 240 s (diesel engine) to reach ``identified``.

For each row it prints how many runs were identified, the median and largest relative P error
over the learned phases, the relative A and B errors of the identified model, and the share
of entries of every phase's ``P``, ``K`` and the identified ``A``, ``B`` whose 95 % interval
(``+- 1.96`` standard errors) holds the truth, over the identified runs.

Usage: ``python benchmarks/bench_disturbance.py [--seeds 10] [--cases harrier diesel]
[--rows 0 1 2] [--workers 2] [--seed 0]``; rows: 0 = REL 1e-2, 1 = REL 1e-1, 2 = REL 1e-2 with
measurement noise 1e-3.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import multiprocessing  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from concurrent.futures import ProcessPoolExecutor, as_completed  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_noise  # noqa: E402

#: (disturbance REL, measurement noise) of each row.
ROWS = ((1e-2, 0.0), (1e-1, 0.0), (1e-2, 1e-3))
#: Longest run per case, seconds.
T_MAX = {"harrier": 120.0, "diesel": 240.0}
Z95 = 1.959964


def _covered(est, se, truth) -> tuple[int, int]:
    """Entries of ``est`` within 1.96 ``se`` of ``truth``, and the count of entries."""
    est, se, truth = (np.asarray(v, dtype=float) for v in (est, se, truth))
    return int(np.sum(np.abs(est - truth) <= Z95 * se)), est.size


def run_one(name: str, row: int, scale, seed: int, key) -> dict:
    """One run of a case in a row (in a worker process)."""
    from intuitive_control.config import parse_scenario
    from intuitive_control.experiments import result_to_dict, run_scenario

    rel, noise = ROWS[row]
    d = bench_noise.base_case(name)
    dist_seq, meas_seq = np.random.SeedSequence(seed, spawn_key=key).spawn(2)
    d["disturbance"] = {
        "intensity": rel,
        "scale": list(scale),
        "seed": int(dist_seq.generate_state(1)[0]),
    }
    if noise > 0:
        d["measurement"] = {
            "noise": noise,
            "scale": list(scale),
            "seed": int(meas_seq.generate_state(1)[0]),
        }
    d.setdefault("simulation", {})["t_max"] = T_MAX[name]
    start = time.perf_counter()
    out = result_to_dict(run_scenario(parse_scenario(d)))
    ok = out["outcome"] == "identified"
    ident = out.get("identified") or {}
    P = [p["P_error_relative"] for p in out["optimize"] if p.get("P_error_relative") is not None]
    hits = total = 0
    if ok:
        pairs = [(p["P"], p["P_se"], p["P_star"]) for p in out["optimize"]]
        pairs += [(ident["A"], ident["A_se"], ident["A_true"])]
        pairs += [(ident["B"], ident["B_se"], ident["B_true"])]
        for est, se, truth in pairs:
            if se is not None:
                h, t = _covered(est, se, truth)
                hits, total = hits + h, total + t
    t_ident = next((e["t"] for e in out["stages"] if e["stage"] == "identified"), None)
    return {
        "outcome": out["outcome"],
        "t": t_ident,
        "P": max(P) if P else None,
        "A": ident.get("A_error_relative") if ok else None,
        "B": ident.get("B_error_relative") if ok else None,
        "hits": hits,
        "total": total,
        "wall": time.perf_counter() - start,
    }


def _med_max(values):
    v = [x for x in values if x is not None and np.isfinite(x)]
    return "-" if not v else f"{statistics.median(v):.2g} / {max(v):.2g}"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10, help="runs per row")
    ap.add_argument("--cases", nargs="+", default=list(T_MAX), choices=list(T_MAX))
    ap.add_argument("--rows", type=int, nargs="+", default=list(range(len(ROWS))))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0, help="seed of the run seeds")
    args = ap.parse_args(argv)
    start = time.perf_counter()
    scales = {name: bench_noise.state_rms(name) for name in args.cases}
    jobs = {}
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(args.workers, mp_context=ctx) as pool:
        for ci, name in enumerate(args.cases):
            for row in args.rows:
                for r in range(args.seeds):
                    jobs[(name, row, r)] = pool.submit(
                        run_one, name, row, scales[name], args.seed, (ci, row, r)
                    )
        results = {}
        for future in as_completed(jobs.values()):  # each run as it ends, on stderr
            key = next(k for k, f in jobs.items() if f is future)
            results[key] = r = future.result()
            print(
                key,
                {k: v for k, v in r.items() if k not in ("hits", "total")},
                f"coverage {r['hits']}/{r['total']}",
                file=sys.stderr,
                flush=True,
            )
    print(
        f"disturbance benchmark: {args.seeds} seeds per row, seed {args.seed}, "
        f"{args.workers} workers, wall {time.perf_counter() - start:.0f} s"
    )
    print()
    print(
        "| plant | disturbance (x RMS / sqrt s) | measurement noise (x RMS) | identified | "
        "time identified [s] | relative P error | relative A error | relative B error | "
        "95 % coverage |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for name in args.cases:
        for row in args.rows:
            rs = [v for (n, rw, _), v in results.items() if n == name and rw == row]
            ok = sum(r["outcome"] == "identified" for r in rs)
            hits, total = sum(r["hits"] for r in rs), sum(r["total"] for r in rs)
            cover = f"{100 * hits / total:.1f} %" if total else "-"
            others = sorted({r["outcome"] for r in rs} - {"identified"})
            rel, noise = ROWS[row]
            print(
                f"| {name} | {rel:g} | {noise:g} | {ok} of {len(rs)}"
                f"{' (' + ', '.join(others) + ')' if others else ''} | "
                f"{_med_max(r['t'] for r in rs)} | {_med_max(r['P'] for r in rs)} | "
                f"{_med_max(r['A'] for r in rs)} | {_med_max(r['B'] for r in rs)} | {cover} |"
            )


if __name__ == "__main__":
    main()
