"""Figures of a sweep, drawn from what its results file holds (no run is repeated)."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ..plotting import figure_style, save_figure, stage_changes, write_histories
from .plan import plan_runs
from .spec import SweepSpec
from .store import ResultStore
from .summary import phase_entry, stabilizing

__all__ = ["shown_run", "write_sweep_plots"]


def write_sweep_plots(
    spec: SweepSpec,
    summary: dict,
    results_dir,
    out_dir,
    *,
    max_points: int | None = None,
    reference: Mapping[str, tuple] | None = None,
    reference_label: str = "reference",
) -> list[Path]:
    """Figures of the sweep as PNG and SVG files.

    ``K_scatter`` (Fig. 8.4): the phase-1 gains of every run that stabilize the true plant,
    with an ellipse per setting centred on their mean, with semi-axes three standard deviations
    of each entry, and the true LQR gain (the legend counts the gains left out); with
    ``reference``, other means and standard deviations per setting beside them (dashed).
    ``states`` and ``inputs`` (Figs. 8.2-8.3): the stored histories of the run
    :func:`shown_run` picks (see :func:`~intuitive_control.plotting.write_histories`).
    Without a finished run only ``K_scatter`` is drawn.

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
    max_points : int, optional
        Draw each history line through at most this many samples (their envelope; see
        :func:`~intuitive_control.plotting.write_histories`); every sample by default.
    reference : mapping, optional
        Setting label -> ``(mean, std)`` of the phase-1 gain reported elsewhere (a published
        table), drawn as a dashed three-sigma ellipse in the setting's colour with an ``x`` at
        the mean.
    reference_label : str
        What the legend calls the dashed ellipses.

    Returns
    -------
    list of Path
    """
    out = Path(out_dir)
    tasks = plan_runs(spec)
    with ResultStore(results_dir) as store:
        records = [r for r in store.records({t.run_id for t in tasks}) if r["status"] == "ok"]
        with figure_style():
            fig = _draw_gains(spec, summary, records, reference or {}, reference_label)
            written = save_figure(fig, out / "K_scatter")
        shown = shown_run(spec, records)
        if shown is None:
            return written
        task = next(t for t in tasks if t.run_id == shown["run_id"])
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
        changes=stage_changes(shown["result"]["stages"]),
        title=f"{scenario.spec.name}, {task.label} run {task.repeat}",
        measured_states=getattr(scenario.simulation.plant, "measured_states", None),
        max_points=max_points,
    )


def shown_run(spec: SweepSpec, records) -> dict | None:
    """The run whose histories the sweep's figures show, or ``None`` when none finished.

    In plan order, the first run that reached the identified stage, else the first whose first
    optimize phase finished, else the first that finished at all: the most complete example of
    what the sweep's runs do.

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    records : iterable of dict
        Its run records.
    """
    by_id = {r["run_id"]: r for r in records if r["status"] == "ok"}
    ordered = [by_id[t.run_id] for t in plan_runs(spec) if t.run_id in by_id]
    tests = (
        lambda r: r["result"]["final_stage"] == "identified",
        lambda r: phase_entry(r, 1) is not None,
    )
    for test in tests:
        for record in ordered:
            if test(record):
                return record
    return ordered[0] if ordered else None


def _gain_label(records: list, i: int, j: int) -> str:
    """``K̂ij [unit]``, the unit that of input ``i`` over that of state ``j`` of the runs."""
    names = records[0]["result"]["scenario"] if records else {}
    u = (names.get("input_units") or [""] * (i + 1))[i]
    x = (names.get("state_units") or [""] * (j + 1))[j]
    unit = f"{u}/({x})" if "/" in x else f"{u}/{x}"
    return f"K̂{i + 1}{j + 1} [{unit}]" if u and x else f"K̂{i + 1}{j + 1}"


def _draw_gains(spec: SweepSpec, summary: dict, records: list, reference, reference_label):
    from matplotlib import rcParams
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Ellipse

    K_true = np.array(summary["truth"]["phases"][0]["K"], dtype=float).ravel()
    fig = Figure(figsize=(11.0, 5.0) if reference else (6.4, 5.0))
    views = list(np.atleast_1d(fig.subplots(1, 2 if reference else 1)))
    colors = rcParams["axes.prop_cycle"].by_key()["color"]
    handles, corners = [], [K_true[:2]]

    def ellipse(ax, mean, sd, color, **style):
        ax.add_patch(
            Ellipse((mean[0], mean[1]), 6 * sd[0], 6 * sd[1], fill=False, color=color, **style)
        )

    for index, s in enumerate(summary["settings"]):
        c = colors[index % len(colors)]
        gains = [
            p["K"]
            for p in (phase_entry(r, 1) for r in records if r["setting_index"] == index)
            if p is not None
        ]
        Ks = np.array([np.ravel(K) for K in gains if stabilizing(summary["truth"], K)])
        hidden = len(gains) - len(Ks)
        note = f", {hidden} not stabilizing, not shown" if hidden else ""
        if not gains:
            note = ", no phase-1 gain"
        label = f"{s['label']} (N = {s['N']}, Ts = {s['Ts']:g} s{note})"
        handles.append(Line2D([], [], color=c, marker="o", ls="", ms=4, label=label))
        for ax in views:
            if s["label"] in reference:
                mean, sd = (np.ravel(np.asarray(v, dtype=float)) for v in reference[s["label"]])
                ellipse(ax, mean, sd, c, ls="--")
                ax.plot(*mean[:2], "x", color=c, ms=8, mew=1.5)
                corners += [mean[:2] - 3 * sd[:2], mean[:2] + 3 * sd[:2]]
            if Ks.size == 0 or Ks.shape[1] < 2:
                continue
            ax.plot(Ks[:, 0], Ks[:, 1], "o", color=c, ms=4, alpha=0.7)
            mean = Ks.mean(axis=0)
            if len(Ks) > 1:
                ellipse(ax, mean, Ks.std(axis=0, ddof=1), c, lw=1.5)
            ax.plot(*mean[:2], "+", color=c, ms=12, mew=2)
    handles += [
        Line2D([], [], color="0.3", marker="+", ms=10, mew=2, label="mean and 3 sigma of the runs"),
        Line2D([], [], color="k", marker="*", ms=12, ls="", label="K_lqr (true plant)"),
    ]
    if reference:
        handles.append(Line2D([], [], color="0.3", ls="--", marker="x", label=reference_label))
    for ax in views:
        ax.plot(K_true[0], K_true[1], "k*", ms=14)
        ax.autoscale_view()
        ax.ticklabel_format(useOffset=False)
        ax.set_xlabel(_gain_label(records, 0, 0))
        ax.set_ylabel(_gain_label(records, 0, 1))
    views[0].legend(handles=handles, loc="best")
    views[0].set_title(f"{spec.name}: phase-1 gains, ellipses = 3 sigma per entry")
    if reference:
        lo, hi = np.min(corners, axis=0), np.max(corners, axis=0)
        pad = 0.1 * (hi - lo)
        views[1].set_xlim(lo[0] - pad[0], hi[0] + pad[0])
        views[1].set_ylim(lo[1] - pad[1], hi[1] + pad[1])
        views[1].set_title(f"near K_lqr and the {reference_label} ellipses")
    return fig
