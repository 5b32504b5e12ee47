"""The chapters of the report: which of the seed's results chapters there are, and what makes
each."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

from . import helicopter, reachability
from .context import ChapterReport, Context
from .learning import LEARNING_CHAPTERS, learning_chapter

__all__ = ["CHAPTERS", "ChapterSpec"]


@dataclass(frozen=True)
class ChapterSpec:
    """One chapter of the report.

    Parameters
    ----------
    number : int
        The seed's chapter.
    title : str
        Its subject.
    make : callable
        ``make(ctx) -> ChapterReport``: runs what the chapter needs and lays it out.
    """

    number: int
    title: str
    make: Callable[[Context], ChapterReport]


#: The seed's results chapters, 3 to 8.
CHAPTERS: dict[int, ChapterSpec] = {
    **{
        n: ChapterSpec(n, c.title, partial(learning_chapter, n))
        for n, c in LEARNING_CHAPTERS.items()
    },
    7: ChapterSpec(7, reachability.TITLE, reachability.reach_chapter),
    8: ChapterSpec(8, helicopter.TITLE, helicopter.helicopter_chapter),
}
