"""Witness paths: feasible curvature-bounded paths built from lines and arcs, and their exact verification.

A witness shows that a valid path exists. It is searched on the scenario with every safety circle grown by
the required clearance (``WITNESS_CLEARANCE`` = 1 cm) and then verified on the original circles with exact
geometry (``verify``). The search (``roadmap``) is not claimed to be complete: failing to find a witness
proves nothing.

``roadmap``: poses at the start, at each checked waypoint (in route order, passing through the waypoint
itself, with a few headings: the bisector of its legs and the two legs' own) and at the end; consecutive
layers are joined by ``connect``, the shortest of: the Dubins paths, the one-circle classes of ``single``
around each circle, and chains that wrap two or three circles in turn (tangent - arc - tangent - arc - ...),
each kept only when it clears every circle; Dijkstra on the layers gives the path.

Frame: the scenario's planar frame; metres, radians, 1/m.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

from methods.geometry import Path

from .arcs import TWO_PI, Segment, chain, pose_circles, segments_clearance, sweep
from .single import candidates, free_candidates

__all__ = ["WITNESS_CLEARANCE", "Verdict", "connect", "contact_search", "roadmap", "verify"]

#: clearance (m) a witness keeps from every safety circle
WITNESS_CLEARANCE = 0.01

Pose = tuple[float, float, float]
Circ = tuple[float, float, float]


def connect(q0: Pose, q1: Pose, rho: float, circles: Sequence[Circ], pairs: bool = True,
            tol: float = 1e-9, max_circles: int = 3) -> tuple[float, tuple[Segment, ...]] | None:
    """The shortest path found from pose q0 to pose q1 with turning radius ``rho`` (m) outside every circle
    (cx, cy, R) to within ``tol`` (m): (length m, segments), or None. ``pairs``: also try the chains that wrap
    up to ``max_circles`` circles in turn."""
    best: tuple[float, tuple[Segment, ...]] | None = None

    def offer(length: float, segs) -> None:
        nonlocal best
        if (best is None or length < best[0]) and segments_clearance(segs, circles) >= -tol:
            best = (length, tuple(segs))

    for c in free_candidates(q0, q1, rho, []):
        offer(c.length, c.segments)
        if best is not None:
            break  # sorted by length: the first clear one is the shortest free path
    near = [c for c in circles if _near(q0, q1, c, rho)]
    for c in near:
        for cand in candidates(q0, q1, rho, c):
            if cand.cls != "free" and cand.clearance >= -tol:
                offer(cand.length, cand.segments)
    if pairs and len(near) > 1:
        C0, C1 = pose_circles(*q0, rho), pose_circles(*q1, rho)
        wrap = [c for c in near if c[2] >= rho]
        for seq in _sequences(len(wrap), max_circles):
            for senses in itertools.product((1.0, -1.0), repeat=len(seq)):
                mid = [(*wrap[i], s) for i, s in zip(seq, senses, strict=True)]
                for a in C0:
                    for b in C1:
                        res = chain(q0, [a, *mid, b], q1)
                        if res is not None:
                            offer(*res)
    if best is None:  # nothing of the closed forms clears: search the contact poses of each near circle
        for c in near:
            found = contact_search(q0, q1, rho, c, circles, tol=tol)
            if found is not None:
                offer(*found)
    return best


def contact_search(q0: Pose, q1: Pose, rho: float, circle: Circ, circles: Sequence[Circ], samples: int = 72,
                   tol: float = 1e-9) -> tuple[float, tuple[Segment, ...]] | None:
    """A path from q0 to q1 touching ``circle`` (cx, cy, R): Dubins paths (every word, the shortest clear
    one) from q0 to a pose tangent to the circle at one of ``samples`` angles and from such a pose to q1,
    joined through an arc along the circle when R >= rho; every part clear of every circle. None if no
    combination is clear."""
    cx, cy, R = circle
    best: tuple[float, tuple[Segment, ...]] | None = None
    angles = [TWO_PI * k / samples for k in range(samples)]
    for sigma in (1.0, -1.0):
        poses = [(cx + R * math.cos(a), cy + R * math.sin(a), a + sigma * 0.5 * math.pi) for a in angles]
        first = [_clear_dubins(q0, p, rho, circles, tol) for p in poses]
        last = [_clear_dubins(p, q1, rho, circles, tol) for p in poses]
        for i, f in enumerate(first):
            if f is None:
                continue
            for j, g in enumerate(last):
                if g is None:
                    continue
                w = sweep(angles[i], angles[j], sigma)
                if w > 0.0 and R < rho:
                    continue
                length = f[0] + R * w + g[0]
                if best is None or length < best[0]:
                    arc = (("arc", cx, cy, R, sigma, angles[i], w),) if w > 0.0 else ()
                    best = (length, f[1] + arc + g[1])
    return best


def _clear_dubins(q0: Pose, q1: Pose, rho: float, circles: Sequence[Circ], tol: float):
    for c in free_candidates(q0, q1, rho, circles):
        if c.clearance >= -tol:
            return c.length, c.segments
    return None


def _sequences(n: int, longest: int) -> list[tuple[int, ...]]:
    """Ordered selections of 2..min(n, longest) of n circles (a single circle is the one-circle classes')."""
    return [p for k in range(2, min(n, longest) + 1) for p in itertools.permutations(range(n), k)]


def _near(q0: Pose, q1: Pose, c: Circ, rho: float) -> bool:
    """Whether circle c can matter between q0 and q1: within the segment's distance plus 4 turning radii."""
    dx, dy = q1[0] - q0[0], q1[1] - q0[1]
    L2 = dx * dx + dy * dy
    t = 0.0 if L2 == 0.0 else min(max(((c[0] - q0[0]) * dx + (c[1] - q0[1]) * dy) / L2, 0.0), 1.0)
    return math.hypot(q0[0] + t * dx - c[0], q0[1] + t * dy - c[1]) <= c[2] + 4.0 * rho


def _layer_headings(W, i: int) -> list[float]:
    h_in = math.atan2(W[i][1] - W[i - 1][1], W[i][0] - W[i - 1][0])
    h_out = math.atan2(W[i + 1][1] - W[i][1], W[i + 1][0] - W[i][0])
    mid = h_in + 0.5 * math.remainder(h_out - h_in, 2.0 * math.pi)
    return [mid, h_in, h_out]


def roadmap(A: Pose, B: Pose, rho: float, circles: Sequence[Circ], W, checked: Sequence[int]
            ) -> tuple[float, tuple[Segment, ...]] | None:
    """The shortest path found through the layered poses (see the module docstring), or None."""
    layers: list[list[Pose]] = [[A]]
    for i in checked:
        layers.append([(float(W[i][0]), float(W[i][1]), h) for h in _layer_headings(W, i)])
    layers.append([B])
    # best (length, segments) to each pose of the current layer
    best: list[tuple[float, tuple[Segment, ...]] | None] = [(0.0, ())]
    for k in range(1, len(layers)):
        nxt: list[tuple[float, tuple[Segment, ...]] | None] = []
        for q1 in layers[k]:
            choice = None
            for q0, b0 in zip(layers[k - 1], best, strict=True):
                if b0 is None:
                    continue
                con = connect(q0, q1, rho, circles)
                if con is not None and (choice is None or b0[0] + con[0] < choice[0]):
                    choice = (b0[0] + con[0], b0[1] + con[1])
            nxt.append(choice)
        best = nxt
    return best[0]


@dataclass(frozen=True)
class Verdict:
    """The exact checks of a witness: ``ok`` when every one passes; the measured values (m, rad, 1/m)."""

    ok: bool
    clearance: float
    max_curvature: float
    max_gap: float
    max_heading_jump: float
    end_errors: tuple[float, float, float, float]
    waypoint_excess: float
    reason: str


def verify(path: Path | None, A: Pose, B: Pose, kappa: float, obstacles, W, checked: Sequence[int],
           tolerances: Sequence[float], clearance: float = WITNESS_CLEARANCE) -> Verdict:
    """Check ``path`` exactly: curvature <= kappa (1 + 1e-12) from each piece's formula, joints continuous in
    position and heading (1e-9 m / rad, scaled by the coordinates), clearance >= ``clearance`` - 1e-9 m from
    every safety circle (distances minimised over the continuous path), end poses within 1e-9, every checked
    waypoint within its tolerance."""
    if path is None:
        return Verdict(False, math.nan, math.nan, math.nan, math.nan, (math.nan,) * 4, math.nan, "no path")
    scale = max(1.0, max(abs(A[0]), abs(A[1]), abs(B[0]), abs(B[1])))
    tol = 1e-9 * scale
    mk = path.max_curvature()
    joints = path.joints()
    gap = max((j.position_gap for j in joints), default=0.0)
    jump = max((abs(j.heading_jump) for j in joints), default=0.0)
    cl = path.clearance(obstacles) if obstacles else math.inf
    s, e = path.start, path.end
    ends = (math.hypot(s[0] - A[0], s[1] - A[1]), abs(math.remainder(path.start_heading - A[2], 2 * math.pi)),
            math.hypot(e[0] - B[0], e[1] - B[1]), abs(math.remainder(path.end_heading - B[2], 2 * math.pi)))
    excess = max((path.min_distance(W[i]) - t for i, t in zip(checked, tolerances, strict=True)),
                 default=-math.inf)
    reasons = []
    if not mk <= kappa * (1.0 + 1e-12):
        reasons.append(f"curvature {mk:.9g} > {kappa:.9g}")
    if not (gap <= tol and jump <= 1e-9):
        reasons.append(f"joint gap {gap:.3g} m / heading jump {jump:.3g} rad")
    if not cl >= clearance - 1e-9:
        reasons.append(f"clearance {cl:.6g} m < {clearance:g} m")
    if not (ends[0] <= tol and ends[2] <= tol and ends[1] <= 1e-9 and ends[3] <= 1e-9):
        reasons.append(f"end poses off by {max(ends):.3g}")
    if not excess <= 0.0:
        reasons.append(f"a checked waypoint is missed by {excess:.6g} m beyond its tolerance")
    return Verdict(not reasons, cl, mk, gap, jump, ends, excess, "; ".join(reasons))
