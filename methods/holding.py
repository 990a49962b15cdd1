"""Which route waypoints a planner must *hold*: pass on their own corner instead of replacing them by a
detour.

A survey route is a mission, not a suggestion: a detour around an obstacle may replace the waypoints near the
obstacle, never the others. A waypoint W_i is *near* obstacle j when |W_i - c_j| <= R_j + ``NEAR_TURNS`` /
kappa_max (c_j its centre, R_j its safety radius = radius + margin, m); an interior waypoint that is near no
obstacle and is not a U-turn (deflection within ``UTURN_MARGIN`` of pi: no finite corner exists, any path
replaces it) is *held*. The methods leave the route as late and rejoin it as soon as they can: their detours
do not merge with, cut or swallow a held waypoint (``g2cbs``: no W0/W3 merge and no corner cut there;
``casadi-bspline``, ``convex-bspline``: no avoidance window contains one). This is the same notion of
"near" as the benchmark's route-fidelity criterion, which checks exactly the held waypoints.

Units: metres, 1/m; the scenario's frame.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .g2cbs.equations import UTURN_MARGIN, deflection

__all__ = ["NEAR_TURNS", "held_waypoints", "near_obstacles"]

#: a waypoint within R + NEAR_TURNS / kappa_max of an obstacle's centre is near it (turning radii)
NEAR_TURNS = 3.0


def _circles(obstacles) -> list[tuple[float, float, float]]:
    """(cx, cy, R) of each obstacle (``Obstacle``s, or (cx, cy, R) triples as they are)."""
    out = []
    for o in obstacles:
        if hasattr(o, "safety_radius"):
            out.append((float(o.center[0]), float(o.center[1]), float(o.safety_radius)))
        else:
            cx, cy, R = o
            out.append((float(cx), float(cy), float(R)))
    return out


def near_obstacles(waypoints, obstacles: Sequence, kappa_max: float) -> np.ndarray:
    """(N,) bool: waypoint i lies within R_j + NEAR_TURNS / kappa_max (m) of some obstacle's centre c_j."""
    W = np.asarray(waypoints, dtype=float).reshape(-1, 2)
    if not (math.isfinite(kappa_max) and kappa_max > 0):
        raise ValueError(f"kappa_max must be a finite number > 0 (1/m), got {kappa_max!r}")
    near = np.zeros(len(W), dtype=bool)
    lead = NEAR_TURNS / kappa_max
    for cx, cy, R in _circles(obstacles):
        near |= np.hypot(W[:, 0] - cx, W[:, 1] - cy) <= R + lead
    return near


def held_waypoints(waypoints, obstacles: Sequence, kappa_max: float) -> np.ndarray:
    """(N,) bool: the waypoints a detour must not replace: interior, near no obstacle
    (``near_obstacles``), and not a U-turn. The first and last waypoints are False (the end poses hold
    them)."""
    W = np.asarray(waypoints, dtype=float).reshape(-1, 2)
    held = ~near_obstacles(W, obstacles, kappa_max)
    if len(W):
        held[0] = held[-1] = False
    for i in np.nonzero(held)[0]:
        if deflection(W[i - 1], W[i], W[i + 1]) > math.pi - UTURN_MARGIN:
            held[i] = False
    return held
