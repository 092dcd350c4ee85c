"""A small document model and its Markdown and HTML renderers.

A :class:`Document` is a list of blocks: headings, paragraphs (plain text; ``code`` spans in
backticks), bullet lists, tables (header + rows of strings) and images (a PNG file beside the
report). Markdown links the PNGs by relative path; the HTML embeds them as base64 ``data:``
URIs, so the one file is the whole report (no external CSS, scripts or images).
"""

from __future__ import annotations

import html
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from drumgen.report.html import data_uri, render


@dataclass
class Document:
    """Blocks: ``("h", level, text)``, ``("p", text)``, ``("ul", [items])``,
    ``("table", header, rows)``, ``("img", path, caption)``."""

    title: str
    blocks: list[tuple[Any, ...]] = field(default_factory=list)

    def h(self, level: int, text: str) -> None:
        self.blocks.append(("h", level, text))

    def p(self, text: str) -> None:
        self.blocks.append(("p", text))

    def ul(self, items: list[str]) -> None:
        self.blocks.append(("ul", list(items)))

    def table(self, header: list[str], rows: list[list[str]]) -> None:
        self.blocks.append(("table", list(header), [list(r) for r in rows]))

    def img(self, path: Path, caption: str) -> None:
        self.blocks.append(("img", Path(path), caption))


def _md_cell(s: str) -> str:
    return str(s).replace("|", "\\|").replace("\n", " ")


def to_markdown(doc: Document, base: Path) -> str:
    """Markdown text; images relative to ``base`` (the report's folder)."""
    out = [f"# {doc.title}", ""]
    for b in doc.blocks:
        kind = b[0]
        if kind == "h":
            out += ["#" * (b[1] + 1) + " " + b[2], ""]
        elif kind == "p":
            out += [b[1], ""]
        elif kind == "ul":
            out += [f"- {item}" for item in b[1]] + [""]
        elif kind == "table":
            header, rows = b[1], b[2]
            out.append("| " + " | ".join(_md_cell(h) for h in header) + " |")
            out.append("|" + "|".join("---" for _ in header) + "|")
            out += ["| " + " | ".join(_md_cell(c) for c in r) + " |" for r in rows]
            out.append("")
        elif kind == "img":
            path: Path = b[1]
            rel = path.relative_to(base) if path.is_relative_to(base) else path
            out += [f"![{b[2]}]({rel.as_posix()})", "", f"*{b[2]}*", ""]
    return "\n".join(out).rstrip() + "\n"


def _inline(text: str) -> str:
    """Escape, then `code` spans and **bold**."""
    t = html.escape(text)
    t = re.sub(r"`([^`]+)`", r"<code>\1</code>", t)
    return re.sub(r"\*\*([^*]+)\*\*", r"<b>\1</b>", t)


def _status_class(cell: str) -> str:
    for s in ("passed", "failed", "underpowered"):
        if cell.startswith(s):
            return s
    return ""


def to_html(doc: Document) -> str:
    """One self-contained HTML page (images embedded), from ``templates/html/document.html.j2``
    (autoescaped; inline text escaped here, then its ``code`` and **bold** marked up)."""
    from markupsafe import Markup

    def inline(text: str) -> Markup:
        return Markup(_inline(str(text)))  # _inline escapes first

    blocks: list[dict[str, Any]] = []
    for b in doc.blocks:
        kind = b[0]
        if kind == "h":
            blocks.append({"kind": "h", "level": min(b[1] + 1, 6), "text": inline(b[2])})
        elif kind == "p":
            blocks.append({"kind": "p", "text": inline(b[1])})
        elif kind == "ul":
            blocks.append({"kind": "ul", "entries": [inline(i) for i in b[1]]})
        elif kind == "table":
            blocks.append({"kind": "table", "header": [inline(h) for h in b[1]],
                           "rows": [[{"text": inline(str(c)), "cls": _status_class(str(c))}
                                     for c in r] for r in b[2]]})
        elif kind == "img":
            blocks.append({"kind": "img", "src": data_uri(b[1]), "caption": b[2]})
    return render("html/document.html.j2", title=doc.title, blocks=blocks)
