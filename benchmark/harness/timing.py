"""Timing of ``plan`` and per-call time limits inside a worker.

* ``pin_threads()``: one BLAS/OpenMP thread per worker (environment variables for libraries loaded later,
  threadpoolctl for those already loaded) — the harness parallelises over jobs, not inside numpy.
* ``call_with_limit(fn, seconds)``: runs ``fn()``; raises ``JobTimeout`` when it runs past the limit. On a
  process's main thread (the process backend's workers, serial runs) a SIGALRM interrupts the call (sleeping
  or looping in Python); elsewhere (dask worker threads) the call runs on a helper thread that is abandoned on
  time-out.
* The hard limit, for a call held in native code that never returns to the interpreter (so the alarm cannot
  fire, and a thread of the worker could not run either when the call keeps the GIL), is the runner's: the
  ``process`` backend's pool kills the worker past the limit plus ``grace`` (``benchmark.harness.pool``).
* ``INTERRUPT`` / ``method_fault``: which BaseExceptions are a method's fault (recorded on its row) and which
  belong to the run (its own interrupt, the time limit).
* ``time_plan``: warm-up calls, then timed calls (``time.perf_counter``) until ``repeats`` or the time
  ``budget`` (s) is spent (at least ``min_repeats``); median and min recorded. The worker decides the
  warm-up count (see ``benchmark.worker``): ``warmup`` calls on a method's first job in a process, and on
  later jobs only while the method's last call took less than ``budget`` (a slow method's own caches are
  warm by then and a second call would double the run time for nothing).
"""

from __future__ import annotations

import math
import os
import signal
import statistics
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

__all__ = ["THREAD_ENV", "JobTimeout", "TimingSettings", "INTERRUPT", "method_fault", "pin_threads",
           "call_with_limit", "time_plan"]

_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS",
                "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS")
#: environment of a worker process: one thread per BLAS/OpenMP pool, set before numpy is imported there
THREAD_ENV: dict[str, str] = {v: "1" for v in _THREAD_VARS}
_pinned = False


class JobTimeout(BaseException):
    """A call ran past its time limit. A BaseException (like KeyboardInterrupt), so that a method's own
    ``except Exception`` cannot swallow it."""


#: set by the runner when the run itself is interrupted (SIGINT or SIGTERM reached the main process, see
#: ``benchmark.harness.runner``); while it is clear, a KeyboardInterrupt was raised by a method
INTERRUPT = threading.Event()


def method_fault(e: BaseException) -> bool:
    """Whether ``e``, raised while a job ran, is the job's own failure (to be recorded on its row): every
    exception except the time limit (``JobTimeout``) and the run's interrupt (a KeyboardInterrupt while
    ``INTERRUPT`` is set). SystemExit, GeneratorExit and a KeyboardInterrupt raised by a method are faults."""
    if isinstance(e, JobTimeout):
        return False
    return not (isinstance(e, KeyboardInterrupt) and INTERRUPT.is_set())


@dataclass(frozen=True)
class TimingSettings:
    """warmup: untimed plan calls per job; repeats: at most this many timed calls; min_repeats: at least
    this many; budget (s): no further timed call once the timed calls add up to this; time_limit (s): the
    limit of each single call (plan, or the metrics), None for none; grace (s): extra time the runner gives
    a call held in native code before it kills the worker (``process`` backend)."""

    warmup: int = 1
    repeats: int = 5
    min_repeats: int = 1
    budget: float = 0.05
    time_limit: float | None = 30.0
    grace: float = 5.0


def pin_threads() -> None:
    """Limit BLAS/OpenMP pools to one thread in this process (idempotent)."""
    global _pinned
    if _pinned:
        return
    for var in _THREAD_VARS:
        os.environ[var] = "1"
    try:
        from threadpoolctl import threadpool_limits
        threadpool_limits(limits=1)
    except Exception:  # pragma: no cover - threadpoolctl is a dependency; never fail a run over it
        pass
    _pinned = True


# -- per-call time limit ---------------------------------------------------------------------------------------
def _alarm_handler(signum, frame):
    raise JobTimeout()


def call_with_limit(fn: Callable[[], Any], seconds: float | None) -> Any:
    """``fn()``, or ``JobTimeout`` when it has not returned after ``seconds`` (None or <= 0: no limit)."""
    if seconds is None or seconds <= 0 or not math.isfinite(seconds):
        return fn()
    if threading.current_thread() is threading.main_thread() and hasattr(signal, "setitimer"):
        old = signal.signal(signal.SIGALRM, _alarm_handler)
        signal.setitimer(signal.ITIMER_REAL, seconds)
        try:
            return fn()
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0.0)
            signal.signal(signal.SIGALRM, old)
    box: dict[str, Any] = {}

    def target():
        try:
            box["value"] = fn()
        except BaseException as e:  # noqa: BLE001 - handed back to the caller
            box["error"] = e

    t = threading.Thread(target=target, daemon=True, name="uuvbench-plan")
    t.start()
    t.join(seconds)
    if t.is_alive():
        raise JobTimeout()
    if "error" in box:
        raise box["error"]
    return box["value"]


# -- timing ------------------------------------------------------------------------------------------------------
def time_plan(plan: Callable[[], Any], settings: TimingSettings,
              guard: Callable[[float], None] | None = None,
              warmup: int | None = None) -> tuple[Any, dict[str, float | int]]:
    """Run ``plan`` ``warmup`` (default ``settings.warmup``) times untimed, then time it; returns (first
    timed result, timings).

    ``guard(limit)`` (optional) is called before each call with the call's limit (the runner's hard limit).
    timings: plan_time (median, s), plan_time_min (s), plan_time_first (s, the first call, warm-up or timed:
    the plan of a scenario the caller has not planned before), plan_time_warmup (s, first warm-up call, NaN
    when none), n_warmup, n_timed. Each call is subject to ``settings.time_limit`` (``JobTimeout``).
    """
    warmup = settings.warmup if warmup is None else warmup
    limit = settings.time_limit

    def one() -> tuple[Any, float]:
        if guard is not None:
            guard(limit)
        t0 = time.perf_counter()
        r = call_with_limit(plan, limit)
        return r, time.perf_counter() - t0

    t_warm = math.nan
    for k in range(max(warmup, 0)):
        _, dt = one()
        if k == 0:
            t_warm = dt
    result, dt = one()
    times = [dt]
    t_first = t_warm if warmup > 0 else dt
    while len(times) < settings.repeats and (len(times) < settings.min_repeats or sum(times) < settings.budget):
        times.append(one()[1])
    return result, {"plan_time": statistics.median(times), "plan_time_min": min(times), "plan_time_first": t_first,
                    "plan_time_warmup": t_warm, "n_warmup": max(warmup, 0), "n_timed": len(times)}
