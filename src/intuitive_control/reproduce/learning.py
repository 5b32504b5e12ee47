"""Chapters 3-6 of the report: one stabilize-optimize-identify run each, its figures and the
seed's numbers beside its own.

Each chapter runs its built-in scenario (``icf run NAME``) and shows the seed's figures of
that run: the timeline of the stages (the seed's and ours), the closed-loop response, the
input history and the iteration history of ``P_k`` and ``K_k`` per weight pair; and a table of
every number the seed reports (stage times, ``K_hat(Ts)``, ``P_i*``, ``P_i``, ``K_i``,
``A_hat``, ``B_hat``, ``J_hat``) beside ours and the truth.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..evaluation.truth import true_gain
from ..experiments.record import result_to_dict
from ..plotting import stage_changes
from ..report.figures import write_plots
from .comparison import compare
from .context import MAX_POINTS, ChapterReport, Context
from .document import Code, Paragraph
from .figures import write_timeline
from .seed import CHAPTER_3, CHAPTER_4, CHAPTER_5, CHAPTER_6, SeedLearning

__all__ = ["LEARNING_CHAPTERS", "LearningChapter", "learning_chapter", "seed_stages"]


@dataclass(frozen=True)
class LearningChapter:
    """A chapter that is one run of a built-in scenario.

    Parameters
    ----------
    title : str
        Its subject.
    scenario : str
        The built-in scenario that repeats the seed's simulation.
    seed : SeedLearning
        What the seed reports of it.
    first_figure : int
        The seed's number of the chapter's timeline figure; the closed-loop response, the
        input history and the iteration histories follow it.
    """

    title: str
    scenario: str
    seed: SeedLearning
    first_figure: int


#: Chapters 3-6: subject, scenario, seed numbers, first figure.
LEARNING_CHAPTERS = {
    3: LearningChapter("linear plant, A unknown, B known", "harrier-known-b", CHAPTER_3, 2),
    4: LearningChapter("linear plant, A and B unknown", "harrier-unknown-ab", CHAPTER_4, 2),
    5: LearningChapter("Lipschitz nonlinear plant", "harrier-lipschitz", CHAPTER_5, 2),
    6: LearningChapter("rigid body with unknown inertia", "spacecraft", CHAPTER_6, 3),
}


def seed_stages(seed: SeedLearning) -> tuple[list[tuple[float, str]], float]:
    """The seed's stage changes ``(t, label)`` and the end of its last phase.

    Parameters
    ----------
    seed : SeedLearning
        What the seed reports of a run.
    """
    changes = [(0.0, "stabilize"), (float(seed.stabilize_end.value), "phase 1")]
    changes += [(float(e.value), f"phase {i + 2}") for i, e in enumerate(seed.phase_ends[:-1])]
    return changes, float(seed.phase_ends[-1].value)


def _poles(pairs) -> str:
    return ", ".join(f"{re:.4g}{im:+.4g}j" if im else f"{re:.4g}" for re, im in pairs)


def _phase(record: dict, index: int) -> dict:
    return next((p for p in record["optimize"] if p["phase"] == index), {})


def learning_chapter(number: int, ctx: Context) -> ChapterReport:
    """Run the scenario of chapter ``number`` (3-6) and lay out its figures and table.

    Parameters
    ----------
    number : int
        The seed's chapter, a key of :data:`LEARNING_CHAPTERS`.
    ctx : Context
        The report's settings and shared runs.
    """
    chapter = LEARNING_CHAPTERS[number]
    seed = chapter.seed
    result = ctx.run(chapter.scenario)
    record = result_to_dict(result)
    out = ctx.figure_dir(number)
    written = write_plots(result, out, max_points=MAX_POINTS)
    ours_changes = stage_changes(record["stages"])
    seed_changes, seed_end = seed_stages(seed)
    timeline = write_timeline(
        out / "timeline",
        [
            (f"seed (Sec. {seed.section})", seed_changes, seed_end),
            (f"ours ({chapter.scenario})", ours_changes, record["t_end"]),
        ],
        f"{chapter.scenario}: stages, the seed's and ours",
        marks=[(f"seed (Sec. {seed.section})", seed_end, "identify")],
    )
    fig = chapter.first_figure
    figures = [
        ctx.figure(timeline[0], [f"Fig. {number}.{fig}: timeline of the stages."]),
        ctx.figure(out / "states", [f"Fig. {number}.{fig + 1}: closed-loop response."]),
        ctx.figure(out / "inputs", [f"Fig. {number}.{fig + 2}: input history."]),
    ]
    for i, p in enumerate(record["optimize"]):
        number_text = (
            f"Fig. {number}.{fig + 3 + i}"
            if i < len(seed.P)
            else "No seed figure (a weight pair the controller added)"
        )
        figures.append(
            ctx.figure(
                out / f"P_error_phase{p['phase']}",
                [f"{number_text}: iteration history of P_k and K_k, weight pair {p['phase']}."],
            )
        )
    stems = {ctx.figure(path, []).stem for path in [*written, *timeline]}
    figures = [f for f in figures if f.stem in stems]
    return ChapterReport(
        number,
        chapter.title,
        intro=_intro(chapter, record),
        figures=figures,
        rows=_rows(seed, record, result),
        notes=_notes(seed, record),
        extra={
            "scenario": chapter.scenario,
            "outcome": record["outcome"],
            "t_end": record["t_end"],
            "stages": record["stages"],
        },
    )


def _intro(chapter: LearningChapter, record: dict) -> list:
    return [
        Paragraph(
            [
                "Made by ",
                Code(f"icf run {chapter.scenario}"),
                f" ({record['scenario']['description']}): outcome ",
                Code(record["outcome"]),
                f", {record['t_end']:g} s simulated at {record['sample_rate']:g} Hz.",
            ]
        )
    ]


def _rows(seed: SeedLearning, record: dict, result) -> list:
    stab = record.get("stabilize", {})
    rows = [
        compare("stabilize stage ends [s]", seed.stabilize_end, stab.get("t_end"), fmt=".2f"),
    ]
    for i, reported in enumerate(seed.phase_ends, 1):
        rows.append(
            compare(f"phase {i} ends [s]", reported, _phase(record, i).get("t_end"), fmt=".2f")
        )
    rows.append(compare("K̂(Ts), the stabilizing gain", seed.K0, stab.get("K")))
    for i, reported in enumerate(seed.P_star, 1):
        truth = _phase(record, i).get("P_star")
        rows.append(compare(f"P_{i}*, Riccati solution of pair {i}", reported, None, truth))
    for i, reported in enumerate(seed.P, 1):
        p = _phase(record, i)
        rows.append(
            compare(
                f"P_{i}, learned for pair {i}",
                reported,
                p.get("P"),
                p.get("P_star"),
                our_error=p.get("P_error"),
            )
        )
    truth_B = result.scenario.simulation.truth.B
    for i, reported in enumerate(seed.K, 1):
        p = _phase(record, i)
        K_star = None if "P_star" not in p else true_gain(truth_B, p["R"], np.array(p["P_star"]))
        rows.append(compare(f"K_{i}, learned for pair {i}", reported, p.get("K"), K_star))
    ident = record.get("identified", {})
    for key, name, reported in (("A", "Â", seed.A), ("B", "B̂", seed.B)):
        if reported is not None:
            rows.append(
                compare(
                    f"{name}, identified",
                    reported,
                    ident.get(key),
                    ident.get(f"{key}_true"),
                    our_error=ident.get(f"{key}_error"),
                )
            )
    if seed.J is not None:
        rows.append(
            compare(
                "Ĵ, identified inertia",
                seed.J,
                ident.get("J"),
                ident.get("J_true"),
                our_error=ident.get("J_error"),
            )
        )
    return rows


def _notes(seed: SeedLearning, record: dict) -> list:
    notes = []
    stab = record.get("stabilize")
    if stab is not None:
        K0, K_seed = np.array(stab["K"]), np.array(seed.K0.value)
        line = (
            "K̂(Ts) has no true value (MRAC's gain is one of many that stabilize): "
            f"‖ours − seed‖_F / ‖seed‖_F = "
            f"{np.linalg.norm(K0 - K_seed) / np.linalg.norm(K_seed):.2g}. True eigenvalues "
            f"of A − B K̂(Ts): {_poles(stab['true_closed_loop_eigenvalues'])}"
        )
        if seed.poles is not None:
            line += f"; the seed's (l. {seed.poles.line}): {_poles(seed.poles.value)}"
        notes.append([line + "."])
    ident = record.get("identified")
    if ident is not None and "validation" in ident:
        v = ident["validation"]
        verdict = "verified" if v["passed"] else "not verified"
        notes.append(
            [
                f"Validation on {v['n_windows']} fresh windows: misfit "
                f"{v['window_misfit']:.2e} ({verdict}); the seed has no such stage."
            ]
        )
    extra = [p for p in record["optimize"] if p["phase"] > len(seed.P)]
    for p in extra:
        notes.append(
            [
                f"Weight pair {p['phase']} was added by the controller (validation asked for "
                f"it): ‖P_{p['phase']} − P_{p['phase']}*‖_F = {p.get('P_error', float('nan')):.2e}."
            ]
        )
    return notes
