"""The ``dubins`` method: Dubins paths of radius 1/kappa_max through the avoidance waypoints.

It places the avoidance waypoints of the corrected G2CBS strategy (``methods.g2cbs.corrected.
avoidance_waypoints``), gives each interior waypoint the heading of the bisector of its two legs (the first
and last take the route's headings), and joins consecutive poses by the shortest Dubins path (``steer``)
whose exact clearance holds, trying the other words in order of length when the shortest enters a safety
circle.

Frame and units: metres, headings in radians counter-clockwise from +x, curvature 1/m.
"""

from __future__ import annotations

import math

import numpy as np

from scenarios import Scenario

from ..base import Param, PlanResult
from ..geometry import Path
from .follow import (
    CLEARANCE_TOL,
    WAYPOINTS_PARAM,
    WaypointFollower,
    connection_clearance,
    headings_of,
    safety_circles,
)
from .steer import DubinsPath, all_paths, shortest_path_unchecked

__all__ = ["DubinsMethod"]


class DubinsMethod(WaypointFollower):
    """Dubins paths of radius 1/κmax through the avoidance waypoints, headings along the leg bisectors.

    Poses: the polyline's points, the first and last with the route's start/end headings, each interior one
    with ``interior_headings`` (bisector of its legs). Connection i joins pose i to pose i+1 by the shortest
    Dubins path; if it enters a safety circle (``connection_clearance`` < −``CLEARANCE_TOL``), the other
    paths of ``all_paths`` are tried in order of length (``alternatives=True``). The path is G1, with
    curvature 0 or ±κmax on every piece, jumping at the word's joints (and at a waypoint when the words on
    either side end and start with different turns).

    Statuses: ``ok``; ``infeasible`` when the shared strategy places no waypoints (its reason is quoted) or
    when no Dubins path of some connection clears the safety circles (each rejected word and its depth in the
    message); ``failed`` when ``methods.g2cbs.corrected`` is missing. Through fixed poses a Dubins path must
    loop (≈ 2π/κmax) when two waypoints are closer than the turn their headings need: such paths are valid
    and reported as they are.

    ``info``: ``waypoints`` (N, 2), ``headings`` (rad), ``words``, ``segments`` (m) and
    ``connection_clearance`` (m; a lower bound when ≥ 0) per connection, ``alternatives_used`` (connections
    that did not take their shortest word), ``radius`` (m), and the strategy's facts prefixed ``waypoints_``.
    """

    name = "dubins"
    parameters = {
        "waypoints": WAYPOINTS_PARAM,
        "alternatives": Param(True, "when the shortest word of a connection enters a safety circle, try the "
                              "other Dubins paths of that pair in order of length", choices=(True, False)),
    }

    def follow(self, scenario: Scenario, poly: np.ndarray, winfo: dict | None = None) -> PlanResult:
        return self.connect(scenario, poly, winfo)

    def connect(self, scenario: Scenario, poly: np.ndarray, winfo: dict | None = None) -> PlanResult:
        """The Dubins part of the plan: poses on the polyline ``poly`` (N, 2) (m) and their connections,
        checked against ``scenario``'s safety circles (``_plan`` = ``avoidance_polyline`` + this)."""
        winfo = {} if winfo is None else winfo
        radius = 1.0 / scenario.kappa_max
        P = np.asarray(poly, dtype=float).tolist()
        heads = headings_of(P, scenario.start_heading, scenario.end_heading)
        circles = safety_circles(scenario)
        pieces: list = []
        words: list[str] = []
        segments: list[tuple[float, float, float]] = []
        clearances: list[float] = []
        alternatives_used = 0
        q1 = (P[0][0], P[0][1], heads[0])
        for i in range(len(P) - 1):
            q0, q1 = q1, (P[i + 1][0], P[i + 1][1], heads[i + 1])
            cand = shortest_path_unchecked(q0, q1, radius)  # poses of floats; the scenario is validated
            if not cand.states():  # repeated pose in the polyline: nothing to join
                words.append(cand.word)
                segments.append(cand.segments)
                clearances.append(math.inf)
                continue
            c, which = connection_clearance(cand, scenario, circles)
            if c < -CLEARANCE_TOL:  # the shortest word enters a safety circle: the other words, by length
                rejected = [f"{cand.word} ({cand.length:.6g} m) enters safety circle {which} by {-c:.3g} m"]
                alt = self._alternative(cand, scenario, circles, rejected) if self.params["alternatives"] else None
                if alt is None:
                    return PlanResult(
                        "infeasible", None,
                        f"connection {i} (waypoint {i} -> {i + 1}): no Dubins path of radius {radius:.6g} m clears "
                        f"the safety circles: " + "; ".join(rejected),
                        {"stage": "connection", "connection": i, "waypoints": poly, "headings": heads,
                         "words": words, "rejected": rejected, **_prefixed(winfo)})
                cand, c = alt
                alternatives_used += 1
            pieces += cand.pieces_view()
            words.append(cand.word)
            segments.append(cand.segments)
            clearances.append(c)
        info = {"waypoints": poly, "headings": heads, "words": words, "segments": segments,
                "connection_clearance": clearances, "alternatives_used": alternatives_used, "radius": radius,
                **_prefixed(winfo)}
        return PlanResult("ok", Path(pieces), "", info)

    @staticmethod
    def _alternative(first: DubinsPath, scenario: Scenario, circles: list,
                     rejected: list[str]) -> tuple[DubinsPath, float] | None:
        """The shortest other Dubins path of ``first``'s pose pair that clears the safety circles, with its
        clearance; each rejected word is appended to ``rejected``."""
        for cand in all_paths(first.q0, first.q1, first.radius):
            if cand.word == first.word and _same_segments(cand, first):
                continue
            c, which = connection_clearance(cand, scenario, circles)
            if c >= -CLEARANCE_TOL:
                return cand, c
            rejected.append(f"{cand.word} ({cand.length:.6g} m) enters safety circle {which} by {-c:.3g} m")
        return None


def _same_segments(a: DubinsPath, b: DubinsPath) -> bool:
    tol = 1e-9 * max(a.radius, a.length)
    return all(abs(x - y) <= tol for x, y in zip(a.segments, b.segments, strict=True))


def _prefixed(winfo: dict) -> dict:
    return {f"waypoints_{k}": v for k, v in winfo.items()}
