"""The corrected G2CBS avoidance strategy (method ``g2cbs``): the seed paper's idea, intermediate waypoints
around the obstacle then G2CBS smoothing, with the waypoints placed so that the smoothed curve is certified.

Construction (``docs/g2cbs-corrected.md`` has the derivation and every departure from eqs. 21-33):

* Per obstacle group, in the frame of the route leg it crosses (x along the leg, y towards the detour
  side): a trapezoid W0 (on the leg), W1, W2 (on the offset line y = h), W3 (on the leg), climb angle
  theta1 at W0/W1 and descent angle theta2 at W2/W3. W0 may coincide with the leg's first waypoint and W3
  with its last (the paper's "remove W3", step o), when that waypoint is an interior one.
* The curve of a G2CBS corner lies on the corner's side of the polygon inscribed in its spirals (the
  "chain", ``methods.avoidance.corner_chain``); the chains at W1 and W2 with the climb/descent lines form a
  convex inner boundary, and each circle is required to lie below all their supporting lines (a sufficient
  condition, linear in W1, W2 and h). For each (theta1, theta2) on a grid the least h and the W positions
  follow in closed form; the pair with the shortest estimated path is taken first.
* Every candidate is smoothed and certified: each leg holds its corners (smooth_corners), the peak
  curvature of every corner is c4 sin(gamma/2) / (d cos^2(gamma/2)) <= kappa_max (errata 5, checked), the
  joints are G2, and every safety circle is cleared by the continuous curve, proved by rigorous lower
  bounds (convex hulls of de Casteljau halves) and, where those are not enough, by the exact distance.
* Several obstacles: processed along the route; those on one leg whose detours would overlap form one
  enclosing detour; an obstacle that crosses two legs, or that the smoothed route corner hits, is handled
  by cutting the route corner (the waypoint is replaced by points on its two legs) and planning again.

Units: metres, radians, 1/m. Frames: world; leg frames as in ``methods.avoidance``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from scenarios import Scenario

from .avoidance import (
    LegFrame,
    bezier_distance_lb,
    chain_table,
    segment_distance,
)
from .base import Capabilities, Method, Param, PlanResult
from .detour_design import MAX_CANDIDATES, CandidateList, Design, design_candidates, save_scalar
from .g2cbs import (
    GAMMA_STRAIGHT,
    UTURN_MARGIN,
    LegTooShortError,
    SmoothingError,
    _const,
    _eq19,
    _gamma,
    _smooth_corners,
    path_from_corners,
    peak_curvature,
)
from .geometry import CubicBezier, Path
from .geometry.polyline import first_crossing

__all__ = ["AvoidanceInfeasible", "G2CBSCorrected", "avoidance_waypoints", "plan_avoidance", "Avoidance"]

#: clearance tolerance (m): a piece at distance >= R - CLEAR_TOL from a centre counts as clear
CLEAR_TOL = 1e-10
#: route-corner cuts tried per corner (fallback), and recursion depth of the fallback
CUT_TRIES = 6
MAX_DEPTH = 2


class AvoidanceInfeasible(SmoothingError):
    """The corrected construction cannot fit a certified detour; ``reason`` says why."""

    def __init__(self, reason: str):
        self.reason = reason
        super().__init__(reason)


def _route_d(W: np.ndarray, kappa: float, c2: str) -> tuple[list[float], list[float]]:
    """Deflection and minimum d at every waypoint (0 at the two ends), as lists of floats:
    ``g2cbs.corner_distances(W, kappa, c2, "min")`` (the same per-corner ``_gamma`` and eq. 19)."""
    Wl = W.tolist()
    c4 = _const(c2)[3]
    gam, d = [0.0], [0.0]
    for i in range(len(Wl) - 2):
        g = _gamma(Wl[i], Wl[i + 1], Wl[i + 2])[0]
        if g > math.pi - UTURN_MARGIN:
            raise AvoidanceInfeasible(f"the route cannot be smoothed: waypoint {i + 1} is a U-turn (gamma = "
                                      f"{g:.12g} rad): no finite d smooths it")
        gam.append(g)
        d.append(_eq19(g, kappa, c4) if g >= GAMMA_STRAIGHT else 0.0)  # kappa: the scenario's, validated
    gam.append(0.0)
    d.append(0.0)
    return gam, d


# -- smoothing and certification ------------------------------------------------------------------------------

@dataclass
class _Smoothed:
    W: np.ndarray
    gam: np.ndarray  # at every vertex (0 at the ends)
    d: np.ndarray
    corners: list  # g2cbs.Corner
    policy: str = "min"


def _smooth_polyline(W: np.ndarray, kappa: float, c2: str, policy: str, gam: np.ndarray) -> _Smoothed:
    """G2CBS corners of the polyline (the shared ``g2cbs.smooth_corners`` core, which checks that every leg
    holds its corners)."""
    try:
        corners = _smooth_corners(W, kappa, c2, policy)  # W: this module's finite polyline
    except LegTooShortError as e:
        raise AvoidanceInfeasible(f"leg {e.leg} ({e.length:.4g} m) cannot hold its corners ({e.needed:.4g} m)"
                                  ) from None
    d = np.zeros(len(W))
    for c in corners:
        d[c.index] = c.d
    return _Smoothed(W, gam, d, corners, policy)


def _d_of(corners, n: int) -> np.ndarray:
    d = np.zeros(n)
    for c in corners:
        d[c.index] = c.d
    return d


def _vertex_angles(W) -> np.ndarray:
    """Deflection (rad) at every vertex, 0 at the two ends (one arctan2 call over plain-float cross/dot);
    W: (N, 2) array or list of [x, y] floats."""
    Wl = W.tolist() if isinstance(W, np.ndarray) else W
    cr, dt = [0.0], [1.0]  # arctan2(0, 1) = 0 at the ends
    for (x0, y0), (x1, y1), (x2, y2) in zip(Wl, Wl[1:], Wl[2:], strict=False):
        ax, ay, bx, by = x1 - x0, y1 - y0, x2 - x1, y2 - y1
        cr.append(abs(ax * by - ay * bx))
        dt.append(ax * bx + ay * by)
    cr.append(0.0)
    dt.append(1.0)
    return np.arctan2(np.array(cr), np.array(dt))


def _line_segments(sm: _Smoothed) -> list[tuple[int, tuple, tuple]]:
    """The straight pieces (leg index, start, end): each leg between its corners' tangent points."""
    W = sm.W.tolist()
    d = sm.d.tolist()
    out = []
    for j in range(len(W) - 1):
        (ax, ay), (bx, by) = W[j], W[j + 1]
        L = math.hypot(bx - ax, by - ay)
        ux, uy = (bx - ax) / L, (by - ay) / L
        s0, s1 = d[j], L - d[j + 1]
        if s1 - s0 > 1e-12 * L:
            out.append((j, (ax + s0 * ux, ay + s0 * uy), (ax + s1 * ux, ay + s1 * uy)))
    return out


