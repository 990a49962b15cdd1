"""What a worker does with a job: rebuild the scenario and the method, time ``plan``, grade the path.

One method instance per (method, parameters) per worker process: ``setup()`` runs once there and its time
is the row's ``setup_time`` (the same value on every row that worker produced for the method). Warm-up:
``timing.warmup`` untimed calls on the method's first job in the process; on later jobs only when the
method's previous call took less than ``timing.budget`` (column ``n_warmup`` says what was done);
``plan_time_first`` is the job's first call, on a scenario the method instance has not planned before.
Nothing a method reports is graded: the metrics come from ``benchmark.metrics`` on the returned ``Path``, and
the verdict (``valid``, ``invalid_reason``) from the registry's checks on them, the same rule for every method.
Every ok path is handed to the shard writer exactly (``benchmark.harness.pathstore``; column ``exact_path``),
and every attempted row gets the physical reference of its scenario (``benchmark.reference``), computed once
per scenario per worker process. A job of an encounter family (``job.encounter`` set) flies the sonar
encounter instead (``benchmark.harness.encounter_jobs``).
"""

from __future__ import annotations

import importlib
import json
import math
import os
import socket
import sys
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime
from typing import Any

import numpy as np

import methods
from benchmark.metrics import empty_metrics, path_metrics
from benchmark.metrics.validity import row_verdict
from methods.base import PlanResult
from scenarios import Scenario
from scenarios.families import make_scenario

from .jobs import Job
from .pathstore import PathStoreError, encode_path
from .shards import PATHS_KEY
from .timing import JobTimeout, TimingSettings, call_with_limit, method_fault, pin_threads, time_plan

__all__ = ["WorkerSettings", "run_job", "run_batch", "scenario_columns", "error_row", "set_monitor"]

_MAX_MESSAGE = 200


@dataclass(frozen=True)
class WorkerSettings:
    timing: TimingSettings = field(default_factory=TimingSettings)
    metrics: dict = field(default_factory=dict)  # metric settings (the registry's defaults for those missing)
    max_path_points: int = 400
    python_path: tuple[str, ...] = ()
    imports: tuple[str, ...] = ()
    backend: str = ""


#: per worker process: (method, params_json) -> (instance | None, setup_time, error message)
_METHODS: dict[tuple[str, str], tuple[Any, float, str]] = {}
_IMPORTED: set[str] = set()
#: per worker process: (method, params_json) -> duration (s) of its last timed plan call
_LAST: dict[tuple[str, str], float] = {}
#: per worker process: scenario identity (family, seed, index, overrides, corridor) -> (Reference | None, error)
_REFERENCES: OrderedDict[tuple, tuple[Any, str]] = OrderedDict()
_REFERENCES_MAX = 4096
#: set in a worker process of the ``process`` backend (``benchmark.harness.child``): called with (job id,
#: phase, limit s) before each time-limited call and with (job id, "", None) after the job's last one, so that
#: the runner can end a call held in native code; None elsewhere (serial, dask: the in-process limit only)
_monitor: Callable[[str, str, float | None], None] | None = None
_armed = False  # a limited call has been announced and not yet closed


def set_monitor(fn: Callable[[str, str, float | None], None] | None) -> None:
    """Install the hook told about every time-limited call of this process (None removes it)."""
    global _monitor
    _monitor = fn


def _short(e: BaseException | str) -> str:
    try:
        msg = e if isinstance(e, str) else f"{type(e).__name__}: {e}"
    except Exception:  # noqa: BLE001 - an exception whose str() raises still gets a row
        msg = type(e).__name__
    msg = " ".join(str(msg).split())
    return msg if len(msg) <= _MAX_MESSAGE else msg[: _MAX_MESSAGE - 3] + "..."


def _prepare(settings: WorkerSettings) -> None:
    pin_threads()
    for p in settings.python_path:
        if p not in sys.path:
            sys.path.insert(0, p)
    for m in settings.imports:
        if m not in _IMPORTED:
            importlib.import_module(m)
            _IMPORTED.add(m)


def _method(job: Job, settings: WorkerSettings, guard: Callable[[float | None], None] | None = None):
    """The (instance, setup time, error) of the job's method in this process: imported, built and set up on its
    first job here (``guard(limit)`` is told just before ``setup()``, the call the time limit applies to)."""
    key = (job.method, job.params_json)
    if key not in _METHODS:
        try:
            if job.module and job.module not in _IMPORTED:
                importlib.import_module(job.module)
                _IMPORTED.add(job.module)
            inst = methods.get_method(job.method, **json.loads(job.params_json))
            if guard is not None:
                guard(settings.timing.time_limit)
            t0 = time.perf_counter()
            call_with_limit(inst._ensure_setup, settings.timing.time_limit)
            _METHODS[key] = (inst, time.perf_counter() - t0, "")
        except JobTimeout:
            _METHODS[key] = (None, math.nan, f"setup exceeded the {settings.timing.time_limit} s limit")
        except BaseException as e:  # noqa: BLE001 - SystemExit, KeyboardInterrupt... raised by the method too
            if not method_fault(e):
                raise
            _METHODS[key] = (None, math.nan, "setup/import failed: " + _short(e))
    return _METHODS[key]


