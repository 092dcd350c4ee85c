"""Reading LIGGGHTS's screen output: thermo steps (progress), ``ERROR`` lines, warnings, the
completion marker and the loop timings.

LIGGGHTS 3.8.0 prints ``ERROR: message (file:line)`` from rank 0 and
``ERROR on proc N: message (file:line)`` from any other rank (which is lost unless the output is
line-buffered: run it under ``stdbuf -oL``). Warnings are ``WARNING: ...``, some with the text on
the following tab-indented lines. Thermo blocks start with a header line whose first word is
``Step``; each following line whose first field is an integer is one thermo row, until
``Loop time of T on P procs for N steps with M atoms``. With ``-echo screen`` every input line
is echoed before it runs, so the last echoed command before an ERROR is the failing one.

``fix ID all check/timestep/gran`` adds its vector to a thermo row as ``f_ID[1]`` (dt over the
Rayleigh time) and ``f_ID[2]`` (dt over the Hertz time); the header names them ``ID[1]`` and
``ID[2]``, cut to 8 characters (``dtcheck[`` twice for the deck's ``dtcheck``).
The values are fractions (0.0349 is 3.49 %; the fix's own warning prints the same
number as a percentage); the row at a run's setup shows 0 (not evaluated yet).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

MARKER = "DRUMGEN_RUN_COMPLETE"
#: How the header names the time-step check's columns (the deck's fix id ``dtcheck``): LIGGGHTS
#: cuts header words to 8 characters, so both read ``dtcheck[`` (the first is [1], the second
#: [2]).
CHECK_HEADER = "dtcheck["

_ERROR = re.compile(r"^\s*ERROR(?: on proc (\d+))?\s*:\s*(.*?)\s*$")
_LOOP = re.compile(
    r"^Loop time of ([0-9.eE+-]+) on (\d+) procs? for (\d+) steps with (\d+) atoms")
_INT = re.compile(r"^-?\d+$")


@dataclass
class LogState:
    """What has been seen so far in the output (fed line by line with :meth:`feed`).

    ``step``: last thermo step; ``errors``: (rank or None, message) pairs; ``warnings``: warning
    texts (continuation lines joined); ``completed``: the marker was printed; ``loops``:
    (seconds, procs, steps, atoms) per ``run``; ``last_command``: the last echoed input line;
    ``rayleigh_fraction``, ``hertz_fraction``: the largest dt/t_Rayleigh and dt/t_Hertz of
    the time-step check's rows (None: no evaluated row); ``check_rows``: rows evaluated."""

    step: int | None = None
    errors: list[tuple[int | None, str]] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    completed: bool = False
    loops: list[tuple[float, int, int, int]] = field(default_factory=list)
    last_command: str | None = None
    rayleigh_fraction: float | None = None
    hertz_fraction: float | None = None
    check_rows: int = 0
    _in_thermo: bool = False
    _check_at: tuple[int, int] | None = None
    _warning_open: bool = False
    _ncols: int = 0

    def feed(self, line: str) -> None:
        """Consume one line of LIGGGHTS output."""
        text = line.rstrip("\n")
        stripped = text.strip()
        if self._warning_open:
            if text.startswith("\t") and stripped:
                self.warnings[-1] = (self.warnings[-1] + " " + stripped).strip()
                return
            if not stripped and not self.warnings[-1]:
                return
            self._warning_open = False
        m = _ERROR.match(text)
        if m:
            rank = int(m.group(1)) if m.group(1) is not None else None
            self.errors.append((rank, m.group(2)))
            self._in_thermo = False
            return
        if stripped.startswith("WARNING"):
            self.warnings.append(stripped.partition(":")[2].strip())
            self._warning_open = True
            return
        if stripped == MARKER:
            self.completed = True
            return
        loop = _LOOP.match(stripped)
        if loop:
            self.loops.append((float(loop.group(1)), int(loop.group(2)), int(loop.group(3)),
                               int(loop.group(4))))
            self._in_thermo = False
            return
        words = stripped.split()
        if words and words[0] == "Step":
            self._in_thermo = True
            self._ncols = len(words)
            at = [k for k, w in enumerate(words) if w.startswith(CHECK_HEADER)]
            self._check_at = (at[0], at[1]) if len(at) >= 2 else None
            return
        if self._in_thermo and words and _INT.match(words[0]) and len(words) == self._ncols:
            self.step = int(words[0])
            if self._check_at is not None:
                self._check_row(words[self._check_at[0]], words[self._check_at[1]])
            return
        if self._in_thermo and words:
            self._in_thermo = False
        if stripped and not stripped.startswith(("#", "print")) and _is_command(stripped):
            self.last_command = stripped

    def _check_row(self, rayleigh: str, hertz: str) -> None:
        try:
            r, h = float(rayleigh), float(hertz)
        except ValueError:
            return
        if r <= 0.0 and h <= 0.0:
            return  # the setup row: not evaluated
        self.check_rows += 1
        self.rayleigh_fraction = r if self.rayleigh_fraction is None else max(
            self.rayleigh_fraction, r)
        self.hertz_fraction = h if self.hertz_fraction is None else max(self.hertz_fraction, h)

    def first_error(self) -> str | None:
        """The first ERROR as one line (``ERROR on proc N: ...`` keeps its rank)."""
        if not self.errors:
            return None
        rank, msg = self.errors[0]
        where = f" on proc {rank}" if rank is not None else ""
        return f"ERROR{where}: {msg}"


#: First words of LIGGGHTS commands (what ``-echo screen`` echoes), to tell echoed input from
#: other output.
_COMMANDS = frozenset({
    "atom_modify", "atom_style", "boundary", "bond_coeff", "bond_style", "change_box",
    "communicate", "compute", "create_atoms", "create_box", "delete_atoms", "dimension", "dump",
    "dump_modify", "fix", "group", "hard_particles", "include", "neigh_modify", "neighbor",
    "newton",
    "pair_coeff", "pair_style", "processors", "read_data", "region", "run", "set",
    "special_bonds", "thermo", "thermo_modify", "thermo_style", "timestep", "unfix", "units",
    "variable", "velocity", "write_dump", "write_restart", "read_restart", "uncompute",
    "undump",
})


def _is_command(line: str) -> bool:
    return line.split(None, 1)[0] in _COMMANDS


def parse_text(text: str) -> LogState:
    """Parse a whole output text."""
    state = LogState()
    for line in text.splitlines():
        state.feed(line)
    return state


def parse_version(text: str) -> str:
    """``LIGGGHTS-PUBLIC 3.8.0`` from the banner
    ``LIGGGHTS (Version LIGGGHTS-PUBLIC 3.8.0, compiled ...``."""
    m = re.search(r"LIGGGHTS \(Version ([^,]+),", text)
    return m.group(1).strip() if m else "unknown"
