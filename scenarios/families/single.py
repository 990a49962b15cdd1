"""Family ``single``: a random route of 2-5 waypoints with one obstacle on one of its legs."""

from __future__ import annotations

from ..model import Scenario
from ._common import draw_kappa, place_obstacles, random_route, relaxed
from ._registry import Family

DEFAULTS = {
    "n_waypoints": (2, 5),          # inclusive range of route waypoints
    "leg_length": (40.0, 150.0),    # m
    "turn_deg": (15.0, 120.0),      # |deflection| at each interior waypoint, degrees, sign random
    "allow_crossing": False,        # False: routes whose legs cross each other are drawn again
    "radius": 5.0,                  # obstacle physical radius, m
    "margin": 1.0,                  # safety margin, m
    "kappa_set": (0.5, 1.0),        # kappa_max drawn from this set, 1/m
    "end_clearance": None,          # min distance of the centre to every waypoint (m); None = safety radius
    "heading": None,                # initial heading (rad); None = uniform in [-pi, pi)
    "speed": 1.67,                  # m/s
}


def _draw(rng, p: dict, name: str, meta: dict) -> Scenario:
    notes: list[str] = []
    W = random_route(rng, p, notes)
    kappa = draw_kappa(rng, p["kappa_set"])
    obstacles, strata = place_obstacles(rng, W, p, 1, kappa, None, notes)
    return Scenario(W, obstacles, kappa, name=name, speed=p["speed"],
                    meta={**meta, **strata, "relaxed": relaxed(notes)})


FAMILY = Family("single", 1, "random 2-5 waypoint route, one obstacle on a leg", draw=_draw, defaults=DEFAULTS)
