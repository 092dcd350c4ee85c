"""One dump format for every engine: LAMMPS text dumps, read lazily into float64 and written back.

The format (LAMMPS ``dump custom``, also written by LIGGGHTS and by drumgen's reference engine)::

    ITEM: UNITS                      (optional, first frame only: ``dump_modify units yes``)
    si
    ITEM: TIME                       (optional: ``dump_modify time yes``; simulated time, s)
    0.001
    ITEM: TIMESTEP
    100
    ITEM: NUMBER OF ATOMS
    6
    ITEM: BOX BOUNDS ff ff pp
    xlo xhi
    ylo yhi
    zlo zhi
    ITEM: ATOMS id type radius x y z vx vy
    1 1 0.001 0.006 0.006 0 0.05 0
    ...

Reading (:func:`read`): one pass over the file records, per frame, the byte offsets of its atom
block and its header (step, time, atom count, box, column names); a frame is parsed only when it
is asked for, in one call to pandas' C reader (the tokenizer under ``read_csv``, with correctly
rounded float parsing), so ``traj[k]`` costs the same for every k. Values are float64 in SI
units as written by the engine; atoms are sorted by ``id``; ``id``, ``type`` and ``mol`` come
back as int64. Tolerated: trailing spaces (LIGGGHTS), 2D dumps without ``z``, atom counts that
change between frames, gzip (detected from the file's first bytes, not its name), a truncated
last frame (a killed run: skipped with a warning). Not supported, and reported as errors:
triclinic boxes and ``dump local`` files. A frame's atom block is checked when it is parsed.

Writing (:class:`DumpWriter`, :func:`write`): integers for ``id``/``type``/``mol``, every other
value with ``%.17g`` (17 significant digits, so float64 survives a round trip bitwise), one flush
per frame so a killed run keeps every complete frame.

Malformed input raises :class:`DumpFormatError` with the one-line message
``FILE:LINE: what was wrong (what was expected)``.

Modules: :mod:`~drumgen.dumps.frame` (one frame), :mod:`~drumgen.dumps.scanner` (the headers'
pass), :mod:`~drumgen.dumps.parse` (one atom block), :mod:`~drumgen.dumps.trajectory` (the lazy
sequence and :func:`read`), :mod:`~drumgen.dumps.writer` (writing),
:mod:`~drumgen.dumps.truncate` (cutting a dump for a resumed run), :mod:`~drumgen.dumps.tail`
(following a dump an engine is writing), :mod:`~drumgen.dumps.mdanalysis` (the MDAnalysis
bridge), :mod:`~drumgen.dumps.frame_time` (the simulated time of a frame).
"""

from drumgen.dumps.errors import DumpFormatError
from drumgen.dumps.frame import INT_COLUMNS, Frame
from drumgen.dumps.trajectory import Trajectory, read
from drumgen.dumps.truncate import truncate_from
from drumgen.dumps.writer import DumpWriter, write

__all__ = [
    "INT_COLUMNS",
    "DumpFormatError",
    "DumpWriter",
    "Frame",
    "Trajectory",
    "read",
    "truncate_from",
    "write",
]
