"""Convergence study: learning and identification errors against the sample rate.

Runs ``harrier-unknown-ab`` at several sample rates with the learning input held over 1, 2 or 4
samples (see ``WindowRecorder``), and prints ``||P_i - P_i*||_F`` and ``||A_hat - A||_F``,
with each error's ratio to the hold-1 baseline at the same rate.

Usage: ``python benchmarks/bench_convergence.py [--rates 250 500 1000 2000 4000]``
"""

from __future__ import annotations

import argparse
from dataclasses import replace

from intuitive_control.checks import ConfigError
from intuitive_control.config import load_scenario
from intuitive_control.experiments import run_scenario
from intuitive_control.report import result_to_dict


def errors(rate: float, hold: int) -> tuple[float, float, float, float]:
    sc = load_scenario("harrier-unknown-ab")
    settings = sc.spec.settings
    opt = replace(settings.optimize, hold=hold)
    sc = sc.with_settings(replace(settings, sample_rate=rate, optimize=opt))
    d = result_to_dict(run_scenario(sc))
    p = [ph["P_error"] for ph in d["optimize"]]
    return p[0], p[1], d["identified"]["A_error"], d["identified"]["B_error"]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rates", type=float, nargs="+", default=[250, 500, 1000, 2000, 4000])
    args = parser.parse_args()
    print("| rate [Hz] | hold | ‖P1−P1*‖ | ‖P2−P2*‖ | ‖Â−A‖ | ‖B̂−B‖ | ‖Â−A‖ / hold-1 |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for rate in args.rates:
        base = None
        for hold in (1, 2, 4):
            try:
                e = errors(rate, hold)
            except ConfigError as exc:  # e.g. a window shorter than the hold at a low rate
                print(f"| {rate:g} | {hold} | refused: {exc} | | | | |")
                continue
            base = e[2] if base is None else base
            print(
                f"| {rate:g} | {hold} | {e[0]:.2e} | {e[1]:.2e} | {e[2]:.2e} | {e[3]:.2e} | "
                f"{e[2] / base:.2e} |"
            )


if __name__ == "__main__":
    main()
