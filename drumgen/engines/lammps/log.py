"""Reading LAMMPS's screen output as it streams: the version banner, thermo steps (for progress),
``ERROR``/``WARNING`` lines, the command that failed, loop timings and drumgen's completion marker.

LAMMPS 22 Jul 2025 prints, on an input error::

    ERROR: Must specify tangential granular model (src/src/GRANULAR/granular_model.cpp:253)
    Last input line: pair_coeff * * hertz 1e7 1.5e4 damping mass_velocity
                                             ^^^^^^

and, from one rank inside a run, ``ERROR on proc 0: ... (src/...)`` without the input line (then
the last echoed command, from ``-echo screen``, says where the deck was).
"""

from __future__ import annotations

import re
from collections import deque
from dataclasses import dataclass, field

#: The line drumgen's decks print last (templates/common.j2, ``completion_marker``).
COMPLETION_MARKER = "DRUMGEN_RUN_COMPLETE"

_BANNER = re.compile(r"^LAMMPS \((.+)\)\s*$")
_ERROR = re.compile(r"^ERROR(?: on proc \d+)?: (.*?)(?: \(src/[^)]*\))?\s*$")
_SRC = re.compile(r"\s*\((?:src/)?[^()]*\.(?:cpp|h):\d+\)\s*$")
_LOOP = re.compile(r"^Loop time of (\S+) on (\d+) procs for (\d+) steps with (\d+) atoms")
_HALT = re.compile(r"^Fix halt condition for fix-id (\S+) met on step (\d+)")


def _is_number(tok: str) -> bool:
    try:
        float(tok)
    except ValueError:
        return False
    return True


@dataclass
class LammpsOutput:
    """What the screen output said so far."""

    version: str | None = None
    step: int | None = None
    errors: list[str] = field(default_factory=list)
    last_input: str | None = None
    last_command: str | None = None
    warnings: list[str] = field(default_factory=list)
    completed: bool = False
    loop_s: float = 0.0
    loop_steps: int = 0
    atoms: int | None = None
    procs: int | None = None
    halted_at: int | None = None
    #: the signal of a stop request that ended the run (set by the runner), or None
    stopped_by: int | None = None
    tail: deque = field(default_factory=lambda: deque(maxlen=40))


class OutputParser:
    """Feed LAMMPS's screen output line by line; ``commands`` are the deck's input lines
    (stripped), to recognise echoed commands."""

    def __init__(self, commands: set[str] | None = None) -> None:
        self.out = LammpsOutput()
        self._commands = {" ".join(c.split()) for c in (commands or set())}
        self._thermo = False
        self._after_error = False

    def feed(self, line: str) -> int | None:
        """Digest one line; returns the thermo step if the line is a thermo row."""
        o = self.out
        text = line.rstrip("\n")
        o.tail.append(text)
        stripped = text.strip()
        if o.version is None and (m := _BANNER.match(stripped)):
            o.version = m.group(1)
            return None
        if stripped == COMPLETION_MARKER:
            o.completed = True
            return None
        if m := _ERROR.match(stripped):
            o.errors.append(_SRC.sub("", m.group(1)).strip())
            self._after_error = True
            return None
        if stripped.startswith("Last input line:"):
            o.last_input = stripped[len("Last input line:"):].strip()
            return None
        if stripped.startswith("WARNING"):
            o.warnings.append(_SRC.sub("", stripped).strip())
            return None
        if m := _LOOP.match(stripped):
            o.loop_s += float(m.group(1))
            o.procs = int(m.group(2))
            o.loop_steps += int(m.group(3))
            o.atoms = int(m.group(4))
            self._thermo = False
            return None
        if m := _HALT.match(stripped):
            o.halted_at = int(m.group(2))
            return None
        toks = stripped.split()
        if not toks:
            return None
        if toks[0] == "Step":
            self._thermo = True
            return None
        if self._thermo and all(_is_number(t) for t in toks):
            try:
                o.step = int(float(toks[0]))
            except (ValueError, OverflowError):
                return None
            return o.step
        if not self._after_error and " ".join(toks) in self._commands:
            o.last_command = " ".join(toks)
        return None
