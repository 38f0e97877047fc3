"""Generic report writer: the same sections written as Markdown and as self-contained HTML.

A report is a title and a sequence of :class:`ReportSection` (text, :class:`Table` and figure
files). :func:`write_report` writes ``report.md`` with relative image links and ``report.html``
with the images embedded as base64, plain CSS and no external resources, so it opens offline
and can be mailed as one file. The HTML is built directly from the section objects, not by
converting the Markdown; only the section text (``text_md``) is Markdown, and it is rendered
with a small subset (see :func:`markdown_to_html`).

Only the standard library is used.
"""

from __future__ import annotations

import base64
import html
import math
import numbers
import os
import re
import secrets
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import quote

from swarmpc.errors import SwarmpcError

__all__ = ["ReportSection", "Table", "format_cell", "markdown_to_html", "write_report"]

_MIME = {".png": "image/png", ".jpg": "image/jpeg", ".jpeg": "image/jpeg", ".gif": "image/gif",
         ".svg": "image/svg+xml"}  # fmt: skip

_CSS = """
body { font-family: -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; line-height: 1.5;
       color: #222; margin: 0; background: #fafafa; }
main { max-width: 1100px; margin: 0 auto; padding: 1.5rem 2rem 4rem; background: #fff; }
h1 { border-bottom: 2px solid #ddd; padding-bottom: .3rem; }
h2 { margin-top: 2.5rem; border-bottom: 1px solid #eee; padding-bottom: .2rem; }
nav ol { columns: 2; }
.table-wrap { overflow-x: auto; max-width: 100%; margin: 1rem 0; }
table { border-collapse: collapse; font-size: .92rem; }
.table-wrap table { margin: 0; font-size: .86rem; }
caption { caption-side: top; text-align: left; font-weight: 600; padding-bottom: .3rem; }
th, td { border: 1px solid #ccc; padding: .25rem .6rem; vertical-align: top; }
th { background: #f0f0f0; text-align: left; max-width: 10rem; overflow-wrap: break-word; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
tbody tr:nth-child(even) { background: #f8f8f8; }
figure { margin: 1.2rem 0; }
figure img { max-width: 100%; height: auto; border: 1px solid #eee; }
figcaption { font-size: .9rem; color: #555; }
code { background: #f3f3f3; padding: 0 .2rem; border-radius: 3px; }
pre { background: #f3f3f3; padding: .6rem; overflow-x: auto; }
""".strip()


def format_cell(value: object) -> str:
    """Text of a table cell: ``None``/NaN → ``—``, reals to 4 significant digits.

    Integers (also NumPy ones) are shown in full; strings as they are.
    """
    if value is None:
        return "—"
    if isinstance(value, _bool_types()):
        return "yes" if value else "no"
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        number = float(value)
        if math.isnan(number):
            return "—"
        if math.isinf(number):
            return "∞" if number > 0 else "−∞"
        if number != 0 and not 1e-3 <= abs(number) < 1e6:
            return f"{number:.3e}"
        return f"{number:.4g}"
    return str(value)


def _bool_types() -> tuple[type, ...]:
    """:class:`bool` and, when NumPy is loaded, its boolean scalar (no import of NumPy here)."""
    numpy = sys.modules.get("numpy")
    return (bool, numpy.bool_) if numpy is not None else (bool,)


def _is_number(value: object) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, _bool_types())


@dataclass(frozen=True)
class Table:
    """A titled table.

    Parameters
    ----------
    title
        Caption shown above the table.
    headers
        Column headers ``(C,)``.
    rows
        Rows of ``C`` cells each; cells are formatted with :func:`format_cell`.
    note
        Optional Markdown text shown under the table.
    """

    title: str
    headers: tuple[str, ...]
    rows: tuple[tuple[object, ...], ...]
    note: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "headers", tuple(str(h) for h in self.headers))
        object.__setattr__(self, "rows", tuple(tuple(row) for row in self.rows))
        for index, row in enumerate(self.rows):
            if len(row) != len(self.headers):
                raise ValueError(
                    f"table {self.title!r}: row {index} has {len(row)} cells, "
                    f"expected {len(self.headers)} (one per header)"
                )


@dataclass(frozen=True)
class ReportSection:
    """One section of a report.

    Parameters
    ----------
    title
        Section heading.
    text_md
        Markdown text (the subset of :func:`markdown_to_html`), shown first.
    tables
        Tables, after the text.
    figures
        Image files, after the tables (relative paths are taken from the working directory).
    captions
        Caption of each figure; missing ones are made from the file name.
    """

    title: str
    text_md: str = ""
    tables: tuple[Table, ...] = ()
    figures: tuple[Path, ...] = ()
    captions: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        object.__setattr__(self, "tables", tuple(self.tables))
        object.__setattr__(self, "figures", tuple(Path(f) for f in self.figures))
        object.__setattr__(self, "captions", tuple(self.captions))
        if len(self.captions) > len(self.figures):
            raise ValueError(f"section {self.title!r}: more captions than figures")

    def caption(self, index: int) -> str:
        """Caption of figure ``index``."""
        if index < len(self.captions) and self.captions[index]:
            return self.captions[index]
        stem = self.figures[index].stem.replace("_", " ").replace("-", " ")
        return stem[:1].upper() + stem[1:]


