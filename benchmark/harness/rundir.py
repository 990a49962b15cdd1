"""A run directory: refuse to write over an earlier run unless told how, and one run at a time.

* ``prepare(out, resume, force)``: a directory that already holds a run (``manifest.json``, ``runs.parquet``
  or ``shards/``) needs ``resume`` (continue it: the rows are kept) or ``force`` (replace it: the earlier
  run's rows and its report are deleted); without either, ``RunDirError`` says so. The report of a run
  being resumed is deleted too, since its rows are about to change. Only the files a run or ``uuvbench
  report`` writes are deleted (``RUN_FILES``, ``RUN_DIRS``, ``REPORT_FILES``, ``REPORT_GLOBS``,
  ``REPORT_DIRS``); anything else in the directory stays.
* ``RunLock(out)``: the lock file ``run.lock`` (created with O_EXCL; it holds the pid, host and start time).
  A second run into the same directory while the first is alive gets ``RunDirError``; a lock left by a run
  that died (its pid is gone on this host) is taken over, with a warning.
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import sys
from pathlib import Path as FsPath

from .manifest import now

__all__ = ["RunDirError", "RunLock", "prepare", "holds_run", "LOCK_NAME", "RUN_FILES", "RUN_DIRS", "REPORT_FILES",
           "REPORT_GLOBS", "REPORT_DIRS"]

LOCK_NAME = "run.lock"
RUN_FILES = ("runs.parquet", "manifest.json", "paths.parquet")
RUN_DIRS = ("shards", "orphans")
REPORT_FILES = ("summary.md", "summary.html", "plotly.min.js", "compare.md", "compare.html")
REPORT_GLOBS = ("table_*.csv", "*.png")
REPORT_DIRS = ("scenarios",)


class RunDirError(ValueError):
    """The run directory cannot be used as asked (an earlier run without --resume/--force, another run
    writing into it, or --resume with --force)."""


def holds_run(out: FsPath) -> bool:
    """Whether ``out`` holds (part of) an earlier run."""
    out = FsPath(out)
    return any((out / f).exists() for f in ("manifest.json", "runs.parquet")) or (out / "shards").is_dir()


def _remove_report(out: FsPath) -> None:
    for f in REPORT_FILES:
        (out / f).unlink(missing_ok=True)
    for pattern in REPORT_GLOBS:
        for p in out.glob(pattern):
            if p.is_file():
                p.unlink()
    for d in REPORT_DIRS:
        shutil.rmtree(out / d, ignore_errors=True)


def prepare(out: str | os.PathLike, resume: bool = False, force: bool = False) -> None:
    """Make ``out`` ready for a run (see the module docstring); creates it when missing."""
    out = FsPath(out)
    if resume and force:
        raise RunDirError("--resume and --force exclude each other: --resume continues the run in "
                          f"{out}, --force deletes it and starts again")
    if out.exists() and not out.is_dir():
        raise RunDirError(f"--out {out} is a file, not a directory")
    if holds_run(out) and not (resume or force):
        raise RunDirError(f"{out} already holds a run: pass --resume to continue it, --force to delete it and "
                          "run again, or choose another --out")
    if force:
        for f in RUN_FILES:
            (out / f).unlink(missing_ok=True)
        for d in RUN_DIRS:
            shutil.rmtree(out / d, ignore_errors=True)
    if force or (resume and holds_run(out)):
        _remove_report(out)
    out.mkdir(parents=True, exist_ok=True)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by someone else
        return True
    return True


class RunLock:
    """``with RunLock(out):`` holds ``out/run.lock`` for the duration of a run (see the module docstring)."""

    def __init__(self, out: str | os.PathLike):
        self.path = FsPath(out) / LOCK_NAME
        self.held = False

    def _create(self) -> bool:
        try:
            fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        except FileExistsError:
            return False
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            json.dump({"pid": os.getpid(), "host": socket.gethostname(), "started": now()}, f)
        return True

    def _holder(self) -> dict:
        try:
            return json.loads(self.path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return {}

    def acquire(self) -> None:
        """Take the lock (RunDirError when another live run holds it or the directory cannot be written)."""
        out = self.path.parent
        if out.exists() and not out.is_dir():
            raise RunDirError(f"--out {out} is a file, not a directory")
        try:
            out.mkdir(parents=True, exist_ok=True)
            created = self._create()
        except OSError as e:
            raise RunDirError(f"--out {out}: cannot write there ({e.strerror or e})") from None
        if created:
            self.held = True
            return
        h = self._holder()
        same_host = h.get("host") == socket.gethostname()
        pid = h.get("pid")
        if isinstance(pid, int) and same_host and not _alive(pid):
            print(f"uuvbench: warning: taking over {self.path} left by run pid {pid} (started {h.get('started')}),"
                  " which is no longer running", file=sys.stderr)
            self.path.unlink(missing_ok=True)
            if self._create():
                self.held = True
                return
            h = self._holder()
        raise RunDirError(f"another uuvbench run (pid {h.get('pid', '?')} on {h.get('host', '?')}, started "
                          f"{h.get('started', '?')}) is writing into {self.path.parent}; wait for it to end or "
                          f"choose another --out (if no such run is alive, delete {self.path})")

    def release(self) -> None:
        if self.held:
            self.path.unlink(missing_ok=True)
            self.held = False

    def __enter__(self) -> RunLock:
        self.acquire()
        return self

    def __exit__(self, *exc) -> None:
        self.release()
