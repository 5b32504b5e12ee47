"""Changed plants: does the watch after identification notice them, and learn the new plant?

The Harrier (``harrier-unknown-ab``) is identified, then, at a random time 5 to 20 s after
its identification (seeded), one of five changes happens: the aileron's or the rudder's
effectiveness drops to 30 % or to 50 % (its column of B times 0.3 or 0.5), or A changes so
that the slowest closed-loop mode under the LQR gain of the true plant for the first weights
moves by +0.5 (``A + 0.5 v w^H`` over the mode's right and left eigenvectors, both of a complex
pair). Each row runs ``--seeds`` seeds, clean and with measurement noise ``LEVEL`` times each
state's RMS in the noise-free run (``[measurement] noise`` with ``scale``, as
``bench_noise.py``; the noise seed is the run's). A run starts the same as its unchanged twin,
which gives the identification time and the envelope; it ends 60 s after the change, or once
the new plant is identified.

Columns: detected (runs with a "plant changed" event after the change; an event before it is
a false alarm), the detection delay (median / largest), re-identified (a new verified model
within 60 s of the change whose A and B are within 1e-2 of the new plant's, relative,
Frobenius), the time from the change to it, and the largest ``|x|`` over the envelope.
Targets: median delay <= 3 s, largest <= 10 s, re-identified within 60 s, ``|x|`` <= 2
envelopes. The unchanged rows run ``--quiet`` seeds of ``--quiet-length`` seconds and count
false alarms (target: none), and compare the identified stage's quadratic cost
``int x'Q1x + u'R1u`` with the watch's default exploration against the same runs without it
(``[watch] excitation = 0``, up to that run's first alarm, if any; ``--cost-seeds`` seeds).
Each unchanged run prints a line as it ends (its identification time, seconds watched and
alarms), so that a long run stopped early still gives its counts.

Usage: ``python benchmarks/bench_change.py [--seeds 10] [--quiet 20] [--quiet-length 300]
[--levels 0 1e-3] [--excitation X] [--max-frequency HZ] [--disturbance REL] [--workers 2]``
"""

from __future__ import annotations

import argparse
import copy
import statistics
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

KINDS = ("aileron 30 %", "aileron 50 %", "rudder 30 %", "rudder 50 %", "A: mode +0.5")
AFTER = 60.0  # seconds after the change within which the new plant must be identified
TOL = 1e-2  # relative A, B errors of the new model


def base_case() -> dict:
    """The built-in Harrier as a scenario dict."""
    from intuitive_control.config import read_toml

    return read_toml("harrier-unknown-ab", "scenarios", "scenario")[0]


def scenario(level: float, scale, seed: int, *, t_final: float, change=None, extra=None):
    """The Harrier with noise ``level`` (times ``scale``), a change table and a run length;
    ``extra``: ``[watch]`` keys given (``excitation``, ``max_frequency``) and ``disturbance``,
    a process disturbance on every state of that many times its RMS per square root of a
    second (seeded from the run's seed)."""
    from intuitive_control.config import parse_scenario

    data = copy.deepcopy(base_case())
    data["t_final"] = t_final
    if level:
        data["measurement"] = {"noise": level, "scale": list(scale), "seed": seed}
    if change is not None:
        data["change"] = [change]
    extra = dict(extra or {})
    rel = extra.pop("disturbance", None)
    if rel:
        data["disturbance"] = {"intensity": rel, "scale": list(scale), "seed": 1000 + seed}
    watch = {k: v for k, v in extra.items() if v is not None}
    if watch:
        data["watch"] = watch
    return parse_scenario(data, source="bench_change")


def mode_change(A, B, Q, R) -> np.ndarray:
    """``A`` with the slowest closed-loop mode under the true LQR gain moved by +0.5."""
    from intuitive_control.method.design import lqr_gain
    from intuitive_control.method.settings import WeightPair

    K = lqr_gain(A, B, WeightPair(Q, R))
    lam, V = np.linalg.eig(A - B @ K)
    W = np.linalg.inv(V)  # rows: left eigenvectors with w_i v_i = 1
    i = int(np.argmax(lam.real + 1e-9 * lam.imag))  # of a complex pair the upper one
    dA = np.outer(V[:, i], W[i]).real * (1.0 if abs(lam[i].imag) < 1e-12 else 2.0)
    return A + 0.5 * dA


def change_table(kind: str, t: float, truth) -> dict:
    """The ``[[change]]`` table of a kind."""
    if kind.startswith("A"):
        from intuitive_control.config import load_scenario

        w = load_scenario("harrier-unknown-ab").spec.weights[0]
        return {"t": t, "A": mode_change(truth.A, truth.B, w.Q, w.R).tolist()}
    name, percent = kind.split()[:2]
    return {"t": t, "input": name, "effectiveness": float(percent) / 100}


