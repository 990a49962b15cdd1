"""Geometry shared by the G2CBS avoidance strategies (printed and corrected): the local frame of a route leg,
the contact points Pc1/Pc2 and tangent points Pt1/Pt2 of a safety circle, the lateral distance d_p, the
inner boundary ("chain") of a G2CBS corner, and rigorous lower bounds on the distance from a point to a
cubic Bézier.

Frame and units: metres, radians CCW from +x. A leg frame has x along the leg (from its first waypoint A)
and y to the left of it (CCW normal); "side" +1 is the left of the leg, -1 the right.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np

from .g2cbs import C2Choice, _const, corner_spirals
from .geometry.pieces import frozen

__all__ = [
    "LegFrame", "contact_points", "tangent_points", "lateral_distances", "paper_side", "corner_chain",
    "chain_table", "segment_distance", "bezier_distance_lb", "spiral_length_ratio",
]


class LegFrame:
    """Local frame of the leg A -> B: origin A (m), unit direction u, unit left normal v, length L (m).

    ``_f`` = (Ax, Ay, ux, uy) as floats, for the scalar fast paths; the arrays ``A``, ``u``, ``v`` are
    built on first use (planners mostly need the floats), read-only."""

    __slots__ = ("_f", "L", "_arrays")

    def __init__(self, A, u, v, L: float):
        self._f = (float(A[0]), float(A[1]), float(u[0]), float(u[1]))
        self.L = float(L)
        self._arrays = frozen(A, u, v)

    def __repr__(self) -> str:
        ax, ay, ux, uy = self._f
        return f"LegFrame(A=({ax}, {ay}), u=({ux}, {uy}), L={self.L})"

    @classmethod
    def of(cls, A, B) -> LegFrame:
        ax, ay = float(A[0]), float(A[1])
        dx, dy = float(B[0]) - ax, float(B[1]) - ay
        L = math.hypot(dx, dy)
        if L <= 0.0:
            raise ValueError("a leg frame needs two distinct waypoints")
        self = cls.__new__(cls)
        self._f = (ax, ay, dx / L, dy / L)
        self.L = L
        self._arrays = None
        return self

    def _arr(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self._arrays is None:
            ax, ay, ux, uy = self._f
            self._arrays = frozen((ax, ay), (ux, uy), (-uy, ux))
        return self._arrays

    @property
    def A(self) -> np.ndarray:
        return self._arr()[0]

    @property
    def u(self) -> np.ndarray:
        return self._arr()[1]

    @property
    def v(self) -> np.ndarray:
        return self._arr()[2]

    def local_xy(self, p) -> tuple[float, float]:
        """(x, y) in the leg frame of one world point p (m), as floats (fast path)."""
        ax, ay, ux, uy = self._f
        qx, qy = float(p[0]) - ax, float(p[1]) - ay
        return qx * ux + qy * uy, -qx * uy + qy * ux

    def world_xy(self, x: float, y: float) -> np.ndarray:
        """World point (2,) of leg-frame coordinates (x, y) (m) (fast path)."""
        ax, ay, ux, uy = self._f
        return np.array((ax + x * ux - y * uy, ay + x * uy + y * ux))

    def to_local(self, p) -> np.ndarray:
        """(x, y) in the leg frame of world point(s) p (m); works on (2,) or (n, 2)."""
        q = np.asarray(p, dtype=float) - self.A
        return np.stack([q @ self.u, q @ self.v], axis=-1)

    def to_world(self, xy) -> np.ndarray:
        """World point(s) of leg-frame coordinates (x, y) (m); (2,) or (n, 2)."""
        xy = np.asarray(xy, dtype=float)
        return self.A + xy[..., :1] * self.u + xy[..., 1:2] * self.v

    def direction_local(self, d) -> np.ndarray:
        """A world direction vector expressed in the leg frame."""
        d = np.asarray(d, dtype=float)
        return np.array((d @ self.u, d @ self.v))


def contact_points(A, B, center, radius: float) -> tuple[np.ndarray, np.ndarray] | None:
    """Pc1, Pc2: where the line through the leg A -> B meets the circle (centre (m), radius (m)), in the
    order of travel; None if the line misses the circle (a tangent line gives Pc1 = Pc2). The points may lie
    beyond A or B (the paper's step a is about the leg's line)."""
    f = LegFrame.of(A, B)
    xc, yc = f.to_local(center)
    disc = radius * radius - yc * yc
    if disc < 0.0:
        return None
    w = math.sqrt(disc)
    return f.to_world((xc - w, 0.0)), f.to_world((xc + w, 0.0))


def tangent_points(A, B, center, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Pt1, Pt2: the points of the circle where its tangent is parallel to the leg A -> B: Pt1 on the left
    (centre + radius v), Pt2 on the right (centre - radius v)."""
    f = LegFrame.of(A, B)
    c = np.asarray(center, dtype=float)
    return c + radius * f.v, c - radius * f.v


