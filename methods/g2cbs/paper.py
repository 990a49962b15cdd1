"""Method ``g2cbs-paper``: the seed paper's avoidance strategy, steps a-p (eqs. 21-33), exactly as printed.

Only the G2CBS typos of the smoothing (step p) are mended (errata E1-E2 of docs/errata.md: k with
cos(gamma/2), E3 with a minus), since without them the curve is not even continuous. Everything else is
literal, including what docs/errata.md shows to be wrong:

* eq. (23) may give a negative step, putting W0 past Pc1 inside the safety circle;
* eq. (25) uses a_i (symmetry suggests a_f) and eq. (26) subtracts (``Pc2 - min(...) u``);
* eq. (30) is the angle between W_h - W_i and W_f - W_i, i.e. the interior angle at W_i, not the
  deflection of eq. (20) (so a route running straight through W_i gives eta = pi and d_eta = infinity);
  ``eta="deflection"`` selects the deflection reading instead, as an option;
* checks (31) and (33) test only the legs W_i-W0 and W3-W_f (or W2-W_f).

Interpretation choices where the paper is silent (docs/g2cbs-paper.md):

* the obstacle is avoided on the first route leg (W_i, W_f) that its safety circle crosses (centre closer
  than the safety radius to the segment); W_h and W_g are the route's neighbouring waypoints, when they
  exist; a tangent circle (distance = safety radius) does not cross;
* Pc1, Pc2 must both lie on the leg; if W_i or W_f is inside the safety circle the printed steps have no
  contact point and the result is ``failed``;
* of the tangent points Pt1, Pt2 the one with the smaller d_p is taken (step c); when the centre is
  exactly on the route (equal d_p) the left one (counter-clockwise of u) is taken;
* the strategy handles one obstacle: when several safety circles cross the route the result is ``failed``.

Status: ``infeasible`` when check (31) or (33) says so (``info["failed_check"]``), ``failed`` when the
printed waypoints cannot be smoothed (a leg too short for its two corners) or the steps do not apply,
``ok`` otherwise: the path is returned as smoothed, never repaired (repair belongs to ``g2cbs``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from scenarios import Obstacle, Scenario

from ..base import Capabilities, Method, Param, PlanResult
from ..geometry.polyline import segment_distances
from .corners import path_from_corners, smooth_corners
from .equations import (
    a_eq27,
    alpha_eq32,
    check_31,
    check_33,
    constants,
    corner_d,
    d_half_pi,
    eta_eq30,
    gamma_m,
    leg_direction,
    printed_waypoints,
)
from .errors import SmoothingError

__all__ = ["G2CBSPaper", "PrintedSteps", "StepsNotApplicable", "crossed_leg", "printed_steps"]


def crossed_leg(waypoints: np.ndarray, obstacle: Obstacle) -> int | None:
    """Index of the first route leg whose segment comes closer than the safety radius to the centre."""
    dist, _ = segment_distances(obstacle.center, waypoints[:-1], waypoints[1:])
    hit = np.nonzero(dist[0] < obstacle.safety_radius)[0]
    return int(hit[0]) if len(hit) else None


@dataclass
class PrintedSteps:
    """Every intermediate quantity of steps a-o for one obstacle on leg ``leg`` (W_i -> W_f)."""

    leg: int
    u: np.ndarray
    Pc1: np.ndarray
    Pc2: np.ndarray
    Pt: np.ndarray
    side: str
    d_p: float
    gamma_m_i: float
    dm_i: float
    gamma_m_f: float
    dm_f: float
    d_pi2: float
    a_i: float
    a_f: float
    W0: np.ndarray
    W1: np.ndarray
    W2: np.ndarray
    W3: np.ndarray
    eta: float | None
    d_eta: float
    alpha: float | None
    d_alpha: float
    removed_w3: bool = False
    failed_check: int | None = None
    notes: list[str] = field(default_factory=list)

    @property
    def intermediate_waypoints(self) -> np.ndarray:
        pts = [self.W0, self.W1, self.W2] + ([] if self.removed_w3 else [self.W3])
        return np.array(pts)

    def d_values(self) -> dict[str, float]:
        return {"dm_i": self.dm_i, "dm_f": self.dm_f, "d_pi2": self.d_pi2, "d_eta": self.d_eta,
                "d_alpha": self.d_alpha, "a_i": self.a_i, "a_f": self.a_f, "d_p": self.d_p}


class StepsNotApplicable(ValueError):
    """The printed steps have no meaning for this geometry (e.g. a route waypoint inside the circle)."""


def printed_steps(waypoints: np.ndarray, obstacle: Obstacle, kappa_max: float, leg: int,
                  c2: str = "exact", eta_form: str = "printed") -> PrintedSteps:
    """Steps a-o of section 4.1 for the obstacle crossing route leg ``leg``."""
    W = np.asarray(waypoints, dtype=float)
    Wi, Wf = W[leg], W[leg + 1]
    Wh = W[leg - 1] if leg > 0 else None
    Wg = W[leg + 2] if leg + 2 < len(W) else None
    C, R = obstacle.center, obstacle.safety_radius
    L = math.hypot(*(Wf - Wi))
    u = leg_direction(Wi, Wf)  # eq. (29)
    n = np.array([-u[1], u[0]])  # left normal
    # step a: contact points of the line W_i W_f with the safety circle
    along = float(np.dot(C - Wi, u))
    e = float(np.dot(C - Wi, n))  # signed lateral offset of the centre
    half = math.sqrt(max(R * R - e * e, 0.0))
    t1, t2 = along - half, along + half
    if t1 <= 0.0 or t2 >= L:
        raise StepsNotApplicable("a route waypoint lies inside the safety circle: the printed steps need "
                                 "both contact points Pc1, Pc2 on the leg")
    Pc1, Pc2 = Wi + t1 * u, Wi + t2 * u
    # steps b-c: tangent points parallel to the route and the one nearer the route
    d_left, d_right = abs(e + R), abs(e - R)
    if d_left <= d_right:
        Pt, side, d_p = C + R * n, "left", d_left
    else:
        Pt, side, d_p = C - R * n, "right", d_right
    # steps d-g: eq. (21) and eq. (19) at both ends
    Pm_i = 0.5 * (Wi + Pc1)
    Pm_f = 0.5 * (Wf + Pc2)
    gamma_m_i = gamma_m(d_p, math.hypot(*(Pm_i - Wi)))  # eq. (21)
    gamma_m_f = gamma_m(d_p, math.hypot(*(Pm_f - Wf)))
    dm_i = corner_d(gamma_m_i, kappa_max, c2)
    dm_f = corner_d(gamma_m_f, kappa_max, c2)
    d_pi2 = d_half_pi(kappa_max, constants(c2)[3])  # eq. (22)
    half_chord = math.hypot(*(Pc2 - Pc1)) / 2.0
    a_i = a_eq27(half_chord, dm_i)  # eq. (27)
    a_f = a_eq27(half_chord, dm_f)  # eq. (28)
    W0, W1, W2, W3 = printed_waypoints(Wi, Wf, Pc1, Pc2, Pt, u, d_pi2, a_i, a_f)  # eqs. (23)-(26)
    # steps j-k: eq. (30)
    eta = d_eta = None
    if Wh is not None:
        eta = eta_eq30(Wh, Wi, Wf, eta_form)
        d_eta = corner_d(eta, kappa_max, c2) if eta > 0 else 0.0
    steps = PrintedSteps(leg, u, Pc1, Pc2, Pt, side, d_p, gamma_m_i, dm_i, gamma_m_f, dm_f, d_pi2, a_i,
                         a_f, W0, W1, W2, W3, eta, d_eta or 0.0, None, 0.0)
    # step l: check (31)
    if check_31(W0, Wi, dm_i, steps.d_eta):
        steps.failed_check = 31
        return steps
    # steps m-o: eqs. (32)-(33), and removal of W3
    def fails_33(last: np.ndarray) -> bool:
        if Wg is not None:
            steps.alpha = alpha_eq32(last, Wf, Wg)  # eq. (32)
            steps.d_alpha = corner_d(steps.alpha, kappa_max, c2) if steps.alpha > 0 else 0.0
        return check_33(Wf, last, dm_f, steps.d_alpha)  # eq. (33)

    if fails_33(W3):
        steps.removed_w3 = True  # step o.a
        if fails_33(W2):  # steps o.b-o.c
            steps.failed_check = 33
    return steps


class G2CBSPaper(Method):
    """The seed paper's strategy as printed (steps a-p), G2CBS errata E1-E2 mended; see the module doc."""

    name = "g2cbs-paper"
    parameters = {
        "c2": Param("exact", "eq. (16): 'exact' (c1+1)(c1+4) or the printed, rounded 'paper' 7.2364",
                    choices=("exact", "paper")),
        "eta": Param("printed", "eq. (30): 'printed' (angle between W_h - W_i and W_f - W_i) or "
                     "'deflection' (the turn at W_i, as eq. 20)", choices=("printed", "deflection")),
    }
    capabilities = Capabilities(multiple_obstacles=False, continuity="G2")

    def _plan(self, scenario: Scenario) -> PlanResult:
        W = scenario.waypoints
        kappa = scenario.kappa_max
        c2 = self.params["c2"]
        crossing = [(crossed_leg(W, o), k, o) for k, o in enumerate(scenario.obstacles)]
        crossing = [x for x in crossing if x[0] is not None]
        info: dict = {"intermediate_waypoints": np.zeros((0, 2)), "removed_w3": False, "d": {},
                      "failed_check": None}
        if len(crossing) > 1:
            return PlanResult("failed", None, f"the printed strategy avoids one obstacle; {len(crossing)} "
                              "safety circles cross the route", info)
        if not crossing:
            return self._smooth(W, kappa, c2, info, "no safety circle crosses the route: route smoothed")
        leg, k, obstacle = crossing[0]
        try:
            st = printed_steps(W, obstacle, kappa, leg, c2, self.params["eta"])
        except StepsNotApplicable as exc:
            return PlanResult("failed", None, str(exc), info)
        info.update(intermediate_waypoints=st.intermediate_waypoints, removed_w3=st.removed_w3,
                    d=st.d_values(), failed_check=st.failed_check, leg=leg, obstacle=k, side=st.side,
                    Pc1=st.Pc1, Pc2=st.Pc2, Pt=st.Pt, eta=st.eta, alpha=st.alpha)
        if st.failed_check is not None:
            which = "||W0 - W_i|| < dm_i + d_eta" if st.failed_check == 31 else "||W_f - W2|| < dm_f + d_alpha"
            return PlanResult("infeasible", None, f"check ({st.failed_check}) {which}: no path for "
                              f"kappa_max = {kappa:g} 1/m", info)
        full = np.vstack([W[:leg + 1], st.intermediate_waypoints, W[leg + 1:]])
        info["waypoints"] = full
        return self._smooth(full, kappa, c2, info, "")

    @staticmethod
    def _smooth(W: np.ndarray, kappa: float, c2: str, info: dict, message: str) -> PlanResult:
        try:
            corners = smooth_corners(W, kappa, c2)
            path = path_from_corners(W, corners)
        except SmoothingError as exc:
            return PlanResult("failed", None, f"the printed waypoints cannot be smoothed: {exc}", info)
        info["corner_d"] = [c.d for c in corners]
        return PlanResult("ok", path, message, info)
