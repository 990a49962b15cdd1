"""What the peers plan, and how their result joins the route and is checked.

Route following (declared strategy, the same for every peer): the route is kept everywhere except in the
avoidance windows of ``methods.spline.window.choose_windows`` (one per cluster of obstacles touching the
route or its G2CBS-smoothed corners; from ``lead_factor`` turning radii plus the safety radius before the
obstacles to as far after them), and smoothed there by G2CBS with the minimum d of eq. (19), as the spline
optimisers do. A peer plans inside each window, from the entry pose (a point on a leg, with the leg's heading
and zero curvature) to the exit pose. Inside a window, every dropped route waypoint that the route-fidelity
criterion checks (farther than R_j + 3/kappa_max from every safety circle) keeps its G2CBS corner (minimum d,
eq. 19): the window is split there, and the peer plans the stretches between the window's ends and those
corners' ends (points on the legs, with the legs' headings and zero curvature). A window is thus a sequence of
*sections*: planned ones, and fixed ones (a checked waypoint's two spirals; nothing for a straight one).

Every path is verified on its exact geometry before it is returned ``ok``: max |kappa| from the pieces'
formulas and the distance from every obstacle centre minimised over the continuous path.

Units: metres, radians (CCW from +x), curvature 1/m.
"""

from __future__ import annotations

import hashlib
import math
import struct
from dataclasses import dataclass, field

import numpy as np

from methods import PlanResult
from methods.g2cbs import GAMMA_STRAIGHT, SmoothingError, corner_d, corner_pieces, deflection, smooth, smooth_corners
from methods.geometry import Path
from methods.spline.window import Window, assemble_windows, between, project_to_route, route_stations
from scenarios import Obstacle, Scenario

__all__ = ["CHECK_REACH", "Section", "sections", "checked", "smoothed_route", "assemble", "plan_windows",
           "verify", "job_seed", "install_hint", "KAPPA_RTOL", "CLEARANCE_TOL"]

#: a waypoint within R_j + CHECK_REACH / kappa_max of a safety circle may be replaced by the detour (turning radii)
CHECK_REACH = 3.0
#: the verification's tolerances: relative on kappa_max, absolute on the clearance (m)
KAPPA_RTOL = 1e-6
CLEARANCE_TOL = 1e-9

Pose = tuple[float, float, float]


@dataclass(frozen=True)
class Section:
    """One stretch of a window: a peer plans it from pose ``start`` to pose ``goal`` (x m, y m, heading rad;
    zero curvature at both, on the route's legs) unless ``fixed`` holds its pieces already (the G2CBS corner of
    a checked waypoint). ``route`` is the route polyline between the two poses (m), ``obstacles`` the ones whose
    safety circle comes within ``reach`` of it (those a detour passes beside), in route order."""

    start: Pose
    goal: Pose
    window: int
    route: np.ndarray
    obstacles: tuple[Obstacle, ...] = field(default=())
    fixed: tuple = field(default=())


def checked(point, scenario: Scenario) -> bool:
    """Whether the route-fidelity criterion checks a waypoint: farther than R_j + CHECK_REACH / kappa_max from
    every obstacle centre c_j."""
    reach = CHECK_REACH / scenario.kappa_max
    return all(math.hypot(point[0] - o.center[0], point[1] - o.center[1]) > o.safety_radius + reach
               for o in scenario.obstacles)


def _touching(route: np.ndarray, obstacles, reach: float) -> tuple[Obstacle, ...]:
    near = []
    for o in obstacles:
        st, dist = project_to_route(route, o.center)
        if float(dist[0]) < o.safety_radius + reach:
            near.append((float(st[0]), o))
    return tuple(o for _, o in sorted(near, key=lambda t: t[0]))


def _unit(a, b) -> np.ndarray:
    d = np.asarray(b, dtype=float) - np.asarray(a, dtype=float)
    return d / math.hypot(d[0], d[1])


def _corner(W: np.ndarray, k: int, kappa: float) -> tuple[float, Pose, Pose, tuple]:
    """G2CBS corner of waypoint k with the minimum d of eq. (19): (d m, pose where it leaves leg k-1, pose
    where it joins leg k, its two spirals); d = 0 and no pieces at a straight waypoint."""
    u, v = _unit(W[k - 1], W[k]), _unit(W[k], W[k + 1])
    hu, hv = math.atan2(u[1], u[0]), math.atan2(v[1], v[0])
    gamma = deflection(W[k - 1], W[k], W[k + 1])
    if gamma < GAMMA_STRAIGHT:
        p = (float(W[k, 0]), float(W[k, 1]))
        return 0.0, (*p, hu), (*p, hv), ()
    d = corner_d(gamma, kappa)
    if not math.isfinite(d):
        raise SmoothingError(f"waypoint {k} is a U-turn: no G2CBS corner fits")
    far = 2.0 * d + 1.0  # legs long enough to hold the corner: only its two spirals are kept
    (corner,) = smooth_corners(np.array([W[k] - far * u, W[k], W[k] + far * v]), kappa)
    b, e = corner_pieces(corner)
    return d, (*map(float, b.start), hu), (*map(float, e.end), hv), (b, e)


