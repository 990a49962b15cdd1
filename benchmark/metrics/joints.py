"""Continuity at the joints between pieces: position gap (m), heading jump (rad), curvature jump (1/m)."""

from __future__ import annotations

from typing import Any

from .context import MetricContext
from .registry import Column, MetricGroup

__all__ = ["GROUP"]


def _compute(ctx: MetricContext) -> dict[str, Any]:
    joints = ctx.joints
    return {"max_kappa_jump": max((abs(j.curvature_jump) for j in joints), default=0.0),
            "max_heading_jump": max((abs(j.heading_jump) for j in joints), default=0.0),
            "max_position_gap": max((j.position_gap for j in joints), default=0.0)}


GROUP = MetricGroup(
    name="joints", doc="continuity at the joints between pieces (G0, G1, G2)",
    columns=(Column("max_kappa_jump", "1/m", "float", "largest curvature jump at a joint (0 on a G2 path)"),
             Column("max_heading_jump", "rad", "float", "largest heading jump at a joint (0 on a G1 path)"),
             Column("max_position_gap", "m", "float", "largest gap between consecutive pieces (0 on a G0 path)")),
    compute=_compute)
