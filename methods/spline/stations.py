"""Stations along a route polyline (arc length from its first waypoint, m): points at a station, projections
onto the route, and where the route runs inside a circle. Shared by the spline optimisers' window choice
(``methods.spline.window``, which re-exports these names).

Units: metres; the scenario's frame.
"""

from __future__ import annotations

import math

import numpy as np

from ..geometry.polyline import project_to_polyline

__all__ = ["obstacle_interval", "obstacle_passes", "point_at_station", "project_to_route", "route_stations"]


def route_stations(waypoints) -> np.ndarray:
    """Cumulative arc length (m) of the route polyline at each waypoint (first 0)."""
    W = np.asarray(waypoints, dtype=float)
    return np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(W, axis=0).T))])


def point_at_station(waypoints, s: float, prefer: str = "after") -> tuple[np.ndarray, int]:
    """Point (m) at route station s (m) and the index of the leg holding it. At a waypoint, ``prefer``
    "after" gives the leg leaving it, "before" the leg arriving (clamped at the route's ends)."""
    W = np.asarray(waypoints, dtype=float)
    cum = route_stations(W)
    n_legs = len(W) - 1
    s = float(np.clip(s, 0.0, cum[-1]))
    side = "right" if prefer == "after" else "left"
    j = int(np.clip(np.searchsorted(cum, s, side=side) - 1, 0, n_legs - 1))
    L = cum[j + 1] - cum[j]
    t = (s - cum[j]) / L
    return W[j] + t * (W[j + 1] - W[j]), j


def project_to_route(waypoints, points) -> tuple[np.ndarray, np.ndarray]:
    """Closest points of the route polyline to ``points`` (n, 2): (stations (m), distances (m))."""
    stations, dist, _ = project_to_polyline(waypoints, points)
    return stations, dist


def obstacle_interval(waypoints, center, radius: float) -> tuple[float, float] | None:
    """Station interval [s_in, s_out] (m) where the route polyline is inside the circle (first entry to
    last exit), or None if the polyline stays outside (touching counts as outside)."""
    W = np.asarray(waypoints, dtype=float)
    cum = route_stations(W)
    c = np.asarray(center, dtype=float)
    lo, hi = math.inf, -math.inf
    for j in range(len(W) - 1):
        A, B = W[j], W[j + 1]
        L = cum[j + 1] - cum[j]
        u = (B - A) / L
        along = float(np.dot(c - A, u))
        perp2 = float(np.dot(c - A, c - A)) - along * along
        disc = radius * radius - perp2
        if disc <= 0.0:
            continue
        h = math.sqrt(disc)
        t1, t2 = max(along - h, 0.0), min(along + h, L)
        if t1 < t2:
            lo, hi = min(lo, cum[j] + t1), max(hi, cum[j] + t2)
    return None if lo > hi else (lo, hi)


def obstacle_passes(waypoints, center, radius: float) -> list[tuple[float, float]]:
    """Station intervals [s_in, s_out] (m) of each pass of the route polyline through the circle, in route
    order: the maximal runs where the polyline is inside it (touching counts as outside; a run through a
    waypoint inside the circle is one pass). [] when the polyline stays outside."""
    W = np.asarray(waypoints, dtype=float)
    cum = route_stations(W)
    c = np.asarray(center, dtype=float)
    A = W[:-1]
    L = np.diff(cum)
    u = (W[1:] - A) / L[:, None]
    rel = c[None, :] - A
    along = np.einsum("ij,ij->i", rel, u)
    disc = radius * radius - (np.einsum("ij,ij->i", rel, rel) - along * along)
    passes: list[list[float]] = []
    for j in np.nonzero(disc > 0.0)[0]:
        h = math.sqrt(disc[j])
        t1, t2 = max(along[j] - h, 0.0), min(along[j] + h, L[j])
        if not t1 < t2:
            continue
        lo = float(cum[j]) if t1 == 0.0 else float(cum[j] + t1)
        hi = float(cum[j + 1]) if t2 == L[j] else float(cum[j] + t2)
        if passes and lo <= passes[-1][1]:
            passes[-1][1] = max(passes[-1][1], hi)
        else:
            passes.append([lo, hi])
    return [(a, b) for a, b in passes]
