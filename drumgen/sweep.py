"""Placeholder until its issue lands: the verb exits 2 saying so."""

from drumgen.errors import NotBuiltError


def run_sweep(*_args, **_kwargs):  # type: ignore[no-untyped-def]
    raise NotBuiltError("drumgen sweep: not built yet")
