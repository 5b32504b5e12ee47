"""One style for every figure of the package, and the pieces its figures share.

:func:`figure_style` applies :data:`STYLE`; :func:`save_figure` writes a figure as PNG and as
SVG (its text kept as text, so it can be searched and restyled); :func:`stage_changes` and
:func:`mark_stages` label the controller's stage changes on time axes; :func:`write_histories`
draws the state and input histories of a run, one axes per signal named with its unit, and
can thin long histories to the envelope of their samples (small vector files).

Figures are :class:`matplotlib.figure.Figure` objects made without pyplot: no backend is
switched and no figure outlives the call that saved it.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from .signals import SignalNames

__all__ = [
    "STYLE",
    "TIME_LABEL",
    "figure_style",
    "mark_stages",
    "save_figure",
    "stage_changes",
    "write_histories",
]

#: Label of every time axis.
TIME_LABEL = "time [s]"

#: Matplotlib settings of every figure: small type, light grid, no top and right spines,
#: layout by the constrained-layout engine, SVG text as text and SVG ids that do not
#: change from run to run.
STYLE = {
    "figure.dpi": 100,
    "figure.constrained_layout.use": True,
    "savefig.dpi": 150,
    "font.size": 9,
    "axes.titlesize": 10,
    "axes.labelsize": 9,
    "figure.titlesize": 11,
    "legend.fontsize": 8,
    "legend.frameon": False,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "lines.linewidth": 1.0,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "grid.linewidth": 0.6,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "svg.fonttype": "none",
    "svg.hashsalt": "intuitive-control",
}

#: Line styles of the traces of a history: what the controller measured, then the truth (thin
#: and dark on top, so that both show where they agree).
_TRACES = ({"lw": 1.2}, {"lw": 0.5, "color": "k", "alpha": 0.8})
_STAGE_LINE = {"color": "0.45", "ls": "--", "lw": 0.8, "zorder": 1}
_STAGE_SHADE = {"color": "0.5", "alpha": 0.08, "lw": 0, "zorder": 0}


@contextmanager
def figure_style() -> Iterator[None]:
    """Apply :data:`STYLE` to the figures made, drawn and saved inside the ``with`` block."""
    import matplotlib

    with matplotlib.rc_context(STYLE):
        yield


def save_figure(fig, stem, *, dpi: float | None = None) -> list[Path]:
    """Write ``fig`` as ``stem.png`` and ``stem.svg`` (folders created as needed).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    stem : str or Path
        Path of the files without their suffix.
    dpi : float, optional
        Resolution of the PNG (the style's ``savefig.dpi`` by default).

    Returns
    -------
    list of Path
        The PNG and the SVG file.
    """
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    paths = [stem.with_name(f"{stem.name}.{kind}") for kind in ("png", "svg")]
    fig.savefig(paths[0], dpi=dpi or "figure")
    fig.savefig(paths[1], metadata={"Date": None})
    return paths


def _field(event, key: str):
    return event.get(key) if isinstance(event, Mapping) else getattr(event, key, None)


def stage_changes(events: Iterable) -> list[tuple[float, str]]:
    """Time and label of every stage change in a controller's log.

    Parameters
    ----------
    events : iterable
        :class:`~intuitive_control.method.stages.StageEvent` objects (``controller.events``)
        or their records (mappings with ``t``, ``stage``, ``phase`` and ``changed``, as in
        the ``stages`` of a run's JSON). An entry is a change when its ``changed`` says so.

    Returns
    -------
    list of (float, str)
        ``(t, label)``, the label the stage's name (``"stabilize"``, ``"validate"``,
        ``"identified"``, ...) or ``"phase i"`` for optimize phase ``i``.
    """
    changes = []
    for event in events:
        if _field(event, "changed"):
            stage, phase = str(_field(event, "stage")), _field(event, "phase")
            label = stage if phase is None else f"phase {phase}"
            changes.append((float(_field(event, "t")), label))
    return changes


def mark_stages(axes: Sequence, changes: Sequence[tuple[float, str]], t_end: float) -> None:
    """Shade every other stage, draw a dashed line at each change, label the stages.

    Parameters
    ----------
    axes : sequence of matplotlib.axes.Axes
        Axes with time on the x axis; the labels go at the top of the first.
    changes : sequence of (float, str)
        :func:`stage_changes` of the run.
    t_end : float
        End of the last stage (the last sample).
    """
    ends = [t for t, _ in changes[1:]] + [t_end]
    for i, ((t0, label), t1) in enumerate(zip(changes, ends, strict=False)):  # none: no marks
        for ax in axes:
            if i % 2:
                ax.axvspan(t0, t1, **_STAGE_SHADE)
            if i:
                ax.axvline(t0, **_STAGE_LINE)
        axes[0].annotate(
            label,
            xy=(t0, 1.0),
            xycoords=axes[0].get_xaxis_transform(),
            xytext=(2, -3),
            textcoords="offset points",
            rotation=90,
            ha="left",
            va="top",
            fontsize="x-small",
            color="0.25",
            bbox={"fc": "white", "ec": "none", "alpha": 0.7, "pad": 1.0},
        )


def _envelope(values: np.ndarray, max_points: int | None) -> np.ndarray:
    """Indices of the samples that draw ``values`` within ``max_points`` points.

    All of them when there are few enough; otherwise the first and the last, and in each of
    ``max_points // 2 - 1`` equal runs of samples the smallest and the largest value, in time
    order, so that the drawn line keeps the envelope of the signal (its peaks and its noise
    band) at a resolution no figure shows anyway.
    """
    n = len(values)
    if max_points is None or n <= max_points:
        return np.arange(n)
    edges = np.linspace(1, n - 1, max(max_points // 2 - 1, 1) + 1).astype(int)
    keep = [0, n - 1]
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        if hi > lo:
            chunk = values[lo:hi]
            keep += [lo + int(np.argmin(chunk)), lo + int(np.argmax(chunk))]
    return np.unique(keep)


def _stacked(t, traces, labels, changes, title, max_points=None):
    from matplotlib.figure import Figure

    k = len(labels)
    fig = Figure(figsize=(7.0, 1.0 + 1.5 * k))
    axes = fig.subplots(k, 1, sharex=True, squeeze=False)[:, 0]
    for j, ax in enumerate(axes):
        for (legend, data), style in zip(traces, _TRACES, strict=False):
            keep = _envelope(data[:, j], max_points)
            ax.plot(t[keep], data[keep, j], label=legend, **style)
        ax.set_ylabel(labels[j])
        ax.margins(x=0.0)
    mark_stages(axes, changes, float(t[-1]))
    axes[-1].set_xlabel(TIME_LABEL)
    fig.suptitle(title)
    if len(traces) > 1:
        fig.legend(*axes[0].get_legend_handles_labels(), loc="outside lower center", ncols=2)
    return fig


def write_histories(
    out_dir,
    t,
    x,
    y,
    u,
    *,
    names: SignalNames,
    changes: Sequence[tuple[float, str]],
    title: str,
    measured_states: Sequence[int] | None = None,
    max_points: int | None = None,
) -> list[Path]:
    """Write ``states`` and ``inputs`` (PNG and SVG): one axes per signal, stages marked.

    ``states`` shows what the controller measured, and beside it the true value wherever the
    two differ (noise, quantization, a rate filter); ``inputs`` shows the applied input.

    Parameters
    ----------
    out_dir : str or Path
        Folder of the files (created if needed).
    t : ndarray, shape (N,)
        Sample times.
    x : ndarray, shape (N, n_plant)
        True plant state.
    y : ndarray, shape (N, n)
        What the controller measured.
    u : ndarray, shape (N, m)
        Applied input.
    names : SignalNames
        Names and units of the ``n`` measured states and the ``m`` inputs.
    changes : sequence of (float, str)
        :func:`stage_changes` of the run.
    title : str
        What the figures show (the scenario's name, a run's label).
    measured_states : sequence of int, optional
        The plant states the columns of ``y`` measure (the plant's ``measured_states``); by
        default ``y`` measures ``x`` column by column.
    max_points : int, optional
        Draw each line through at most this many samples, the envelope of the signal (the
        smallest and the largest sample of each of ``max_points / 2`` equal runs of samples);
        every sample by default. Long noisy histories then make small vector files.

    Returns
    -------
    list of Path
        The files written.
    """
    out = Path(out_dir)
    truth = x if measured_states is None else x[:, list(measured_states)]
    traces = [("measured", y)]
    if truth.shape == y.shape and not np.array_equal(truth, y):
        traces.append(("true", truth))
    figures = [
        ("states", traces, [names.state_label(i) for i in range(names.n_states)]),
        ("inputs", [("applied", u)], [names.input_label(j) for j in range(names.n_inputs)]),
    ]
    written = []
    with figure_style():
        for key, data, labels in figures:
            fig = _stacked(t, data, labels, changes, f"{title}: {key}", max_points)
            written += save_figure(fig, out / key)
    return written
