"""Error-bar calibration: how often the 95 % intervals of the learned and identified matrices
hold the truth, over seeded noisy batches.

Every run simulates the Harrier (the plant of ``harrier-unknown-ab``) under
``u = -K0 y + d(t)`` for ``--windows`` windows of 10 ms at 1 kHz, input held over two samples,
with ``d`` the built-in exploration (200 sines of amplitude 0.1 up to 25 Hz, its own seed per
run) and ``y = x + v`` the measured state: white noise of standard deviation ``LEVEL`` times
each state's RMS (measured on a noise-free batch of the same length). From each batch it
learns both weight pairs of the built-in scenario as a noisy phase does (``phase.learn``: the
more precise of off-policy iteration and the LQR of the integral least-squares model, both on
the test-function equations), identifies ``A`` and ``B`` from the two ``P_i, K_i``, fits the
integral least-squares baseline, and takes the standard errors of all of them from the block
bootstrap the controller uses for noisy runs (``method/bootstrap.py``). For every entry of
``P_1, P_2, K_1, K_2``, the identified ``A, B`` and the baseline's ``A, B`` it counts whether
``|estimate - truth| <= 1.96 se``. A calibrated error bar covers about 95 % of the entries;
one that is 2x too small covers about 68 %, 2x too large 99.99 %.

Seeds: run ``r`` of level ``k`` uses ``SeedSequence(seed, spawn_key=(k, r))`` for its noise
and exploration.

Usage: ``python benchmarks/bench_coverage.py [--runs 100] [--levels 1e-3 1e-2]
[--windows 2000] [--workers 2] [--seed 0]``; 100 runs per level take about 3 minutes on two
cores.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import time  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402

import numpy as np  # noqa: E402
from scipy.linalg import solve_continuous_are  # noqa: E402

from intuitive_control.method.bootstrap import bootstrap_errors  # noqa: E402
from intuitive_control.method.design import lqr_gain  # noqa: E402
from intuitive_control.method.estimate import integral_least_squares  # noqa: E402
from intuitive_control.method.excitation import SumOfSines  # noqa: E402
from intuitive_control.method.identify import identify  # noqa: E402
from intuitive_control.method.optimize import OptimizeSettings  # noqa: E402
from intuitive_control.method.phase import learn  # noqa: E402
from intuitive_control.method.recorder import WindowRecorder  # noqa: E402
from intuitive_control.method.reference import zoh_discretize  # noqa: E402
from intuitive_control.method.settings import WeightPair  # noqa: E402
from intuitive_control.plants import HARRIER_A, HARRIER_B  # noqa: E402

#: The stabilizing gain MRAC hands on in ``harrier-unknown-ab`` (rounded).
K0 = np.array([[0.0049, 2.2541, 0.3566, 3.2969], [0.2160, 0.6220, -2.0155, 2.0002]])
WEIGHTS = [WeightPair(np.eye(4), np.eye(2)), WeightPair(4.0 * np.eye(4), 0.5 * np.eye(2))]
X0 = np.array([0.1, 0.2, -0.1, 0.5])
NAMES = ("P1", "P2", "K1", "K2", "A identified", "B identified", "A baseline", "B baseline")


def batch(windows: int, scale: np.ndarray | None, seq: np.random.SeedSequence):
    """One batch of windows; ``scale`` = per-state noise standard deviation (None: exact)."""
    h = 1e-3
    Phi, Gam = zoh_discretize(HARRIER_A, HARRIER_B, h)
    ex_seed, noise_seed = seq.spawn(2)
    d = SumOfSines(2, amplitude=0.1, seed=int(ex_seed.generate_state(1)[0]))
    rng = np.random.default_rng(noise_seed)
    x, t, u = X0.copy(), 0.0, np.zeros(2)

    def measure(x):
        return x if scale is None else x + scale * rng.standard_normal(4)

    y = measure(x)
    rec = WindowRecorder(4, 2, 0.01, 2)
    rec.start(t, y)
    states = []
    while rec.n_windows < windows:
        if rec.block_start:
            u = -K0 @ y + d(t)
        x = Phi @ x + Gam @ u
        t += h
        states.append(x)
        y = measure(x)
        rec.add(t, y, u)
    return rec.data(), np.sqrt(np.mean(np.array(states) ** 2, axis=0))


def one_run(windows: int, scale, seed: int, key) -> dict:
    """z-scores ``(estimate - truth) / se`` of every entry of one noisy batch."""
    data, _ = batch(windows, scale, np.random.SeedSequence(seed, spawn_key=key))
    settings = OptimizeSettings()
    res = [learn(data, w, K0, settings, model_based=None) for w in WEIGHTS]
    Ps = [solve_continuous_are(HARRIER_A, HARRIER_B, w.Q, w.R) for w in WEIGHTS]
    Ks = [lqr_gain(HARRIER_A, HARRIER_B, w) for w in WEIGHTS]
    ident = identify(
        [r.P for r in res], [r.K for r in res], [w.Q for w in WEIGHTS], [w.R for w in WEIGHTS]
    )
    base = integral_least_squares(data)
    # the error bars the controller reports for noisy samples (conclude.conclude_phase)
    boot_seed = int(np.random.SeedSequence(seed, spawn_key=key + (1,)).generate_state(1)[0])
    how = [r.model_based for r in res]
    errs = bootstrap_errors(data, WEIGHTS, [K0, K0], settings, model_based=how, seed=boot_seed)
    iu = np.triu_indices(4)
    pairs = [
        ((res[0].P - Ps[0])[iu], errs.P_se[0][iu]),
        ((res[1].P - Ps[1])[iu], errs.P_se[1][iu]),
        (res[0].K - Ks[0], errs.K_se[0]),
        (res[1].K - Ks[1], errs.K_se[1]),
        (ident.A - HARRIER_A, errs.se_A),
        (ident.B - HARRIER_B, errs.se_B),
        (base.A - HARRIER_A, errs.baseline_se_A),
        (base.B - HARRIER_B, errs.baseline_se_B),
    ]
    out = {name: (e / s).ravel() for name, (e, s) in zip(NAMES, pairs, strict=True)}
    out["P error"] = max(
        np.linalg.norm(r.P - P) / np.linalg.norm(P) for r, P in zip(res, Ps, strict=True)
    )
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=100, help="seeded batches per level")
    ap.add_argument("--levels", type=float, nargs="+", default=[1e-3, 1e-2])
    ap.add_argument("--windows", type=int, default=2000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    start = time.perf_counter()
    _, rms = batch(args.windows, None, np.random.SeedSequence(args.seed))
    with ProcessPoolExecutor(args.workers) as pool:
        futures = {
            (k, r): pool.submit(one_run, args.windows, level * rms, args.seed, (k, r))
            for k, level in enumerate(args.levels)
            for r in range(args.runs)
        }
        results = {key: f.result() for key, f in futures.items()}
    print(
        f"error-bar coverage: {args.runs} runs per level of {args.windows} windows, "
        f"seed {args.seed}, {args.workers} workers, wall {time.perf_counter() - start:.0f} s"
    )
    print()
    header = " | ".join(NAMES)
    print(f"| noise (x RMS) | median relative P error | {header} |")
    print("| --- | --- | " + " | ".join("---" for _ in NAMES) + " |")
    for k, level in enumerate(args.levels):
        runs = [results[(k, r)] for r in range(args.runs)]
        cells = []
        for name in NAMES:
            z = np.concatenate([run[name] for run in runs])
            z = z[np.isfinite(z)]
            cells.append(f"{np.mean(np.abs(z) <= 1.96):.1%}" if z.size else "-")
        err = np.median([run["P error"] for run in runs])
        print(f"| {level:g} | {err:.2g} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
