"""Figures of a run: state and input histories, and the P-iteration error per phase."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..evaluation.truth import scenario_true_P
from ..experiments.run import RunResult
from ..plotting import figure_style, save_figure, stage_changes, write_histories
from ..signals import SignalNames

__all__ = ["write_plots"]


def write_plots(result: RunResult, out_dir, names: SignalNames | None = None) -> list[Path]:
    """Write the seed's figures of a run as PNG and SVG files (Figs. 3.3-3.6 / 4.3-4.6).

    Parameters
    ----------
    result : RunResult
        A finished run.
    out_dir : str or Path
        Folder of the files (created if needed).
    names : SignalNames, optional
        Names and units of the states and inputs (by default the spec's).

    Returns
    -------
    list of Path
        The files written.

    Notes
    -----
    ``states`` and ``inputs`` (one axes per signal, named with its unit, the stages shaded and
    labelled; see :func:`~intuitive_control.plotting.write_histories`), and one
    ``P_error_phase<i>`` per phase (``||P_k - P*||_F`` against the iteration ``k``).
    """
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator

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
    )
    with figure_style():
        for p in ctl.phases:
            Ps = scenario_true_P(result.scenario, p.weights.Q, p.weights.R)
            if Ps is None:
                continue
            errs = [np.linalg.norm(P - Ps) for P in p.result.P_history]
            fig = Figure(figsize=(5.0, 3.4))
            ax = fig.subplots()
            ax.semilogy(range(1, len(errs) + 1), errs, "o-", ms=4)
            ax.set_xlabel("iteration k")
            ax.set_ylabel(rf"$\|P_{{{p.index},k}} - P_{p.index}^*\|_F$")
            ax.set_title(
                f"{result.scenario.spec.name}, phase {p.index}: error against the true ARE"
            )
            ax.xaxis.set_major_locator(MaxNLocator(integer=True))
            written += save_figure(fig, out / f"P_error_phase{p.index}")
    return written
