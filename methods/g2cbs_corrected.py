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
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np

from scenarios import Scenario

from .avoidance import (
    LegFrame,
    bezier_distance_lb,
    chain_table,
    lateral_distances,
    segment_distance,
    spiral_length_ratio,
)
from .base import Method, Param, PlanResult
from .g2cbs import (
    GAMMA_STRAIGHT,
    UTURN_MARGIN,
    SmoothingError,
    _const,
    corner_distances,
    corner_spirals,
    peak_curvature,
)
from .geometry import CubicBezier, Line, Path

__all__ = ["AvoidanceInfeasible", "G2CBSCorrected", "avoidance_waypoints", "plan_avoidance", "Avoidance"]

#: clearance tolerance (m): a piece at distance >= R - CLEAR_TOL from a centre counts as clear
CLEAR_TOL = 1e-10
#: design margin (m) added to every safety radius when placing waypoints
DESIGN_MARGIN = 1e-7
#: how many (theta1, theta2, variant) candidates are certified before a group is declared unfit
MAX_CANDIDATES = 6
#: route-corner cuts tried per corner (fallback), and recursion depth of the fallback
CUT_TRIES = 6
MAX_DEPTH = 2


class AvoidanceInfeasible(SmoothingError):
    """The corrected construction cannot fit a certified detour; ``reason`` says why."""

    def __init__(self, reason: str):
        self.reason = reason
        super().__init__(reason)


# -- small helpers --------------------------------------------------------------------------------------------

@lru_cache(maxsize=4)
def _save_table(c2: str) -> tuple[np.ndarray, np.ndarray]:
    """s(gamma) = 2 - (corner length / d) on a grid of deflections (for the length estimate only)."""
    g = np.deg2rad(np.linspace(0.5, 178.0, 120))
    s = np.array([2.0 - spiral_length_ratio(float(x), c2) for x in g])
    return g, s


def _save(gamma, c2: str):
    g, s = _save_table(c2)
    return np.interp(gamma, g, s, left=0.0)


