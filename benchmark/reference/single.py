"""Shortest curvature-bounded paths between two poses around one safety circle: the candidate classes.

Poses A = (x, y, heading) and B, turning radius rho (m), one circle (c, R). The classes (docs/reference.md
derives why the shortest path lies among them when the exactness conditions hold):

* ``free``: the Dubins paths from A to B (the four CSC words and both branches of the CCC words) that stay
  outside the circle.
* ``wrap`` (R >= rho): a turning circle of A, the tangent line to the safety circle, an arc along the safety
  circle (travelled clockwise or counter-clockwise), the tangent line to a turning circle of B, that circle:
  X S K S Z, every combination of A's and B's two turning circles and the two senses.
* ``kiss`` (any R): the path touches the circle at one point inside an arc of radius rho that bends away from
  it (its centre at distance R + rho from c), and that arc switches directly (CC) to a turning circle of B
  (or, mirrored, starts from one of A): X S Y Z or X Y S Z; the arc Y is fixed by the two tangencies.
* ``pulley`` (R < rho): the path wraps an arc of radius rho enclosing the circle (centre at distance rho - R
  from c) and touching it at the middle of that arc: X S M S Z; the contact angle is the fixed point of
  "contact angle -> middle of the wrapped arc", found by iteration; and ``pulley-cc``, the same arc
  switching directly to a turning circle of B (or from one of A), fixed by two tangencies.

``candidates`` returns every candidate of these classes that exists, with its exact clearance from the
circle; the caller keeps the feasible ones. Frame: the scenario's planar frame; metres, radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from methods.dubins import all_paths

from .arcs import Circle, Segment, chain, circle_intersections, on_arc, pose_circles, segments_clearance, tangent

__all__ = ["Candidate", "candidates", "free_candidates", "regime_margin", "budget_excess"]

Pose = tuple[float, float, float]


@dataclass(frozen=True)
class Candidate:
    """A candidate path: ``length`` (m), ``segments`` (see ``arcs``), its ``cls`` (free, wrap, kiss, pulley,
    pulley-cc), ``clearance`` (m) from the circle(s) it was checked against, and a ``word`` describing its
    circles (e.g. "L-cw-R")."""

    length: float
    segments: tuple
    cls: str
    clearance: float
    word: str


def _dubins_segments(dp) -> list[Segment]:
    """The segments of a ``methods.dubins.DubinsPath`` (its states: turn, length, x, y, heading, sin, cos)."""
    segs: list[Segment] = []
    r = dp.radius
    for turn, s, x, y, h, sh, ch in dp.states():
        if turn == 0:
            segs.append(("line", x, y, x + s * ch, y + s * sh, s))
        else:
            segs.append(("arc", x - turn * r * sh, y + turn * r * ch, r, float(turn), h - turn * 0.5 * math.pi, s / r))
    return segs


def free_candidates(A: Pose, B: Pose, rho: float, circles: list[tuple[float, float, float]]) -> list[Candidate]:
    """The Dubins paths from A to B (all words), shortest first, with their clearance from ``circles``."""
    out = []
    for dp in all_paths(A, B, rho):
        segs = _dubins_segments(dp)
        out.append(Candidate(dp.length, tuple(segs), "free", segments_clearance(segs, circles), dp.word))
    return out


def _name(c: Circle) -> str:
    return "L" if c[3] > 0 else "R"


def _sense(s: float) -> str:
    return "ccw" if s > 0 else "cw"


def candidates(A: Pose, B: Pose, rho: float, circle: tuple[float, float, float],
               pulley_iterations: int = 60) -> list[Candidate]:
    """Every candidate of the classes of the module docstring for poses A, B, turning radius ``rho`` (m) and
    one circle (cx, cy, R); each with its exact clearance from that circle."""
    cx, cy, R = circle
    circ = [circle]
    CA, CB = pose_circles(*A, rho), pose_circles(*B, rho)
    out = free_candidates(A, B, rho, circ)

    def keep(circles: list[Circle], cls: str, word: str, contact: tuple[int, float] | None = None) -> None:
        res = chain(A, circles, B)
        if res is None:
            return
        length, segs = res
        if contact is not None and not _contact_on(segs, circles[contact[0]], contact[1]):
            return
        out.append(Candidate(length, tuple(segs), cls, segments_clearance(segs, circ), word))

    for sigma in (1.0, -1.0):
        O = (cx, cy, R, sigma)
        for ca in CA:
            for cb in CB:
                w = f"{_name(ca)}-{_sense(sigma)}-{_name(cb)}"
                if R >= rho:
                    keep([ca, O, cb], "wrap", w)
                else:
                    M = _pulley(ca, cb, circle, rho, sigma, A, pulley_iterations)
                    if M is not None:
                        keep([ca, M[0], cb], "pulley", w, (1, M[1]))
        # kiss: an arc Y of sense -sigma, centre at R + rho from c, switching to B's sigma circle (or from A's)
        for m in _tangent_centres(circle, R + rho, CB[0] if sigma > 0 else CB[1], 2.0 * rho):
            Y = (m[0], m[1], rho, -sigma)
            for ca in CA:
                keep([ca, Y, CB[0] if sigma > 0 else CB[1]], "kiss", f"{_name(ca)}-kiss-{_sense(sigma)}",
                     (1, math.atan2(cy - m[1], cx - m[0])))
        for m in _tangent_centres(circle, R + rho, CA[0] if sigma > 0 else CA[1], 2.0 * rho):
            Y = (m[0], m[1], rho, -sigma)
            for cb in CB:
                keep([CA[0] if sigma > 0 else CA[1], Y, cb], "kiss", f"kiss-{_sense(sigma)}-{_name(cb)}",
                     (1, math.atan2(cy - m[1], cx - m[0])))
        if R < rho:
            # pulley-cc: the enclosing arc (sense sigma) switching to B's -sigma circle (or from A's)
            zb = CB[1] if sigma > 0 else CB[0]
            for m in _tangent_centres(circle, rho - R, zb, 2.0 * rho):
                for ca in CA:
                    keep([ca, (m[0], m[1], rho, sigma), zb], "pulley-cc", f"{_name(ca)}-pcc-{_sense(sigma)}",
                         (1, math.atan2(m[1] - cy, m[0] - cx) + math.pi))
            za = CA[1] if sigma > 0 else CA[0]
            for m in _tangent_centres(circle, rho - R, za, 2.0 * rho):
                for cb in CB:
                    keep([za, (m[0], m[1], rho, sigma), cb], "pulley-cc", f"pcc-{_sense(sigma)}-{_name(cb)}",
                         (1, math.atan2(m[1] - cy, m[0] - cx) + math.pi))
    return out


def _tangent_centres(circle, dist_c: float, Z: Circle, dist_z: float) -> list[tuple[float, float]]:
    """Centres at ``dist_c`` from the safety circle's centre and ``dist_z`` from Z's centre (m)."""
    if dist_c <= 0.0:
        return []
    return circle_intersections(circle[0], circle[1], dist_c, Z[0], Z[1], dist_z)


def _contact_on(segs: list[Segment], Y: Circle, angle: float) -> bool:
    """Whether the chain runs along circle Y through its point at ``angle`` (the contact with the obstacle)."""
    for seg in segs:
        if seg[0] == "arc" and seg[1] == Y[0] and seg[2] == Y[1] and seg[4] == Y[3]:
            return on_arc(seg, angle)
    return False


def _pulley(ca: Circle, cb: Circle, circle, rho: float, sigma: float, A: Pose,
            iterations: int) -> tuple[Circle, float] | None:
    """The enclosing arc of a pulley chain ca -> M -> cb and its contact angle (rad, seen from M's centre).

    M's centre is c + (R - rho) u(alpha), alpha the contact's direction from c; the contact must lie at the
    middle of the arc wrapped on M, so alpha is iterated as alpha <- middle(alpha) (stops when the change is
    below 1e-14 rad; None if it has not settled after ``iterations``)."""
    cx, cy, R = circle
    # start: the contact on the side of c that the sense sigma passes (the left of A->c for clockwise)
    bx, by = cx - A[0], cy - A[1]
    alpha = math.atan2(by, bx) + (math.pi / 2 if sigma < 0 else -math.pi / 2)
    e = rho - R
    for _ in range(iterations):
        M = (cx - e * math.cos(alpha), cy - e * math.sin(alpha), rho, sigma)
        t1, t2 = tangent(ca, M), tangent(M, cb)
        if t1 is None or t2 is None:
            return None
        a1 = math.atan2(t1[3] - M[1], t1[2] - M[0])
        a2 = math.atan2(t2[1] - M[1], t2[0] - M[0])
        w = (sigma * (a2 - a1)) % (2.0 * math.pi)
        mid = a1 + sigma * 0.5 * w
        step = math.remainder(mid - alpha, 2.0 * math.pi)
        alpha += step
        if abs(step) < 1e-14:
            break
    else:
        return None
    M = (cx - e * math.cos(alpha), cy - e * math.sin(alpha), rho, sigma)
    return M, alpha


def budget_excess(rho: float, dev_a: float, dev_b: float) -> float:
    """The least excess (m) over |AB| of a path with turning radius >= rho (m) whose heading deviates from
    the direction of AB by pi/2 somewhere, given end deviations dev_a, dev_b < pi/2 (rad):
    rho [2 F(pi/2) - F(dev_a) - F(dev_b)], F(u) = u - sin u (docs/reference.md, the heading budget)."""
    def F(u: float) -> float:
        return u - math.sin(u)

    return rho * (2.0 * F(0.5 * math.pi) - F(dev_a) - F(dev_b))


def regime_margin(A: Pose, B: Pose, rho: float, length: float) -> float:
    """How far (m) the excess length - |AB| of a path of ``length`` stays below the heading budget; > 0
    means every path no longer than ``length`` keeps its heading within pi/2 of the direction of AB (and so
    is a graph over AB, with total turning range below pi). -inf when an end heading already deviates by pi/2
    or more."""
    dx, dy = B[0] - A[0], B[1] - A[1]
    ab = math.hypot(dx, dy)
    if ab == 0.0:
        return -math.inf
    phi = math.atan2(dy, dx)
    da = abs(math.remainder(A[2] - phi, 2.0 * math.pi))
    db = abs(math.remainder(B[2] - phi, 2.0 * math.pi))
    if da >= 0.5 * math.pi or db >= 0.5 * math.pi:
        return -math.inf
    return budget_excess(rho, da, db) - (length - ab)
