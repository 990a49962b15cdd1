"""Encounter jobs (issue 16): the harness side of the sonar encounter of ``benchmark.sim.encounter``.

A scenario family of kind ``encounter`` (``scenarios.families.Family.kind``: ``encounter``,
``encounter-survey``, ``encounter-paper``) is not planned once and graded like the others: each (method,
scenario, replicate) job is expanded over the detection ranges D of the config's ``[encounter]`` section
(``expand_encounter``), and the worker flies each one with ``simulate_encounter`` (``encounter_job_row``):
the vehicle flies the route, the sonar sees the obstacle at range D, the method replans on the move. One row
per (method, scenario, D), with the encounter parameters as columns and ``row_kind = "encounter"``.

The ``[encounter]`` section (``ENCOUNTER_KEYS``; defaults: ``benchmark.sim.encounter.EncounterParams``, ranges
``RANGES``): ``ranges`` (m), ``methods`` (those flown; default every method of the run), the sonar's
``sonar_half_angle_deg`` (deg) and ``ping_period`` (s), ``sigma`` (m) and ``noise_seed``, ``latency`` (s) and
``latency_mode``, the replanning settings, ``initial``, and ``track`` (tracking parameters for
``benchmark.sim.tracking.TrackConfig.from_params``).

Job ids: the id of the job it expands (method, parameters, family, seed, index, overrides, replicate) hashed
with the job's encounter parameters (D among them): stable across runs, distinct per D and per setting.

Time limit: the run's ``time_limit`` (s) bounds each plan call of an encounter (the initial route plan and
every replan), as it bounds a plan call of a plan job; a call past it makes the row ``timeout``, and one held
in native code is ended by the runner as in a plan job (process backend). The flight itself is bounded by
its own simulated time limit; the whole job by the pool's budget of a job.

Row statuses: ``ok`` (flown; ``success`` says how it went), ``skipped`` (the method declines the scenario,
``Method.skip``), ``failed`` (no initial path could be made: the simulation's ``no-route``), ``timeout``,
``error`` (the simulation raised). ``encounter_status`` keeps the simulation's own status. The simulation's
``collision`` column is ``encounter_collision`` in the row (``collision`` is the plan metric's flag).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import time
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from typing import Any

from benchmark.sim.encounter import EncounterError, EncounterParams

__all__ = ["RANGES", "ENCOUNTER_KEYS", "encounter_settings", "encounter_params", "expand_encounter",
           "encounter_identity", "encounter_job_row", "ENCOUNTER_ROW_KIND"]

#: the default detection ranges D (m) of a run (issue 16's sweep)
RANGES = (10.0, 15.0, 20.0, 30.0, 45.0, 60.0, 90.0)
#: ``row_kind`` of an encounter row (plan rows have ``plan``)
ENCOUNTER_ROW_KIND = "encounter"

_D = EncounterParams()
#: every key of the ``[encounter]`` section: default and meaning (units)
ENCOUNTER_KEYS: dict[str, tuple[Any, str]] = {
    "ranges": (list(RANGES), "sonar ranges D (m, > 0): each (method, scenario) is flown once per D"),
    "methods": ([], "registry names of the methods flown through the encounter; [] = every method of the run"),
    "sonar_half_angle_deg": (math.degrees(_D.sonar.half_angle), "sonar half-angle theta (deg)"),
    "ping_period": (_D.sonar.ping_period, "time between pings (s; a whole number of control steps)"),
    "sigma": (_D.sonar.sigma, "measurement noise: standard deviation of centre coordinates and radius (m)"),
    "noise_seed": (_D.sonar.seed, "seed of the measurement noise"),
    "latency": (_D.latency, "declared planning latency (s)"),
    "latency_mode": (_D.latency_mode, "'fixed' (reproducible) or 'measured' (switch after max(latency, plan time))"),
    "replan_threshold": (_D.replan_threshold, "estimate change that triggers a replan (m)"),
    "retry_period": (_D.retry_period, "time between attempts while a plan fails (s)"),
    "max_plans": (_D.max_plans, "most planning attempts per encounter"),
    "lead_in_min": (_D.lead_in_min, "least lead-in leg of a replanning route (in 1/kappa_max)"),
    "lead_in_factor": (_D.lead_in_factor, "lead-in leg in eq. (19) corner distances"),
    "initial": (_D.initial, "what is flown before any detection: 'method' (its own route plan) or 'g2cbs'"),
    "track": ({}, "tracking parameters (benchmark.sim.tracking.TrackConfig.from_params: lookahead, feedforward, "
                  "dt, current, vehicle, ...)"),
}
#: the row columns that repeat the encounter's parameters (also on rows of jobs that could not run)
_PARAM_COLUMNS = ("sonar_range", "sonar_half_angle_deg", "ping_period", "sigma", "noise_seed", "latency",
                  "latency_mode", "initial")
#: columns of the simulation's row the harness row has already (identity and scenario columns)
_DROP = ("method", "scenario", "family", "n_obstacles", "kappa_max", "route_length")


def _json(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)


def _ranges(v: Any) -> list[float]:
    ok = isinstance(v, (list, tuple)) and len(v) > 0 and all(
        not isinstance(x, bool) and isinstance(x, (int, float)) and math.isfinite(x) and x > 0 for x in v)
    if not ok:
        raise EncounterError(f"ranges must be a non-empty list of finite numbers > 0 (sonar ranges, m), got {v!r}")
    out = sorted(float(x) for x in v)
    if len(set(out)) != len(out):
        raise EncounterError(f"ranges must be distinct, got {v!r}")
    return out


def _methods(v: Any) -> list[str]:
    import methods

    if not (isinstance(v, (list, tuple)) and all(isinstance(x, str) for x in v)):
        raise EncounterError(f"methods must be a list of method registry names ([] = every method of the run), "
                             f"got {v!r}")
    unknown = [x for x in v if x not in methods.available()]
    if unknown:
        raise EncounterError(f"methods: unknown method(s) {unknown}; allowed: {methods.available()}")
    return list(dict.fromkeys(v))


def encounter_settings(section: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The ``[encounter]`` section with every key (``ENCOUNTER_KEYS``' defaults for those missing), checked:
    unknown keys and bad values raise ``EncounterError`` (or the sonar's / tracking's typed ValueError) saying
    what is allowed. ``ranges`` come back sorted, as floats. Idempotent."""
    given = dict(section or {})
    unknown = set(given) - set(ENCOUNTER_KEYS)
    if unknown:
        raise EncounterError(f"unknown key(s) {sorted(unknown)} in [encounter]; allowed: {sorted(ENCOUNTER_KEYS)}")
    out = {k: (list(d) if isinstance(d, list) else (dict(d) if isinstance(d, dict) else d))
           for k, (d, _) in ENCOUNTER_KEYS.items()}
    out.update(given)
    out["ranges"] = _ranges(out["ranges"])
    out["methods"] = _methods(out["methods"])
    if not isinstance(out["track"], Mapping):
        raise EncounterError(f"track must be a table of tracking parameters, got {out['track']!r}")
    out["track"] = dict(out["track"])
    encounter_params(out, out["ranges"][0])  # every value checked by the simulation's own constructors
    return out


