"""The anchor users know: python-control simulating a fixed-gain loop, beside a full run.

The Harrier of ``harrier-unknown-ab`` over the simulated length of its full run (until the
identified stage and a little beyond, as ``icf run`` simulates it), sampled at the
scenario's rate:

1. python-control (``control.input_output_response``, the baseline): the closed loop
   ``dx/dt = (A - B K) x`` of the identified LQR gain, a continuous ``StateSpace``, evaluated
   at every sample time;
2. python-control with the gain in the loop, as a sampled controller would be: the plant's
   zero-order-hold discretization (``control.c2d``) and ``u = -K x`` held over each sample,
   closed by ``control.feedback`` and simulated by ``control.forced_response``;
3. this package's ``simulate`` with the same fixed gain (a ``step(t, x) -> u`` controller);
4. this package's full run (``run_scenario``: stabilize, learn two LQR solutions, identify,
   validate, with the solves inline).

Each row is the median wall time of ``--repeat`` runs after a warm-up, with its ratio to the
baseline, and the largest state difference from row 3's trajectory (rows 1 and 2 simulate the
final gain from the start, row 4 the whole run, so theirs differ by design; the column shows
that rows 2 and 3 are the same loop).

Needs the ``control`` extra. Usage: ``python benchmarks/bench_pycontrol.py [--repeat 5]``
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from intuitive_control.config import load_scenario
from intuitive_control.experiments import run_scenario
from intuitive_control.sim import simulate


class FixedGain:
    """``u = -K x``, as a controller of this package."""

    def __init__(self, K, settings):
        self.K, self.settings, self.stage = K, settings, "fixed gain"

    def step(self, t, x):
        return -self.K @ x


def _timed(call, repeat):
    call()  # warm-up
    walls = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = call()
        walls.append(time.perf_counter() - t0)
    return statistics.median(walls), out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    try:
        import control
    except ImportError:
        raise SystemExit("this benchmark needs python-control: pip install '.[control]'") from None
    sc = load_scenario("harrier-unknown-ab")
    spec, sim = sc.spec, sc.simulation
    rate = spec.settings.sample_rate
    full_wall, run = _timed(lambda: run_scenario(sc), args.repeat)
    t = run.simulation.t
    K = run.controller.K_identified
    A, B, n = sim.truth.A, sim.truth.B, sim.truth.A.shape[0]
    x0 = sim.x0

    def continuous():
        loop = control.ss(A - B @ K, np.zeros((n, 1)), np.eye(n), 0)
        return control.input_output_response(loop, t, 0.0, x0, solve_ivp_kwargs={"rtol": 1e-9})

    def sampled():
        plant = control.c2d(control.ss(A, B, np.eye(n), 0), 1.0 / rate, "zoh")
        loop = control.feedback(plant, control.ss([], [], [], K, dt=1.0 / rate))
        return control.forced_response(loop, np.arange(len(t)) / rate, 0.0, x0)

    def ours():
        return simulate(sim.plant, FixedGain(K, spec.settings), x0, t_final=float(t[-1]))

    base, r1 = _timed(continuous, args.repeat)
    w2, r2 = _timed(sampled, args.repeat)
    w3, r3 = _timed(ours, args.repeat)
    x3 = r3.x

    def gap(x):
        k = min(len(x), len(x3))
        return f"{np.abs(x[:k] - x3[:k]).max():.1e}"

    print(
        f"Harrier, {t[-1]:.2f} s simulated at {rate:g} Hz ({len(t)} samples); median of "
        f"{args.repeat} runs\n"
    )
    print("| what | wall [s] | ratio to python-control | max state difference from 3 |")
    print("| --- | --- | --- | --- |")
    rows = [
        ("1. python-control `input_output_response`, continuous loop (baseline)", base, r1.x.T),
        ("2. python-control `forced_response`, sampled loop (`c2d`, `feedback`)", w2, r2.x.T),
        ("3. this package: `simulate` with the fixed gain", w3, x3),
        (
            "4. this package: full run (stabilize, learn, identify, validate)",
            full_wall,
            run.simulation.x,
        ),
    ]
    for name, wall, x in rows:
        print(f"| {name} | {wall:.3f} | {wall / base:.2f} | {gap(x)} |")
    print(f"\noutcome of the full run: {run.controller.outcome}")


if __name__ == "__main__":
    main()
