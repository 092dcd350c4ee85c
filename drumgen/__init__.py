"""drumgen: LAMMPS/LIGGGHTS input generator and cross-validation harness for 2D DEM of
granular flow in a rotating drum (Pöschel & Buchholtz 1995).

Library first: every CLI verb is a call here.

>>> from drumgen.scene import load_scene
>>> scene = load_scene("s.toml")                     # doctest: +SKIP
"""

from drumgen.core.version import __version__

__all__ = ["__version__"]