def lateral_distances(A, B, center, radius: float) -> tuple[float, float]:
    """d_p of the paper's step c for the left and right tangent points: how far (m) the path must move to
    the left / to the right of the leg's line to pass the circle, i.e. max(0, yc + R) and max(0, R - yc)
    with yc the centre's lateral offset. (The paper's |yc +- R| differs only for circles that do not cross
    the line, where the far-side detour is the only one that clears the circle.)"""
    f = LegFrame.of(A, B)
    yc = float(f.to_local(center)[1])
    return max(0.0, yc + radius), max(0.0, radius - yc)


def paper_side(A, B, center, radius: float, tie_side: int = 1, rtol: float = 1e-9) -> int:
    """The side (+1 left, -1 right) the paper picks: the smaller d_p, i.e. away from the centre. A tie (the
    centre on the leg's line, to ``rtol`` relative) goes to ``tie_side``."""
    dl, dr = lateral_distances(A, B, center, radius)
    if abs(dl - dr) <= rtol * max(radius, 1e-300):
        return tie_side
    return 1 if dl < dr else -1


# -- the inner boundary of a G2CBS corner --------------------------------------------------------------------

#: parameters at which each spiral is sampled for the chain (2**_CHAIN_DEPTH sub-arcs per spiral)
_CHAIN_DEPTH = 2
_CHAIN_T = np.linspace(0.0, 1.0, 2**_CHAIN_DEPTH + 1)


def _cubic_points(P: np.ndarray, t: np.ndarray) -> np.ndarray:
    s = 1.0 - t
    b = np.stack([s**3, 3 * s * s * t, 3 * s * t * t, t**3], axis=1)
    return b @ P


def corner_chain(theta: float, c2: C2Choice = "exact") -> np.ndarray:
    """Vertices (2m+1, 2) of the inscribed polygon of the G2CBS corner that turns right (clockwise) from
    heading ``theta`` (rad, in (0, pi)) to heading 0, corner at the origin, d = 1 m.

    The vertices are curve points at t = 0, 1/m, ..., 1 on each spiral (m = 4). Each spiral turns by less
    than pi/2 with curvature of one sign, so every sub-arc lies on the corner's side of its chord: the chain
    is a rigorous inner boundary (the curve never crosses to the obstacle's side of it), and it is convex.
    Everything scales with d: a corner with distance d has vertices d times these.
    """
    w1 = np.array((-math.cos(theta), -math.sin(theta)))
    B, E = corner_spirals(w1, (0.0, 0.0), (1.0, 0.0), 1.0, c2, d=1.0)
    first = _cubic_points(B, _CHAIN_T)
    second = _cubic_points(E[::-1], _CHAIN_T)
    if np.allclose(first[-1], second[0], rtol=0.0, atol=1e-12):
        second = second[1:]
    return np.concatenate([first, second])


