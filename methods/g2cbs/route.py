"""One planning pass of the corrected G2CBS strategy (method ``g2cbs``) over a route: the route's own checks,
the obstacles' crossings, the groups' candidates tried until one polyline certifies, and the corner cuts
that restructure the route when no detour on a leg fits.

Units: metres, radians, 1/m; world frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..geometry import Path
from ..geometry.polyline import first_crossing
from .bounds import segment_distance
from .certify import CLEAR_TOL, Smoothed, certify, check_curvature, d_at_vertices, max_fit
from .chains import chain_table
from .corners import first_short_leg, path_from_corners
from .detour import MAX_CANDIDATES
from .engine import corners_of, min_distances
from .equations import constants, d_half_pi
from .errors import AvoidanceInfeasible, LegTooShortError, UTurnError
from .groups import (
    Frames,
    Group,
    Route,
    advance,
    assemble,
    detour_points,
    init_group,
    make_groups,
    owner_of,
    route_index,
    windows,
)

__all__ = ["CUT_TRIES", "MAX_DEPTH", "Avoidance", "plan_route"]

#: route-corner cuts tried per corner (fallback), and recursion depth of the fallback
CUT_TRIES = 6
MAX_DEPTH = 2


@dataclass
class Avoidance:
    """Result of the construction: the full polyline (N, 2) (m), the smoothed polyline, facts per group, and
    the certified lower bound (m) on the clearance."""

    waypoints: np.ndarray
    smoothed: Smoothed
    info: dict[str, Any]
    clearance_lb: float

    def path(self) -> Path:
        return path_from_corners(self.smoothed.W, self.smoothed.corners)


class _GroupUnfit(Exception):
    def __init__(self, group: Group):
        self.group = group


class _RouteHit(Exception):
    def __init__(self, obstacle: int, waypoint: int | None, margin: float):
        self.obstacle, self.waypoint, self.margin = obstacle, waypoint, margin


class _Absorb(Exception):
    def __init__(self, group: Group, obstacle: int):
        self.group, self.obstacle = group, obstacle


def _route(W: np.ndarray, obstacles, kappa: float, side_mode: str, d_policy: str, c2: str) -> Route:
    """The route's context, after its own checks: its corners smooth (no U-turn, every leg holds them) and
    its first and last waypoints lie outside every safety circle (``AvoidanceInfeasible`` otherwise)."""
    Wl = W.tolist()
    try:
        frames, d = min_distances(Wl, kappa, constants(c2)[3])  # kappa: the scenario's, validated
    except UTurnError as e:
        raise AvoidanceInfeasible(f"the route cannot be smoothed: {e}") from None
    short = first_short_leg(Wl, d, 1e-9)
    if short is not None:
        j, need, leg = short
        raise AvoidanceInfeasible(f"route leg {j} ({leg:.4g} m) cannot hold its corners' spirals ({need:.4g} m) "
                                  f"at kappa_max = {kappa:g} 1/m")
    circles = [(float(o.center[0]), float(o.center[1]), float(o.safety_radius)) for o in obstacles]
    n = len(W)
    for k, (cx, cy, R) in enumerate(circles):
        for end in (0, n - 1):
            if math.hypot(Wl[end][0] - cx, Wl[end][1] - cy) < R:
                raise AvoidanceInfeasible(f"route {'start' if end == 0 else 'end'} waypoint lies inside the "
                                          f"safety circle of obstacle {k}")
    return Route(W, Wl, Frames(W), circles, [0.0, *[f[0] for f in frames], 0.0], d, chain_table(c2), kappa,
                 side_mode, d_policy, c2)


def _crossings(route: Route) -> tuple[dict[int, list[int]], list[tuple[int, int]]]:
    """Which obstacles cross which legs: leg -> obstacle indices for a lone crossed leg (a route that comes
    back past the same circle gets one detour per pass), and (waypoint, obstacle) for a run of two or more
    crossed legs (the circle crosses the route at a corner: the waypoint of the run nearest the centre)."""
    Wl, n = route.Wl, len(route.Wl)
    per_leg: dict[int, list[int]] = {}
    corner_conflicts: list[tuple[int, int]] = []
    for k, (cx, cy, R) in enumerate(route.circles):
        crossed = [j for j in range(n - 1) if segment_distance(Wl[j][0], Wl[j][1], Wl[j + 1][0], Wl[j + 1][1],
                                                               cx, cy) < R - CLEAR_TOL]
        runs: list[list[int]] = []
        for j in crossed:
            if runs and runs[-1][-1] == j - 1:
                runs[-1].append(j)
            else:
                runs.append([j])
        for run in runs:
            if len(run) == 1:
                per_leg.setdefault(run[0], []).append(k)
            else:
                wp = min((j + 1 for j in run[:-1]), key=lambda i: math.hypot(Wl[i][0] - cx, Wl[i][1] - cy))
                corner_conflicts.append((wp, k))
    return per_leg, corner_conflicts


def plan_route(W: np.ndarray, obstacles, kappa: float, side_mode: str, d_policy: str, c2: str,
               depth: int = 0) -> Avoidance:
    """The certified construction for the route W (N, 2) (m) and ``obstacles``; raises
    ``AvoidanceInfeasible`` with the reason. ``depth``: how many corner cuts led here."""
    route = _route(W, obstacles, kappa, side_mode, d_policy, c2)
    per_leg, corner_conflicts = _crossings(route)
    if corner_conflicts:
        return _cut_corner_and_replan(route, obstacles, depth, corner_conflicts, "the safety circle crosses two legs")
    groups = make_groups(route, per_leg)
    for _ in range(len(obstacles) + 2):
        for g in groups:
            init_group(g, route)
        try:
            return _solve_groups(route, groups)
        except _GroupUnfit as e:
            g = e.group
            same = [h for h in groups if h.leg == g.leg and h is not g]
            if same:  # handle it together with its nearest neighbour on the leg: one enclosing detour
                other = min(same, key=lambda h: abs(h.xlo - g.xlo))
                g.members = sorted(set(g.members) | set(other.members))
                groups = [h for h in groups if h is not other]
                windows(groups, route)
                continue
            return _unfit(route, obstacles, depth, g)
        except _RouteHit as e:
            if e.waypoint is None or e.waypoint in (0, len(W) - 1):
                raise AvoidanceInfeasible(f"obstacle {e.obstacle} is hit by the smoothed route near its end "
                                          f"(clearance {e.margin:.3g} m) and no detour applies") from None
            return _cut_corner_and_replan(route, obstacles, depth, [(e.waypoint, e.obstacle)],
                                          "the smoothed route corner enters the safety circle")
        except _Absorb as e:
            e.group.members.append(e.obstacle)
            windows(groups, route)
            continue
    raise AvoidanceInfeasible("no certified placement found")


def _unfit(route: Route, obstacles, depth: int, g: Group) -> Avoidance:
    """A group that fits neither its leg nor a merge with a neighbour: cut the route corner nearest its
    circles (when that is an interior waypoint), else ``AvoidanceInfeasible`` saying why."""
    W, circles, n = route.W, route.circles, len(route.W)
    gaps = {i: min(math.hypot(W[i][0] - circles[k][0], W[i][1] - circles[k][1]) - circles[k][2]
                   for k in g.members) for i in (g.leg, g.leg + 1)}
    near = min(gaps, key=gaps.get)
    reason = (f"no certified detour fits on leg {g.leg} around obstacle(s) {g.members} at kappa_max = "
              f"{route.kappa:g} 1/m")
    if gaps[near] < 4.0 * d_half_pi(route.kappa, constants(route.c2)[3]):  # 4 d_pi/2 (eq. 22)
        where = 'the route start' if near == 0 else 'the route end' if near == n - 1 else f'waypoint {near}'
        reason += f": the safety circle comes within {gaps[near]:.3g} m of {where}, too close for the detour's corners"
    else:
        reason += f" within its part of the leg ({g.xlo:.4g} m to {g.xhi:.4g} m along it)"
    if g.last_fail:
        reason += f"; {g.last_fail}"
    ends = sorted((i for i in (g.leg, g.leg + 1) if 0 < i < n - 1), key=lambda i: gaps[i])
    if not ends:
        raise AvoidanceInfeasible(reason) from None
    return _cut_corner_and_replan(route, obstacles, depth, [(ends[0], g.members[0])], reason)


def _info(route: Route, groups: list[Group], sm: Smoothed, worst: float, owners: list) -> dict:
    gi = []
    dl = sm.d.tolist()
    for k, g in enumerate(groups):
        dsg = g.design
        gi.append({"leg": g.leg, "obstacles": list(g.members), "side": "left" if g.side > 0 else "right",
                   "h": dsg.h, "theta1": dsg.theta1, "theta2": dsg.theta2,
                   "W0_merged": dsg.merged[0], "W3_merged": dsg.merged[1], "length_estimate": dsg.estimate,
                   "intermediate_waypoints": [list(p) for p in detour_points(g, route.frames[g.leg])],
                   "d": [dv for i, dv in enumerate(dl) if owner_of(owners, i) == k]})
    return {"groups": gi, "d": dl, "gamma": sm.gam.tolist(), "d_policy_applied": sm.policy,
            "clearance_lower_bound": worst, "route_waypoints_kept": int(len(route.W))}


def _next_or_unfit(g: Group, why: str | None = None) -> None:
    """Advance group g to its next candidate (recording why the last one failed), or raise _GroupUnfit."""
    if why is not None:
        g.last_fail = why
    if not advance(g):
        raise _GroupUnfit(g)


def _solve_groups(route: Route, groups: list[Group]) -> Avoidance:
    """Pick each group's best candidate, assemble, smooth, certify; on a failure advance the candidate of
    the group responsible. Raises _GroupUnfit / _RouteHit / _Absorb for the caller to restructure."""
    c4 = constants(route.c2)[3]
    for g in groups:
        _next_or_unfit(g)
    for _ in range(2 * MAX_CANDIDATES * max(1, len(groups)) + 2):
        Wp, owners, Wpl = assemble(route, groups)
        # no crossing waypoints (issue 4): a detour whose legs cross another leg is rejected and its group
        # tries its next candidate (a route that crosses itself is the route's own, and is let through)
        if groups and (cross := first_crossing(Wpl)) is not None:
            blame = [b for b in (owner_of(owners, cross[0]), owner_of(owners, cross[0] + 1),
                                 owner_of(owners, cross[1]), owner_of(owners, cross[1] + 1)) if b is not None]
            if blame:
                _next_or_unfit(groups[blame[0]], f"its last candidate made legs {cross[0]} and {cross[1]} cross")
                continue
        try:
            frames, dl = min_distances(Wpl, route.kappa, c4)  # Wp: assembled here, finite
        except UTurnError as e:
            bad = owner_of(owners, e.index)
            if bad is None:
                raise AvoidanceInfeasible("the route turns back on itself (U-turn): G2CBS cannot smooth it") from None
            _next_or_unfit(groups[bad])
            continue
        try:
            corners = corners_of(Wpl, frames, dl, route.c2)
        except LegTooShortError as e:  # a detour's leg cannot hold its corners: blame its group
            bad = owner_of(owners, e.leg)
            if bad is None:
                bad = owner_of(owners, e.leg + 1)
            if bad is None:  # pragma: no cover - route legs were checked
                raise AvoidanceInfeasible(f"leg {e.leg} cannot hold its corners") from None
            _next_or_unfit(groups[bad], f"its last candidate left leg {e.leg} too short for its corners")
            continue
        sm = Smoothed(Wp, np.array([0.0, *[f[0] for f in frames], 0.0]), d_at_vertices(corners, len(Wp)), corners)
        cert = certify(sm, route.circles)
        fails = [(k, m, where) for k, m, where in cert if m < -CLEAR_TOL]
        if not fails:
            if route.d_policy == "max-fit":
                sm = max_fit(sm, route.kappa, route.c2, route.circles)
                cert = certify(sm, route.circles)
            check_curvature(sm, route.kappa, route.c2)
            worst = min((m for _, m, _ in cert), default=math.inf)
            return Avoidance(Wp, sm, _info(route, groups, sm, worst, owners), worst)
        _blame_clearance(route, groups, owners, Wp, min(fails, key=lambda f: f[1]))
    raise AvoidanceInfeasible("no certified placement found within the candidate budget")


def _blame_clearance(route: Route, groups: list[Group], owners: list, Wp: np.ndarray, fail: tuple) -> None:
    """The worst clearance failure (circle k, margin m, where: vertex, or -1 - leg): advance the group whose
    piece hit the circle, or have it absorb an obstacle of another group (_Absorb), or, when the route's own
    smoothed corner hit it, _RouteHit."""
    k, m, where = fail
    vert = where if where >= 0 else -1 - where
    bad = owner_of(owners, vert)
    if bad is None and where < 0:
        bad = owner_of(owners, vert + 1)
    if bad is None:
        c = route.circles[k]
        wp = vert if where >= 0 else min((vert, vert + 1), key=lambda i: math.hypot(Wp[i][0] - c[0], Wp[i][1] - c[1]))
        ri = route_index(owners, wp)
        raise _RouteHit(k, ri if ri is not None and 0 < ri < len(route.W) - 1 else None, m)
    if k not in groups[bad].members:
        raise _Absorb(groups[bad], k)
    _next_or_unfit(groups[bad], f"its last candidate came {-m:.3g} m into the safety circle of obstacle {k}")


def _cut_corner_and_replan(route: Route, obstacles, depth: int, conflicts: list[tuple[int, int]],
                           why: str) -> Avoidance:
    """Replace route waypoint i by P (on the leg before) and Q (on the leg after), at the same distance s
    from it, for a few s, and plan again on the new route (depth-limited); the shortest certified result."""
    W, kappa = route.W, route.kappa
    i, k = conflicts[0]
    if depth >= MAX_DEPTH:
        raise AvoidanceInfeasible(f"{why} (obstacle {k}, route waypoint {i}); no cut of that corner gives a "
                                  f"certified detour at kappa_max = {kappa:g} 1/m")
    if i <= 0 or i >= len(W) - 1:
        raise AvoidanceInfeasible(f"obstacle {k} near the route's end waypoint {i}: {why}")
    d_r = route.d
    c = np.asarray(obstacles[k].center, dtype=float)
    R = float(obstacles[k].safety_radius)
    l_in = float(np.hypot(*(W[i] - W[i - 1])))
    l_out = float(np.hypot(*(W[i + 1] - W[i])))
    u_in = (W[i] - W[i - 1]) / l_in
    u_out = (W[i + 1] - W[i]) / l_out
    smax = min(l_in - d_r[i - 1], l_out - d_r[i + 1])
    base = math.hypot(*(W[i] - c)) + R
    tries = sorted({min(base * f, smax * 0.999) for f in (0.5, 1.0, 1.5, 2.25, 3.4, 5.0)})[:CUT_TRIES]
    last: Exception | None = None
    best: Avoidance | None = None
    for s in tries:
        if s <= 1e-9:
            continue
        W2 = np.concatenate([W[:i], [W[i] - s * u_in, W[i] + s * u_out], W[i + 1:]])
        try:
            av = plan_route(W2, obstacles, kappa, route.side_mode, route.d_policy, route.c2, depth + 1)
        except AvoidanceInfeasible as e:
            last = e
            continue
        av.info.setdefault("corner_cuts", []).append({"waypoint": i, "s": s, "why": why})
        if best is None or _polyline_length(av) < _polyline_length(best):
            best = av
    if best is None:
        raise AvoidanceInfeasible(f"{why} (obstacle {k}, route waypoint {i}); cutting that corner gives no "
                                  f"certified detour either (last try: {last})")
    return best


def _polyline_length(av: Avoidance) -> float:
    return float(np.sum(np.hypot(*np.diff(av.waypoints, axis=0).T)))
