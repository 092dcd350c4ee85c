"""Messages for people: one line, control characters escaped, numbers to a few digits.

Text a user typed (keys, paths, values) reaches error messages; an ANSI escape sequence in a key
must not recolour a terminal and a newline must not cut the message, so every message the CLI
prints goes through :func:`one_line`.
"""

from __future__ import annotations

import unicodedata
from typing import Any

#: Longest message the CLI prints (characters); longer ones end in "...".
MAX_MESSAGE = 2000


def escape(text: str) -> str:
    """``text`` with control and other non-printable characters as escapes (``\\x1b``,
    ``\\n``, ``\\u200b``); printable text, spaces and non-ASCII letters unchanged."""
    out = []
    for ch in text:
        if ch == " " or (ch.isprintable() and unicodedata.category(ch)[0] != "C"):
            out.append(ch)
        else:
            out.append(repr(ch)[1:-1] if ch not in "'\"" else ch)
    return "".join(out)


def one_line(text: str, limit: int = MAX_MESSAGE) -> str:
    """``text`` escaped (:func:`escape`) onto one line, at most ``limit`` characters."""
    text = escape(str(text))
    return text if len(text) <= limit else text[: limit - 3] + "..."


def fmt(value: Any, digits: int = 4) -> str:
    """A number for a message: ``digits`` significant digits (``1e+308``, never 309 digits);
    integers below 10^12 in full."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return str(value)
    if isinstance(value, int) and abs(value) < 10**12:
        return str(value)
    try:
        return f"{float(value):.{digits}g}"
    except OverflowError:  # an int beyond float's range
        text = str(value)
        return f"{text[0]}.{text[1:digits]}e+{len(text) - 1}" if value > 0 else f"-{fmt(-value)}"
