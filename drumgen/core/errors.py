"""The one error type that the CLI turns into a one-line message and exit code 2."""


class DrumgenError(ValueError):
    """A user-facing error: its message is one line, naming the field or file, the value
    and what is allowed. The CLI prints ``error: <message>`` and exits with code 2."""


class SceneError(DrumgenError):
    """An invalid scene: ``FILE: FIELD: what is wrong (what is allowed)``."""

    def __init__(self, file: str, field: str, problem: str) -> None:
        self.file = file
        self.field = field
        self.problem = problem
        super().__init__(f"{file}: {field}: {problem}")


class EngineError(DrumgenError):
    """An engine failed (a LAMMPS/LIGGGHTS ``ERROR`` line, a missing binary, an incomplete run)."""


class DtGuardError(DrumgenError):
    """The time step exceeds the critical time step of an active effect."""
