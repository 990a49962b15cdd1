"""What the two spline optimisers (``casadi-bspline``, ``convex-bspline``) share, each in one place: the
verification tolerances, the reference path (the corrected G2CBS path), the plan when no obstacle touches
the route, the detour guess used when there is no reference, and the end-ray parametrisation of the
spline's first and last three control points.

Units: metres, radians (CCW from +x), curvature 1/m.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from scenarios import Scenario

from ..base import ParameterError, PlanResult
from ..g2cbs import SmoothingError, smooth
from ..geometry import Path

if TYPE_CHECKING:
    from .window import Window

__all__ = ["CLEARANCE_TOL", "KAPPA_RTOL", "ReferencePath", "detour_points", "no_obstacle_result", "ray_controls",
           "unit", "verify_exact"]

#: an optimiser returns ok only for a path whose exact maximum curvature is at most kappa_max (1 + KAPPA_RTOL)
#: and whose exact clearance to every safety circle is at least -CLEARANCE_TOL (m): the benchmark's own
#: tolerances for a curvature violation and a safety violation (``benchmark.metrics.path_metrics``), so an
#: ok path is one the benchmark counts valid
KAPPA_RTOL = 1e-6
CLEARANCE_TOL = 1e-6


def unit(v: np.ndarray) -> np.ndarray:
    """``v`` (..., 2) scaled to unit length along its last axis (zero vectors stay zero)."""
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


def verify_exact(path: Path, obstacles, kappa_max: float) -> tuple[bool, float, float]:
    """(ok, exact max |curvature| (1/m), exact clearance (m)) of ``path`` against kappa_max and the obstacles'
    safety circles, ok within ``KAPPA_RTOL`` and ``CLEARANCE_TOL``."""
    kmax = path.max_curvature()
    clear = path.clearance(obstacles)
    return (kmax <= kappa_max * (1 + KAPPA_RTOL) and clear >= -CLEARANCE_TOL), kmax, clear


class ReferencePath:
    """The corrected G2CBS path (method ``g2cbs`` with constant ``c2``) of a scenario, or None when that
    method has no path for it or is not available: the optimisers' initial guess (``casadi-bspline``) and
    guide (``convex-bspline``). The method instance is built on first use."""

    def __init__(self, c2: str = "exact"):
        self.c2 = c2
        self._method = None

    def __call__(self, scenario: Scenario) -> Path | None:
        from .. import get_method

        try:
            if self._method is None:
                self._method = get_method("g2cbs", c2=self.c2)
            res = self._method.plan(scenario)
        except (ImportError, KeyError, ParameterError):  # g2cbs not available (or without a c2 parameter)
            return None
        return res.path if res.status == "ok" else None


def no_obstacle_result(scenario: Scenario, c2: str = "exact") -> PlanResult:
    """The plan of an optimiser when no obstacle touches the route (nor its smoothed corners): the
    G2CBS-smoothed route, verified (``verify_exact``). ``infeasible`` when G2CBS cannot smooth the route (a
    leg too short for its corners, a U-turn): the construction finds no path; ``failed`` when the smoothed
    route fails the verification (it should not: it would be a bug)."""
    try:
        path = smooth(scenario.waypoints, scenario.kappa_max, c2)
    except SmoothingError as e:
        return PlanResult("infeasible", None, f"no obstacle touches the route, and G2CBS cannot smooth it: {e}",
                          {"window": None})
    ok, kmax, clear = verify_exact(path, scenario.obstacles, scenario.kappa_max)
    info = {"window": None, "verified_max_curvature": kmax, "verified_clearance": clear}
    if not ok:
        return PlanResult("failed", None, f"the smoothed route fails the check: max curvature {kmax:.12g} 1/m "
                          f"(kappa_max {scenario.kappa_max}), clearance {clear:.3g} m", info)
    return PlanResult("ok", path, "no obstacle touches the route: the G2CBS-smoothed route", info)


def ray_controls(entry, t_entry, exit_, t_exit, a) -> tuple[list, list]:
    """The end-ray parametrisation: the spline's first three control points (P0, P1, P2) on the entry ray and
    its last three (P_{n-3}, P_{n-2}, P_{n-1}) on the exit ray, from the offsets a = (a0, a1, b0, b1) (m):
    P0 = entry, P1 = entry + a0 t_e, P2 = entry + (a0 + a1) t_e; P_{n-1} = exit, P_{n-2} = exit - b0 t_x,
    P_{n-3} = exit - (b0 + b1) t_x. For a clamped B-spline this gives the position, the heading and zero
    curvature at both ends (degree >= 2), whatever offsets >= 0: the spline joins the straight legs G2. The
    arithmetic is generic: numpy arrays, or an optimiser's symbolic expressions (CasADi, CVXPY)."""
    a0, a1, b0, b1 = a[0], a[1], a[2], a[3]
    head = [entry, entry + a0 * t_entry, entry + (a0 + a1) * t_entry]
    tail = [exit_ - (b0 + b1) * t_exit, exit_ - b0 * t_exit, exit_]
    return head, tail


def detour_points(scenario: Scenario, window: Window | None = None, base: str = "route",
                  side: float | None = None) -> np.ndarray:
    """The detour guess, for a window without a reference path (or as a second opinion): the route
    (``base="route"``, within the window if given) or the window's entry-exit chord (``base="chord"``)
    densely sampled (m), every sample inside a safety circle times 1.05 moved out onto it. ``side=None``:
    radially (on the side the line passes the centre; right of the line through it); ``side=+1`` / ``-1``:
    across the line to its left / right (the far crossing of the circle along the line's normal). Its
    curvature is not bounded: it only orients constraints or starts a solver."""
    route = Path.from_polyline(np.asarray(scenario.waypoints, dtype=float))
    if window is None:
        pts = route.sample(max(route.length / 400.0, 1e-3))
        obstacles = scenario.obstacles
    elif base == "chord":
        pts = window.entry + np.linspace(0.0, 1.0, 241)[:, None] * (window.exit - window.entry)
        obstacles = window.obstacles
    else:
        pts = route.point_at(np.linspace(window.entry_s, window.exit_s, 241))
        obstacles = window.obstacles
    for ob in obstacles:
        c, R = np.asarray(ob.center, dtype=float), 1.05 * ob.safety_radius
        rel = pts - c
        d = np.linalg.norm(rel, axis=1)
        inside = d < R
        if not np.any(inside):
            continue
        k = np.nonzero(inside)[0]
        tangent = unit(pts[np.minimum(k + 1, len(pts) - 1)] - pts[np.maximum(k - 1, 0)])
        left = np.stack([-tangent[:, 1], tangent[:, 0]], axis=1)
        if side is None:  # points at (numerically) the centre are pushed to the right of their leg
            dirs = np.where((d[k] > 1e-9 * R)[:, None], rel[k] / np.maximum(d[k], 1e-300)[:, None], -left)
            pts[k] = c + R * dirs
        else:  # p + t n with |p + t n - c| = R, the larger root t (n the normal towards the side)
            n = side * left
            b = np.einsum("ij,ij->i", rel[k], n)
            pts[k] = pts[k] + (-b + np.sqrt(np.maximum(b * b - (d[k] ** 2 - R * R), 0.0)))[:, None] * n
    keep = np.concatenate([[True], np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-9])
    return pts[keep]
