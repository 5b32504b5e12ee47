"""Drive a Harrier simulated in another process, in real time, at 1 kHz.

The plant process holds the Harrier's lateral dynamics and answers one message per sample, as
a rig's I/O board would: the state at the time stamp of the message, with the input written
since the last sample acting from that same instant. Between messages it integrates exactly,
over the wall-clock time that passed, so its state at a read is the continuous plant's.
This process runs the hybrid controller in a fixed-rate loop with the ``[loop]`` table of a
rig's spec file -- its heavy solves in a worker process, its inputs written at the next
sample time -- and prints the loop's timing and the controller's outcome.

Usage: ``python examples/realtime_harrier.py [--seconds 10] [--rate 1000]``
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import time

import numpy as np

from intuitive_control.config import Scenario, parse_scenario, read_toml
from intuitive_control.experiments import build_controller
from intuitive_control.realtime import run_realtime


def advance(A, B, x, u, dt):
    """``x(dt)`` of ``dx/dt = A x + B u`` from ``x(0) = x`` with ``u`` held, by the Taylor
    series of the exact solution (summed to rounding; ``|A| dt`` is about 1e-3 here)."""
    term, total = x.copy(), x.copy()
    forcing = dt * (B @ u)
    total += forcing
    k = 1
    while True:
        term = (dt / k) * (A @ term)
        forcing = (dt / (k + 1)) * (A @ forcing)
        total += term + forcing
        k += 1
        if not np.abs(term + forcing).max() > 1e-17 * np.abs(total).max():
            return total


def plant_process(A, B, x0, conn):
    """Answer ``(t, u)`` with the state at ``t`` and hold ``u`` from ``t`` on (``u = None``
    keeps the input); ``None`` ends. Times are ``time.perf_counter()`` of this machine."""
    x, u, t_last = np.array(x0, dtype=float), np.zeros(B.shape[1]), None
    while (msg := conn.recv()) is not None:
        t, u_new = msg
        if t_last is not None and t > t_last:
            x = advance(A, B, x, u, t - t_last)
        t_last = t if t_last is None else max(t, t_last)
        conn.send(x)
        if u_new is not None:
            u = np.array(u_new, dtype=float)


def harrier_on_a_rig(rate: float) -> Scenario:
    """The built-in ``harrier-unknown-ab`` with the ``[loop]`` table a rig's spec file has
    (``examples/my-rig.toml``), at ``rate`` samples per second."""
    data, source, _ = read_toml("harrier-unknown-ab", "scenarios", "scenario")
    data["loop"] = {"sample_rate": rate, "solves": "process", "input_delay": 1}
    return parse_scenario(data, source=source)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--rate", type=float, default=1000.0)
    args = parser.parse_args()
    scenario = harrier_on_a_rig(args.rate)
    sim, spec = scenario.simulation, scenario.spec
    A, B = sim.truth.A, sim.truth.B
    here, there = mp.Pipe()
    plant = mp.Process(target=plant_process, args=(A, B, sim.x0, there), daemon=True)
    plant.start()

    written = {"u": None}

    def write_input(u):
        written["u"] = u  # goes out with the next read, as one exchange

    def read_state():
        # one message: the state at this instant, and the input written since the last read
        # acts from this same instant (the controller's sample times are the switch times)
        t = time.perf_counter()
        here.send((t, written["u"]))
        written["u"] = None
        return t, here.recv()  # the sampling instant is the one the plant was asked for

    controller = build_controller(spec)
    read_state()  # the plant's clock starts now
    try:
        rate = spec.settings.sample_rate
        stats = run_realtime(controller, read_state, write_input, rate, duration=args.seconds)
    finally:
        here.send(None)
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
