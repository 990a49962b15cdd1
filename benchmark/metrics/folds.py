"""Folds: the path turns back on itself (a joint whose heading reverses, or a self-intersection of the
sampled path: loops, overlapping corners, retraces)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from methods.geometry import Path

from .context import MetricContext
from .registry import Check, Column, MetricGroup

__all__ = ["GROUP", "polyline_self_intersects", "fold_reason"]


def polyline_self_intersects(pts: np.ndarray, tol: float = 1e-9) -> bool:
    """Whether two non-adjacent segments of the polyline cross or touch (a loop closing on itself, a
    collinear retrace). Consecutive points closer than 1e-9 x the coordinates' scale are merged first.

    Only segments whose midpoints lie within the longest segment's length of each other are compared
    (a sweep over the midpoints sorted along the longer extent)."""
    P = np.asarray(pts, dtype=float)
    if len(P) > 1:
        # merge points closer than round-off (piece ends that meet to ~1e-14 m): a sliver segment would make
        # its two neighbours "non-adjacent" and touching
        merge = 1e-9 * max(float(np.max(np.abs(P))), 1.0)
        P = P[np.concatenate([[True], np.hypot(*np.diff(P, axis=0).T) > merge])]
    n = len(P) - 1
    if n < 3:
        return False
    a, b = P[:-1], P[1:]
    seg = np.max(np.hypot(*(b - a).T))
    scale = max(float(np.max(np.abs(P))), 1.0)
    # two segments no longer than seg can only meet if their midpoints are within seg of each other: sweep
    # the midpoints sorted along the longer extent, pairing each with its followers until they are too far
    mid = 0.5 * (a + b)
    ax = int(np.argmax(np.ptp(mid, axis=0)))
    order = np.argsort(mid[:, ax], kind="stable")
    ms = mid[order]
    r = seg * (1.0 + 1e-9) + 1e-12 * scale
    Is, Js = [], []
    for o in range(1, n):
        near = np.abs(ms[o:, ax] - ms[:-o, ax]) <= r
        if not near.any():
            break
        both = near & (np.abs(ms[o:, 1 - ax] - ms[:-o, 1 - ax]) <= r)
        k = np.nonzero(both)[0]
        Is.append(order[k])
        Js.append(order[k + o])
    if not Is:
        return False
    I, J = np.concatenate(Is), np.concatenate(Js)
    I, J = np.minimum(I, J), np.maximum(I, J)
    keep = J > I + 1
    I, J = I[keep], J[keep]
    if len(I) == 0:
        return False
    p1, p2, p3, p4 = a[I], b[I], a[J], b[J]

    def orient(p, q, r):
        return (q[:, 0] - p[:, 0]) * (r[:, 1] - p[:, 1]) - (q[:, 1] - p[:, 1]) * (r[:, 0] - p[:, 0])

    eps = tol * scale * max(seg, 1e-12)
    d1, d2 = orient(p3, p4, p1), orient(p3, p4, p2)
    d3, d4 = orient(p1, p2, p3), orient(p1, p2, p4)
    proper = (((d1 > eps) & (d2 < -eps)) | ((d1 < -eps) & (d2 > eps))) & \
             (((d3 > eps) & (d4 < -eps)) | ((d3 < -eps) & (d4 > eps)))
    if np.any(proper):
        return True
    # touching: an end point of one segment on the other (a loop closing on itself, a collinear retrace)
    pad = 1e-9 * scale

    def on(p, q, r, d):  # r on segment p-q, given orient(p, q, r) = d
        lo, hi = np.minimum(p, q) - pad, np.maximum(p, q) + pad
        return (np.abs(d) <= eps) & np.all((r >= lo) & (r <= hi), axis=1)

    touch = on(p3, p4, p1, d1) | on(p3, p4, p2, d2) | on(p1, p2, p3, d3) | on(p1, p2, p4, d4)
    return bool(np.any(touch))


def fold_reason(path: Path, pts: np.ndarray, max_turn: float = 0.5 * math.pi, joints: list | None = None) -> str:
    """Why the path folds back on itself ('' if it does not): a joint whose heading jumps by more than
    ``max_turn`` (the path turns back on a corner), or a self-intersection of the sampled polyline (loops,
    overlapping corners, retraces). A cusp inside a piece shows as unbounded curvature instead."""
    for j in path.joints() if joints is None else joints:
        if abs(j.heading_jump) > max_turn:
            return f"heading reverses by {abs(j.heading_jump):.3g} rad at joint {j.index}"
    if polyline_self_intersects(pts):
        return "sampled path crosses itself"
    return ""


def _compute(ctx: MetricContext) -> dict[str, Any]:
    reason = fold_reason(ctx.path, ctx.samples, joints=ctx.joints)
    return {"folds": bool(reason), "fold_reason": reason}


GROUP = MetricGroup(
    name="folds", doc="the path folding back on itself",
    columns=(Column("folds", "-", "bool", "a joint turns by more than 90 deg, or the sampled path crosses itself",
                    flag="folds"),
             Column("fold_reason", "-", "str", "why the path folds ('' when it does not)")),
    compute=_compute, invalid_reason="fold", check=Check(false=("folds",)))
