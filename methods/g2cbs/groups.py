"""Obstacle groups of the corrected G2CBS strategy (method ``g2cbs``): which obstacles share a detour, the
part of its leg each detour may use, its side, its candidate designs, and the polyline with every detour
inserted.

Units: metres, radians; frames: world, and the leg frames of ``frames.LegFrame``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .chains import ChainTable, save_scalar
from .detour import CandidateList, Design, Merge, design_candidates
from .frames import LegFrame

__all__ = ["Frames", "Group", "Route", "advance", "assemble", "init_group", "make_groups", "owner_of",
           "route_index", "windows"]


class Frames:
    """Leg frames of a route, built on first use (most legs carry no detour)."""

    def __init__(self, W: np.ndarray):
        self._W, self._f = W, {}

    def __getitem__(self, j: int) -> LegFrame:
        if j not in self._f:
            self._f[j] = LegFrame.of(self._W[j], self._W[j + 1])
        return self._f[j]


@dataclass(frozen=True)
class Route:
    """What every step of one planning pass reads: the route's waypoints (N, 2) (m) and as a list of floats,
    its leg frames, the safety circles (cx, cy, R) (m), the deflection (rad) and eq. (19)'s d (m) at every
    waypoint (0 at the ends), the chain table, kappa_max (1/m) and the method's settings (side, d policy,
    c2)."""

    W: np.ndarray
    Wl: list
    frames: Frames
    circles: list[tuple[float, float, float]]
    gam: list[float]
    d: list[float]
    tab: ChainTable
    kappa: float
    side_mode: str
    d_policy: str
    c2: str


class Group:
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


def make_groups(route: Route, per_leg: dict[int, list[int]]) -> list[Group]:
    """The groups of the obstacles crossing each leg (``per_leg``: leg -> obstacle indices): along the leg,
    neighbours whose circles are closer than 4 d(45 degrees) + 2 R share a detour."""
    groups = []
    d45 = route.tab.dk45 / route.kappa
    circles = route.circles
    for j in sorted(per_leg):
        f = route.frames[j]
        ks = sorted(per_leg[j], key=lambda k: f.local_xy(circles[k])[0])
        cur: list[int] = []
        cur_hi = -math.inf
        for k in ks:
            x = f.local_xy(circles[k])[0]
            R = circles[k][2]
            if cur and x - R > cur_hi + 4.0 * d45 + 2.0 * R:
                groups.append(Group(j, cur))
                cur = []
            cur.append(k)
            cur_hi = max(cur_hi, x + R)
        if cur:
            groups.append(Group(j, cur))
    windows(groups, route)
    return groups


def windows(groups: list[Group], route: Route) -> None:
    """Each group's window on its leg: between the leg's corners, split between consecutive groups at the
    middle of the gap between their circles."""
    by_leg: dict[int, list[Group]] = {}
    for g in groups:
        by_leg.setdefault(g.leg, []).append(g)
    circles, d_r = route.circles, route.d
    for j, gs in by_leg.items():
        f = route.frames[j]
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


def _sides(g: Group, route: Route) -> list[int]:
    """The sides (+1 left, -1 right) a group tries, in order: the side with the smaller d_p first
    (``frames.lateral_distances``: max(0, yc + R) left, max(0, R - yc) right), then the other."""
    if route.side_mode == "left":
        return [1]
    if route.side_mode == "right":
        return [-1]
    f, W = route.frames[g.leg], route.W
    ys = [(f.local_xy(route.circles[k])[1], route.circles[k][2]) for k in g.members]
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


def init_group(g: Group, route: Route) -> None:
    """Reset the group's candidates: designs on its first side now, on the other side when those run out."""
    g.sides = _sides(g, route)
    g.cands = []
    g.pick = 0
    g.design = None
    g.pending = list(g.sides)
    g.make = lambda s: _designs(g, s, route)


