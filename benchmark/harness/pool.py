"""The ``process`` backend: the harness's own pool of worker processes, in which one job's fate is its own.

Each worker (``benchmark.harness.child``, a fresh interpreter) receives a chunk of jobs over a pipe and tells
the runner, over a second pipe, which job it starts, each time-limited call it begins (phase and limit) and
each row it finishes, one row at a time. So the runner always knows which job a worker is on, and:

* a worker that dies (``os._exit``, a signal, a crash in C, the kernel's OOM killer) costs only the job it was
  running: that job's row is ``crashed`` with the exit code or the signal; the jobs of its chunk without a row
  go back to the queue, for a fresh worker;
* a limited call still running ``grace`` s past its limit, which the worker's own SIGALRM could not interrupt
  (native code that never returns to the interpreter, with or without the GIL), has its worker killed
  (SIGKILL) and replaced: the job's row is ``timeout`` (``error`` when it was the harness's metrics); a job
  that runs past ``(warmup + repeats + 3) * (time_limit + grace)`` in all is ended the same way;
* workers never outlive the runner (see ``benchmark.harness.child``) and ignore SIGINT: the runner handles
  the interrupt, kills them and keeps the rows it has.

The pool's workers are started from the calling thread: on Linux a worker dies when that thread ends
(PR_SET_PDEATHSIG), so call ``ProcessPool.run`` from a thread that lives as long as the run (the main one).
"""

from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path as FsPath

from . import channel
from .jobs import Job
from .timing import THREAD_ENV
from .worker import WorkerSettings, error_row

__all__ = ["ProcessPool", "WorkerStartError", "describe_exit"]

OnRows = Callable[[list[dict]], None]
#: the directory that holds the ``benchmark`` package (put on a worker's PYTHONPATH so that it starts anywhere)
_ROOT = str(FsPath(__file__).resolve().parents[2])
#: deaths in a row with no row between them before the pool gives up (a broken environment, not a job)
_MAX_FRUITLESS = 3


def _main_ref() -> tuple[str, str] | None:
    """How a worker finds this process's main module (for methods a script registers): its module name when
    run with ``-m``, else its file; None for a package's ``__main__`` (e.g. ``python -m pytest``) or none."""
    main = sys.modules.get("__main__")
    name = getattr(getattr(main, "__spec__", None), "name", None)
    if name:
        return None if name == "__main__" or name.endswith(".__main__") else ("name", name)
    path = getattr(main, "__file__", None)
    return ("path", os.path.abspath(path)) if path and path.endswith(".py") else None


class WorkerStartError(RuntimeError):
    """Worker processes keep dying without finishing a job (a harness or environment fault, not a job's)."""


def describe_exit(code: int | None) -> str:
    """``exited with code 3`` or ``killed by signal SIGSEGV (11)`` for a Popen return code."""
    if code is None:
        return "did not exit"
    if code < 0:
        try:
            name = signal.Signals(-code).name
        except ValueError:
            name = "signal"
        return f"killed by signal {name} ({-code})"
    return f"exited with code {code}"


@dataclass(eq=False)
class _Worker:
    proc: subprocess.Popen
    wfd: int                                   # runner -> worker (jobs)
    rfd: int                                   # worker -> runner (messages)
    jobs: deque = field(default_factory=deque)  # jobs sent to it without a row yet, in order
    reader: channel.FrameReader = field(default_factory=channel.FrameReader)
    current: Job | None = None                 # the job it said it started
    started: float = 0.0                       # monotonic time (s) the current job started
    phase: str = ""                            # the limited call running: setup | plan | metrics
    limit: float | None = None                 # its limit (s)
    armed: float | None = None                 # monotonic time (s) it started; None = no limited call
    ready: bool = False


