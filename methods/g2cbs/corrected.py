"""The corrected G2CBS avoidance strategy (method ``g2cbs``): the seed paper's idea, intermediate waypoints
around the obstacle then G2CBS smoothing, with the waypoints placed so that the smoothed curve is certified.

Construction (``docs/g2cbs-corrected.md`` has the derivation and every departure from eqs. 21-33):

* Per obstacle group, in the frame of the route leg it crosses (x along the leg, y towards the detour
  side): a trapezoid W0 (on the leg), W1, W2 (on the offset line y = h), W3 (on the leg), climb angle
  theta1 at W0/W1 and descent angle theta2 at W2/W3. W0 may coincide with the leg's first waypoint and W3
  with its last (the paper's "remove W3", step o), when that waypoint is an interior one.
* The curve of a G2CBS corner lies on the corner's side of the polygon inscribed in its spirals (the
  "chain", ``methods.g2cbs.chains.corner_chain``); the chains at W1 and W2 with the climb/descent lines form a
  convex inner boundary, and each circle is required to lie below all their supporting lines (a sufficient
  condition, linear in W1, W2 and h). For each (theta1, theta2) on a grid the least h and the W positions
  follow in closed form; the pair with the shortest estimated path is taken first.
* Every candidate is smoothed and certified: each leg holds its corners (smooth_corners), the peak
  curvature of every corner is c4 sin(gamma/2) / (d cos^2(gamma/2)) <= kappa_max (erratum E5 of
  docs/errata.md, checked), the joints are G2, and every safety circle is cleared by the continuous
  curve, proved by rigorous lower bounds (convex hulls of de Casteljau halves) and, where those are not
  enough, by the exact distance.
* Several obstacles: processed along the route; those on one leg whose detours would overlap form one
  enclosing detour; an obstacle that crosses two legs, or that the smoothed route corner hits, is handled
  by cutting the route corner (the waypoint is replaced by points on its two legs) and planning again.

Modules: ``route`` (one planning pass: checks, crossings, groups' candidates, corner cuts), ``groups``
(grouping, windows, sides, candidates, assembly), ``detour`` (the closed-form placement of one detour),
``certify`` (smoothing and clearance certificate), ``chains``, ``frames``, ``bounds`` (their geometry).

Units: metres, radians, 1/m. Frames: world; leg frames as in ``methods.g2cbs.frames``.
"""

from __future__ import annotations

import numpy as np

from scenarios import Scenario

from ..base import Capabilities, Method, Param, PlanResult
from .chains import chain_table, save_scalar
from .errors import AvoidanceInfeasible
from .route import Avoidance, plan_route

__all__ = ["Avoidance", "AvoidanceInfeasible", "G2CBSCorrected", "avoidance_waypoints", "plan_avoidance"]


# -- public API -----------------------------------------------------------------------------------------------

_SIDES = ("paper", "left", "right")
_POLICIES = ("min", "max-fit")
_C2 = ("exact", "paper")


def plan_avoidance(scenario: Scenario, side: str = "paper", d_policy: str = "min", c2: str = "exact") -> Avoidance:
    """The certified construction for ``scenario``; raises ``AvoidanceInfeasible`` with the reason."""
    if side not in _SIDES:
        raise ValueError(f"side must be one of {_SIDES}, got {side!r}")
    if d_policy not in _POLICIES:
        raise ValueError(f"d_policy must be one of {_POLICIES}, got {d_policy!r}")
    if c2 not in _C2:
        raise ValueError(f"c2 must be one of {_C2}, got {c2!r}")
    W = np.array(scenario.waypoints, dtype=float)
    return plan_route(W, scenario.obstacles, float(scenario.kappa_max), side, d_policy, c2)


def avoidance_waypoints(scenario: Scenario, **params) -> tuple[np.ndarray, dict]:
    """The full polyline (m) the ``g2cbs`` method smooths: the route's waypoints with the detour waypoints
    inserted (first and last route waypoints kept; a waypoint may be replaced when the strategy cuts a route
    corner or merges W0/W3 into it), and an info dict (per obstacle group: leg, members, side, h, theta1,
    theta2, intermediate waypoints, d values; the certified clearance lower bound).

    ``params``: ``side`` ("paper" | "left" | "right"), ``d_policy`` ("min" | "max-fit"), ``c2`` ("exact" |
    "paper"). Raises ``AvoidanceInfeasible`` (a ``SmoothingError``, hence ``ValueError``) with the reason when
    the construction cannot fit.
    """
    unknown = set(params) - {"side", "d_policy", "c2"}
    if unknown:
        raise ValueError(f"avoidance_waypoints has no parameter(s) {sorted(unknown)}; allowed: side, d_policy, c2")
    av = plan_avoidance(scenario, **params)
    return av.waypoints.copy(), av.info


class G2CBSCorrected(Method):
    """The corrected G2CBS avoidance strategy: certified intermediate waypoints, then G2CBS smoothing."""

    name = "g2cbs"
    capabilities = Capabilities(multiple_obstacles=True, continuity="G2")
    parameters = {
        "side": Param("paper", "detour side: 'paper' = the smaller d_p (away from the centre) first, then the "
                      "other; 'left' / 'right' of the leg only", choices=_SIDES),
        "d_policy": Param("min", "corner distance d: 'min' = eq. (19); 'max-fit' = the largest d the legs "
                          "allow, pulled back towards eq. (19) until the clearance is certified",
                          choices=_POLICIES),
        "c2": Param("exact", "constant c2 of eq. (16): 'exact' (c1+1)(c1+4) or the printed 'paper' 7.2364",
                    choices=_C2),
    }

    def setup(self) -> None:
        chain_table(self.params["c2"])
        save_scalar(1.0, self.params["c2"])

    def _plan(self, scenario: Scenario) -> PlanResult:
        try:
            av = plan_avoidance(scenario, **self.params)
        except AvoidanceInfeasible as e:
            return PlanResult("infeasible", None, e.reason, {})
        path = av.path()
        return PlanResult("ok", path, "", {**av.info, "waypoints": av.waypoints.tolist()})
