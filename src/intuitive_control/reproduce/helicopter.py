"""Chapter 8 of the report: the 2-DOF helicopter and the seed's Table 8.1.

The study runs through the sweep machinery of ``icf sweep helicopter-sampling`` (five
``(N, Ts)`` settings times seeded repeats of ``helicopter-pitch``; ``quick`` runs one repeat
per setting instead of ten). Its figures are the sweep's: the state and input histories of one
run (Figs. 8.2-8.3) and the phase-1 gains of every run with the seed's Table 8.1 ellipses
beside ours (Fig. 8.4). The table puts Eqs. 8.6-8.10 and Table 8.1 beside our means and
standard deviations and the LQR solutions of the true pitch model.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from ..sweep import load_spec, run_sweep, shown_run, summarize, write_sweep_plots
from .comparison import compare
from .context import MAX_POINTS, ChapterReport, Context
from .document import Code, Paragraph, Table
from .seed import Reported
from .seed_helicopter import CHAPTER_8

__all__ = ["QUICK_RUNS", "SWEEP", "helicopter_chapter"]

#: The sweep of Table 8.1.
SWEEP = "helicopter-sampling"
#: Repeats per setting of the quick report (the full one runs the spec's ten).
QUICK_RUNS = 1
#: The chapter's subject.
TITLE = "the 2-DOF helicopter: sampling parameters (Table 8.1)"


def helicopter_chapter(ctx: Context) -> ChapterReport:
    """Run the Table 8.1 sweep and lay out the chapter.

    Parameters
    ----------
    ctx : Context
        The report's settings (``quick``: :data:`QUICK_RUNS` repeats per setting).
    """
    spec = load_spec(SWEEP, runs=QUICK_RUNS if ctx.quick else None)
    out = ctx.figure_dir(8)
    reference = {row.label: (row.K_mean, row.K_std) for row in CHAPTER_8.table}
    with tempfile.TemporaryDirectory(prefix="icf-reproduce-") as store:
        sweep = run_sweep(spec, store, progress=False, log=ctx.log)
        summary = summarize(spec, sweep.records)
        written = write_sweep_plots(
            spec,
            summary,
            store,
            out,
            max_points=MAX_POINTS,
            reference=reference,
            reference_label="seed, Table 8.1 (3 sigma)",
        )
    by_name = {Path(path).stem: path for path in written}
    captions = {
        "states": "Fig. 8.2: state history of one run (named in the title; in plan order the "
        "first that got furthest through the stages); the measured signal (encoder angle, "
        "filtered rate) beside the true state.",
        "inputs": "Fig. 8.3: input history of the same run (the pitch voltage beyond the "
        "feedforward).",
        "K_scatter": "Fig. 8.4: effect of the sampling parameters on K̂: the phase-1 gains "
        "of every run, our 3-sigma ellipses (solid) and the seed's from Table 8.1 (dashed).",
    }
    figures = [ctx.figure(by_name[n], [c]) for n, c in captions.items() if n in by_name]
    runs = spec.runs
    intro = [
        Paragraph(
            [
                "Made as ",
                Code(f"icf sweep {SWEEP}" + (f" --runs {runs}" if ctx.quick else "")),
                f" makes it: {len(spec.settings)} settings x {runs} seeded runs of ",
                Code("helicopter-pitch"),
                f" (the simulated rig), {sweep.wall_seconds:.0f} s. The seed's Table 8.1 is "
                "10 experiments per setting on the real rig.",
            ]
        )
    ]
    return ChapterReport(
        8,
        TITLE,
        intro,
        figures,
        _rows(summary, shown_run(spec, sweep.records)),
        notes=[
            [
                "E and sigma are over the runs whose phase-1 gain stabilizes the true plant "
                "(sample standard deviation; a dash where fewer than two runs count)."
            ]
        ],
        tables=[_runs_table(summary)],
        extra={"sweep": SWEEP, "runs_per_setting": runs, "summary": summary},
    )


def _rows(summary: dict, shown: dict | None) -> list:
    seed, truth = CHAPTER_8, summary["truth"]
    phases = truth["phases"]
    result = (shown or {}).get("result", {})
    stab = result.get("stabilize", {})
    phase1 = next((p for p in result.get("optimize", []) if p["phase"] == 1), None)
    rows = [
        compare(
            "MRAC stabilizes for [s] (the run of Figs. 8.2-8.3)",
            seed.stabilize_end,
            stab.get("t_end"),
            fmt=".2f",
        ),
        compare(
            "phase 1 collects data for [s] (the same run)",
            seed.data_seconds,
            None if phase1 is None else phase1["t_end"] - phase1["t_start"],
            fmt=".2f",
        ),
    ]
    for i in range(2):
        rows += [
            compare(f"K_lqr{i + 1}, LQR of Eq. 8.4", seed.K_lqr[i], None, phases[i]["K"]),
            compare(f"P_lqr{i + 1}, LQR of Eq. 8.4", seed.P_lqr[i], None, phases[i]["P"]),
        ]
    by_label = {s["label"]: s for s in summary["settings"]}
    for row in seed.table:
        s = by_label.get(row.label, {})
        where = f"{row.label} (N = {row.N}, Ts = {row.Ts:g} s)"
        rows += [
            compare(f"E(K̂), {where}", _table(row, "K_mean"), s.get("K_mean"), phases[0]["K"]),
            compare(f"σ(K̂), {where}", _table(row, "K_std"), s.get("K_std")),
            compare(f"E(P̂), {where}", _table(row, "P_mean"), s.get("P_mean"), phases[0]["P"]),
            compare(f"σ(P̂), {where}", _table(row, "P_std"), s.get("P_std")),
        ]
    base = by_label.get(seed.table[0].label, {})
    rows += [
        compare("K̂2, baseline mean", seed.K2, base.get("K2_mean"), phases[1]["K"]),
        compare("P̂2, baseline mean", seed.P2, base.get("P2_mean"), phases[1]["P"]),
        compare("A of Eq. 8.4", seed.A_true, None, truth["A"]),
        compare("B of Eq. 8.4", seed.B_true, None, truth["B"]),
        compare("Â, baseline mean", seed.A, base.get("A_mean"), truth["A"]),
        compare("B̂, baseline mean", seed.B, base.get("B_mean"), truth["B"]),
    ]
    return rows


def _table(row, key: str) -> Reported:
    return Reported(getattr(row, key), row.line)


def _runs_table(summary: dict) -> Table:
    header = ("setting", "N", "Ts [s]", "runs", "phase 1 finished", "stabilizing", "identified")
    rows = [
        (
            s["label"],
            str(s["N"]),
            f"{s['Ts']:g}",
            str(s["runs"]),
            str(s["completed"]),
            str(s["stabilizing"]),
            str(s["identified"]),
        )
        for s in summary["settings"]
    ]
    outcomes = list(summary["settings"][0]["outcomes"]) if summary["settings"] else []
    header += tuple(f"outcome {o}" for o in outcomes)
    rows = [
        row + tuple(str(s["outcomes"][o]) for o in outcomes)
        for row, s in zip(rows, summary["settings"], strict=True)
    ]
    return Table(header, rows, name="runs")
