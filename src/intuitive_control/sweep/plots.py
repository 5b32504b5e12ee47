"""Figures of a sweep, drawn from what its results file holds (no run is repeated)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..plotting import figure_style, save_figure, stage_changes, write_histories
from .plan import plan_runs
from .spec import SweepSpec
from .store import ResultStore
from .summary import phase_entry, stabilizing

__all__ = ["write_sweep_plots"]


def write_sweep_plots(spec: SweepSpec, summary: dict, results_dir, out_dir) -> list[Path]:
    """Figures of the sweep as PNG and SVG files.

    ``K_scatter`` (Fig. 8.4): the phase-1 gains of every run that stabilize the true plant,
    with an ellipse per setting centred on their mean, with semi-axes three standard deviations
    of each entry, and the true LQR gain (the legend counts the gains left out).
    ``states`` and ``inputs`` (Figs. 8.2-8.3): the stored histories of the first run (in plan
    order) that reached the identified stage, or else of the first run that finished (see
    :func:`~intuitive_control.plotting.write_histories`). Without a finished run only
    ``K_scatter`` is drawn.

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    summary : dict
        Output of :func:`~intuitive_control.sweep.summary.summarize`.
    results_dir : path-like
        The sweep's output directory (its ``results.sqlite`` holds the runs).
    out_dir : path-like
        Directory for the files (created).

    Returns
    -------
    list of Path
    """
    out = Path(out_dir)
    tasks = plan_runs(spec)
    with ResultStore(results_dir) as store:
        records = [r for r in store.records({t.run_id for t in tasks}) if r["status"] == "ok"]
        written = _gains_figure(spec, summary, records, out / "K_scatter")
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
    return written + write_histories(
        out,
        series["t"],
        series["x"],
        series["y"],
        series["u"],
        names=scenario.spec.names,
        changes=stage_changes(by_id[task.run_id]["result"]["stages"]),
        title=f"{scenario.spec.name}, {task.label} run {task.repeat}",
        measured_states=getattr(scenario.simulation.plant, "measured_states", None),
    )


def _gains_figure(spec: SweepSpec, summary: dict, records: list, stem: Path) -> list[Path]:
    with figure_style():
        return save_figure(_draw_gains(spec, summary, records), stem)


def _draw_gains(spec: SweepSpec, summary: dict, records: list):
    from matplotlib import rcParams
    from matplotlib.figure import Figure
    from matplotlib.patches import Ellipse

    K_true = np.array(summary["truth"]["phases"][0]["K"], dtype=float).ravel()
    fig = Figure(figsize=(6.4, 5.0))
    ax = fig.subplots()
    colors = rcParams["axes.prop_cycle"].by_key()["color"]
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
    ax.legend(loc="best")
    return fig
