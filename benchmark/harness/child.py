"""A worker process of the ``process`` backend: ``python -m benchmark.harness.child IN_FD OUT_FD PARENT_PID``.

Started by ``benchmark.harness.pool``, which holds the other ends of the two pipes. The messages (frames of
``benchmark.harness.channel``):

* runner -> worker: ``("init", sys_path, WorkerSettings, main_ref)`` first (``main_ref``: the runner's main
  module, run here when jobs need it, see ``_run_parent_main``), then ``("chunk", [Job, ...])`` whenever the
  worker has no job left, and ``("stop",)``;
* worker -> runner: ``("ready", pid)``; per job ``("start", job_id, t)``, then ``("arm", job_id, phase, limit,
  t)`` before each time-limited call (phase ``setup``, ``plan`` or ``metrics``; limit in s) and
  ``("arm", job_id, "", None, t)`` after the last one, then ``("row", row)``; ``t`` is the worker's
  ``time.monotonic()`` (s; the system-wide monotonic clock, the runner's too).

The runner owns the hard time limit (a call still running ``grace`` s past its limit has this process killed),
so the limit holds even when a method spins in native code that keeps the GIL. The worker ignores SIGINT (the
interrupt of a run is the runner's: a KeyboardInterrupt seen here was raised by a method and becomes that job's
``error`` row) and dies with its parent: PR_SET_PDEATHSIG (SIGKILL) on Linux, a thread watching the parent's
pid elsewhere, and the end of its job pipe. It leaves with ``os._exit``, so that a thread or an ``atexit``
handler left behind by a method cannot keep it alive.

Only the standard library is imported before the ``init`` message has set ``sys.path`` (the runner's).
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time

__all__ = ["main", "die_with_parent"]

_PR_SET_PDEATHSIG = 1  # linux/prctl.h


def die_with_parent(parent_pid: int, poll: float = 0.5) -> None:
    """End this process when ``parent_pid`` is no longer its parent: at once on Linux (the kernel sends SIGKILL
    when the parent dies, even to a process stuck in native code), within ``poll`` s elsewhere (a daemon thread;
    it needs the GIL, the job pipe's end is the other backstop)."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):  # pragma: no cover - a libc without prctl: the thread below remains
            pass
    if os.getppid() != parent_pid:  # the parent died before the request above was in place
        os._exit(0)

    def watch() -> None:
        while True:
            time.sleep(poll)
            if os.getppid() != parent_pid:
                os._exit(0)

    threading.Thread(target=watch, daemon=True, name="uuvbench-parent-watch").start()


def _run_parent_main(main_ref: tuple[str, str] | None) -> None:
    """Run the runner's main module (``("name", module)`` or ``("path", file)``) as ``__mp_main__``, as
    multiprocessing's spawn does, so that methods a script registers at import exist here too (jobs whose
    ``module`` is ``__main__``). Code under ``if __name__ == "__main__":`` does not run."""
    if main_ref is None:
        return
    import runpy

    how, where = main_ref
    if how == "name":
        runpy.run_module(where, run_name="__mp_main__", alter_sys=False)
    else:
        runpy.run_path(where, run_name="__mp_main__")


def _serve(in_fd: int, out_fd: int) -> None:
    from benchmark.harness import channel

    kind, sys_path, settings, main_ref = channel.recv(in_fd)
    if kind != "init":
        raise RuntimeError(f"the first message must be 'init', got {kind!r}")
    sys.path[:] = list(dict.fromkeys([*sys_path, *sys.path]))
    _run_parent_main(main_ref)

    from benchmark.harness import worker

    def monitor(job_id: str, phase: str, limit: float | None) -> None:
        channel.send(out_fd, ("arm", job_id, phase, limit, time.monotonic()))

    worker.set_monitor(monitor)
    channel.send(out_fd, ("ready", os.getpid()))
    while True:
        try:
            msg = channel.recv(in_fd)
        except channel.ChannelClosed:
            return
        if msg[0] == "stop":
            return
        for job in msg[1]:
            channel.send(out_fd, ("start", job.job_id, time.monotonic()))
            # a method that blocked SIGALRM and returned must not disable the next job's time limit
            signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGALRM})
            row = worker.run_job(job, settings)
            try:
                channel.send(out_fd, ("row", row))
            except Exception as e:  # noqa: BLE001 - a value that does not pickle: the row says so
                channel.send(out_fd, ("row", worker.error_row(
                    job, "error", f"harness: the row does not pickle: {type(e).__name__}: {e}", settings)))


def main(argv: list[str] | None = None) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    args = sys.argv[1:] if argv is None else argv
    in_fd, out_fd, parent_pid = (int(a) for a in args[:3])
    die_with_parent(parent_pid)
    code = 0
    try:
        _serve(in_fd, out_fd)
    except BrokenPipeError:  # the runner is gone
        code = 0
    except BaseException:  # noqa: BLE001 - a harness fault in this process: say what, then leave
        import traceback

        traceback.print_exc()
        code = 70
    finally:
        for s in (sys.stdout, sys.stderr):
            try:
                s.flush()
            except Exception:  # noqa: BLE001
                pass
    os._exit(code)


if __name__ == "__main__":
    main()