def _merge(route: Route, near: int, far: int, s: float, f: LegFrame) -> Merge:
    """The ``Merge`` facts of waypoint ``near`` whose other leg runs to ``far``, seen from side s (the
    mirrored frame when far is after near on the route: x -> -x, the outgoing direction seen backwards)."""
    Wl, d_r = route.Wl, route.d
    dx, dy = Wl[max(near, far)][0] - Wl[min(near, far)][0], Wl[max(near, far)][1] - Wl[min(near, far)][1]
    _, _, ux, uy = f.floats
    sy = s if far < near else -s
    return Merge(math.atan2(sy * (-dx * uy + dy * ux), dx * ux + dy * uy), math.hypot(dx, dy), float(d_r[far]),
                 float(d_r[near]), save_scalar(float(route.gam[near]), route.c2) if d_r[near] > 0 else 0.0)


def _designs(g: Group, s: int, route: Route) -> CandidateList:
    """The candidate designs of a group on side s (+1 left, -1 right), in its leg's normalised frame."""
    f = route.frames[g.leg]
    rows = []
    for k in g.members:
        x, y = f.local_xy(route.circles[k])
        rows.append((x, s * y, route.circles[k][2]))
    # circles wholly on the far side of the leg need no detour from this side
    near = [r for r in rows if r[1] + r[2] > 0.0] or rows
    j = g.leg
    left = _merge(route, j, j - 1, s, f) if j > 0 and g.xlo == route.d[j] else None
    right = _merge(route, j + 1, j + 2, s, f) if j + 2 < len(route.W) and g.xhi == f.L - route.d[j + 1] else None
    return design_candidates(route.tab, route.kappa, route.c2, near, g.xlo, g.xhi, f.L, left, right)


def advance(g: Group) -> bool:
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
        return advance(g)
    g.side, g.design = s, dsg
    return True


def detour_points(g: Group, f: LegFrame) -> list[tuple[float, float]]:
    """W0..W3 of the group's design in world coordinates (m)."""
    dsg = g.design
    x0, x1, x2, x3 = dsg.x
    ax, ay, ux, uy = f.floats
    return [(ax + x * ux - y * uy, ay + x * uy + y * ux)  # = f.world_xy(x, y)
            for x, y in ((x0, 0.0), (x1, g.side * dsg.h), (x2, g.side * dsg.h), (x3, 0.0))]


def assemble(route: Route, groups: list[Group]) -> tuple[np.ndarray, list, list]:
    """The polyline with every group's detour inserted, as an (N, 2) array and as a list of (x, y) floats;
    owners[i] = group index of vertex i (("r", j) for route waypoint j, ("m", group, j) for a route
    waypoint a detour's W0 or W3 merged with)."""
    pts: list = []
    owners: list = []
    Wl = route.Wl
    by_leg: dict[int, list[int]] = {}
    for gi, g in enumerate(groups):
        by_leg.setdefault(g.leg, []).append(gi)
    skip_start = False
    for j in range(len(Wl)):
        if not skip_start:
            pts.append(Wl[j])
            owners.append(("r", j))
        skip_start = False
        if j == len(Wl) - 1:
            break
        for gi in sorted(by_leg.get(j, ()), key=lambda gi: groups[gi].design.x[0]):
            g = groups[gi]
            local = detour_points(g, route.frames[j])
            if g.design.merged[0]:
                owners[-1] = ("m", gi, j)
                local = local[1:]
            tail_merged = g.design.merged[1]
            if tail_merged:
                local = local[:-1]
            pts += local
            owners += [gi] * len(local)
            if tail_merged:
                pts.append(Wl[j + 1])
                owners.append(("m", gi, j + 1))
                skip_start = True
    return np.array(pts), owners, pts


def owner_of(owners: list, i: int) -> int | None:
    """The group that placed vertex i of an assembled polyline (None for a route waypoint)."""
    if i < 0 or i >= len(owners):
        return None
    o = owners[i]
    if isinstance(o, int):
        return o
    if isinstance(o, tuple) and o[0] == "m":
        return o[1]
    return None


def route_index(owners: list, i: int) -> int | None:
    """The route waypoint index of vertex i of an assembled polyline (None for a detour's own vertex)."""
    if 0 <= i < len(owners):
        o = owners[i]
        if isinstance(o, tuple):
            return o[1] if o[0] == "r" else o[2]
    return None
