"""Figures of reach tubes: a 3-D projection and a 2-D slice, from plain result data."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from ..checks import ConfigError
from ..plotting import figure_style, save_figure
from .dynamics import INSTALL_HINT
from .exact import ExactReach
from .hj import HJTube
from .sets import Ball, Box

__all__ = ["plot_data", "plot_reach"]


def _round_list(a: np.ndarray, digits: int = 4):
    return np.round(np.asarray(a, dtype=float), digits).tolist()


def plot_data(
    tube_true: HJTube,
    tube_id: HJTube,
    ex_true: ExactReach,
    initial: Ball | Box,
    names: Sequence[str],
    with_exact: bool,
    exact_points: int = 121,
) -> dict:
    """The arrays :func:`plot_reach` draws, as plain lists rounded to 4 decimals.

    Parameters
    ----------
    tube_true, tube_id : HJTube
        HJ tubes of the true and the identified model, on one grid.
    ex_true : ExactReach
        Exact reference of the true model.
    initial : Ball or Box
        The initial set (the slice goes through its center).
    names : sequence of str
        State names.
    with_exact : bool
        Include the exact boundary of the true tube on the slice.
    exact_points : int, optional
        Points per axis of the exact slice.
    """
    grid = tube_true.grid
    n = grid.ndim
    coords = grid.coordinates()
    data: dict[str, Any] = {"state_names": list(names)}
    if n >= 3:
        axes3 = (0, 1, 2)
        data["projection"] = {
            "axes": list(axes3),
            "coordinates": [_round_list(coords[i]) for i in axes3],
            "true": _round_list(tube_true.projection(axes3)),
            "identified": _round_list(tube_id.projection(axes3)),
        }
    if n >= 2:
        lo, hi = ex_true.bounding_box()
        ext = hi - lo
        axes2 = tuple(sorted(np.argsort(-ext)[:2].tolist()))
        center = np.array(initial.center, dtype=float)
        data["slice"] = {
            "axes": list(axes2),
            "at": center.tolist(),
            "coordinates": [_round_list(coords[i]) for i in axes2],
            "hj_true": _round_list(tube_true.slice(axes2, center)),
            "hj_identified": _round_list(tube_id.slice(axes2, center)),
        }
        if with_exact:
            pad = 0.05 * ext[list(axes2)]
            c2 = [
                np.linspace(lo[i] - p_, hi[i] + p_, exact_points)
                for i, p_ in zip(axes2, pad, strict=True)
            ]
            mesh = np.meshgrid(*c2, indexing="ij")
            pts = np.tile(center, (mesh[0].size, 1))
            pts[:, axes2[0]] = mesh[0].ravel()
            pts[:, axes2[1]] = mesh[1].ravel()
            step = max(float(c[1] - c[0]) for c in c2)
            sd = ex_true.signed_distance(pts, accurate_within=2 * step).reshape(mesh[0].shape)
            data["slice"]["exact_coordinates"] = [_round_list(c) for c in c2]
            data["slice"]["exact_true"] = _round_list(sd)
    return data


def plot_reach(
    result_or_arrays: Mapping,
    out_dir,
    *,
    prefix: str = "reach",
    dpi: int = 120,
    overlay: bool = False,
):
    """Draw the reach-tube figures as PNG and SVG files.

    * ``{prefix}_projection``: the tube projected on the first three states (for the
      Harrier ``(v, p, r)``; the minimum of ``V`` over the others), true and identified model,
      as zero isosurfaces by marching cubes (scikit-image): side by side, or with
      ``overlay`` in one view.
    * ``{prefix}_slice``: the plane of the two widest coordinates through the initial
      set's center: HJ boundaries of both models and the exact boundary of the true tube.

    Parameters
    ----------
    result_or_arrays : mapping
        A :func:`compare_models` result (its ``"plot_data"``), or that ``plot_data`` mapping
        itself, with lists or arrays.
    out_dir : str or Path
        Directory (created if missing).
    prefix : str, optional
        Start of the file names.
    dpi : int, optional
        Resolution of the PNG files.
    overlay : bool, optional
        Draw both tubes of the projection in one 3-D view (translucent, the true tube solid
        and the identified one as a wire frame; their facets rasterized in the SVG at
        ``dpi``, the axes and labels kept as vector text).

    Returns
    -------
    list of str
        Paths of the files written.
    """
    data = result_or_arrays.get("plot_data", result_or_arrays)
    if not isinstance(data, Mapping) or not ({"projection", "slice"} & set(data)):
        raise ConfigError(
            "nothing to plot: pass a compare_models result made with plot_data=True "
            "(or its 'plot_data' mapping)"
        )
    out = Path(out_dir)
    names = list(data.get("state_names", []))
    written = []
    with figure_style():
        projection = partial(_plot_projection, overlay=overlay)
        for key, draw in (("projection", projection), ("slice", _plot_slice)):
            if key in data:
                fig = draw(data[key], names)
                written += [str(p) for p in save_figure(fig, out / f"{prefix}_{key}", dpi=dpi)]
    return written


def _plot_projection(proj: Mapping, names, overlay: bool = False):
    try:
        from skimage.measure import marching_cubes
    except ImportError as exc:
        raise ImportError(
            f"the 3-D tube figure needs scikit-image; install it with:  {INSTALL_HINT}"
        ) from exc
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    axes = list(proj["axes"])
    coords = [np.asarray(c, dtype=float) for c in proj["coordinates"]]
    spacing = tuple(float(c[1] - c[0]) for c in coords)
    origin = np.array([c[0] for c in coords])
    labels = [names[i] if i < len(names) else f"x{i + 1}" for i in axes]
    panels = [("true", "true model", "tab:blue"), ("identified", "identified model", "tab:orange")]
    fig = Figure(figsize=(6.4, 5.4) if overlay else (11, 5.2))
    count = 1 if overlay else 2
    views = [fig.add_subplot(1, count, k + 1, projection="3d") for k in range(count)] * (3 - count)
    for ax, (key, title, color) in zip(views, panels, strict=True):
        V = np.asarray(proj[key], dtype=float)
        if V.min() < 0 < V.max():
            verts, faces, _, _ = marching_cubes(V, level=0.0, spacing=spacing)
            mesh = Poly3DCollection(verts[faces] + origin, alpha=0.55, linewidth=0.1)
            mesh.set_facecolor(color)
            mesh.set_edgecolor("k")
            if overlay:
                solid = key == "true"
                mesh.set_facecolor(color if solid else "none")
                mesh.set_alpha(0.35 if solid else 0.45)
                mesh.set_edgecolor("none" if solid else color)
                mesh.set_linewidth(0.0 if solid else 0.15)
                mesh.set_rasterized(True)
            ax.add_collection3d(mesh)
        for i, setter in enumerate((ax.set_xlim, ax.set_ylim, ax.set_zlim)):
            setter(coords[i][0], coords[i][-1])
        ax.set_xlabel(labels[0])
        ax.set_ylabel(labels[1])
        ax.set_zlabel(labels[2])
        ax.set_title("reach tube, true and identified model" if overlay else f"reach tube, {title}")
        ax.set_box_aspect([float(c[-1] - c[0]) for c in coords], zoom=0.9 if overlay else 1.0)
    if overlay:
        views[0].legend(
            handles=[
                Patch(facecolor="tab:blue", alpha=0.35, label="true model"),
                Patch(facecolor="none", edgecolor="tab:orange", label="identified model"),
            ],
            loc="upper left",
        )
    return fig


def _plot_slice(sl: Mapping, names):
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    axes = list(sl["axes"])
    labels = [names[i] if i < len(names) else f"x{i + 1}" for i in axes]
    x, y = (np.asarray(c, dtype=float) for c in sl["coordinates"])
    fig = Figure(figsize=(6.4, 5.2))
    ax = fig.subplots()
    handles = []
    styles = [
        ("hj_true", "HJ, true model", "tab:blue", "-"),
        ("hj_identified", "HJ, identified model", "tab:orange", "--"),
    ]
    for key, label, color, ls in styles:
        V = np.asarray(sl[key], dtype=float)
        if V.min() < 0 < V.max():
            ax.contour(x, y, V.T, levels=[0.0], colors=color, linestyles=ls, linewidths=1.6)
            handles.append(Line2D([], [], color=color, ls=ls, label=label))
    if "exact_true" in sl:
        ex_, ey = (np.asarray(c, dtype=float) for c in sl["exact_coordinates"])
        E = np.asarray(sl["exact_true"], dtype=float)
        if E.min() < 0 < E.max():
            ax.contour(ex_, ey, E.T, levels=[0.0], colors="k", linestyles=":", linewidths=1.6)
            handles.append(Line2D([], [], color="k", ls=":", label="exact, true model"))
    at = sl.get("at")
    others = [i for i in range(len(at or [])) if i not in axes]
    where = ", ".join(
        f"{names[i].split()[0] if i < len(names) else f'x{i + 1}'} = {at[i]:g}" for i in others
    )
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    ax.set_title(f"tube slice at {where}" if where else "tube")
    ax.legend(handles=handles, loc="best")
    ax.set_aspect("equal", adjustable="datalim")
    return fig