def identified_time(level, scale, seed, extra=None) -> dict:
    """The unchanged twin up to its identification: the time and the envelope."""
    from intuitive_control.experiments import run_scenario

    sc = scenario(level, scale, seed, t_final=240.0, extra=extra)
    r = run_scenario(sc, stop=lambda c: c.outcome == "identified")
    ctl = r.controller
    return {
        "t_id": ctl.models[0].t if ctl.models else None,
        "envelope": ctl.supervisor.envelope,
    }


def run_change(level, scale, seed, kind, twin, extra=None) -> dict:
    """One changed run (in a worker process)."""
    from intuitive_control.experiments import run_scenario

    rng = np.random.default_rng(np.random.SeedSequence([seed, KINDS.index(kind), int(level > 0)]))
    t_change = round(twin["t_id"] + rng.uniform(5.0, 20.0), 3)
    truth = scenario(level, scale, seed, t_final=1.0).simulation.truth
    table = change_table(kind, t_change, truth)
    sc = scenario(level, scale, seed, t_final=t_change + AFTER, change=table, extra=extra)
    start = time.perf_counter()
    r = run_scenario(sc, stop=lambda c: len(c.models) >= 2 and c.outcome == "identified")
    ctl, sim = r.controller, r.simulation
    alarms = [e.t for e in ctl.events if e.reason.startswith("plant changed")]
    new = sc.simulation.truth_at(np.inf)
    later = [m for m in ctl.models if m.t > t_change]
    out = {
        "false_alarm": any(t < t_change for t in alarms),
        "delay": next((t - t_change for t in alarms if t >= t_change), None),
        "reidentified": None,
        "A_error": None,
        "B_error": None,
        "x_over_envelope": float(np.linalg.norm(sim.x, axis=1).max() / twin["envelope"]),
        "wall": time.perf_counter() - start,
    }
    if later:
        m = later[0]
        out["A_error"] = float(np.linalg.norm(m.A - new.A) / np.linalg.norm(new.A))
        out["B_error"] = float(np.linalg.norm(m.B - new.B) / np.linalg.norm(new.B))
        if max(out["A_error"], out["B_error"]) <= TOL and m.t - t_change <= AFTER:
            out["reidentified"] = m.t - t_change
    return out


def run_quiet(level, scale, seed, length, extra=None) -> dict:
    """One unchanged run: false alarms and the identified stage's quadratic cost."""
    from intuitive_control.experiments import run_scenario

    sc = scenario(level, scale, seed, t_final=length, extra=extra)
    start = time.perf_counter()
    r = run_scenario(sc)
    ctl, sim = r.controller, r.simulation
    alarms = [e.t for e in ctl.events if e.reason.startswith("plant changed")]
    t_id = ctl.models[0].t if ctl.models else None
    return {
        "alarms": alarms,
        "t_id": t_id,
        "series": (sim.t, sim.x, sim.u) if t_id is not None else None,
        "wall": time.perf_counter() - start,
    }


def stage_cost(series, t0, t1, Q, R) -> float:
    """``int x'Qx + u'Ru`` over ``[t0, t1)`` of a sampled run."""
    t, x, u = series
    sel = (t >= t0) & (t < t1)
    h = float(t[1] - t[0])
    xs, us = x[sel], u[sel]
    return float(h * (np.einsum("ki,ij,kj->", xs, Q, xs) + np.einsum("ki,ij,kj->", us, R, us)))


def state_rms() -> np.ndarray:
    """RMS of each state over the noise-free built-in run."""
    from intuitive_control.experiments import run_scenario

    sim = run_scenario(scenario(0.0, None, 0, t_final=4.9)).simulation
    return np.sqrt(np.mean(sim.x**2, axis=0))


def _med_max(values, fmt="{:.2g}"):
    v = [x for x in values if x is not None]
    return "-" if not v else f"{fmt.format(statistics.median(v))} / {fmt.format(max(v))}"


def _change_row(level, kind, res) -> str:
    n = len(res)
    det = sum(r["delay"] is not None for r in res)
    fa = sum(r["false_alarm"] for r in res)
    re_ = [r["reidentified"] for r in res]
    errs = [max(r["A_error"], r["B_error"]) for r in res if r["A_error"] is not None]
    worst = f"{max(errs):.2g}" if errs else "-"
    return (
        f"| {level:g} | {kind} | {det} of {n} | {fa} | "
        f"{_med_max([r['delay'] for r in res])} | {sum(x is not None for x in re_)} of {n} | "
        f"{_med_max(re_)} | {worst} | {max(r['x_over_envelope'] for r in res):.2f} |"
    )


def _quiet_row(level, res, ratios, length) -> str:
    watched = sum(length - r["t_id"] for r in res if r["t_id"] is not None)
    ident = sum(r["t_id"] is not None for r in res)
    alarms = sum(len(r["alarms"]) for r in res)
    rtxt = ", ".join(f"{x:.3g}" for x in ratios) or "-"
    return (
        f"| {level:g} | {len(res)} x {length:g} s | {ident} | {watched:.0f} | {alarms} | {rtxt} |"
    )


