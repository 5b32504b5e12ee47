"""TOML files of the package (built-in scenarios and sweep specs) and of the user."""

from __future__ import annotations

import os
import tomllib
from importlib import resources
from pathlib import Path

from ..checks import ConfigError
from .limits import LIMITS

__all__ = ["builtin_names", "builtin_toml", "parse_toml", "read_toml"]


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
        size = path.stat().st_size
        if size > LIMITS.max_file_bytes:
            raise ConfigError(
                f"{path}: {size} bytes is larger than the {LIMITS.max_file_bytes} bytes a "
                f"{kind} file may have"
            )
        raw, source, parent = path.read_bytes(), str(path), path.parent
    else:
        names = builtin_toml(folder)
        if text_source not in names:
            raise ConfigError(
                f"unknown {kind} '{text_source}'; built-in: " + (", ".join(names) or "none")
            )
        res = resources.files("intuitive_control.config") / folder / f"{text_source}.toml"
        raw, source, parent = res.read_bytes(), text_source, None
    return parse_toml(raw, source), source, parent


def parse_toml(raw: bytes, source: str) -> dict:
    """Parse TOML bytes: UTF-8 text (a byte-order mark is allowed), nested at most
    ``LIMITS.max_depth`` deep.

    Parameters
    ----------
    raw : bytes
        The file's content.
    source : str
        Where it came from, prefixed to error messages.

    Raises
    ------
    ConfigError
        For text that is not UTF-8, not TOML, or nested too deeply.
    """
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        hint = " (it looks like UTF-16)" if raw[:2] in (b"\xff\xfe", b"\xfe\xff") else ""
        raise ConfigError(
            f"{source}: not UTF-8 text{hint}: byte {exc.start} is {raw[exc.start]:#04x}; "
            "save the file as UTF-8"
        ) from None
    text = text.removeprefix("\ufeff")
    depth = _bracket_depth(text)
    if depth > LIMITS.max_depth:
        raise ConfigError(
            f"{source}: arrays or tables nested {depth} deep; at most {LIMITS.max_depth}"
        )
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{source}: not valid TOML ({exc})") from None
    except RecursionError:
        raise ConfigError(f"{source}: arrays or tables nested too deeply") from None


def _bracket_depth(text: str) -> int:
    """Deepest nesting of ``[`` and ``{`` outside strings and comments (an upper bound for
    the depth of the parsed data, computed without parsing)."""
    depth = deepest = 0
    quote = None
    comment = False
    escaped = False
    for ch in text:
        if comment:
            comment = ch != "\n"
            continue
        if quote is not None:
            if escaped:
                escaped = False
            elif ch == "\\" and quote == '"':
                escaped = True
            elif ch == quote or (ch == "\n" and quote in ("'", '"')):
                quote = None
            continue
        if ch in "\"'":
            quote = ch
        elif ch == "#":
            comment = True
        elif ch in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif ch in "]}":
            depth = max(depth - 1, 0)
    return deepest
