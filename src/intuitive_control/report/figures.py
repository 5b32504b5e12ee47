"""Figures of a run: state and input histories, and the P-iteration error per phase."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..evaluation.truth import scenario_true_P
from ..experiments.run import RunResult

__all__ = ["write_plots"]


def write_plots(result: RunResult, out_dir) -> list[Path]:
    """Write the seed's figures of a run as PNG files (Figs. 3.3-3.6 / 4.3-4.6).

    Parameters
    ----------
    result : RunResult
        A finished run.
    out_dir : str or Path
        Folder for the PNG files (created if needed).

    Notes
    -----
    ``states.png`` and ``inputs.png`` (histories with stage boundaries), and one
    ``P_error_phase<i>.png`` per phase (``||P_k - P*||_F`` against the iteration ``k``).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    sim, ctl = result.simulation, result.controller
    written = []
    switches = [e.t for e in ctl.events[1:]]
    for key, data, label in (("states", sim.x, "x"), ("inputs", sim.u, "u")):
        fig, ax = plt.subplots(figsize=(8, 4.5))
        for j in range(data.shape[1]):
            ax.plot(sim.t, data[:, j], lw=1, label=f"${label}_{j + 1}$")
        for ts in switches:
            ax.axvline(ts, color="0.6", ls="--", lw=0.8)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("state" if key == "states" else "input")
        ax.set_title(f"{result.scenario.name}: {key} (dashed: stage changes)")
        ax.legend(loc="upper right", fontsize=8, ncol=2)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        path = out / f"{key}.png"
        fig.savefig(path, dpi=120)
        plt.close(fig)
        written.append(path)
    for p in ctl.phases:
        Ps = scenario_true_P(result.scenario, p.weights.Q, p.weights.R)
        if Ps is None:
            continue
        errs = [np.linalg.norm(P - Ps) for P in p.result.P_history]
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.semilogy(range(1, len(errs) + 1), errs, "o-")
        ax.set_xlabel("iteration k")
        ax.set_ylabel(rf"$\|P_{{{p.index},k}} - P_{p.index}^*\|_F$")
        ax.set_title(f"phase {p.index}: error against the true plant's ARE")
        ax.grid(alpha=0.3, which="both")
        fig.tight_layout()
        path = out / f"P_error_phase{p.index}.png"
        fig.savefig(path, dpi=120)
        plt.close(fig)
        written.append(path)
    return written
