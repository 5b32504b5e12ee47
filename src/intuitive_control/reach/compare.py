"""Reach tubes of a true and an identified model compared, and HJ tubes against the exact one."""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from ..checks import ConfigError
from . import plots
from .exact import ExactReach
from .grid import axis_speeds, check_memory, fit_grid
from .hj import HJTube, hj_reach_tube
from .progress import make_progress
from .settings import ReachSettings, check_against_plant, check_plant
from .volume import volume_difference_percent

__all__ = ["compare_hj_exact", "compare_models"]

_HARRIER_STATES = ("v [ft/s]", "p [deg/s]", "r [deg/s]", "phi [deg]")


def compare_hj_exact(
    tube: HJTube,
    exact: ExactReach,
    *,
    exact_volume: tuple[float, float] | None = None,
    signed_distance: np.ndarray | None = None,
) -> dict:
    """Error of an HJ tube against the exact reference.

    Parameters
    ----------
    tube : HJTube
    exact : ExactReach
        The same plant, input box, initial set and horizon.
    exact_volume : (float, float), optional
        ``exact.volume(...)`` if already computed (volume, standard error).
    signed_distance : ndarray, optional
        Exact signed distance on the tube's grid if already computed.

    Returns
    -------
    dict
        ``hj_volume``, ``exact_volume`` (randomized quasi-Monte Carlo), its
        ``exact_volume_stderr``, ``volume_error_percent`` (HJ vs exact),
        ``exact_grid_volume`` (grid points inside the exact tube times the cell volume),
        ``misclassified_volume`` (cells whose center HJ and the exact tube classify
        differently), ``missed_volume`` (exact-inside, HJ-outside), ``extra_volume`` (the
        converse) and ``misclassified_percent`` (of the exact volume).
    """
    s = tube.settings
    if exact_volume is None:
        exact_volume = exact.volume(
            samples=s.exact_samples, replicates=s.exact_replicates, seed=s.seed
        )
    if signed_distance is None:
        signed_distance = exact.grid_signed_distance(tube.grid.coordinates())
    inside_exact = signed_distance <= 0
    inside_hj = tube.values <= 0
    cell = tube.grid.cell_volume
    missed = float(np.count_nonzero(inside_exact & ~inside_hj)) * cell
    extra = float(np.count_nonzero(~inside_exact & inside_hj)) * cell
    v_exact, v_se = exact_volume
    v_hj = tube.volume()
    return {
        "hj_volume": v_hj,
        "exact_volume": v_exact,
        "exact_volume_stderr": v_se,
        "volume_error_percent": volume_difference_percent(v_hj, v_exact),
        "exact_grid_volume": float(np.count_nonzero(inside_exact)) * cell,
        "misclassified_volume": missed + extra,
        "missed_volume": missed,
        "extra_volume": extra,
        "misclassified_percent": 100.0 * (missed + extra) / v_exact,
    }


