"""Family ``multi``: a random route of 2-5 waypoints with 2-3 obstacles on its legs."""

from __future__ import annotations

from ..model import Scenario
from ._common import draw, draw_kappa, place_obstacles, random_route, relaxed
from ._registry import Family

DEFAULTS = {
    "n_waypoints": (2, 5),
    "leg_length": (40.0, 150.0),
    "turn_deg": (15.0, 120.0),
    "allow_crossing": False,
    "n_obstacles": (2, 3),          # inclusive
    "radius": 5.0,
    "margin": 1.0,
    "kappa_set": (0.5, 1.0),
    "end_clearance": None,
    "min_gap": 0.0,                 # min gap (m) between safety circles (they never overlap by default)
    "heading": None,
    "speed": 1.67,
}


def _draw(rng, p: dict, name: str, meta: dict) -> Scenario:
    notes: list[str] = []
    W = random_route(rng, p, notes)
    kappa = draw_kappa(rng, p["kappa_set"])
    count = draw(rng, p["n_obstacles"], integer=True)
    obstacles, strata = place_obstacles(rng, W, p, count, kappa, float(p["min_gap"]), notes)
    return Scenario(W, obstacles, kappa, name=name, speed=p["speed"],
                    meta={**meta, **strata, "relaxed": relaxed(notes)})


FAMILY = Family("multi", 3, "random 2-5 waypoint route, 2-3 obstacles on its legs", draw=_draw, defaults=DEFAULTS)