def write_report(
    out_dir: str | Path, title: str, sections: Sequence[ReportSection], intro_md: str = ""
) -> tuple[Path, Path]:
    """Write ``report.md`` and ``report.html`` into ``out_dir``.

    Parameters
    ----------
    out_dir
        Folder to write into (created if needed).
    title
        Report title.
    sections
        Sections in order.
    intro_md
        Markdown text under the title.

    Returns
    -------
    tuple of Path
        ``(markdown_path, html_path)``.

    Raises
    ------
    SwarmpcError
        If a figure file does not exist.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for section in sections:
        for figure in section.figures:
            if not figure.is_file():
                raise SwarmpcError(f"report section {section.title!r}: figure {figure} not found")
    md_path = write_text_atomic(out / "report.md", _markdown(out, title, sections, intro_md))
    html_path = write_text_atomic(out / "report.html", _html(title, sections, intro_md))
    return md_path, html_path


def write_text_atomic(path: Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically: a temporary sibling, then a rename."""
    temporary = path.with_name(f".{path.stem}.{secrets.token_hex(4)}.tmp{path.suffix}")
    try:
        temporary.write_text(text, encoding="utf-8")
        os.replace(temporary, path)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    return path


# ---- Markdown -----------------------------------------------------------------------------


def _md_cell(text: str) -> str:
    return text.replace("\\", "\\\\").replace("|", "\\|").replace("\n", "<br>")


def _md_table(table: Table) -> list[str]:
    lines = [f"**{table.title}**", ""]
    lines.append("| " + " | ".join(_md_cell(h) for h in table.headers) + " |")
    aligns = [
        "---:" if table.rows and all(_is_number(row[c]) for row in table.rows) else "---"
        for c in range(len(table.headers))
    ]
    lines.append("| " + " | ".join(aligns) + " |")
    for row in table.rows:
        lines.append("| " + " | ".join(_md_cell(format_cell(v)) for v in row) + " |")
    if table.note:
        lines += ["", table.note.strip()]
    return [*lines, ""]


def _relative_link(out: Path, figure: Path) -> str:
    try:
        relative = os.path.relpath(figure.resolve(), out.resolve())
    except ValueError:  # another drive on Windows: fall back to an absolute link
        relative = str(figure.resolve())
    return quote(Path(relative).as_posix())


def _markdown(out: Path, title: str, sections: Sequence[ReportSection], intro_md: str) -> str:
    lines = [f"# {title}", ""]
    if intro_md.strip():
        lines += [intro_md.strip(), ""]
    for section in sections:
        lines += [f"## {section.title}", ""]
        if section.text_md.strip():
            lines += [section.text_md.strip(), ""]
        for table in section.tables:
            lines += _md_table(table)
        for index, figure in enumerate(section.figures):
            caption = section.caption(index)
            alt = caption.replace("[", "(").replace("]", ")")
            lines += [f"![{alt}]({_relative_link(out, figure)})", "", f"*{caption}*", ""]
    return "\n".join(lines).rstrip() + "\n"


# ---- HTML ---------------------------------------------------------------------------------

_INLINE = re.compile(
    r"`(?P<code>[^`]+)`"
    r"|\*\*(?P<bold>.+?)\*\*"
    r"|(?<![\w*])\*(?P<em>[^*\s](?:[^*]*[^*\s])?)\*(?![\w*])"
    r"|\[(?P<text>[^\]]+)\]\((?P<url>[^)\s]+)\)"
)
_SAFE_URL = re.compile(r"^(https?:|mailto:|#|[^:]*$)", re.IGNORECASE)


def _inline(text: str) -> str:
    """Escape ``text`` and render `code`, **bold**, *emphasis* and [links](url)."""
    out: list[str] = []
    position = 0
    for match in _INLINE.finditer(text):
        out.append(html.escape(text[position : match.start()]))
        if match["code"] is not None:
            out.append(f"<code>{html.escape(match['code'])}</code>")
        elif match["bold"] is not None:
            out.append(f"<strong>{_inline(match['bold'])}</strong>")
        elif match["em"] is not None:
            out.append(f"<em>{_inline(match['em'])}</em>")
        else:
            url = match["url"]
            href = html.escape(url if _SAFE_URL.match(url) else "#", quote=True)
            out.append(f'<a href="{href}">{_inline(match["text"])}</a>')
        position = match.end()
    out.append(html.escape(text[position:]))
    return "".join(out)


_LIST_ITEM = re.compile(r"^\s*(?:[-*+]|\d+[.)])\s+")
_HEADING = re.compile(r"^(#{1,6})\s+(.*)$")