def _flat(settings: Mapping[str, Any], sonar_range: float) -> dict[str, Any]:
    flat = {k: v for k, v in settings.items() if k not in ("ranges", "methods", "track")}
    clash = set(flat) & set(settings["track"])
    if clash:
        raise EncounterError(f"track must not repeat encounter keys {sorted(clash)}")
    return {**flat, **settings["track"], "sonar_range": float(sonar_range)}


def encounter_params(settings: Mapping[str, Any], sonar_range: float) -> EncounterParams:
    """The ``EncounterParams`` of one detection range (m) under the ``[encounter]`` settings."""
    return EncounterParams.from_params(_flat(settings, sonar_range))


def expand_encounter(job, settings: Mapping[str, Any]) -> list:
    """One job per detection range of ``settings`` (the normalised ``[encounter]`` section) from a plan job
    of an encounter family: its ``encounter`` field the parameters as JSON, its id the job's id hashed with
    them; no tracking metrics, no stored path (the encounter flies its own). No job for a method the section's
    ``methods`` leaves out."""
    if settings["methods"] and job.method not in settings["methods"]:
        return []
    out = []
    for D in settings["ranges"]:
        enc = _json(_flat(settings, D))
        jid = hashlib.sha1(_json([job.job_id, "encounter", enc]).encode()).hexdigest()[:16]
        out.append(dataclasses.replace(job, job_id=jid, encounter=enc, track=False, keep_path=False))
    return out


