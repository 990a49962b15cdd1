"""Metrics the harness computes from a returned ``Path`` (never taken from the method).

Exact over the continuous curve (through ``methods.geometry``): max |kappa|, max |dkappa/ds|, joint gaps and
jumps, clearance to each safety circle and physical obstacle, end-point errors, and the arc length where
|kappa| exceeds kappa_max (root-bracketed on each Bézier's parameter). Sampled (every ``step`` m of arc
length, default 0.25 m): max deviation from the route (error <= kappa * step^2 / 8) and the fold test.

Units: metres, radians, 1/m; headings CCW from +x.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.optimize import brentq

from methods.geometry import Arc, Bezier, Clothoid, Line, Path, wrap_angle
from methods.geometry.polyline import project_to_polyline
from scenarios import Scenario

__all__ = ["METRIC_COLUMNS", "path_metrics", "kappa_excess_length", "total_turning", "route_deviation",
           "polyline_self_intersects", "fold_reason", "empty_metrics", "sample_points"]

#: every column ``path_metrics`` returns, with its unit
METRIC_COLUMNS: dict[str, str] = {
    "length": "m", "length_ratio": "-", "n_pieces": "-",
    "max_kappa": "1/m", "kappa_ratio": "-", "kappa_excess_length": "m", "kappa_violation": "bool",
    "max_kappa_jump": "1/m", "max_heading_jump": "rad", "max_position_gap": "m", "max_kappa_rate": "1/m^2",
    "clearance_safety": "m", "clearance_obstacle": "m", "collision": "bool", "safety_violation": "bool",
    "start_pos_error": "m", "end_pos_error": "m", "start_heading_error": "rad", "end_heading_error": "rad",
    "max_route_deviation": "m", "total_turning": "rad", "turning_per_length": "rad/m",
    "folds": "bool", "fold_reason": "-",
}

_BOOLS = {"kappa_violation", "collision", "safety_violation", "folds"}


def empty_metrics() -> dict[str, Any]:
    """The metric columns of a row without a path: NaN numbers, None flags."""
    return {k: (None if k in _BOOLS else "" if k == "fold_reason" else math.nan) for k in METRIC_COLUMNS}


# -- curvature above the limit ---------------------------------------------------------------------------------
def _bezier_excess(b: Bezier, kmax: float, samples: int = 128) -> float:
    t = np.linspace(0.0, 1.0, samples + 1)
    f = np.abs(b.curvature_t(t)) - kmax
    if not np.all(np.isfinite(f)):
        return b.length  # a cusp: count the whole piece
    if np.all(f <= 0.0):
        # a peak between samples may still poke above: refine the sampled maxima
        if b.max_abs_curvature() <= kmax:
            return 0.0
        # the geometry's own dense grid (clustered at near-cusps) joined to a finer uniform one; an excess
        # narrower than both is below this measure's resolution and counts as 0
        t = np.unique(np.concatenate([np.linspace(0.0, 1.0, 8 * samples + 1), b._samples_abs("curvature_t")[0]]))
        f = np.abs(b.curvature_t(t)) - kmax

    def g(x: float) -> float:
        return float(abs(b.curvature_t(np.array([x]))[0]) - kmax)

    # boundaries of the above-limit intervals: sign changes of f, refined by Brent's method
    cuts = [0.0]
    above = [bool(f[0] > 0)]
    for i in np.nonzero(np.sign(f[1:]) != np.sign(f[:-1]))[0]:
        if f[i] == 0.0 or f[i + 1] == 0.0:
            r = t[i] if f[i] == 0.0 else t[i + 1]
        else:
            r = brentq(g, t[i], t[i + 1], xtol=1e-14)
        cuts.append(float(r))
        above.append(bool(f[i + 1] > 0))
    cuts.append(1.0)
    s = b.arclength_t(np.array(cuts))
    return float(sum(s[k + 1] - s[k] for k in range(len(above)) if above[k]))


def kappa_excess_length(path: Path, kappa_max: float, rtol: float = 1e-6) -> float:
    """Arc length (m) over which |kappa| > kappa_max * (1 + rtol)."""
    k = kappa_max * (1.0 + rtol)
    total = 0.0
    for p in path.pieces:
        if isinstance(p, Line):
            continue
        if isinstance(p, Arc):
            total += p.length if 1.0 / p.radius > k else 0.0
        elif isinstance(p, Bezier):
            total += _bezier_excess(p, k)
        elif isinstance(p, Clothoid):  # curvature linear in s: closed form
            total += p.curvature_excess_length(k)
        else:  # another piece type: sampled
            s = np.linspace(0.0, p.length, 1025)
            total += p.length * float(np.mean(np.abs(p.curvature_at(s)) > k))
    return total


# -- turning ----------------------------------------------------------------------------------------------------
def total_turning(path: Path, samples: int = 256, joints: list | None = None) -> float:
    """Sum of |heading change| (rad) along the path, joints' heading jumps included.

    Lines 0, arcs |sweep|; on a Bézier the total variation of its tangent angle from ``samples`` + 1 points
    (exact wherever the heading is monotone between samples)."""
    total = 0.0
    for p in path.pieces:
        if isinstance(p, Arc):
            total += abs(p.sweep)
        elif isinstance(p, Bezier):
            d = p.d1_t(np.linspace(0.0, 1.0, samples + 1))
            total += float(np.sum(np.abs(np.diff(np.unwrap(np.arctan2(d[:, 1], d[:, 0]))))))
        elif not isinstance(p, Line):
            h = p.heading_at(np.linspace(0.0, p.length, samples + 1))
            total += float(np.sum(np.abs(np.diff(np.unwrap(h)))))
    total += sum(abs(j.heading_jump) for j in (path.joints() if joints is None else joints))
    return total


# -- sampled measures -------------------------------------------------------------------------------------------
def sample_points(path: Path, step: float) -> np.ndarray:
    """Points along the path, consecutive ones at most about ``step`` m apart, every piece's ends included.

    Béziers are sampled evenly in their parameter (no arc-length inversion) with enough points that the
    largest chord stays under ``step`` (speed bound from the derivative's control polygon)."""
    chunks = []
    for p in path.pieces:
        if isinstance(p, Bezier):
            vmax = p.degree * float(np.max(np.hypot(*np.diff(p.P, axis=0).T)))
            m = max(int(math.ceil(vmax / step)), 1) + 1
            chunks.append(p.point_t(np.linspace(0.0, 1.0, m)))
        else:
            m = max(int(math.ceil(p.length / step)), 1) + 1
            chunks.append(p.point_at(np.linspace(0.0, p.length, m)))
    return np.concatenate(chunks)


def route_deviation(points: np.ndarray, waypoints: np.ndarray) -> float:
    """Max over the points of the distance (m) to the route polyline."""
    return float(project_to_polyline(waypoints, points)[1].max())


def polyline_self_intersects(pts: np.ndarray, tol: float = 1e-9) -> bool:
    """Whether two non-adjacent segments of the polyline cross or touch (a loop closing on itself, a
    collinear retrace). Consecutive points closer than 1e-9 x the coordinates' scale are merged first.

    Only segments whose midpoints lie within the longest segment's length of each other are compared
    (a sweep over the midpoints sorted along the longer extent)."""
    P = np.asarray(pts, dtype=float)
    if len(P) > 1:
        # merge points closer than round-off (piece ends that meet to ~1e-14 m): a sliver segment would make
        # its two neighbours "non-adjacent" and touching
        merge = 1e-9 * max(float(np.max(np.abs(P))), 1.0)
        P = P[np.concatenate([[True], np.hypot(*np.diff(P, axis=0).T) > merge])]
    n = len(P) - 1
    if n < 3:
        return False
    a, b = P[:-1], P[1:]
    seg = np.max(np.hypot(*(b - a).T))
    scale = max(float(np.max(np.abs(P))), 1.0)
    # two segments no longer than seg can only meet if their midpoints are within seg of each other: sweep
    # the midpoints sorted along the longer extent, pairing each with its followers until they are too far
    mid = 0.5 * (a + b)
    ax = int(np.argmax(np.ptp(mid, axis=0)))
    order = np.argsort(mid[:, ax], kind="stable")
    ms = mid[order]
    r = seg * (1.0 + 1e-9) + 1e-12 * scale
    Is, Js = [], []
    for o in range(1, n):
        near = np.abs(ms[o:, ax] - ms[:-o, ax]) <= r
        if not near.any():
            break
        both = near & (np.abs(ms[o:, 1 - ax] - ms[:-o, 1 - ax]) <= r)
        k = np.nonzero(both)[0]
        Is.append(order[k])
        Js.append(order[k + o])
    if not Is:
        return False
    I, J = np.concatenate(Is), np.concatenate(Js)
    I, J = np.minimum(I, J), np.maximum(I, J)
    keep = J > I + 1
    I, J = I[keep], J[keep]
    if len(I) == 0:
        return False
    p1, p2, p3, p4 = a[I], b[I], a[J], b[J]

    def orient(p, q, r):
        return (q[:, 0] - p[:, 0]) * (r[:, 1] - p[:, 1]) - (q[:, 1] - p[:, 1]) * (r[:, 0] - p[:, 0])

    eps = tol * scale * max(seg, 1e-12)
    d1, d2 = orient(p3, p4, p1), orient(p3, p4, p2)
    d3, d4 = orient(p1, p2, p3), orient(p1, p2, p4)
    proper = (((d1 > eps) & (d2 < -eps)) | ((d1 < -eps) & (d2 > eps))) & \
             (((d3 > eps) & (d4 < -eps)) | ((d3 < -eps) & (d4 > eps)))
    if np.any(proper):
        return True
    # touching: an end point of one segment on the other (a loop closing on itself, a collinear retrace)
    pad = 1e-9 * scale

    def on(p, q, r, d):  # r on segment p-q, given orient(p, q, r) = d
        lo, hi = np.minimum(p, q) - pad, np.maximum(p, q) + pad
        return (np.abs(d) <= eps) & np.all((r >= lo) & (r <= hi), axis=1)

    touch = on(p3, p4, p1, d1) | on(p3, p4, p2, d2) | on(p1, p2, p3, d3) | on(p1, p2, p4, d4)
    return bool(np.any(touch))


def fold_reason(path: Path, pts: np.ndarray, max_turn: float = 0.5 * math.pi, joints: list | None = None) -> str:
    """Why the path folds back on itself ('' if it does not): a joint whose heading jumps by more than
    ``max_turn`` (the path turns back on a corner), or a self-intersection of the sampled polyline (loops,
    overlapping corners, retraces). A cusp inside a piece shows as unbounded curvature instead."""
    for j in path.joints() if joints is None else joints:
        if abs(j.heading_jump) > max_turn:
            return f"heading reverses by {abs(j.heading_jump):.3g} rad at joint {j.index}"
    if polyline_self_intersects(pts):
        return "sampled path crosses itself"
    return ""


# -- all of them -----------------------------------------------------------------------------------------------
def path_metrics(path: Path, scenario: Scenario, step: float = 0.25, kappa_rtol: float = 1e-6,
                 clearance_tol: float = 1e-6) -> dict[str, Any]:
    """Every metric of ``path`` planned for ``scenario`` (the keys of ``METRIC_COLUMNS``).

    ``kappa_violation``: max |kappa| > kappa_max * (1 + kappa_rtol). ``collision``: the path comes closer
    than the physical radius - clearance_tol to an obstacle centre; ``safety_violation`` the same with the
    safety radius. Clearances are NaN for a scenario without obstacles.
    """
    W = scenario.waypoints
    kmax = scenario.kappa_max
    L = path.length
    out: dict[str, Any] = {"length": L, "length_ratio": L / scenario.route_length, "n_pieces": len(path)}
    mk = path.max_curvature()
    out["max_kappa"] = mk
    out["kappa_ratio"] = mk / kmax
    out["kappa_violation"] = not bool(mk <= kmax * (1.0 + kappa_rtol))  # a NaN maximum is a violation
    out["kappa_excess_length"] = kappa_excess_length(path, kmax, kappa_rtol) if out["kappa_violation"] else 0.0
    joints = path.joints()
    out["max_kappa_jump"] = max((abs(j.curvature_jump) for j in joints), default=0.0)
    out["max_heading_jump"] = max((abs(j.heading_jump) for j in joints), default=0.0)
    out["max_position_gap"] = max((j.position_gap for j in joints), default=0.0)
    out["max_kappa_rate"] = path.max_curvature_rate()
    if scenario.obstacles:
        dist = path.obstacle_distances(scenario.obstacles)
        # np.min propagates NaN (Python's min would drop it)
        cs = float(np.min(dist - [ob.safety_radius for ob in scenario.obstacles]))
        co = float(np.min(dist - [ob.radius for ob in scenario.obstacles]))
        out["clearance_safety"], out["clearance_obstacle"] = cs, co
        # written as "not clear" so that a NaN distance counts as a violation, never as a pass
        out["collision"] = not bool(co >= -clearance_tol)
        out["safety_violation"] = not bool(cs >= -clearance_tol)
    else:
        out["clearance_safety"] = out["clearance_obstacle"] = math.nan
        out["collision"] = out["safety_violation"] = False
    out["start_pos_error"] = float(np.hypot(*(path.start - W[0])))
    out["end_pos_error"] = float(np.hypot(*(path.end - W[-1])))
    out["start_heading_error"] = abs(float(wrap_angle(path.start_heading - scenario.start_heading)))
    out["end_heading_error"] = abs(float(wrap_angle(path.end_heading - scenario.end_heading)))
    pts = sample_points(path, step)
    out["max_route_deviation"] = route_deviation(pts, W)
    turning = total_turning(path, joints=joints)
    out["total_turning"] = turning
    out["turning_per_length"] = turning / L if L > 0 else math.nan
    reason = fold_reason(path, pts, joints=joints)
    out["folds"] = bool(reason)
    out["fold_reason"] = reason
    return out
