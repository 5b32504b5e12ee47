"""Figures of a run: state and input histories, and the iteration history of P_k and K_k per
phase."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..evaluation.truth import scenario_true_P, true_gain
from ..experiments.run import RunResult
from ..plotting import figure_style, save_figure, stage_changes, write_histories
from ..signals import SignalNames

__all__ = ["write_plots"]


def write_plots(
    result: RunResult,
    out_dir,
    names: SignalNames | None = None,
    *,
    max_points: int | None = None,
) -> list[Path]:
    """Write the seed's figures of a run as PNG and SVG files (Figs. 3.3-3.6 / 4.3-4.6).

    Parameters
    ----------
    result : RunResult
        A finished run.
    out_dir : str or Path
        Folder of the files (created if needed).
    names : SignalNames, optional
        Names and units of the states and inputs (by default the spec's).
    max_points : int, optional
        Draw each history line through at most this many samples (their envelope; see
        :func:`~intuitive_control.plotting.write_histories`); every sample by default.

    Returns
    -------
    list of Path
        The files written.

    Notes
    -----
    ``states`` and ``inputs`` (one axes per signal, named with its unit, the stages shaded and
    labelled; see :func:`~intuitive_control.plotting.write_histories`), and one
    ``P_error_phase<i>`` per phase: ``||P_k - P*||_F`` and ``||K_k - K*||_F`` against the
    iteration ``k`` (``K_0`` is the gain the phase started from; ``P*`` solves the Riccati
    equation of the true plant, ``K* = R^-1 B'P*``).
    """
    sim, ctl = result.simulation, result.controller
    out = Path(out_dir)
    written = write_histories(
        out,
        sim.t,
        sim.x,
        sim.y,
        sim.u,
        names=result.scenario.spec.names if names is None else names,
        changes=stage_changes(ctl.events),
        title=result.scenario.spec.name,
        measured_states=getattr(result.scenario.simulation.plant, "measured_states", None),
        max_points=max_points,
    )
    with figure_style():
        for p in ctl.phases:
            Ps = scenario_true_P(result.scenario, p.weights.Q, p.weights.R)
            if Ps is None:
                continue
            Ks = true_gain(result.scenario.simulation.truth.B, p.weights.R, Ps)
            fig = _iteration_figure(p.index, p.result, Ps, Ks, result.scenario.spec.name)
            written += save_figure(fig, out / f"P_error_phase{p.index}")
    return written


def _iteration_figure(index: int, learned, Ps, Ks, name: str):
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator

    fig = Figure(figsize=(5.0, 4.4))
    ax_p, ax_k = fig.subplots(2, 1, sharex=True)
    P_errors = [np.linalg.norm(P - Ps) for P in learned.P_history]
    K_errors = [np.linalg.norm(K - Ks) for K in learned.K_history]
    ax_p.semilogy(range(1, len(P_errors) + 1), P_errors, "o-", ms=4)
    ax_k.semilogy(range(len(K_errors)), K_errors, "s-", ms=4, color="tab:orange")
    ax_p.set_ylabel(rf"$\|P_{{{index},k}} - P_{index}^*\|_F$")
    ax_k.set_ylabel(rf"$\|K_{{{index},k}} - K_{index}^*\|_F$")
    ax_k.set_xlabel("iteration k")
    ax_k.xaxis.set_major_locator(MaxNLocator(integer=True))
    fig.suptitle(f"{name}, phase {index}: error against the true ARE")
    return fig