def _dk(gamma, c2: str):
    """Eq. (19) times kappa_max (m * 1/m); inf at gamma >= pi."""
    c4 = _const(c2)[3]
    gamma = np.asarray(gamma, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        ch = np.cos(0.5 * gamma)
        return np.where(ch > 1e-12, c4 * np.tan(0.5 * gamma) / np.where(ch > 1e-12, ch, 1.0), np.inf)


def _wrap(a):
    return (np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi


def _route_d(W: np.ndarray, kappa: float, c2: str) -> tuple[np.ndarray, np.ndarray]:
    """Deflection and minimum d at every waypoint (0 at the two ends)."""
    gam, d = corner_distances(W, kappa, c2, "min")
    return np.concatenate([[0.0], gam, [0.0]]), np.concatenate([[0.0], d, [0.0]])


# -- the per-group detour design ------------------------------------------------------------------------------

@dataclass
class _Side:
    """Closed-form bounds of one side (the W0/W1 side; the W2/W3 side is solved mirrored)."""

    hmin: np.ndarray  # (N,) least h for which the chain constraints and the leg fit hold
    slope: np.ndarray  # (N, ne+1, nc) b1(h) = min(slope h + icpt)
    icpt: np.ndarray
    base: np.ndarray  # (N,) x0 lower bound (W0 at base + ... ) ; a1 = base + h cot(theta)
    pinned: bool  # W0 is the leg's first waypoint
    extra: np.ndarray  # (N,) length-estimate change from this side's corners (negative = saving)
    d_end: np.ndarray  # (N,) d of the end corner (W0, or the merged waypoint's new d)


def _side_solve(tab, kappa: float, xc, yc, R, base, leg_need, pinned: bool, extra) -> _Side:
    th = tab.theta
    d = tab.dk / kappa
    cot = 1.0 / np.tan(th)
    sin = np.sin(th)
    # chord edges of the chain at W1
    beta = tab.beta[:, :, None]
    cb = 1.0 / np.tan(beta)
    icpt = xc[None, None, :] - cb * yc[None, None, :] + (d[:, None, None] * tab.off[:, :, None]
                                                          - R[None, None, :]) / np.sin(beta)
    slope = np.broadcast_to(cb, icpt.shape)
    # the climb line through W0, W1 (its full line; or, when the circle reaches below the leg and the climb
    # is steeper than the circle at Pc1, the segment from W0 = Pc1 upward)
    w = np.sqrt(np.maximum(R * R - yc * yc, 0.0))
    ic_line = xc[None, :] - cot[:, None] * yc[None, :] - R[None, :] / sin[:, None]
    valid = (yc[None, :] < 0.0) & (np.abs(yc[None, :]) < R[None, :]) & (
        np.cos(th)[:, None] * w[None, :] + yc[None, :] * sin[:, None] <= 0.0)
    ic_climb = np.where(valid, np.maximum(ic_line, (xc - w)[None, :]), ic_line)
    slope = np.concatenate([np.broadcast_to(cot[:, None, None], (len(th), 1, len(xc))), slope], axis=1)
    icpt = np.concatenate([ic_climb[:, None, :], icpt], axis=1)
    # a1(h) = base + h cot <= slope h + icpt for every edge and circle
    den = slope - cot[:, None, None]
    num = base[:, None, None] - icpt
    with np.errstate(divide="ignore", invalid="ignore"):
        hreq = np.where(den > 1e-12, num / np.where(den > 1e-12, den, 1.0), np.where(num <= 1e-12, -np.inf,
                                                                                       np.inf))
    hmin = np.max(hreq.reshape(len(th), -1), axis=1)
    hmin = np.maximum(hmin, leg_need * sin)
    return _Side(hmin, slope, icpt, base, pinned, extra, d)


@dataclass
class Design:
    """One placed detour in a leg frame (normalised: the detour towards +y)."""

    theta1: float
    theta2: float
    h: float
    x: tuple[float, float, float, float]  # x0, x1, x2, x3
    merged: tuple[bool, bool]  # W0 is the leg's first waypoint / W3 is its last
    estimate: float  # estimated length change (m)


def _design_candidates(tab, kappa: float, c2: str, circles: np.ndarray, xlo: float, xhi: float,
                       L: float, left_merge: dict | None, right_merge: dict | None) -> list[Design]:
    """Candidate detours for circles (nc, 3) = (xc, yc, R) in the normalised leg frame, within the window
    [xlo, xhi] (m) that the detour's spirals may use. ``left_merge`` / ``right_merge``: None, or the
    neighbouring leg's direction (rad, normalised frame), its length and the d of its far corner, when
    W0 / W3 may coincide with the leg's end waypoint."""
    xc, yc, R = circles[:, 0], circles[:, 1], circles[:, 2] + DESIGN_MARGIN
    th = tab.theta
    d = tab.dk / kappa
    N = len(th)
    ht = np.tan(0.5 * th)
    h_top = max(float(np.max(yc + R)), 1e-9)

    def variants(xc_, base_sep, merge):
        out = [_side_solve(tab, kappa, xc_, yc, R, base_sep + d, 2.0 * d, False, -d * tab.save)]
        if merge is not None:
            gam = np.abs(_wrap(th - merge["phi"]))
            dA = _dk(gam, c2) / kappa
            ok = (gam < math.pi - 1e-6) & (merge["d_far"] + dA <= merge["length"] * (1.0 - 1e-9))
            extra = -dA * _save(gam, c2) + merge["d_old"] * merge["s_old"]
            extra = np.where(ok, extra, np.inf)
            out.append(_side_solve(tab, kappa, xc_, yc, R, np.full(N, merge["x_pin"]), dA + d, True, extra))
            out[-1].d_end = dA
        return out

    lefts = variants(xc, xlo, left_merge)
    rmerge = None
    if right_merge is not None:
        rmerge = dict(right_merge)
        rmerge["x_pin"] = -L
    rights = variants(-xc, -xhi, rmerge)
    cands: list[tuple[float, int, int, int, int, float]] = []
    cot = 1.0 / np.tan(th)
    for li, Ls in enumerate(lefts):
        for ri, Rs in enumerate(rights):
            H = np.maximum(np.maximum(Ls.hmin[:, None], Rs.hmin[None, :]), h_top)
            width = (-Rs.base[None, :] - H * cot[None, :]) - (Ls.base[:, None] + H * cot[:, None])
            feas = np.isfinite(H) & (width >= (d[:, None] + d[None, :]) * (1.0 + 1e-12))
            J = H * (ht[:, None] + ht[None, :]) - d[:, None] * tab.save[:, None] - d[None, :] * tab.save[None, :]
            J = J + Ls.extra[:, None] + Rs.extra[None, :]
            J = np.where(feas & np.isfinite(J), J, np.inf)
            flat = np.argsort(J, axis=None)[:MAX_CANDIDATES]
            for f in flat:
                i, j = divmod(int(f), N)
                if np.isfinite(J[i, j]):
                    cands.append((float(J[i, j]), li, ri, i, j, float(H[i, j])))
    cands.sort(key=lambda c: c[0])
    out = []
    for J, li, ri, i, j, H in cands[:MAX_CANDIDATES]:
        Ls, Rs = lefts[li], rights[ri]
        a1 = Ls.base[i] + H * cot[i]
        b1 = float(np.min(Ls.slope[i] * H + Ls.icpt[i]))
        b2 = -(Rs.base[j] + H * cot[j])
        a2 = -float(np.min(Rs.slope[j] * H + Rs.icpt[j]))
        wneed = d[i] + d[j]
        if Ls.pinned and Rs.pinned:
            x1, x2 = a1, b2
        elif Ls.pinned:
            x1 = a1
            x2 = min(max(a2, x1 + wneed), b2)
        elif Rs.pinned:
            x2 = b2
            x1 = max(min(b1, x2 - wneed), a1)
        else:
            x1, x2 = b1, max(a2, b1 + wneed)
            if x2 > b2:
                x2 = b2
                x1 = max(min(b1, x2 - wneed), a1)
        x0 = x1 - H * cot[i]
        x3 = x2 + H * cot[j]
        if Ls.pinned:
            x0 = 0.0
        if Rs.pinned:
            x3 = L
        out.append(Design(float(th[i]), float(th[j]), H, (x0, x1, x2, x3), (Ls.pinned, Rs.pinned), J))
    return out


# -- smoothing and certification ------------------------------------------------------------------------------

@dataclass
class _Smoothed:
    W: np.ndarray
    gam: np.ndarray  # at every vertex (0 at the ends)
    d: np.ndarray
    spirals: list  # (vertex index, B (4,2), E (4,2))


def _smooth_polyline(W: np.ndarray, kappa: float, c2: str, d: np.ndarray, gam: np.ndarray) -> _Smoothed:
    legs = np.hypot(*np.diff(W, axis=0).T)
    need = d[:-1] + d[1:]
    bad = np.nonzero(need > legs * (1.0 + 1e-9))[0]
    if len(bad):
        j = int(bad[0])
        raise AvoidanceInfeasible(f"leg {j} ({legs[j]:.4g} m) cannot hold its corners ({need[j]:.4g} m)")
    spirals = []
    for i in range(1, len(W) - 1):
        if gam[i] < GAMMA_STRAIGHT:
            continue
        B, E = corner_spirals(W[i - 1], W[i], W[i + 1], kappa, c2, d=float(d[i]))
        spirals.append((i, B, E))
    return _Smoothed(W, gam, d, spirals)


def _vertex_angles(W: np.ndarray) -> np.ndarray:
    a = W[1:-1] - W[:-2]
    b = W[2:] - W[1:-1]
    g = np.arctan2(np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]), a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1])
    return np.concatenate([[0.0], g, [0.0]])