def _certify(sm: _Smoothed, circles: list[tuple[float, float, float]]) -> list[tuple[int, float, int]]:
    """Clearance of every circle: list of (circle index, lower bound of distance - R (m), vertex index of
    the worst piece, or -1 - leg index for a line). Rigorous: lines exactly; a corner's spirals lie in the
    disc of radius d about its waypoint (all their control points do), then in the convex hulls of their
    de Casteljau halves (``bezier_distance_lb``); the exact distance settles what the hulls leave open."""
    res = []
    lines = _line_segments(sm)
    corners = [(c, c.Wxy[0], c.Wxy[1], c.d) for c in sm.corners]
    for k, (cx, cy, R) in enumerate(circles):
        worst, where = math.inf, 0
        for j, a, b in lines:
            dd = segment_distance(a[0], a[1], b[0], b[1], cx, cy) - R
            if dd < worst:
                worst, where = dd, -1 - j
        target = R - CLEAR_TOL
        for c, wx, wy, dc in corners:
            lb = math.hypot(cx - wx, cy - wy) - dc
            if lb >= target and lb >= worst + R:
                continue
            if lb < target:
                lb = math.inf
                for P in _world_controls(c):
                    m = bezier_distance_lb(P, cx, cy, target, depth=4)
                    if m < target:
                        m = CubicBezier(P).min_distance((cx, cy))
                    lb = min(lb, m)
            if lb - R < worst:
                worst, where = lb - R, c.index
        res.append((k, worst, where))
    return res


def _world_controls(c) -> tuple[list, list]:
    """World control points of a g2cbs.Corner's two spirals, as lists of (x, y) (pure Python, from the
    corner's float control points; the same arithmetic as ``g2cbs._to_world``)."""
    wx, wy = c.Wxy
    L = c.local_floats
    out = []
    for off, phi in ((0, c.phi1), (8, c.phi2)):
        co, si = math.cos(phi), math.sin(phi)
        pts = [(L[off + 2 * m], L[off + 2 * m + 1]) for m in range(4)]
        out.append([(wx + co * x - si * y, wy + si * x + co * y) for x, y in pts])
    return out[0], out[1]


