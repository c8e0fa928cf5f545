"""Progress of long work (packing, identification, benchmarks, the report): one mechanism for all.

Usage::

    from grainmech.runtime import progress

    with progress.task("tridisperse assemblies", total=3) as t:
        for n in sizes:
            ...
            t.advance(note=f"N = {n} done")

* On a terminal (``stream.isatty()``) a task is one live line on stderr, redrawn about once a
  second: its label, ``done/total``, the elapsed time and an estimate of the time left
  (``elapsed x (total - done) / done``; with ``expected_seconds`` instead of a total, the time
  left of that expectation, marked "estimate").
* Elsewhere (a log file, a pipe, a test) progress is not written at all: a log holds what a
  command reports as its result (:func:`message`) and the notes a task marks ``important`` (a
  member that failed), not dozens of status lines.  (Decision: progress is for a person watching a
  terminal; what a run did is in its outputs.)
* Quiet (``set_quiet(True)``, what ``--json`` and ``--quiet`` do): nothing at all.
* Tasks nest (a benchmark inside ``grainmech bench all``): only the innermost one draws its live
  line; the outer one draws again when the inner one ends.
* A task's ``info`` (:meth:`Task.set_info`, e.g. "2 running, 1 failed" of an ensemble) is part of
  its live line.

:func:`message` prints one line under the same rules.  The switch is process-wide because the
work that reports progress (a benchmark, a reproduction) runs deep below the command that knows
whether the user asked for quiet.
"""

from __future__ import annotations

import sys
import threading
import time
from contextlib import contextmanager

_state = {"quiet": False, "stack": []}
#: seconds between redraws of a live line (the redraw thread sleeps this long)
REDRAW_S = 1.0


def set_quiet(flag: bool = True) -> None:
    """Silence (or restore) every progress line of this process."""
    _state["quiet"] = bool(flag)


def is_quiet() -> bool:
    return _state["quiet"]


def _stream(stream):
    return sys.stderr if stream is None else stream


def _live(stream) -> bool:
    isatty = getattr(stream, "isatty", None)
    try:
        return bool(isatty and isatty())
    except (ValueError, OSError):  # a closed stream
        return False


def format_seconds(s: float) -> str:
    """``42 s``, ``3 min 20 s``, ``1 h 05 min`` (rounded; for people, not for parsing)."""
    s = max(0.0, float(s))
    if s < 60:
        return f"{s:.0f} s"
    if s < 3600:
        return f"{int(s // 60)} min {int(s % 60):02d} s"
    return f"{int(s // 3600)} h {int(s % 3600 // 60):02d} min"


def time_left(elapsed: float, done: float, total: float | None, expected: float | None = None) -> float | None:
    """Estimated seconds left: linear in the work done, else the rest of ``expected``, else None."""
    if total and done > 0:
        return elapsed * max(total - done, 0.0) / done
    if expected is not None:
        return max(expected - elapsed, 0.0)
    return None


def message(text: str, stream=None) -> None:
    """One line of progress text (nothing when quiet)."""
    if _state["quiet"]:
        return
    stream = _stream(stream)
    if _live(stream):
        stream.write("\r\033[K")
    print(text, file=stream, flush=True)


class Task:
    """A unit of long work with an optional ``total`` (in any unit: steps, grains, load cases)."""

    def __init__(self, label: str, total: float | None = None, expected_seconds: float | None = None,
                 stream=None, unit: str | None = None):
        self.label = label
        self.total = total
        self.unit = unit
        self.expected = expected_seconds
        self.done = 0.0
        self.info = ""
        self.stream = _stream(stream)
        self.live = _live(self.stream) and not _state["quiet"]
        self.t0 = time.perf_counter()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = None

    # -- the line -----------------------------------------------------------------------------
    def line(self) -> str:
        """The status text: label, done/total, elapsed, time left."""
        el = time.perf_counter() - self.t0
        parts = [self.label]
        if self.total:
            # "3 of 7 members": what the numbers count is part of the line
            parts.append(f"{self.done:g} of {self.total:g}" + (f" {self.unit}" if self.unit else ""))
        if self.info:
            parts.append(self.info)
        parts.append(f"{format_seconds(el)} elapsed")
        left = time_left(el, self.done, self.total, self.expected)
        if left is not None:
            est = "" if self.total and self.done else " (estimate)"
            parts.append(f"about {format_seconds(left)} left{est}")
        return ", ".join(parts)

    def _draw(self) -> None:
        if _state["stack"] and _state["stack"][-1] is not self:
            return  # an inner task owns the line
        with self._lock:
            self.stream.write("\r\033[K" + self.line())
            self.stream.flush()

    def _redraw_loop(self) -> None:
        while not self._stop.wait(REDRAW_S):
            self._draw()

    # -- the API ------------------------------------------------------------------------------
    def set_info(self, text: str) -> None:
        """Counts shown in the live line after ``done/total`` (e.g. "2 running, 1 failed")."""
        self.info = text

    def advance(self, amount: float = 1.0, note: str | None = None, important: bool = False) -> None:
        """``amount`` more of the total is done; ``note``: a line to keep above the live line
        (:meth:`note`; ``important``: written where there is no terminal too)."""
        self.done += amount
        if note:
            self.note(note, important)
        elif self.live:
            self._draw()

    def note(self, text: str, important: bool = False) -> None:
        """A line of text that stays above the live line (a step finished); where there is no
        terminal only an ``important`` one (a failure) is written."""
        if _state["quiet"]:
            return
        if self.live:
            with self._lock:
                self.stream.write("\r\033[K" + text + "\n")
            self._draw()
        elif important:
            print(text, file=self.stream, flush=True)

    def _start(self) -> None:
        _state["stack"].append(self)
        if _state["quiet"]:
            return
        if self.live:
            self._draw()
            self._thread = threading.Thread(target=self._redraw_loop, daemon=True)
            self._thread.start()

    def _finish(self, ok: bool) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        if self in _state["stack"]:
            _state["stack"].remove(self)
        if _state["quiet"]:
            return
        el = format_seconds(time.perf_counter() - self.t0)
        end = f"{self.label}: {'done' if ok else 'stopped'} in {el}"
        if self.live:
            with self._lock:
                self.stream.write("\r\033[K" + end + "\n")
                self.stream.flush()
            if _state["stack"] and _state["stack"][-1].live:
                _state["stack"][-1]._draw()


@contextmanager
def task(label: str, total: float | None = None, *, expected_seconds: float | None = None, stream=None,
         unit: str | None = None):
    """A :class:`Task` shown while the block runs; its end line says whether it finished.  ``unit``
    names what ``total`` counts ("members", "units of work (...)")."""
    t = Task(label, total, expected_seconds, stream, unit)
    t._start()
    ok = False
    try:
        yield t
        ok = True
    finally:
        t._finish(ok)
