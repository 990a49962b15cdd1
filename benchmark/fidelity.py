"""Route fidelity: the one criterion by which every method's path is judged to follow its route.

Frame and units: the scenario's planar frame, metres, radians, curvature in 1/m. Notation: route waypoints
W_0..W_{N-1}, kappa = the scenario's kappa_max, safety circles (c_j, R_j) with R_j = radius + margin.

* A waypoint W_i is *near an obstacle* when |W_i - c_j| <= R_j + 3/kappa for some j: a detour may replace it.
  The first and last waypoints are held by the end-pose checks of the harness instead. Every other (interior,
  not near) waypoint is *checked*.
* Tolerance of a checked W_i: ``tol_i = cut(gamma_i, kappa) + w + FLOOR``: ``gamma_i`` is the route's
  deflection at W_i, ``cut`` the exact distance from the corner point to the G2CBS curve with the minimum d
  of eq. (19) (the joint of the two spirals lies on the bisector; about 0.5089 tan^2(gamma/2)/kappa), ``w``
  the corridor half-width (by default the scenario's largest safety radius, 1/kappa without obstacles) and
  ``FLOOR`` = 1e-6 m, an absolute slack that keeps a path lying exactly on the tolerance from failing on
  round-off. A U-turn (gamma within 1e-9 rad of pi) has no finite G2CBS corner: its tolerance is infinite.
* ``max_waypoint_miss``: the largest exact distance (minimised over the continuous path) from a checked
  waypoint to the path (0 when none is checked); ``waypoint_miss_excess``: the largest dist_i - tol_i
  (-inf when none is checked); ``waypoints_in_order``: the path passes the checked waypoints within their
  tolerances in route order (arc lengths s_1 <= s_2 <= ..., each s_i the earliest passage of W_i after
  s_{i-1}, to 2 x ``step`` of arc length); ``route_following``: both (every checked waypoint within its
  tolerance, in order). Order matters where tolerance discs overlap: on a survey whose lane spacing is
  below twice the tolerance, a path walking one column of lane ends and then the other passes every
  waypoint but not in order.
* ``route_departure_length``: length of route polyline outside the avoidance windows (route points within
  R_j + 3/kappa of some centre c_j) whose distance to the path exceeds w. Reported, never deciding validity.
  The route is sampled every ``step`` m (default 0.05 m) and each sample's distance to the path decided
  exactly where a sampled estimate leaves it in doubt (``route_departure_length``).

Rationale: the G2CBS corner is the tightest corner this benchmark's analytic method flies, so its cut is
the least a method must be allowed at a corner; the corridor ``w`` is the lateral freedom a survey grants.
A path that skips a survey lane misses the lane-end waypoints by the lane spacing and fails.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from methods.g2cbs import GAMMA_STRAIGHT, deflection
from methods.g2cbs.equations import corner_cut as g2cbs_corner_cut
from methods.geometry import Bezier, Path
from scenarios import Scenario

__all__ = ["FLOOR", "NEAR_TURNS", "FIDELITY_COLUMNS", "FidelityError", "RouteCriterion", "corner_cut",
           "corridor_width", "route_criterion", "waypoint_distances", "fidelity_metrics", "waypoints_in_order",
           "route_departure_length", "avoidance_windows", "PathSamples"]

#: absolute slack (m) added to every waypoint tolerance
FLOOR = 1e-6
#: a waypoint is near obstacle j when within R_j + NEAR_TURNS / kappa of its centre (m)
NEAR_TURNS = 3.0
#: the columns ``fidelity_metrics`` returns, with their units
FIDELITY_COLUMNS: dict[str, str] = {"max_waypoint_miss": "m", "waypoint_miss_excess": "m",
                                    "waypoints_in_order": "bool", "route_following": "bool",
                                    "route_departure_length": "m"}


class FidelityError(ValueError):
    """Bad input to the route-fidelity criterion (a corridor that is not a finite number >= 0, ...)."""


def corner_cut(gamma: float, kappa_max: float) -> float:
    """Exact distance (m) from a corner of deflection ``gamma`` (rad, in [0, pi]) to its G2CBS curve with the
    minimum d of eq. (19) at ``kappa_max`` (1/m): 0 for a straight corner (gamma < 1e-9 rad), +inf for a
    U-turn (gamma > pi - 1e-9). Scales as 1/kappa_max."""
    if not (isinstance(gamma, (int, float, np.floating)) and 0.0 <= gamma <= math.pi):
        raise FidelityError(f"gamma must be a deflection in [0, pi] rad, got {gamma!r}")
    if not (isinstance(kappa_max, (int, float, np.floating)) and math.isfinite(kappa_max) and kappa_max > 0):
        raise FidelityError(f"kappa_max must be a finite number > 0 (1/m), got {kappa_max!r}")
    if gamma < GAMMA_STRAIGHT:
        return 0.0
    if gamma > math.pi - 1e-9:
        return math.inf
    return g2cbs_corner_cut(float(gamma), float(kappa_max))  # the equations' exact |B3 - W2|


def corridor_width(scenario: Scenario, corridor: float | None = None) -> float:
    """The corridor half-width w (m): ``corridor`` when given (config key ``route.corridor``), else the
    scenario's largest safety radius, 1/kappa_max without obstacles."""
    if corridor is not None:
        if isinstance(corridor, bool) or not isinstance(corridor, (int, float, np.floating)) \
                or not (math.isfinite(corridor) and corridor >= 0.0):
            raise FidelityError(f"route.corridor must be a finite number >= 0 m, got {corridor!r}")
        return float(corridor)
    if scenario.obstacles:
        return max(o.safety_radius for o in scenario.obstacles)
    return 1.0 / scenario.kappa_max


