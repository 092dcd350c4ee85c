"""The ``drumgen`` command. Thin: every verb calls the library.

Exit codes: 0 success; 1 a comparison or check failed; 2 bad input, a refused run or a path
that cannot be read or written (one line on stderr, ``error: ...``, no traceback); 70 an
internal error (one line naming the file that holds the traceback; ``--debug`` prints it
instead); 75 a run or sweep stopped by SIGINT, SIGTERM or SIGHUP (resumable:
:data:`drumgen.lifecycle.INTERRUPTED_EXIT`); 130 interrupted otherwise.

Layout: :mod:`drumgen.cli.parser` declares the verbs and their options and names each verb's
command (``"module:function"`` of :mod:`drumgen.cli.commands`); :mod:`drumgen.cli.main` parses,
loads that one command module and turns failures into exit codes. Only the verb that runs loads
its library, so ``drumgen --help``, ``--version`` and argument errors answer without pandas,
matplotlib, scipy, MDAnalysis or the LAMMPS module.
"""

from drumgen.cli.exits import EXIT_FAILED, EXIT_INPUT, EXIT_INTERNAL, EXIT_INTERRUPTED, EXIT_OK
from drumgen.cli.main import main
from drumgen.cli.parser import SWEEP_ACTIONS, build_parser, sweep_action_parser

__all__ = ["EXIT_FAILED", "EXIT_INPUT", "EXIT_INTERNAL", "EXIT_INTERRUPTED", "EXIT_OK",
           "SWEEP_ACTIONS", "build_parser", "main", "sweep_action_parser"]
