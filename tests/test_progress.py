"""grainmech.runtime.progress: the one progress mechanism (a live line on a terminal, only the important notes
elsewhere, nothing when quiet)."""

from __future__ import annotations

import io

import pytest

from grainmech.runtime import progress


class Tty(io.StringIO):
    def isatty(self):
        return True


@pytest.fixture(autouse=True)
def _loud():
    progress.set_quiet(False)
    yield
    progress.set_quiet(False)


def test_time_left_is_linear_in_the_work_done():
    # 30 s for 1 of 4 units -> 90 s for the other 3; with only an expectation of 100 s: 70 s left
    assert progress.time_left(30.0, 1, 4) == pytest.approx(90.0)
    assert progress.time_left(30.0, 0, None, expected=100.0) == pytest.approx(70.0)
    assert progress.time_left(30.0, 0, 4) is None
    assert progress.format_seconds(200) == "3 min 20 s" and progress.format_seconds(4000) == "1 h 06 min"


def test_terminal_gets_a_live_line_with_the_time_left():
    out = Tty()
    with progress.task("packing", total=4, stream=out) as t:
        t.advance()
        t.advance(note="N = 288 done")
    text = out.getvalue()
    assert "\r" in text and "packing, 1 of 4" in text and "left" in text
    assert "N = 288 done\n" in text and text.rstrip().endswith("packing: done in 0 s")


def test_a_pipe_gets_only_the_important_notes_and_quiet_gets_nothing():
    # the decision of docs (progress.py): progress is for a terminal; a log keeps failures and results
    out = io.StringIO()
    with progress.task("identify", total=2, stream=out) as t:
        t.advance(note="C_M done")
        t.advance(note="A failed: floppy", important=True)
    progress.message("wrote x", stream=out)
    assert out.getvalue().splitlines() == ["A failed: floppy", "wrote x"]
    progress.set_quiet(True)
    quiet = Tty()
    with progress.task("identify", total=2, stream=quiet) as t:
        t.advance(note="C_M done")
    progress.message("wrote x", stream=quiet)
    assert quiet.getvalue() == ""


def test_what_the_total_counts_is_named_in_the_line():
    t = progress.Task("Tables 1-4", total=77, unit="units of work")
    t.done = 61
    assert t.line().startswith("Tables 1-4, 61 of 77 units of work, ")


def test_a_failed_task_says_it_stopped():
    out = Tty()
    with pytest.raises(RuntimeError):
        with progress.task("bench", stream=out):
            raise RuntimeError("boom")
    assert out.getvalue().split("\r\033[K")[-1] == "bench: stopped in 0 s\n"


def test_nested_tasks_draw_only_the_innermost_line():
    out = Tty()
    with progress.task("bench all", total=2, stream=out) as outer:
        with progress.task("identify", total=3, stream=out) as inner:
            outer.advance()          # the outer line must not be drawn over the inner one
            inner.advance()
        outer.advance()
    text = out.getvalue()
    assert "bench all, 1 of 2" not in text.split("identify: done")[0]
    assert "identify, 1 of 3" in text and "bench all, 2 of 2" in text
