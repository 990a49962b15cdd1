"""The local frame every method plans in: routes far from the origin are planned near it, exactly.

A scenario's coordinates may lie anywhere within +-``scenarios.model.COORD_LIMIT`` (1e9 m), but geometry built
there from world coordinates loses relative precision (the float spacing is 1.2e-7 m at 1e9 m, 1.2e-10 m at
1e6 m: a small G2CBS spiral built from world control points at 1e6 m can peak measurably above kappa_max).
``Method.plan`` therefore plans a translated copy of the scenario whose frame origin ``O`` is near the route,
and moves the returned path back by ``O`` (``Path.translated``): the planning arithmetic is that of a route
near the origin, whatever the route's position, and the only rounding is the final one of the path's
position floats into world coordinates.

``O`` is the route's bounding-box centre rounded to a multiple of G, the power of two at least 4 x the
route's extent (and at least 4 m). Two consequences: (1) a route that starts at, or passes near, the origin
(every generated family) gets O = (0, 0) and is planned as given, bit for bit; (2) every coordinate minus O
is computed exactly (O is a multiple of the coordinates' float spacing below 2^52 m and the difference is
smaller than the coordinate), so the translated scenario is the same problem.

Units: metres; the scenario's frame.
"""

from __future__ import annotations

import math

import numpy as np

from scenarios import Obstacle, Scenario

__all__ = ["frame_origin", "to_local"]


def frame_origin(scenario: Scenario) -> np.ndarray | None:
    """The origin O (2,) (m) of the frame ``scenario`` is planned in, or None when it is the world frame
    (O = (0, 0)); module docstring."""
    W = scenario.waypoints
    if len(W) <= 64:  # plain floats: every plan asks (the same numbers as the array form below)
        xs, ys = W[:, 0].tolist(), W[:, 1].tolist()
        xlo, xhi, ylo, yhi = min(xs), max(xs), min(ys), max(ys)
    else:
        (xlo, ylo), (xhi, yhi) = W.min(axis=0).tolist(), W.max(axis=0).tolist()
    extent = max(xhi - xlo, yhi - ylo, 1.0)
    grid = 2.0 ** math.ceil(math.log2(4.0 * extent))
    ox, oy = round(0.5 * (xlo + xhi) / grid) * grid, round(0.5 * (ylo + yhi) / grid) * grid
    if ox == 0.0 and oy == 0.0:
        return None
    return np.array([float(ox), float(oy)])


def to_local(scenario: Scenario, origin: np.ndarray) -> Scenario:
    """``scenario`` with every waypoint and obstacle centre moved by -``origin`` (m): the same problem in the
    frame at ``origin`` (exact for the origins of ``frame_origin``)."""
    o = np.asarray(origin, dtype=float)
    obstacles = [Obstacle(ob.center - o, ob.radius, ob.margin) for ob in scenario.obstacles]
    return Scenario(scenario.waypoints - o, obstacles, scenario.kappa_max, name=scenario.name, speed=scenario.speed,
                    meta=scenario.meta)
