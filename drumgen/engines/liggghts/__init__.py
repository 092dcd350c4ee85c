"""The LIGGGHTS engine: decks from Jinja templates (``templates/liggghts/``) and a runner for
Debian's LIGGGHTS-PUBLIC 3.8.0. One module per job:

- :mod:`.deck`: the template context and the rendered deck folder (:func:`render`);
- :mod:`.process`: the binary, its launcher and version, one supervised execution
  (:func:`execute`) and its one-line failure;
- :mod:`.restart`: the restart files a run writes, which are whole, which a resume reads;
- :mod:`.runner`: a run and its resume (:func:`run`), batch job scripts (:func:`write_job`);
- :mod:`.forces`: one force evaluation on a packing (tier-1 cross-validation);
- :mod:`.contact`, :mod:`.data`, :mod:`.mesh`, :mod:`.log`: the contact-law catalogue, the data
  file, the STL wall and the output parser.

The names below are this package's interface.
"""

from __future__ import annotations

from drumgen.engines.liggghts.deck import (
    BONDS_FILE,
    DATA_FILE,
    DUMP_FILE,
    ENGINE,
    ENTRY,
    FIDELITY_FILE,
    INT_COLUMNS,
    MAX_THERMO_EVERY,
    MESH_MIN_HALF_Z,
    RESTART_PATTERN,
    RESUME_ENTRY,
    STL_FILE,
    TEMPLATE,
    atom_style,
    check_materials,
    deck_context,
    dimension,
    render,
)
from drumgen.engines.liggghts.forces import FORCE_COLUMNS, force_evaluation, random_state
from drumgen.engines.liggghts.process import (
    INSTALL_HINT,
    LOG_FILE,
    STDOUT_FILE,
    Execution,
    binary,
    execute,
    failure_message,
    launcher,
    version,
)
from drumgen.engines.liggghts.restart import check_restart, latest_restart
from drumgen.engines.liggghts.runner import JOB_TEMPLATES, run, write_job

__all__ = [
    "BONDS_FILE", "DATA_FILE", "DUMP_FILE", "ENGINE", "ENTRY", "FIDELITY_FILE",
    "FORCE_COLUMNS", "INSTALL_HINT", "INT_COLUMNS", "JOB_TEMPLATES", "LOG_FILE",
    "MAX_THERMO_EVERY", "MESH_MIN_HALF_Z", "RESTART_PATTERN", "RESUME_ENTRY", "STDOUT_FILE",
    "STL_FILE", "TEMPLATE", "Execution", "atom_style", "binary", "check_materials",
    "check_restart", "deck_context", "dimension", "execute", "failure_message",
    "force_evaluation", "latest_restart", "launcher", "random_state", "render", "run",
    "version", "write_job",
]