class ProcessPool:
    """``n_workers`` worker processes running chunks of jobs; ``on_rows(rows)`` is called with each row."""

    def __init__(self, n_workers: int, settings: WorkerSettings, on_rows: OnRows, poll: float = 0.5,
                 python: str = sys.executable):
        """``poll`` (s): the longest wait between checks of the deadlines; ``python``: the interpreter the
        workers run (the runner's own)."""
        if n_workers < 1:
            raise ValueError(f"n_workers must be >= 1, got {n_workers}")
        self.n_workers, self.settings, self.on_rows, self.poll = n_workers, settings, on_rows, poll
        self.python = python
        self._workers: list[_Worker] = []
        self._queue: deque[list[Job]] = deque()
        self._fruitless = 0
        self._main: tuple[str, str] | None = None
        t = settings.timing
        self._limit = t.time_limit if t.time_limit else None
        self._job_budget = None if self._limit is None else (t.warmup + t.repeats + 3) * (self._limit + t.grace)
        #: workers started, and those the pool replaced (dead or killed), for the record
        self.started = 0
        self.replaced = 0

    # -- the loop ----------------------------------------------------------------------------------------
    def run(self, chunks: list[list[Job]]) -> None:
        """Run every job of ``chunks``; returns when each has a row. On any exception (KeyboardInterrupt
        included) the workers are killed before it propagates."""
        self._queue = deque(list(c) for c in chunks if c)
        self._main = _main_ref() if any(j.module == "__main__" for c in self._queue for j in c) else None
        try:
            while self._queue or self._workers:
                self._fill()
                if self._workers:
                    self._wait()
                    self._enforce(time.monotonic())
        finally:
            for w in list(self._workers):
                self._kill(w)

    def _fill(self) -> None:
        for w in list(self._workers):
            if not w.jobs:
                if self._queue:
                    self._assign(w, self._queue.popleft())
                else:
                    self._retire(w)
        while self._queue and len(self._workers) < self.n_workers:
            self._assign(self._spawn(), self._queue.popleft())

    def _wait(self) -> None:
        now = time.monotonic()
        deadlines = [d for d in (self._deadline(w) for w in self._workers) if d is not None]
        timeout = max(0.0, min([self.poll, *(d - now for d in deadlines)]))
        by_fd = {w.rfd: w for w in self._workers}
        ready, _, _ = select.select(list(by_fd), [], [], timeout)
        for fd in ready:
            w = by_fd[fd]
            try:
                data = os.read(fd, 1 << 20)
            except OSError:
                data = b""
            if not data:
                self._reap(w)
                continue
            for msg in w.reader.feed(data):
                self._message(w, msg)

    def _message(self, w: _Worker, msg: tuple) -> None:
        kind, now = msg[0], time.monotonic()
        if kind == "ready":
            w.ready = True
        elif kind == "start":
            w.current = next((j for j in w.jobs if j.job_id == msg[1]), None)
            w.started, w.armed = min(now, msg[2]), None
        elif kind == "arm":
            _, _, phase, limit, t = msg
            # the worker's clock: when the call began, however late the message is read (never in the future)
            w.phase, w.limit, w.armed = (phase, limit, min(now, t)) if phase else (w.phase, w.limit, None)
        elif kind == "row":
            row = msg[1]
            for j in w.jobs:
                if j.job_id == row.get("job_id"):
                    w.jobs.remove(j)
                    break
            w.current, w.armed = None, None
            self._fruitless = 0
            self.on_rows([row])
        else:  # pragma: no cover - a protocol error is a harness bug
            raise RuntimeError(f"unknown message {kind!r} from worker {w.proc.pid}")

    # -- limits --------------------------------------------------------------------------------------------
    def _deadline(self, w: _Worker) -> float | None:
        """When the pool ends ``w``'s current job (monotonic s), None when nothing limits it."""
        if w.current is None or self._limit is None:
            return None
        out = w.started + self._job_budget
        if w.armed is not None and w.limit:
            out = min(out, w.armed + w.limit + self.settings.timing.grace)
        return out

    def _enforce(self, now: float) -> None:
        for w in list(self._workers):
            d = self._deadline(w)
            if d is not None and now > d:
                self._time_out(w, now)

    def _time_out(self, w: _Worker, now: float) -> None:
        job = w.current
        whole = w.armed is None or now <= w.armed + (w.limit or 0.0) + self.settings.timing.grace
        held = now - (w.started if whole else w.armed)
        self._kill(w)
        how = f"the in-process limit could not stop it; worker replaced, killed after {held:.2f} s"
        if whole:
            status, msg = "timeout", f"the job ran past {self._job_budget:g} s in all ({how})"
        elif w.phase == "metrics":
            status, msg = "error", f"harness: metrics exceeded the {w.limit} s limit ({how})"
        else:
            status, msg = "timeout", f"{w.phase} exceeded the {w.limit} s limit ({how})"
        self._requeue(w, job)
        self.on_rows([self._row(w, job, status, msg)])

    # -- workers -------------------------------------------------------------------------------------------
    def _spawn(self) -> _Worker:
        r_job, w_job = os.pipe()
        r_msg, w_msg = os.pipe()
        env = {**os.environ, **THREAD_ENV,
               "PYTHONPATH": os.pathsep.join(p for p in (_ROOT, os.environ.get("PYTHONPATH", "")) if p)}
        try:
            proc = subprocess.Popen(
                [self.python, "-m", "benchmark.harness.child", str(r_job), str(w_msg), str(os.getpid())],
                pass_fds=(r_job, w_msg), env=env, stdin=subprocess.DEVNULL, start_new_session=True)
        except BaseException:
            for fd in (w_job, r_msg):
                os.close(fd)
            raise
        finally:
            os.close(r_job)
            os.close(w_msg)
        w = _Worker(proc, w_job, r_msg)
        self._workers.append(w)
        self.started += 1
        self._send(w, ("init", list(sys.path), self.settings, self._main))
        return w

    def _send(self, w: _Worker, msg: tuple) -> None:
        try:
            channel.send(w.wfd, msg)
        except OSError:  # it died: the end of its message pipe says so, and _reap acts on it
            pass

    def _assign(self, w: _Worker, chunk: list[Job]) -> None:
        w.jobs.extend(chunk)
        self._send(w, ("chunk", chunk))

    def _requeue(self, w: _Worker, done: Job | None) -> None:
        """The jobs of ``w`` without a row, ``done`` excepted, back to the front of the queue."""
        rest = [j for j in w.jobs if j is not done]
        w.jobs.clear()
        if rest:
            self._queue.appendleft(rest)

    def _reap(self, w: _Worker) -> None:
        """``w`` closed its message pipe: it is exiting. Its current job (if any) is ``crashed``."""
        code = self._close(w, kill_after=5.0)
        self.replaced += 1
        job = w.current
        self._requeue(w, job)
        if job is not None:
            during = f" during {w.phase}" if w.armed is not None else ""
            self.on_rows([self._row(w, job, "crashed", f"the worker process died on this job{during}: "
                                    f"{describe_exit(code)}")])
            return
        self._fruitless += 1
        if self._fruitless >= _MAX_FRUITLESS:
            when = "at start-up" if not w.ready else "between jobs"
            raise WorkerStartError(f"{self._fruitless} worker processes in a row died {when} without finishing "
                                   f"a job (the last {describe_exit(code)}); their output is above")

    def _row(self, w: _Worker, job: Job, status: str, message: str) -> dict:
        """The row of a job the pool ends (or saw end), with the worker's pid."""
        row = error_row(job, status, message, self.settings)
        row["pid"] = w.proc.pid
        return row

    def _retire(self, w: _Worker) -> None:
        self._send(w, ("stop",))
        self._close(w, kill_after=5.0)

    def _kill(self, w: _Worker) -> None:
        self._close(w, kill_after=0.0)

    def _close(self, w: _Worker, kill_after: float) -> int | None:
        """Close ``w``'s pipes and wait for it (SIGKILL after ``kill_after`` s); its return code."""
        if w in self._workers:
            self._workers.remove(w)
        for fd in (w.wfd, w.rfd):
            try:
                os.close(fd)
            except OSError:
                pass
        try:
            return w.proc.wait(timeout=kill_after) if kill_after > 0 else self._force(w)
        except subprocess.TimeoutExpired:
            return self._force(w)

    @staticmethod
    def _force(w: _Worker) -> int | None:
        try:
            w.proc.kill()
        except OSError:
            pass
        return w.proc.wait()
