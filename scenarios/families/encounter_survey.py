"""Family ``encounter-survey``: a lawnmower survey the modelled vehicle can fly, with 1-3 unmapped obstacles.

Scaled to the vehicle as the ``encounter`` family (module ``encounter``): kappa_max = 1/(kappa_factor R_min),
the vehicle's speed. ``n_lanes`` lanes of ``lane_factor`` R_min, joined by transits of ``spacing_factor``
R_min (both >= 8 R_min: a 90-degree G2CBS corner at this kappa_max takes 1.99 R_min of each leg), rotated to
a random heading. ``n_obstacles`` obstacles, each on a random lane (never on a transit) by the encounter
family's rules (along-track room R_s + lead_factor/kappa_max at both lane ends, as far from every other leg,
physical circle >= ``approach`` m from the first waypoint), their safety circles at least
``min_gap_factor``/kappa_max apart. Labels of the first obstacle as in ``encounter``, plus ``n_obstacles``.
"""

from __future__ import annotations

from ..model import Obstacle, Scenario, ScenarioError
from ._common import draw, lawnmower_route, relaxed, strata
from ._registry import Family
from .encounter import place_on_leg, vehicle_scale

__all__ = ["DEFAULTS", "FAMILY"]

DEFAULTS = {
    "vehicle": "remus100",
    "kappa_factor": 1.25,
    "n_lanes": (3, 5),              # inclusive
    "lane_factor": (16.0, 32.0),    # lane length in R_min
    "spacing_factor": (8.0, 12.0),  # lane spacing (the transit legs) in R_min
    "n_obstacles": (1, 3),          # inclusive
    "radius": (3.0, 30.0),          # m, each obstacle's own draw
    "margin": 4.0,                  # m
    "lead_factor": 3.0,             # in 1/kappa_max
    "min_gap_factor": 1.0,          # least gap between safety circles, in 1/kappa_max
    "approach": 120.0,              # m
    "heading": None,
}


def _draw(rng, p: dict, name: str, meta: dict) -> Scenario:
    R_min, kappa, speed, vname = vehicle_scale(p)
    route = {"n_lanes": p["n_lanes"], "lane_length": draw(rng, p["lane_factor"]) * R_min,
             "lane_spacing": draw(rng, p["spacing_factor"]) * R_min, "heading": p["heading"]}
    W = lawnmower_route(rng, route)
    count = draw(rng, p["n_obstacles"], integer=True)
    if count < 1:
        raise ScenarioError(f"n_obstacles must be >= 1, got {count}")
    margin, room, gap = float(p["margin"]), float(p["lead_factor"]) / kappa, float(p["min_gap_factor"]) / kappa
    lanes = len(W) // 2  # two waypoints per lane
    obstacles: list[Obstacle] = []
    labels: dict = {}
    notes: list[str] = []
    for k in range(count):
        for _ in range(100):
            lane = int(rng.integers(lanes))
            radius = draw(rng, p["radius"])
            placed = place_on_leg(rng, W, 2 * lane, radius, margin, room, float(p["approach"]), obstacles, gap,
                                  tries=20)
            if placed is not None:
                break
        else:
            notes.append(f"obstacle {k} found no place on any lane (100 draws): {k} obstacles")
            break
        c, t, off = placed
        obstacles.append(Obstacle(c, radius, margin))
        if k == 0:
            L = route["lane_length"]
            labels = {"obstacle_leg": 2 * lane, "radius": radius, "along": t,
                      "start_range": float(((c - W[0]) ** 2).sum() ** 0.5) - radius,
                      **strata(t, off, L, radius + margin, kappa)}
    if not obstacles:
        raise ScenarioError(f"{name}: no obstacle fits on the survey's lanes; relax lead_factor, approach or radius")
    return Scenario(W, obstacles, kappa, name=name, speed=speed,
                    meta={**meta, "vehicle": vname, "min_turn_radius": R_min, "kappa_factor": float(p["kappa_factor"]),
                          "n_obstacles": len(obstacles), **labels, "relaxed": relaxed(notes)})


FAMILY = Family("encounter-survey", 17, "vehicle-flyable lawnmower survey with 1-3 obstacles on its lanes",
                draw=_draw, defaults=DEFAULTS, default_n=10, kind="encounter")
