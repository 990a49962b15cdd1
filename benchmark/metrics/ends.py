"""End poses: distance (m) and heading difference (rad) of the path's start and end from the route's first
and last waypoints and the scenario's start and end headings."""

from __future__ import annotations

from typing import Any

import numpy as np

from methods.geometry import wrap_angle

from .context import MetricContext
from .registry import Check, Column, MetricGroup

__all__ = ["GROUP", "END_TOLERANCE"]

#: a valid path starts and ends on the route's end poses within (m, rad)
END_TOLERANCE = (1e-3, 1e-3)


def _compute(ctx: MetricContext) -> dict[str, Any]:
    path, sc = ctx.path, ctx.scenario
    W = sc.waypoints
    return {"start_pos_error": float(np.hypot(*(path.start - W[0]))),
            "end_pos_error": float(np.hypot(*(path.end - W[-1]))),
            "start_heading_error": abs(float(wrap_angle(path.start_heading - sc.start_heading))),
            "end_heading_error": abs(float(wrap_angle(path.end_heading - sc.end_heading)))}


_POS, _HEAD = END_TOLERANCE
GROUP = MetricGroup(
    name="ends", doc="the path's end poses against the route's",
    columns=(Column("start_pos_error", "m", "float", "distance of the path's start from the first waypoint"),
             Column("end_pos_error", "m", "float", "distance of the path's end from the last waypoint"),
             Column("start_heading_error", "rad", "float", "|start heading - the route's first leg heading|"),
             Column("end_heading_error", "rad", "float", "|end heading - the route's last leg heading|")),
    compute=_compute, invalid_reason="ends",
    check=Check(at_most={"start_pos_error": _POS, "end_pos_error": _POS, "start_heading_error": _HEAD,
                         "end_heading_error": _HEAD}))
