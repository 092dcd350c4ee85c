"""``drumgen demo``'s own wiring (the comparison it runs is tested in test_compare.py and run
end to end by `make demo`): it writes the preset scene and its explanation, runs the comparison
on them, prints where the report is, and exits 0 once the report exists, 1 when none was
written."""

from __future__ import annotations

from pathlib import Path

import pytest

from drumgen import demo
from drumgen.crossval import compare
from drumgen.scene import load_scene


def _fake_compare(write_report: bool, ok: bool):  # type: ignore[no-untyped-def]
    calls = []

    def run(scene_path, engines, out, tiers="1,2,3,4"):  # type: ignore[no-untyped-def]
        calls.append((Path(scene_path), list(engines), Path(out), tiers))
        Path(out).mkdir(parents=True, exist_ok=True)
        if write_report:
            (Path(out) / "report.html").write_text("<html></html>")
        return ok

    return run, calls


@pytest.mark.parametrize("ok", [True, False])
def test_demo_writes_scene_and_explanation_and_reports(tmp_path: Path, capsys, ok: bool,
                                                       monkeypatch: pytest.MonkeyPatch) -> None:  # type: ignore[no-untyped-def]
    run, calls = _fake_compare(write_report=True, ok=ok)
    monkeypatch.setattr(compare, "run_compare", run)
    assert demo.run_demo(tmp_path / "d") == 0
    scene_path, engines, out, tiers = calls[0]
    assert scene_path == tmp_path / "d" / "small.toml"
    assert load_scene(scene_path).name == "small"
    assert engines == ["reference", "lammps", "liggghts"]
    assert out == tmp_path / "d" / "compare"
    assert tiers == "1,2,3,4"
    assert "active effects" in (tmp_path / "d" / "explain.txt").read_text()
    text = capsys.readouterr().out
    assert f"report: {tmp_path / 'd' / 'compare' / 'report.html'}" in text
    assert ("every check passed" in text) is ok
    assert ("validation/ci/small.toml" in text) is (not ok)


def test_demo_without_a_report_exits_1(tmp_path: Path,
                                       monkeypatch: pytest.MonkeyPatch) -> None:
    run, _ = _fake_compare(write_report=False, ok=False)
    monkeypatch.setattr(compare, "run_compare", run)
    assert demo.run_demo(tmp_path / "d") == 1
