"""``drumgen demo``: its scene, its page (``index.html`` from the Jinja template, checked on run
folders built here) and, marked slow, the whole demo end to end (``make demo``; its time is a
benchmark figure, not a test)."""

from __future__ import annotations

import base64
import json
import re
import tomllib
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from drumgen import demo
from drumgen.observables import plots
from drumgen.report.demo import write_page
from drumgen.scene import scene_from_dict

PNG = b"\x89PNG\r\n\x1a\n"


def _scene():  # type: ignore[no-untyped-def]
    return scene_from_dict(tomllib.loads(demo.demo_scene_text()))


def test_demo_scene_is_the_small_preset_with_a_short_run() -> None:
    scene = _scene()
    assert scene.name == "small"
    assert scene.run.n_steps * scene.run.dt == pytest.approx(demo.DURATION_S, rel=1e-12)
    assert scene.outputs.dump_every == demo.DUMP_EVERY
    assert set(demo.OBSERVABLES) <= set(scene.outputs.observables)
    assert scene.settle is not None  # one settled start for every engine
    assert demo.TIERS == "1,2,3"  # tier 4 needs many turns: drumgen compare's


def _run_folder(root: Path, engine: str, theta_end: float) -> dict:
    folder = root / "runs" / engine
    folder.mkdir(parents=True)
    t = np.linspace(0.0, 0.5, 11)
    pd.DataFrame({"step": np.arange(11) * 25000, "time_s": t,
                  "theta_deg": np.linspace(0.0, theta_end, 11)}).to_csv(
        folder / "observables.csv", index=False)
    if engine == "lammps":
        snap = pd.DataFrame({"x_m": [0.0, 0.003], "y_m": [-0.01, -0.01],
                             "radius_m": [0.001, 0.001], "speed_m_per_s": [0.0, 0.1]})
        plots.plot_snapshot(snap, 0.0231, str(folder / "snapshot.png"))
        s = np.linspace(-0.02, 0.02, 5)
        plots.plot_spacetime(t, s, np.outer(-t, np.ones(5)), str(folder / "spacetime.png"))
    manifest = {"steps": 250000, "particles": 200, "particle_steps_per_s": 6.4e6}
    return {"engine": engine, "manifest": manifest, "run_s": 7.5, "observe_s": 1.0}


def _checks(root: Path, statuses: list[str]) -> Path:
    d = root / "checks"
    d.mkdir()
    checks = [{"tier": 1 + k % 3, "engines": ["reference", ("lammps", "liggghts")[k % 2]],
               "name": f"check {k}", "value": 1e-16, "tolerance": 1e-12, "status": st,
               "metric": "m", "tolerance_source": "s", "passed": st == "passed", "details": {}}
              for k, st in enumerate(statuses)]
    (d / "comparison.json").write_text(json.dumps({"checks": checks, "tiers": [1, 2, 3]}))
    return d


def _page(tmp_path: Path, statuses: list[str], errors: dict[str, str] | None = None) -> str:
    runs = {e: _run_folder(tmp_path, e, th) for e, th in
            (("reference", 34.0), ("lammps", 32.5), ("liggghts", 33.0)) if e not in (errors or {})}
    decks = [{"engine": "lammps", "folder": "deck/lammps", "files": ["in.drum", "data.drum"],
              "command": "cd deck/lammps && lmp -in in.drum", "text": "units si\n# <b>x</b>\n"}]
    page = write_page(tmp_path, scene=_scene(), explanation="active effects:\n  - gravity",
                      decks=decks, runs=runs, errors=errors or {},
                      checks_dir=_checks(tmp_path, statuses),
                      timings={"settle": 6.0, "total": 95.0})
    assert page == tmp_path / "index.html"
    return page.read_text()


