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
