"""TOML files of the package (built-in scenarios and sweep specs) and of the user."""

from __future__ import annotations

import os
import tomllib
from importlib import resources
from pathlib import Path

from ..checks import ConfigError

__all__ = ["builtin_names", "builtin_toml", "read_toml"]


def builtin_toml(folder: str) -> list[str]:
    """Names of the TOML files shipped in the package folder ``folder`` (without ``.toml``).

    Parameters
    ----------
    folder : str
        ``"scenarios"`` or ``"sweeps"``.
    """
    root = resources.files("intuitive_control.config") / folder
    if not root.is_dir():
        return []
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".toml"))


def builtin_names() -> list[str]:
    """Names of the scenarios shipped with the package."""
    return builtin_toml("scenarios")


def read_toml(
    name_or_path: str, folder: str, kind: str, *, base_dir: Path | None = None
) -> tuple[dict, str, Path | None]:
    """Parse a built-in TOML file of ``folder`` by name, or a TOML file by path.

    Parameters
    ----------
    name_or_path : str
        A built-in name, or a path (anything ending in ``.toml``, containing a path separator,
        or naming an existing file).
    folder : str
        Package folder of the built-ins (``"scenarios"``, ``"sweeps"``).
    kind : str
        What the file is, for error messages (``"scenario"``, ``"sweep spec"``).
    base_dir : Path, optional
        Folder that relative paths are taken from.

    Returns
    -------
    tuple
        ``(data, source, folder_of_the_file)``; the folder is ``None`` for a built-in.

    Raises
    ------
    ConfigError
        For an unknown name, a missing file, or text that is not TOML.
    """
    text_source = str(name_or_path)
    path = Path(text_source)
    if path.suffix == ".toml" or "/" in text_source or os.sep in text_source or path.exists():
        if not path.is_absolute() and base_dir is not None:
            path = base_dir / path
        if not path.is_file():
            raise ConfigError(f"{kind} file not found: {path}")
        text, source, parent = path.read_text(encoding="utf-8"), str(path), path.parent
    else:
        names = builtin_toml(folder)
        if text_source not in names:
            raise ConfigError(
                f"unknown {kind} '{text_source}'; built-in: " + (", ".join(names) or "none")
            )
        res = resources.files("intuitive_control.config") / folder / f"{text_source}.toml"
        text, source, parent = res.read_text(encoding="utf-8"), text_source, None
    try:
        return tomllib.loads(text), source, parent
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{source}: not valid TOML ({exc})") from None
