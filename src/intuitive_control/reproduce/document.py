"""A small document model written as Markdown (for a repository) and as one self-contained HTML
page (its style inline, its figures relative files beside it).

A :class:`Document` is a title and a sequence of blocks: :class:`Heading`,
:class:`Paragraph`, :class:`Bullets`, :class:`Table` (cells are text or a :class:`Matrix`)
and :class:`Figure` (a PNG and an SVG of one stem). Text is a sequence of plain strings,
:class:`Link` and :class:`Code` pieces. :func:`markdown` and :func:`html` write the same
content; headings get the anchors GitHub gives them (:func:`slug`), so that links into the
Markdown of the repository's docs resolve there and in the HTML page alike.
"""

from __future__ import annotations

import html as _html
import re
from collections.abc import Sequence
from dataclasses import dataclass

__all__ = [
    "Bullets",
    "Code",
    "Document",
    "Figure",
    "Heading",
    "Link",
    "Matrix",
    "Paragraph",
    "Table",
    "html",
    "markdown",
    "plain_text",
    "slug",
]


@dataclass(frozen=True)
class Link:
    """A link; without ``href`` its text alone.

    Parameters
    ----------
    text : str
        What the reader sees.
    href : str, optional
        Where it points (relative to the document).
    """

    text: str
    href: str | None = None


@dataclass(frozen=True)
class Code:
    """Literal text (a command, a file name).

    Parameters
    ----------
    text : str
        The literal.
    """

    text: str


Text = Sequence["str | Link | Code"]


@dataclass(frozen=True)
class Heading:
    """A section heading.

    Parameters
    ----------
    text : str
        The heading.
    level : int
        1 for the title, 2 for a chapter, 3 below.
    """

    text: str
    level: int = 2

    @property
    def anchor(self) -> str:
        """The heading's anchor (:func:`slug` of its text)."""
        return slug(self.text)


@dataclass(frozen=True)
class Paragraph:
    """A paragraph.

    Parameters
    ----------
    text : sequence of str, Link or Code
        Its pieces, in order.
    """

    text: Text


@dataclass(frozen=True)
class Bullets:
    """A bulleted list.

    Parameters
    ----------
    items : sequence of text
        One sequence of pieces per item.
    """

    items: Sequence[Text]


@dataclass(frozen=True)
class Matrix:
    """A matrix in a table cell, its entries already formatted.

    Parameters
    ----------
    rows : tuple of tuple of str
        The entries, row by row.
    """

    rows: tuple[tuple[str, ...], ...]


@dataclass(frozen=True)
class Table:
    """A table with a header row.

    Parameters
    ----------
    header : tuple of str
        Column titles.
    rows : sequence of tuple
        One tuple per row, each cell a string or a :class:`Matrix`.
    name : str
        What kind of table it is (the HTML ``class``; tests find tables by it).
    """

    header: tuple[str, ...]
    rows: Sequence[tuple]
    name: str = "table"


@dataclass(frozen=True)
class Figure:
    """A figure written as ``stem.png`` and ``stem.svg``.

    Parameters
    ----------
    stem : str
        Path of the files without suffix, relative to the document, with ``/``.
    caption : sequence of str, Link or Code
        What it shows.
    """

    stem: str
    caption: Text


@dataclass(frozen=True)
class Document:
    """A title and its blocks.

    Parameters
    ----------
    title : str
        The title (the page's ``<title>`` and its first heading).
    blocks : sequence
        :class:`Heading`, :class:`Paragraph`, :class:`Bullets`, :class:`Table` and
        :class:`Figure` objects, in order.
    """

    title: str
    blocks: Sequence


def slug(text: str) -> str:
    """The anchor GitHub gives a heading: lower case, punctuation dropped, spaces to hyphens.

    Parameters
    ----------
    text : str
        The heading's text (Markdown markup such as backticks is dropped with the rest).
    """
    kept = re.sub(r"[^\w\- ]", "", text.strip().lower())
    return kept.replace(" ", "-")


# -- Markdown ------------------------------------------------------------------------------


def _md_text(parts: Text) -> str:
    out = []
    for part in parts:
        if isinstance(part, Link):
            out.append(f"[{part.text}]({part.href})" if part.href else part.text)
        elif isinstance(part, Code):
            out.append(f"`{part.text}`")
        else:
            out.append(str(part))
    return "".join(out)


def _md_cell(cell) -> str:
    if isinstance(cell, Matrix):
        return "<br>".join("[" + ", ".join(row) + "]" for row in cell.rows)
    return str(cell).replace("|", "\\|")


