"""A LIGGGHTS sweep point resumes, and is carried, from its sealed restart file (no binary
needed: the files are made by hand)."""

from __future__ import annotations

from pathlib import Path

from drumgen.engines import get_engine
from drumgen.engines.liggghts import restart
from drumgen.sweep.carry import _restart_file
from drumgen.sweep.point import can_resume


def test_a_liggghts_point_resumes_from_its_sealed_restart_file(tmp_path: Path) -> None:
    engine = get_engine("liggghts")
    (tmp_path / "restart.100.drum").write_bytes(b"state at 100")
    assert not can_resume("liggghts", engine, tmp_path)  # not sealed: it starts again
    assert _restart_file("liggghts", tmp_path) is None
    restart.seal(tmp_path, 100)
    assert can_resume("liggghts", engine, tmp_path)
    assert _restart_file("liggghts", tmp_path) == "restart.100.drum"
    (tmp_path / "restart.100.drum").write_bytes(b"damaged")
    assert not can_resume("liggghts", engine, tmp_path)
