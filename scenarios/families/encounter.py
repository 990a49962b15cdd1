"""Family ``encounter``: scenarios the modelled vehicle can fly, for the sonar encounter (issue 16).

Everything scales with the vehicle's tightest steady turn R_min = U / (K delta_max) (m; the REMUS-100-class
parameter set of ``benchmark.sim.vehicle`` by default, 15.2 m): the curvature bound is
kappa_max = 1 / (kappa_factor R_min) (default factor 1.25: 80 % of the vehicle's steady-turn curvature, so
a path that uses its curvature budget leaves rudder for the autopilot), every leg is at least 8 R_min long,
the speed is the vehicle's U.

A route of 2-5 waypoints (legs ``leg_factor`` R_min long, deflections ``turn_deg`` of random sign, drawn
again while legs cross) and ONE obstacle of physical radius ``radius`` (m, uniform) and safety ``margin``
(m) on one of its legs, lateral offset uniform in (-R_s, R_s) (R_s = radius + margin: the route crosses the
safety circle), along-track at least R_s + ``lead_factor``/kappa_max from both ends of its leg (the leg is
lengthened when it is too short for that, and the ``relaxed`` label says so), at least R_s +
lead_factor/kappa_max from every other leg, and with its physical circle at least ``approach`` m from the
first waypoint (so the vehicle starts out of sonar range for every range up to that). Family
``encounter-survey`` (module ``encounter_survey``) uses the same rules on lawnmower lanes.

Meta labels: ``vehicle``, ``min_turn_radius`` (m), ``kappa_factor``, per first obstacle ``obstacle_leg``,
``radius`` (m), ``offset_ratio`` (|offset| / R_s), ``along`` (m from its leg's start), ``start_range`` (m from
the first waypoint to its physical circle), and the shared strata labels (``_common.strata``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..model import Obstacle, Scenario, ScenarioError
from ._common import draw, legs_cross, relaxed, strata
from ._registry import Family

__all__ = ["DEFAULTS", "FAMILY", "vehicle_scale", "point_segment_distance", "place_on_leg"]

DEFAULTS = {
    "vehicle": "remus100",          # parameter set of benchmark.sim.vehicle (R_min and U come from it)
    "kappa_factor": 1.25,           # kappa_max = 1 / (kappa_factor R_min)
    "n_waypoints": (2, 5),          # inclusive
    "leg_factor": (8.0, 16.0),      # leg lengths in R_min
    "turn_deg": (15.0, 90.0),       # |deflection| at each interior waypoint, degrees, sign random
    "radius": (3.0, 30.0),          # obstacle physical radius, m
    "margin": 4.0,                  # safety margin, m
    "lead_factor": 3.0,             # room round the safety circle along its leg and to other legs, in 1/kappa_max
    "approach": 120.0,              # m, least distance from the first waypoint to the physical circle
    "heading": None,                # initial heading (rad); None = uniform in [-pi, pi)
}


def vehicle_scale(p: dict[str, Any]) -> tuple[float, float, float, str]:
    """(R_min (m), kappa_max (1/m), speed (m/s), vehicle name) from the family parameters."""
    from benchmark.sim.vehicle import VehicleError, get_vehicle

    try:
        v = get_vehicle(p["vehicle"])
    except VehicleError as exc:
        raise ScenarioError(str(exc)) from None
    f = p["kappa_factor"]
    if isinstance(f, bool) or not isinstance(f, (int, float)) or not (math.isfinite(f) and f >= 1.0):
        raise ScenarioError(f"kappa_factor must be a number >= 1 (kappa_max = 1/(factor R_min)), got {f!r}")
    return v.min_turn_radius, 1.0 / (float(f) * v.min_turn_radius), v.U, v.name


def point_segment_distance(c: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Distance (m) from point c to segment a-b."""
    e = b - a
    L2 = float(e @ e)
    t = 0.0 if L2 == 0 else min(max(float((c - a) @ e) / L2, 0.0), 1.0)
    return float(np.hypot(*(a + t * e - c)))