def _check_curvature(sm: _Smoothed, kappa: float, c2: str) -> None:
    for c in sm.corners:
        i = c.index
        pk = peak_curvature(float(c.gamma), float(c.d), c2)
        if not pk <= kappa * (1.0 + 1e-9):
            raise AvoidanceInfeasible(f"corner {i} would reach curvature {pk:.6g} 1/m > kappa_max")


def _to_path(sm: _Smoothed) -> Path:
    return path_from_corners(sm.W, sm.corners)


# -- groups on the route --------------------------------------------------------------------------------------

class _Group:
    """One detour on a leg: its obstacles, side, window [xlo, xhi] (m along the leg) and candidates."""

    __slots__ = ("leg", "members", "side", "sides", "cands", "pick", "xlo", "xhi", "design", "pending", "make",
                 "last_fail")

    def __init__(self, leg: int, members: list[int]):
        self.leg, self.members = leg, members  # members: obstacle indices
        self.side, self.sides, self.cands, self.pick = 1, [], [], 0
        self.xlo = self.xhi = 0.0
        self.design: Design | None = None
        self.pending: list[int] = []
        self.make: Any = None
        self.last_fail = ""


@dataclass
class Avoidance:
    """Result of the construction: the full polyline, the smoothed pieces, and facts per group."""

    waypoints: np.ndarray
    smoothed: _Smoothed
    info: dict[str, Any]
    clearance_lb: float

    def path(self) -> Path:
        return _to_path(self.smoothed)


class _Frames:
    """Leg frames of a route, built on first use (most legs carry no detour)."""

    def __init__(self, W: np.ndarray):
        self._W, self._f = W, {}

    def __getitem__(self, j: int) -> LegFrame:
        if j not in self._f:
            self._f[j] = LegFrame.of(self._W[j], self._W[j + 1])
        return self._f[j]


def _plan_route(W: np.ndarray, obstacles, kappa: float, side_mode: str, d_policy: str, c2: str,
                depth: int = 0) -> Avoidance:
    tab = chain_table(c2)
    n = len(W)
    gam_r, d_r = _route_d(W, kappa, c2)
    Wl = W.tolist()
    dl = d_r
    for j in range(n - 1):
        leg = math.hypot(Wl[j + 1][0] - Wl[j][0], Wl[j + 1][1] - Wl[j][1])
        need = dl[j] + dl[j + 1]
        if need > leg * (1.0 + 1e-9):
            raise AvoidanceInfeasible(f"route leg {j} ({leg:.4g} m) cannot hold its corners' spirals "
                                      f"({need:.4g} m) at kappa_max = {kappa:g} 1/m")
    circles = [(float(o.center[0]), float(o.center[1]), float(o.safety_radius)) for o in obstacles]
    for k, (cx, cy, R) in enumerate(circles):
        for end in (0, n - 1):
            if math.hypot(Wl[end][0] - cx, Wl[end][1] - cy) < R:
                raise AvoidanceInfeasible(f"route {'start' if end == 0 else 'end'} waypoint lies inside the "
                                          f"safety circle of obstacle {k}")
    frames = _Frames(W)
    # obstacle -> crossed legs
    per_leg: dict[int, list[int]] = {}
    corner_conflicts: list[tuple[int, int]] = []  # (waypoint index, obstacle)
    for k, (cx, cy, R) in enumerate(circles):
        crossed = [j for j in range(n - 1) if segment_distance(Wl[j][0], Wl[j][1], Wl[j + 1][0], Wl[j + 1][1],
                                                               cx, cy) < R - CLEAR_TOL]
        # runs of consecutive crossed legs: a lone leg gets a detour (a route that comes back past the same
        # circle gets one detour per pass); a run of two or more legs crosses the circle at a corner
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
    if corner_conflicts:
        return _cut_corner_and_replan(W, obstacles, kappa, side_mode, d_policy, c2, depth, corner_conflicts,
                                      "the safety circle crosses two legs")
    groups = _make_groups(W, frames, circles, per_leg, d_r, tab, kappa)
    for _ in range(len(obstacles) + 2):
        for g in groups:
            _init_group(g, W, frames, circles, d_r, gam_r, tab, kappa, c2, side_mode)
        try:
            return _solve_groups(W, groups, frames, circles, d_r, gam_r, tab, kappa, c2, side_mode, d_policy)
        except _GroupUnfit as e:
            g = e.group
            same = [h for h in groups if h.leg == g.leg and h is not g]
            if same:  # handle it together with its nearest neighbour on the leg: one enclosing detour
                other = min(same, key=lambda h: abs(h.xlo - g.xlo))
                g.members = sorted(set(g.members) | set(other.members))
                groups = [h for h in groups if h is not other]
                _windows(groups, frames, circles, d_r)
                continue
            n_ = len(W)
            gaps = {i: min(math.hypot(W[i][0] - circles[k][0], W[i][1] - circles[k][1]) - circles[k][2]
                           for k in g.members) for i in (g.leg, g.leg + 1)}
            near = min(gaps, key=gaps.get)
            reason = (f"no certified detour fits on leg {g.leg} around obstacle(s) {g.members} at kappa_max = "
                      f"{kappa:g} 1/m")
            if gaps[near] < 4.0 * _const(c2)[3] * math.sqrt(2.0) / kappa:  # 4 d_pi/2 (eq. 22)
                where = ('the route start' if near == 0 else 'the route end' if near == n_ - 1
                         else f'waypoint {near}')
                reason += (f": the safety circle comes within {gaps[near]:.3g} m of {where}, too close for the "
                           f"detour's corners")
            else:
                reason += f" within its part of the leg ({g.xlo:.4g} m to {g.xhi:.4g} m along it)"
            if g.last_fail:
                reason += f"; {g.last_fail}"
            ends = sorted((i for i in (g.leg, g.leg + 1) if 0 < i < n_ - 1), key=lambda i: gaps[i])
            if not ends:
                raise AvoidanceInfeasible(reason) from None
            return _cut_corner_and_replan(W, obstacles, kappa, side_mode, d_policy, c2, depth,
                                          [(ends[0], g.members[0])], reason)
        except _RouteHit as e:
            if e.waypoint is None or e.waypoint in (0, n - 1):
                raise AvoidanceInfeasible(f"obstacle {e.obstacle} is hit by the smoothed route near its end "
                                          f"(clearance {e.margin:.3g} m) and no detour applies") from None
            return _cut_corner_and_replan(W, obstacles, kappa, side_mode, d_policy, c2, depth,
                                          [(e.waypoint, e.obstacle)],
                                          "the smoothed route corner enters the safety circle")
        except _Absorb as e:
            e.group.members.append(e.obstacle)
            _windows(groups, frames, circles, d_r)
            continue
    raise AvoidanceInfeasible("no certified placement found")


