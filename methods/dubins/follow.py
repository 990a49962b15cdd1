"""What the ``dubins`` and ``dubins-fillet`` methods share: the polyline they follow (the corrected G2CBS
strategy's avoidance waypoints, or the route), its poses, the clearance of a Dubins connection, and the
base class that turns the strategy's failures into statuses.

Frame and units: metres, headings in radians counter-clockwise from +x. A pose is ``(x, y, heading)``.
"""

from __future__ import annotations

import math
import sys

import numpy as np

from scenarios import Scenario

from ..base import Capabilities, Method, Param, PlanResult
from ..g2cbs import design_kernel  # imported here: it loads the compiled design outside setup()
from ..g2cbs.errors import SmoothingError
from .steer import DubinsError, DubinsPath

__all__ = ["CLEARANCE_TOL", "WAYPOINTS_PARAM", "WaypointFollower", "WaypointsInfeasible", "WaypointsUnavailable",
           "avoidance_polyline", "connection_clearance", "headings_of", "interior_headings", "polyline_list",
           "route_poses", "safety_circles"]

#: the module of the corrected G2CBS strategy whose waypoints the followers take
_STRATEGY = "methods.g2cbs.corrected"


def avoidance_polyline(scenario: Scenario, source: str = "avoidance") -> tuple[np.ndarray, dict]:
    """The polyline (N, 2) in metres that a method follows, and facts about it.

    ``source="avoidance"``: the corrected G2CBS strategy's waypoints (``methods.g2cbs.corrected.
    avoidance_waypoints``); its ``AvoidanceInfeasible`` and any other G2CBS ``SmoothingError`` (a U-turn in
    the route) are re-raised as ``WaypointsInfeasible``.
    ``source="route"``: the scenario's own waypoints.
    """
    if source == "route":
        return np.array(scenario.waypoints, dtype=float), {"source": "route"}
    # the module's names, read from the module each call (a patched or reloaded module is seen); the
    # import statement only when it is not loaded yet (it costs ~1 us of import machinery per plan)
    mod = sys.modules.get(_STRATEGY)
    AvoidanceInfeasible = getattr(mod, "AvoidanceInfeasible", None)
    avoidance_waypoints = getattr(mod, "avoidance_waypoints", None)
    if AvoidanceInfeasible is None or avoidance_waypoints is None:
        try:  # on first use: the followers work without the strategy when waypoints="route"
            from ..g2cbs.corrected import AvoidanceInfeasible, avoidance_waypoints
        except ModuleNotFoundError as e:
            if e.name != _STRATEGY:
                raise
            raise WaypointsUnavailable(f"the corrected G2CBS avoidance strategy ({_STRATEGY}) is not installed; "
                                       "use waypoints='route'") from None

    try:
        poly, info = avoidance_waypoints(scenario)
    except (AvoidanceInfeasible, SmoothingError) as e:  # e.g. a U-turn route: no G2CBS waypoints exist
        raise WaypointsInfeasible(str(e)) from e
    return np.asarray(poly, dtype=float), {"source": "avoidance", **info}  # both fresh per call


class WaypointsInfeasible(ValueError):
    """The avoidance strategy found no waypoint placement (its reason is the message)."""


class WaypointsUnavailable(RuntimeError):
    """The avoidance strategy's module is missing."""


def interior_headings(polyline: np.ndarray, start_heading: float, end_heading: float) -> np.ndarray:
    """Heading (rad) at every point of the polyline: ``start_heading``/``end_heading`` at the ends, the
    bisector of the two legs at each interior point, θ_in + δ/2 with δ = atan2(cross, dot) the signed
    deflection in (−π, π] (for a U-turn, δ = π: the heading turns left by π/2). Raises ``DubinsError``
    unless the polyline is (N, 2) with N >= 2."""
    return np.array(headings_of(polyline_list(polyline), start_heading, end_heading))


def polyline_list(polyline) -> list:
    W = np.asarray(polyline, dtype=float)
    if W.ndim != 2 or W.shape[1] != 2 or W.shape[0] < 2:
        raise DubinsError(f"polyline must be an (N, 2) array of points (m) with N >= 2, got shape {W.shape}")
    return W.tolist()


def headings_of(W: list, start_heading: float, end_heading: float) -> list[float]:
    """``interior_headings`` on a list of [x, y] floats (plain floats: a few points, scalar arithmetic)."""
    h = [float(start_heading)]
    for (x0, y0), (x1, y1), (x2, y2) in zip(W, W[1:], W[2:], strict=False):
        ax, ay, bx, by = x1 - x0, y1 - y0, x2 - x1, y2 - y1
        th_in = math.atan2(ay, ax)
        delta = math.atan2(ax * by - ay * bx, ax * bx + ay * by)
        if delta == -math.pi:  # exact U-turn with a negative zero cross product: keep the rule "left"
            delta = math.pi
        h.append(th_in + 0.5 * delta)
    h.append(float(end_heading))  # (callers pass N >= 2 points)
    return h