def _cost_ratios(quiet, bare, length, w) -> list[float]:
    """The identified stage's cost with the default exploration over that without, per seed,
    up to the first alarm of either run."""
    ratios = []
    for q, b in zip(quiet, bare, strict=False):
        if q["t_id"] is None or b["t_id"] is None:
            continue
        t1 = min([length] + b["alarms"] + q["alarms"])
        ratios.append(
            stage_cost(q["series"], q["t_id"], t1, w.Q, w.R)
            / stage_cost(b["series"], b["t_id"], t1, w.Q, w.R)
        )
    return ratios


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10, help="changed runs per row")
    ap.add_argument("--quiet", type=int, default=20, help="unchanged runs per level")
    ap.add_argument("--quiet-length", type=float, default=300.0, help="their length, s")
    ap.add_argument("--cost-seeds", type=int, default=3, help="unchanged runs without exploring")
    ap.add_argument("--levels", type=float, nargs="+", default=[0.0, 1e-3])
    ap.add_argument("--kinds", nargs="+", default=list(KINDS), choices=KINDS)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--excitation", type=float, help="[watch] excitation (default: its default)")
    ap.add_argument(
        "--max-frequency", type=float, help="[watch] max_frequency, Hz (default: its default)"
    )
    ap.add_argument(
        "--disturbance",
        type=float,
        default=0.0,
        help="process disturbance on every state, times its RMS per sqrt(s) (default: none)",
    )
    args = ap.parse_args(argv)
    ex = {
        "excitation": args.excitation,
        "max_frequency": args.max_frequency,
        "disturbance": args.disturbance,
    }
    bare_ex = dict(ex, excitation=0.0)
    start = time.perf_counter()
    scale = state_rms()
    w = scenario(0.0, None, 0, t_final=1.0).spec.weights[0]
    length = args.quiet_length
    print(
        f"change benchmark: {args.seeds} seeds per row, Harrier, [watch] excitation "
        f"{'default' if args.excitation is None else args.excitation}, max_frequency "
        f"{'default' if args.max_frequency is None else args.max_frequency}, disturbance "
        f"{args.disturbance:g} (rows print as they end)"
    )
    print()
    print(
        "| noise (x RMS) | change | detected | false alarms | delay, s (median / max) | "
        f"re-identified within {AFTER:g} s to {TOL:g} | time to it, s (median / max) | "
        "relative A, B error of the new model (max) | max |x| / envelope |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |", flush=True)
    quiet_rows = []
    with ProcessPoolExecutor(args.workers) as pool:
        for level in args.levels:
            seeds = range(args.seeds)
            k = len(seeds)
            found = pool.map(identified_time, [level] * k, [scale] * k, seeds, [ex] * k)
            twins = dict(zip(seeds, found, strict=True))
            jobs = {
                kind: [
                    pool.submit(run_change, level, scale, s, kind, twins[s], ex)
                    for s in seeds
                    if twins[s]["t_id"] is not None
                ]
                for kind in args.kinds
            }
            quiet = [
                pool.submit(run_quiet, level, scale, 100 + s, length, ex) for s in range(args.quiet)
            ]
            bare = [
                pool.submit(run_quiet, level, scale, 100 + s, length, bare_ex)
                for s in range(args.cost_seeds)
            ]
            for kind, futures in jobs.items():
                if futures:  # none with --seeds 0 (the unchanged runs alone)
                    print(_change_row(level, kind, [f.result() for f in futures]), flush=True)
            quiet_res = []
            for i, f in enumerate(quiet):  # each as it ends: a long run's counts so far
                quiet_res.append(f.result())
                r = quiet_res[-1]
                watched = length - r["t_id"] if r["t_id"] is not None else 0.0
                print(
                    f"(level {level:g}, unchanged run {i + 1} of {len(quiet)}: identified at "
                    f"{r['t_id']}, {watched:.0f} s watched, alarms at {r['alarms']})",
                    flush=True,
                )
            ratios = _cost_ratios(quiet_res, [f.result() for f in bare], length, w)
            quiet_rows.append(_quiet_row(level, quiet_res, ratios, length))
            print(f"(level {level:g} done at {time.perf_counter() - start:.0f} s)", flush=True)
    print()
    print(
        "| noise (x RMS) | unchanged runs | identified | seconds watched | false alarms | "
        "identified-stage cost, default exploration / none (per run) |"
    )
    print("| --- | --- | --- | --- | --- | --- |")
    print("\n".join(quiet_rows))
    print(f"\n{time.perf_counter() - start:.0f} s in all (a shared 2-core machine)")


if __name__ == "__main__":
    main()
