"""Family ``degenerate``: fixed edge cases, each named for what it tests (tangencies, circles covering a
waypoint, U-turns, legs too short, extreme kappa_max, far coordinates, overlapping obstacles)."""

from __future__ import annotations

import math

from ..model import Obstacle, Scenario, ScenarioError
from ._registry import Family

__all__ = ["FAMILY", "degenerate_names", "degenerate_scenario"]


def _line(L=100.0):
    return [[0.0, 0.0], [L, 0.0]]


def _corner(L1=60.0, L2=60.0, turn_deg=90.0):
    a = math.radians(turn_deg)
    return [[0.0, 0.0], [L1, 0.0], [L1 + L2 * math.cos(a), L2 * math.sin(a)]]


def _ob(x, y, r=5.0, m=1.0):
    return Obstacle((x, y), r, m)


#: name -> (waypoints, obstacles, kappa_max, what it tests)
_DEGENERATE: dict[str, tuple] = {
    "tangent-route": (_line(), [_ob(50.0, 6.0)], 0.5, "safety circle exactly tangent to the route"),
    "tangent-inside": (_line(), [_ob(50.0, 6.0 - 1e-6)], 0.5, "safety circle crossing the route by 1 um"),
    "tangent-outside": (_line(), [_ob(50.0, 6.0 + 1e-6)], 0.5, "safety circle clear of the route by 1 um"),
    "centred-on-route": (_line(), [_ob(50.0, 0.0)], 0.5, "centre exactly on a straight leg"),
    "centred-on-leg-of-corner": (_corner(), [_ob(30.0, 0.0)], 0.5, "centre on the first leg before a turn"),
    "covers-start": (_line(), [_ob(2.0, 0.0)], 0.5, "safety circle covers the first waypoint"),
    "covers-end": (_line(), [_ob(98.0, 0.0)], 0.5, "safety circle covers the last waypoint"),
    "covers-corner-waypoint": (_corner(), [_ob(60.0, 0.0)], 0.5, "centre on an interior waypoint"),
    "straddles-corner": (_corner(), [_ob(57.0, 3.0)], 0.5, "circle overlapping both legs of a corner"),
    "beyond-start": (_line(), [_ob(-10.0, 0.0)], 0.5, "obstacle on the route's line before its start"),
    "beyond-end": (_line(), [_ob(110.0, 0.0)], 0.5, "obstacle on the route's line after its end"),
    "collinear-3": ([[0.0, 0.0], [50.0, 0.0], [100.0, 0.0]], [_ob(75.0, 1.0)], 0.5,
                    "three collinear waypoints (zero deflection) with an obstacle"),
    "collinear-5-free": ([[0.0, 0.0], [20.0, 0.0], [40.0, 0.0], [60.0, 0.0], [80.0, 0.0]], [], 0.5,
                         "five collinear waypoints, no obstacle"),
    "near-u-turn": (_corner(60.0, 60.0, 179.0), [], 0.5, "deflection of 179 degrees"),
    "u-turn": (_corner(60.0, 60.0, 180.0), [], 0.5, "deflection of exactly 180 degrees (route retraces)"),
    "near-u-turn-obstacle": (_corner(60.0, 60.0, 175.0), [_ob(30.0, 1.0)], 0.5,
                             "deflection of 175 degrees, obstacle on the first leg"),
    "short-legs": (_corner(1.0, 1.0, 90.0), [], 0.5, "legs of 1 m, far too short for the 2 m turn radius"),
    "short-middle-leg": ([[0.0, 0.0], [50.0, 0.0], [50.0, 1.5], [100.0, 1.5]], [], 0.5,
                         "two 90-degree turns 1.5 m apart (corners must overlap)"),
    "short-leg-obstacle": (_corner(14.0, 60.0, 90.0), [_ob(7.0, 1.0)], 1.0,
                           "obstacle on a 14 m leg, barely room to go round"),
    "tiny-kappa": (_line(), [_ob(50.0, 0.0)], 1e-3, "kappa_max 1e-3 1/m (1 km radius) for a 6 m obstacle"),
    "tiny-kappa-corner": (_corner(), [], 1e-3, "kappa_max 1e-3 1/m at a 90-degree corner on 60 m legs"),
    "huge-kappa": (_corner(), [_ob(30.0, 1.0)], 1e3, "kappa_max 1000 1/m (1 mm radius)"),
    "overlapping-obstacles": (_line(), [_ob(45.0, 1.0), _ob(53.0, -1.0)], 0.5,
                              "two safety circles overlapping on the route"),
    "nested-obstacles": (_line(), [_ob(50.0, 0.0, 8.0, 1.0), _ob(50.0, 1.0, 2.0, 0.5)], 0.5,
                         "a small obstacle inside a large one"),
    "obstacle-far": (_line(), [_ob(50.0, 500.0)], 0.5, "obstacle far from the route"),
    "no-obstacle": (_line(), [], 0.5, "straight route, nothing to avoid"),
    "tiny-route": (_line(0.5), [], 0.5, "a route 0.5 m long"),
    "far-from-origin": ([[1e6, 1e6], [1e6 + 100.0, 1e6]], [Obstacle((1e6 + 50.0, 1e6 + 1.0), 5.0, 1.0)], 0.5,
                        "coordinates near 1e6 m (round-off)"),
    "huge-obstacle": (_line(), [_ob(50.0, 10.0, 200.0, 1.0)], 0.5, "one obstacle covering the whole route"),
}


def degenerate_names() -> list[str]:
    """Names of the degenerate scenarios, in their fixed order (index i is ``degenerate_names()[i]``)."""
    return list(_DEGENERATE)


def degenerate_scenario(index_or_name: int | str) -> Scenario:
    """A degenerate scenario by index (its place in ``degenerate_names()``) or by name."""
    names = degenerate_names()
    name = index_or_name if isinstance(index_or_name, str) else names[index_or_name]
    if name not in _DEGENERATE:
        raise ScenarioError(f"no degenerate scenario {name!r}; available: {names}")
    W, obs, k, what = _DEGENERATE[name]
    meta = {"family": "degenerate", "index": names.index(name), "what": what}
    return Scenario(W, obs, k, name=name, meta=meta)


FAMILY = Family("degenerate", 4, "edge cases: tangencies, coverings, U-turns, tiny and huge kappa, far coordinates",
                fixed=degenerate_scenario, count=lambda: len(_DEGENERATE))