def _line_segments(sm: _Smoothed) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """The straight pieces (leg index, start, end)."""
    W = sm.W
    out = []
    ends = {i: (B[0], E[0]) for i, B, E in sm.spirals}
    for j in range(len(W) - 1):
        a = ends[j][1] if j in ends else W[j]
        b = ends[j + 1][0] if (j + 1) in ends else W[j + 1]
        if math.hypot(*(b - a)) > 1e-12 * max(1.0, float(np.max(np.abs(W)))):
            out.append((j, a, b))
    return out


def _certify(sm: _Smoothed, circles: list[tuple[float, float, float]]) -> list[tuple[int, float, int]]:
    """Clearance of every circle: list of (circle index, lower bound of distance - R (m), vertex index of
    the worst piece, or -1 - leg index for a line). The bound is rigorous; exact where the hulls are not
    enough."""
    res = []
    lines = _line_segments(sm)
    for k, (cx, cy, R) in enumerate(circles):
        worst, where = math.inf, 0
        for j, a, b in lines:
            dd = segment_distance(a[0], a[1], b[0], b[1], cx, cy) - R
            if dd < worst:
                worst, where = dd, -1 - j
        for i, B, E in sm.spirals:
            for P in (B, E):
                lb = bezier_distance_lb(P, cx, cy, R - CLEAR_TOL, depth=4)
                if lb < R - CLEAR_TOL:
                    lb = CubicBezier(P).min_distance((cx, cy))
                if lb - R < worst:
                    worst, where = lb - R, i
        res.append((k, worst, where))
    return res