def scenario_columns(sc: Scenario) -> dict[str, Any]:
    """The scenario's parameters and strata labels (``meta_*``) as row columns."""
    out: dict[str, Any] = {
        "scenario": sc.name, "kappa_max": sc.kappa_max, "n_waypoints": len(sc.waypoints),
        "n_obstacles": len(sc.obstacles), "route_length": sc.route_length, "speed": sc.speed,
        "safety_radius": min((o.safety_radius for o in sc.obstacles), default=math.nan),
    }
    for k, v in sc.meta.items():
        if k in ("family", "index", "base_seed"):
            continue
        if isinstance(v, (bool, int, float, str, np.integer, np.floating)):
            out[f"meta_{k}"] = v.item() if isinstance(v, np.generic) else v
    out["scenario_seed"] = int(sc.meta.get("scenario_seed", -1))
    out["kappa_rs"] = sc.kappa_max * out["safety_radius"] if sc.obstacles else math.nan
    return out


def _identity(job: Job, settings: WorkerSettings) -> dict[str, Any]:
    from .encounter_jobs import encounter_identity

    return {"job_id": job.job_id, "method": job.method, "method_label": job.label,
            "method_params": job.params_json, "family": job.family, "index": job.index, "seed": job.seed,
            "replicate": job.replicate, "overrides": job.overrides_json, "tracked": job.track,
            **encounter_identity(job)}


def _provenance(settings: WorkerSettings) -> dict[str, Any]:
    return {"host": socket.gethostname(), "pid": os.getpid(), "backend": settings.backend,
            "finished_at": datetime.now(UTC).isoformat(timespec="milliseconds")}


_TIMING_NAN = {"setup_time": math.nan, "plan_time": math.nan, "plan_time_min": math.nan,
               "plan_time_first": math.nan, "plan_time_warmup": math.nan, "n_warmup": 0, "n_timed": 0,
               "metrics_time": math.nan}

#: the columns of a row without a graded path
_NO_VERDICT = {"valid": False, "invalid_reason": "", "exact_path": False}


def error_row(job: Job, status: str, message: str, settings: WorkerSettings,
              scenario: Scenario | None = None) -> dict[str, Any]:
    """A row without a path (status error/timeout/skipped set by the harness)."""
    row = _identity(job, settings)
    if scenario is None:
        try:
            scenario = make_scenario(job.family, job.seed, job.index, **json.loads(job.overrides_json))
        except Exception:  # noqa: BLE001 - the row says why the job could not run; the name is a fallback
            scenario = None
    if scenario is not None:
        row.update(scenario_columns(scenario))
    else:
        row["scenario"] = f"{job.family}-{job.index:05d}"
    row.update(status=status, message=_short(message), **_TIMING_NAN, **empty_metrics(), **_NO_VERDICT)
    row.update(_provenance(settings))
    return row


def _keep_path(path, n_max: int) -> dict[str, list[float]]:
    s = np.linspace(0.0, path.length, max(min(n_max, int(path.length / 0.05) + 2), 2))
    xy = path.point_at(s)
    k = path.curvature_at(s)
    return {"path_s": s.tolist(), "path_x": xy[:, 0].tolist(), "path_y": xy[:, 1].tolist(),
            "path_kappa": np.nan_to_num(k, nan=0.0, posinf=1e9, neginf=-1e9).tolist()}


def _track(path, sc: Scenario) -> dict[str, Any]:
    """The tracking metrics of the path (``track_*`` columns), or ``track_error`` saying why there are none."""
    from benchmark.sim.tracking import track_metrics  # the simulation is loaded only by workers that track

    t0 = time.perf_counter()
    try:
        vals = track_metrics(path, sc)
        out = {f"track_{k}": float(v) for k, v in vals.items()}
        out["track_error"] = ""
    except Exception as e:  # noqa: BLE001
        out = {"track_error": _short(e)}
    out["track_time"] = time.perf_counter() - t0
    return out


def _guard(job: Job, settings: WorkerSettings, phase: str) -> Callable[[float | None], None] | None:
    """``guard(limit)``: tells the runner that a call of ``phase`` with that limit (s) starts now (None when no
    runner watches this process, or there is no limit)."""
    monitor = _monitor
    if monitor is None or not settings.timing.time_limit:
        return None

    def guard(lim: float | None) -> None:
        global _armed
        _armed = True
        monitor(job.job_id, phase, lim)
    return guard


