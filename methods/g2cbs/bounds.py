"""Rigorous lower bounds on distances from a point to the pieces of a G2CBS path (segments, cubic Béziers),
for certifying clearance cheaply. Units: metres.
"""

from __future__ import annotations

import math

__all__ = ["bezier_distance_lb", "segment_distance"]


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