def _check_curvature(sm: _Smoothed, kappa: float, c2: str) -> None:
    for i, _, _ in sm.spirals:
        pk = peak_curvature(float(sm.gam[i]), float(sm.d[i]), c2)
        if not pk <= kappa * (1.0 + 1e-9):
            raise AvoidanceInfeasible(f"corner {i} would reach curvature {pk:.6g} 1/m > kappa_max")


def _to_path(sm: _Smoothed) -> Path:
    W = sm.W
    pieces: list = []
    cursor = W[0]
    eps = 1e-12 * max(1.0, float(np.max(np.abs(W))))
    for _, B, E in sm.spirals:
        if math.hypot(*(B[0] - cursor)) > eps:
            pieces.append(Line(cursor, B[0]))
        pieces.append(CubicBezier(B))
        pieces.append(CubicBezier(E[::-1]))
        cursor = E[0]
    if math.hypot(*(W[-1] - cursor)) > eps:
        pieces.append(Line(cursor, W[-1]))
    return Path(pieces)


# -- groups on the route --------------------------------------------------------------------------------------

@dataclass
class _Group:
    leg: int
    members: list[int]  # obstacle indices
    side: int = 1
    sides: list[int] = field(default_factory=list)
    cands: list = field(default_factory=list)
    pick: int = 0
    xlo: float = 0.0
    xhi: float = 0.0
    design: Design | None = None


@dataclass
class Avoidance:
    """Result of the construction: the full polyline, the smoothed pieces, and facts per group."""

    waypoints: np.ndarray
    smoothed: _Smoothed
    info: dict[str, Any]
    clearance_lb: float

    def path(self) -> Path:
        return _to_path(self.smoothed)


def _segment_dist_pt(a, b, c) -> float:
    return segment_distance(a[0], a[1], b[0], b[1], c[0], c[1])


