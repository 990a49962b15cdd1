"""The ``dubins-fillet`` method: the avoidance polyline with every corner rounded by a circular arc.

Each corner W_i of the polyline (deflection γ_i in [0, π), signed by the turn direction) is replaced by an arc
of radius R = 1/κmax tangent to both legs. The tangent points lie T_i = R·tan(γ_i/2) from the corner along
each leg, and the arc sweeps γ_i (length R·γ_i). This is the line-arc path most vehicle mission planners fly:
curvature is 0 on the legs and ±κmax on the arcs, so it jumps by κmax at every tangent point, and the path is
G1 (position and heading continuous).

Feasibility rules (documented choices):

* a corner with γ < ``GAMMA_STRAIGHT`` (1e-9 rad) is straight and gets no arc;
* a corner with γ > π − 1e-9 is a U-turn, which no finite tangent length rounds: ``infeasible``;
* each leg must hold its two tangent lengths, T_i + T_{i+1} ≤ |W_i W_{i+1}| (the first and last legs hold one
  each): otherwise ``infeasible`` with the leg and the lengths (no fall-back: a shorter radius would break the
  curvature limit, and moving waypoints would change the avoidance strategy this baseline shares);
* the exact clearance of the whole path, ``Path.min_distance(c) − safety_radius`` for every obstacle, must be
  ≥ −``CLEARANCE_TOL`` (1e-9 m): otherwise ``infeasible`` with the obstacle and the depth;
* the polyline must leave its first point along the route's start heading and reach its last point along the
  route's end heading (a fillet path starts and ends on the polyline's legs), else ``infeasible``.

Units: metres, radians (CCW from +x), curvature 1/m.
"""

from __future__ import annotations

import math

import numpy as np

from scenarios import Scenario

from ..base import PlanResult
from ..g2cbs.equations import GAMMA_STRAIGHT, UTURN_MARGIN, corner_frame
from ..geometry import Arc, Line, Path
from .follow import CLEARANCE_TOL, WaypointFollower

__all__ = ["GAMMA_STRAIGHT", "DubinsFillet", "FilletCorner", "FilletError", "fillet_corners", "fillet_path"]
#: relative slack (of the leg length) allowed when two tangent lengths exactly fill a leg
LEG_RTOL = 1e-12


class FilletError(ValueError):
    """A polyline cannot be filleted at the requested radius (U-turn, or a leg too short for its arcs)."""


class FilletCorner:
    """One filleted corner: ``index`` of the waypoint, signed deflection ``gamma`` (rad, + = left), tangent
    length ``tangent`` (m) and the entry point ``entry`` and incoming heading ``heading_in`` (rad)."""

    __slots__ = ("index", "gamma", "tangent", "entry", "exit", "heading_in")

    def __init__(self, index: int, gamma: float, tangent: float, entry: np.ndarray, exit: np.ndarray,
                 heading_in: float):
        self.index, self.gamma, self.tangent = index, gamma, tangent
        self.entry, self.exit, self.heading_in = entry, exit, heading_in

    def __repr__(self) -> str:
        return f"FilletCorner(index={self.index}, gamma={self.gamma:.6g} rad, tangent={self.tangent:.6g} m)"


def fillet_corners(polyline, radius: float) -> list[FilletCorner]:
    """The corners of ``polyline`` (N, 2) in metres rounded by arcs of ``radius`` (m): one ``FilletCorner``
    per interior point that is not straight. Raises ``FilletError`` for a U-turn or a leg that cannot hold
    its tangent lengths, T = R·tan(|γ|/2) at each end."""
    W = np.asarray(polyline, dtype=float)
    if not (math.isfinite(radius) and radius > 0.0):
        raise FilletError(f"fillet radius must be a finite number > 0 m, got {radius!r}")
    n = W.shape[0]
    legs = np.diff(W, axis=0)
    lengths = np.hypot(legs[:, 0], legs[:, 1])
    if np.any(lengths <= 0.0):
        k = int(np.argmax(lengths <= 0.0))
        raise FilletError(f"polyline points {k} and {k + 1} coincide")
    u = legs / lengths[:, None]
    tangent = np.zeros(n)
    corners: list[FilletCorner] = []
    Wl = W.tolist()
    for i in range(1, n - 1):
        a, b = u[i - 1], u[i]
        g, cross, _, _ = corner_frame(Wl[i - 1], Wl[i], Wl[i + 1])  # eq. (20); cross = u1 x u2 = -(a x b)
        gamma = g if cross < 0.0 else -g  # signed: + for a left turn
        if g < GAMMA_STRAIGHT:
            continue
        if g > math.pi - UTURN_MARGIN:
            raise FilletError(f"corner {i} is a U-turn (deflection {g:.12g} rad): no arc of finite tangent "
                              f"length rounds it")
        T = radius * math.tan(0.5 * g)
        tangent[i] = T
        corners.append(FilletCorner(i, gamma, T, W[i] - T * a, W[i] + T * b, math.atan2(a[1], a[0])))
    for j in range(n - 1):
        need = tangent[j] + tangent[j + 1]
        if need > lengths[j] * (1.0 + LEG_RTOL):
            raise FilletError(f"leg {j} ({lengths[j]:.6g} m) cannot hold the fillets of its corners "
                              f"({tangent[j]:.6g} m + {tangent[j + 1]:.6g} m needed at radius {radius:.6g} m)")
    return corners