@dataclass(frozen=True)
class ChainTable:
    """Tabulated chains on a grid of climb angles theta (rad): per theta, the unit-d distance dk = d kappa
    (eq. 19 times kappa_max), and for each chain edge its direction beta (rad) and offset o = n . V_start
    (m per m of d) with n = (-sin beta, cos beta) the edge's outward normal; s = 2 - (curve length / d),
    the length the corner saves over its polyline, per m of d."""

    theta: np.ndarray
    dk: np.ndarray
    beta: np.ndarray  # (N, ne)
    off: np.ndarray  # (N, ne)
    save: np.ndarray  # (N,)
    # derived, for the closed-form design
    cot: np.ndarray  # (N,) cot(theta)
    sin: np.ndarray
    cos: np.ndarray
    cot_beta: np.ndarray  # (N, ne)
    inv_sin_beta: np.ndarray  # (N, ne)
    cot_beta_minus: np.ndarray  # (N, ne) cot(beta) - cot(theta)
    pos_den: np.ndarray  # (N, ne) cot(beta) - cot(theta) > 1e-12
    inv_den: np.ndarray  # (N, ne) its inverse where positive, else 0
    cot_sum: np.ndarray  # (N, N) cot(theta_i) + cot(theta_j)
    ht_sum: np.ndarray  # (N, N) tan(theta_i / 2) + tan(theta_j / 2)
    cot_sum32: np.ndarray  # float32 copies (for ranking)
    ht_sum32: np.ndarray

    @cached_property
    def all_pos(self) -> bool:
        """Every chord is flatter than its climb line (cot(beta) - cot(theta) > 1e-12)."""
        return bool(self.pos_den.all())

    def tail(self, i0: int) -> ChainTable:
        """The table from the i0-th angle on (views, no copies)."""
        kw = {}
        for name in self.__dataclass_fields__:
            a = getattr(self, name)
            kw[name] = a[i0:, i0:] if name in ("cot_sum", "ht_sum", "cot_sum32", "ht_sum32") else a[i0:]
        return ChainTable(**kw)


def spiral_length_ratio(gamma: float, c2: C2Choice = "exact") -> float:
    """Length (m) of a G2CBS corner of deflection gamma (rad) with d = 1 m (both spirals)."""
    from .geometry import CubicBezier

    w1 = np.array((-math.cos(gamma), -math.sin(gamma)))
    B, E = corner_spirals(w1, (0.0, 0.0), (1.0, 0.0), 1.0, c2, d=1.0)
    return CubicBezier(B).length + CubicBezier(E[::-1]).length


@lru_cache(maxsize=4)
def chain_table(c2: C2Choice = "exact", n: int = 48, theta_min_deg: float = 1.0) -> ChainTable:
    """The chain table on ``n`` climb angles, geometrically spaced from ``theta_min_deg`` to 90 degrees."""
    c4 = _const(c2)[3]
    theta = np.deg2rad(np.geomspace(theta_min_deg, 90.0, n))
    dk = c4 * np.tan(0.5 * theta) / np.cos(0.5 * theta)  # eq. (19) times kappa_max
    betas, offs, save = [], [], []
    for th in theta:
        V = corner_chain(float(th), c2)
        e = np.diff(V, axis=0)
        beta = np.arctan2(e[:, 1], e[:, 0])
        n_ = np.stack([-np.sin(beta), np.cos(beta)], axis=1)
        betas.append(beta)
        offs.append(np.sum(n_ * V[:-1], axis=1))
        save.append(2.0 - spiral_length_ratio(float(th), c2))
    ne = min(len(b) for b in betas)
    if any(len(b) != ne for b in betas):  # pragma: no cover - chains have a fixed vertex count per c2
        raise RuntimeError("chain vertex counts differ across theta")
    arr = [np.array(x) for x in (theta, dk, betas, offs, save)]
    beta = arr[2]
    cot = 1.0 / np.tan(theta)
    cb = 1.0 / np.tan(beta)
    ht = np.tan(0.5 * theta)
    den = cb - cot[:, None]
    pos = den > 1e-12
    arr += [cot, np.sin(theta), np.cos(theta), cb, 1.0 / np.sin(beta), den, pos,
            np.where(pos, 1.0 / np.where(pos, den, 1.0), 0.0), cot[:, None] + cot[None, :], ht[:, None] + ht[None, :]]
    arr += [arr[-2].astype(np.float32), arr[-1].astype(np.float32)]
    for a in arr:
        a.flags.writeable = False
    return ChainTable(*arr)


# -- distances ------------------------------------------------------------------------------------------------

