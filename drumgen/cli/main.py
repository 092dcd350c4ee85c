"""``drumgen``'s entry point: parse, run the verb's command, turn every failure into one line
and an exit code (:mod:`drumgen.cli`)."""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import tempfile
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path

from drumgen.cli.exits import EXIT_INTERNAL, EXIT_INTERRUPTED, fail
from drumgen.cli.parser import build_parser
from drumgen.core.errors import DrumgenError
from drumgen.core.logs import configure
from drumgen.core.messages import one_line
from drumgen.core.paths import cache_dir

Command = Callable[[argparse.Namespace], int]


def load_command(name: str) -> Command:
    """The command ``"module:function"`` of :mod:`drumgen.cli.commands`. Loaded by name when its
    verb runs, so that a verb imports only its own library (start-up of ``--help``)."""
    module, _, function = name.partition(":")
    command: Command = getattr(importlib.import_module(f"drumgen.cli.commands.{module}"),
                               function)
    return command


def _os_error(exc: OSError, args: argparse.Namespace) -> str:
    """One line for an OS error: the path (the error's, else the command's output or input)
    and the reason."""
    path = exc.filename
    if path is None:
        for name in ("out", "resume", "scene", "file", "dir"):
            value = getattr(args, name, None)
            if value:
                path = value
                break
    reason = exc.strerror or str(exc) or type(exc).__name__
    where = f"{path}" + (f" -> {exc.filename2}" if exc.filename2 else "") if path else "(path)"
    return f"{where}: {reason}"


def _crash_report(exc: BaseException) -> str:
    """Write the traceback of an internal error to a file; return where it is."""
    text = "".join(traceback.format_exception(exc))
    for folder in (cache_dir() / "crashes", Path(tempfile.gettempdir())):
        try:
            folder.mkdir(parents=True, exist_ok=True)
            fd, name = tempfile.mkstemp(prefix="drumgen-crash-", suffix=".txt", dir=folder)
            with os.fdopen(fd, "w") as fh:
                fh.write(text)
            return f"the traceback is in {name}"
        except OSError:
            continue
    return "rerun with --debug for the traceback"


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command; every failure is one line on stderr and an exit code (see
    :mod:`drumgen.cli`)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    configure()
    debug = bool(getattr(args, "debug", False))
    try:
        return load_command(args.command)(args)
    except DrumgenError as exc:
        return fail(str(exc) if str(exc) else type(exc).__name__)
    except KeyboardInterrupt:
        sys.stderr.write("error: interrupted\n")
        return EXIT_INTERRUPTED
    except OSError as exc:
        if debug:
            raise
        return fail(_os_error(exc, args))
    except Exception as exc:  # the boundary: anything else is a bug, reported in one line
        if debug:
            raise
        where = _crash_report(exc)
        sys.stderr.write(f"error: {one_line(f'internal error ({type(exc).__name__}: {exc})', 300)}"
                         f"; {where} (exit code {EXIT_INTERNAL})\n")
        return EXIT_INTERNAL
