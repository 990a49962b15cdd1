"""The seed paper's five cases scaled to the modelled vehicle, for the encounter (issue 16).

The paper bounds the curvature at kappa_max = 0.5-1 1/m (turning radius 1-2 m); the vehicle's tightest
steady turn is R_min = 15.2 m. Each case is scaled (every length times f, kappa_max divided by f, with the
tracking report's ``scaled_scenario``) so that kappa_max = 1/(kappa_factor R_min), the ``encounter``
family's curvature bound: f = kappa_case kappa_factor R_min (never below 1). With the default factor 1.25
this is the tracking report's "flyable" scaling (80 % of the vehicle's steady-turn curvature).
"""

from __future__ import annotations

from benchmark.tracking_report import scaled_scenario
from benchmark.vehicle import get_vehicle
from scenarios import Scenario, case_names, load_case

__all__ = ["scaled_paper_cases"]


def scaled_paper_cases(vehicle: str = "remus100", kappa_factor: float = 1.25) -> list[Scenario]:
    """The paper's cases scaled to ``vehicle`` (a ``benchmark.vehicle`` parameter set name), in case order;
    each keeps its name with the scale appended (``paper-I-x9.49``) and ``meta["scaled_by"]``; its speed is
    the vehicle's U."""
    v = get_vehicle(vehicle)
    if not kappa_factor >= 1.0:
        raise ValueError(f"kappa_factor must be >= 1, got {kappa_factor!r}")
    out = []
    for name in case_names():
        sc = load_case(name)
        f = max(1.0, sc.kappa_max * kappa_factor * v.min_turn_radius)
        out.append(scaled_scenario(sc, f).with_(speed=v.U, meta={**sc.meta, "scaled_by": f, "family": "paper",
                                                                  "vehicle": v.name}))
    return out
