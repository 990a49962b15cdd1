"""Continuity of the path, at the joints between pieces and inside every piece: the position gap (m), heading
jump (rad) and curvature jump (1/m) at each joint, the points inside a piece where its tangent is undefined
(a Bézier whose speed |dB/dt| vanishes: a cusp or a stop), and the class ``continuity`` they add up to.

Classes (tolerances ``GAP_TOL`` m, ``HEADING_TOL`` rad, ``KAPPA_JUMP_RTOL`` x kappa_max):

* ``G0``: every joint's gap <= GAP_TOL (inside a piece the curve is always continuous);
* ``G1``: G0, every joint's heading jump <= HEADING_TOL, and no piece has a singular point (zero speed:
  ``singular_points``), so that the unit tangent is continuous along the whole path;
* ``G2``: G1 and every joint's curvature jump <= KAPPA_JUMP_RTOL x kappa_max (inside a regular piece the
  curvature is continuous);
* ``none``: not even G0 (a gap).

Validity: a path with a gap is rejected as ``gap``; one with a heading jump or a singular point as ``corner``.
A vehicle cannot follow either, whatever curvature the pieces have.

A Bézier's speed is a polynomial in its parameter t: its minima over [0, 1] are the ends and the real roots
of d|B'|^2/dt inside; a minimum at most ``SPEED_RTOL`` times the curve's speed scale (degree x the longest
control-polygon leg, which bounds |B'|) is a zero to round-off. A near-cusp above that has a finite, large
curvature, which the curvature check rejects.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.polynomial import polynomial as npoly

from methods.geometry import Bezier, Path

from .context import MetricContext
from .registry import Check, Column, MetricGroup

__all__ = ["GROUP", "GAP_TOL", "HEADING_TOL", "KAPPA_JUMP_RTOL", "SPEED_RTOL", "CLASSES", "singular_points",
           "continuity_class"]

#: largest joint gap (m) of a G0 path
GAP_TOL = 1e-6
#: largest joint heading jump (rad) of a G1 path
HEADING_TOL = 1e-6
#: largest joint curvature jump of a G2 path, relative to kappa_max
KAPPA_JUMP_RTOL = 1e-6
#: a Bézier's speed below this share of its speed scale is zero (its tangent is undefined there)
SPEED_RTOL = 1e-9
#: the values of the ``continuity`` column, weakest first
CLASSES = ("none", "G0", "G1", "G2")


def _bezier_singular(b: Bezier) -> int:
    """The number of parameters t in [0, 1] (ends included) where the Bézier's speed is zero to round-off."""
    P = np.asarray(b.P, dtype=float)
    Q = b.degree * np.diff(P - P[0], axis=0)   # hodograph control points (m per unit t)
    scale = float(np.max(np.hypot(Q[:, 0], Q[:, 1])))
    if not math.isfinite(scale):
        return 1
    if scale == 0.0:
        return 1  # every control point the same: a point, not a curve
    # fast exit: B'(t) is a convex combination of the Q_k, so its component along any direction d is at least
    # min_k Q_k . d; when that is positive the speed never vanishes (the common case: Q_k all point ahead)
    d = Q.sum(axis=0)
    nd = math.hypot(d[0], d[1])
    if nd > 0.0 and float(np.min(Q @ d)) / nd > SPEED_RTOL * scale:
        return 0
    # the hodograph in the power basis: B'(t) = sum_k binom(m, k) (1-t)^(m-k) t^k Q_k, m = degree - 1
    m = len(Q) - 1
    cx, cy = np.zeros(m + 1), np.zeros(m + 1)
    for k in range(m + 1):
        basis = math.comb(m, k) * npoly.polymul(npoly.polypow([1.0, -1.0], m - k), npoly.polypow([0.0, 1.0], k))
        cx = npoly.polyadd(cx, Q[k, 0] * basis)
        cy = npoly.polyadd(cy, Q[k, 1] * basis)
    sp2 = npoly.polyadd(npoly.polymul(cx, cx), npoly.polymul(cy, cy))
    ts = [0.0, 1.0]
    if len(sp2) > 2:
        r = npoly.polyroots(npoly.polyder(sp2))
        ts += [float(z.real) for z in r if abs(z.imag) <= 1e-7 and 0.0 < z.real < 1.0]
    t = np.array(ts)
    # the speed from the hodograph itself (|B'|^2 in the power basis cancels to ~1e-15 near a zero)
    speeds = np.hypot(npoly.polyval(t, cx), npoly.polyval(t, cy))
    return int(np.sum(speeds <= SPEED_RTOL * scale))


