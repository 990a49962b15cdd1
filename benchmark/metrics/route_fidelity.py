"""Route fidelity, the one criterion for every method (``benchmark.fidelity``): each checked route waypoint
(interior, farther than R_j + 3/kappa_max from every safety circle) is passed within its tolerance
cut(gamma, kappa_max) + w + 1e-6 m, in route order; cut is the exact G2CBS corner cut with the minimum d of
eq. (19) and w the corridor half-width (config ``[route] corridor``; default the scenario's largest safety
radius, 1/kappa_max without obstacles). The rationale: docs/verdicts.md.

Units: m.
"""

from __future__ import annotations

from typing import Any

from benchmark.fidelity import fidelity_metrics

from .context import MetricContext
from .registry import Check, Column, MetricGroup

__all__ = ["GROUP"]


def _compute(ctx: MetricContext) -> dict[str, Any]:
    return fidelity_metrics(ctx.path, ctx.scenario, corridor=ctx.settings["corridor"],
                            step=ctx.settings["departure_step"])


GROUP = MetricGroup(
    name="route-fidelity", doc="the path follows its route (checked waypoints within their tolerance)",
    columns=(Column("max_waypoint_miss", "m", "float", "largest exact distance from a checked route waypoint to "
                    "the path (0 when no waypoint is checked)"),
             Column("waypoint_miss_excess", "m", "float", "largest (distance - tolerance) over the checked "
                    "waypoints (<= 0: all within; -inf when none is checked)"),
             Column("waypoints_in_order", "-", "bool", "the path passes the checked waypoints within their "
                    "tolerances in route order"),
             Column("route_following", "-", "bool", "every checked waypoint within its tolerance (G2CBS corner "
                    "cut + corridor w + 1e-6 m), in route order; NaN fails", flag="off route"),
             Column("route_departure_length", "m", "float", "length of route outside the avoidance windows "
                    "farther than w from the path (reported, not deciding)")),
    compute=_compute, settings={"corridor": None, "departure_step": 0.05},
    invalid_reason="route", check=Check(true=("route_following",)))
