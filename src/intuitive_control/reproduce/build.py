"""The report itself: every chapter made, timed and written as ``index.md``, ``index.html`` and
``results.json`` into one folder, with the figures below it in ``figures/ch<N>/``."""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Iterable
from pathlib import Path

from ..checks import ConfigError
from ..experiments.record import plain
from .chapters import CHAPTERS
from .comparison import comparison_table
from .context import MAX_POINTS, ChapterReport, Context
from .differences import DIFFERENCES, doc_link, repository_root
from .document import (
    Bullets,
    Code,
    Document,
    Heading,
    Link,
    Paragraph,
    Table,
    html,
    markdown,
    plain_text,
)
from .helicopter import QUICK_RUNS, SWEEP
from .provenance import provenance
from .reachability import reach_settings

__all__ = ["TITLE", "build_report", "command_line"]

#: The report's title.
TITLE = "The dissertation's results, regenerated"


def command_line(out_dir, *, quick: bool, only: Iterable[int] | None) -> str:
    """The ``icf reproduce`` command that makes this report, as the report quotes it.

    ``--out`` is given relative to the repository when the report is written inside it, as
    typed when it was relative, and left out otherwise (a report names no folder of the
    machine that made it).

    Parameters
    ----------
    out_dir : str or Path
        Where the report is written.
    quick : bool
        Whether it is the quick report.
    only : iterable of int, optional
        The chapters, when not all.
    """
    words = ["icf", "reproduce"]
    if quick:
        words.append("--quick")
    if only:
        words += ["--only", *map(str, sorted(only))]
    root, out = repository_root(), Path(out_dir)
    if root is not None and out.resolve().is_relative_to(root):
        words += ["--out", out.resolve().relative_to(root).as_posix()]
    elif not out.is_absolute():
        words += ["--out", out.as_posix()]
    return " ".join(words)


def _settings(quick: bool, numbers: list[int]) -> dict:
    settings: dict = {"quick": quick, "chapters": numbers, "history_points": MAX_POINTS}
    if 7 in numbers:
        reach = reach_settings(quick)
        settings["reach_grid"] = reach.grid
        settings["reach_exact_samples"] = reach.exact_samples
    if 8 in numbers:
        from ..sweep import load_spec

        settings["sweep"] = SWEEP
        settings["sweep_runs_per_setting"] = QUICK_RUNS if quick else load_spec(SWEEP).runs
    return settings


def build_report(
    out_dir,
    *,
    quick: bool = False,
    only: Iterable[int] | None = None,
    log: Callable[[str], None] = print,
) -> dict:
    """Make the chapters, write the report and return its results.

    Parameters
    ----------
    out_dir : str or Path
        Folder of the report (created): ``index.md``, ``index.html``, ``results.json`` and
        ``figures/``. Each chapter's figure folder is emptied first.
    quick : bool
        Fewer sweep runs (one per setting) and a coarser reach grid.
    only : iterable of int, optional
        The chapters to make (3-8; all by default).
    log : callable
        Receives one line per chapter with its wall time, and the total.

    Returns
    -------
    dict
        What ``results.json`` holds: ``title``, ``command``, ``provenance``, ``wall_seconds``
        (per chapter and ``total``) and ``chapters`` (per chapter its ``title``, ``rows`` (every
        number of its table), ``figures``, ``notes``, ``differences``, ``extra``, ``skipped``).

    Raises
    ------
    ConfigError
        For a chapter that does not exist.
    """
    numbers = sorted(set(CHAPTERS if only is None else only))
    unknown = [n for n in numbers if n not in CHAPTERS]
    if unknown or not numbers:
        raise ConfigError(
            f"no chapter {unknown or numbers}: the report has chapters {sorted(CHAPTERS)}"
        )
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ctx = Context(out, quick, log)
    start = time.perf_counter()
    reports = []
    for n in numbers:
        t0 = time.perf_counter()
        report = CHAPTERS[n].make(ctx)
        report.wall_seconds = time.perf_counter() - t0
        log(f"chapter {n} ({CHAPTERS[n].title}): {report.wall_seconds:.1f} s")
        reports.append(report)
    total = time.perf_counter() - start
    results = {
        "title": TITLE,
        "command": command_line(out, quick=quick, only=only),
        "provenance": provenance(_settings(quick, numbers), out),
        "wall_seconds": {**{str(r.number): r.wall_seconds for r in reports}, "total": total},
        "chapters": {str(r.number): _chapter_results(r) for r in reports},
    }
    results = plain(results)
    doc = _document(reports, results, out)
    (out / "index.md").write_text(markdown(doc), encoding="utf-8")
    (out / "index.html").write_text(html(doc), encoding="utf-8")
    (out / "results.json").write_text(json.dumps(results, indent=1) + "\n", encoding="utf-8")
    log(f"total: {total:.1f} s")
    return results


