"""The figure of the report that no other part of the package draws: the timeline of the
stages, the seed's beside ours (Figs. 3.2, 4.2, 5.2, 6.3)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from ..plotting import TIME_LABEL, figure_style, save_figure

__all__ = ["STAGE_COLORS", "write_timeline"]

#: Colour of each kind of stage (optimize phases cycle through ``phase``).
STAGE_COLORS = {
    "stabilize": "#8da0cb",
    "phase": ("#66c2a5", "#fc8d62", "#e78ac3", "#a6d854"),
    "validate": "#ffd92f",
    "identified": "#b3b3b3",
    "failed": "#e41a1c",
}


def _color(label: str) -> str:
    if label.startswith("phase "):
        cycle = STAGE_COLORS["phase"]
        return cycle[(int(label.split()[1]) - 1) % len(cycle)]
    return STAGE_COLORS.get(label, "#dddddd")


def write_timeline(
    stem,
    rows: Sequence[tuple[str, Sequence[tuple[float, str]], float]],
    title: str,
    *,
    marks: Sequence[tuple[str, float, str]] = (),
) -> list[Path]:
    """Write the stages of several runs on one time axis, one bar per run (PNG and SVG).

    Parameters
    ----------
    stem : str or Path
        Path of the files without suffix.
    rows : sequence of (str, sequence of (float, str), float)
        Per bar, top to bottom: its name, its stage changes ``(t, label)`` as
        :func:`~intuitive_control.plotting.stage_changes` gives them (labels ``stabilize``,
        ``phase i``, ``validate``, ``identified``, ...), and the end of its last stage.
    title : str
        What the figure shows.
    marks : sequence of (str, float, str)
        Instants to mark on a bar: its name, the time and a label (e.g. the seed's
        identification at the end of its last phase).

    Returns
    -------
    list of Path
        The PNG and the SVG file.
    """
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    names = [name for name, _, _ in rows]
    with figure_style():
        fig = Figure(figsize=(7.0, 0.9 + 0.55 * len(rows)))
        ax = fig.subplots()
        kinds: dict[str, str] = {}
        for k, (_, changes, t_end) in enumerate(rows):
            y = len(rows) - 1 - k
            ends = [t for t, _ in changes[1:]] + [t_end]
            for (t0, label), t1 in zip(changes, ends, strict=True):
                color = _color(label)
                kinds.setdefault(label, color)
                ax.broken_barh([(t0, max(t1 - t0, 0.0))], (y - 0.32, 0.64), color=color, lw=0)
        for name, t, label in marks:
            y = len(rows) - 1 - names.index(name)
            ax.plot([t, t], [y - 0.42, y + 0.42], color="k", lw=1.2)
            ax.annotate(
                label,
                (t, y + 0.42),
                xytext=(2, 0),
                textcoords="offset points",
                fontsize="x-small",
                va="bottom",
            )
        ax.set_yticks(range(len(rows)), names[::-1])
        ax.set_ylim(-0.6, len(rows) - 0.4)
        ax.set_xlim(0.0, max(t_end for _, _, t_end in rows))
        ax.set_xlabel(TIME_LABEL)
        ax.grid(axis="y", visible=False)
        ax.set_title(title)
        fig.legend(
            handles=[Patch(color=c, label=label) for label, c in kinds.items()],
            loc="outside lower center",
            ncols=min(len(kinds), 6),
        )
        return save_figure(fig, stem)
