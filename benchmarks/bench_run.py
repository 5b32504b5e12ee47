"""Time a full ``harrier-unknown-ab`` run and the latency of ``HybridController.step()``.

Four measurements, each beside a baseline from the same run:

1. wall time of the whole simulated run (solves inline) against the same simulation under a
   fixed-gain controller ``u = -K x``;
2. ``step()`` latency per stage with the solves inline (on the sampling path);
3. ``step()`` latency per stage with the solves deferred (in a worker thread, their answers
   used a fixed number of samples later: the same run every time, the solves off the path),
   and in a worker process (answers used when they are back: a flat-out simulation gets
   them later in simulated time than a real-time loop does);
4. ``step()`` latency per stage in a real-time loop at the scenario's sample rate
   (``run_realtime``; the plant advanced exactly over the wall time between reads), the
   solves in a worker process (``run_realtime``'s default) and in a worker thread, with the
   loop's overrun count; and the fixed-gain step in the same loop.

It ends with the issue's targets beside the figures reached: tight-loop ``step()`` p50 <= 6 us
and p99 <= 15 us over all stages with the solves off the sampling path (deferred, process); in
the paced loop with process solves, overruns <= 1.25 x the fixed gain's + 5 and p99 <= 40 us,
and the run identified.

Usage: ``python benchmarks/bench_run.py [--repeat N] [--seconds S]``
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import replace

import numpy as np

from intuitive_control.config import load_scenario
from intuitive_control.experiments import build_controller, run_scenario
from intuitive_control.method.reference import zoh_discretize
from intuitive_control.realtime import run_realtime
from intuitive_control.sim import simulate


class FixedGain:
    """Baseline controller: ``u = -K x``."""

    def __init__(self, K, settings):
        self.K = K
        self.settings = settings
        self.stage = "fixed gain"

    def step(self, t, x):
        return -self.K @ x


class Timed:
    """Wraps a controller and records the wall time of each ``step`` call by stage."""

    def __init__(self, inner):
        self.inner = inner
        self.samples: dict[str, list[int]] = {}

    @property
    def settings(self):
        return self.inner.settings

    @property
    def stage(self):
        return self.inner.stage

    def step(self, t, x):
        stage = getattr(self.inner.stage, "value", self.inner.stage)
        t0 = time.perf_counter_ns()
        u = self.inner.step(t, x)
        self.samples.setdefault(stage, []).append(time.perf_counter_ns() - t0)
        return u


def realtime(controller, plant, x0, rate, seconds):
    """Run ``controller`` in the real-time loop against ``plant`` advanced, exactly, over the
    wall time that passed between two reads; an input written acts from the next read on, so
    that the sampling instants are the switching instants (as on an I/O board that latches
    its outputs at the sample clock)."""
    state = {"x": np.array(x0, dtype=float), "u": np.zeros(plant.n_inputs), "t": None}
    written = {"u": None}

    def read_state():
        now = time.perf_counter()
        if state["t"] is not None:
            Phi, Gam = zoh_discretize(plant.A, plant.B, now - state["t"])
            state["x"] = Phi @ state["x"] + Gam @ state["u"]
        state["t"] = now
        if written["u"] is not None:
            state["u"], written["u"] = written["u"], None
        return now, state["x"]  # the state and its sampling instant

    def write_input(u):
        written["u"] = u

    return run_realtime(controller, read_state, write_input, rate, duration=seconds)


def table(rows, base):
    print("| stage | calls | median | p99 | max | median / fixed-gain median |")
    print("| --- | --- | --- | --- | --- | --- |")
    for name, v in rows:
        a = np.array(v) / 1e3
        print(
            f"| {name} | {len(a)} | {np.median(a):.1f} | {np.percentile(a, 99):.1f} | "
            f"{a.max():.0f} | {np.median(a) / base:.1f} |"
        )


def per_stage(timed, fixed):
    rows = [("fixed gain u = -K x (baseline)", fixed.samples["fixed gain"])]
    rows += list(timed.samples.items())
    rows.append(("all stages", [s for v in timed.samples.values() for s in v]))
    return rows


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--seconds", type=float, default=10.0, help="real-time loop length")
    args = parser.parse_args()
    sc = load_scenario("harrier-unknown-ab")
    spec, sim = sc.spec, sc.simulation
    rate = spec.settings.sample_rate
    run_scenario(sc)  # warm-up (imports, caches)
    walls, t_end = [], None
    for _ in range(args.repeat):
        r = run_scenario(sc)
        walls.append(r.wall_seconds)
        t_end = float(r.simulation.t[-1])
    K = r.controller.K_identified
    base = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        simulate(sim.plant, FixedGain(K, spec.settings), sim.x0, t_final=t_end)
        base.append(time.perf_counter() - t0)
    print(f"1. full run: harrier-unknown-ab, {t_end:.2f} s simulated at {rate:g} Hz, solves inline")
    print("| what | wall [s], median of", args.repeat, "| ratio to baseline |\n| --- | --- | --- |")
    print(f"| fixed-gain simulation (baseline) | {statistics.median(base):.3f} | 1.00 |")
    wall = statistics.median(walls)
    print(f"| full framework run | {wall:.3f} | {wall / statistics.median(base):.2f} |")

    tight = {}
    for part, solves in (("2", "inline"), ("3a", "deferred"), ("3b", "process")):
        timed, fixed, outcomes = Timed(None), Timed(FixedGain(K, spec.settings)), []
        for _ in range(args.repeat):  # the samples of every repeat pooled per stage
            with build_controller(
                replace(spec, settings=replace(spec.settings, solves=solves))
            ) as c:
                time.sleep(2.0 if solves == "process" else 0.0)  # the worker's interpreter starts
                timed.inner = c
                simulate(sim.plant, timed, sim.x0)
            simulate(sim.plant, fixed, sim.x0, t_final=t_end)
            outcomes.append(c.outcome)
        print(
            f"\n{part}. step() latency per stage [microseconds], simulated run, solves {solves}, "
            f"{args.repeat} runs pooled (outcomes: {', '.join(sorted(set(outcomes)))})"
        )
        table(per_stage(timed, fixed), float(np.median(fixed.samples["fixed gain"])) / 1e3)
        tight[solves] = np.array([s for v in timed.samples.values() for s in v]) / 1e3

    paced = {}
    for part, solves in (("4a", "process"), ("4b", "background")):
        settings = replace(spec.settings, solves=solves, input_delay=1)
        with build_controller(replace(spec, settings=settings)) as ctl:
            time.sleep(2.0 if solves == "process" else 0.0)  # the worker's interpreter starts
            timed = Timed(ctl)
            stats = realtime(timed, sim.truth, sim.x0, rate, args.seconds)
        fixed = Timed(FixedGain(K, spec.settings))
        fixed_stats = realtime(fixed, sim.truth, sim.x0, rate, args.seconds)
        paced[solves] = (stats, fixed_stats, ctl.outcome)
        print(
            f"\n{part}. step() latency per stage [microseconds], real-time loop at {rate:g} Hz "
            f"for {args.seconds:g} s, solves in a worker {solves} (outcome: {ctl.outcome})"
        )
        table(per_stage(timed, fixed), float(np.median(fixed.samples["fixed gain"])) / 1e3)
        print(
            f"\noverruns: {stats.overruns} of {stats.samples} samples (fixed gain in the same "
            f"loop: {fixed_stats.overruns}); read late by p99 "
            f"{np.percentile(stats.late_us, 99):.0f} us, max {stats.late_us.max():.0f} us"
        )

    stats, fixed_stats, outcome = paced["process"]
    allowed = 1.25 * fixed_stats.overruns + 5
    print("\n5. targets (issue 23)\n| figure | reached | target |\n| --- | --- | --- |")
    for solves in ("deferred", "process"):
        v = tight[solves]
        print(f"| tight loop, solves {solves}: step() p50 [us] | {np.median(v):.1f} | <= 6 |")
        print(
            f"| tight loop, solves {solves}: step() p99 [us] | {np.percentile(v, 99):.1f} | <= 15 |"
        )
    print(f"| paced loop, process solves: overruns | {stats.overruns} | <= {allowed:g} |")
    print(
        f"| paced loop, process solves: step() p99 [us] | {np.percentile(stats.step_us, 99):.1f} "
        "| <= 40 |"
    )
    print(f"| paced loop, process solves: outcome | {outcome} | identified |")


if __name__ == "__main__":
    main()