def test_the_page_shows_the_whole_pipeline(tmp_path: Path) -> None:
    html = _page(tmp_path, ["passed"] * 6)
    assert html.startswith("<!DOCTYPE html>")
    assert "Every run finished and all 6 checks passed." in html
    # the deck, with the command to run it by hand, its text escaped
    assert "cd deck/lammps &amp;&amp; lmp -in in.drum" in html
    assert "# &lt;b&gt;x&lt;/b&gt;" in html
    # the runs: one row per engine with its final Theta
    for engine, theta in (("reference", "34.00"), ("lammps", "32.50"), ("liggghts", "33.00")):
        assert re.search(rf"<td>{engine}</td>.*?<td>{theta}</td>", html, re.S), engine
    # three figures: snapshot, Theta(t) per engine, space-time; embedded PNGs
    captions = re.findall(r"<figcaption>(.*?)</figcaption>", html, re.S)
    assert len(captions) == 3
    assert "coloured by its speed" in captions[0]
    assert "each engine" in captions[1]
    assert "signed velocity" in captions[2]
    images = re.findall(r'src="data:image/png;base64,([^"]+)"', html)
    assert len(images) == 3
    assert all(base64.b64decode(i).startswith(PNG) for i in images)
    assert not re.search(r'(src|href)="(?!data:)', html)  # one self-contained file
    # the tiers run, per engine, and why tier 4 is not
    assert "6 of 6 checks passed (tiers 1, 2, 3" in html
    assert html.count("passed 1 of 1") == 6  # 3 tiers x 2 engines
    assert "Tier 4" in html
    assert "drumgen compare SCENE" in html
    assert (tmp_path / "figures" / "theta.png").read_bytes().startswith(PNG)


def test_the_page_says_what_failed(tmp_path: Path) -> None:
    html = _page(tmp_path, ["passed", "failed", "passed"], errors={"liggghts": "<boom> & co"})
    assert "2 of 3 checks passed; runs failed: liggghts." in html
    assert "failed: &lt;boom&gt; &amp; co" in html  # autoescaped
    assert '<td class="failed">failed 1 of 1</td>' in html


def test_demo_exit_code_follows_runs_and_checks(tmp_path: Path, monkeypatch: pytest.MonkeyPatch
                                                ) -> None:
    """The wiring, engines and comparison faked: 0 only when every run finished and every check
    passed; the page is written either way."""
    from drumgen.model.packing import make_packing

    monkeypatch.setattr(demo, "start_state", make_packing)

    for passed, expected in ((True, 0), (False, 1)):
        out = tmp_path / f"d{expected}"

        def fake_compare(scene_path, names, where, tiers, passed=passed):  # type: ignore[no-untyped-def]
            assert tiers == demo.TIERS
            _checks(Path(where).parent, ["passed" if passed else "failed"])
            return passed

        def fake_run(engine, scene_path, where, packing, root=out):  # type: ignore[no-untyped-def]
            return _run_folder(root, engine, 30.0)

        monkeypatch.setattr(demo, "run_compare", fake_compare)
        monkeypatch.setattr(demo, "_run_one", fake_run)
        monkeypatch.setattr(demo, "ProcessPoolExecutor", _InlinePool)
        assert demo.run_demo(out) == expected
        html = (out / "index.html").read_text()
        assert "<h2>The decks</h2>" in html
        assert (out / "deck" / "lammps" / "in.drum").exists()
        assert (out / "deck" / "liggghts" / "in.drum").exists()
        assert (out / "scene.toml").exists()
        assert "active effects" in (out / "explain.txt").read_text()


class _InlinePool:
    """A stand-in for ProcessPoolExecutor that runs each job when it is submitted."""

    def __init__(self, max_workers: int) -> None:
        del max_workers

    def __enter__(self) -> _InlinePool:
        return self

    def __exit__(self, *exc: object) -> None:
        pass

    def submit(self, fn, *args):  # type: ignore[no-untyped-def]
        value = fn(*args)
        return SimpleNamespace(result=lambda: value)


@pytest.mark.slow
@pytest.mark.lammps
@pytest.mark.liggghts
def test_the_real_demo_end_to_end(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """`make demo` itself (a fresh settling cache): every engine runs, every check of tiers 1-3
    passes, the page has the three figures and a runs row per engine."""
    monkeypatch.setenv("DRUMGEN_CACHE", str(tmp_path / "cache"))
    assert demo.run_demo(tmp_path / "demo_out") == 0
    html = (tmp_path / "demo_out" / "index.html").read_text()
    assert "Every run finished and all" in html
    assert len(re.findall(r'src="data:image/png;base64,', html)) == 3
    for engine in demo.ENGINES:
        assert f"<td>{engine}</td>" in html
        assert (tmp_path / "demo_out" / "runs" / engine / "summary.json").exists()