@dataclass(frozen=True)
class RouteCriterion:
    """The criterion for one scenario: ``checked`` waypoint indices (interior, not near an obstacle) with
    their ``tolerances`` (m) and deflections ``gammas`` (rad); the corridor half-width ``corridor`` (m);
    ``near`` (N,) flags of waypoints within R_j + 3/kappa of a centre; ``window_radii`` (m), R_j + 3/kappa
    per obstacle (the avoidance windows are the route points inside these circles)."""

    checked: tuple[int, ...]
    tolerances: tuple[float, ...]
    gammas: tuple[float, ...]
    corridor: float
    near: tuple[bool, ...]
    window_radii: tuple[float, ...]

    def points(self, scenario: Scenario) -> np.ndarray:
        """The checked waypoints (k, 2) (m)."""
        return scenario.waypoints[list(self.checked)] if self.checked else np.zeros((0, 2))


def route_criterion(scenario: Scenario, corridor: float | None = None) -> RouteCriterion:
    """The route-fidelity criterion of ``scenario`` (see the module docstring)."""
    if not isinstance(scenario, Scenario):
        raise FidelityError(f"route_criterion needs a Scenario, got {type(scenario).__name__}")
    w = corridor_width(scenario, corridor)
    W = scenario.waypoints
    kappa = scenario.kappa_max
    radii = tuple(o.safety_radius + NEAR_TURNS / kappa for o in scenario.obstacles)
    near = []
    for p in W:
        near.append(any(math.hypot(p[0] - o.center[0], p[1] - o.center[1]) <= r
                        for o, r in zip(scenario.obstacles, radii, strict=True)))
    checked, tols, gammas = [], [], []
    for i in range(1, len(W) - 1):
        if near[i]:
            continue
        g = deflection(W[i - 1], W[i], W[i + 1])
        checked.append(i)
        gammas.append(g)
        tols.append(corner_cut(g, kappa) + w + FLOOR)
    return RouteCriterion(tuple(checked), tuple(tols), tuple(gammas), w, tuple(near), radii)


def waypoint_distances(path: Path, scenario: Scenario, criterion: RouteCriterion | None = None) -> np.ndarray:
    """Exact minimum distance (m) from each checked waypoint to the continuous path, in ``checked`` order."""
    crit = route_criterion(scenario) if criterion is None else criterion
    return np.array([path.min_distance(scenario.waypoints[i]) for i in crit.checked], dtype=float)