def _plan_route(W: np.ndarray, obstacles, kappa: float, side_mode: str, d_policy: str, c2: str,
                depth: int = 0) -> Avoidance:
    tab = chain_table(c2)
    n = len(W)
    gam_r, d_r = _route_d(W, kappa, c2)
    legs = np.hypot(*np.diff(W, axis=0).T)
    need = d_r[:-1] + d_r[1:]
    if np.any(need > legs * (1.0 + 1e-9)):
        j = int(np.argmax(need > legs * (1.0 + 1e-9)))
        raise AvoidanceInfeasible(f"route leg {j} ({legs[j]:.4g} m) cannot hold its corners' spirals "
                                  f"({need[j]:.4g} m) at kappa_max = {kappa:g} 1/m")
    circles = [(float(o.center[0]), float(o.center[1]), float(o.safety_radius)) for o in obstacles]
    for k, (cx, cy, R) in enumerate(circles):
        for end in (0, n - 1):
            if math.hypot(W[end][0] - cx, W[end][1] - cy) < R:
                raise AvoidanceInfeasible(f"route {'start' if end == 0 else 'end'} waypoint lies inside the "
                                          f"safety circle of obstacle {k}")
    frames = [LegFrame.of(W[j], W[j + 1]) for j in range(n - 1)]
    # obstacle -> crossed legs
    per_leg: dict[int, list[int]] = {}
    corner_conflicts: list[tuple[int, int]] = []  # (waypoint index, obstacle)
    for k, (cx, cy, R) in enumerate(circles):
        crossed = [j for j in range(n - 1) if _segment_dist_pt(W[j], W[j + 1], (cx, cy)) < R - CLEAR_TOL]
        if len(crossed) == 1:
            per_leg.setdefault(crossed[0], []).append(k)
        elif len(crossed) > 1:
            # the corner nearest to the centre among the crossed legs' shared waypoints
            js = [j for j in crossed if j + 1 in crossed]
            cand = [j + 1 for j in js] or [crossed[0] + 1 if crossed[0] + 1 < n - 1 else crossed[0]]
            wp = min(cand, key=lambda i: math.hypot(W[i][0] - cx, W[i][1] - cy))
            corner_conflicts.append((wp, k))
    if corner_conflicts:
        return _cut_corner_and_replan(W, obstacles, kappa, side_mode, d_policy, c2, depth, corner_conflicts,
                                      "obstacle crosses two legs")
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
            ends = [i for i in (g.leg, g.leg + 1) if 0 < i < n_ - 1]
            if not ends:
                raise AvoidanceInfeasible(
                    f"no certified detour fits on leg {g.leg} around obstacle(s) {g.members} at kappa_max = "
                    f"{kappa:g} 1/m: the leg is too short for the detour's corners") from None
            f = frames[g.leg]
            xc = float(np.mean([f.to_local(circles[k][:2])[0] for k in g.members]))
            ends.sort(key=lambda i: abs((0.0 if i == g.leg else f.L) - xc))
            return _cut_corner_and_replan(W, obstacles, kappa, side_mode, d_policy, c2, depth,
                                          [(ends[0], g.members[0])], "no detour fits on the leg")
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


def _make_groups(W, frames, circles, per_leg, d_r, tab, kappa) -> list[_Group]:
    groups = []
    d45 = float(np.interp(math.pi / 4, tab.theta, tab.dk)) / kappa
    for j in sorted(per_leg):
        f = frames[j]
        ks = sorted(per_leg[j], key=lambda k: float(f.to_local(circles[k][:2])[0]))
        cur: list[int] = []
        cur_hi = -math.inf
        for k in ks:
            x = float(f.to_local(circles[k][:2])[0])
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
    dl = max(lateral_distances(f.A, f.A + f.u, circles[k][:2], circles[k][2])[0] for k in g.members)
    dr = max(lateral_distances(f.A, f.A + f.u, circles[k][:2], circles[k][2])[1] for k in g.members)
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
    g.sides = _group_sides(g, frames, circles, W, side_mode)
    g.cands = []
    g.pick = 0
    g.design = None
    for s in g.sides:
        g.cands += [(s, dsg) for dsg in _group_designs(g, s, W, frames, circles, d_r, gam_r, tab, kappa, c2)]


