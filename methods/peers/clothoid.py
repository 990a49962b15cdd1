"""``clothoid-g2``: a G2 clothoid detour through pass points beside the obstacles, fitted with pyclothoids.

Each planned section of each avoidance window (``methods.peers.route``: the stretches between the window's
ends and the G2CBS corners of the checked waypoints inside it; poses on the legs with zero curvature, where
the G2CBS-smoothed route continues straight) is replaced by a chain of G2 clothoid fits
(``pyclothoids.SolveG2``: three clothoids matching position, heading and curvature at both ends) through one
pass point per obstacle beside the section's route. A pass point lies on the line through the obstacle's
centre normal to the route, at ``R + delta`` from the centre on one side, with the route's heading there and a
curvature chosen among three rules: zero, the curvature of the circle of radius ``R + delta`` about the centre
(turning round the obstacle, capped at kappa_max), or the mean of the end curvatures of the two G1 Hermite
clothoids (``Clothoid.G1Hermite``) into and out of the point.

The search (small, exhaustive): every side combination (at most ``max_combinations``, the sides away from
the centres first), ``n_offsets`` offsets delta geometrically spaced in [``offset_min``, ``offset_max``]
turning radii, and the three curvature rules; the direct fit without pass points is tried too. Candidates
are checked in order of length on their exact geometry (``methods.geometry.Clothoid``): max |kappa| =
max(|k0|, |k1|) per clothoid (curvature is linear in arc length) against kappa_max, then the distance from
every obstacle centre minimised over the continuous clothoids against the safety radius. The shortest
candidate that passes is kept; none passing gives ``failed`` with the counts of what rejected them.

Units: metres, radians (CCW from +x), curvature 1/m.
"""

from __future__ import annotations

import itertools
import math
from typing import Any, ClassVar

import numpy as np

from methods import Capabilities, Method, Param, PlanResult
from methods.geometry import Clothoid, GeometryError
from methods.spline.window import WindowError, choose_windows, point_at_station, project_to_route
from scenarios import Scenario

from .route import KAPPA_RTOL, Section, install_hint, plan_windows, smoothed_route

__all__ = ["ClothoidG2", "CURVATURE_RULES", "fit_g2"]

CURVATURE_RULES: tuple[str, ...] = ("zero", "circle", "hermite")
#: a fit whose end misses the target pose by more than this (m, rad) is rejected
_FIT_TOL = 1e-7


def fit_g2(pc, a: tuple, b: tuple) -> list[Clothoid] | None:
    """The three clothoids of ``pyclothoids.SolveG2`` from pose-with-curvature ``a`` = (x, y, heading, kappa)
    to ``b`` as exact ``Clothoid`` pieces (zero-length ones dropped), or None when the solver returns
    non-finite values or an end that misses ``b`` by more than 1e-7 m / rad."""
    out = []
    for c in pc.SolveG2(*a, *b):
        x0, y0, t0, k0, dk, L = c.Parameters
        if not all(math.isfinite(v) for v in (x0, y0, t0, k0, dk, L)) or L < 0.0:
            return None
        if L > 1e-12:
            try:
                out.append(Clothoid((x0, y0), t0, k0, dk, L))
            except GeometryError:
                return None
    if not out:
        return None
    end = out[-1]
    e = end.end
    if (math.hypot(e[0] - b[0], e[1] - b[1]) > _FIT_TOL
            or abs(math.remainder(end.end_heading - b[2], 2.0 * math.pi)) > _FIT_TOL):
        return None
    return out


def _clear(pieces: list[Clothoid], circles: list[tuple[float, float, float]]) -> bool:
    """Every clothoid outside every safety circle (exact distance; a disc about each piece's midpoint of
    radius L/2 holds the piece, so circles beyond it are skipped)."""
    for p in pieces:
        mid = p.point_at(0.5 * p.length)[0]
        for cx, cy, R in circles:
            if math.hypot(cx - mid[0], cy - mid[1]) - 0.5 * p.length >= R:
                continue
            if p.min_distance((cx, cy)) < R:
                return False
    return True


