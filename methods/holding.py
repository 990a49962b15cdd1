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

When no such detour exists (an obstacle close to a held waypoint leaves no room for the detour's own
corners), the methods fall back to the detours that may replace held waypoints and keep the result only if
it still passes every held waypoint within ``held_tolerances`` (its own corner's cut plus the corridor: the
criterion's default tolerance), checked exactly (``held_excess``).

Units: metres, 1/m; the scenario's frame.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .g2cbs.equations import UTURN_MARGIN, corner_cut, deflection

__all__ = ["NEAR_TURNS", "held_excess", "held_flags", "held_tolerances", "held_waypoints", "near_obstacles"]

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


def _points(waypoints) -> list:
    return waypoints if isinstance(waypoints, list) else np.asarray(waypoints, dtype=float).reshape(-1, 2).tolist()


def _lead(kappa_max: float) -> float:
    if not (isinstance(kappa_max, (int, float, np.floating)) and math.isfinite(kappa_max) and kappa_max > 0):
        raise ValueError(f"kappa_max must be a finite number > 0 (1/m), got {kappa_max!r}")
    return NEAR_TURNS / float(kappa_max)


def near_obstacles(waypoints, obstacles: Sequence, kappa_max: float) -> np.ndarray:
    """(N,) bool: waypoint i lies within R_j + NEAR_TURNS / kappa_max (m) of some obstacle's centre c_j."""
    lead, circles = _lead(kappa_max), _circles(obstacles)
    return np.array([any(math.hypot(x - cx, y - cy) <= R + lead for cx, cy, R in circles)
                     for x, y in _points(waypoints)], dtype=bool)


def held_flags(waypoints, obstacles: Sequence, kappa_max: float, gammas: Sequence[float] | None = None) -> list[bool]:
    """``held_waypoints`` as a list (plain floats: planners call it on every plan). ``waypoints``: (N, 2)
    points (m) or a list of (x, y) floats; ``obstacles``: ``Obstacle``s or (cx, cy, R) triples (m);
    ``gammas``: the deflections (rad) at the interior waypoints 1..N-2 when the caller has them."""
    lead, circles = _lead(kappa_max), _circles(obstacles)
    P = _points(waypoints)
    out = [False] * len(P)
    for i in range(1, len(P) - 1):
        x, y = P[i]
        if any(math.hypot(x - cx, y - cy) <= R + lead for cx, cy, R in circles):
            continue
        g = deflection(P[i - 1], P[i], P[i + 1]) if gammas is None else gammas[i - 1]
        out[i] = g <= math.pi - UTURN_MARGIN
    return out


def held_waypoints(waypoints, obstacles: Sequence, kappa_max: float) -> np.ndarray:
    """(N,) bool: the waypoints a detour must not replace: interior, near no obstacle
    (``near_obstacles``), and not a U-turn. The first and last waypoints are False (the end poses hold
    them)."""
    return np.array(held_flags(waypoints, obstacles, kappa_max), dtype=bool)


def held_tolerances(waypoints, obstacles: Sequence, kappa_max: float) -> list[tuple[int, float]]:
    """(index, tolerance m) of every held waypoint: the distance within which a path passes it when its
    detour had to replace it, corner_cut(gamma, kappa_max) + w (the exact cut of the waypoint's own G2CBS
    corner with eq. (19)'s d, ``equations.corner_cut``, plus the corridor w = the largest safety radius,
    1/kappa_max without obstacles: the default of the benchmark's route-fidelity criterion) + 1e-6 m."""
    P = _points(waypoints)
    circles = _circles(obstacles)
    w = max((R for _, _, R in circles), default=1.0 / float(kappa_max))
    out = []
    for i, h in enumerate(held_flags(P, circles, kappa_max)):
        if h:
            out.append((i, corner_cut(deflection(P[i - 1], P[i], P[i + 1]), float(kappa_max)) + w + 1e-6))
    return out


def held_excess(path, waypoints, obstacles: Sequence, kappa_max: float) -> float:
    """The largest (exact distance from the path - tolerance) over the held waypoints (``held_tolerances``),
    m; -inf without held waypoints. <= 0: the path passes every held waypoint within its tolerance, which is
    what a method's fallback to windows or detours that may replace held waypoints must show."""
    return max((path.min_distance(P) - tol for P, tol in
                ((np.asarray(_points(waypoints)[i], dtype=float), t) for i, t in
                 held_tolerances(waypoints, obstacles, kappa_max))), default=-math.inf)
