"""Families ``leg`` and ``leg-hard``: one straight leg, one obstacle on it.

These are the scenarios on which the physical reference (``benchmark.reference``) is exact, so a method's
length excess over it and its false "infeasible" verdicts mean the most here.

``leg``: a two-waypoint route of length ``leg_length`` (m) from the origin in a random heading; the obstacle's
centre sits at a fraction ``along`` of the leg with a lateral offset drawn in ``offset_ratio`` x R (R the
safety radius, radius + margin); kappa_max from ``kappa_set`` (1/m).

``leg-hard``: the same leg, but the safety circle lies ``end_gap`` (m) from one route end (the start or the
end, drawn with equal chance): |W - c| = R + end_gap for that end W, the centre on the leg's side of it
with the same lateral offset law. The vehicle must go round the circle and still leave (or arrive at) that
end along the leg, so whether a curvature-bounded path exists is in doubt.

Frame and units: metres, headings in radians CCW from +x, curvature in 1/m. Meta labels: ``along_ratio``
(foot point of the centre / leg length), ``offset_ratio`` (|offset| / R), ``end_gap`` (m, distance from the
nearer route end to the safety circle), ``kappa_rs`` (kappa_max R), and for ``leg-hard`` ``near_end``
("start" or "end").
"""

from __future__ import annotations

import math

import numpy as np

from ..model import Obstacle, Scenario, ScenarioError
from ._common import draw, draw_kappa
from ._registry import Family

__all__ = ["DEFAULTS", "DEFAULTS_HARD", "FAMILIES", "draw_leg", "draw_leg_hard"]

DEFAULTS = {
    "leg_length": (80.0, 200.0),       # m
    "along": (0.15, 0.85),             # foot point of the centre as a fraction of the leg
    "offset_ratio": (-0.95, 0.95),     # lateral offset of the centre / safety radius (signed: left of the leg > 0)
    "radius": 5.0,                     # obstacle physical radius, m
    "margin": 1.0,                     # safety margin, m
    "kappa_set": (0.2, 0.5, 1.0, 2.0),  # kappa_max drawn from this set, 1/m
    "heading": None,                   # heading of the leg (rad); None = uniform in [-pi, pi)
    "speed": 1.67,                     # m/s
}

DEFAULTS_HARD = {
    "leg_length": (80.0, 200.0),
    "end_gap": (0.2, 6.0),             # m between the safety circle and the nearer route end
    "offset_ratio": (-0.95, 0.95),
    "radius": 5.0,
    "margin": 1.0,
    "kappa_set": (0.2, 0.5, 1.0, 2.0),
    "heading": None,
    "speed": 1.67,
}


def _frame(rng: np.random.Generator, p: dict) -> tuple[float, float, float]:
    """Leg length (m) and the unit direction (ux, uy) of the leg."""
    L = draw(rng, p["leg_length"])
    if not L > 0:
        raise ScenarioError(f"leg_length must be > 0 m, got {p['leg_length']!r}")
    h = float(rng.uniform(-math.pi, math.pi)) if p["heading"] is None else float(p["heading"])
    return L, math.cos(h), math.sin(h)


def _safety(p: dict) -> float:
    R = float(p["radius"]) + float(p["margin"])
    if not (float(p["radius"]) > 0 and float(p["margin"]) >= 0):
        raise ScenarioError(f"radius must be > 0 m and margin >= 0 m, got {p['radius']!r}, {p['margin']!r}")
    return R


def _scenario(L, ux, uy, t, off, R, kappa, p, name, meta, extra) -> Scenario:
    c = (t * ux - off * uy, t * uy + off * ux)
    W = [[0.0, 0.0], [L * ux, L * uy]]
    gap = min(math.hypot(c[0], c[1]), math.hypot(c[0] - W[1][0], c[1] - W[1][1])) - R
    labels = {"along_ratio": t / L, "offset_ratio": abs(off) / R, "end_gap": gap, "kappa_rs": kappa * R}
    return Scenario(W, [Obstacle(c, p["radius"], p["margin"])], kappa, name=name, speed=p["speed"],
                    meta={**meta, **labels, **extra})


def draw_leg(rng: np.random.Generator, p: dict, name: str, meta: dict) -> Scenario:
    """One ``leg`` scenario (see the module docstring)."""
    L, ux, uy = _frame(rng, p)
    R = _safety(p)
    t = draw(rng, p["along"]) * L
    off = draw(rng, p["offset_ratio"]) * R
    kappa = draw_kappa(rng, p["kappa_set"])
    return _scenario(L, ux, uy, t, off, R, kappa, p, name, meta, {})


def draw_leg_hard(rng: np.random.Generator, p: dict, name: str, meta: dict) -> Scenario:
    """One ``leg-hard`` scenario (see the module docstring)."""
    L, ux, uy = _frame(rng, p)
    R = _safety(p)
    gap = draw(rng, p["end_gap"])
    off = draw(rng, p["offset_ratio"]) * R
    kappa = draw_kappa(rng, p["kappa_set"])
    at_start = bool(rng.random() < 0.5)
    if not (gap > 0 and abs(off) < R + gap):
        raise ScenarioError(f"end_gap must be > 0 m and |offset| < R + end_gap, got {gap!r}, {off!r}")
    along = math.sqrt((R + gap) ** 2 - off * off)  # the foot point's distance from the near end
    if along >= L:
        raise ScenarioError(f"a leg of {L:g} m is too short for a circle {gap:g} m from its end")
    t = along if at_start else L - along
    return _scenario(L, ux, uy, t, off, R, kappa, p, name, meta, {"near_end": "start" if at_start else "end"})


FAMILY = Family("leg", 5, "one straight 80-200 m leg, one obstacle at 0.15-0.85 of it (reference exact)",
                draw=draw_leg, defaults=DEFAULTS, default_n=300)
FAMILY_HARD = Family("leg-hard", 6, "one straight leg, the safety circle 0.2-6 m from a route end",
                     draw=draw_leg_hard, defaults=DEFAULTS_HARD, default_n=100)
#: both families of this module, in registration order
FAMILIES = (FAMILY, FAMILY_HARD)
