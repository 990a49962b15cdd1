"""``reference(scenario)``: the shortest curvature-bounded path a valid path could be, and a witness of it.

The constraint set is the one a ``valid`` path meets, slightly loosened so that the value is a lower bound on
every valid path: start and end at the route's end poses (exactly), curvature <= kappa_max (1 + KAPPA_RTOL),
outside every safety circle shrunk by CLEARANCE_TOL (the harness's validity tolerances), every checked
waypoint within its tolerance (``benchmark.fidelity``), G1 joints allowed. docs/reference.md gives the
method and the proofs; in short:

* ``length_ref`` is the largest of several relaxations, each solved to its global optimum: the free-plane
  Dubins path, the one-circle problem for each circle alone (when its exactness conditions hold), the taut
  string (no curvature limit) around the circles, and the tour of the checked waypoints' tolerance discs.
  Each drops constraints, so each is a lower bound; ``kind`` is ``exact`` when the optimal path of one of
  them satisfies every constraint (then it is the optimum), else ``bound``.
* ``feasible``: a witness path with >= 1 cm clearance was built (on circles grown by 1 cm) and verified on the
  exact geometry (``witness.verify``); ``path`` is that witness, its pieces ``Line``/``Arc``.

Units: metres, radians, 1/m; the scenario's frame.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

from benchmark.fidelity import FidelityError, route_criterion
from methods.dubins import shortest_path
from methods.geometry import Path
from scenarios import Scenario

from .arcs import segments_clearance, to_path
from .single import _dubins_segments, candidates, regime_margin
from .taut import disjoint_subset, taut_many, tour_bound
from .witness import WITNESS_CLEARANCE, connect, roadmap, verify

__all__ = ["CLEARANCE_TOL", "KAPPA_RTOL", "Reference", "ReferenceError", "reference", "REFERENCE_COLUMNS",
           "reference_columns"]

#: the harness's validity tolerances, by which the reference's constraint set is loosened
CLEARANCE_TOL = 1e-6  # m
KAPPA_RTOL = 1e-6
#: the columns ``reference_columns`` returns, with their units
REFERENCE_COLUMNS: dict[str, str] = {"length_ref": "m", "length_taut": "m", "length_excess": "m",
                                     "reference_kind": "-", "reference_feasible": "bool",
                                     "false_infeasible": "bool"}


class ReferenceError(ValueError):
    """Bad input to the reference (not a Scenario, a corridor that is not a finite number >= 0, ...)."""


@dataclass(frozen=True)
class Reference:
    """The physical reference of one scenario.

    length_ref (m): a lower bound on the length of every valid path (its exact value when kind is
    "exact"; +inf when no valid path can exist, e.g. a route end inside a safety circle). kind: "exact" or
    "bound". length_taut (m): the same problem without the curvature limit (info["taut_kind"] says whether
    exact or a bound). feasible: a witness with >= 1 cm clearance was built and verified. path: that witness
    (Line and Arc pieces) or None. info: how it was found (the relaxations' values, the winning class, ...).
    """

    length_ref: float
    kind: str
    length_taut: float
    feasible: bool
    path: Path | None
    info: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self):
        if self.kind not in ("exact", "bound"):
            raise ReferenceError(f"kind must be 'exact' or 'bound', got {self.kind!r}")
        object.__setattr__(self, "info", MappingProxyType(dict(self.info)))

    def __reduce__(self):  # a read-only mapping does not pickle: rebuild from a plain dict
        return (Reference, (self.length_ref, self.kind, self.length_taut, self.feasible, self.path,
                            dict(self.info)))


def _poses(sc: Scenario) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    (x0, y0), (x1, y1) = sc.waypoints[0].tolist(), sc.waypoints[-1].tolist()
    return (x0, y0, sc.start_heading), (x1, y1, sc.end_heading)


def _meets(segs, circles, W, checked, tols, tol: float = 1e-9) -> bool:
    """Whether segments clear the circles and pass every checked waypoint within its tolerance."""
    if segments_clearance(segs, circles) < -tol:
        return False
    if not checked:
        return True
    path = to_path(segs)
    return path is not None and all(path.min_distance(W[i]) <= t for i, t in zip(checked, tols, strict=True))


def _one_circle(A, B, rho: float, circle, exact_ok: bool) -> tuple[float, tuple, str, bool] | None:
    """Shortest candidate around one circle (length, segments, class, certified exact) or None."""
    best = None
    for c in candidates(A, B, rho, circle):
        if c.clearance >= -1e-9 and (best is None or c.length < best.length):
            best = c
    if best is None:
        return None
    exact = exact_ok and regime_margin(A, B, rho, best.length) > 0.0
    return best.length, best.segments, best.cls, exact


def reference(scenario: Scenario, corridor: float | None = None) -> Reference:
    """The physical reference of ``scenario`` (see the module docstring); ``corridor`` is the route-fidelity
    corridor half-width w (m), default the scenario's largest safety radius."""
    if not isinstance(scenario, Scenario):
        raise ReferenceError(f"reference needs a Scenario, got {type(scenario).__name__}")
    try:
        crit = route_criterion(scenario, corridor)
    except FidelityError as e:
        raise ReferenceError(str(e)) from None
    W = scenario.waypoints.tolist()
    checked, tols = list(crit.checked), list(crit.tolerances)
    A, B = _poses(scenario)
    kappa = scenario.kappa_max
    rho_lb = 1.0 / (kappa * (1.0 + KAPPA_RTOL))
    circles = [(float(o.center[0]), float(o.center[1]), o.safety_radius - CLEARANCE_TOL)
               for o in scenario.obstacles]
    info: dict[str, Any] = {"checked": len(checked), "circles": len(circles)}
    for cx, cy, R in circles:
        if math.hypot(A[0] - cx, A[1] - cy) < R or math.hypot(B[0] - cx, B[1] - cy) < R:
            info["reason"] = "a route end lies inside a safety circle: no valid path exists"
            return Reference(math.inf, "exact", math.inf, False, None, info)
    lb, kind, how = _lower_bound(A, B, rho_lb, circles, W, checked, tols, info)
    taut, taut_kind = _taut(circles, info)
    info["taut_kind"] = taut_kind
    info["winner"] = how
    feasible, path = _witness(scenario, A, B, checked, tols, info)
    return Reference(lb, kind, taut, feasible, path, info)


def _lower_bound(A, B, rho_lb, circles, W, checked, tols, info) -> tuple[float, str, str]:
    """The largest relaxation value, and "exact" when an optimal path of one relaxation meets every
    constraint (the relaxations' values go to info["relaxations"])."""
    a, b = (A[0], A[1]), (B[0], B[1])
    free = shortest_path(A, B, rho_lb)
    values = {"dubins": free.length, "taut": taut_many(a, b, circles)}
    info["relaxations"] = values
    if checked:
        discs = [(W[i][0], W[i][1], t) for i, t in zip(checked, tols, strict=True)]
        values["tour"], info["tour_orders"] = tour_bound(a, b, discs)
    if (free.path is None and not checked) or (free.path is not None and _meets(_dubins_segments(free), circles,
                                                                                W, checked, tols)):
        return free.length, "exact", "dubins"
    exact_hit: tuple[float, str] | None = None
    # the one-circle problem of each circle alone: exact (on its own) when the conditions of
    # docs/reference.md hold: R >= rho and the heading budget
    for j, circle in enumerate(circles):
        res = _one_circle(A, B, rho_lb, circle, exact_ok=circle[2] >= rho_lb)
        if res is None or not res[3]:
            continue
        values[f"circle{j}"] = res[0]
        if _meets(res[1], circles, W, checked, tols) and (exact_hit is None or res[0] > exact_hit[0]):
            exact_hit = (res[0], f"circle{j}:{res[2]}")
    best_name = max(values, key=values.__getitem__)
    if exact_hit is not None:
        if exact_hit[0] >= values[best_name] - 1e-9:
            return exact_hit[0], "exact", exact_hit[1]
        # an optimum below another relaxation's bound would be a contradiction: report it, keep the bound
        info["inconsistent"] = f"{exact_hit[1]} = {exact_hit[0]!r} < {best_name} = {values[best_name]!r}"
    return values[best_name], "bound", best_name


def _taut(circles, info) -> tuple[float, str]:
    """length_taut from the relaxations computed for the lower bound: the taut string around the circles
    (exact when they are disjoint), with the tour of the checked discs as a further bound when there are any."""
    values = info["relaxations"]
    exact = len(disjoint_subset(circles)) == len(circles)
    if "tour" in values:
        return max(values["taut"], values["tour"]), "bound"
    return values["taut"], "exact" if exact else "bound"


def _witness(sc: Scenario, A, B, checked, tols, info) -> tuple[bool, Path | None]:
    """A verified witness with >= 1 cm clearance: the best path of the exact constructions on circles grown
    by 1 cm, else the layered roadmap."""
    rho = 1.0 / sc.kappa_max
    grown = [(float(o.center[0]), float(o.center[1]), o.safety_radius + WITNESS_CLEARANCE + 1e-9)
             for o in sc.obstacles]
    W = sc.waypoints.tolist()
    for cx, cy, R in grown:
        if math.hypot(A[0] - cx, A[1] - cy) < R or math.hypot(B[0] - cx, B[1] - cy) < R:
            info["witness"] = "a route end lies within 1 cm of a safety circle"
            return False, None
    tried = []
    if not checked:
        con = connect(A, B, rho, grown)
        if con is not None:
            tried.append(con)
    if not tried:
        rm = roadmap(A, B, rho, grown, W, checked)
        if rm is not None:
            tried.append(rm)
    for length, segs in sorted(tried, key=lambda t: t[0]):
        path = to_path(segs)
        v = verify(path, A, B, sc.kappa_max, sc.obstacles, sc.waypoints, checked, tols)
        if v.ok:
            info["witness"] = f"verified, clearance {v.clearance:.6g} m"
            info["witness_length"] = length
            return True, path
        info["witness"] = f"rejected: {v.reason}"
    info.setdefault("witness", "none found")
    return False, None


def reference_columns(scenario: Scenario, ref: Reference, status: str, length: float | None) -> dict[str, Any]:
    """The reference's columns for one harness row (``REFERENCE_COLUMNS``): ``length_excess`` = length -
    length_ref (m; NaN without a path or a finite reference), ``false_infeasible``: the method said
    infeasible or failed although the reference found a feasible path."""
    if not isinstance(ref, Reference):
        raise ReferenceError(f"reference_columns needs a Reference, got {type(ref).__name__}")
    L = math.nan if length is None else float(length)
    excess = L - ref.length_ref if (math.isfinite(L) and math.isfinite(ref.length_ref)) else math.nan
    return {"length_ref": ref.length_ref, "length_taut": ref.length_taut, "length_excess": excess,
            "reference_kind": ref.kind, "reference_feasible": bool(ref.feasible),
            "false_infeasible": bool(ref.feasible and status in ("infeasible", "failed"))}
