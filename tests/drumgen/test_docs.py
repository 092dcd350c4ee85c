"""docs/scene.md documents every field of the schema."""

from __future__ import annotations

from pathlib import Path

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
