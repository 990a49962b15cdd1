"""The local frame every method plans in: a route far from the origin is planned as a copy near it.

A scenario's coordinates may lie anywhere within +-``scenarios.model.COORD_LIMIT`` (1e9 m), but geometry built
there from world coordinates loses relative precision (the float spacing is 1.2e-7 m at 1e9 m, 1.2e-10 m at
1e6 m: a small G2CBS spiral built from world control points at 1e6 m can peak measurably above kappa_max).
``Method.plan`` therefore plans a translated copy of the scenario whose frame origin ``O`` is near the route,
and moves the returned path back by ``O`` (``Path.translated``): the planning arithmetic is that of a route
near the origin, whatever the route's position, and the only rounding is the final one of the path's
position floats into world coordinates.

The frame is the world's when the route lies near the origin: when its bounding-box centre rounded to a
multiple of G, the power of two at least 4 x the route's extent (and at least 4 m), is (0, 0). Every
generated family's route starts at the origin and is planned as given, bit for bit. Otherwise ``O`` is the
route's first waypoint: a translated copy of a scenario (by an offset its floats represent exactly) is then
the same local problem, so every method returns the same path moved by the offset, and a far route's
differences x - x0 are exact (Sterbenz: x within a factor 2 of x0) or within half a float spacing of the
local coordinate, its full relative precision.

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
    if round(0.5 * (xlo + xhi) / grid) == 0 and round(0.5 * (ylo + yhi) / grid) == 0:
        return None
    return np.array(W[0], dtype=float)


def to_local(scenario: Scenario, origin: np.ndarray) -> Scenario:
    """``scenario`` with every waypoint and obstacle centre moved by -``origin`` (m): the same problem in the
    frame at ``origin``."""
    o = np.asarray(origin, dtype=float)
    obstacles = [Obstacle(ob.center - o, ob.radius, ob.margin) for ob in scenario.obstacles]
    return Scenario(scenario.waypoints - o, obstacles, scenario.kappa_max, name=scenario.name, speed=scenario.speed,
                    meta=scenario.meta)
