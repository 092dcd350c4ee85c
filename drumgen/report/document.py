"""A small document model and its Markdown and HTML renderers.

A :class:`Document` is a list of blocks: headings, paragraphs (plain text; ``code`` spans in
backticks), bullet lists, tables (header + rows of strings) and images (a PNG file beside the
report). Markdown links the PNGs by relative path; the HTML embeds them as base64 ``data:``
URIs, so the one file is the whole report (no external CSS, scripts or images).
"""

from __future__ import annotations

import base64
import html
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any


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


STYLE = """
body { font-family: -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; margin: 2em auto;
       max-width: 72em; padding: 0 1em; color: #222; line-height: 1.4; }
table { border-collapse: collapse; margin: 0.5em 0 1.2em; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: left; vertical-align: top; }
th { background: #f2f2f2; }
td.passed { background: #e6f4ea; } td.failed { background: #fce8e6; }
td.underpowered { background: #fef7e0; }
figure { margin: 1em 0 2em; } figure img { max-width: 100%; }
figcaption { font-style: italic; color: #555; }
code { background: #f4f4f4; padding: 0 0.2em; }
"""


def _status_class(cell: str) -> str:
    for s in ("passed", "failed", "underpowered"):
        if cell.startswith(s):
            return f' class="{s}"'
    return ""


def to_html(doc: Document) -> str:
    """One self-contained HTML page (images embedded)."""
    out = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
           f"<title>{html.escape(doc.title)}</title>", f"<style>{STYLE}</style></head><body>",
           f"<h1>{html.escape(doc.title)}</h1>"]
    for b in doc.blocks:
        kind = b[0]
        if kind == "h":
            lvl = min(b[1] + 1, 6)
            out.append(f"<h{lvl}>{_inline(b[2])}</h{lvl}>")
        elif kind == "p":
            out.append(f"<p>{_inline(b[1])}</p>")
        elif kind == "ul":
            out.append("<ul>" + "".join(f"<li>{_inline(i)}</li>" for i in b[1]) + "</ul>")
        elif kind == "table":
            head = "".join(f"<th>{_inline(h)}</th>" for h in b[1])
            rows = "".join("<tr>" + "".join(f"<td{_status_class(str(c))}>{_inline(str(c))}</td>"
                                            for c in r) + "</tr>" for r in b[2])
            out.append(f"<table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>")
        elif kind == "img":
            data = base64.b64encode(Path(b[1]).read_bytes()).decode("ascii")
            cap = html.escape(b[2])
            out.append(f'<figure><img alt="{cap}" src="data:image/png;base64,{data}">'
                       f"<figcaption>{cap}</figcaption></figure>")
    out.append("</body></html>")
    return "\n".join(out) + "\n"