def segment_distance(ax: float, ay: float, bx: float, by: float, px: float, py: float) -> float:
    """Exact distance (m) from point p to the segment a-b."""
    dx, dy = bx - ax, by - ay
    qx, qy = px - ax, py - ay
    L2 = dx * dx + dy * dy
    t = 0.0 if L2 <= 0.0 else min(max((qx * dx + qy * dy) / L2, 0.0), 1.0)
    return math.hypot(qx - t * dx, qy - t * dy)


def _hull_lb(P: list[tuple[float, float]], px: float, py: float) -> float:
    """A rigorous lower bound on the distance from p to the convex hull of the four control points P: the
    larger of (b) the separation along the chord's normal and (c) the separation along the direction from p
    to the nearest control point. For a unit n, every hull point q has n.(q - p) >= min_i n.(P_i - p),
    hence |q - p| >= that minimum. (Written out for four points: this runs per de Casteljau piece.)"""
    (x0, y0), (x1, y1), (x2, y2), (x3, y3) = P
    a0, b0, a1, b1, a2, b2, a3, b3 = x0 - px, y0 - py, x1 - px, y1 - py, x2 - px, y2 - py, x3 - px, y3 - py
    best = -math.inf
    # (b) chord normal
    cx, cy = x3 - x0, y3 - y0
    L = math.hypot(cx, cy)
    if L > 0.0:
        nx, ny = -cy / L, cx / L
        if nx * a0 + ny * b0 < 0.0:
            nx, ny = -nx, -ny
        best = min(nx * a0 + ny * b0, nx * a1 + ny * b1, nx * a2 + ny * b2, nx * a3 + ny * b3)
    # (c) towards the nearest control point (the first of equals)
    dmin, qa, qb = math.hypot(a0, b0), a0, b0
    for a, b in ((a1, b1), (a2, b2), (a3, b3)):
        dd = math.hypot(a, b)
        if dd < dmin:
            dmin, qa, qb = dd, a, b
    if dmin > 0.0:
        nx, ny = qa / dmin, qb / dmin
        best = max(best, min(nx * a0 + ny * b0, nx * a1 + ny * b1, nx * a2 + ny * b2, nx * a3 + ny * b3))
    return best


def _split_half(P):
    (x0, y0), (x1, y1), (x2, y2), (x3, y3) = P
    ax, ay = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    bx, by = 0.5 * (x1 + x2), 0.5 * (y1 + y2)
    cx, cy = 0.5 * (x2 + x3), 0.5 * (y2 + y3)
    dx, dy = 0.5 * (ax + bx), 0.5 * (ay + by)
    ex, ey = 0.5 * (bx + cx), 0.5 * (by + cy)
    fx, fy = 0.5 * (dx + ex), 0.5 * (dy + ey)
    return [(x0, y0), (ax, ay), (dx, dy), (fx, fy)], [(fx, fy), (ex, ey), (cx, cy), (x3, y3)]


def bezier_distance_lb(P, px: float, py: float, target: float, depth: int = 4) -> float:
    """A rigorous lower bound (m) on the distance from p to the cubic Bézier with control points P (4, 2).

    Refines by de Casteljau halving (a curve lies in the convex hull of its control points) only while the
    bound is below ``target``, at most ``depth`` times; returns a value >= target as soon as that is proved,
    else the best bound found (which the caller may settle with an exact distance).
    """
    Q0 = [(float(a), float(b)) for a, b in P]
    lb = _hull_lb(Q0, px, py)
    if lb >= target or depth <= 0:
        return lb
    # straight to the quarters (the level the corner chains are designed on), skipping the halves' bounds
    stack = []
    for half in _split_half(Q0):
        stack += [(q, 2) for q in _split_half(half)] if depth >= 2 else [(half, 1)]
    worst = math.inf
    while stack:
        Q, k = stack.pop()
        lb = _hull_lb(Q, px, py)
        if lb >= target:
            worst = min(worst, lb)
            continue
        if k >= depth:
            worst = min(worst, lb)
            continue
        left, right = _split_half(Q)
        stack.append((left, k + 1))
        stack.append((right, k + 1))
    return worst
