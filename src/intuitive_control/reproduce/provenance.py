"""Where a report comes from: the commit, the machine and the versions it was made with.

Two reports can be compared only when one knows what made each. :func:`provenance` records
the commit (``git rev-parse HEAD`` of the checkout this package runs from, with a flag for
uncommitted changes; ``"unknown"`` without git or outside a checkout), the date, the platform,
the processor count and the versions of Python and the numerical libraries. It names no
file-system path.
"""

from __future__ import annotations

import datetime
import os
import platform
import subprocess
from importlib import metadata
from pathlib import Path

from .. import __version__

__all__ = ["LIBRARIES", "commit", "machine", "provenance"]

#: Distributions whose versions a report states (those not installed are left out).
LIBRARIES = ("numpy", "scipy", "matplotlib", "jax", "hj-reachability", "scikit-image")


def _git(args: list[str], where: Path) -> str | None:
    try:
        done = subprocess.run(
            ["git", *args], cwd=where, capture_output=True, text=True, timeout=20, check=True
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout


def commit(out_dir=None) -> dict:
    """The commit of the checkout this package runs from.

    Parameters
    ----------
    out_dir : str or Path, optional
        Where the report goes: changes under it (the report being remade) do not count as
        uncommitted changes of the code.

    Returns
    -------
    dict
        ``commit`` (the full hash, or ``"unknown"``) and ``uncommitted_changes`` (whether
        tracked or new files other than the report's differ from the commit; ``None`` when the
        commit is unknown).
    """
    here = Path(__file__).resolve().parent
    head = _git(["rev-parse", "HEAD"], here)
    top = _git(["rev-parse", "--show-toplevel"], here)
    if head is None or top is None:
        return {"commit": "unknown", "uncommitted_changes": None}
    root = Path(top.strip()).resolve()
    status = _git(["status", "--porcelain", "--untracked-files=all"], root) or ""
    skip = None
    if out_dir is not None and Path(out_dir).resolve().is_relative_to(root):
        skip = Path(out_dir).resolve().relative_to(root).as_posix().rstrip("/") + "/"
    changed = [
        line[3:].strip('"')
        for line in status.splitlines()
        if line.strip() and not (skip and line[3:].strip('"').startswith(skip))
    ]
    return {"commit": head.strip(), "uncommitted_changes": bool(changed)}


def machine() -> dict:
    """The platform, processor count and versions of Python and the numerical libraries."""
    versions = {"python": platform.python_version(), "intuitive-control": __version__}
    for name in LIBRARIES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            continue
    return {
        "platform": platform.platform(),
        "machine": platform.machine(),
        "cpu_count": os.cpu_count(),
        "python_implementation": platform.python_implementation(),
        "versions": versions,
    }


def provenance(settings: dict, out_dir=None) -> dict:
    """Commit, date, settings and machine of a report.

    Parameters
    ----------
    settings : dict
        What the report was made with (quick or full, chapters, runs, grids).
    out_dir : str or Path, optional
        Where the report goes (see :func:`commit`).
    """
    return {
        **commit(out_dir),
        "date": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "settings": settings,
        "machine": machine(),
    }