class ClothoidG2(Method):
    """G2 clothoid detours fitted by pyclothoids (see the module docstring)."""

    name: ClassVar[str] = "clothoid-g2"
    capabilities: ClassVar[Capabilities] = Capabilities(multiple_obstacles=True, continuity="G2")
    parameters: ClassVar[dict[str, Param]] = {
        "offset_min": Param(0.05, "smallest pass-point offset outside the safety circle (turning radii)",
                            low=0.0, high=100.0),
        "offset_max": Param(1.0, "largest pass-point offset outside the safety circle (turning radii)",
                            low=0.0, high=100.0),
        "n_offsets": Param(5, "number of offsets tried, geometrically spaced", low=1, high=64),
        "max_combinations": Param(16, "side combinations tried per section (away sides first)", low=1,
                                  high=4096),
        "lead_factor": Param(3.0, "window lead before/after the obstacles, in turning radii "
                             "(methods.spline.window)", low=0.0, high=50.0),
    }

    def setup(self) -> None:
        try:
            import pyclothoids

            self._pc = pyclothoids
            self._import_error = ""
        except ImportError as exc:
            self._pc = None
            self._import_error = install_hint("pyclothoids", exc)

    def _offsets(self) -> np.ndarray:
        lo, hi, n = self.params["offset_min"], self.params["offset_max"], self.params["n_offsets"]
        if n == 1 or hi <= lo or lo <= 0.0:
            return np.linspace(lo, max(hi, lo), n)
        return np.geomspace(lo, hi, n)

    def _plan(self, scenario: Scenario) -> PlanResult:
        if self._import_error:
            return PlanResult("error", message=self._import_error)
        if self.params["offset_max"] < self.params["offset_min"]:
            return PlanResult("failed", message="offset_max must be >= offset_min (turning radii)")
        try:
            wins = choose_windows(scenario, None, self.params["lead_factor"])
        except WindowError as exc:
            return PlanResult("infeasible", message=str(exc))
        if not wins:
            return smoothed_route(scenario)
        info: dict[str, Any] = {"windows": [(w.entry.tolist(), w.exit.tolist()) for w in wins], "sections": []}
        return plan_windows(scenario, wins, lambda sec: self._section(scenario, sec, info), info,
                            "G2 clothoid detour through pass points", reach=1.0 / scenario.kappa_max)

    def _side_combinations(self, sec: Section) -> list[tuple[int, ...]]:
        """Side (+1 left of the route, -1 right) per obstacle: the away side of each first, then the others in
        order of how many sides differ from it; at most ``max_combinations``."""
        away = []
        for o in sec.obstacles:
            foot, heading = self._foot(sec, o)
            n = np.array([-math.sin(heading), math.cos(heading)])
            away.append(-1 if float(np.dot(o.center - foot, n)) > 0.0 else 1)
        combos = sorted(itertools.product((1, -1), repeat=len(away)),
                        key=lambda c: (sum(a != b for a, b in zip(c, away, strict=True)), c))
        return combos[: self.params["max_combinations"]]

    @staticmethod
    def _foot(sec: Section, o) -> tuple[np.ndarray, float]:
        st, _ = project_to_route(sec.route, o.center)
        foot, leg = point_at_station(sec.route, float(st[0]))
        d = sec.route[leg + 1] - sec.route[leg]
        return foot, math.atan2(d[1], d[0])

    def _pass_points(self, sec: Section, sides, delta: float, rule: str, kappa: float) -> list[tuple] | None:
        pts = []
        for o, s in zip(sec.obstacles, sides, strict=True):
            _, heading = self._foot(sec, o)
            n = np.array([-math.sin(heading), math.cos(heading)])
            r = o.safety_radius + delta
            p = o.center + s * r * n
            # passing left of the centre (s = +1) the obstacle is on the right: turn right round it
            k = 0.0 if rule != "circle" else -s * min(1.0 / r, kappa)
            pts.append((float(p[0]), float(p[1]), heading, k))
        if rule == "hermite":
            chain = [(*sec.start, 0.0), *pts, (*sec.goal, 0.0)]
            for j in range(1, len(chain) - 1):
                a, p, b = chain[j - 1], chain[j], chain[j + 1]
                try:
                    k_in = self._pc.Clothoid.G1Hermite(a[0], a[1], a[2], p[0], p[1], p[2]).KappaEnd
                    k_out = self._pc.Clothoid.G1Hermite(p[0], p[1], p[2], b[0], b[1], b[2]).KappaStart
                except Exception:  # noqa: BLE001 - a failed Hermite fit only drops this candidate
                    return None
                k = 0.5 * (k_in + k_out)
                if not math.isfinite(k):
                    return None
                chain[j] = (p[0], p[1], p[2], max(-kappa, min(kappa, k)))
            pts = chain[1:-1]
        return pts

    def _section(self, scenario: Scenario, sec: Section, info: dict) -> list | str:
        """The shortest verified chain of G2 fits for one section, or why there is none."""
        kappa = scenario.kappa_max
        circles = [(float(o.center[0]), float(o.center[1]), float(o.safety_radius)) for o in scenario.obstacles]
        cands: list[tuple[float, list, dict]] = []
        seen = {"fits": 0, "no_fit": 0, "kappa": 0, "clearance": 0}
        designs = [((), 0.0, "direct")]
        if sec.obstacles:
            designs += [(sides, d, rule) for sides in self._side_combinations(sec)
                        for d in self._offsets() / kappa for rule in CURVATURE_RULES]
        for sides, delta, rule in designs:
            pts = [] if rule == "direct" else self._pass_points(sec, sides, delta, rule, kappa)
            if pts is None:
                seen["no_fit"] += 1
                continue
            chain = [(*sec.start, 0.0), *pts, (*sec.goal, 0.0)]
            pieces: list[Clothoid] = []
            for a, b in zip(chain[:-1], chain[1:], strict=True):
                seen["fits"] += 1
                fit = fit_g2(self._pc, a, b)
                if fit is None:
                    pieces = []
                    break
                pieces += fit
            if not pieces:
                seen["no_fit"] += 1
                continue
            if max(p.max_abs_curvature() for p in pieces) > kappa * (1.0 + KAPPA_RTOL):
                seen["kappa"] += 1
                continue
            cands.append((sum(p.length for p in pieces), pieces,
                          {"sides": list(sides), "offset": delta * kappa, "rule": rule}))
        for length, pieces, design in sorted(cands, key=lambda c: c[0]):
            if _clear(pieces, circles):
                info["sections"].append({**design, "length": length, **seen})
                return pieces
            seen["clearance"] += 1
        info["sections"].append(seen)
        return (f"no clothoid detour within kappa_max and outside the safety circles: of {len(designs)} designs, "
                f"{seen['no_fit']} had no G2 fit, {seen['kappa']} exceeded kappa_max, {seen['clearance']} entered "
                "a safety circle")
