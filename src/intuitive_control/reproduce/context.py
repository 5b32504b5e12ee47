"""What every chapter of the report shares: its settings and runs (:class:`Context`), and what a
chapter hands back (:class:`ChapterReport`)."""

from __future__ import annotations

import shutil
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from ..config.scenario import load_scenario
from ..experiments.run import RunResult, run_scenario
from .comparison import Comparison
from .document import Figure

__all__ = ["MAX_POINTS", "ChapterReport", "Context"]

#: Samples per drawn history line (their envelope): small SVG files, no visible loss.
MAX_POINTS = 2000


@dataclass
class Context:
    """Settings and shared runs of one report.

    Parameters
    ----------
    out_dir : Path
        Where the report is written (``figures/ch<N>/`` below it).
    quick : bool
        Fewer sweep runs and a coarser reach grid.
    log : callable
        Receives one-line progress messages.
    """

    out_dir: Path
    quick: bool
    log: Callable[[str], None]
    _runs: dict[str, RunResult] = field(default_factory=dict, init=False, repr=False)

    def run(self, name: str) -> RunResult:
        """The run of a built-in scenario, made once per report (Ch. 7 reuses Ch. 4's).

        Parameters
        ----------
        name : str
            Built-in scenario name.
        """
        if name not in self._runs:
            self._runs[name] = run_scenario(load_scenario(name))
        return self._runs[name]

    def figure_dir(self, chapter: int) -> Path:
        """The empty folder of a chapter's figures (what an earlier report left is removed).

        Parameters
        ----------
        chapter : int
            The chapter's number.
        """
        folder = self.out_dir / "figures" / f"ch{chapter}"
        shutil.rmtree(folder, ignore_errors=True)
        folder.mkdir(parents=True)
        return folder

    def figure(self, path, caption) -> Figure:
        """A document figure of a written file (PNG or SVG) or its stem.

        Parameters
        ----------
        path : str or Path
            One of the figure's files, or its path without suffix.
        caption : sequence of str, Link or Code
            What it shows.
        """
        stem = Path(path).with_suffix("") if Path(path).suffix in (".png", ".svg") else Path(path)
        return Figure(stem.resolve().relative_to(self.out_dir.resolve()).as_posix(), caption)


@dataclass
class ChapterReport:
    """What a chapter of the report shows.

    Parameters
    ----------
    number : int
        The seed's chapter.
    title : str
        Its subject.
    intro : list
        Document blocks before the figures (what was run, its outcome).
    figures : list of Figure
        The chapter's figures, in the seed's order.
    rows : list of Comparison
        Every number the seed reports, beside ours and the truth.
    notes : list
        Further lines below the table (one text each).
    tables : list
        Further document tables (ours only).
    extra : dict
        Further numbers of the chapter for ``results.json``.
    skipped : str, optional
        Why the chapter was not computed (a missing extra).
    wall_seconds : float
        How long the chapter took.
    """

    number: int
    title: str
    intro: list = field(default_factory=list)
    figures: list[Figure] = field(default_factory=list)
    rows: list[Comparison] = field(default_factory=list)
    notes: list = field(default_factory=list)
    tables: list = field(default_factory=list)
    extra: dict = field(default_factory=dict)
    skipped: str | None = None
    wall_seconds: float = 0.0
