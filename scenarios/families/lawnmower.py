"""Family ``lawnmower``: a survey pattern of 3-6 lanes with an obstacle on a lane (not on a transit)."""

from __future__ import annotations

from ..model import Obstacle, Scenario
from ._common import draw, draw_kappa, lawnmower_route, obstacle_on_leg, relaxed, strata
from ._registry import Family

DEFAULTS = {
    "n_lanes": (3, 6),              # inclusive
    "lane_length": (60.0, 150.0),   # m
    "lane_spacing": (10.0, 40.0),   # m, the transit legs between lanes
    "n_obstacles": 1,               # obstacles placed on random lanes like in ``single``
    "radius": 5.0,
    "margin": 1.0,
    "kappa_set": (0.5, 1.0),
    "end_clearance": None,
    "heading": None,
    "speed": 1.67,
}


def _draw(rng, p: dict, name: str, meta: dict) -> Scenario:
    W = lawnmower_route(rng, p)
    kappa = draw_kappa(rng, p["kappa_set"])
    count = draw(rng, p["n_obstacles"], integer=True)
    # obstacles go on the lanes (even legs), not on the short transits
    lanes = W.reshape(-1, 2, 2)
    obstacles, labels, notes = [], {}, []
    R = float(p["radius"]) + float(p["margin"])
    clearance = R if p["end_clearance"] is None else float(p["end_clearance"])
    for k in range(count):
        lane = int(rng.integers(len(lanes)))
        c, t, off, L = obstacle_on_leg(rng, lanes[lane], 0, R, clearance, notes)
        obstacles.append(Obstacle(c, p["radius"], p["margin"]))
        if k == 0:
            labels = {"obstacle_leg": 2 * lane, **strata(t, off, L, R, kappa)}
    return Scenario(W, obstacles, kappa, name=name, speed=p["speed"],
                    meta={**meta, **labels, "relaxed": relaxed(notes)})


FAMILY = Family("lawnmower", 2, "survey lanes (3-6) with an obstacle on a lane", draw=_draw, defaults=DEFAULTS)