def route_poses(polyline: np.ndarray, start_heading: float, end_heading: float) -> list[tuple[float, float, float]]:
    """Poses (x m, y m, heading rad) at the polyline's points, with ``interior_headings``."""
    P = polyline_list(polyline)
    h = headings_of(P, start_heading, end_heading)
    return [(x, y, t) for (x, y), t in zip(P, h, strict=True)]


def safety_circles(scenario: Scenario) -> list[tuple[float, float, float, np.ndarray]]:
    """(x m, y m, safety radius m, centre array) of every obstacle, as plain floats."""
    return [(float(o.center[0]), float(o.center[1]), float(o.safety_radius), o.center) for o in scenario.obstacles]


def connection_clearance(dp: DubinsPath, scenario: Scenario, circles: list | None = None) -> tuple[float, int]:
    """Clearance (m) of the Dubins path ``dp`` to the scenario's safety circles and the index of the obstacle
    that sets it (-1 without obstacles).

    Cheap lower bounds decide which pieces need the exact distance: an obstacle farther from the start than
    the path's length plus its safety radius is out of reach; an arc is no closer to a point than the point's
    distance to the arc's full circle, a line no closer than to its infinite line. Every piece whose bound is
    inside the safety circle is measured exactly (``Piece.min_distance`` of the geometry home). So a negative
    value is the exact (most negative) clearance of the path, and a non-negative value is a lower bound on
    it: the clear / not-clear verdict is exact. ``circles``: ``safety_circles(scenario)``, when the caller checks
    many connections against one scenario.
    """
    best, which = math.inf, -1
    if circles is None:
        circles = safety_circles(scenario)
    if not circles:
        return best, which
    sx, sy = dp.q0[0], dp.q0[1]
    r = dp.radius
    states = None
    for k, (cx, cy, R, center) in enumerate(circles):
        reach = math.hypot(cx - sx, cy - sy) - dp.length - R
        if reach >= best:
            continue
        if reach > 0.0:
            c = reach
        else:
            if states is None:
                states = dp.states()
            c = math.inf
            for j, (turn, _s, x, y, _h, sh, ch) in enumerate(states):
                if turn == 0:  # distance to the infinite line through (x, y) along h
                    lb = abs((cx - x) * sh - (cy - y) * ch)
                else:
                    ax, ay = x - turn * r * sh, y + turn * r * ch
                    lb = abs(math.hypot(cx - ax, cy - ay) - r)
                if lb - R >= c:
                    continue
                if lb >= R:
                    c = lb - R
                else:
                    c = min(c, dp.piece(j).min_distance(center) - R)
        if c < best:
            best, which = c, k
    return best, which


#: clearance (m) a connection may miss a safety circle by and still count as clear (rounding only)
CLEARANCE_TOL = 1e-9


WAYPOINTS_PARAM = Param("avoidance", "polyline to follow: 'avoidance' = the corrected G2CBS strategy's "
                         "avoidance waypoints (shared code), 'route' = the scenario's own waypoints",
                         choices=("avoidance", "route"))


class WaypointFollower(Method):
    """Base of the methods that follow the shared avoidance polyline (``dubins``, ``dubins-fillet``): it
    fetches the polyline and turns the strategy's failures into statuses; subclasses implement ``follow``."""

    parameters = {"waypoints": WAYPOINTS_PARAM}
    capabilities = Capabilities(multiple_obstacles=True, continuity="G1")

    def setup(self) -> None:
        """Makes sure the shared detour design's compiled kernel is loaded (its module, imported with this
        one, loads it: the harness imports a method outside the time limit of ``setup()``)."""
        design_kernel.warm_up()
    endpoint_tolerance = (1e-6, 1e-6)

    def _plan(self, scenario: Scenario) -> PlanResult:
        try:
            poly, winfo = avoidance_polyline(scenario, self.params["waypoints"])
        except WaypointsInfeasible as e:
            return PlanResult("infeasible", None, f"no avoidance waypoints: {e}",
                              {"stage": "waypoints", "reason": str(e)})
        except WaypointsUnavailable as e:
            return PlanResult("failed", None, str(e), {"stage": "waypoints"})
        return self.follow(scenario, poly, winfo)

    def follow(self, scenario: Scenario, poly: np.ndarray, winfo: dict | None = None) -> PlanResult:
        raise NotImplementedError  # pragma: no cover - abstract
