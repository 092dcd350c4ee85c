"""Placeholder until its issue lands: the verb exits 2 saying so."""

from drumgen.errors import NotBuiltError


def run_compare(*_args, **_kwargs):  # type: ignore[no-untyped-def]
    raise NotBuiltError("drumgen compare: not built yet")
