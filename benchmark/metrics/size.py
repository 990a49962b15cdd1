"""Size of the path: length (m), its ratio to the route's length, the number of pieces."""

from __future__ import annotations

from typing import Any

from .context import MetricContext
from .registry import Column, MetricGroup

__all__ = ["GROUP"]


def _compute(ctx: MetricContext) -> dict[str, Any]:
    L = ctx.length
    return {"length": L, "length_ratio": L / ctx.scenario.route_length, "n_pieces": len(ctx.path)}


GROUP = MetricGroup(
    name="size", doc="how long the path is",
    columns=(Column("length", "m", "float", "arc length of the path"),
             Column("length_ratio", "-", "float", "path length / route polyline length"),
             Column("n_pieces", "-", "int", "number of pieces (lines, arcs, Béziers) of the path")),
    compute=_compute)