def markdown(doc: Document) -> str:
    """The document as GitHub-flavoured Markdown.

    Parameters
    ----------
    doc : Document
        What to write.
    """
    lines = [f"# {doc.title}", ""]
    for block in doc.blocks:
        if isinstance(block, Heading):
            lines += ["#" * block.level + " " + block.text, ""]
        elif isinstance(block, Paragraph):
            lines += [_md_text(block.text), ""]
        elif isinstance(block, Bullets):
            lines += [f"* {_md_text(item)}" for item in block.items] + [""]
        elif isinstance(block, Table):
            lines.append("| " + " | ".join(block.header) + " |")
            lines.append("|" + " --- |" * len(block.header))
            lines += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in block.rows]
            lines.append("")
        elif isinstance(block, Figure):
            caption = _md_text(block.caption)
            lines += [
                f"![{_alt(block.caption)}]({block.stem}.png)",
                "",
                f"{caption} ([SVG]({block.stem}.svg), [PNG]({block.stem}.png))",
                "",
            ]
        else:
            raise TypeError(f"not a block: {type(block).__name__}")
    return "\n".join(lines).rstrip() + "\n"


def plain_text(parts: Text) -> str:
    """The text of its pieces without links or markup.

    Parameters
    ----------
    parts : sequence of str, Link or Code
        The pieces.
    """
    return "".join(p.text if isinstance(p, Link | Code) else str(p) for p in parts)


def _alt(parts: Text) -> str:
    return plain_text(parts).replace("[", "(").replace("]", ")")


# -- HTML ----------------------------------------------------------------------------------

#: The page's style: one column, readable type, compact tables, matrices as small grids.
_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; line-height: 1.45;
  max-width: 72rem; margin: 2rem auto; padding: 0 1rem; color: #1b1b1b; }
h1 { font-size: 1.7rem; } h2 { font-size: 1.35rem; margin-top: 2.2rem;
  border-bottom: 1px solid #ddd; } h3 { font-size: 1.1rem; }
code { background: #f3f3f3; padding: 0 .2em; border-radius: 3px; }
table { border-collapse: collapse; margin: .8rem 0; font-size: .85rem; }
th, td { border: 1px solid #ccc; padding: .25rem .45rem; vertical-align: top; text-align: left; }
th { background: #f5f5f5; }
table.matrix { margin: 0; font-size: .8rem; font-variant-numeric: tabular-nums; }
table.matrix td { border: none; padding: 0 .3rem; text-align: right; }
figure { margin: 1.2rem 0; } figure img { max-width: 100%; height: auto; }
figcaption { font-size: .9rem; color: #333; }
"""


def _h(text: str) -> str:
    return _html.escape(text, quote=True)


def _html_text(parts: Text) -> str:
    out = []
    for part in parts:
        if isinstance(part, Link):
            out.append(
                f'<a href="{_h(part.href)}">{_h(part.text)}</a>' if part.href else _h(part.text)
            )
        elif isinstance(part, Code):
            out.append(f"<code>{_h(part.text)}</code>")
        else:
            out.append(_h(str(part)))
    return "".join(out)


def _html_cell(cell) -> str:
    if isinstance(cell, Matrix):
        rows = "".join(
            "<tr>" + "".join(f"<td>{_h(v)}</td>" for v in row) + "</tr>" for row in cell.rows
        )
        return f'<table class="matrix">{rows}</table>'
    return _h(str(cell))


def html(doc: Document) -> str:
    """The document as one HTML page (style inline, figures referenced relatively).

    Parameters
    ----------
    doc : Document
        What to write.
    """
    body = [f"<h1>{_h(doc.title)}</h1>"]
    for block in doc.blocks:
        if isinstance(block, Heading):
            level = block.level
            body.append(f'<h{level} id="{_h(block.anchor)}">{_h(block.text)}</h{level}>')
        elif isinstance(block, Paragraph):
            body.append(f"<p>{_html_text(block.text)}</p>")
        elif isinstance(block, Bullets):
            items = "".join(f"<li>{_html_text(item)}</li>" for item in block.items)
            body.append(f"<ul>{items}</ul>")
        elif isinstance(block, Table):
            head = "".join(f"<th>{_h(c)}</th>" for c in block.header)
            rows = "".join(
                "<tr>" + "".join(f"<td>{_html_cell(c)}</td>" for c in row) + "</tr>"
                for row in block.rows
            )
            body.append(
                f'<table class="{_h(block.name)}"><thead><tr>{head}</tr></thead>'
                f"<tbody>{rows}</tbody></table>"
            )
        elif isinstance(block, Figure):
            svg, png = _h(block.stem + ".svg"), _h(block.stem + ".png")
            body.append(
                f'<figure><a href="{svg}"><img src="{svg}" alt="{_h(_alt(block.caption))}">'
                f"</a><figcaption>{_html_text(block.caption)} "
                f'(<a href="{svg}">SVG</a>, <a href="{png}">PNG</a>)</figcaption></figure>'
            )
        else:
            raise TypeError(f"not a block: {type(block).__name__}")
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
        f"<title>{_h(doc.title)}</title>\n<style>{_CSS}</style>\n</head>\n<body>\n"
        + "\n".join(body)
        + "\n</body>\n</html>\n"
    )
