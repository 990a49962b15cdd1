"""Seeded scenario families for the benchmark: ``paper``, ``single``, ``lawnmower``, ``multi``, ``degenerate``.

Every random scenario carries its own seed, derived from the base seed, the family and its index through
``np.random.SeedSequence([base_seed, FAMILY_ID[family], index])``, so any one can be rebuilt alone:

    make_scenario("single", seed=7, index=123)           # the same scenario as generate("single", 200, 7)[123]

Frame and units: metres, headings in radians CCW from +x, curvature in 1/m. Every family parameter can be
overridden (``make_scenario(..., leg_length=(60, 80), kappa_set=(0.25,))``); unknown names raise
``ScenarioError`` listing the allowed ones.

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
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from .cases import case_names, load_case
from .model import Obstacle, Scenario, ScenarioError

__all__ = ["FAMILIES", "FAMILY_ID", "DEFAULTS", "STRATA_BINS", "make_scenario", "generate", "family_size",
           "degenerate_names", "scenario_seed"]

FAMILIES: tuple[str, ...] = ("paper", "single", "lawnmower", "multi", "degenerate")
#: stable integer of each family in the seed sequence (never renumber: it would change every scenario)
FAMILY_ID: dict[str, int] = {"paper": 0, "single": 1, "lawnmower": 2, "multi": 3, "degenerate": 4}

#: default parameters of the random families; ranges are (low, high) drawn uniformly
DEFAULTS: dict[str, dict[str, Any]] = {
    "single": {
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
    },
    "lawnmower": {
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
    },
    "multi": {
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
    },
}


def scenario_seed(family: str, seed: int, index: int) -> int:
    """The (63-bit) seed of scenario ``index`` of ``family`` under base ``seed``."""
    _check_family(family)
    ss = np.random.SeedSequence([int(seed), FAMILY_ID[family], int(index)])
    return int(ss.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))  # 63 bits: fits an int64 column


def _check_family(family: str) -> None:
    if family not in FAMILY_ID:
        raise ScenarioError(f"unknown scenario family {family!r}; allowed: {list(FAMILIES)}")


def _params(family: str, overrides: Mapping[str, Any]) -> dict[str, Any]:
    p = dict(DEFAULTS[family])
    unknown = set(overrides) - set(p)
    if unknown:
        raise ScenarioError(f"family {family!r} has no parameter(s) {sorted(unknown)}; allowed: {sorted(p)}")
    p.update(overrides)
    return p


def _draw(rng: np.random.Generator, spec, integer: bool = False):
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


def _kappa(rng: np.random.Generator, kappa_set) -> float:
    ks = [float(k) for k in np.atleast_1d(kappa_set)]
    if not ks or any(not (math.isfinite(k) and k > 0) for k in ks):
        raise ScenarioError(f"kappa_set must hold numbers > 0 (1/m), got {kappa_set!r}")
    return ks[int(rng.integers(len(ks)))]


def _legs_cross(W: np.ndarray) -> bool:
    """Whether two non-adjacent legs of the route cross or touch (orientation tests, exact signs)."""
    def orient(a, b, c):
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    for i in range(len(W) - 1):
        for j in range(i + 2, len(W) - 1):
            p1, p2, p3, p4 = W[i], W[i + 1], W[j], W[j + 1]
            if (orient(p3, p4, p1) * orient(p3, p4, p2) <= 0) and (orient(p1, p2, p3) * orient(p1, p2, p4) <= 0):
                return True
    return False


def _route(rng: np.random.Generator, p: dict, notes: list[str]) -> np.ndarray:
    """A random polyline: legs in ``leg_length``, deflections in ``turn_deg`` with random sign; drawn
    again (up to 100 times) while two legs cross, unless ``allow_crossing``. If every draw crosses, the
    last one is kept and ``notes`` says so (it ends up in ``meta["relaxed"]``)."""
    for _ in range(100):
        W = _route_once(rng, p)
        if p["allow_crossing"] or not _legs_cross(W):
            return W
    notes.append("route legs cross (100 draws)")
    return W


def _route_once(rng: np.random.Generator, p: dict) -> np.ndarray:
    n = _draw(rng, p["n_waypoints"], integer=True)
    if n < 2:
        raise ScenarioError(f"n_waypoints must be >= 2, got {n}")
    heading = float(rng.uniform(-math.pi, math.pi)) if p["heading"] is None else float(p["heading"])
    pts = [np.zeros(2)]
    for k in range(n - 1):
        if k > 0:
            turn = math.radians(_draw(rng, p["turn_deg"])) * (1.0 if rng.random() < 0.5 else -1.0)
            heading += turn
        L = _draw(rng, p["leg_length"])
        pts.append(pts[-1] + L * np.array([math.cos(heading), math.sin(heading)]))
    return np.array(pts)


def _lawnmower_route(rng: np.random.Generator, p: dict) -> np.ndarray:
    lanes = _draw(rng, p["n_lanes"], integer=True)
    if lanes < 1:
        raise ScenarioError(f"n_lanes must be >= 1, got {lanes}")
    L = _draw(rng, p["lane_length"])
    sp = _draw(rng, p["lane_spacing"])
    side = 1.0 if rng.random() < 0.5 else -1.0
    pts = []
    for k in range(lanes):
        y = side * k * sp
        xs = (0.0, L) if k % 2 == 0 else (L, 0.0)
        pts += [(xs[0], y), (xs[1], y)]
    heading = float(rng.uniform(-math.pi, math.pi)) if p["heading"] is None else float(p["heading"])
    c, s = math.cos(heading), math.sin(heading)
    return np.array(pts) @ np.array([[c, s], [-s, c]])


def _obstacle_on_leg(rng: np.random.Generator, W: np.ndarray, leg: int, R: float, clearance: float,
                     notes: list[str]):
    """Centre on leg ``leg`` at a uniform along-track position, lateral offset uniform in (-R, R); the
    centre keeps ``clearance`` from every waypoint (rejection, then the leg's middle as a fallback)."""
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


def _strata(t: float, off: float, L: float, R: float, kappa: float) -> dict[str, Any]:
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


def _place(rng, W, p, count: int, kappa: float, min_gap: float | None, notes: list[str]):
    R = float(p["radius"]) + float(p["margin"])
    clearance = R if p["end_clearance"] is None else float(p["end_clearance"])
    obstacles, strata = [], None
    legs = len(W) - 1
    for k in range(count):
        for _ in range(100):
            leg = int(rng.integers(legs))
            attempt: list[str] = []  # only the kept draw's fallbacks are reported
            c, t, off, L = _obstacle_on_leg(rng, W, leg, R, clearance, attempt)
            if min_gap is None or all(np.hypot(*(c - o.center)) >= R + o.safety_radius + min_gap
                                      for o in obstacles):
                break
        else:
            attempt.append(f"obstacle {k} closer than min_gap to another (100 draws)")
        notes += attempt
        obstacles.append(Obstacle(c, p["radius"], p["margin"]))
        if k == 0:
            strata = {"obstacle_leg": leg, **_strata(t, off, L, R, kappa)}
    return obstacles, strata or {}


def _single(rng, p, name, meta):
    notes: list[str] = []
    W = _route(rng, p, notes)
    kappa = _kappa(rng, p["kappa_set"])
    obstacles, strata = _place(rng, W, p, 1, kappa, None, notes)
    return Scenario(W, obstacles, kappa, name=name, speed=p["speed"],
                    meta={**meta, **strata, "relaxed": "; ".join(notes)})


def _lawnmower(rng, p, name, meta):
    W = _lawnmower_route(rng, p)
    kappa = _kappa(rng, p["kappa_set"])
    count = _draw(rng, p["n_obstacles"], integer=True)
    # obstacles go on the lanes (even legs), not on the short transits
    lanes = W.reshape(-1, 2, 2)
    obstacles, strata, notes = [], {}, []
    R = float(p["radius"]) + float(p["margin"])
    clearance = R if p["end_clearance"] is None else float(p["end_clearance"])
    for k in range(count):
        lane = int(rng.integers(len(lanes)))
        c, t, off, L = _obstacle_on_leg(rng, lanes[lane], 0, R, clearance, notes)
        obstacles.append(Obstacle(c, p["radius"], p["margin"]))
        if k == 0:
            strata = {"obstacle_leg": 2 * lane, **_strata(t, off, L, R, kappa)}
    return Scenario(W, obstacles, kappa, name=name, speed=p["speed"],
                    meta={**meta, **strata, "relaxed": "; ".join(notes)})


def _multi(rng, p, name, meta):
    notes: list[str] = []
    W = _route(rng, p, notes)
    kappa = _kappa(rng, p["kappa_set"])
    count = _draw(rng, p["n_obstacles"], integer=True)
    obstacles, strata = _place(rng, W, p, count, kappa, float(p["min_gap"]), notes)
    return Scenario(W, obstacles, kappa, name=name, speed=p["speed"],
                    meta={**meta, **strata, "relaxed": "; ".join(notes)})


_BUILDERS: dict[str, Callable] = {"single": _single, "lawnmower": _lawnmower, "multi": _multi}


# -- the degenerate family ------------------------------------------------------------------------------------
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


def _degenerate(index: int, name: str | None = None) -> Scenario:
    names = degenerate_names()
    if name is None:
        if not 0 <= index < len(names):
            raise ScenarioError(f"degenerate index must be in [0, {len(names)}), got {index}")
        name = names[index]
    if name not in _DEGENERATE:
        raise ScenarioError(f"no degenerate scenario {name!r}; available: {names}")
    W, obs, k, what = _DEGENERATE[name]
    meta = {"family": "degenerate", "index": names.index(name), "what": what}
    return Scenario(W, obs, k, name=name, meta=meta)


def family_size(family: str) -> int | None:
    """Number of scenarios in a fixed family (``paper``, ``degenerate``), None for the random ones."""
    _check_family(family)
    if family == "paper":
        return len(case_names())
    if family == "degenerate":
        return len(_DEGENERATE)
    return None


def make_scenario(family: str, seed: int = 0, index: int = 0, **overrides) -> Scenario:
    """Scenario ``index`` of ``family`` under base ``seed`` (the fixed families ignore ``seed``).

    ``overrides`` replace the family's DEFAULTS (random families only). The result's ``meta`` holds
    ``family``, ``base_seed``, ``index``, ``scenario_seed`` and the strata labels.
    """
    _check_family(family)
    index = int(index)
    if index < 0:
        raise ScenarioError(f"scenario index must be >= 0, got {index}")
    if family == "paper":
        if overrides:
            raise ScenarioError("the paper family takes no parameters")
        names = case_names()
        if index >= len(names):
            raise ScenarioError(f"paper index must be in [0, {len(names)}), got {index}")
        sc = load_case(names[index])
        return sc.with_(meta={**sc.meta, "index": index})
    if family == "degenerate":
        if overrides:
            raise ScenarioError("the degenerate family takes no parameters")
        return _degenerate(index)
    p = _params(family, overrides)
    s = scenario_seed(family, seed, index)
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), FAMILY_ID[family], index]))
    meta = {"family": family, "base_seed": int(seed), "index": index, "scenario_seed": s}
    return _BUILDERS[family](rng, p, f"{family}-{index:05d}", meta)


def generate(family: str, n: int | None = None, seed: int = 0, **overrides) -> list[Scenario]:
    """Scenarios 0..n-1 of ``family`` (all of a fixed family when ``n`` is None)."""
    size = family_size(family)
    if n is None:
        if size is None:
            raise ScenarioError(f"family {family!r} is random: give the number of scenarios n")
        n = size
    if size is not None:
        n = min(int(n), size)
    return [make_scenario(family, seed, i, **overrides) for i in range(int(n))]