def _chapter_results(report: ChapterReport) -> dict:
    return {
        "title": report.title,
        "skipped": report.skipped,
        "rows": [row.to_dict() for row in report.rows],
        "figures": [f.stem for f in report.figures],
        "notes": [plain_text(note) for note in report.notes],
        "differences": [
            {"text": d.text, "doc": d.doc, "section": d.section} for d in DIFFERENCES[report.number]
        ],
        "extra": report.extra,
        "wall_seconds": report.wall_seconds,
    }


def _heading(report: ChapterReport) -> Heading:
    return Heading(f"Chapter {report.number}: {report.title}")


def _reading_guide() -> list:
    return [
        Heading("How to read the tables"),
        Bullets(
            [
                [
                    "seed: the number as the seed prints it (4 decimals), with the line of the "
                    "seed's plain text (seed line)."
                ],
                [
                    "ours: this package's run; truth: the true plant's value (its matrices, the "
                    "Riccati solutions of the true plant computed with SciPy), never the seed's "
                    "printed P_i*, which its own rows show beside the truth."
                ],
                [
                    "‖seed − truth‖: the Frobenius error the seed states where it states one "
                    "(marked stated: its P_i errors), otherwise the error of its printed numbers, "
                    "which carries their rounding (up to 0.5e-4 per entry); ‖ours − truth‖ the "
                    "same for ours; ours / seed error below 1 means ours is closer to the truth."
                ],
                [
                    "Where the seed contradicts itself the table compares against the truth and "
                    "says so below it: Ch. 3's K̂(Ts) uses the opposite sign convention, Ch. 5's "
                    "printed P_1* is not the Riccati solution it claims, Ch. 6's text gives "
                    "Q = R = I while its P_N and K_N solve Q = 10 I, Ch. 7's bound on the rudder "
                    "has a typo. Stage times have no truth; they show how long each stage ran."
                ],
            ]
        ),
    ]


def _document(reports: list[ChapterReport], results: dict, out: Path) -> Document:
    prov = results["provenance"]
    state = {True: " (with uncommitted changes)", False: "", None: ""}[prov["uncommitted_changes"]]
    blocks: list = [
        Paragraph(
            [
                "The figures and tables of the results chapters (3 to 8) of the 2015 "
                "dissertation Aspects of Intuitive Control Framework: Stabilize, Optimize, and "
                "Identify (the seed), regenerated by this package, with every number the seed "
                "reports beside ours and the truth.",
            ]
        ),
        Paragraph(
            [
                "Made with ",
                Code(results["command"]),
                f" at commit {prov['commit']}{state} on {prov['date']} on "
                f"{prov['machine']['platform']} ({prov['machine']['cpu_count']} CPUs), in "
                f"{results['wall_seconds']['total']:.0f} s; details under Provenance.",
            ]
        ),
        Bullets(
            [[Link(_heading(r).text, "#" + _heading(r).anchor)] for r in reports]
            + [[Link("Provenance", "#provenance")]]
        ),
        *_reading_guide(),
    ]
    for r in reports:
        blocks.append(_heading(r))
        if r.skipped:
            blocks.append(Paragraph([f"Skipped: {r.skipped}"]))
        blocks += r.intro
        if r.figures:
            blocks += [Heading(f"Figures of Chapter {r.number}", 3), *r.figures]
        if r.rows:
            blocks += [Heading(f"Numbers of Chapter {r.number}", 3), comparison_table(r.rows)]
        if r.notes:
            blocks.append(Bullets(r.notes))
        blocks += r.tables
        blocks += [
            Heading(f"Where Chapter {r.number} differs from the seed on purpose", 3),
            Bullets([[d.text, " (", doc_link(d, out), ")"] for d in DIFFERENCES[r.number]]),
        ]
    blocks += _provenance_blocks(reports, results)
    return Document(TITLE, blocks)


def _provenance_blocks(reports: list[ChapterReport], results: dict) -> list:
    prov = results["provenance"]
    machine = prov["machine"]
    settings = prov["settings"]
    rows = [
        ("command", results["command"]),
        ("commit", prov["commit"]),
        (
            "uncommitted changes",
            {True: "yes", False: "no", None: "unknown"}[prov["uncommitted_changes"]],
        ),
        ("date", prov["date"]),
        *((f"setting: {k}", json.dumps(v)) for k, v in settings.items()),
        ("platform", machine["platform"]),
        ("machine", machine["machine"]),
        ("CPUs", str(machine["cpu_count"])),
        *((f"version: {k}", v) for k, v in machine["versions"].items()),
    ]
    times = [(f"Chapter {r.number}: {r.title}", f"{r.wall_seconds:.1f}") for r in reports] + [
        ("total", f"{results['wall_seconds']['total']:.1f}")
    ]
    return [
        Heading("Provenance"),
        Table(("item", "value"), rows, name="provenance"),
        Table(("chapter", "wall time [s]"), times, name="wall-times"),
    ]
