"""Errors raised by the reference engine.

``reference_impl`` imports nothing from ``drumgen`` (it is the bottom floor), so it cannot raise
``drumgen.errors.DrumgenError``. It raises :class:`ReferenceImplError`, a ``ValueError`` subclass,
with a one-line message naming the field, the value and what is allowed. ``drumgen`` may catch it
and re-raise its own error type.
"""

from __future__ import annotations


class ReferenceImplError(ValueError):
    """Bad input to the reference engine (one-line message: field, value, what is allowed)."""


def require(condition: bool, field: str, value: object, allowed: str) -> None:
    """Raise :class:`ReferenceImplError` unless ``condition`` holds.

    The message reads ``"<field> = <value>: <allowed>"``, e.g.
    ``"LammpsParams.mu = -0.5: must be >= 0"``.
    """
    if not condition:
        raise ReferenceImplError(f"{field} = {value!r}: {allowed}")