def _clearly_regular(bez: list[Bezier]) -> np.ndarray:
    """Per Bézier (all of one degree): whether the fast exit of ``_bezier_singular`` (the hodograph's
    component along the sum of its control points is positive) holds with a margin of 1e-9 x the speed scale
    beyond its threshold, computed for all pieces at once; a piece near the threshold (or with non-finite
    values) is left to ``_bezier_singular`` itself, so that the answer is always the scalar one."""
    P = np.stack([np.asarray(b.P, dtype=float) for b in bez])
    Q = bez[0].degree * np.diff(P - P[:, :1], axis=1)
    scale = np.max(np.hypot(Q[..., 0], Q[..., 1]), axis=1)
    d = Q.sum(axis=1)
    nd = np.hypot(d[:, 0], d[:, 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        lead = np.min(Q[..., 0] * d[:, None, 0] + Q[..., 1] * d[:, None, 1], axis=1) / nd
    return np.isfinite(scale) & (scale > 0) & (nd > 0) & (lead > (SPEED_RTOL + 1e-9) * scale)


def singular_points(path: Path) -> int:
    """Points of the path where a piece's tangent is undefined (zero speed of a Bézier; lines, arcs and other
    pieces parametrised by arc length have none). The common case, a hodograph pointing ahead everywhere,
    is settled for all Béziers of a degree at once (``_clearly_regular``)."""
    groups: dict[int, list[Bezier]] = {}
    for p in path.pieces:
        if isinstance(p, Bezier):
            groups.setdefault(p.degree, []).append(p)
    total = 0
    for bez in groups.values():
        clear = _clearly_regular(bez)
        total += sum(_bezier_singular(b) for b, c in zip(bez, clear, strict=True) if not c)
    return total


def continuity_class(gap: float, heading_jump: float, kappa_jump: float, singular: int, kappa_max: float) -> str:
    """The largest class of ``CLASSES`` the path holds, from its worst joint values (m, rad, 1/m), its
    singular points and kappa_max (1/m); NaN values hold no class."""
    if not gap <= GAP_TOL:
        return "none"
    if not (heading_jump <= HEADING_TOL and singular == 0):
        return "G0"
    if not kappa_jump <= KAPPA_JUMP_RTOL * kappa_max:
        return "G1"
    return "G2"


def _compute(ctx: MetricContext) -> dict[str, Any]:
    joints = ctx.joints
    # np.max keeps a NaN (Python's max may drop it), so a broken joint holds no class
    dk = float(np.max([abs(j.curvature_jump) for j in joints])) if joints else 0.0
    dh = float(np.max([abs(j.heading_jump) for j in joints])) if joints else 0.0
    gap = float(np.max([j.position_gap for j in joints])) if joints else 0.0
    singular = singular_points(ctx.path)
    return {"max_kappa_jump": dk, "max_heading_jump": dh, "max_position_gap": gap, "singular_points": singular,
            "continuity": continuity_class(gap, dh, dk, singular, ctx.scenario.kappa_max)}


GROUP = MetricGroup(
    name="continuity", doc="continuity at the joints and inside the pieces (G0, G1, G2)",
    columns=(Column("max_kappa_jump", "1/m", "float", "largest curvature jump at a joint (0 on a G2 path)"),
             Column("max_heading_jump", "rad", "float", "largest heading jump at a joint (0 on a G1 path)"),
             Column("max_position_gap", "m", "float", "largest gap between consecutive pieces (0 on a G0 path)"),
             Column("singular_points", "-", "int", "points inside pieces where the tangent is undefined (a "
                    "Bézier's zero speed: a cusp)"),
             Column("continuity", "-", "str", f"largest class held everywhere: G2, G1, G0 or none (gap "
                    f"<= {GAP_TOL:g} m, heading jump <= {HEADING_TOL:g} rad and no singular point, curvature "
                    f"jump <= {KAPPA_JUMP_RTOL:g} kappa_max)")),
    compute=_compute,
    checks={"gap": Check(at_most={"max_position_gap": GAP_TOL}),
            "corner": Check(at_most={"max_heading_jump": HEADING_TOL, "singular_points": 0})})