class _GroupUnfit(Exception):
    def __init__(self, group):
        self.group = group


class _RouteHit(Exception):
    def __init__(self, obstacle, waypoint, margin):
        self.obstacle, self.waypoint, self.margin = obstacle, waypoint, margin


class _Absorb(Exception):
    def __init__(self, group, obstacle):
        self.group, self.obstacle = group, obstacle


def _dk45(tab) -> float:
    """d kappa at theta = 45 degrees, interpolated in the chain table (cached on the immutable table)."""
    v = tab.__dict__.get("_dk45")
    if v is None:
        v = tab.__dict__["_dk45"] = float(np.interp(math.pi / 4, tab.theta, tab.dk))
    return v


def _make_groups(W, frames, circles, per_leg, d_r, tab, kappa) -> list[_Group]:
    groups = []
    d45 = _dk45(tab) / kappa
    for j in sorted(per_leg):
        f = frames[j]
        ks = sorted(per_leg[j], key=lambda k: f.local_xy(circles[k])[0])
        cur: list[int] = []
        cur_hi = -math.inf
        for k in ks:
            x = f.local_xy(circles[k])[0]
            R = circles[k][2]
            if cur and x - R > cur_hi + 4.0 * d45 + 2.0 * R:
                groups.append(_Group(j, cur))
                cur = []
            cur.append(k)
            cur_hi = max(cur_hi, x + R)
        if cur:
            groups.append(_Group(j, cur))
    _windows(groups, frames, circles, d_r)
    return groups


def _group_sides(g: _Group, frames, circles, W, side_mode: str) -> list[int]:
    if side_mode == "left":
        return [1]
    if side_mode == "right":
        return [-1]
    f = frames[g.leg]
    # d_p of each side (methods.avoidance.lateral_distances): max(0, yc + R) left, max(0, R - yc) right
    ys = [(f.local_xy(circles[k])[1], circles[k][2]) for k in g.members]
    dl = max(max(0.0, y + r) for y, r in ys)
    dr = max(max(0.0, r - y) for y, r in ys)
    if abs(dl - dr) <= 1e-9 * max(dl, dr, 1e-300):
        # tie (centred on the leg): towards the inside of the route's next turn, else of the previous
        # turn, else left; mirror-symmetric except on a straight route
        s = 1
        for a, b, c in ((g.leg, g.leg + 1, g.leg + 2), (g.leg - 1, g.leg, g.leg + 1)):
            if 0 <= a and c < len(W):
                u1, u2 = W[b] - W[a], W[c] - W[b]
                cr = u1[0] * u2[1] - u1[1] * u2[0]
                if abs(cr) > 1e-12 * math.hypot(*u1) * math.hypot(*u2):
                    s = 1 if cr > 0 else -1
                    break
        first = s
    else:
        first = 1 if dl < dr else -1
    return [first, -first]