def _group_designs(g: _Group, s: int, W, frames, circles, d_r, gam_r, tab, kappa, c2) -> list[Design]:
    f = frames[g.leg]
    n = len(W)
    loc = np.array([f.to_local(circles[k][:2]) for k in g.members])
    arr = np.column_stack([loc[:, 0], s * loc[:, 1], [circles[k][2] for k in g.members]])
    # circles wholly on the far side of the leg need no detour from this side
    keep = arr[:, 1] + arr[:, 2] > 0.0
    if not np.any(keep):
        keep[:] = True
    arr = arr[keep]
    j = g.leg
    left_merge = right_merge = None
    if j > 0 and g.xlo == d_r[j]:
        din = f.direction_local(W[j] - W[j - 1])
        left_merge = {"phi": math.atan2(s * din[1], din[0]), "length": float(np.hypot(*(W[j] - W[j - 1]))),
                      "d_far": float(d_r[j - 1]), "d_old": float(d_r[j]),
                      "s_old": float(_save(gam_r[j], c2)) if d_r[j] > 0 else 0.0, "x_pin": 0.0}
    if j + 2 < n and g.xhi == f.L - d_r[j + 1]:
        dout = f.direction_local(W[j + 2] - W[j + 1])
        # mirrored frame: x -> -x, the outgoing direction seen backwards
        right_merge = {"phi": math.atan2(s * dout[1], -dout[0]), "length": float(np.hypot(*(W[j + 2] - W[j + 1]))),
                       "d_far": float(d_r[j + 2]), "d_old": float(d_r[j + 1]),
                       "s_old": float(_save(gam_r[j + 1], c2)) if d_r[j + 1] > 0 else 0.0}
    return _design_candidates(tab, kappa, c2, arr, g.xlo, g.xhi, f.L, left_merge, right_merge)


def _advance(g: _Group) -> bool:
    """Move the group to its next candidate design; False when none is left."""
    if g.pick >= len(g.cands):
        return False
    g.side, g.design = g.cands[g.pick]
    g.pick += 1
    return True


def _assemble(W, frames, groups) -> tuple[np.ndarray, list]:
    """The polyline with every group's detour inserted; owners[i] = group index of vertex i (None for a
    route waypoint, ('r', j) records the route index)."""
    pts: list[np.ndarray] = []
    owners: list = []
    by_leg: dict[int, list[int]] = {}
    for gi, g in enumerate(groups):
        by_leg.setdefault(g.leg, []).append(gi)
    skip_start = False
    for j in range(len(W)):
        if not skip_start:
            pts.append(W[j])
            owners.append(("r", j))
        skip_start = False
        if j == len(W) - 1:
            break
        f = frames[j]
        gis = sorted(by_leg.get(j, []), key=lambda gi: groups[gi].design.x[0])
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
            for xy in local:
                pts.append(f.to_world(np.array(xy)))
                owners.append(gi)
            if tail_merged:
                pts.append(W[j + 1])
                owners.append(("m", gi, j + 1))
                skip_start = True
    return np.array(pts), owners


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


def _max_fit(sm: _Smoothed, kappa, c2, circles, dmin) -> _Smoothed:
    """d_policy = "max-fit": the largest d the legs allow (g2cbs.corner_distances), pulled back towards the
    minimum d (d = dmin + lam (dmax - dmin), lam = 1, 1/2, 1/4, ..., 0) until the clearance certificate
    holds; lam = 0 is the certified minimum-d path."""
    _, dmax = corner_distances(sm.W, kappa, c2, "max-fit")
    dmax = np.concatenate([[0.0], dmax, [0.0]])
    for lam in (1.0, 0.5, 0.25, 0.125):
        d = dmin + lam * (dmax - dmin)
        try:
            cand = _smooth_polyline(sm.W, kappa, c2, d, sm.gam)
        except AvoidanceInfeasible:
            continue
        if all(m >= -CLEAR_TOL for _, m, _ in _certify(cand, circles)):
            return cand
    return sm


