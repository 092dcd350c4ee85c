"""A rendered deck: the folder an engine runs in, its entry file and include files, and where a
command an engine complains about sits in them."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from drumgen.engines.contact import Fidelity


@dataclass(frozen=True)
class Deck:
    """A deck folder. ``dir``: the folder (engines run with it as working directory, so no user
    path appears in a deck); ``entry``: the input file to run; ``includes``: further rendered
    input files (names relative to ``dir``); ``data``: files written by Python (data files, meshes);
    ``fidelity``: the contact-law verdicts of this deck; ``fidelity_table``: them as text."""

    dir: Path
    entry: Path
    includes: tuple[str, ...] = ()
    data: tuple[str, ...] = ()
    fidelity: tuple[Fidelity, ...] = ()
    fidelity_table: str = ""
    extra: dict = field(default_factory=dict)

    @property
    def files(self) -> tuple[str, ...]:
        """The rendered input files, entry first (names relative to ``dir``)."""
        return (self.entry.name, *self.includes)

    def lines(self) -> Iterator[tuple[str, int, str]]:
        """(file name, line number from 1, line) of every rendered input file."""
        for name in self.files:
            path = self.dir / name
            if not path.exists():
                continue
            for k, line in enumerate(path.read_text().splitlines(), start=1):
                yield name, k, line

    def commands(self) -> set[str]:
        """Every non-blank, non-comment input line, stripped (to recognise echoed commands)."""
        return {line.strip() for _, _, line in self.lines()
                if line.strip() and not line.lstrip().startswith("#")}

    def locate(self, command: str) -> str | None:
        """``file:line`` of the input line whose text is ``command`` (whitespace-insensitive),
        or None."""
        want = " ".join(command.split())
        if not want:
            return None
        for name, k, line in self.lines():
            if " ".join(line.split()) == want:
                return f"{name}:{k}"
        return None