def _init_group(g: _Group, W, frames, circles, d_r, gam_r, tab, kappa, c2, side_mode) -> None:
    """Reset the group's candidates: designs on its first side now, on the other side when those run out."""
    g.sides = _group_sides(g, frames, circles, W, side_mode)
    g.cands = []
    g.pick = 0
    g.design = None
    g.pending = list(g.sides)
    g.make = lambda s: _group_designs(g, s, W, frames, circles, d_r, gam_r, tab, kappa, c2)


def _group_designs(g: _Group, s: int, W, frames, circles, d_r, gam_r, tab, kappa, c2) -> CandidateList:
    """The candidate designs of a group on side s (+1 left, -1 right), in its leg's normalised frame."""
    f = frames[g.leg]
    n = len(W)
    rows = []
    for k in g.members:
        x, y = f.local_xy(circles[k])
        rows.append((x, s * y, circles[k][2]))
    # circles wholly on the far side of the leg need no detour from this side
    near = [r for r in rows if r[1] + r[2] > 0.0] or rows
    j = g.leg
    left_merge = right_merge = None
    Wl = W.tolist() if isinstance(W, np.ndarray) else W
    ax, ay, ux, uy = f._f
    if j > 0 and g.xlo == d_r[j]:
        dx, dy = Wl[j][0] - Wl[j - 1][0], Wl[j][1] - Wl[j - 1][1]
        left_merge = {"phi": math.atan2(s * (-dx * uy + dy * ux), dx * ux + dy * uy), "length": math.hypot(dx, dy),
                      "d_far": float(d_r[j - 1]), "d_old": float(d_r[j]),
                      "s_old": save_scalar(float(gam_r[j]), c2) if d_r[j] > 0 else 0.0}
    if j + 2 < n and g.xhi == f.L - d_r[j + 1]:
        dx, dy = Wl[j + 2][0] - Wl[j + 1][0], Wl[j + 2][1] - Wl[j + 1][1]
        # mirrored frame: x -> -x, the outgoing direction seen backwards
        right_merge = {"phi": math.atan2(-s * (-dx * uy + dy * ux), dx * ux + dy * uy), "length": math.hypot(dx, dy),
                       "d_far": float(d_r[j + 2]), "d_old": float(d_r[j + 1]),
                       "s_old": save_scalar(float(gam_r[j + 1]), c2) if d_r[j + 1] > 0 else 0.0}
    return design_candidates(tab, kappa, c2, near, g.xlo, g.xhi, f.L, left_merge, right_merge)


def _advance(g: _Group) -> bool:
    """Move the group to its next candidate design; False when none is left."""
    while g.pick >= len(g.cands):
        if not g.pending:
            return False
        s = g.pending.pop(0)
        lazy = g.make(s)
        g.cands += [(s, lazy, k) for k in range(len(lazy))]
    s, lazy, k = g.cands[g.pick]
    g.pick += 1
    dsg = lazy[k]
    if dsg is None:  # this side's feasible pairs are exhausted: skip to the other side's
        g.cands = [c for c in g.cands[: g.pick - 1]] + [c for c in g.cands[g.pick:] if c[1] is not lazy]
        g.pick -= 1
        return _advance(g)
    g.side, g.design = s, dsg
    return True