def place_on_leg(rng: np.random.Generator, W: np.ndarray, leg: int, radius: float, margin: float, room: float,
                 approach: float, others: list[Obstacle], gap: float, tries: int = 200):
    """A centre on leg ``leg`` of ``W`` (along-track >= R_s + room from both ends, lateral offset uniform in
    (-R_s, R_s)), >= R_s + room from every other leg, its physical circle >= ``approach`` m from W[0] and its
    safety circle >= ``gap`` m from those of ``others``; (centre, along, offset) or None after ``tries``."""
    a, b = W[leg], W[leg + 1]
    L = float(np.hypot(*(b - a)))
    u = (b - a) / L
    n = np.array([-u[1], u[0]])
    Rs = radius + margin
    lo, hi = Rs + room, L - Rs - room
    if hi < lo:
        return None
    for _ in range(tries):
        t = float(rng.uniform(lo, hi))
        off = float(rng.uniform(-Rs, Rs))
        c = a + t * u + off * n
        if float(np.hypot(*(c - W[0]))) - radius < approach:
            continue
        if any(point_segment_distance(c, W[j], W[j + 1]) < Rs + room for j in range(len(W) - 1) if j != leg):
            continue
        if any(float(np.hypot(*(c - o.center))) < Rs + o.safety_radius + gap for o in others):
            continue
        return c, t, off
    return None


def _route(rng: np.random.Generator, p: dict, R_min: float, leg: int, n: int, need: float) -> np.ndarray:
    """n waypoints from the origin; leg ``leg`` at least ``need`` m long."""
    heading = float(rng.uniform(-math.pi, math.pi)) if p["heading"] is None else float(p["heading"])
    pts = [np.zeros(2)]
    for k in range(n - 1):
        if k > 0:
            heading += math.radians(draw(rng, p["turn_deg"])) * (1.0 if rng.random() < 0.5 else -1.0)
        L = draw(rng, p["leg_factor"]) * R_min
        if k == leg:
            L = max(L, need)
        pts.append(pts[-1] + L * np.array([math.cos(heading), math.sin(heading)]))
    return np.array(pts)


def _draw(rng, p: dict, name: str, meta: dict) -> Scenario:
    R_min, kappa, speed, vname = vehicle_scale(p)
    n = draw(rng, p["n_waypoints"], integer=True)
    if n < 2:
        raise ScenarioError(f"n_waypoints must be >= 2, got {n}")
    radius, margin = draw(rng, p["radius"]), float(p["margin"])
    if radius <= 0 or margin < 0:
        raise ScenarioError(f"radius must be > 0 m and margin >= 0 m, got {radius}, {margin}")
    Rs, room = radius + margin, float(p["lead_factor"]) / kappa
    leg = int(rng.integers(n - 1))
    # the obstacle leg must hold the circle with its room at both ends (and the approach on the first leg)
    first = max(float(p["approach"]) + radius, Rs + room) if leg == 0 else Rs + room
    need = first + Rs + room + R_min  # R_min of slack, so the along-track position is still drawn
    notes: list[str] = []
    draws = 0
    while True:
        draws += 1
        if draws > 100:
            raise ScenarioError(f"{name}: no route of the encounter family holds its obstacle (100 draws); "
                                f"relax lead_factor, approach or radius")
        W = _route(rng, p, R_min, leg, n, need)
        placed = None if legs_cross(W) else place_on_leg(rng, W, leg, radius, margin, room,
                                                          float(p["approach"]), [], 0.0)
        if placed is not None:
            break
    if draws > 1:
        notes.append(f"route drawn {draws} times")
    c, t, off = placed
    L = float(np.hypot(*(W[leg + 1] - W[leg])))
    labels = {"vehicle": vname, "min_turn_radius": R_min, "kappa_factor": float(p["kappa_factor"]),
              "obstacle_leg": leg, "radius": radius, "along": t, "start_range": float(np.hypot(*c)) - radius,
              **strata(t, off, L, Rs, kappa)}
    return Scenario(W, [Obstacle(c, radius, margin)], kappa, name=name, speed=speed,
                    meta={**meta, **labels, "relaxed": relaxed(notes)})


FAMILY = Family("encounter", 16, "vehicle-flyable 2-5 waypoint route, one obstacle (radius 3-30 m) on a leg",
                draw=_draw, defaults=DEFAULTS, default_n=20, kind="encounter")
