"""Figures of a sweep, drawn from what its results file holds (no run is repeated)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .plan import plan_runs
from .spec import SweepSpec
from .store import ResultStore
from .summary import phase_entry, stabilizing

__all__ = ["write_sweep_plots"]


def write_sweep_plots(spec: SweepSpec, summary: dict, results_dir, out_dir) -> list[Path]:
    """Figures of the sweep as PNG files.

    ``K_scatter.png`` (Fig. 8.4): the phase-1 gains of every run that stabilize the true plant,
    with an ellipse per setting centred on their mean, with semi-axes three standard deviations
    of each entry, and the true LQR gain (the legend counts the gains left out).
    ``states.png`` and ``inputs.png`` (Figs. 8.2-8.3): the stored histories of the first run
    (in plan order) that reached the identified stage, or else of the first run that finished:
    what the controller measured, and the true state where the plant says which of its states
    are measured. Without a finished run only ``K_scatter.png`` is drawn.

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    summary : dict
        Output of :func:`~intuitive_control.sweep.summary.summarize`.
    results_dir : path-like
        The sweep's output directory (its ``results.sqlite`` holds the runs).
    out_dir : path-like
        Directory for the PNG files (created).

    Returns
    -------
    list of Path
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    tasks = plan_runs(spec)
    with ResultStore(results_dir) as store:
        records = [r for r in store.records({t.run_id for t in tasks}) if r["status"] == "ok"]
        written = [_gains_figure(plt, spec, summary, records, out / "K_scatter.png")]
        by_id = {r["run_id"]: r for r in records}
        finished = [t for t in tasks if t.run_id in by_id]
        identified = [
            t for t in finished if by_id[t.run_id]["result"]["final_stage"] == "identified"
        ]
        if not finished:
            return written
        task = (identified or finished)[0]
        series = store.series(task.run_id)
    from ..config.scenario import parse_scenario

    scenario = parse_scenario(json.loads(task.scenario_json), source=task.source)
    stages = by_id[task.run_id]["result"]["stages"]
    title = f"{scenario.name}, {task.label} run {task.repeat}"
    written += _history_figures(plt, scenario, series, [s["t"] for s in stages[1:]], title, out)
    return written


def _gains_figure(plt, spec: SweepSpec, summary: dict, records: list, path: Path) -> Path:
    from matplotlib.patches import Ellipse

    K_true = np.array(summary["truth"]["phases"][0]["K"], dtype=float).ravel()
    fig, ax = plt.subplots(figsize=(7, 5.5))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for index, s in enumerate(summary["settings"]):
        gains = [
            p["K"]
            for p in (phase_entry(r, 1) for r in records if r["setting_index"] == index)
            if p is not None
        ]
        Ks = np.array([np.ravel(K) for K in gains if stabilizing(summary["truth"], K)])
        if Ks.size == 0 or Ks.shape[1] < 2:
            continue
        c = colors[index % len(colors)]
        hidden = len(gains) - len(Ks)
        note = f", {hidden} not stabilizing, not shown" if hidden else ""
        ax.plot(
            Ks[:, 0],
            Ks[:, 1],
            "o",
            color=c,
            ms=4,
            alpha=0.7,
            label=f"{s['label']} (N = {s['N']}, Ts = {s['Ts']:g} s{note})",
        )
        mean = Ks.mean(axis=0)
        if len(Ks) > 1:
            sd = Ks.std(axis=0, ddof=1)
            ax.add_patch(
                Ellipse((mean[0], mean[1]), 6 * sd[0], 6 * sd[1], fill=False, color=c, lw=1.5)
            )
        ax.plot(*mean[:2], "+", color=c, ms=12, mew=2)
    ax.plot(K_true[0], K_true[1], "k*", ms=14, label="K_lqr (true plant)")
    ax.ticklabel_format(useOffset=False)
    ax.set_xlabel(r"$\hat K_{11}$")
    ax.set_ylabel(r"$\hat K_{12}$")
    ax.set_title(f"{spec.name}: phase-1 gains, ellipses = 3 sigma per entry")
    ax.legend(fontsize=8, loc="best")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _history_figures(plt, scenario, series: dict, switches: list, title: str, out: Path):
    t, x, u, seen = series["t"], series["x"], series["u"], series["y"]
    idx = getattr(scenario.plant, "measured_states", None)
    names = getattr(scenario.plant, "measured_names", None) or [
        f"x{j + 1}" for j in range(seen.shape[1])
    ]
    fig, axes = plt.subplots(seen.shape[1], 1, figsize=(8, 2.6 * seen.shape[1]), sharex=True)
    axes = np.atleast_1d(axes)
    for j, ax in enumerate(axes):
        ax.plot(t, seen[:, j], lw=0.8, label="measured (controller input)")
        if idx is not None:
            ax.plot(t, x[:, idx[j]], lw=0.8, alpha=0.8, label="true")
        for ts in switches:
            ax.axvline(ts, color="0.6", ls="--", lw=0.8)
        ax.set_ylabel(names[j])
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    axes[0].set_title(f"{title}: state history (dashed: stages)")
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    states = out / "states.png"
    fig.savefig(states, dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(8, 3.5))
    inputs = getattr(scenario.plant, "input_names", None) or [
        f"u{j + 1}" for j in range(u.shape[1])
    ]
    for j in range(u.shape[1]):
        ax.plot(t, u[:, j], lw=0.8, label=inputs[j])
    for ts in switches:
        ax.axvline(ts, color="0.6", ls="--", lw=0.8)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("controller output")
    ax.set_title(f"{title}: control history")
    ax.legend(fontsize=8, loc="upper right")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path = out / "inputs.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return [states, path]
