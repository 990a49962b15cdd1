"""Metrics of an encounter (one flat row per method, scenario and sonar setting), the detection-range sweep,
success against range with 95 % Wilson intervals, and the required detection range.

Clearances are exact over the flown track taken as the chords between consecutive control samples (the
vehicle's reference point; the track ends at the position after the last step), to the TRUE obstacles:
distance from each centre to the nearest chord minus the safety radius (``min_clearance_safety``) or the
physical radius (``min_clearance_obstacle``); negative inside. A run *succeeds* when the vehicle finishes
its mission within the time limit and its track never enters the physical circle of any obstacle
(``success``); ``success_safety`` asks the same of the safety circles.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

__all__ = ["ROW_DOC", "encounter_row", "wilson_interval", "sweep_ranges", "success_by_range", "required_range"]

#: every column of an encounter row, with its unit and meaning
ROW_DOC: dict[str, str] = {
    "method": "method label (registry name[k=v,...])",
    "scenario": "scenario name",
    "family": "scenario family (meta), '' if none",
    "n_obstacles": "number of (true) obstacles",
    "kappa_max": "curvature bound of the scenario (1/m)",
    "route_length": "length of the route polyline (m)",
    "sonar_range": "sonar range D (m)",
    "sonar_half_angle_deg": "sonar half-angle theta (deg)",
    "ping_period": "time between pings (s)",
    "sigma": "measurement noise, standard deviation of centre coordinates and radius (m)",
    "noise_seed": "seed of the measurement noise",
    "latency": "declared planning latency (s)",
    "latency_mode": "'fixed' or 'measured'",
    "initial": "what was asked for before detection: 'method' or 'g2cbs'",
    "initial_source": "what was flown: 'method', 'g2cbs', 'g2cbs-fallback' (method failed), 'none'",
    "initial_length": "length of the path flown before any detection (m)",
    "status": "'ok' (flown), 'no-route' (no initial path) or 'skipped' (the method declines the scenario)",
    "message": "why not, for 'no-route' and 'skipped'; else the first failed plan's message or ''",
    "detected": "an obstacle was seen (bool)",
    "n_detected": "obstacles seen",
    "detect_time": "time of the first detection (s; NaN if none)",
    "detect_range": "range from the vehicle to the first detected obstacle's physical circle then (m; NaN)",
    "n_plans": "planning attempts",
    "n_replans": "path switches made (successful plans the vehicle switched to)",
    "n_plan_failed": "attempts that were not ok (the vehicle held its course)",
    "first_plan_status": "status of the first attempt ('ok', 'infeasible', 'failed', 'error', 'skipped', "
                         "'no-room'; '' if none)",
    "plan_time_total": "measured wall time of all plans (s)",
    "plan_time_max": "longest measured plan (s; NaN if none)",
    "latency_used": "largest latency used by an attempt (s; NaN if none)",
    "lead_in_max": "longest lead-in leg of an attempt (m; 0 if none)",
    "start_gap_max": "largest start-position error of an ok plan against its switch point (m; NaN)",
    "start_heading_error_max": "largest start-heading error of an ok plan (rad; NaN)",
    "finished": "the vehicle reached the route's end within the time limit (bool)",
    "mission_time": "time to finish (s; NaN if not finished)",
    "sim_time": "simulated time (s)",
    "time_limit": "declared time limit (s)",
    "success": "finished and the track never entered a physical circle (bool)",
    "success_safety": "finished and the track never entered a safety circle (bool)",
    "collision": "the track entered a physical circle (bool)",
    "min_clearance_safety": "least distance from the track to a safety circle (m; + outside; inf without obstacles)",
    "min_clearance_obstacle": "least distance from the track to a physical circle (m)",
    "flown_distance": "length of the flown track (sum of the chords, m)",
    "extra_distance": "flown_distance minus route_length (m)",
    "max_cte": "largest distance to the path being followed (m)",
    "rms_cte": "RMS of that distance over the control samples (m)",
    "rudder_saturation": "share of control samples whose rudder command exceeded the limit",
}


def _chord_clearance(x: np.ndarray, y: np.ndarray, cx: float, cy: float) -> float:
    """Least distance (m) from (cx, cy) to the polyline through (x, y)."""
    if len(x) == 1:
        return float(math.hypot(x[0] - cx, y[0] - cy))
    ax, ay, dx, dy = x[:-1], y[:-1], np.diff(x), np.diff(y)
    qx, qy = cx - ax, cy - ay
    L2 = dx * dx + dy * dy
    t = np.clip((qx * dx + qy * dy) / np.where(L2 > 0, L2, 1.0), 0.0, 1.0)
    return float(np.min(np.hypot(qx - t * dx, qy - t * dy)))


def _flight_columns(hist, scenario, params, base) -> dict[str, Any]:
    """Outcome columns from a flown history (see ROW_DOC)."""
    x = np.array([*hist.x, hist.x_end])
    y = np.array([*hist.y, hist.y_end])
    cte = np.abs(np.array(hist.cte)) if hist.cte else np.zeros(1)
    dc = np.abs(np.array(hist.dc)) if hist.dc else np.zeros(1)
    clear_s, clear_p = math.inf, math.inf
    for o in scenario.obstacles:
        dist = _chord_clearance(x, y, float(o.center[0]), float(o.center[1]))
        clear_s = min(clear_s, dist - o.safety_radius)
        clear_p = min(clear_p, dist - o.radius)
    flown = float(np.sum(np.hypot(np.diff(x), np.diff(y))))
    fin = bool(np.isfinite(hist.t_finish))
    dt = params.track.dt
    return {
        "finished": fin, "mission_time": float(hist.t_finish), "sim_time": len(hist.x) * dt,
        "success": fin and clear_p >= 0.0, "success_safety": fin and clear_s >= 0.0, "collision": clear_p < 0.0,
        "min_clearance_safety": clear_s, "min_clearance_obstacle": clear_p,
        "flown_distance": flown, "extra_distance": flown - scenario.route_length,
        "max_cte": float(np.max(cte)), "rms_cte": float(math.sqrt(np.mean(cte * cte))),
        "rudder_saturation": float(np.mean(dc > params.track.vehicle.delta_max)),
    }


def _plan_columns(plans, tracker) -> dict[str, Any]:
    ok = [p for p in plans if p.status == "ok"]
    first_seen = [t for t in (tracker.first_seen if tracker else []) if t is not None]
    t_first = min(first_seen) if first_seen else math.nan
    rng = math.nan
    if first_seen:
        j = tracker.first_seen.index(t_first)
        rng = tracker.first_range[j]
    failed = [p for p in plans if p.status != "ok"]
    return {
        "detected": bool(first_seen), "n_detected": len(first_seen), "detect_time": t_first, "detect_range": rng,
        "n_plans": len(plans), "n_replans": 0, "n_plan_failed": len(failed),
        "first_plan_status": plans[0].status if plans else "",
        "plan_time_total": float(sum(p.wall_time for p in plans)),
        "plan_time_max": max((p.wall_time for p in plans), default=math.nan),
        "latency_used": max((p.latency for p in plans), default=math.nan),
        "lead_in_max": max((p.lead_in for p in plans), default=0.0),
        "start_gap_max": max((p.start_gap for p in ok), default=math.nan),
        "start_heading_error_max": max((p.start_heading_error for p in ok), default=math.nan),
        "message": failed[0].message if failed else "",
    }


def encounter_row(base, params, hist, plans, tracker, skipped: str | None = None) -> dict[str, Any]:
    """The flat row of an encounter (``ROW_DOC``) from its base, parameters, history, plans and tracker;
    ``skipped``: the reason the method declined the scenario (status ``skipped``, nothing flown)."""
    sc, s = base.scenario, params.sonar
    row: dict[str, Any] = {
        "method": base.method.label, "scenario": sc.name, "family": str(sc.meta.get("family", "")),
        "n_obstacles": len(sc.obstacles), "kappa_max": sc.kappa_max, "route_length": sc.route_length,
        "sonar_range": s.range, "sonar_half_angle_deg": math.degrees(s.half_angle), "ping_period": s.ping_period,
        "sigma": s.sigma, "noise_seed": s.seed, "latency": params.latency, "latency_mode": params.latency_mode,
        "initial": params.initial, "initial_source": base.initial_source,
        "initial_length": base.track.length if base.track is not None else math.nan,
        "time_limit": base.time_limit,
    }
    row.update(_plan_columns(plans, tracker))
    if hist is None:
        row.update(status="no-route" if skipped is None else "skipped",
                   message=base.initial_message if skipped is None else skipped, finished=False, mission_time=math.nan,
                   sim_time=0.0, success=False, success_safety=False, collision=False,
                   min_clearance_safety=math.nan, min_clearance_obstacle=math.nan, flown_distance=math.nan,
                   extra_distance=math.nan, max_cte=math.nan, rms_cte=math.nan, rudder_saturation=math.nan)
    else:
        row["status"] = "ok"
        row["n_replans"] = len(hist.switches)
        row.update(_flight_columns(hist, sc, params, base))
    return {k: row[k] for k in ROW_DOC}


def wilson_interval(successes: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """The Wilson score interval (low, high) of a proportion successes/n at the normal quantile z (default
    95 %); (0, 1) for n = 0; it always holds the share successes/n."""
    if n < 0 or successes < 0 or successes > n:
        raise ValueError(f"need 0 <= successes <= n, got {successes} of {n}")
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    z2 = z * z
    den = 1.0 + z2 / n
    centre = (p + z2 / (2 * n)) / den
    half = z * math.sqrt(p * (1.0 - p) / n + z2 / (4 * n * n)) / den
    # at k = 0 (k = n) the low (high) bound is exactly 0 (1): centre and half are equal there, but their
    # rounded difference can miss 0 by an ulp and leave the share outside its own interval
    lo = 0.0 if successes == 0 else max(0.0, centre - half)
    hi = 1.0 if successes == n else min(1.0, centre + half)
    return lo, hi


def sweep_ranges(methods: Iterable, scenarios: Sequence, ranges: Sequence[float], params=None,
                 progress=None) -> list[dict[str, Any]]:
    """Rows of every (method, scenario, D) encounter. For each method and scenario the initial path and the
    blind flight are computed once and every range branches from them (same results as separate runs).
    ``methods``: registry names or Method instances; ``progress``: optional callable(done, total)."""
    from methods import get_method

    from .encounter import EncounterParams, prepare, simulate_encounter

    p = EncounterParams.from_params(params)
    methods = [get_method(m) if isinstance(m, str) else m for m in methods]
    rows, total, done = [], len(methods) * len(scenarios), 0
    for m in methods:
        for sc in scenarios:
            base = prepare(m, sc, p)
            for D in ranges:
                rows.append(simulate_encounter(m, sc, p.with_(sonar_range=float(D)), base=base).row)
            done += 1
            if progress is not None:
                progress(done, total)
    return rows


def success_by_range(rows: Iterable[dict[str, Any]], column: str = "success") -> list[dict[str, Any]]:
    """Per method and sonar range: n, successes, share and the 95 % Wilson interval of ``column``, over the
    rows not ``skipped`` (those are counted in ``skipped``)."""
    groups: dict[tuple[str, float], list[bool]] = {}
    skipped: dict[tuple[str, float], int] = {}
    for r in rows:
        key = (r["method"], float(r["sonar_range"]))
        if r.get("status") == "skipped":
            skipped[key] = skipped.get(key, 0) + 1
            groups.setdefault(key, [])
        else:
            groups.setdefault(key, []).append(bool(r[column]))
    out = []
    for (m, D), vals in sorted(groups.items()):
        k, n = sum(vals), len(vals)
        lo, hi = wilson_interval(k, n)
        out.append({"method": m, "sonar_range": D, "n": n, "successes": k, "share": k / n if n else math.nan,
                    "low": lo, "high": hi, "skipped": skipped.get((m, D), 0)})
    return out


def required_range(summary: Iterable[dict[str, Any]], level: float = 0.95) -> dict[str, float]:
    """Per method, the shortest range D of the sweep at which the success share is >= ``level`` there and at
    every larger range of the sweep (inf when the largest range does not reach it)."""
    by: dict[str, list[tuple[float, float]]] = {}
    for s in summary:
        by.setdefault(s["method"], []).append((s["sonar_range"], s["share"]))
    out = {}
    for m, pts in by.items():
        req = math.inf
        for D, share in sorted(pts, reverse=True):
            if not share + 1e-12 >= level:  # a NaN share (every row skipped) does not reach it either
                break
            req = D
        out[m] = req
    return out
