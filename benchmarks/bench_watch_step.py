"""The watch's cost on the sampling path: ``WatchStage.step`` in a paced 1 kHz loop, with its
block test inline and through the solver off the sampling path.

The Harrier (``harrier-unknown-ab``), its true model taken as the identified one, is watched
in a loop paced at the scenario's sample rate (a sleep to each sample's instant) for
``--seconds``, with seeded measurement noise ``--noise`` times each state's RMS in the
noise-free built-in run. Each mode (``inline``, ``deferred``, ``background``, ``process``)
watches the same samples. Columns: the step's median, p99 and largest time, the steps over
100 us and over 1 ms, the largest step of those at which a block closed (its test run
inline, or its windows frozen), the ratio of that to inline's, the largest of the steps after
those (the test asked for, off the sampling path), and whether the watch's states
after the run are the same as inline's (``same``: CUSUM, blocks, reference).

Usage: ``python benchmarks/bench_watch_step.py [--seconds 15] [--noise 1e-3]
[--modes inline deferred background process]``
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from types import SimpleNamespace

import numpy as np

from intuitive_control.config import load_scenario
from intuitive_control.experiments import build_controller, run_scenario
from intuitive_control.method.design import lqr_gain
from intuitive_control.method.reference import zoh_discretize

MODES = ("inline", "deferred", "background", "process")


def watch_run(mode: str, seconds: float, noise: float, seed: int = 0) -> dict:
    """Watch the Harrier's samples for ``seconds`` in a paced loop; per-step times."""
    sc = load_scenario("harrier-unknown-ab")
    spec = replace(sc.spec, settings=replace(sc.spec.settings, solves=mode))
    truth, rate = sc.simulation.truth, spec.settings.sample_rate
    h = 1.0 / rate
    K = lqr_gain(truth.A, truth.B, spec.weights[0])
    F, G = zoh_discretize(truth.A, truth.B, h)
    rms = np.sqrt(
        np.mean(
            run_scenario(replace(sc, simulation=replace(sc.simulation, t_final=4.9))).simulation.x
            ** 2,
            axis=0,
        )
    )
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    with build_controller(spec) as ctl:
        seq = ctl._sequence
        opt = seq.optimize
        x = 0.01 * rms
        ident = SimpleNamespace(A=truth.A, B=truth.B)
        recorder = opt.recorder(solved=False)
        u = seq.watch.verified(
            0.0, x, ident, K, "riccati", recorder, lambda: opt.explore, opt.excitation
        )
        stage = seq.watch.stage
        steps, closing = [], []
        start = time.perf_counter()
        for k in range(1, int(round(seconds * rate)) + 1):
            x = F @ x + G @ u
            y = x + noise * rms * rng.standard_normal(x.size)
            wait = start + k * h - time.perf_counter()
            if wait > 0:
                time.sleep(wait)
            blocks = recorder.n_windows
            t0 = time.perf_counter()
            u, alarm = stage.step(k * h, y, u)
            steps.append(time.perf_counter() - t0)
            if recorder.n_windows < blocks:  # a block closed at this step
                closing.append(len(steps) - 1)
        deadline = time.perf_counter() + 5.0
        while stage.testing and time.perf_counter() < deadline:  # the last answer
            time.sleep(1e-3)
            stage.step((k + 1) * h, y, u)
        state = stage.state
    steps = np.array(steps) * 1e6
    closing = np.array(closing)
    asking = closing[closing + 1 < steps.size] + 1
    return {"steps": steps, "closing": steps[closing], "asking": steps[asking], "state": state}


def _same(a, b) -> bool:
    ref_a, ref_b = a.reference, b.reference
    return (
        a.blocks == b.blocks
        and a.statistic == b.statistic
        and (ref_a is None) == (ref_b is None)
        and (
            ref_a is None
            or all(
                np.array_equal(getattr(ref_a, f), getattr(ref_b, f))
                for f in ("WW", "Wr", "rr", "blocks")
            )
        )
    )


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=15.0)
    ap.add_argument("--noise", type=float, default=1e-3)
    ap.add_argument("--modes", nargs="+", default=list(MODES), choices=MODES)
    args = ap.parse_args(argv)
    modes = ["inline"] + [m for m in args.modes if m != "inline"]
    print(f"watch step, Harrier, paced {args.seconds:g} s, noise {args.noise:g} x RMS\n")
    print(
        "| mode | steps | median, us | p99, us | max, us | > 100 us | > 1 ms | "
        "block-closing step max, us | / inline | next step max, us | state as inline |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    base = None
    for mode in modes:
        r = watch_run(mode, args.seconds, args.noise)
        s, c = r["steps"], r["closing"]
        base = base or r
        ratio = c.max() / base["closing"].max()
        same = "same" if _same(r["state"], base["state"]) else "differs"
        print(
            f"| {mode} | {s.size} | {np.median(s):.1f} | {np.percentile(s, 99):.1f} | "
            f"{s.max():.0f} | {np.sum(s > 100)} | {np.sum(s > 1000)} | {c.max():.0f} | "
            f"{ratio:.3f} | {r['asking'].max():.0f} | {same} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
