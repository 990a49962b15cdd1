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
* Locality (``locality="local"``, the default): the detour leaves the route as late and rejoins it as soon
  as it can, as the paper's local detour does. A *held* waypoint (``methods.holding``: interior, farther
  than R + 3/kappa_max from every safety circle's centre) is never merged with W0/W3 nor cut: it keeps its
  own G2CBS corner, so a survey's lane ends stay on the path. When no such detour fits, the detour that may
  merge with or cut a held waypoint is kept if it still passes every held waypoint within its tolerance
  (``methods.holding.held_excess``; ``info["held_fallback"]``). ``locality="free"`` lets the detour merge
  with or cut any interior waypoint (the behaviour before; shorter paths that may skip a lane end).

Modules: ``route`` (one planning pass: checks, crossings, groups' candidates, corner cuts), ``groups``
(grouping, windows, sides, candidates, assembly), ``detour`` (the closed-form placement of one detour),
``certify`` (smoothing and clearance certificate), ``chains``, ``frames``, ``bounds`` (their geometry).

Units: metres, radians, 1/m. Frames: world; leg frames as in ``methods.g2cbs.frames``.
"""

from __future__ import annotations

import numpy as np

from scenarios import Scenario

from ..base import Capabilities, Method, Param, PlanResult
from ..holding import held_excess, held_flags
from . import design_kernel
from .chains import chain_table, save_scalar
from .errors import AvoidanceInfeasible
from .route import Avoidance, plan_route

__all__ = ["Avoidance", "AvoidanceInfeasible", "G2CBSCorrected", "avoidance_waypoints", "plan_avoidance"]


# -- public API -----------------------------------------------------------------------------------------------

_SIDES = ("paper", "left", "right")
_POLICIES = ("min", "max-fit")
_C2 = ("exact", "paper")
_LOCALITY = ("local", "free")


def plan_avoidance(scenario: Scenario, side: str = "paper", d_policy: str = "min", c2: str = "exact",
                   locality: str = "local") -> Avoidance:
    """The certified construction for ``scenario``; raises ``AvoidanceInfeasible`` with the reason."""
    if side not in _SIDES:
        raise ValueError(f"side must be one of {_SIDES}, got {side!r}")
    if d_policy not in _POLICIES:
        raise ValueError(f"d_policy must be one of {_POLICIES}, got {d_policy!r}")
    if c2 not in _C2:
        raise ValueError(f"c2 must be one of {_C2}, got {c2!r}")
    if locality not in _LOCALITY:
        raise ValueError(f"locality must be one of {_LOCALITY}, got {locality!r}")
    W = np.array(scenario.waypoints, dtype=float)
    kappa = float(scenario.kappa_max)
    if locality == "free":
        return plan_route(W, scenario.obstacles, kappa, side, d_policy, c2)
    try:
        return plan_route(W, scenario.obstacles, kappa, side, d_policy, c2, hold=True)
    except AvoidanceInfeasible as local_fail:
        if not any(held_flags(W, scenario.obstacles, kappa)):
            raise
        # fallback: a detour that may merge with or cut a held waypoint, kept when it still passes every
        # held waypoint within its tolerance (methods.holding.held_excess)
        try:
            av = plan_route(W, scenario.obstacles, kappa, side, d_policy, c2)
        except AvoidanceInfeasible:
            raise local_fail from None
        excess = held_excess(av.path(), W, scenario.obstacles, kappa)
        if excess > 0.0:
            raise AvoidanceInfeasible(f"{local_fail.reason}; a detour replacing a held waypoint exists but "
                                      f"misses it by {excess:.3g} m beyond its tolerance") from None
        av.info["held_fallback"] = True
        return av


def avoidance_waypoints(scenario: Scenario, **params) -> tuple[np.ndarray, dict]:
    """The full polyline (m) the ``g2cbs`` method smooths: the route's waypoints with the detour waypoints
    inserted (first and last route waypoints kept; a waypoint may be replaced when the strategy cuts a route
    corner or merges W0/W3 into it), and an info dict (per obstacle group: leg, members, side, h, theta1,
    theta2, intermediate waypoints, d values; the certified clearance lower bound).

    ``params``: ``side`` ("paper" | "left" | "right"), ``d_policy`` ("min" | "max-fit"), ``c2`` ("exact" |
    "paper"), ``locality`` ("local" | "free"). Raises ``AvoidanceInfeasible`` (a ``SmoothingError``, hence
    ``ValueError``) with the reason when the construction cannot fit.
    """
    unknown = set(params) - {"side", "d_policy", "c2", "locality"}
    if unknown:
        raise ValueError(f"avoidance_waypoints has no parameter(s) {sorted(unknown)}; allowed: side, d_policy, c2, "
                         "locality")
    av = plan_avoidance(scenario, **params)
    return av.waypoints.copy(), av.info


class G2CBSCorrected(Method):
    """The corrected G2CBS avoidance strategy: certified intermediate waypoints, then G2CBS smoothing."""

    name = "g2cbs"
    capabilities = Capabilities(multiple_obstacles=True, continuity="G2", needs_setup=True)
    parameters = {
        "side": Param("paper", "detour side: 'paper' = the smaller d_p (away from the centre) first, then the "
                      "other; 'left' / 'right' of the leg only", choices=_SIDES),
        "d_policy": Param("min", "corner distance d: 'min' = eq. (19); 'max-fit' = the largest d the legs "
                          "allow, pulled back towards eq. (19) until the clearance is certified",
                          choices=_POLICIES),
        "c2": Param("exact", "constant c2 of eq. (16): 'exact' (c1+1)(c1+4) or the printed 'paper' 7.2364",
                    choices=_C2),
        "locality": Param("local", "'local' = the detour never merges with or cuts a held waypoint (interior, "
                          "farther than R + 3/kappa_max from every safety circle's centre: methods.holding); "
                          "'free' = it may merge with or cut any interior waypoint", choices=_LOCALITY),
    }

    def setup(self) -> None:
        chain_table(self.params["c2"])
        save_scalar(1.0, self.params["c2"])
        design_kernel.warm_up()  # compile or load the design's kernel here, not in the first plan

    def _plan(self, scenario: Scenario) -> PlanResult:
        try:
            av = plan_avoidance(scenario, **self.params)
        except AvoidanceInfeasible as e:
            return PlanResult("infeasible", None, e.reason, {})
        path = av.path()
        return PlanResult("ok", path, "", {**av.info, "waypoints": av.waypoints.tolist()})
