"""Clearance to the obstacles, exact over the continuous path: to the safety circles and to the physical
circles (m; NaN for a scenario without obstacles), and whether the path enters either."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .context import MetricContext
from .registry import Check, Column, MetricGroup

__all__ = ["GROUP"]


def _compute(ctx: MetricContext) -> dict[str, Any]:
    obstacles = ctx.scenario.obstacles
    if not obstacles:
        return {"clearance_safety": math.nan, "clearance_obstacle": math.nan, "safety_violation": False,
                "collision": False}
    tol = ctx.settings["clearance_tol"]
    dist = ctx.path.obstacle_distances(obstacles)
    # np.min propagates NaN (Python's min would drop it)
    cs = float(np.min(dist - [ob.safety_radius for ob in obstacles]))
    co = float(np.min(dist - [ob.radius for ob in obstacles]))
    # written as "not clear" so that a NaN distance counts as a violation, never as a pass
    return {"clearance_safety": cs, "clearance_obstacle": co, "safety_violation": not bool(cs >= -tol),
            "collision": not bool(co >= -tol)}


GROUP = MetricGroup(
    name="clearance", doc="distance to the safety circles and the obstacles",
    columns=(Column("clearance_safety", "m", "float", "min distance to a safety circle (< 0 inside; NaN: none)"),
             Column("clearance_obstacle", "m", "float", "min distance to a physical obstacle (< 0 inside)"),
             Column("safety_violation", "-", "bool", "clearance_safety < -clearance_tol; NaN counts",
                    flag="in safety circle"),
             Column("collision", "-", "bool", "clearance_obstacle < -clearance_tol; NaN counts", flag="COLLISION")),
    compute=_compute, settings={"clearance_tol": 1e-6},
    invalid_reason="clearance", check=Check(false=("safety_violation", "collision")))