def markdown_to_html(text: str, heading_offset: int = 2) -> str:
    """Render the Markdown subset used in section text as HTML.

    Supported: paragraphs, ``#`` headings (shifted down by ``heading_offset`` levels), ``-``,
    ``*`` and numbered lists (one level), fenced code blocks, and inline `code`, **bold**,
    *emphasis* and [links](url) (only http(s), mailto, anchors and relative URLs). Not
    supported: pipe tables (use :class:`Table`), images, nested lists, raw HTML. Everything is
    HTML-escaped, so unsupported syntax shows as plain text.
    """
    blocks: list[str] = []
    paragraph: list[str] = []
    items: list[str] = []
    ordered = False
    lines = text.strip("\n").splitlines()

    def flush() -> None:
        nonlocal items
        if paragraph:
            blocks.append("<p>" + _inline(" ".join(s.strip() for s in paragraph)) + "</p>")
            paragraph.clear()
        if items:
            tag = "ol" if ordered else "ul"
            body = "".join(f"<li>{_inline(item)}</li>" for item in items)
            blocks.append(f"<{tag}>{body}</{tag}>")
            items = []

    index = 0
    while index < len(lines):
        line = lines[index]
        if line.strip().startswith("```"):
            flush()
            code: list[str] = []
            index += 1
            while index < len(lines) and not lines[index].strip().startswith("```"):
                code.append(lines[index])
                index += 1
            blocks.append("<pre><code>" + html.escape("\n".join(code)) + "</code></pre>")
        elif not line.strip():
            flush()
        elif heading := _HEADING.match(line):
            flush()
            level = min(6, len(heading[1]) + heading_offset)
            blocks.append(f"<h{level}>{_inline(heading[2])}</h{level}>")
        elif item := _LIST_ITEM.match(line):
            if paragraph:
                flush()
            this_ordered = line.strip()[0].isdigit()
            if items and this_ordered != ordered:
                flush()
            ordered = this_ordered
            items.append(line[item.end() :].strip())
        elif items and line.startswith((" ", "\t")):
            items[-1] += " " + line.strip()
        else:
            if items:
                flush()
            paragraph.append(line)
        index += 1
    flush()
    return "\n".join(blocks)


def _slug(text: str, used: set[str]) -> str:
    base = re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-") or "section"
    slug, k = base, 2
    while slug in used:
        slug, k = f"{base}-{k}", k + 1
    used.add(slug)
    return slug


def _html_table(table: Table) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in table.headers)
    body = []
    for row in table.rows:
        cells = "".join(
            f'<td class="num">{html.escape(format_cell(v))}</td>'
            if _is_number(v)
            else f"<td>{html.escape(format_cell(v))}</td>"
            for v in row
        )
        body.append(f"<tr>{cells}</tr>")
    note = f"\n{markdown_to_html(table.note)}" if table.note.strip() else ""
    return (
        f'<div class="table-wrap"><table>\n<caption>{html.escape(table.title)}</caption>\n'
        f"<thead><tr>{head}</tr></thead>\n<tbody>\n" + "\n".join(body)
        + "\n</tbody>\n</table></div>"
        + note
    )  # fmt: skip


def _html_figure(path: Path, caption: str) -> str:
    mime = _MIME.get(path.suffix.lower(), "application/octet-stream")
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    text = html.escape(caption)
    return (
        f'<figure><img src="data:{mime};base64,{data}" alt="{html.escape(caption, quote=True)}">'
        f"<figcaption>{text}</figcaption></figure>"
    )


def _html(title: str, sections: Sequence[ReportSection], intro_md: str) -> str:
    used: set[str] = set()
    slugs = [_slug(section.title, used) for section in sections]
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en">',
        "<head>",
        '<meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{html.escape(title)}</title>",
        f"<style>\n{_CSS}\n</style>",
        "</head>",
        "<body>",
        "<main>",
        f"<h1>{html.escape(title)}</h1>",
    ]
    if intro_md.strip():
        parts.append(markdown_to_html(intro_md, heading_offset=1))
    if len(sections) > 1:
        entries = "".join(
            f'<li><a href="#{slug}">{html.escape(section.title)}</a></li>'
            for slug, section in zip(slugs, sections, strict=True)
        )
        parts.append(f'<nav aria-label="contents"><ol>{entries}</ol></nav>')
    for slug, section in zip(slugs, sections, strict=True):
        parts.append(f'<section id="{slug}">')
        parts.append(f"<h2>{html.escape(section.title)}</h2>")
        if section.text_md.strip():
            parts.append(markdown_to_html(section.text_md))
        parts += [_html_table(table) for table in section.tables]
        parts += [_html_figure(f, section.caption(k)) for k, f in enumerate(section.figures)]
        parts.append("</section>")
    parts += ["</main>", "</body>", "</html>"]
    return "\n".join(parts) + "\n"
