"""Progress of a run or a report, on a terminal and in a log file alike (tqdm for both).

* ``Progress(total, desc)``: on a terminal, tqdm's bar; when the stream is not a terminal (``make bench >
  log``, CI), a plain line every ``interval`` seconds (default 5 s) with the items done, the rate and the
  time left, e.g. ``uuvbench run: 1200/4054 jobs (30%), 21.4 jobs/s, 2m13s left``, and a closing line with
  the total time. tqdm formats the times in both modes.
* ``stage(name)``: a context manager that prints ``<desc>: <name> ...`` on entry and ``<name> done in
  1.23 s`` on exit, for the stages of ``uuvbench report``.

Everything goes to ``sys.stderr`` unless a stream is given, so stdout keeps only the verbs' results.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TextIO

from tqdm import tqdm

__all__ = ["Progress", "stage", "is_terminal"]


def is_terminal(stream: TextIO) -> bool:
    """Whether ``stream`` is an interactive terminal (False for files, pipes and closed streams)."""
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


class Progress:
    """Count items done out of ``total``; show a bar on a terminal, else a line every ``interval`` s.

    ``enabled=False`` shows nothing. ``tty`` forces a mode (None: ask the stream). ``clock`` (s) is
    ``time.monotonic`` unless a test gives another.
    """

    def __init__(self, total: int, desc: str, *, unit: str = "job", stream: TextIO | None = None,
                 enabled: bool = True, tty: bool | None = None, interval: float = 5.0,
                 clock: Callable[[], float] = time.monotonic):
        if int(total) != total or total < 0:
            raise ValueError(f"Progress total must be a non-negative integer, got {total!r}")
        if not (interval > 0):
            raise ValueError(f"Progress interval must be > 0 s, got {interval!r}")
        self.total, self.desc, self.unit = int(total), desc, unit
        self.stream = stream if stream is not None else sys.stderr
        self.enabled, self.interval, self.clock = enabled, float(interval), clock
        self.tty = is_terminal(self.stream) if tty is None else bool(tty)
        self.done = 0
        self._start = clock()
        self._last_line = self._start
        self._bar = None
        self._closed = False
        if enabled and self.tty:
            self._bar = tqdm(total=self.total, desc=desc, unit=unit, file=self.stream, mininterval=0.5)

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def line(self) -> str:
        """The status line of the non-terminal mode: done/total, share, rate and time left."""
        elapsed = max(self.clock() - self._start, 0.0)
        share = f" ({100.0 * self.done / self.total:.0f}%)" if self.total else ""
        rate = self.done / elapsed if elapsed > 0 else 0.0
        left = (self.total - self.done) / rate if rate > 0 else None
        eta = f"{tqdm.format_interval(left)} left" if left is not None else "time left unknown"
        return (f"{self.desc}: {self.done}/{self.total} {self.unit}s{share}, {rate:.3g} {self.unit}s/s, {eta}, "
                f"{tqdm.format_interval(elapsed)} elapsed")

    def update(self, n: int = 1) -> None:
        """``n`` more items done."""
        self.done += int(n)
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.update(int(n))
            return
        now = self.clock()
        if now - self._last_line >= self.interval and self.done < self.total:
            self._last_line = now
            print(self.line(), file=self.stream, flush=True)

    def close(self) -> None:
        """End the bar, or print the closing line (non-terminal mode); idempotent."""
        if self._closed:
            return
        self._closed = True
        if self._bar is not None:
            self._bar.close()
        elif self.enabled:
            elapsed = max(self.clock() - self._start, 0.0)
            rate = f", {self.done / elapsed:.3g} {self.unit}s/s" if elapsed > 0 else ""
            print(f"{self.desc}: {self.done}/{self.total} {self.unit}s in {tqdm.format_interval(elapsed)}{rate}",
                  file=self.stream, flush=True)


@contextmanager
def stage(name: str, desc: str = "uuvbench report", *, stream: TextIO | None = None, enabled: bool = True,
          clock: Callable[[], float] = time.perf_counter) -> Iterator[None]:
    """Print the start and the duration of a stage (``desc: name ...`` / ``desc: name done in 1.2 s``)."""
    out = stream if stream is not None else sys.stderr
    t0 = clock()
    if enabled:
        print(f"{desc}: {name} ...", file=out, flush=True)
    yield
    if enabled:
        print(f"{desc}: {name} done in {clock() - t0:.2f} s", file=out, flush=True)
