"""The seed dissertation's results, regenerated: ``icf reproduce``.

One command remakes the results part of the dissertation (Chs. 3-8) as a self-contained
report, ``DIR/index.html`` and ``DIR/index.md`` with the figures below them and every number
of the tables in ``DIR/results.json``. Per chapter it shows the seed's figures made from this
package's runs and a table of every number the seed reports, beside ours, the truth and the
ratio of the errors, and one line per deliberate difference with a link to the docs.

Modules, one per concept: :mod:`~.seed` (the seed's numbers of Chs. 3-7, each with its line)
and :mod:`~.seed_helicopter` (those of Ch. 8), :mod:`~.comparison` (a table row: seed, ours,
truth, errors), :mod:`~.document` (Markdown and HTML), :mod:`~.differences` (what differs on
purpose, and where the docs explain it), :mod:`~.provenance` (commit, settings, machine),
:mod:`~.figures` (the stage timeline), :mod:`~.context` (what the chapters share),
:mod:`~.learning` (Chs. 3-6), :mod:`~.reachability` (Ch. 7), :mod:`~.helicopter` (Ch. 8),
:mod:`~.chapters` (the registry) and :mod:`~.build` (the report).
"""

from .build import TITLE, build_report, command_line
from .chapters import CHAPTERS, ChapterSpec

__all__ = ["CHAPTERS", "TITLE", "ChapterSpec", "build_report", "command_line"]
