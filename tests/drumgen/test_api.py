"""The Python face: ``import drumgen`` is light and lazy (PEP 562), its names resolve without
an import cycle, and library code logs instead of printing."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

import drumgen

ROOT = Path(drumgen.__file__).resolve().parent


def _python(code: str) -> str:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True, timeout=120).stdout


def test_import_drumgen_loads_only_the_version() -> None:
    mods = json.loads(_python("import sys, json, drumgen; "
                              "print(json.dumps(sorted(m for m in sys.modules "
                              "if m.startswith('drumgen'))))"))
    assert mods == ["drumgen", "drumgen.core", "drumgen.core.version"]


@pytest.mark.parametrize("name", sorted(n for n in drumgen.__all__ if n != "__version__"))
def test_every_public_name_resolves_in_a_fresh_interpreter(name: str) -> None:
    """Each name alone, first thing after ``import drumgen``: an import cycle would fail here."""
    out = _python(f"import drumgen; x = drumgen.{name}; print(getattr(x, '__name__', ''))")
    assert out.strip()
    assert name in dir(drumgen)


def test_the_names_are_the_library_functions() -> None:
    from drumgen import dumps, engines, scene
    from drumgen.observables.run import observe_run

    assert drumgen.load_scene is scene.load_scene
    assert drumgen.read_dump is dumps.read
    assert drumgen.get_engine is engines.get_engine
    assert drumgen.observe_run is observe_run
    assert callable(drumgen.run_compare)
    from drumgen.core.version import __version__

    assert drumgen.__version__ == __version__
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        drumgen.nope  # noqa: B018


#: Modules of the library proper (the command-line verbs' own modules, cli and the sweep
#: driver, may print their results).
LIBRARY = ["dumps", "core/progress.py", "core/logs.py", "model", "scene", "engines",
           "observables", "report", "demo.py", "crossval/runs.py", "crossval/tier1.py",
           "crossval/tier3.py"]


def _prints(path: Path) -> list[int]:
    tree = ast.parse(path.read_text())
    return [n.lineno for n in ast.walk(tree)
            if isinstance(n, ast.Call) and (
                (isinstance(n.func, ast.Name) and n.func.id == "print")
                or (isinstance(n.func, ast.Attribute) and n.func.attr == "write"
                    and isinstance(n.func.value, ast.Attribute)
                    and n.func.value.attr in ("stdout", "stderr")))]


def test_library_modules_never_print() -> None:
    files: list[Path] = []
    for entry in LIBRARY:
        p = ROOT / entry
        files += sorted(p.rglob("*.py")) if p.is_dir() else [p]
    found = {str(f.relative_to(ROOT)): _prints(f) for f in files}
    assert {k: v for k, v in found.items() if v} == {}


def test_the_reference_engine_run_prints_nothing(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                 caplog: pytest.LogCaptureFixture) -> None:
    sys.path.insert(0, str(Path(__file__).resolve().parent / "engines"))
    from helpers.lammps_scenes import scene_of

    scene = scene_of("small", 20, outputs__dump_every=10)
    drumgen.get_engine("reference").run(scene, tmp_path / "run", progress=False)
    cap = capsys.readouterr()
    assert cap.out == ""
    assert cap.err == ""
