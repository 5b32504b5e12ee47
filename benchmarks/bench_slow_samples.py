"""What the slow samples of ``HybridController.step()`` did: a histogram by stage and by event.

The Harrier run (``harrier-unknown-ab``) is simulated ``--repeat`` times (after one warm-up
run) with the solves in ``--solves`` mode. Every ``step()`` is timed, and the methods behind
the events a sample may carry are wrapped, without changing what they return, so that each
sample records what it did: a window closed, the windows integrated (``data()``), a solve
requested or its answer polled, MRAC's exit test or a new discretization of its reference
model, a growth of a sample array, a stage-log event, the exploration evaluated afresh or
turned on, a garbage collection (``gc0``-``gc2``). The wrappers add a few hundred
nanoseconds to the samples they tag, so the figures are for the composition, not for
comparing with ``bench_run.py``.

It prints the latency per stage (p50, p90, p99, max), the samples slower than the p99 over all
stages counted by stage and events, and the p50 / p99 of every stage-and-events group of at
least 20 samples.

Usage: ``python benchmarks/bench_slow_samples.py [--solves deferred] [--repeat 3]``
"""

from __future__ import annotations

import argparse
import collections
import functools
import gc
import time
from dataclasses import replace

import numpy as np

from bench_run import Timed  # this folder: first on the path of a script in it
from intuitive_control.config import load_scenario
from intuitive_control.experiments import build_controller
from intuitive_control.method import controller, excitation, recorder, samples, solver, stabilize
from intuitive_control.sim import simulate

EVENTS: set[str] = set()  # what the sample being timed did


def _tag(cls, name, label, when=None):
    original = getattr(cls, name)

    @functools.wraps(original)
    def wrapped(*args, **kwargs):
        out = original(*args, **kwargs)
        if when is None or when(out):
            EVENTS.add(label)
        return out

    setattr(cls, name, wrapped)


def _tag_events() -> None:
    _tag(recorder.WindowRecorder, "add", "window closed", when=bool)
    _tag(recorder.WindowRecorder, "data", "data()")
    _tag(solver.Solver, "request", "request")
    _tag(solver.Solver, "poll", "poll")
    _tag(stabilize.MRAC, "_exit_reason", "exit test")
    _tag(stabilize.MRAC, "_discretize", "discretize")
    _tag(samples.GrowingArray, "_grow", "growth")
    _tag(controller.HybridController, "_log", "event")
    _tag(excitation.SumOfSines, "__call__", "sines afresh")
    _tag(excitation.SampledSines, "__call__", "sines")
    gc.callbacks.append(
        lambda phase, info: EVENTS.add(f"gc{info['generation']}") if phase == "start" else None
    )


class Tagged(Timed):
    """Wraps a controller; records ``(stage, microseconds, events)`` of every ``step``."""

    def __init__(self, inner):
        super().__init__(inner)
        self.rows = []

    def step(self, t, x):
        stage = self.inner.stage.value
        EVENTS.clear()
        t0 = time.perf_counter_ns()
        u = self.inner.step(t, x)
        self.rows.append((stage, (time.perf_counter_ns() - t0) / 1e3, tuple(sorted(EVENTS))))
        return u


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--solves", default="deferred", choices=solver.SOLVE_MODES)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    sc = load_scenario("harrier-unknown-ab")
    spec = replace(sc.spec, settings=replace(sc.spec.settings, solves=args.solves))
    _tag_events()
    rows, outcomes = [], set()
    for run in range(args.repeat + 1):  # the first is a warm-up
        with build_controller(spec) as ctl:
            time.sleep(2.0 if args.solves == "process" else 0.0)  # the worker starts
            tagged = Tagged(ctl)
            simulate(sc.simulation.plant, tagged, sc.simulation.x0)
        if run:
            rows += tagged.rows
            outcomes.add(ctl.outcome)
    us = np.array([r[1] for r in rows])
    p99 = np.percentile(us, 99)
    print(
        f"step() [us], solves {args.solves}, {args.repeat} runs pooled "
        f"(outcomes: {', '.join(sorted(outcomes))})\n"
        "| stage | samples | p50 | p90 | p99 | max |\n| --- | --- | --- | --- | --- | --- |"
    )
    for stage in [*dict.fromkeys(r[0] for r in rows), "all stages"]:
        v = us if stage == "all stages" else np.array([r[1] for r in rows if r[0] == stage])
        p = np.percentile(v, [50, 90, 99])
        print(f"| {stage} | {len(v)} | {p[0]:.1f} | {p[1]:.1f} | {p[2]:.1f} | {v.max():.0f} |")
    print(f"\nsamples slower than the p99 ({p99:.1f} us), by stage and events")
    print("| samples | stage | events |\n| --- | --- | --- |")
    slow = collections.Counter((r[0], r[2]) for r in rows if r[1] > p99)
    for (stage, events), count in slow.most_common(20):
        print(f"| {count} | {stage} | {', '.join(events) or '-'} |")
    print("\nevery group of at least 20 samples")
    print("| samples | p50 | p99 | stage | events |\n| --- | --- | --- | --- | --- |")
    groups = collections.defaultdict(list)
    for stage, t, events in rows:
        groups[(stage, events)].append(t)
    for (stage, events), v in sorted(groups.items(), key=lambda g: -len(g[1])):
        if len(v) >= 20:
            p50, p99g = np.percentile(v, [50, 99])
            print(f"| {len(v)} | {p50:.1f} | {p99g:.1f} | {stage} | {', '.join(events) or '-'} |")


if __name__ == "__main__":
    main()
