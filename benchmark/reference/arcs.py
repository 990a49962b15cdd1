"""Directed circles, their common tangents and the chains of arcs and tangent lines built from them.

A *directed circle* is a tuple ``(mx, my, r, s)``: centre (m), radius (m) > 0 and travel sense s = +1
(counter-clockwise, a left turn) or -1 (clockwise, a right turn). A point at angle a on it (position
m + r (cos a, sin a), a in rad) is travelled with heading a + s pi/2.

A *chain* joins a start pose to an end pose through directed circles C_0, ..., C_n: it leaves the start pose
along C_0 (the pose lies on C_0 with C_0's heading), runs along each C_i, leaves it along the common tangent
to C_{i+1} (the unique line leaving C_i and arriving on C_{i+1} in their travel senses) and arrives at the end
pose along C_n. Its *segments* are ``("arc", mx, my, r, s, a0, sweep)`` (sweep >= 0 rad, travelled in sense
s from angle a0) and ``("line", x0, y0, x1, y1, length)``. Everything here is plain float arithmetic; the
pieces (``methods.geometry`` Line and Arc) are built only for the paths that are kept.

Frame: the scenario's planar frame, metres, radians CCW from +x.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from methods.geometry import Arc, Line, Path

__all__ = ["TWO_PI", "SNAP", "pose_circles", "tangent", "sweep", "chain", "segment_distance",
           "segments_clearance", "segments_length", "to_path", "circle_intersections", "on_arc"]

TWO_PI = 2.0 * math.pi
#: an arc sweep within SNAP rad of 2 pi is a zero sweep (rounding, not a loop); a tangent whose squared length
#: is negative by less than SNAP x scale^2 is a touching pair of circles (length 0)
SNAP = 1e-10

Circle = tuple[float, float, float, float]
Segment = tuple


def pose_circles(x: float, y: float, h: float, r: float) -> tuple[Circle, Circle]:
    """The left (s = +1) and right (s = -1) turning circles of radius r (m) of the pose (x, y, h)."""
    sh, ch = math.sin(h), math.cos(h)
    return (x - r * sh, y + r * ch, r, 1.0), (x + r * sh, y - r * ch, r, -1.0)


def tangent(c1: Circle, c2: Circle) -> tuple[float, float, float, float, float, float] | None:
    """The common tangent leaving ``c1`` and arriving on ``c2`` in their travel senses.

    With d = m2 - m1 and k = s2 r2 - s1 r1, the line's unit direction t and length l satisfy
    d = l t + k perp(t) (perp: rotation by +pi/2), so l = sqrt(|d|^2 - k^2) and t = (l d - k perp(d)) / |d|^2.
    Returns (x1, y1, x2, y2, l, angle of t): the departure point on c1, the arrival point on c2, the length
    (m) and the line's heading (rad); None when no such line exists (|d| < |k|: one circle inside the other,
    or two opposite-sense circles overlapping)."""
    m1x, m1y, r1, s1 = c1
    m2x, m2y, r2, s2 = c2
    dx, dy = m2x - m1x, m2y - m1y
    D2 = dx * dx + dy * dy
    k = s2 * r2 - s1 * r1
    l2 = D2 - k * k
    if l2 < 0.0:
        if l2 < -SNAP * max(D2, k * k, 1.0):
            return None
        l2 = 0.0
    if D2 == 0.0:
        return None  # concentric: no tangent (k = 0 means the same circle)
    lam = math.sqrt(l2)
    tx = (lam * dx + k * dy) / D2  # perp(d) = (-dy, dx)
    ty = (lam * dy - k * dx) / D2
    n = math.hypot(tx, ty)
    tx, ty = tx / n, ty / n
    # departure / arrival points: T = m - s r perp(t), perp(t) = (-ty, tx)
    x1, y1 = m1x + s1 * r1 * ty, m1y - s1 * r1 * tx
    x2, y2 = m2x + s2 * r2 * ty, m2y - s2 * r2 * tx
    return x1, y1, x2, y2, lam, math.atan2(ty, tx)


def sweep(a0: float, a1: float, s: float) -> float:
    """Sweep (rad) in [0, 2 pi) from angle a0 to angle a1 travelled in sense s; within SNAP of 2 pi -> 0."""
    w = (s * (a1 - a0)) % TWO_PI
    return 0.0 if w > TWO_PI - SNAP else w


def _angle_on(c: Circle, x: float, y: float) -> float:
    return math.atan2(y - c[1], x - c[0])


def chain(start: tuple[float, float, float], circles: Sequence[Circle],
          end: tuple[float, float, float]) -> tuple[float, list[Segment]] | None:
    """The chain from pose ``start`` through ``circles`` to pose ``end`` (see the module docstring): its
    length (m) and segments, or None when a tangent between consecutive circles does not exist. The start
    pose must lie on circles[0] and the end pose on circles[-1] with their travel headings (not checked)."""
    segs: list[Segment] = []
    total = 0.0
    a_in = _angle_on(circles[0], start[0], start[1])
    for i, c in enumerate(circles):
        if i + 1 < len(circles):
            t = tangent(c, circles[i + 1])
            if t is None:
                return None
            x1, y1, x2, y2, lam, _ = t
            a_out = _angle_on(c, x1, y1)
        else:
            a_out = _angle_on(c, end[0], end[1])
        w = sweep(a_in, a_out, c[3])
        if w > 0.0:
            segs.append(("arc", c[0], c[1], c[2], c[3], a_in, w))
            total += c[2] * w
        if i + 1 < len(circles):
            if lam > 0.0:
                segs.append(("line", x1, y1, x2, y2, lam))
                total += lam
            a_in = _angle_on(circles[i + 1], x2, y2)
    return total, segs


def on_arc(seg: Segment, angle: float) -> bool:
    """Whether ``angle`` (rad) lies on the swept part of the arc segment ``seg`` (ends included)."""
    _, _, _, _, s, a0, w = seg
    return (s * (angle - a0)) % TWO_PI <= w + SNAP


def segment_distance(seg: Segment, px: float, py: float) -> float:
    """Exact minimum distance (m) from the point (px, py) to a segment."""
    if seg[0] == "line":
        _, x0, y0, x1, y1, lam = seg
        if lam <= 0.0:
            return math.hypot(px - x0, py - y0)
        ux, uy = (x1 - x0) / lam, (y1 - y0) / lam
        t = (px - x0) * ux + (py - y0) * uy
        t = 0.0 if t < 0.0 else (lam if t > lam else t)
        return math.hypot(px - x0 - t * ux, py - y0 - t * uy)
    _, mx, my, r, s, a0, w = seg
    a1 = a0 + s * w
    best = min(math.hypot(px - mx - r * math.cos(a0), py - my - r * math.sin(a0)),
               math.hypot(px - mx - r * math.cos(a1), py - my - r * math.sin(a1)))
    rho = math.hypot(px - mx, py - my)
    if rho == 0.0:
        return r
    if on_arc(seg, math.atan2(py - my, px - mx)):
        best = min(best, abs(rho - r))
    return best


def segments_clearance(segs: Sequence[Segment], circles: Sequence[tuple[float, float, float]]) -> float:
    """min over segments and circles (cx, cy, R) of distance to the centre minus R (m); +inf without circles."""
    best = math.inf
    for cx, cy, R in circles:
        for seg in segs:
            d = segment_distance(seg, cx, cy) - R
            if d < best:
                best = d
    return best


def segments_length(segs: Sequence[Segment]) -> float:
    """Total length (m) of the segments."""
    return sum(seg[6] if seg[0] == "line" else seg[3] * seg[6] for seg in segs)


def to_path(segs: Sequence[Segment], min_length: float = 1e-12) -> Path | None:
    """The ``methods.geometry.Path`` of the segments longer than ``min_length`` (m); None if there is none."""
    pieces = []
    for seg in segs:
        if seg[0] == "line":
            _, x0, y0, x1, y1, lam = seg
            if lam > min_length:
                pieces.append(Line((x0, y0), (x1, y1)))
        else:
            _, mx, my, r, s, a0, w = seg
            if r * w > min_length:
                pieces.append(Arc((mx, my), r, a0, s * w))
    return Path(pieces) if pieces else None


def circle_intersections(ax: float, ay: float, ra: float, bx: float, by: float,
                         rb: float) -> list[tuple[float, float]]:
    """Intersection points of the circles (a, ra) and (b, rb) (0, 1 or 2 points; tangent circles within
    SNAP relative give their one touching point)."""
    dx, dy = bx - ax, by - ay
    D = math.hypot(dx, dy)
    if D == 0.0:
        return []
    x = (D * D + ra * ra - rb * rb) / (2.0 * D)
    h2 = ra * ra - x * x
    if h2 < 0.0:
        if h2 < -SNAP * max(ra * ra, 1.0):
            return []
        h2 = 0.0
    h = math.sqrt(h2)
    ux, uy = dx / D, dy / D
    px, py = ax + x * ux, ay + x * uy
    if h == 0.0:
        return [(px, py)]
    return [(px - h * uy, py + h * ux), (px + h * uy, py - h * ux)]
