"""Noise benchmark: learning from noisy measurements, beside the plain least-squares baseline.

Two plants, both with A and B unknown: the Harrier of the built-in ``harrier-unknown-ab``
scenario, and the turbocharged diesel engine of Jiang & Jiang (2012, Automatica 48(10),
n = 6, m = 2, Q = diag(1, 1, 0.1, 0.1, 0.1, 0.1), R = I), with the reference model
``Am = A - B K`` of its LQR gain and ``Bm = B``. Every row adds white noise to the measured
state with a standard deviation of ``LEVEL`` times that state's RMS in the noise-free run of
the same plant (``[measurement] noise = LEVEL``, ``scale`` = the RMS), one noise seed per run
(``SeedSequence(seed, spawn_key=(case, level, run))``), and ``t_max = 300`` s.

For each row it prints how many runs were identified, the median and largest relative P error
over the learned phases, the relative A and B error of the identified model, and the relative
A and B error of the plain baseline: direct integral least squares of ``[A B]`` on the same
windows (``x(t_j) - x(t_j-1) = A int x + B int u``, the JSON's ``baseline``).

Usage: ``python benchmarks/bench_noise.py [--seeds 10] [--levels 0 1e-3 1e-2] [--workers 2]
[--cases harrier diesel] [--seed 0]``. Ten seeds of the default rows took 18 minutes on two
cores (a noisy run simulates up to 300 s; the Harrier alone, 8 minutes).
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import multiprocessing  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402

import numpy as np  # noqa: E402

CASES = ("harrier", "diesel")


def base_case(name: str) -> dict:
    """The noise-free scenario dict of a case."""
    from intuitive_control.config import read_toml
    from intuitive_control.method.design import lqr_gain
    from intuitive_control.method.settings import WeightPair
    from intuitive_control.plants import DIESEL_A, DIESEL_B, DIESEL_Q, DIESEL_X0

    if name == "harrier":
        return read_toml("harrier-unknown-ab", "scenarios", "scenario")[0]
    K = lqr_gain(DIESEL_A, DIESEL_B, WeightPair(DIESEL_Q, np.eye(2)))
    return {
        "name": "diesel-engine",
        "case": "unknown-ab",
        "plant": {"A": DIESEL_A.tolist(), "B": DIESEL_B.tolist(), "x0": DIESEL_X0.tolist()},
        "reference": {
            "Am": (DIESEL_A - DIESEL_B @ K).tolist(),
            "Bm": DIESEL_B.tolist(),
            "sign_L": 1,
        },
        "weights": [
            {"Q": np.diag(DIESEL_Q).tolist(), "R": 1.0},
            {"Q": [2.0, 0.5, 0.3, 0.1, 0.2, 0.1], "R": 0.5},
        ],
    }


def run_one(name: str, level: float, scale, noise_seed: int, seed_key) -> dict:
    """One run of a case at a noise level (in a worker process)."""
    from intuitive_control.config import parse_scenario
    from intuitive_control.experiments import result_to_dict, run_scenario

    d = base_case(name)
    if level > 0:
        seq = np.random.SeedSequence(noise_seed, spawn_key=seed_key)
        d["measurement"] = {
            "noise": level,
            "scale": list(scale),
            "seed": int(seq.generate_state(1)[0]),
        }
        d.setdefault("simulation", {})["t_max"] = 300.0
    start = time.perf_counter()
    out = result_to_dict(run_scenario(parse_scenario(d)))
    ident, base = out.get("identified") or {}, out.get("baseline") or {}
    P = [p["P_error_relative"] for p in out["optimize"] if p.get("P_error_relative") is not None]
    return {
        "outcome": out["outcome"],
        "P": max(P) if P else None,
        "A": ident.get("A_error_relative") if out["outcome"] == "identified" else None,
        "B": ident.get("B_error_relative") if out["outcome"] == "identified" else None,
        "A_base": base.get("A_error_relative"),
        "B_base": base.get("B_error_relative"),
        "wall": time.perf_counter() - start,
    }


def state_rms(name: str) -> np.ndarray:
    """RMS of each state over the noise-free run of a case."""
    from intuitive_control.config import parse_scenario
    from intuitive_control.experiments import run_scenario

    sim = run_scenario(parse_scenario(base_case(name))).simulation
    return np.sqrt(np.mean(sim.x**2, axis=0))


def _med_max(values):
    v = [x for x in values if x is not None and np.isfinite(x)]
    return "-" if not v else f"{statistics.median(v):.2g} / {max(v):.2g}"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10, help="runs per row")
    ap.add_argument("--levels", type=float, nargs="+", default=[0.0, 1e-3, 1e-2])
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=CASES)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0, help="seed of the noise seeds")
    args = ap.parse_args(argv)
    start = time.perf_counter()
    scales = {name: state_rms(name) for name in args.cases}
    jobs = {}
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(args.workers, mp_context=ctx) as pool:
        for ci, name in enumerate(args.cases):
            for li, level in enumerate(args.levels):
                runs = 1 if level == 0 else args.seeds  # the noise-free run is deterministic
                for r in range(runs):
                    key = (ci, li, r)
                    jobs[(name, level, r)] = pool.submit(
                        run_one, name, level, scales[name], args.seed, key
                    )
        results = {k: f.result() for k, f in jobs.items()}
    print(
        f"noise benchmark: {args.seeds} seeds per noisy row, seed {args.seed}, "
        f"{args.workers} workers, wall {time.perf_counter() - start:.0f} s"
    )
    print()
    print(
        "| plant | noise (x RMS) | identified | relative P error (median / max) | "
        "A error: identified | A error: baseline | B error: identified | B error: baseline |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for name in args.cases:
        for level in args.levels:
            rs = [v for (n, lv, _), v in results.items() if n == name and lv == level]
            ok = sum(r["outcome"] == "identified" for r in rs)
            print(
                f"| {name} | {level:g} | {ok} of {len(rs)} | {_med_max(r['P'] for r in rs)} | "
                f"{_med_max(r['A'] for r in rs)} | {_med_max(r['A_base'] for r in rs)} | "
                f"{_med_max(r['B'] for r in rs)} | {_med_max(r['B_base'] for r in rs)} |"
            )


if __name__ == "__main__":
    main()
