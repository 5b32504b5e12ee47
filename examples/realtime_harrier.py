"""Drive a Harrier simulated in another process, in real time, at 1 kHz.

The plant process integrates the Harrier's lateral dynamics against the wall clock and shares
its state and input through shared memory, as a rig's I/O board would. This process runs the
hybrid controller in a fixed-rate loop with its heavy solves in a background thread, and prints
the loop's timing and the controller's outcome.

Usage: ``python examples/realtime_harrier.py [--seconds 10] [--rate 1000]``
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import time
from dataclasses import replace

import numpy as np

from intuitive_control.config import load_scenario
from intuitive_control.experiments import build_controller
from intuitive_control.method.reference import zoh_discretize
from intuitive_control.realtime import run_realtime


def plant_process(A, B, x0, shared, running):
    """Integrate ``dx/dt = A x + B u`` against the wall clock (exact over each step)."""
    n, m = B.shape
    buf = np.frombuffer(shared, dtype=float)
    x = np.array(x0, dtype=float)
    buf[:n] = x
    h = 5e-5  # integration step of the plant (20 kHz)
    Phi, Gam = zoh_discretize(A, B, h)
    last = time.perf_counter()
    while running.value:
        now = time.perf_counter()
        while now - last >= h:
            x = Phi @ x + Gam @ buf[n : n + m]
            last += h
        buf[:n] = x


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--rate", type=float, default=1000.0)
    args = parser.parse_args()
    scenario = load_scenario("harrier-unknown-ab")
    sim = scenario.simulation
    spec = replace(
        scenario.spec,
        settings=replace(scenario.spec.settings, solves="background", sample_rate=args.rate),
    )
    A, B = sim.truth.A, sim.truth.B
    n, m = B.shape
    shared = mp.RawArray("d", n + m)
    running = mp.RawValue("b", 1)
    plant = mp.Process(target=plant_process, args=(A, B, sim.x0, shared, running), daemon=True)
    plant.start()
    buf = np.frombuffer(shared, dtype=float)
    time.sleep(0.2)  # let the plant process start

    def read_state():
        return buf[:n].copy()

    def write_input(u):
        buf[n : n + m] = u

    controller = build_controller(spec)
    try:
        stats = run_realtime(controller, read_state, write_input, args.rate, duration=args.seconds)
    finally:
        running.value = 0
        plant.join(timeout=2)
    print(stats.summary())
    print(f"outcome: {controller.outcome}")
    for event in controller.events:
        if event.changed:
            print(f"  {event.t:7.3f} s  {event.stage.value}: {event.reason[:90]}")
    if controller.identification is not None and controller.outcome == "identified":
        ident = controller.identification
        print(
            f"relative error of the identified A: "
            f"{np.linalg.norm(ident.A - A) / np.linalg.norm(A):.2e}, "
            f"B: {np.linalg.norm(ident.B - B) / np.linalg.norm(B):.2e}"
        )


if __name__ == "__main__":
    main()
