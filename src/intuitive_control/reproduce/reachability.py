"""Chapter 7 of the report: reach tubes of the known and the identified Harrier (Figs. 7.1-7.2).

The identified model is the one Ch. 4's run identifies (``harrier-unknown-ab``); both tubes
come from :func:`~intuitive_control.reach.compare_models`, as ``icf reach`` computes them, with
the seed's settings (unit ball, 0.3 s, ``|delta_a| <= 0.5``, ``|delta_r| <= 5``). The seed's
own printed Ch. 4 model is evaluated with the exact tube volume. Without the ``reach`` extra
the chapter is skipped with a note.
"""

from __future__ import annotations

from ..checks import ConfigError
from .comparison import compare
from .context import ChapterReport, Context
from .document import Code, Paragraph
from .seed import CHAPTER_4, CHAPTER_7

__all__ = ["SCENARIO", "reach_chapter", "reach_settings"]

#: The run whose identified model the tubes compare (Ch. 4).
SCENARIO = "harrier-unknown-ab"
#: The chapter's subject.
TITLE = "reachable sets of the known and the identified model"
#: Resolution of the PNG files of the tubes.
DPI = 110


def reach_settings(quick: bool):
    """The seed's reach settings: the default grid, or the coarse one with ``quick``.

    Parameters
    ----------
    quick : bool
        Use :meth:`~intuitive_control.reach.ReachSettings.quick` (budget ``17**4``).
    """
    from ..reach import ReachSettings

    return ReachSettings.quick() if quick else ReachSettings()


def reach_chapter(ctx: Context) -> ChapterReport:
    """Compute the tubes of the true and the identified Harrier and lay out the chapter.

    Parameters
    ----------
    ctx : Context
        The report's settings and shared runs.
    """
    from ..reach import ExactReach, compare_models, plot_reach, volume_difference_percent

    settings = reach_settings(ctx.quick)
    result = ctx.run(SCENARIO)
    ident = result.controller.identification
    if ident is None:
        raise ConfigError(f"{SCENARIO} identified no model; there is no tube to compare")
    truth, names = result.scenario.simulation.truth, result.scenario.spec.names
    labels = [names.state_label(i) for i in range(names.n_states)]
    out = ctx.figure_dir(7)
    try:
        tubes = compare_models(
            truth.A, truth.B, ident.A, ident.B, settings=settings, state_names=labels
        )
        written = plot_reach(tubes, out, dpi=DPI, overlay=True)
    except ImportError as exc:
        return ChapterReport(7, TITLE, skipped=str(exc))
    seed_model = ExactReach.from_settings(CHAPTER_4.A.value, CHAPTER_4.B.value, settings)
    seed_volume, seed_se = seed_model.volume(
        samples=settings.exact_samples, replicates=settings.exact_replicates, seed=settings.seed
    )
    seed_difference = volume_difference_percent(seed_volume, tubes["exact_volume_true"])
    shape = "x".join(str(k) for k in tubes["grid"]["shape"])
    intro = [
        Paragraph(
            [
                "Made as ",
                Code(f"icf reach {SCENARIO}"),
                f" makes it: the model identified in Ch. 4 against the true one, horizon "
                f"{settings.horizon:g} s, a unit ball of initial states, inputs in "
                f"[{settings.u_lo[0]:g}, {settings.u_hi[0]:g}] x "
                f"[{settings.u_lo[1]:g}, {settings.u_hi[1]:g}] deg (the seed's, l. "
                f"{CHAPTER_7.settings_line}); Hamilton-Jacobi grid {shape}.",
            ]
        )
    ]
    figures = [
        ctx.figure(
            written[0],
            [
                "Figs. 7.1 and 7.2 in one view: the reach tube projected on (v, p, r), the known "
                "model's (solid) and the identified model's (wire frame)."
            ],
        ),
        ctx.figure(
            written[2],
            [
                "The tubes sliced through the centre of the initial set: Hamilton-Jacobi "
                "boundaries of both models and the exact boundary of the true tube."
            ],
        ),
    ]
    rows = [
        compare(
            "tube volume, identified against known model [%]",
            CHAPTER_7.volume_difference_percent,
            tubes["volume_difference_percent"],
            0.0,
            fmt=".3g",
        )
    ]
    notes = [
        [
            f"The same with exact tube volumes: {tubes['exact_volume_difference_percent']:.3g} %"
            f" (exact volume of the known model's tube: {tubes['exact_volume_true']:.5g} ± "
            f"{tubes['exact_volume_true_stderr']:.2g})."
        ],
        [
            f"The seed's own identified model (Sec. 4.6, l. {CHAPTER_4.A.line} and "
            f"{CHAPTER_4.B.line}, as printed): {seed_difference:.2g} % from the known model's "
            f"tube in exact volume (each exact volume has a Monte Carlo standard error of about "
            f"{100 * seed_se / seed_volume:.2g} %)."
        ],
        [
            f"The Hamilton-Jacobi tube of the known model is {tubes['hj_error_percent']:.2g} % "
            "from the exact one; the difference of two tubes on one grid is far more precise, "
            "since the grid's error is nearly the same in both."
        ],
    ]
    extra = {
        key: tubes[key]
        for key in (
            "volume_true",
            "volume_identified",
            "volume_difference_percent",
            "exact_volume_true",
            "exact_volume_true_stderr",
            "exact_volume_identified",
            "exact_volume_difference_percent",
            "hj_error_percent",
            "grid",
            "settings",
            "timings",
        )
    }
    extra["seed_model_exact_volume"] = seed_volume
    extra["seed_model_exact_volume_stderr"] = seed_se
    extra["seed_model_exact_volume_difference_percent"] = seed_difference
    return ChapterReport(7, TITLE, intro, figures, rows, notes, extra=extra)