def encounter_identity(job) -> dict[str, Any]:
    """The columns every row of a job has for its kind: ``row_kind`` and, for an encounter job, its
    parameters as JSON (``encounter_params``) and as the simulation's parameter columns."""
    if not getattr(job, "encounter", ""):
        return {"row_kind": "plan"}
    flat = json.loads(job.encounter)
    p = EncounterParams.from_params(flat)
    return {"row_kind": ENCOUNTER_ROW_KIND, "encounter_params": job.encounter, "sonar_range": p.sonar.range,
            "sonar_half_angle_deg": math.degrees(p.sonar.half_angle), "ping_period": p.sonar.ping_period,
            "sigma": p.sonar.sigma, "noise_seed": p.sonar.seed, "latency": p.latency,
            "latency_mode": p.latency_mode, "initial": p.initial}


@contextmanager
def _plan_limit(inst, seconds: float | None, guard=None, disarm=None) -> Iterator[None]:
    """Within the block, every ``inst.plan`` call is limited to ``seconds`` (``JobTimeout`` past it); ``guard``
    (seconds) and ``disarm()``, when given, tell the runner that such a call starts and ends (a call held in
    native code past the limit is then ended by the runner as in a plan job)."""
    from .timing import call_with_limit

    if not seconds:
        yield
        return
    bound = inst.plan

    def limited(scenario):
        if guard is not None:
            guard(seconds)
        try:
            return call_with_limit(lambda: bound(scenario), seconds)
        finally:
            if disarm is not None:
                disarm()

    inst.plan = limited
    try:
        yield
    finally:
        del inst.plan


def _outcome(sim_row: Mapping[str, Any]) -> dict[str, Any]:
    """The simulation's row as harness columns (see the module doc)."""
    out = {k: v for k, v in sim_row.items() if k not in _DROP}
    out["encounter_collision"] = out.pop("collision")
    out["encounter_status"] = st = out["status"]
    if st == "no-route":
        out["status"] = "failed"
        out["message"] = f"no initial path: {sim_row['message']}"
    return out


def encounter_job_row(job, settings, scenario, inst, setup_time: float) -> dict[str, Any]:
    """The row of one encounter job (``job.encounter`` set) on its built ``scenario`` with the worker's method
    instance ``inst`` (set up in ``setup_time`` s). Never raises: a plan call past the time limit gives a
    ``timeout`` row, an exception of the simulation an ``error`` row."""
    from benchmark.sim.encounter import simulate_encounter

    from .timing import JobTimeout
    from .worker import _disarm, _guard, _identity, _provenance, _short, error_row, scenario_columns

    limit = settings.timing.time_limit
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        params = EncounterParams.from_params(json.loads(job.encounter))
        with _plan_limit(inst, limit, _guard(job, settings, "plan"), lambda: _disarm(job)):
            res = simulate_encounter(inst, scenario, params)
    except JobTimeout:
        row = error_row(job, "timeout", f"a plan call of the encounter exceeded the {limit} s limit", settings,
                        scenario)
    except Exception as e:  # noqa: BLE001 - a failing simulation is the row's error, not the run's
        row = error_row(job, "error", "encounter failed: " + _short(e), settings, scenario)
    else:
        row = _identity(job, settings)
        row.update(scenario_columns(scenario))
        row.update(_outcome(res.row))
        row["message"] = _short(row["message"])
        row.update(_provenance(settings))
    row.update(setup_time=setup_time, encounter_time=time.perf_counter() - t0,
               encounter_cpu_time=time.process_time() - c0)
    return row
