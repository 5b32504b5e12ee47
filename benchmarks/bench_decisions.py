"""Decisions and BLAS kernels: the same runs under several OpenBLAS kernels, side by side.

Every run of the chosen cases is repeated in a fresh process per kernel
(``OPENBLAS_CORETYPE`` = each of ``--kernels``; ``default`` leaves it unset). For each case it
prints whether the stage sequence (every stage change with its time and phase) and the
outcome agree across the kernels, the largest of the figures the README and the docs quote
(relative P error per phase, relative A and B error) over the kernels, and in brackets their
largest relative spread across the kernels. The estimator and validation-gain ratios are
those of the first kernel. It also records, in
each run, the figures that the controller's rounding-sensitive choices compared
(docs/method.md, "Decisions and rounding"), by wrapping the two choosing functions without
changing what they return:

* ``estimator``: a phase's choice between off-policy iteration and the model's LQR, the ratio
  ``iteration SE / model SE`` of their relative standard errors (``-`` when the iteration was
  kept by ``se_tol`` without a comparison);
* ``validation gain``: the phase whose windows are most informative, the ratio of the
  runner-up's score to the winner's (``clean`` when the windows are clean: fixed preference).

A choice is safe from rounding when its ratio is far from
``intuitive_control.method.ties.TIE_FACTOR`` (2): the kernels move these figures by a few per
cent.

Cases: the built-in scenarios, the diesel engine of ``bench_noise.py`` (clean), and the noisy
Harrier (1e-2) and diesel engine (1e-3) of that benchmark's first seed.

Usage: ``python benchmarks/bench_decisions.py [--kernels default Prescott Haswell]
[--cases NAME ...]``
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from concurrent.futures import ThreadPoolExecutor  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
BUILTIN = [
    "harrier-unknown-ab",
    "harrier-known-b",
    "harrier-lipschitz",
    "spacecraft",
    "helicopter-ideal",
    "helicopter-pitch",
]
NOISE_CASES = {
    "diesel": ("diesel", 0.0),
    "harrier-1e-2": ("harrier", 1e-2),
    "diesel-1e-3": ("diesel", 1e-3),
}
CASES = BUILTIN + list(NOISE_CASES)


def _scenario(case: str):
    """The parsed scenario of a case."""
    from intuitive_control.config import load_scenario, parse_scenario

    if case in BUILTIN:
        return load_scenario(case)
    sys.path.insert(0, str(HERE))
    import bench_noise

    name, level = NOISE_CASES[case]
    d = bench_noise.base_case(name)
    if level > 0:
        seq = np.random.SeedSequence(0, spawn_key=(0, 0, 0))
        d["measurement"] = {
            "noise": level,
            "scale": list(bench_noise.state_rms(name)),
            "seed": int(seq.generate_state(1)[0]),
        }
        d.setdefault("simulation", {})["t_max"] = 300.0
    return parse_scenario(d)


_ORIGINAL = {}  # the choosing functions before any wrapping


def run_case(case: str) -> dict:
    """One case in this process: outcome, stage sequence, quoted figures, decision ratios."""
    from intuitive_control.experiments import result_to_dict, run_scenario
    from intuitive_control.method import conclude, phase

    scenario = _scenario(case)  # before the wrappers: a noisy case first runs a clean one
    estimator, informative = [], []
    learn = _ORIGINAL.setdefault("learn", phase.learn)

    def watched_learn(data, weights, K_start, settings, **kw):
        res = learn(data, weights, K_start, settings, **kw)
        model_possible = kw.get("A") is None and not kw.get("shift")
        if kw.get("model_based", False) is None and model_possible:
            it = learn(data, weights, K_start, settings, **{**kw, "model_based": False})
            own = phase.relative_se(it.P, it.P_se)
            if not own <= settings.se_tol:
                alt = learn(data, weights, K_start, settings, **{**kw, "model_based": True})
                estimator.append(own / phase.relative_se(alt.P, alt.P_se))
        return res

    pick = _ORIGINAL.setdefault("pick", conclude.most_informative_phase)

    def watched_pick(phase_data, B=None):
        if not any(d.noisy for d in phase_data):
            informative.append("clean")
        else:
            s = sorted(conclude.informative_scores(phase_data, B))
            informative.append(s[1] / s[0] if len(s) > 1 and s[0] > 0 else None)
        return pick(phase_data, B)

    phase.learn, conclude.learn = watched_learn, watched_learn
    conclude.most_informative_phase = watched_pick
    try:
        out = result_to_dict(run_scenario(scenario))
    finally:
        phase.learn, conclude.learn = learn, learn
        conclude.most_informative_phase = pick
    ident = out.get("identified") or {}
    return {
        "outcome": out["outcome"],
        "stages": [(e["t"], e["stage"], e["phase"]) for e in out["stages"] if e["changed"]],
        "P": [p.get("P_error_relative") for p in out["optimize"]],
        "A": ident.get("A_error_relative"),
        "B": ident.get("B_error_relative"),
        "estimator": estimator,
        "informative": informative,
    }


def _spread(values) -> float:
    """Largest relative distance of finite values from their first one."""
    v = [x for x in values if x is not None]
    if len(v) < 2 or not v[0]:
        return 0.0
    return max(abs(x - v[0]) / abs(v[0]) for x in v)


def _ratios(values) -> str:
    return ", ".join(x if isinstance(x, str) else "-" if x is None else f"{x:.3g}" for x in values)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kernels", nargs="+", default=["default", "Prescott", "Haswell"])
    ap.add_argument("--cases", nargs="+", default=CASES, choices=CASES)
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        print(json.dumps({case: run_case(case) for case in json.loads(args.worker)}))
        return

    def under(kernel):
        env = dict(os.environ)
        env.pop("OPENBLAS_CORETYPE", None)
        if kernel != "default":
            env["OPENBLAS_CORETYPE"] = kernel
        cmd = [sys.executable, __file__, "--worker", json.dumps(args.cases)]
        done = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
        return json.loads(done.stdout.strip().splitlines()[-1])

    start = time.perf_counter()
    with ThreadPoolExecutor(2) as pool:
        runs = dict(zip(args.kernels, pool.map(under, args.kernels), strict=True))
    print(f"kernels: {', '.join(args.kernels)}; {time.perf_counter() - start:.0f} s\n")
    print(
        "| case | outcome | stage sequence | largest relative P, A, B error (spread) |"
        " estimator ratios | validation gain ratio |"
    )
    print("| --- | --- | --- | --- | --- | --- |")
    for case in args.cases:
        rs = [runs[k][case] for k in args.kernels]
        same = all(r["stages"] == rs[0]["stages"] for r in rs)
        outcomes = {r["outcome"] for r in rs}
        figures = [[r["A"] for r in rs], [r["B"] for r in rs]]
        figures += [list(p) for p in zip(*(r["P"] for r in rs), strict=True)]
        spread = max(_spread(f) for f in figures)
        worst = max(max(x for x in f if x is not None) for f in figures if any(f))
        est, inf = _ratios(rs[0]["estimator"]), _ratios(rs[0]["informative"])
        print(
            f"| {case} | {'/'.join(sorted(outcomes))} | {'same' if same else 'DIFFERS'} | "
            f"{worst:.2g} ({spread:.2g}) | {est or '-'} | {inf or '-'} |"
        )


if __name__ == "__main__":
    main()
