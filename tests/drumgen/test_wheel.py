"""The templates are found from an installed wheel, not only from a checkout.

Builds the wheel, installs it with --no-deps into a fresh venv that sees the already installed
dependencies (the project venv's site-packages, appended through a .pth file), and renders a
deck there from a folder outside the checkout.
"""

from __future__ import annotations

import subprocess
import sys
import sysconfig
import textwrap
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def wheel_venv(tmp_path_factory: pytest.TempPathFactory) -> Path:
    work = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
         "-w", str(work / "dist"), str(ROOT)],
        check=True, capture_output=True, text=True,
    )
    wheels = list((work / "dist").glob("drumgen-*.whl"))
    assert len(wheels) == 1
    env_dir = work / "venv"
    venv.EnvBuilder(with_pip=False).create(env_dir)
    py = env_dir / "bin" / "python"
    query = "import sysconfig; print(sysconfig.get_paths()['purelib'])"
    site = subprocess.run([str(py), "-c", query], check=True, capture_output=True,
                          text=True).stdout.strip()
    deps = sysconfig.get_paths()["purelib"]
    Path(site, "project_deps.pth").write_text(deps + "\n")
    subprocess.run(
        [sys.executable, "-m", "pip", "--python", str(py), "install", "--no-deps", "-q",
         str(wheels[0])], check=True, capture_output=True, text=True,
    )
    return py


def test_templates_render_from_the_installed_wheel(wheel_venv: Path, tmp_path: Path) -> None:
    script = textwrap.dedent("""
        import drumgen, drumgen.core.templating as t
        from pathlib import Path
        where = Path(drumgen.__file__).parent
        assert "site-packages" in str(where), where
        tdir = t.builtin_template_dir()
        assert tdir == where / "_templates", tdir
        lammps = sorted(p.name for p in (tdir / "lammps").glob("*.j2"))
        assert lammps, "no LAMMPS templates in the wheel"
        env = t.environment()
        text = env.from_string(
            "{% import 'common.j2' as c %}{{ c.banner('lammps', 'wheel-test', 'abc') }}").render()
        assert "scene wheel-test" in text
        print("OK", tdir, len(lammps))
    """)
    proc = subprocess.run([str(wheel_venv), "-c", script], cwd=tmp_path, capture_output=True,
                          text=True, check=False)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("OK")
