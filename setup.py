"""Build hook: ship the top-level ``templates/`` folder inside the wheel as ``drumgen/_templates``.

The deck templates live at the top of the repository (the layout the project asks for); an
installed wheel must still find them, so ``build_py`` copies them into the package.
"""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py


class BuildPyWithTemplates(build_py):
    def run(self) -> None:
        super().run()
        src = Path(__file__).parent / "templates"
        dst = Path(self.build_lib) / "drumgen" / "_templates"
        if dst.exists():
            shutil.rmtree(dst)
        shutil.copytree(src, dst)


setup(cmdclass={"build_py": BuildPyWithTemplates})