def _disarm(job: Job) -> None:
    """Tell the runner that no limited call of ``job`` runs any more (once after each armed call)."""
    global _armed
    if _armed and _monitor is not None:
        _armed = False
        _monitor(job.job_id, "", None)


def _instance(job: Job, settings: WorkerSettings):
    """``_method``, with the runner told when this process sets the method up (a first setup held in native
    code is ended like a held plan; the import before it is bounded by the pool's budget of the whole job)."""
    guard = None if (job.method, job.params_json) in _METHODS else _guard(job, settings, "setup")
    return _method(job, settings, guard)


def _reference(job: Job, settings: WorkerSettings, sc: Scenario) -> tuple[Any, str]:
    """The physical reference of the job's scenario (``benchmark.reference``), computed once per scenario per
    worker process (cached by the scenario's identity: family, seed, index, overrides, corridor; never by the
    object), under the job's time limit: (Reference, "") or (None, why there is none)."""
    corridor = settings.metrics.get("corridor")
    key = (job.family, int(job.seed), int(job.index), job.overrides_json, corridor)
    if key in _REFERENCES:
        _REFERENCES.move_to_end(key)
        return _REFERENCES[key]
    from benchmark.reference import reference

    limit = settings.timing.time_limit
    guard = _guard(job, settings, "reference")
    try:
        if guard is not None:
            guard(limit)
        out = (call_with_limit(lambda: reference(sc, corridor), limit), "")
    except JobTimeout:
        out = (None, f"reference exceeded the {limit} s limit")
    except Exception as e:  # noqa: BLE001 - a reference failure must not lose the method's row
        out = (None, "reference failed: " + _short(e))
    finally:
        _disarm(job)
    _REFERENCES[key] = out
    if len(_REFERENCES) > _REFERENCES_MAX:
        _REFERENCES.popitem(last=False)
    return out


def _reference_columns(row: dict[str, Any], job: Job, settings: WorkerSettings, sc: Scenario) -> None:
    """The reference columns of a row (``benchmark.reference.REFERENCE_COLUMNS`` and ``reference_error``), and the
    reference's witness path handed to the path store beside an ok path."""
    from benchmark.reference import REFERENCE_COLUMNS, reference_columns

    ref, err = _reference(job, settings, sc)
    if ref is None:
        row.update({c: (None if u == "bool" else "" if c == "reference_kind" else math.nan)
                    for c, u in REFERENCE_COLUMNS.items()}, reference_error=err)
        return
    length = row.get("length") if row.get("status") == "ok" else None
    row.update(reference_columns(sc, ref, row["status"], length), reference_error="")
    if row.get("status") == "ok" and ref.path is not None and PATHS_KEY in row:
        try:
            row[PATHS_KEY].append(("reference", encode_path(ref.path)))
        except PathStoreError:
            pass


def _store(row: dict[str, Any], path) -> None:
    """Hand the ok path to the shard writer exactly (``exact_path`` says whether its pieces have a stored
    form)."""
    try:
        row[PATHS_KEY] = [("method", encode_path(path))]
        row["exact_path"] = True
    except PathStoreError:
        row["exact_path"] = False


def non_finite(path) -> str:
    """'' when every piece of ``path`` has a finite length, finite end points and headings and a curvature
    bound that is not NaN; else which piece is not. Called only when the metrics fail on an ok path (its cost,
    an exact curvature maximum per piece, stays off the hot path), so that a method's garbage is named as
    such instead of blamed on the harness."""
    for i, p in enumerate(path.pieces):
        try:
            ends = np.concatenate([np.ravel(p.start), np.ravel(p.end), [p.length, p.start_heading, p.end_heading]])
            kappa = p.max_abs_curvature()
        except Exception as e:  # noqa: BLE001 - a piece that cannot even say where it is
            return f"piece {i} ({type(p).__name__}) cannot be evaluated: {_short(e)}"
        if not np.isfinite(ends).all() or kappa != kappa:
            return (f"piece {i} ({type(p).__name__}) has a non-finite length, end point, heading or curvature "
                    "(NaN or inf)")
    return ""