def sections(scenario: Scenario, window: Window, index: int, reach: float = 0.0) -> list[Section]:
    """The sections of ``window`` in route order (see the module docstring); stretches shorter than 1e-9 of the
    coordinates' scale are left out. ``reach`` (m) widens which obstacles count as beside a section. Raises
    ``SmoothingError`` when a checked waypoint's corner does not fit between the window's ends and the
    neighbouring corners."""
    W = np.asarray(scenario.waypoints, dtype=float)
    cum = route_stations(W)
    eps = 1e-9 * max(1.0, float(np.max(np.abs(W))))
    s_cur = window.entry_s
    pose = (float(window.entry[0]), float(window.entry[1]), float(window.entry_heading))
    out: list[Section] = []

    def planned(s_a: float, q_a: Pose, s_b: float, q_b: Pose) -> None:
        if s_b - s_a > eps:
            route = between(scenario, s_a, s_b)
            out.append(Section(q_a, q_b, index, route, _touching(route, window.obstacles, reach)))

    for k in range(1, len(W) - 1):
        if not (window.entry_s + eps < cum[k] < window.exit_s - eps and checked(W[k], scenario)):
            continue
        d, q_in, q_out, pieces = _corner(W, k, scenario.kappa_max)
        if cum[k] - d < s_cur - eps:
            raise SmoothingError(f"the corner of checked waypoint {k} (d = {d:.6g} m) overlaps the window's entry "
                                 "or the previous corner")
        planned(s_cur, pose, cum[k] - d, q_in)
        if pieces:
            out.append(Section(q_in, q_out, index, between(scenario, cum[k] - d, cum[k] + d), fixed=pieces))
        s_cur, pose = float(cum[k] + d), q_out
    if window.exit_s < s_cur - eps:
        raise SmoothingError("the corner of a checked waypoint overlaps the window's exit")
    planned(s_cur, pose, window.exit_s, (float(window.exit[0]), float(window.exit[1]), float(window.exit_heading)))
    return out


def smoothed_route(scenario: Scenario) -> PlanResult:
    """The plan when no obstacle touches the route: the G2CBS-smoothed route, verified."""
    try:
        path = smooth(scenario.waypoints, scenario.kappa_max)
    except SmoothingError as exc:
        return PlanResult("failed", message=f"no obstacle on the route, but G2CBS cannot smooth it: {exc}")
    why = verify(path, scenario)
    if why:
        return PlanResult("failed", message=f"the smoothed route fails the exact check: {why}")
    return PlanResult("ok", path, "no obstacle touches the route: the G2CBS-smoothed route", {"windows": []})


def assemble(scenario: Scenario, windows: list[Window], parts: list[list]) -> Path:
    """One ``Path``: the G2CBS-smoothed route outside the windows and each window's pieces (``parts[k]``, the
    pieces of window k in order). Raises ``SmoothingError`` when the route outside cannot be smoothed."""
    return assemble_windows(scenario, windows, [Path(p) for p in parts])


def plan_windows(scenario: Scenario, windows: list[Window], plan_section, info: dict, ok_message: str,
                 reach: float = 0.0) -> PlanResult:
    """The peers' common plan: every window's sections in order, the planned ones by ``plan_section(sec)``
    (a list of pieces, or a string saying why there are none: then ``failed``), the fixed ones as their
    G2CBS corner; joined to the smoothed route by ``assemble`` and verified exactly. ``reach`` as in
    ``sections``; ``info`` goes into the result."""
    parts = []
    try:
        for k, w in enumerate(windows):
            pieces: list = []
            for sec in sections(scenario, w, k, reach=reach):
                if sec.fixed:  # a checked waypoint's G2CBS corner
                    pieces += sec.fixed
                    continue
                res = plan_section(sec)
                if isinstance(res, str):
                    return PlanResult("failed", message=res, info=info)
                pieces += res
            parts.append(pieces)
        path = assemble(scenario, windows, parts)
    except SmoothingError as exc:
        return PlanResult("failed", message=f"the route outside the windows cannot be smoothed: {exc}", info=info)
    why = verify(path, scenario)
    if why:
        return PlanResult("failed", message=f"the assembled path fails the exact check: {why}", info=info)
    return PlanResult("ok", path, ok_message, info)


def verify(path: Path, scenario: Scenario) -> str:
    """'' when ``path`` is within kappa_max (relative ``KAPPA_RTOL``) and outside every safety circle (to
    ``CLEARANCE_TOL``) on its exact geometry, else what fails."""
    k = path.max_curvature()
    if not k <= scenario.kappa_max * (1.0 + KAPPA_RTOL):
        return f"max curvature {k:.9g} 1/m above kappa_max {scenario.kappa_max:.9g}"
    if scenario.obstacles:
        c = path.clearance(scenario.obstacles)
        if not c >= -CLEARANCE_TOL:
            return f"clearance {c:.3g} m: the path enters a safety circle"
    return ""


def job_seed(scenario: Scenario, seed: int, *more: int) -> int:
    """A seed in [1, 2^31 - 2] from the scenario's own seed (``meta["scenario_seed"]``; for a scenario without
    one, a digest of its waypoints, obstacles and kappa_max), the method's ``seed`` and ``more`` (e.g. the
    section's index). OMPL reduces its seed modulo 2^31 - 1 and refuses 0, hence the range."""
    base = scenario.meta.get("scenario_seed")
    if base is None:
        h = hashlib.sha256(np.ascontiguousarray(scenario.waypoints).tobytes())
        for o in scenario.obstacles:
            h.update(struct.pack("<4d", float(o.center[0]), float(o.center[1]), o.radius, o.margin))
        h.update(struct.pack("<d", scenario.kappa_max))
        base = int.from_bytes(h.digest()[:8], "little")
    word = np.random.SeedSequence([int(base), int(seed), *map(int, more)]).generate_state(1)[0]
    return int(word) % 2147483646 + 1


def install_hint(package: str, exc: BaseException) -> str:
    """The message of a method whose third-party package does not import."""
    return (f"the Python package {package!r} does not import ({type(exc).__name__}: {exc}); install it with "
            f"`python -m pip install {package}` (it is a dependency of uuvbench in pyproject.toml)")
