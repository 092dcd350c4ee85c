"""drumgen.core.progress: the counter behind every long run's bar."""

from __future__ import annotations

from drumgen.core.progress import Progress


def test_update_to_only_moves_forward() -> None:
    bar = Progress(100, "t", enabled=False, initial=10)
    bar.update_to(40)
    bar.update_to(30)  # a point's progress file read late: the bar does not go back
    assert bar.done == 40


def test_drop_takes_work_not_done_out_of_the_total() -> None:
    """A sweep point that stops short: the bar's total loses its remaining steps (not counted
    as done), never below what is done."""
    bar = Progress(100, "t", enabled=False)
    bar.update_to(30)
    bar.drop(50)
    assert (bar.done, bar.total) == (30, 50)
    bar.drop(1000)
    assert bar.total == 30
    bar.drop(-5)  # nothing to drop
    assert bar.total == 30


def test_without_a_terminal_progress_is_logged_as_lines(caplog) -> None:  # type: ignore[no-untyped-def]
    """stderr not a terminal: lines with done/total, percent, rate and time left, every
    every_s seconds (0 here: at each update) and a last one at close."""
    import logging

    caplog.set_level(logging.INFO, logger="drumgen.core.progress")
    bar = Progress(200, "settle small", tty=False, every_s=0.0)
    bar.update_to(50)
    bar.update_to(200)
    bar.close()
    lines = [r.getMessage() for r in caplog.records if r.name == "drumgen.core.progress"]
    assert lines[0].startswith("settle small: 50 of 200 steps (25 %), ")
    assert "steps/s" in lines[0]
    assert lines[0].endswith(" left")
    assert lines[-1].startswith("settle small: 200 of 200 steps (100 %)")
    assert "done in" in lines[-1]
    assert len(lines) == 3


def test_on_a_terminal_or_disabled_no_lines(caplog) -> None:  # type: ignore[no-untyped-def]
    import logging

    caplog.set_level(logging.INFO, logger="drumgen.core.progress")
    for kw in ({"tty": True}, {"tty": False, "enabled": False}):
        bar = Progress(10, "t", every_s=0.0, **kw)  # type: ignore[arg-type]
        bar.update_to(10)
        bar.close()
    assert not [r for r in caplog.records if r.name == "drumgen.core.progress"]


def test_work_that_ends_early_is_reported_done(caplog) -> None:  # type: ignore[no-untyped-def]
    """Settling stops once the bed is at rest, before its step budget: the last line says
    done, not a time left."""
    import logging

    caplog.set_level(logging.INFO, logger="drumgen.core.progress")
    bar = Progress(200, "settle small", tty=False, every_s=1e9)
    bar.update_to(128)
    bar.close()
    (line,) = [r.getMessage() for r in caplog.records if r.name == "drumgen.core.progress"]
    assert line.startswith("settle small: 128 of 200 steps (64 %)")
    assert "done in" in line
    assert "left" not in line