def _grade(row: dict[str, Any], job: Job, settings: WorkerSettings, sc: Scenario, result) -> None:
    """The outcome columns of a planned job: status and message, the metrics and the verdict of an ok path (an
    error row when they fail or run past the limit), its exact pieces for the path store, its stored samples
    and tracking metrics when the job asks for them."""
    limit = settings.timing.time_limit
    if not isinstance(result, PlanResult):
        row.update(status="error", message=f"plan returned {type(result).__name__}, not a PlanResult",
                   metrics_time=math.nan, **empty_metrics(), **_NO_VERDICT)
        return
    if result.status != "ok":
        row.update(status=result.status, message=_short(result.message), metrics_time=math.nan, **empty_metrics(),
                   **_NO_VERDICT)
        return
    t0 = time.perf_counter()
    guard = _guard(job, settings, "metrics")
    try:
        if guard is not None:
            guard(limit)
        m = call_with_limit(lambda: path_metrics(result.path, sc, **settings.metrics), limit)
        row.update(status="ok", message=_short(result.message), **m, **row_verdict("ok", m))
    except JobTimeout:
        row.update(status="error", message=f"harness: metrics exceeded the {limit} s limit", **empty_metrics(),
                   **_NO_VERDICT)
    except Exception as e:  # noqa: BLE001 - e.g. a path with NaN pieces
        bad = non_finite(result.path)  # the method's garbage is named as such; only on this failure path
        why = (f"the method returned an ok path that cannot be graded: {bad}" if bad
               else "harness: metrics failed on the path: " + _short(e))
        row.update(status="error", message=why, **empty_metrics(), **_NO_VERDICT)
    finally:
        _disarm(job)
    row["metrics_time"] = time.perf_counter() - t0
    if row["status"] == "ok":
        _store(row, result.path)
        if job.keep_path:
            row.update(_keep_path(result.path, settings.max_path_points))
        if job.track:
            row.update(_track(result.path, sc))


def _planned(job: Job, settings: WorkerSettings, sc: Scenario) -> dict[str, Any]:
    """The row of a job whose scenario is built: setup, skip, timed plan calls, grading."""
    inst, setup_time, err = _instance(job, settings)
    if inst is None:
        return error_row(job, "timeout" if "exceeded" in err else "error", err, settings, sc)
    if job.encounter:  # issue 16: an encounter family's job flies the encounter instead of plan + metrics
        from .encounter_jobs import encounter_job_row

        return encounter_job_row(job, settings, sc, inst, setup_time)

    def failed(status: str, message: str) -> dict[str, Any]:
        r = error_row(job, status, message, settings, sc)
        r["setup_time"] = setup_time
        return r

    try:
        reason = inst.skip(sc)
    except BaseException as e:  # noqa: BLE001 - a broken skip hook is the method's error, not the run's
        if not method_fault(e):
            raise
        return error_row(job, "error", "skip() failed: " + _short(e), settings, sc)
    if reason:
        r = failed("skipped", str(reason))
        _reference_columns(r, job, settings, sc)
        return r
    row = _identity(job, settings)
    row.update(scenario_columns(sc))
    try:
        key = (job.method, job.params_json)
        last = _LAST.get(key)
        warm = settings.timing.warmup if last is None or last < settings.timing.budget else 0
        result, timing = time_plan(lambda: inst.plan(sc), settings.timing, _guard(job, settings, "plan"),
                                   warmup=warm)
        _LAST[key] = timing["plan_time_min"]
    except JobTimeout:
        return failed("timeout", f"plan exceeded the {settings.timing.time_limit} s limit")
    except BaseException as e:  # noqa: BLE001 - SystemExit, KeyboardInterrupt, GeneratorExit from the method too
        if not method_fault(e):
            raise
        return failed("error", _short(e))
    row.update(setup_time=setup_time, **timing)
    _grade(row, job, settings, sc, result)
    _reference_columns(row, job, settings, sc)
    row.update(_provenance(settings))
    return row


def run_job(job: Job, settings: WorkerSettings) -> dict[str, Any]:
    """The row of one job. Never raises for a method's failure: exceptions (any ``BaseException`` the method
    raises, SystemExit and KeyboardInterrupt included) become ``error`` rows, calls past the time limit
    ``timeout`` rows, a scenario the method declines (``Method.skip``) a ``skipped`` row. Raises only the run's
    own interrupt (``timing.INTERRUPT`` set). A fault of the harness itself on this job (e.g. sampling a
    strange path) is an ``error`` row whose message starts with "harness:"."""
    try:
        _prepare(settings)
        try:
            sc = make_scenario(job.family, job.seed, job.index, **json.loads(job.overrides_json))
        except Exception as e:  # noqa: BLE001 - a generator bug must not stop the run either
            return error_row(job, "error", "scenario could not be built: " + _short(e), settings)
        return _planned(job, settings, sc)
    except BaseException as e:  # noqa: BLE001 - see the docstring
        if not method_fault(e):
            raise
        return error_row(job, "error", "harness: the job failed: " + _short(e), settings)
    finally:
        _disarm(job)


def run_batch(jobs: list[Job], settings: WorkerSettings) -> list[dict[str, Any]]:
    """The rows of several jobs, run one after the other in this process (serial and dask backends)."""
    return [run_job(j, settings) for j in jobs]
