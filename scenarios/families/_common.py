"""Drawing helpers shared by the random families: routes, obstacle placement, strata labels.

Frame and units: metres, headings in radians CCW from +x, curvature in 1/m. Ranges are (low, high) drawn
uniformly (inclusive for integers); a scalar is a fixed value.

Strata labels (in ``scenario.meta``) for obstacle scenarios, measured on the obstacle's own leg:

* ``offset_ratio``: |lateral offset of the centre from the leg| / safety radius, in [0, 1);
* ``end_distance``: along-track distance (m) from the centre's foot point to the nearer end of the leg,
  and ``end_ratio`` the same over the safety radius;
* ``kappa_rs``: kappa_max x safety radius (dimensionless: how tight the vehicle turns relative to the
  circle it must go round);
* ``stratum_offset`` / ``stratum_end`` / ``stratum_kr``: the bins of these three as strings.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..model import Obstacle, ScenarioError

__all__ = ["STRATA_BINS", "draw", "draw_kappa", "legs_cross", "random_route", "lawnmower_route",
           "obstacle_on_leg", "strata", "place_obstacles", "relaxed"]


def draw(rng: np.random.Generator, spec, integer: bool = False):
    """A value from a (low, high) range (uniform; inclusive for integers) or a fixed scalar."""
    if isinstance(spec, (tuple, list)):
        if len(spec) != 2:
            raise ScenarioError(f"a range must be (low, high), got {spec!r}")
        lo, hi = spec
        if hi < lo:
            raise ScenarioError(f"a range needs low <= high, got {spec!r}")
        if integer:
            return int(rng.integers(int(lo), int(hi) + 1))
        return float(rng.uniform(lo, hi))
    return int(spec) if integer else float(spec)


def draw_kappa(rng: np.random.Generator, kappa_set) -> float:
    """kappa_max (1/m) drawn uniformly from the set ``kappa_set``."""
    ks = [float(k) for k in np.atleast_1d(kappa_set)]
    if not ks or any(not (math.isfinite(k) and k > 0) for k in ks):
        raise ScenarioError(f"kappa_set must hold numbers > 0 (1/m), got {kappa_set!r}")
    return ks[int(rng.integers(len(ks)))]


def legs_cross(W: np.ndarray) -> bool:
    """Whether two non-adjacent legs of the route cross or touch (orientation tests, exact signs)."""
    def orient(a, b, c):
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    for i in range(len(W) - 1):
        for j in range(i + 2, len(W) - 1):
            p1, p2, p3, p4 = W[i], W[i + 1], W[j], W[j + 1]
            if (orient(p3, p4, p1) * orient(p3, p4, p2) <= 0) and (orient(p1, p2, p3) * orient(p1, p2, p4) <= 0):
                return True
    return False


def random_route(rng: np.random.Generator, p: dict, notes: list[str]) -> np.ndarray:
    """A random polyline: legs in ``leg_length``, deflections in ``turn_deg`` with random sign; drawn
    again (up to 100 times) while two legs cross, unless ``allow_crossing``. If every draw crosses, the
    last one is kept and ``notes`` says so (it ends up in ``meta["relaxed"]``)."""
    for _ in range(100):
        W = _route_once(rng, p)
        if p["allow_crossing"] or not legs_cross(W):
            return W
    notes.append("route legs cross (100 draws)")
    return W


def _route_once(rng: np.random.Generator, p: dict) -> np.ndarray:
    n = draw(rng, p["n_waypoints"], integer=True)
    if n < 2:
        raise ScenarioError(f"n_waypoints must be >= 2, got {n}")
    heading = float(rng.uniform(-math.pi, math.pi)) if p["heading"] is None else float(p["heading"])
    pts = [np.zeros(2)]
    for k in range(n - 1):
        if k > 0:
            turn = math.radians(draw(rng, p["turn_deg"])) * (1.0 if rng.random() < 0.5 else -1.0)
            heading += turn
        L = draw(rng, p["leg_length"])
        pts.append(pts[-1] + L * np.array([math.cos(heading), math.sin(heading)]))
    return np.array(pts)


def lawnmower_route(rng: np.random.Generator, p: dict) -> np.ndarray:
    """Survey lanes of length ``lane_length`` joined by transits of ``lane_spacing``, rotated to a random
    (or the given) heading: 2 waypoints per lane."""
    lanes = draw(rng, p["n_lanes"], integer=True)
    if lanes < 1:
        raise ScenarioError(f"n_lanes must be >= 1, got {lanes}")
    L = draw(rng, p["lane_length"])
    sp = draw(rng, p["lane_spacing"])
    side = 1.0 if rng.random() < 0.5 else -1.0
    pts = []
    for k in range(lanes):
        y = side * k * sp
        xs = (0.0, L) if k % 2 == 0 else (L, 0.0)
        pts += [(xs[0], y), (xs[1], y)]
    heading = float(rng.uniform(-math.pi, math.pi)) if p["heading"] is None else float(p["heading"])
    c, s = math.cos(heading), math.sin(heading)
    return np.array(pts) @ np.array([[c, s], [-s, c]])


def obstacle_on_leg(rng: np.random.Generator, W: np.ndarray, leg: int, R: float, clearance: float,
                    notes: list[str]):
    """Centre on leg ``leg`` at a uniform along-track position, lateral offset uniform in (-R, R); the
    centre keeps ``clearance`` from every waypoint (rejection, then the leg's middle as a fallback).
    Returns (centre, along-track t (m), lateral offset (m), leg length (m))."""
    a, b = W[leg], W[leg + 1]
    L = float(np.hypot(*(b - a)))
    u = (b - a) / L
    n = np.array([-u[1], u[0]])
    for _ in range(200):
        t = float(rng.uniform(0.0, L))
        off = float(rng.uniform(-R, R))
        c = a + t * u + off * n
        if np.min(np.hypot(*(W - c).T)) >= clearance:
            return c, t, off, L
    notes.append(f"obstacle centred mid-leg: no position {clearance:g} m clear of the waypoints (200 draws)")
    t, off = 0.5 * L, 0.0
    return a + t * u, t, off, L


def _bin(x: float, edges: tuple[float, ...], labels: tuple[str, ...]) -> str:
    for e, lab in zip(edges, labels, strict=False):
        if x < e:
            return lab
    return labels[-1]


#: the strata bins, in order: name -> (upper edges, labels)
STRATA_BINS: dict[str, tuple[tuple[float, ...], tuple[str, ...]]] = {
    "offset": ((1 / 3, 2 / 3), ("[0,1/3)", "[1/3,2/3)", "[2/3,1)")),
    "end": ((2.0, 4.0), ("<2R", "[2R,4R)", ">=4R")),
    "kr": ((2.0, 4.0, 8.0), ("<2", "[2,4)", "[4,8)", ">=8")),
}


def strata(t: float, off: float, L: float, R: float, kappa: float) -> dict[str, Any]:
    """The strata labels of an obstacle at along-track ``t`` and lateral offset ``off`` (m) on a leg of
    length ``L`` (m), safety radius ``R`` (m), for kappa_max ``kappa`` (1/m)."""
    end = min(t, L - t)
    off_r = abs(off) / R
    return {
        "offset_ratio": off_r,
        "end_distance": end,
        "end_ratio": end / R,
        "kappa_rs": kappa * R,
        "stratum_offset": _bin(off_r, *STRATA_BINS["offset"]),
        "stratum_end": _bin(end / R, *STRATA_BINS["end"]),
        "stratum_kr": _bin(kappa * R, *STRATA_BINS["kr"]),
    }


def place_obstacles(rng, W, p, count: int, kappa: float, min_gap: float | None, notes: list[str]):
    """``count`` obstacles on random legs of route ``W`` (see ``obstacle_on_leg``); with ``min_gap`` (m),
    safety circles keep that gap from each other (100 draws each). Returns (obstacles, strata of the
    first)."""
    R = float(p["radius"]) + float(p["margin"])
    clearance = R if p["end_clearance"] is None else float(p["end_clearance"])
    obstacles, first = [], None
    legs = len(W) - 1
    for k in range(count):
        for _ in range(100):
            leg = int(rng.integers(legs))
            attempt: list[str] = []  # only the kept draw's fallbacks are reported
            c, t, off, L = obstacle_on_leg(rng, W, leg, R, clearance, attempt)
            if min_gap is None or all(np.hypot(*(c - o.center)) >= R + o.safety_radius + min_gap
                                      for o in obstacles):
                break
        else:
            attempt.append(f"obstacle {k} closer than min_gap to another (100 draws)")
        notes += attempt
        obstacles.append(Obstacle(c, p["radius"], p["margin"]))
        if k == 0:
            first = {"obstacle_leg": leg, **strata(t, off, L, R, kappa)}
    return obstacles, first or {}


def relaxed(notes: list[str]) -> str:
    """The ``meta["relaxed"]`` label: every constraint a draw had to relax, '' when none."""
    return "; ".join(notes)
