"""The reference tables of ``docs/scenarios.md``, written from the schema."""

from __future__ import annotations

from ..limits import LIMITS
from . import SCHEMA

__all__ = ["schema_markdown"]


def schema_markdown() -> str:
    """The reference tables of ``docs/scenarios.md``, generated from
    :data:`~intuitive_control.config.schema.SCHEMA`."""
    lines = []
    for name, fields in SCHEMA.items():
        title = "top level" if name == "top level" else f"[{name}]"
        if name in ("weights", "change"):  # arrays of tables
            title = f"[[{name}]]"
        lines += [
            f"### `{title}`",
            "",
            "| key | type | default | meaning |",
            "| --- | --- | --- | --- |",
        ]
        for key, f in fields.items():
            lines.append(f"| `{key}` | {f.range_text()} | {f.default} | {f.doc} |")
        lines.append("")
    limits = LIMITS
    lines += [
        "### Limits",
        "",
        "| limit | value |",
        "| --- | --- |",
        f"| states n | {limits.max_states} |",
        f"| inputs m | {limits.max_inputs} |",
        f"| samples of one run | {limits.max_samples:g} |",
        f"| memory of one run's time series | {limits.max_series_bytes / 1024**3:g} GiB |",
        f"| excitation sines, all channels | {limits.max_sines} |",
        f"| file size | {limits.max_file_bytes // 1024} KiB |",
        f"| nesting depth | {limits.max_depth} |",
        f"| magnitude of a matrix or vector entry | {limits.max_entry:g} |",
        "",
    ]
    return "\n".join(lines)
