"""``icf reproduce``: the seed dissertation's figures and tables, regenerated beside its
numbers."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..reproduce import CHAPTERS, build_report

__all__ = ["add_reproduce_parser"]


def _cmd_reproduce(args) -> int:
    out = Path(args.out)
    build_report(out, quick=args.quick, only=args.only, log=lambda line: print(line, flush=True))
    for name in ("index.html", "index.md", "results.json"):
        print(f"wrote {out / name}")
    return 0


def add_reproduce_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``icf reproduce`` on the ``subparsers`` of the ``icf`` parser.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        What ``ArgumentParser.add_subparsers()`` returned.

    Returns
    -------
    argparse.ArgumentParser
        The ``reproduce`` subparser (its ``func`` default writes the report).
    """
    p = subparsers.add_parser(
        "reproduce",
        help="regenerate the dissertation's figures and tables beside the seed's numbers",
        description="Run every experiment of the seed's results chapters (3-8) and write a "
        "self-contained report: DIR/index.html, the same as DIR/index.md, the figures (PNG "
        "and SVG) under DIR/figures and every number of the tables in DIR/results.json. "
        "Each chapter's wall time is printed as it finishes, and the total at the end.",
    )
    p.add_argument(
        "--out", metavar="DIR", default="reproduce", help="report folder (default: reproduce)"
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="one sweep run per setting and a coarser reach grid (minutes, not tens of them)",
    )
    p.add_argument(
        "--only",
        type=int,
        nargs="+",
        choices=sorted(CHAPTERS),
        metavar="CHAPTER",
        help=f"make only these chapters ({', '.join(map(str, sorted(CHAPTERS)))})",
    )
    p.set_defaults(func=_cmd_reproduce)
    return p