def _assemble(W, frames, groups) -> tuple[np.ndarray, list, list]:
    """The polyline with every group's detour inserted, as an (N, 2) array and as a list of (x, y) floats;
    owners[i] = group index of vertex i (None for a route waypoint, ('r', j) records the route index)."""
    pts: list = []
    owners: list = []
    Wl = W.tolist()
    by_leg: dict[int, list[int]] = {}
    for gi, g in enumerate(groups):
        by_leg.setdefault(g.leg, []).append(gi)
    skip_start = False
    for j in range(len(W)):
        if not skip_start:
            pts.append(Wl[j])
            owners.append(("r", j))
        skip_start = False
        if j == len(W) - 1:
            break
        gis = sorted(by_leg.get(j, ()), key=lambda gi: groups[gi].design.x[0])
        f = frames[j] if gis else None
        for gi in gis:
            g = groups[gi]
            dsg = g.design
            x0, x1, x2, x3 = dsg.x
            s = g.side
            local = [(x0, 0.0), (x1, s * dsg.h), (x2, s * dsg.h), (x3, 0.0)]
            if dsg.merged[0]:
                owners[-1] = ("m", gi, j)
                local = local[1:]
            tail_merged = dsg.merged[1]
            if tail_merged:
                local = local[:-1]
            ax, ay, ux, uy = f._f
            for x, y in local:
                pts.append((ax + x * ux - y * uy, ay + x * uy + y * ux))  # = f.world_xy(x, y)
                owners.append(gi)
            if tail_merged:
                pts.append(Wl[j + 1])
                owners.append(("m", gi, j + 1))
                skip_start = True
    return np.array(pts), owners, pts


def _owner_of(owners, i: int):
    if i < 0 or i >= len(owners):
        return None
    o = owners[i]
    if isinstance(o, int):
        return o
    if isinstance(o, tuple) and o[0] == "m":
        return o[1]
    return None


def _route_index(owners, i: int):
    if 0 <= i < len(owners):
        o = owners[i]
        if isinstance(o, tuple):
            return o[1] if o[0] == "r" else o[2]
    return None


def _max_fit(sm: _Smoothed, kappa, c2, circles) -> _Smoothed:
    """d_policy = "max-fit": the largest d the legs allow (``g2cbs.corner_distances``) when the clearance
    certificate holds for it; otherwise the certified minimum-d path is kept (reported in the info)."""
    try:
        cand = _smooth_polyline(sm.W, kappa, c2, "max-fit", sm.gam)
    except AvoidanceInfeasible:  # pragma: no cover - max-fit d never exceeds what the legs hold
        return sm
    if all(m >= -CLEAR_TOL for _, m, _ in _certify(cand, circles)):
        cand.policy = "max-fit"
        return cand
    return sm


def _info(W, Wp, groups, frames, circles, sm, worst, owners) -> dict:
    gi = []
    dl = sm.d.tolist()
    for k, g in enumerate(groups):
        dsg = g.design
        ax, ay, ux, uy = frames[g.leg]._f
        pts = [[ax + x * ux - y * uy, ay + x * uy + y * ux]  # = LegFrame.world_xy(x, y)
               for x, y in ((dsg.x[0], 0.0), (dsg.x[1], g.side * dsg.h), (dsg.x[2], g.side * dsg.h),
                            (dsg.x[3], 0.0))]
        gi.append({"leg": g.leg, "obstacles": list(g.members), "side": "left" if g.side > 0 else "right",
                   "h": dsg.h, "theta1": dsg.theta1, "theta2": dsg.theta2,
                   "W0_merged": dsg.merged[0], "W3_merged": dsg.merged[1], "length_estimate": dsg.estimate,
                   "intermediate_waypoints": pts,
                   "d": [dv for i, dv in enumerate(dl) if _owner_of(owners, i) == k]})
    return {"groups": gi, "d": dl, "gamma": sm.gam.tolist(), "d_policy_applied": sm.policy,
            "clearance_lower_bound": worst, "route_waypoints_kept": int(len(W))}


