"""Following the route and turning: max distance of the sampled path from the route polyline (m; sampling
error <= kappa step^2 / 8), total turning (rad) and turning per metre (rad/m)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from methods.geometry import Arc, Bezier, Line, Path
from methods.geometry.polyline import project_to_polyline

from .context import MetricContext
from .registry import Column, MetricGroup

__all__ = ["GROUP", "route_deviation", "total_turning"]


def route_deviation(points: np.ndarray, waypoints: np.ndarray) -> float:
    """Max over the points of the distance (m) to the route polyline."""
    return float(project_to_polyline(waypoints, points)[1].max())


def total_turning(path: Path, samples: int = 256, joints: list | None = None) -> float:
    """Sum of |heading change| (rad) along the path, joints' heading jumps included.

    Lines 0, arcs |sweep|; on a Bézier the total variation of its tangent angle from ``samples`` + 1 points
    (exact wherever the heading is monotone between samples)."""
    t = np.linspace(0.0, 1.0, samples + 1)
    # the Béziers' tangent angles all at once (row by row the floats of one piece's own arrays)
    bez = [p for p in path.pieces if isinstance(p, Bezier)]
    if bez:
        d = np.stack([p.d1_t(t) for p in bez])
        var = np.sum(np.abs(np.diff(np.unwrap(np.arctan2(d[..., 1], d[..., 0]), axis=1), axis=1)), axis=1).tolist()
    total, nb = 0.0, 0
    for p in path.pieces:
        if isinstance(p, Arc):
            total += abs(p.sweep)
        elif isinstance(p, Bezier):
            total += var[nb]
            nb += 1
        elif not isinstance(p, Line):
            h = p.heading_at(np.linspace(0.0, p.length, samples + 1))
            total += float(np.sum(np.abs(np.diff(np.unwrap(h)))))
    total += sum(abs(j.heading_jump) for j in (path.joints() if joints is None else joints))
    return total


def _compute(ctx: MetricContext) -> dict[str, Any]:
    L = ctx.length
    turning = total_turning(ctx.path, joints=ctx.joints)
    return {"max_route_deviation": route_deviation(ctx.samples, ctx.scenario.waypoints), "total_turning": turning,
            "turning_per_length": turning / L if L > 0 else math.nan}


GROUP = MetricGroup(
    name="route", doc="distance from the route and turning",
    columns=(Column("max_route_deviation", "m", "float", "max distance of the path (sampled every `step` m) "
                    "from the route polyline"),
             Column("total_turning", "rad", "float", "sum of |heading change| along the path, joints included"),
             Column("turning_per_length", "rad/m", "float", "total_turning / length")),
    compute=_compute)