def fidelity_metrics(path: Path, scenario: Scenario, corridor: float | None = None,
                     step: float = 0.05) -> dict[str, Any]:
    """The route-fidelity columns (``FIDELITY_COLUMNS``) of ``path`` planned for ``scenario``."""
    _check_step(step)
    crit = route_criterion(scenario, corridor)
    dist = waypoint_distances(path, scenario, crit)
    samples = PathSamples.of(path, step)
    if dist.size:
        excess = dist - np.array(crit.tolerances)
        miss, worst = float(np.max(dist)), float(np.max(excess))
        # written so that a NaN distance fails the criterion
        within = bool(np.all(excess <= 0.0))
        in_order = within and waypoints_in_order(path, scenario, crit, samples)
    else:
        miss, worst, in_order, within = 0.0, -math.inf, True, True
    return {"max_waypoint_miss": miss, "waypoint_miss_excess": worst, "waypoints_in_order": in_order,
            "route_following": within and in_order,
            "route_departure_length": route_departure_length(path, scenario, crit, step, samples)}


def waypoints_in_order(path: Path, scenario: Scenario, criterion: RouteCriterion,
                       samples: PathSamples) -> bool:
    """Whether ``path`` passes the checked waypoints within their tolerances in route order.

    Greedy on the earliest passage: W_i's passage is searched after W_{i-1}'s. Every point of the path lies
    within step/2 of a sample (along the path, hence in distance), so a passage within tol_i has a sample
    within tol_i + step/2 whose arc length is within step/2 of it; each such candidate, in order of arc
    length, is decided exactly on the window [s_k - step, s_k + step] (``Path.project``). The passage is
    recorded at the window's start, a lower bound of the true earliest passage, so the next search is at
    most 2 x step more permissive than an exact one, never stricter."""
    s_prev = 0.0
    step = samples.step
    for i, tol in zip(criterion.checked, criterion.tolerances, strict=True):
        if not math.isfinite(tol):
            continue  # a U-turn waypoint: any passage serves
        W = scenario.waypoints[i]
        near = samples.tree.query_ball_point(W, tol + 0.5 * step)
        for k in sorted((k for k in near if samples.s[k] >= s_prev - step), key=lambda k: samples.s[k]):
            lo, hi = max(s_prev, samples.s[k] - step), min(path.length, samples.s[k] + step)
            if hi >= lo and path.project(W, lo, hi)[1] <= tol:
                s_prev = lo
                break
        else:
            return False
    return True


def avoidance_windows(scenario: Scenario, criterion: RouteCriterion | None = None) -> list[list[tuple[float, float]]]:
    """Per route leg, the sorted, merged intervals of its own arc length (m, from the leg's start) that lie
    inside some avoidance window |p - c_j| <= R_j + 3/kappa (exact: segment-circle intersections)."""
    crit = route_criterion(scenario) if criterion is None else criterion
    W = scenario.waypoints
    out = []
    for a, b in zip(W[:-1], W[1:], strict=True):
        L = float(math.hypot(*(b - a)))
        u = (b - a) / L
        spans = []
        for o, r in zip(scenario.obstacles, crit.window_radii, strict=True):
            rel = o.center - a
            t0 = float(rel @ u)
            h2 = r * r - (float(rel @ rel) - t0 * t0)
            if h2 < 0.0:
                continue
            h = math.sqrt(h2)
            lo, hi = max(t0 - h, 0.0), min(t0 + h, L)
            if lo <= hi:
                spans.append((lo, hi))
        out.append(_merge(spans))
    return out


def _merge(spans: Sequence[tuple[float, float]]) -> list[tuple[float, float]]:
    merged: list[tuple[float, float]] = []
    for lo, hi in sorted(spans):
        if merged and lo <= merged[-1][1]:
            merged[-1] = (merged[-1][0], max(merged[-1][1], hi))
        else:
            merged.append((lo, hi))
    return merged


def _outside(L: float, spans: list[tuple[float, float]]) -> list[tuple[float, float]]:
    out, s = [], 0.0
    for lo, hi in spans:
        if lo > s:
            out.append((s, lo))
        s = max(s, hi)
    if s < L:
        out.append((s, L))
    return out


def _check_step(step) -> None:
    if isinstance(step, bool) or not (isinstance(step, (int, float)) and math.isfinite(step) and step > 0):
        raise FidelityError(f"step must be a finite number > 0 m, got {step!r}")


