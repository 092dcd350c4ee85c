"""docs/scene.md documents every field of the schema; the docs' links resolve; the docs stand
alone."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest
from pydantic import BaseModel

from drumgen.scene import loading
from drumgen.scene import schema as scene_mod

DOC = Path(__file__).resolve().parents[2] / "docs" / "scene.md"


def _fields(model: type[BaseModel], seen: set) -> set[str]:  # type: ignore[type-arg]
    out: set[str] = set()
    if model in seen:
        return out
    seen.add(model)
    for name, field in model.model_fields.items():
        out.add(name)
        found = loading._find_model(field.annotation)
        if found is not None:
            out |= _fields(found, seen)
    return out


def test_every_field_is_documented() -> None:
    text = DOC.read_text()
    missing = [f for f in sorted(_fields(scene_mod.Scene, set()))
               if f"`{f}`" not in text and f".{f}`" not in text and f"[{f}]" not in text
               and f"[{f}." not in text and f".{f}]" not in text]
    assert missing == [], f"fields not in docs/scene.md: {missing}"


ROOT = Path(__file__).resolve().parents[2]
LINK = re.compile(r"\]\(([^)\s]+)\)")


def _slug(heading: str) -> str:
    """GitHub's anchor of a Markdown heading: lower case, punctuation dropped, spaces to '-'."""
    text = re.sub(r"[`*_]", "", heading.strip().lower())
    text = "".join(ch for ch in text if ch.isalnum() or ch in " -")
    return text.replace(" ", "-")


def _anchors(path: Path) -> set[str]:
    return {_slug(line.lstrip("#")) for line in path.read_text().splitlines()
            if line.startswith("#")}


def _markdown_files() -> list[Path]:
    return sorted([ROOT / "README.md", ROOT / "reference_impl" / "README.md",
                   *(ROOT / "docs").glob("*.md"), *(ROOT / "validation").rglob("README.md")])


def test_relative_links_in_the_docs_resolve() -> None:
    """Every relative link of the READMEs and docs/ names a file of the repository, and every
    anchor into a Markdown file names one of its headings."""
    broken = []
    for md in _markdown_files():
        for target in LINK.findall(md.read_text()):
            if re.match(r"[a-z]+:", target):
                continue  # http(s), mailto: not checked here
            path, _, anchor = target.partition("#")
            dest = (md.parent / path).resolve() if path else md
            if not dest.exists():
                broken.append(f"{md.relative_to(ROOT)}: {target}")
            elif anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
                broken.append(f"{md.relative_to(ROOT)}: {target} (no such heading)")
    assert broken == []


def test_no_reference_to_notes_outside_the_repository() -> None:
    """The repository's docs stand alone: no path into a sibling folder of design notes and no
    note file the repository does not hold (the facts are in docs/physics.md, docs/engines.md)."""
    notes = re.compile(r"\.\./shared|\b(PHYSICS|ENGINES|DESIGN|STYLE)\.md\b")
    files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True,
                           check=False).stdout.split()
    if not files:
        pytest.skip("not a git checkout")
    hits = []
    for name in files:
        if Path(name).suffix in {".csv", ".json", ".png", ".gz", ".npz", ".dump", ".stl"}:
            continue
        try:
            text = (ROOT / name).read_text()
        except (UnicodeDecodeError, FileNotFoundError, IsADirectoryError):
            continue
        hits += [f"{name}:{i}" for i, line in enumerate(text.splitlines(), 1)
                 if notes.search(line) and name != "tests/drumgen/test_docs.py"]
    assert hits == []
