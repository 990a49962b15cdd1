"""Replanning on the move: the start pose, the remaining route and the new Scenario a method is given.

Frame and units: the planning frame, metres, rad (CCW from +x), 1/m.

How a Scenario expresses a start pose
    A ``Scenario`` has no start heading of its own: every method starts at the first waypoint along the
    first leg (the conformance end-pose checks hold it there). The replanning scenario therefore starts at
    the switch point P (on the path being flown) with the path's heading h there, by one of two routes:

    * P, W_j, W_j+1, ..., W_N-1  when the direction from P to the next route waypoint W_j is the heading h
      within ``GAMMA_STRAIGHT`` (1e-9 rad): the vehicle is on a straight stretch along the route leg, and
      the first leg already has the heading h;
    * P, Q, W_j, ..., W_N-1  otherwise, with a *lead-in* waypoint Q = P + l (cos h, sin h) on the current
      heading, so that the first leg has heading h exactly. Its length is at least
      l_c = max(l_min, f_lead d19(gamma_Q)), the fixed point (a few iterations) of eq. (19)'s corner distance
      d19 at the deflection gamma_Q of the corner at Q, times ``lead_in_factor`` f_lead (default 2.5: room
      for the G2CBS corner and for a Dubins pair of opposite turns, about 1.2 gamma/kappa long for a small
      gamma), floored at ``lead_in_min`` l_min (default 0.1/kappa_max). When P lies on a straight piece of
      the current path (a Dubins chain's straights are not on the route legs, so its paths meet this case
      on every leg) the lead-in follows that straight: l = max(l_c, min(straight length left, a_j / 2)),
      a_j the distance of W_j ahead of P along h. A short lead-in there would become the corner where a
      detour starts (the corrected strategy merges its W0 into a nearby waypoint), with too little room
      before it for a turn.

    Either way the new path, if a method keeps its end-pose promise, leaves P with heading h: the switch is
    G1 (position and heading continuous; the curvature may jump from the old path's to the new one's). The
    encounter checks it (``START_TOL``) and treats a plan that does not start there as failed.

The remaining route
    The waypoints still ahead are those whose closest point on the current path (projected in route order,
    each search starting where the previous one ended, so a path that comes back near itself is not confused)
    lies beyond the switch point. If the first of them does not lie beyond Q along h (the vehicle is already
    turning at it, or past it) it is dropped, and so on, never dropping the route's last waypoint.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from methods.g2cbs import GAMMA_STRAIGHT, corner_d, deflection
from methods.geometry import Line, Path, wrap_angle

__all__ = ["START_TOL", "SwitchRoute", "switch_route", "straight_ahead", "route_stations", "start_error"]

#: the start-pose tolerance of a replanned path: position (m), heading (rad); the contract's end-pose checks
START_TOL = (1e-3, 1e-3)
#: fixed-point iterations of the lead-in length
_LEAD_ITER = 8


@dataclass(frozen=True)
class SwitchRoute:
    """The waypoints (M, 2) of a replanning scenario, the route index of each waypoint after the first
    (-1 for the lead-in Q), the lead-in length (m, 0 without one) and the route waypoints dropped."""

    waypoints: np.ndarray
    route_index: tuple[int, ...]
    lead_in: float
    skipped: tuple[int, ...]


def _lead_in_length(P: np.ndarray, t: np.ndarray, Wj: np.ndarray, kappa: float, lead_min: float,
                    factor: float) -> float:
    """l = max(l_min, factor d19(gamma_Q(l))) by fixed-point iteration (m); inf when Q's corner is a U-turn."""
    ell = lead_min
    for _ in range(_LEAD_ITER):
        Q = P + ell * t
        if float(np.hypot(*(Wj - Q))) <= 0.0:
            return ell
        g = deflection(P, Q, Wj)
        d = corner_d(g, kappa)
        if not math.isfinite(d):
            return math.inf
        new = max(lead_min, factor * d)
        if abs(new - ell) <= 1e-9 * max(ell, 1.0):
            return new
        ell = new
    return ell


def switch_route(P, heading: float, remaining: Sequence[tuple[int, np.ndarray]], kappa_max: float,
                 lead_in_min: float, lead_in_factor: float, straight: float = 0.0) -> SwitchRoute:
    """The replanning route from the switch point ``P`` (m) with ``heading`` (rad) through the ``remaining``
    route waypoints ((route index, point) in route order, the route's last one included); see the module
    doc. ``lead_in_min`` (m) >= 0, ``lead_in_factor`` >= 0; ``straight`` (m): length of the straight piece
    of the current path ahead of P (0 when P is on a curved piece)."""
    P = np.asarray(P, dtype=float)
    t = np.array([math.cos(heading), math.sin(heading)])
    items = [(int(i), np.asarray(w, dtype=float)) for i, w in remaining]
    if not items:
        raise ValueError("switch_route needs at least the route's last waypoint")
    skipped: list[int] = []
    while True:
        j, Wj = items[0]
        v = Wj - P
        dist = float(np.hypot(*v))
        along = float(v @ t)
        cross = float(t[0] * v[1] - t[1] * v[0])
        gamma0 = math.atan2(abs(cross), along) if dist > 0 else math.pi
        rest = [w for _, w in items]
        idx = tuple(i for i, _ in items)
        if gamma0 <= GAMMA_STRAIGHT:
            return SwitchRoute(np.array([P, *rest]), idx, 0.0, tuple(skipped))
        ell = _lead_in_length(P, t, Wj, kappa_max, lead_in_min, lead_in_factor)
        if straight > 0.0 and math.isfinite(ell):
            ell = max(ell, min(straight, 0.5 * along))
        if (math.isfinite(ell) and along > ell) or len(items) == 1:
            if not math.isfinite(ell):
                ell = max(lead_in_min, 1.0 / kappa_max)
            Q = P + ell * t
            return SwitchRoute(np.array([P, Q, *rest]), (-1, *idx), ell, tuple(skipped))
        skipped.append(j)
        items.pop(0)


def straight_ahead(path: Path, s: float) -> float:
    """Length (m) of the straight (``Line``) piece of ``path`` ahead of arc length ``s`` (m); 0 on a curve."""
    off = path.offsets
    k = min(max(int(np.searchsorted(off, s, side="right")) - 1, 0), len(path.pieces) - 1)
    return float(off[k + 1] - s) if isinstance(path.pieces[k], Line) else 0.0


def route_stations(path: Path, points: Sequence[np.ndarray]) -> list[float]:
    """Arc length (m) of the closest point of ``path`` to each of ``points`` in order, each search starting
    at the previous result (exact distances over the continuous path)."""
    out, s0 = [], 0.0
    for p in points:
        s, _ = path.project(p, s_min=s0)
        s0 = max(s0, s)
        out.append(s0)
    return out


def start_error(path: Path, P, heading: float) -> tuple[float, float]:
    """Position gap (m) and |heading difference| (rad) between the start of ``path`` and the pose (P, heading)."""
    gap = float(np.hypot(*(np.asarray(path.start, dtype=float) - np.asarray(P, dtype=float))))
    return gap, abs(float(wrap_angle(path.start_heading - heading)))
