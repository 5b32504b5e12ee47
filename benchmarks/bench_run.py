"""Time a full ``harrier-unknown-ab`` run and the latency of ``HybridController.step()``.

Baselines measured in the same run: the same simulation with a fixed-gain controller
(``u = -K x``, so the ratio is what learning costs on top of simulating), and the step of that
fixed-gain controller.

Usage: ``python benchmarks/bench_run.py [--repeat N]``
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from intuitive_control.config import load_scenario
from intuitive_control.experiments import build_controller, run_scenario
from intuitive_control.sim import simulate


class FixedGain:
    """Baseline controller: ``u = -K x``."""

    def __init__(self, K, settings):
        self.K = K
        self.settings = settings
        self.stage = "fixed"

    def step(self, t, x):
        return -self.K @ x


class Timed:
    """Wraps a controller and records the wall time of each ``step`` call by stage."""

    def __init__(self, inner):
        self.inner = inner
        self.settings = inner.settings
        self.samples: dict[str, list[int]] = {}

    @property
    def stage(self):
        return self.inner.stage

    def step(self, t, x):
        stage = getattr(self.inner.stage, "value", self.inner.stage)
        t0 = time.perf_counter_ns()
        u = self.inner.step(t, x)
        self.samples.setdefault(stage, []).append(time.perf_counter_ns() - t0)
        return u


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    sc = load_scenario("harrier-unknown-ab")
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
        simulate(sc.plant, FixedGain(K, sc.settings), sc.x0, t_final=t_end)
        base.append(time.perf_counter() - t0)
    timed = Timed(build_controller(sc))
    simulate(sc.plant, timed, sc.x0)
    fixed = Timed(FixedGain(K, sc.settings))
    simulate(sc.plant, fixed, sc.x0, t_final=t_end)
    b_med = float(np.median(fixed.samples["fixed"])) / 1e3

    print(
        f"full run: harrier-unknown-ab, {t_end:.2f} s simulated at "
        f"{sc.settings.sample_rate:g} Hz, median of {args.repeat}"
    )
    print("| what | wall [s] | ratio to baseline |\n| --- | --- | --- |")
    print(f"| fixed-gain simulation (baseline) | {statistics.median(base):.3f} | 1.00 |")
    print(
        f"| full framework run | {statistics.median(walls):.3f} | "
        f"{statistics.median(walls) / statistics.median(base):.2f} |"
    )
    print()
    print("step() latency per stage [microseconds]")
    print("| stage | calls | median | p99 | max | median / baseline median |")
    print("| --- | --- | --- | --- | --- | --- |")
    rows = [("baseline u = -K x", fixed.samples["fixed"])]
    rows += [(k, v) for k, v in timed.samples.items()]
    rows.append(("all stages", [s for v in timed.samples.values() for s in v]))
    for name, v in rows:
        a = np.array(v) / 1e3
        print(
            f"| {name} | {len(a)} | {np.median(a):.1f} | {np.percentile(a, 99):.1f} | "
            f"{a.max():.0f} | {np.median(a) / b_med:.1f} |"
        )


if __name__ == "__main__":
    main()