def _solve_groups(W, groups, frames, circles, d_r, gam_r, tab, kappa, c2, side_mode, d_policy) -> Avoidance:
    """Pick each group's best candidate, assemble, smooth, certify; on a failure advance the candidate of
    the group responsible. Raises _GroupUnfit / _RouteHit / _Absorb for the caller to restructure."""
    n = len(W)
    for g in groups:
        if not _advance(g):
            raise _GroupUnfit(g)
    for _ in range(2 * MAX_CANDIDATES * max(1, len(groups)) + 2):
        Wp, owners, Wpl = _assemble(W, frames, groups)
        # no crossing waypoints (issue 4): a detour whose legs cross another leg is rejected and its group
        # tries its next candidate (a route that crosses itself is the route's own, and is let through)
        if groups and (cross := first_crossing(Wpl)) is not None:
            blame = [b for b in (_owner_of(owners, cross[0]), _owner_of(owners, cross[0] + 1),
                                 _owner_of(owners, cross[1]), _owner_of(owners, cross[1] + 1)) if b is not None]
            if blame:
                groups[blame[0]].last_fail = f"its last candidate made legs {cross[0]} and {cross[1]} cross"
                if not _advance(groups[blame[0]]):
                    raise _GroupUnfit(groups[blame[0]])
                continue
        gam = _vertex_angles(Wpl)
        uturn = [i for i, g in enumerate(gam.tolist()) if g > math.pi - UTURN_MARGIN]
        if uturn:
            bad = _owner_of(owners, uturn[0])
            if bad is None:
                raise AvoidanceInfeasible("the route turns back on itself (U-turn): G2CBS cannot smooth it")
            if not _advance(groups[bad]):
                raise _GroupUnfit(groups[bad])
            continue
        try:
            corners = _smooth_corners(Wp, kappa, c2, "min", Wl=Wpl)  # Wp: assembled here, finite
        except LegTooShortError as e:  # a detour's leg cannot hold its corners: blame its group
            j = e.leg
            bad = _owner_of(owners, j)
            if bad is None:
                bad = _owner_of(owners, j + 1)
            if bad is None:  # pragma: no cover - route legs were checked
                raise AvoidanceInfeasible(f"leg {j} cannot hold its corners") from None
            groups[bad].last_fail = f"its last candidate left leg {j} too short for its corners"
            if not _advance(groups[bad]):
                raise _GroupUnfit(groups[bad]) from None
            continue
        sm = _Smoothed(Wp, gam, _d_of(corners, len(Wp)), corners, "min")
        cert = _certify(sm, circles)
        fails = [(k, m, where) for k, m, where in cert if m < -CLEAR_TOL]
        if not fails:
            if d_policy == "max-fit":
                sm = _max_fit(sm, kappa, c2, circles)
                cert = _certify(sm, circles)
            _check_curvature(sm, kappa, c2)
            worst = min((m for _, m, _ in cert), default=math.inf)
            return Avoidance(Wp, sm, _info(W, Wp, groups, frames, circles, sm, worst, owners), worst)
        k, m, where = min(fails, key=lambda f: f[1])
        vert = where if where >= 0 else -1 - where
        bad = _owner_of(owners, vert)
        if bad is None and where < 0:
            bad = _owner_of(owners, vert + 1)
        if bad is None:
            if where < 0:
                wp = min((vert, vert + 1), key=lambda i: math.hypot(Wp[i][0] - circles[k][0],
                                                                     Wp[i][1] - circles[k][1]))
            else:
                wp = vert
            ri = _route_index(owners, wp)
            raise _RouteHit(k, ri if ri is not None and 0 < ri < n - 1 else None, m)
        if k not in groups[bad].members:
            raise _Absorb(groups[bad], k)
        groups[bad].last_fail = f"its last candidate came {-m:.3g} m into the safety circle of obstacle {k}"
        if not _advance(groups[bad]):
            raise _GroupUnfit(groups[bad])
    raise AvoidanceInfeasible("no certified placement found within the candidate budget")


def _windows(groups, frames, circles, d_r) -> None:
    """Each group's window on its leg: between the leg's corners, split between consecutive groups at the
    middle of the gap between their circles."""
    by_leg: dict[int, list[_Group]] = {}
    for g in groups:
        by_leg.setdefault(g.leg, []).append(g)
    for j, gs in by_leg.items():
        f = frames[j]
        ext = []
        for g in gs:
            xs = [f.local_xy(circles[k])[0] for k in g.members]
            Rs = [circles[k][2] for k in g.members]
            ext.append((min(x - r for x, r in zip(xs, Rs, strict=True)),
                        max(x + r for x, r in zip(xs, Rs, strict=True))))
        order = sorted(range(len(gs)), key=lambda i: ext[i][0])
        gs = [gs[i] for i in order]
        ext = [ext[i] for i in order]
        lo, hi = float(d_r[j]), float(f.L - d_r[j + 1])
        for i, g in enumerate(gs):
            g.xlo = lo if i == 0 else 0.5 * (ext[i - 1][1] + ext[i][0])
            g.xhi = hi if i == len(gs) - 1 else 0.5 * (ext[i][1] + ext[i + 1][0])


