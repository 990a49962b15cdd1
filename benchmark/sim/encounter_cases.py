"""The seed paper's five cases scaled to the modelled vehicle, for the encounter (issue 16).

The paper bounds the curvature at kappa_max = 0.5-1 1/m (turning radius 1-2 m); the vehicle's tightest
steady turn is R_min = 15.2 m. Each case is scaled geometrically (every length times f: waypoints, obstacle
centres, radii and margins; kappa_max divided by f; the same similarity as the tracking report's
``scaled_scenario``, tested equal) so that kappa_max = 1/(kappa_factor R_min), the ``encounter`` family's
curvature bound: f = kappa_case kappa_factor R_min (never below 1). With the default factor 1.25 this is the
tracking report's "flyable" scaling (80 % of the vehicle's steady-turn curvature).
"""

from __future__ import annotations

import math

from scenarios import Obstacle, Scenario, case_names, load_case

from .vehicle import get_vehicle

__all__ = ["scale_scenario", "scaled_paper_cases"]


def scale_scenario(scenario: Scenario, factor: float) -> Scenario:
    """``scenario`` with every length times ``factor`` (> 0) and kappa_max divided by it, named
    ``<name>-x<factor>`` with ``meta["scaled_by"]``."""
    if not (isinstance(factor, (int, float)) and math.isfinite(factor) and factor > 0):
        raise ValueError(f"scale factor must be a finite number > 0, got {factor!r}")
    obs = [Obstacle(o.center * factor, o.radius * factor, o.margin * factor) for o in scenario.obstacles]
    return Scenario(scenario.waypoints * factor, obs, scenario.kappa_max / factor,
                    name=f"{scenario.name}-x{factor:.3g}", speed=scenario.speed,
                    meta=dict(scenario.meta, scaled_by=factor))


def scaled_paper_cases(vehicle: str = "remus100", kappa_factor: float = 1.25) -> list[Scenario]:
    """The paper's cases scaled to ``vehicle`` (a ``benchmark.sim.vehicle`` parameter set name), in case
    order; each is named with its scale (``paper-I-x9.49``), flies at the vehicle's U, and has
    ``meta["family"] = "paper"``."""
    v = get_vehicle(vehicle)
    if not (isinstance(kappa_factor, (int, float)) and kappa_factor >= 1.0):
        raise ValueError(f"kappa_factor must be a number >= 1, got {kappa_factor!r}")
    out = []
    for name in case_names():
        sc = load_case(name)
        f = max(1.0, sc.kappa_max * kappa_factor * v.min_turn_radius)
        scaled = scale_scenario(sc, f)
        out.append(scaled.with_(speed=v.U, meta={**scaled.meta, "family": "paper", "vehicle": v.name}))
    return out