def compare_models(
    A_true,
    B_true,
    A_id,
    B_id,
    *,
    settings: ReachSettings | None = None,
    progress=None,
    exact: bool = True,
    plot_data: bool = True,
    state_names: Sequence[str] | None = None,
) -> dict:
    """Reach tubes of a true and an identified model on one grid, and their difference.

    Both HJ tubes are solved on the same grid, fitted to the union of the two exact bounding
    boxes, so that grid effects largely cancel in the volume difference. With ``exact`` the
    true (and identified) tube volumes are also computed exactly, and the HJ tube of the true
    model is compared with the exact one (:func:`compare_hj_exact`).

    Parameters
    ----------
    A_true, B_true, A_id, B_id : array_like
        True and identified plant matrices (same shapes).
    settings : ReachSettings, optional
        Defaults to ``ReachSettings()`` (the seed's Harrier settings).
    progress : callable or bool, optional
        ``progress(stage, fraction)`` with the overall fraction done, or ``True`` for a bar.
    exact : bool, optional
        Compute the exact reference (default ``True``).
    plot_data : bool, optional
        Include the arrays :func:`plot_reach` needs (rounded to 4 decimals) under
        ``"plot_data"`` (default ``True``).
    state_names : sequence of str, optional
        Axis labels; default the Harrier's for 4 states, ``x1..xn`` otherwise.

    Returns
    -------
    dict
        Plain JSON-serializable data: ``volume_true``, ``volume_identified``,
        ``volume_difference_percent`` (HJ, identified vs true), ``exact_volume_true``,
        ``exact_volume_identified``, ``exact_volume_difference_percent``,
        ``hj_error_percent`` (HJ vs exact, true model), ``hj_vs_exact`` (the full
        :func:`compare_hj_exact` record), ``bounding_box``, ``grid``, ``settings``,
        ``timings`` and ``wall_seconds``; the exact entries are ``None`` without ``exact``.
    """
    t_start = time.perf_counter()
    settings = settings or ReachSettings()
    A_true, B_true = check_plant(A_true, B_true)
    A_id, B_id = check_plant(A_id, B_id)
    if A_true.shape != A_id.shape or B_true.shape != B_id.shape:
        raise ConfigError(
            f"true and identified models differ in shape: A {A_true.shape} vs {A_id.shape}, "
            f"B {B_true.shape} vs {B_id.shape}"
        )
    n, m = B_true.shape
    initial = check_against_plant(settings, n, m)
    if state_names is None:
        state_names = _HARRIER_STATES if n == 4 else tuple(f"x{i + 1}" for i in range(n))
    state_names = [str(s_) for s_ in state_names]
    if len(state_names) != n:
        raise ConfigError(f"state_names has {len(state_names)} entries, the plant {n} states")
    report = make_progress(progress)

    def sub(lo, hi, name):
        if report is None:
            return None
        return lambda stage, f: report(name, lo + (hi - lo) * f)

    ex_true = ExactReach.from_settings(A_true, B_true, settings)
    ex_id = ExactReach.from_settings(A_id, B_id, settings)
    (l1, h1), (l2, h2) = ex_true.bounding_box(), ex_id.bounding_box()
    blo, bhi = np.minimum(l1, l2), np.maximum(h1, h2)
    speeds = np.maximum(
        axis_speeds(A_true, B_true, settings.u_lo, settings.u_hi, blo, bhi),
        axis_speeds(A_id, B_id, settings.u_lo, settings.u_hi, blo, bhi),
    )
    grid = fit_grid(blo, bhi, settings, speeds=speeds)
    check_memory(grid, settings)
    w_hj = 0.4 if exact else 0.5
    tube_true = hj_reach_tube(
        A_true, B_true, settings=settings, grid=grid, progress=sub(0.0, w_hj, "hj true")
    )
    tube_id = hj_reach_tube(
        A_id, B_id, settings=settings, grid=grid, progress=sub(w_hj, 2 * w_hj, "hj identified")
    )
    v_true, v_id = tube_true.volume(), tube_id.volume()
    timings = {
        "hj_true_seconds": tube_true.wall_seconds,
        "hj_identified_seconds": tube_id.wall_seconds,
        "compile_seconds": tube_true.compile_seconds + tube_id.compile_seconds,
    }
    record = None
    ev_true = ev_id = None
    sd_grid = None
    if exact:
        t0 = time.perf_counter()
        kw = {
            "samples": settings.exact_samples,
            "replicates": settings.exact_replicates,
            "seed": settings.seed,
        }
        ev_true = ex_true.volume(**kw)
        if report:
            report("exact", 2 * w_hj + 0.05)
        ev_id = ex_id.volume(**kw)  # same quasi-random points: the difference is precise
        if report:
            report("exact", 2 * w_hj + 0.1)
        sd_grid = ex_true.grid_signed_distance(grid.coordinates())
        record = compare_hj_exact(tube_true, ex_true, exact_volume=ev_true, signed_distance=sd_grid)
        timings["exact_seconds"] = time.perf_counter() - t0
    result = {
        "volume_true": v_true,
        "volume_identified": v_id,
        "volume_difference_percent": volume_difference_percent(v_id, v_true),
        "exact_volume_true": None if ev_true is None else ev_true[0],
        "exact_volume_true_stderr": None if ev_true is None else ev_true[1],
        "exact_volume_identified": None if ev_id is None else ev_id[0],
        "exact_volume_difference_percent": (
            None if ev_true is None else volume_difference_percent(ev_id[0], ev_true[0])
        ),
        "hj_error_percent": None if record is None else record["volume_error_percent"],
        "hj_vs_exact": record,
        "bounding_box": {"lo": blo.tolist(), "hi": bhi.tolist()},
        "grid": grid.to_dict(),
        "steps": tube_true.steps,
        "settings": settings.to_dict(),
        "state_names": state_names,
        "timings": timings,
    }
    if plot_data:
        result["plot_data"] = plots.plot_data(
            tube_true, tube_id, ex_true, initial, state_names, sd_grid is not None
        )
    result["wall_seconds"] = time.perf_counter() - t_start
    timings["total_seconds"] = result["wall_seconds"]
    if report:
        report("done", 1.0)
    return result