def _info(W, Wp, groups, frames, circles, sm, worst) -> dict:
    gi = []
    for g in groups:
        dsg = g.design
        f = frames[g.leg]
        pts = [f.to_world(np.array(xy)) for xy in ((dsg.x[0], 0.0), (dsg.x[1], g.side * dsg.h),
                                                   (dsg.x[2], g.side * dsg.h), (dsg.x[3], 0.0))]
        gi.append({"leg": g.leg, "obstacles": list(g.members), "side": "left" if g.side > 0 else "right",
                   "h": dsg.h, "theta1": dsg.theta1, "theta2": dsg.theta2,
                   "W0_merged": dsg.merged[0], "W3_merged": dsg.merged[1],
                   "intermediate_waypoints": np.array(pts).tolist(),
                   "d": [float(x) for x in sm.d[1:-1] if x > 0]})
    return {"groups": gi, "d": sm.d.tolist(), "gamma": sm.gam.tolist(), "clearance_lower_bound": worst,
            "route_waypoints_kept": int(len(W))}


def _solve_groups(W, groups, frames, circles, d_r, gam_r, tab, kappa, c2, side_mode, d_policy) -> Avoidance:
    """Pick each group's best candidate, assemble, smooth, certify; on a failure advance the candidate of
    the group responsible. Raises _GroupUnfit / _RouteHit / _Absorb for the caller to restructure."""
    n = len(W)
    for g in groups:
        if not _advance(g):
            raise _GroupUnfit(g)
    for _ in range(2 * MAX_CANDIDATES * max(1, len(groups)) + 2):
        Wp, owners = _assemble(W, frames, groups)
        gam = _vertex_angles(Wp)
        uturn = np.nonzero(gam > math.pi - UTURN_MARGIN)[0]
        if len(uturn):
            bad = _owner_of(owners, int(uturn[0]))
            if bad is None:
                raise AvoidanceInfeasible("the route turns back on itself (U-turn): G2CBS cannot smooth it")
            if not _advance(groups[bad]):
                raise _GroupUnfit(groups[bad])
            continue
        _, dpol = corner_distances(Wp, kappa, c2, "min")
        dmin = np.concatenate([[0.0], dpol, [0.0]])
        legs = np.hypot(*np.diff(Wp, axis=0).T)
        short = np.nonzero(dmin[:-1] + dmin[1:] > legs * (1.0 + 1e-9))[0]
        if len(short):
            j = int(short[0])
            bad = _owner_of(owners, j)
            if bad is None:
                bad = _owner_of(owners, j + 1)
            if bad is None:  # pragma: no cover - route legs were checked
                raise AvoidanceInfeasible(f"leg {j} cannot hold its corners")
            if not _advance(groups[bad]):
                raise _GroupUnfit(groups[bad])
            continue
        sm = _smooth_polyline(Wp, kappa, c2, dmin, gam)
        cert = _certify(sm, circles)
        fails = [(k, m, where) for k, m, where in cert if m < -CLEAR_TOL]
        if not fails:
            if d_policy == "max-fit":
                sm = _max_fit(sm, kappa, c2, circles, dmin)
                cert = _certify(sm, circles)
            _check_curvature(sm, kappa, c2)
            worst = min((m for _, m, _ in cert), default=math.inf)
            return Avoidance(Wp, sm, _info(W, Wp, groups, frames, circles, sm, worst), worst)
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
            xs = [float(f.to_local(circles[k][:2])[0]) for k in g.members]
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
        raise AvoidanceInfeasible(f"obstacle {k} near route waypoint {i}: {why}, and no cut of that corner "
                                  f"gives a certified detour at kappa_max = {kappa:g} 1/m")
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
        raise AvoidanceInfeasible(f"obstacle {k} near route waypoint {i}: {why}; no cut of that corner gives a "
                                  f"certified detour at kappa_max = {kappa:g} 1/m (last: {last})")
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
    handles_multiple_obstacles = True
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
        _save_table(self.params["c2"])

    def _plan(self, scenario: Scenario) -> PlanResult:
        try:
            av = plan_avoidance(scenario, **self.params)
        except AvoidanceInfeasible as e:
            return PlanResult("infeasible", None, e.reason, {})
        path = av.path()
        return PlanResult("ok", path, "", {**av.info, "waypoints": av.waypoints.tolist()})
