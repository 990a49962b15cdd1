"""Smoothing and certification of a candidate polyline for the corrected G2CBS strategy (method ``g2cbs``):
every leg holds its corners, every corner's peak curvature is at most kappa_max, and every safety circle is
cleared by the continuous curve, proved by rigorous lower bounds and, where those are not enough, by the
exact distance.

Units: metres, radians, 1/m; world frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..geometry import CubicBezier
from .bounds import bezier_distance_lb, segment_distance
from .corners import Corner, smooth_corners
from .equations import peak_curvature
from .errors import AvoidanceInfeasible, LegTooShortError

__all__ = ["CLEAR_TOL", "Smoothed", "certify", "check_curvature", "d_at_vertices", "max_fit", "world_controls"]

#: clearance tolerance (m): a piece at distance >= R - CLEAR_TOL from a centre counts as clear
CLEAR_TOL = 1e-10


@dataclass
class Smoothed:
    """A smoothed polyline: its vertices W (N, 2) (m), deflection (rad) and d (m) at every vertex (0 at the
    ends), the G2CBS corners, and the d policy that made them ("min" or "max-fit")."""

    W: np.ndarray
    gam: np.ndarray
    d: np.ndarray
    corners: list[Corner]
    policy: str = "min"


def d_at_vertices(corners: list[Corner], n: int) -> np.ndarray:
    """d (m) at each of the n vertices of a polyline from its corners (0 where there is none)."""
    d = np.zeros(n)
    for c in corners:
        d[c.index] = c.d
    return d


def _line_segments(sm: Smoothed) -> list[tuple[int, tuple, tuple]]:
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


def world_controls(c: Corner) -> tuple[list, list]:
    """World control points of a corner's two spirals, as lists of (x, y) floats (from the corner's float
    control points; the arithmetic of ``Corner.B`` / ``Corner.E``)."""
    wx, wy = c.Wxy
    L = c.local_floats
    out = []
    for off, phi in ((0, c.phi1), (8, c.phi2)):
        co, si = math.cos(phi), math.sin(phi)
        pts = [(L[off + 2 * m], L[off + 2 * m + 1]) for m in range(4)]
        out.append([(wx + co * x - si * y, wy + si * x + co * y) for x, y in pts])
    return out[0], out[1]


def certify(sm: Smoothed, circles: list[tuple[float, float, float]]) -> list[tuple[int, float, int]]:
    """Clearance of every circle (cx, cy, R) (m): list of (circle index, lower bound of distance - R (m),
    vertex index of the worst piece, or -1 - leg index for a line). Rigorous: lines exactly; a corner's
    spirals lie in the disc of radius d about its waypoint (all their control points do), then in the convex
    hulls of their de Casteljau halves (``bezier_distance_lb``); the exact distance settles what the hulls
    leave open."""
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
                for P in world_controls(c):
                    m = bezier_distance_lb(P, cx, cy, target, depth=4)
                    if m < target:
                        m = CubicBezier(P).min_distance((cx, cy))
                    lb = min(lb, m)
            if lb - R < worst:
                worst, where = lb - R, c.index
        res.append((k, worst, where))
    return res


def check_curvature(sm: Smoothed, kappa: float, c2: str) -> None:
    """``AvoidanceInfeasible`` unless every corner's peak curvature (``equations.peak_curvature``) is at most
    kappa (1/m), to 1e-9 relative."""
    for c in sm.corners:
        pk = peak_curvature(float(c.gamma), float(c.d), c2)
        if not pk <= kappa * (1.0 + 1e-9):
            raise AvoidanceInfeasible(f"corner {c.index} would reach curvature {pk:.6g} 1/m > kappa_max")


def max_fit(sm: Smoothed, kappa: float, c2: str, circles) -> Smoothed:
    """d_policy = "max-fit": the largest d the legs allow (``corners.corner_distances``) when the clearance
    certificate holds for it; otherwise the certified minimum-d polyline ``sm`` is kept (``policy`` says
    which)."""
    try:
        corners = smooth_corners(sm.W, kappa, c2, "max-fit")
    except LegTooShortError:  # pragma: no cover - max-fit d never exceeds what the legs hold
        return sm
    cand = Smoothed(sm.W, sm.gam, d_at_vertices(corners, len(sm.W)), corners, "max-fit")
    if all(m >= -CLEAR_TOL for _, m, _ in certify(cand, circles)):
        return cand
    return sm