def _cut_corner_and_replan(W, obstacles, kappa, side_mode, d_policy, c2, depth, conflicts, why):
    """Replace route waypoint i by P (on the leg before) and Q (on the leg after), at the same distance s
    from it, for a few s, and plan again on the new route (depth-limited)."""
    if depth >= MAX_DEPTH:
        i, k = conflicts[0]
        raise AvoidanceInfeasible(f"{why} (obstacle {k}, route waypoint {i}); no cut of that corner gives a "
                                  f"certified detour at kappa_max = {kappa:g} 1/m")
    i, k = conflicts[0]
    n = len(W)
    if i <= 0 or i >= n - 1:
        raise AvoidanceInfeasible(f"obstacle {k} near the route's end waypoint {i}: {why}")
    gam_r, d_r = _route_d(W, kappa, c2)
    o = obstacles[k]
    c = np.asarray(o.center, dtype=float)
    R = float(o.safety_radius)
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
        P = W[i] - s * u_in
        Q = W[i] + s * u_out
        W2 = np.concatenate([W[:i], [P, Q], W[i + 1:]])
        try:
            av = _plan_route(W2, obstacles, kappa, side_mode, d_policy, c2, depth + 1)
        except AvoidanceInfeasible as e:
            last = e
            continue
        av.info.setdefault("corner_cuts", []).append({"waypoint": i, "s": s, "why": why})
        L = _poly_estimate(av)
        if best is None or L < _poly_estimate(best):
            best = av
    if best is None:
        raise AvoidanceInfeasible(f"{why} (obstacle {k}, route waypoint {i}); cutting that corner gives no "
                                  f"certified detour either (last try: {last})")
    return best


def _poly_estimate(av: Avoidance) -> float:
    return float(np.sum(np.hypot(*np.diff(av.waypoints, axis=0).T)))


# -- public API -----------------------------------------------------------------------------------------------

_SIDES = ("paper", "left", "right")
_POLICIES = ("min", "max-fit")
_C2 = ("exact", "paper")


def plan_avoidance(scenario: Scenario, side: str = "paper", d_policy: str = "min", c2: str = "exact") -> Avoidance:
    """The certified construction for ``scenario``; raises ``AvoidanceInfeasible`` with the reason."""
    if side not in _SIDES:
        raise ValueError(f"side must be one of {_SIDES}, got {side!r}")
    if d_policy not in _POLICIES:
        raise ValueError(f"d_policy must be one of {_POLICIES}, got {d_policy!r}")
    if c2 not in _C2:
        raise ValueError(f"c2 must be one of {_C2}, got {c2!r}")
    W = np.array(scenario.waypoints, dtype=float)
    return _plan_route(W, scenario.obstacles, float(scenario.kappa_max), side, d_policy, c2)


def avoidance_waypoints(scenario: Scenario, **params) -> tuple[np.ndarray, dict]:
    """The full polyline (m) the ``g2cbs`` method smooths: the route's waypoints with the detour waypoints
    inserted (first and last route waypoints kept; a waypoint may be replaced when the strategy cuts a route
    corner or merges W0/W3 into it), and an info dict (per obstacle group: leg, members, side, h, theta1,
    theta2, intermediate waypoints, d values; the certified clearance lower bound).

    ``params``: ``side`` ("paper" | "left" | "right"), ``d_policy`` ("min" | "max-fit"), ``c2`` ("exact" |
    "paper"). Raises ``AvoidanceInfeasible`` (a ``SmoothingError``, hence ``ValueError``) with the reason when
    the construction cannot fit.
    """
    unknown = set(params) - {"side", "d_policy", "c2"}
    if unknown:
        raise ValueError(f"avoidance_waypoints has no parameter(s) {sorted(unknown)}; allowed: side, d_policy, c2")
    av = plan_avoidance(scenario, **params)
    return av.waypoints.copy(), av.info


class G2CBSCorrected(Method):
    """The corrected G2CBS avoidance strategy: certified intermediate waypoints, then G2CBS smoothing."""

    name = "g2cbs"
    capabilities = Capabilities(multiple_obstacles=True, continuity="G2")
    parameters = {
        "side": Param("paper", "detour side: 'paper' = the smaller d_p (away from the centre) first, then the "
                      "other; 'left' / 'right' of the leg only", choices=_SIDES),
        "d_policy": Param("min", "corner distance d: 'min' = eq. (19); 'max-fit' = the largest d the legs "
                          "allow, pulled back towards eq. (19) until the clearance is certified",
                          choices=_POLICIES),
        "c2": Param("exact", "constant c2 of eq. (16): 'exact' (c1+1)(c1+4) or the printed 'paper' 7.2364",
                    choices=_C2),
    }

    def setup(self) -> None:
        chain_table(self.params["c2"])
        save_scalar(1.0, self.params["c2"])

    def _plan(self, scenario: Scenario) -> PlanResult:
        try:
            av = plan_avoidance(scenario, **self.params)
        except AvoidanceInfeasible as e:
            return PlanResult("infeasible", None, e.reason, {})
        path = av.path()
        return PlanResult("ok", path, "", {**av.info, "waypoints": av.waypoints.tolist()})