def fillet_path(polyline, radius: float, corners: list[FilletCorner] | None = None) -> Path:
    """Lines and arcs of ``radius`` (m) through ``polyline`` (N, 2), starting at its first point and ending at
    its last (``corners`` from ``fillet_corners``, computed if not given). Line pieces shorter than 1e-12 of
    the longest leg (two fillets filling a leg) are left out."""
    W = np.asarray(polyline, dtype=float)
    if corners is None:
        corners = fillet_corners(W, radius)
    pieces: list = []
    pos = W[0]
    leg_min = 1e-12 * float(np.max(np.hypot(*np.diff(W, axis=0).T)))
    for c in corners:
        if math.hypot(*(c.entry - pos)) > leg_min:
            pieces.append(Line(pos, c.entry))
        k = math.copysign(1.0 / radius, c.gamma)
        pieces.append(Arc.from_pose(c.entry, c.heading_in, k, radius * abs(c.gamma)))
        pos = c.exit
    if math.hypot(*(W[-1] - pos)) > leg_min:
        pieces.append(Line(pos, W[-1]))
    return Path(pieces)


class DubinsFillet(WaypointFollower):
    """The avoidance polyline with each corner filleted by an arc of radius 1/κmax tangent to both legs.

    Statuses: ``ok``; ``infeasible`` when the shared strategy places no waypoints, a corner is a U-turn, a leg
    cannot hold its tangent lengths, the path enters a safety circle, or the polyline's end legs leave the
    route headings (the reason in the message); ``failed`` when ``methods.g2cbs.corrected`` is missing.

    ``info``: ``waypoints`` (N, 2), ``radius`` (m), ``corners`` (indices of the filleted points),
    ``deflections`` (signed, rad), ``tangent_lengths`` (m), ``clearance`` (exact, m, per obstacle), and the
    strategy's facts prefixed ``waypoints_``.
    """

    name = "dubins-fillet"

    def follow(self, scenario: Scenario, poly: np.ndarray, winfo: dict | None = None) -> PlanResult:
        return self.fillet(scenario, poly, winfo)

    def fillet(self, scenario: Scenario, poly: np.ndarray, winfo: dict | None = None) -> PlanResult:
        """The fillet part of the plan: the polyline ``poly`` (N, 2) (m) filleted and checked against
        ``scenario``'s safety circles (``_plan`` = ``avoidance_polyline`` + this)."""
        winfo = {} if winfo is None else winfo
        info: dict = {"waypoints": poly, **{f"waypoints_{k}": v for k, v in winfo.items()}}
        for end, want, leg in (("start", scenario.start_heading, poly[1] - poly[0]),
                               ("end", scenario.end_heading, poly[-1] - poly[-2])):
            got = math.atan2(leg[1], leg[0])
            if abs(math.remainder(got - want, 2.0 * math.pi)) > 1e-9:
                return PlanResult("infeasible", None,
                                  f"the avoidance polyline's {end} leg has heading {got:.9g} rad, not the route's "
                                  f"{want:.9g} rad: a fillet path cannot meet the route heading there",
                                  {"stage": "headings", **info})
        radius = 1.0 / scenario.kappa_max
        try:
            corners = fillet_corners(poly, radius)
            path = fillet_path(poly, radius, corners)
        except FilletError as e:
            return PlanResult("infeasible", None, str(e), {"stage": "fillet", **info})
        info.update(radius=radius, corners=[c.index for c in corners], deflections=[c.gamma for c in corners],
                    tangent_lengths=[c.tangent for c in corners])
        clear = []
        for k, o in enumerate(scenario.obstacles):
            c = path.min_distance(o.center) - o.safety_radius
            clear.append(c)
            if c < -CLEARANCE_TOL:
                return PlanResult("infeasible", None,
                                  f"the filleted path enters safety circle {k} (centre {o.center.tolist()}, "
                                  f"radius {o.safety_radius:.6g} m) by {-c:.3g} m",
                                  {"stage": "clearance", "clearance": clear, **info})
        info["clearance"] = clear
        return PlanResult("ok", path, "", info)