@dataclass(frozen=True)
class PathSamples:
    """Points of a path at most ``step`` m apart along it (both ends of every piece included), their arc
    lengths ``s`` (m) and a k-d tree over them. Béziers are sampled evenly in their parameter with enough
    points that no arc between samples exceeds ``step`` (their speed is bounded by degree x the longest edge
    of their control polygon)."""

    points: np.ndarray
    s: np.ndarray
    step: float
    tree: cKDTree

    @classmethod
    def of(cls, path: Path, step: float) -> PathSamples:
        pts, ss = [], []
        for a, p in zip(path.offsets[:-1], path.pieces, strict=True):
            if isinstance(p, Bezier):
                vmax = p.degree * float(np.max(np.hypot(*np.diff(p.P, axis=0).T)))
                t = np.linspace(0.0, 1.0, max(int(math.ceil(vmax / step)), 1) + 1)
                pts.append(p.point_t(t))
                ss.append(a + p.arclength_t(t))
            else:
                s = np.linspace(0.0, p.length, max(int(math.ceil(p.length / step)), 1) + 1)
                pts.append(p.point_at(s))
                ss.append(a + s)
        P = np.concatenate(pts)
        # an unbalanced tree builds faster and answers the same (nearest distances, ball sets)
        return cls(P, np.concatenate(ss), float(step), cKDTree(P, balanced_tree=False))


#: ``_sample_distances`` queries every this many route samples first
_COARSE = 16


def _sample_distances(tree: cKDTree, q: np.ndarray, s: np.ndarray, w: float, step: float) -> np.ndarray:
    """For route points q (n, 2) at arc lengths s along one leg (m): a value d_k per point that decides, as
    the distance from q_k to its nearest path sample would, whether d_k > w and whether d_k - step/2 <= w
    (the two tests of ``route_departure_length``). The nearest sample's distance itself wherever either test
    could go either way; elsewhere a bound that settles both: an upper bound <= w (from a point queried
    every ``_COARSE`` samples, by the triangle inequality along the leg), or inf where no sample lies within
    w + step/2 (the query's upper bound, widened by a relative 1e-9 against round-off)."""
    n = len(q)
    coarse = np.arange(0, n, _COARSE)
    dc, _ = tree.query(q[coarse])
    # the bound of each point from its coarse neighbours below and above (same leg: distance = |s_k - s_c|)
    k = np.arange(n)
    below = coarse[np.minimum(k // _COARSE, len(coarse) - 1)]
    above = coarse[np.minimum(k // _COARSE + 1, len(coarse) - 1)]
    bound = np.minimum(dc[below // _COARSE] + np.abs(s - s[below]), dc[above // _COARSE] + np.abs(s - s[above]))
    near = bound < w - 1e-9 * (w + 1.0)
    d = np.where(near, bound, np.nan)
    rest = np.nonzero(~near)[0]
    if rest.size:
        d[rest], _ = tree.query(q[rest], distance_upper_bound=(w + 0.5 * step) * (1.0 + 1e-9) + 1e-12)
    d[coarse] = dc
    return d


def route_departure_length(path: Path, scenario: Scenario, criterion: RouteCriterion | None = None,
                           step: float = 0.05, samples: PathSamples | None = None) -> float:
    """Length (m) of route outside the avoidance windows that lies farther than the corridor w from the path.

    The route is sampled every ``step`` m or less; a route point's distance to the path is taken from the
    nearest of the path's samples (at most ``step`` m apart along it, so the exact distance lies within
    ``step``/2 below it) and computed exactly (minimised over the continuous path) where that leaves the
    verdict in doubt. A sub-interval between two route samples counts in full when both are far, half when
    one is."""
    _check_step(step)
    crit = route_criterion(scenario) if criterion is None else criterion
    tree = (PathSamples.of(path, step) if samples is None else samples).tree
    W = scenario.waypoints
    w = crit.corridor
    total = 0.0
    for leg, spans in enumerate(avoidance_windows(scenario, crit)):
        p0, p1 = W[leg], W[leg + 1]
        L = float(math.hypot(*(p1 - p0)))
        u = (p1 - p0) / L
        for lo, hi in _outside(L, spans):
            n = max(int(math.ceil((hi - lo) / step)), 1)
            s = np.linspace(lo, hi, n + 1)
            q = p0[None, :] + s[:, None] * u[None, :]
            d = _sample_distances(tree, q, s, w, step)
            doubt = (d > w) & (d - 0.5 * step <= w)
            for k in np.nonzero(doubt)[0]:
                d[k] = path.min_distance(q[k])
            far = (d > w).astype(float)
            total += float(np.sum(0.5 * (far[:-1] + far[1:]) * np.diff(s)))
    return total
