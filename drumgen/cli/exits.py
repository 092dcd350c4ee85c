"""The command's exit codes (README, "Errors and exit codes") and its one-line refusal."""

from __future__ import annotations

import sys

from drumgen.core.messages import one_line

#: 0 success, 1 a check failed, 2 bad input or a refused folder, 70 an internal error, 130
#: interrupted (a run or sweep stopped by a signal exits with
#: :data:`drumgen.lifecycle.INTERRUPTED_EXIT`, 75).
EXIT_OK, EXIT_FAILED, EXIT_INPUT, EXIT_INTERNAL, EXIT_INTERRUPTED = 0, 1, 2, 70, 130


def fail(message: str) -> int:
    """Write ``error: <message>`` as one line on stderr; return :data:`EXIT_INPUT`."""
    sys.stderr.write(f"error: {one_line(message)}\n")
    return EXIT_INPUT
