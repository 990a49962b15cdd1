"""``convex-bspline``: a clamped B-spline through the avoidance window, found by one convex program (CVXPY,
solved by Clarabel), whose curvature bound and clearance hold on the whole curve by construction.

The window (entry/exit on the route, G2 end conditions, prefix/suffix) is the one ``casadi-bspline`` uses
(``methods.spline.window``); the reference path that orients the convex constraints is the corrected G2CBS
path (``g2cbs``), or, when G2CBS finds none, the windowed route pushed out of the safety circles.

Formulation (frame: metres, radians CCW from +x; u in [0, 1] the spline parameter)
---------------------------------------------------------------------------------
Variables: the control points P_0..P_{n-1} (m) of a clamped B-spline r(u) of degree p (uniform clamped knots,
``clamped_knots``). Its derivative splines r'(u), r''(u) (``derivative_control_points``) have control points
Q_k (n-1 of them, m per unit u) and S_k (n-2, m per unit u^2), each a fixed linear map of the P's. On the
non-empty knot span j (j = 0..n-p-1) the curve is a convex combination of P_j..P_{j+p}, r' one of
Q_j..Q_{j+p-1}, and r'' one of S_j..S_{j+p-2} (B-spline bases are non-negative and sum to one).

* End conditions (those of ``casadi-bspline``): P_0 = entry, P_1 = entry + a_0 t_e, P_2 = entry + (a_0 + a_1)
  t_e with a_0, a_1 >= 0 variables (t_e the entry leg's direction), likewise P_{n-1}, P_{n-2}, P_{n-3} on
  the exit ray: position, heading and zero curvature at both ends (G2 joins to the legs). r'(0) = Q_0 and
  Q_1 are both along t_e, so r''(0) = S_0 is along t_e too: the curvature constraint below bounds it, i.e.
  the spline may accelerate along the leg only within kappa_max v^2. (``ends="fixed"``: the spacing is
  fixed instead, ``end_condition_controls`` with |P1 - P0| = V h / p and |P2 - P1| = 2 |P1 - P0|, which
  makes Q_0 = Q_1 and r''(0) = 0; it is a stricter variant kept for comparison.) After the solve the six
  points are recomputed from the a's exactly on the rays.
* Clearance: for each span j and obstacle o (centre c, safety radius R) one half-plane
  a_jo . x >= a_jo . c + R (unit normal a_jo, tangent to the safety circle) holding all of P_j..P_{j+p}.
  Their convex hull, which contains the span, then lies in the half-plane, which is outside the circle:
  the whole span keeps |r(u) - c| >= R. The normal is the mean direction from c to the reference's points
  over that span (the reference stretch is mapped to u in proportion to its arc length).
* Curvature: for each span a unit direction t_j (the reference's mean tangent over the span) and a speed
  v_j > 0 with Q_k . t_j >= v_j for k = j..j+p-1, and ||S_k|| <= kappa_max v_j^2 for k = j..j+p-2 (second
  order cones; S_k shared by several spans takes the smallest bound). Certificate: on span j,
  r'(u) is a convex combination of the Q_k, so r'(u) . t_j >= v_j, hence |r'(u)| >= v_j > 0 (no cusp); r''(u)
  is a convex combination of the S_k, which lie in the ball of radius kappa_max v_j^2, hence
  |r''(u)| <= kappa_max v_j^2; therefore
      kappa(u) = |r' x r''| / |r'|^3 <= |r''| / |r'|^2 <= kappa_max v_j^2 / v_j^2 = kappa_max.
  v is in m per unit u: for a spline traversed at uniform speed, |r'| equals its length, so v_j is chosen as
  ``alpha`` times the reference stretch's length V (``alpha`` < 1 leaves room for the speed's variation and
  for the angle between r' and t_j; the price is that turns are limited to about alpha^2 kappa_max unless the
  spline slows down there).
* Objective (dimensionless, the problem is solved in a frame scaled by V): ``w_length`` mean ||Q_k||^2 (a
  length proxy: the integral of |r'|^2 is at least the squared length, with equality at uniform speed) +
  ``w_accel`` mean ||S_k||^2 + ``w_jerk`` mean ||J_k||^2, where S_k and J_k (the third-derivative control
  points) are the knot-scaled second and third differences of the control points.

Every constraint is tightened by ``tighten`` (relative) so that the solver's feasibility tolerance cannot
break the certificate; after the solve the fixed control points are set exactly, the certificate's
inequalities are re-checked on the final numbers, and then the assembled exact path (the spline's exact
Bézier pieces, ``spline_path``, the pieces of ``bspline_to_path`` by cached span maps, plus the G2CBS
prefix/suffix) is checked for curvature <= kappa_max (1 + ``common.KAPPA_RTOL``) and clearance >=
-``common.CLEARANCE_TOL`` (``verify``:
"bound" proves each Bézier piece by the same argument applied to its own control points (curvature) and
by a half-plane holding its control points, the program's own half-plane normals among the candidates, or
the disc holding them (clearance), and falls back to the exact ``max_abs_curvature`` / ``min_distance`` of
the piece where that is not enough, e.g. the G2CBS spirals that reach kappa_max; "exact" computes
``Path.max_curvature()`` and ``Path.min_distance`` of the whole path; both are rigorous, "bound" is
cheaper). A violation is reported as "failed" (it would be a bug), never as ok.

The program is built once per shape (n_ctrl, degree, number of obstacles) as a parametrised (DPP) CVXPY
problem (normals, offsets, directions, speeds, curvature bounds and the entry/exit points and tangents are
``cp.Parameter``s) and re-solved with Clarabel. Its conic form has only the 2n control-point coordinates and
the 4 end offsets as variables: sparse derivative maps, the objective as one constant quadratic form, the
second-order cones built directly on D2 P. Re-solve (``backend="direct"``, the default): CVXPY's compiled
parameter-to-data map (its reduced DPP tensor, from ``get_problem_data`` once per shape) gives the new
values of A and b as one sparse product, which update one persistent Clarabel solver per shape in place
(``update(A=, b=)``: no re-allocation, no new symbolic factorisation; presolve and iterative refinement
off); ``backend="cvxpy"`` calls ``problem.solve(solver=CLARABEL)`` on the same program (tested to give
the same splines). ``setup()`` builds and compiles the one-obstacle shapes n_ctrl
and 4k <= ``setup_shapes_max`` (other shapes are built and cached on first use); setup and plan are timed
apart by the harness. The number of control points of a window is ``shape_for``: at least ``n_ctrl`` and
``ctrl_density`` spans per turning radius 1/kappa_max of the guide stretch, rounded up to a multiple of 4.

Retry schedule when the program is infeasible (each step a re-solve of a cached shape): the first that is
feasible and verified wins.
  1. alpha = ``alpha``, n control points (``shape_for``: at least ``n_ctrl`` and ``ctrl_density`` spans per
     turning radius of the reference stretch), half-planes and directions from the reference;
  2. alpha = min(1, 1.35 alpha) (a larger curvature budget kappa_max v^2, for tight turns);
  3. alpha = 0.6 alpha (a lower speed bound: lets the spline be shorter or slower than the guide), then
     alpha = 1;
  4. 1.5 n, then 2.25 n control points (at most ``n_ctrl_max``; finer spans: less conservative
     half-planes, tighter turns near the ends), alphas of steps 1-3;
  5. the reference mirrored across the entry-exit chord (the other side of the obstacles), steps 1-4.
Then "infeasible" with the reason. After a feasible solve, ``refine`` sequential re-solves re-centre each
span's directions and half-planes on the solution itself (kept only where the previous solution stays
feasible, so the objective cannot increase); the default is 0 (results/convex-bspline.md).

Guides (``guides``): the schedule runs with the corrected G2CBS path as guide (the detour guide, the
windowed route with every point inside a safety circle pushed radially out to 1.05 R, when G2CBS has no
path) and, by default ("g2cbs+chord"), once more with the chord guide (the straight entry-exit chord pushed
out of the circles the same way); the shorter certified spline is kept. All use the same window (chosen
with the G2CBS path, as ``casadi-bspline`` does). The direction constraints make the spline follow its
guide's turns, so a G2CBS path with wide detours gives a long spline, which the chord guide corrects. The
chord guide is skipped when the G2CBS stretch is at most ``chord_if_longer`` times as long as the chord
guide, or when the G2CBS-guided spline (solved first) is at most ``chord_if_spline_longer`` times as long as
it. The certificate holds for any guide; only the length and the feasibility depend on it.

Modules: ``program`` (the parametrised program and its re-solve), ``clarabel_direct`` (the re-solve straight
into Clarabel), ``certificate`` (orientation, certificate, piece-by-piece verification), ``guide``
(reference sampling), ``common`` (what ``casadi-bspline`` shares). Measured lengths, solve counts and speed:
results/convex-bspline.md.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any, ClassVar

import numpy as np

from scenarios import Scenario

from ..base import Capabilities, Method, Param, PlanResult
from ..g2cbs import SmoothingError, design_kernel
from ..geometry import Path, basis_matrix, clamped_knots, unchecked
from ..geometry.bspline import bezier_control_points
from .certificate import certified, refined, span_parameters, verify_path
from .common import ReferencePath, detour_points, held_fallback, no_obstacle_result, verify_exact
from .guide import Guide, guide_from_path, mirror
from .program import ProgramCache
from .window import Window, WindowError, assemble_windows_peak, choose_window, choose_windows

__all__ = ["ConvexBSpline", "Schedule", "WindowSolution", "detour_reference", "shape_for", "solve_window",
           "spline_length_estimate", "spline_path"]


@dataclass
class WindowSolution:
    """Result of ``solve_window``: status "ok"/"infeasible"/"failed", the spline's control points (m) and
    exact ``Path``, and facts about the solve (attempts, solver times, certified bounds)."""

    status: str
    ctrl: np.ndarray | None = None
    _path: Path | None = None
    message: str = ""
    info: dict[str, Any] = field(default_factory=dict)
    degree: int = 3

    @property
    def path(self) -> Path | None:
        """The spline's exact Bézier ``Path`` (built on first use: its arc lengths are not free)."""
        if self._path is None and self.ctrl is not None:
            self._path = spline_path(self.ctrl, self.degree)
        return self._path


def spline_path(ctrl: np.ndarray, degree: int) -> Path:
    """The clamped B-spline's exact Bézier ``Path`` (the pieces of ``bspline_to_path``, by the cached span
    maps of ``bezier_control_points``; arc lengths are computed only if asked for)."""
    B = bezier_control_points(clamped_knots(len(ctrl), degree), degree, ctrl)
    return Path([unchecked.bezier(b - b[0], b[0].copy(), 0.0) for b in B])


@lru_cache(maxsize=64)
def _length_quadrature(n: int, degree: int, per_span: int) -> tuple[np.ndarray, np.ndarray]:
    """(basis matrix of r' at the Gauss-Legendre nodes (k, n), weights (k,)) of ``spline_length_estimate``."""
    x, w = np.polynomial.legendre.leggauss(8)
    edges = np.linspace(0.0, 1.0, (n - degree) * per_span + 1)
    h = np.diff(edges)
    u = (edges[:-1, None] + 0.5 * h[:, None] * (x[None, :] + 1.0)).ravel()
    D = basis_matrix(clamped_knots(n, degree), degree, u, 1)
    W = (0.5 * h[:, None] * w[None, :]).ravel()
    D.flags.writeable = W.flags.writeable = False
    return D, W


def spline_length_estimate(ctrl: np.ndarray, degree: int, per_span: int = 4) -> float:
    """Length (m) of the clamped B-spline by Gauss-Legendre quadrature (8 nodes on each of ``per_span``
    panels per span) of |r'(u)|: only to compare candidate splines cheaply."""
    D, W = _length_quadrature(len(ctrl), degree, per_span)
    d = D @ ctrl
    return float(np.hypot(d[:, 0], d[:, 1]) @ W)


def shape_for(length: float, kappa_max: float, degree: int, n_min: int, density: float, n_max: int) -> int:
    """Control points for a window whose reference stretch is ``length`` m: at least ``n_min``, and at least
    ``density`` spans per turning radius 1/kappa_max of the stretch, rounded up to a multiple of 4 (so few
    shapes are built), at most ``n_max``."""
    n = max(n_min, degree + 1 + int(math.ceil(density * length * kappa_max)))
    return int(min(max(n_max, n_min), 4 * math.ceil(n / 4)))


@dataclass(frozen=True)
class Schedule:
    """The retry schedule's settings (module docstring): the least number of control points ``n_ctrl``, the
    speed fraction ``alpha``, ``refine`` re-centring re-solves, ``density`` spans per turning radius of the
    reference stretch and the most control points ``n_max``."""

    n_ctrl: int = 20
    alpha: float = 0.6
    refine: int = 1
    density: float = 0.0
    n_max: int = 160


def solve_window(window: Window, kappa_max: float, reference: Path | Guide, solver: ProgramCache,
                 schedule: Schedule = Schedule(), obstacles=None,
                 stretch: tuple[float, float] | None = None) -> WindowSolution:
    """The certified spline for ``window`` at ``kappa_max`` (1/m) following the retry schedule of the module
    docstring.

    ``reference`` orients the constraints over the stretch between the projections of entry and exit on it.
    ``obstacles`` defaults to ``window.obstacles``; ``stretch`` = (s0, s1), the reference's arc lengths (m) at
    entry and exit when already known.
    """
    p = solver.degree
    n_ctrl, alpha, refine, density, n_max = (schedule.n_ctrl, schedule.alpha, schedule.refine, schedule.density,
                                             schedule.n_max)
    obstacles = tuple(window.obstacles if obstacles is None else obstacles)
    if not isinstance(reference, Guide):
        reference = Guide(reference)
    if stretch is None:
        s0 = reference.project(window.entry)[0]
        s1 = reference.project(window.exit, s_min=s0)[0]
    else:
        s0, s1 = stretch
    if not s1 > s0:
        return WindowSolution("failed", message="the reference does not run from the window's entry to its exit")
    speed = s1 - s0
    info: dict[str, Any] = {"attempts": [], "solve_time": 0.0, "solve_times": [], "reference_length": speed}
    sides = ("reference", "mirrored")
    n0 = shape_for(speed, kappa_max, p, n_ctrl, density, n_max)
    cap = max(n_max, n0)
    shapes = tuple(dict.fromkeys(min(cap, 4 * math.ceil(f * n0 / 4)) for f in (1.0, 1.5, 2.25)))
    alphas = tuple(dict.fromkeys((alpha, min(1.0, 1.35 * alpha), 0.6 * alpha, 1.0)))
    last = "no attempt"
    for side in sides:
        for n in shapes:
            ns = n - p
            pts, tan = guide_from_path(reference, s0, s1, ns)
            if side == "mirrored":
                pts, tan = mirror(pts, tan, window.entry, window.exit)
            for a in alphas:
                params = span_parameters(pts, tan, ns, obstacles, speed, a)
                ctrl, status, dt = solver.attempt(window, kappa_max, n, params, speed, obstacles)
                info["solve_time"] += dt
                if dt > 0:
                    info["solve_times"].append(dt)
                info["attempts"].append({"side": side, "n_ctrl": n, "alpha": a, "status": status})
                if ctrl is None:
                    last = f"{status} (side {side}, n_ctrl {n}, alpha {a:.3g})"
                    continue
                ok, kb, cm = certified(ctrl, p, params, kappa_max)
                if not ok:  # would be a bug: tightening too small for the solver's tolerance
                    return WindowSolution("failed", message=f"certificate violated after solve: bound {kb:.9g} "
                                          f"vs kappa_max {kappa_max}, clearance margin {cm:.3g} m", info=info)
                for _ in range(refine):
                    new = refined(ctrl, p, params, obstacles, kappa_max)
                    c2, status2, dt2 = solver.attempt(window, kappa_max, n, new, speed, obstacles)
                    info["solve_time"] += dt2
                    info["solve_times"].append(dt2)
                    if c2 is None:
                        break
                    ok2, kb2, cm2 = certified(c2, p, new, kappa_max)
                    if not ok2:
                        return WindowSolution("failed", message=f"certificate violated after refinement: "
                                              f"bound {kb2:.9g}, clearance margin {cm2:.3g} m", info=info)
                    ctrl, params, kb, cm = c2, new, kb2, cm2
                info.update(side=side, n_ctrl=n, alpha=a, certified_kappa=kb, certified_clearance=cm,
                            normals=params.normals)
                info["length_estimate"] = spline_length_estimate(ctrl, p)
                return WindowSolution("ok", ctrl, None, info=info, degree=p)
    return WindowSolution("infeasible", message=f"no certified spline in the retry schedule; last: {last}",
                          info=info)


def detour_reference(scenario: Scenario, window: Window | None = None, base: str = "route") -> Path:
    """``detour_points`` as a polyline ``Path``."""
    return Path.from_polyline(detour_points(scenario, window, base))


class ConvexBSpline(Method):
    """Certified convex B-spline avoidance (see the module docstring for the program and its certificate)."""

    name: ClassVar[str] = "convex-bspline"
    capabilities: ClassVar[Capabilities] = Capabilities(multiple_obstacles=True, continuity="G2", needs_setup=True)
    parameters: ClassVar[dict[str, Param]] = {
        "n_ctrl": Param(20, "least number of control points of the spline", low=7, high=200),
        "ctrl_density": Param(0.5, "least number of spans per turning radius 1/kappa_max of the reference "
                              "stretch (the shape grows with long windows; rounded up to a multiple of 4)",
                              low=0.0, high=10.0),
        "setup_shapes_max": Param(64, "setup() builds and compiles the one-obstacle programs of n_ctrl and of "
                                  "every multiple of 4 up to this (other shapes are built on first use)",
                                  low=0, high=400),
        "n_ctrl_max": Param(160, "most control points (also of the 1.5x and 2.25x retry shapes)", low=7, high=400),
        "degree": Param(3, "B-spline degree p", choices=(3, 4, 5)),
        "alpha": Param(0.6, "v_min as a fraction of the reference stretch's length (m per unit u)",
                       low=0.05, high=1.0),
        "w_length": Param(1.0, "weight of the length proxy mean ||r' control points||^2 (dimensionless)",
                          low=0.0),
        "w_accel": Param(1e-3, "weight of mean ||r'' control points||^2 (dimensionless, scaled frame)", low=0.0),
        "w_jerk": Param(1e-6, "weight of mean ||r''' control points||^2 (dimensionless, scaled frame)", low=0.0),
        "refine": Param(0, "sequential re-solves re-centring constraints on the solution", low=0, high=10),
        "guides": Param("g2cbs+chord", "constraint orientation: 'g2cbs' = from the corrected G2CBS path (the detour "
                        "guide only when G2CBS has none); '+detour' / '+chord' also from the route / the "
                        "entry-exit chord pushed out of the safety circles, keeping the shortest certified "
                        "spline ('all' = both)", choices=("g2cbs", "g2cbs+detour", "g2cbs+chord", "all")),
        "chord_if_longer": Param(1.02, "the chord guide is tried only when the G2CBS stretch is longer than this "
                                 "times the chord guide (0 = always)", low=0.0, high=100.0),
        "chord_if_spline_longer": Param(1.03, "the chord guide is tried only when the G2CBS-guided spline (solved "
                                        "first) is longer than this times the chord guide (0 = always)",
                                        low=0.0, high=100.0),
        "ends": Param("free", "end conditions: 'free' = P1, P2 on the entry ray (P_{n-2}, P_{n-3} on the exit ray) "
                      "at optimised offsets, as casadi-bspline; 'fixed' = end_condition_controls with spacing "
                      "V h / p and ratio 2 (r'' = 0 at the ends)", choices=("free", "fixed")),
        "tighten": Param(1e-6, "relative tightening of every constraint against solver tolerance",
                         low=0.0, high=1e-2),
        "lead_factor": Param(3.0, "window lead before/after the obstacles in turning radii (spline.window)",
                             low=0.0, high=50.0),
        "verify": Param("bound", "check of the assembled path before ok: 'bound' = every piece proven by a "
                        "control-point bound or else its exact maximum / distance (verify_path); 'exact' = exact "
                        "max_curvature() and min_distance() of the whole path; 'certificate' = only the "
                        "program's certificate inequalities", choices=("bound", "exact", "certificate")),
        "c2": Param("exact", "G2CBS constant c2 for prefix/suffix/reference", choices=("exact", "paper")),
        "locality": Param("local", "'local' = one window per pass of the route through a safety circle, none "
                          "containing a held waypoint (methods.holding; the reference is g2cbs with the same "
                          "locality); 'free' = the one window of before, which may swallow any waypoint",
                          choices=("local", "free")),
        "backend": Param("direct", "re-solve path: 'direct' = CVXPY's compiled parameter-to-data map into one "
                         "persistent Clarabel solver updated in place; 'cvxpy' = problem.solve(solver=CLARABEL) "
                         "(the same program and solver)", choices=("direct", "cvxpy")),
    }

    def __init__(self, **params: Any):
        super().__init__(**params)
        self._reference = ReferencePath(self.params["c2"], self.params["locality"])

    def setup(self) -> None:
        p = self.params
        self._solver = ProgramCache(p["degree"], (p["w_length"], p["w_accel"], p["w_jerk"]), p["tighten"], p["ends"],
                              p["backend"])
        t0 = time.perf_counter()
        # build and compile (CVXPY canonicalises a DPP problem once, on its first data request) the
        # one-obstacle shapes a plan most likely needs: n_ctrl and the multiples of 4 up to setup_shapes_max
        shapes = {p["n_ctrl"]} | set(range(4 * math.ceil(p["n_ctrl"] / 4), p["setup_shapes_max"] + 1, 4))
        for n in sorted(shapes):
            self._solver.program(n, 1).compile()
        design_kernel.warm_up()  # the reference path's detour design
        self.setup_time = time.perf_counter() - t0

    def _plan(self, scenario: Scenario) -> PlanResult:
        p = self.params
        t0 = time.perf_counter()
        ref = self._reference(scenario)
        t_ref = time.perf_counter() - t0
        ref_guide = Guide(ref) if ref is not None else None

        def free_windows() -> list[Window]:
            one = choose_window(scenario, ref, lead_factor=p["lead_factor"], c2=p["c2"])
            return [] if one is None else [one]

        local = p["locality"] == "local"
        try:
            windows = choose_windows(scenario, ref, lead_factor=p["lead_factor"], c2=p["c2"], hold=True) if local \
                else free_windows()
        except WindowError as e:
            res, windows = PlanResult("infeasible", message=f"no avoidance window: {e}"), None
        else:
            if not windows:  # nothing to avoid: the G2CBS-smoothed route
                return no_obstacle_result(scenario, p["c2"])
            res = self._plan_windows(scenario, windows, ref_guide, t_ref)
        if local and res.status in ("infeasible", "failed"):
            return held_fallback(scenario, res, windows, free_windows,
                                 lambda w: self._plan_windows(scenario, w, ref_guide, t_ref))
        return res

    def _plan_windows(self, scenario: Scenario, windows: list[Window], ref_guide: Guide | None,
                      t_ref: float) -> PlanResult:
        """The certified splines of the windows, assembled and verified (or why not)."""
        p = self.params
        # a fresh solve state per plan: the programs' compiled maps are kept, every Clarabel solver is rebuilt
        # on its first solve of this plan, so the result does not depend on the plans before it
        self._solver.reset()
        sols, infos = [], []
        for k, window in enumerate(windows):
            sol, info = self._solve_one(scenario, window, ref_guide)
            sols.append(sol)
            infos.append(info)
            if sol.status != "ok":
                where = f"window {k + 1} of {len(windows)}: " if len(windows) > 1 else ""
                return PlanResult(sol.status, None, where + info.pop("message"), self._info(infos, windows, t_ref))
        info = self._info(infos, windows, t_ref)
        splines = [s_.path for s_ in sols]
        try:
            full, k_route = assemble_windows_peak(scenario, windows, splines, p["c2"])
        except SmoothingError as e:
            return PlanResult("infeasible", None, f"the route outside the windows cannot be smoothed: {e}", info)
        ids = {id(pc) for sp in splines for pc in sp.pieces}
        # the smoothed route's spirals: their exact peak by the closed form (errata E5), not maximised again
        known = {id(pc): k_route for pc in full.pieces if id(pc) not in ids}
        info["ctrl"] = sols[0].ctrl
        info["ctrls"] = [s_.ctrl for s_ in sols]
        # the program's half-plane normals as candidates for the clearance proof of the spline's pieces
        hints: dict[int, list[np.ndarray]] = {}
        for window, inf in zip(windows, infos, strict=True):
            normals = inf.pop("_normals", None)
            if normals is None:
                continue
            for o, wob in enumerate(window.obstacles):
                for k, ob in enumerate(scenario.obstacles):
                    if ob is wob or ob == wob:
                        hints.setdefault(k, []).append(normals[o])
        return self._checked(full, scenario, info, hints={k: np.concatenate(v) for k, v in hints.items()} or None,
                             known=known)

    @staticmethod
    def _info(infos: list[dict], windows: list[Window], t_ref: float) -> dict[str, Any]:
        """The result's info: the first window's facts at the top level (as for one window), every window's
        in ``per_window``, and the solve times of all."""
        first = {k: v for k, v in infos[0].items() if not k.startswith("_") and k != "message"}
        return dict(first, reference_time=t_ref, window=(windows[0].entry_s, windows[0].exit_s),
                    windows=[(w.entry_s, w.exit_s) for w in windows],
                    solve_times=[t for inf in infos for t in inf.get("solve_times", [])],
                    per_window=[{k: v for k, v in inf.items() if not k.startswith("_")} for inf in infos])

    def _guides(self, scenario: Scenario, window: Window, ref: Guide | None) -> list[tuple[str, Guide, Any]]:
        """The guides that orient the window's constraints (the ``guides`` parameter): the G2CBS reference when
        it passes near entry and exit, the detour guide (always when there is no reference), the chord guide
        (not when the chord is degenerate or the G2CBS stretch is about as short)."""
        p = self.params
        # the reference only orients the constraints: it must pass near entry and exit, not exactly
        tol = 1e-3 * max(window.chord, 1.0)
        guides: list[tuple[str, Guide, Any]] = []
        if ref is not None:
            s0, d0 = ref.project(window.entry)
            s1, d1 = ref.project(window.exit, s_min=s0)
            if max(d0, d1) <= tol:
                guides.append(("g2cbs", ref, (s0, s1)))
        wanted = {"all": ("detour", "chord")}.get(p["guides"], tuple(p["guides"].split("+")[1:]))
        if not guides and "detour" not in wanted:
            wanted = ("detour",) + wanted
        for kind in wanted:
            base = "chord" if kind == "chord" else "route"
            pts = detour_points(scenario, window, base)
            if len(pts) < 2:  # entry = exit (a route back to where it left): no chord to push out
                continue
            g = Guide.from_points(pts)
            if kind == "chord" and guides and guides[0][0] == "g2cbs":
                s0, s1 = guides[0][2]
                if s1 - s0 <= p["chord_if_longer"] * g.length:
                    continue  # the G2CBS stretch is about as short as the chord detour: one solve is enough
            guides.append((kind, g, None))
        return guides

    def _solve_one(self, scenario: Scenario, window: Window, ref: Guide | None) -> tuple[WindowSolution, dict]:
        """The certified spline of one window: every guide's retry schedule, the shortest ok spline kept; and
        its info (with ``message`` when none is ok, ``_normals`` the chosen program's half-plane normals)."""
        p = self.params
        guides = self._guides(scenario, window, ref)
        schedule = Schedule(p["n_ctrl"], p["alpha"], p["refine"], p["ctrl_density"], p["n_ctrl_max"])
        sols = []
        for kind, g, stretch in guides:
            if kind == "chord" and sols and sols[0].status == "ok" and \
                    sols[0].info["length_estimate"] <= p["chord_if_spline_longer"] * g.length:
                continue  # the G2CBS-guided spline is about as short as the chord guide: it rarely loses
            sol = solve_window(window, scenario.kappa_max, g, self._solver, schedule, stretch=stretch)
            sol.info["reference"] = kind
            sols.append(sol)
        if not sols:
            return WindowSolution("failed", message="no guide reaches from the window's entry to its exit"), \
                {"message": "no guide reaches from the window's entry to its exit"}
        oks = [s_ for s_ in sols if s_.status == "ok"]
        failed = [s_ for s_ in sols if s_.status == "failed"]
        sol = min(oks, key=lambda s_: s_.info["length_estimate"]) if oks else (failed or sols)[-1]
        normals = sol.info.get("normals")
        for s_ in sols:  # arrays kept out of the result's info
            s_.info.pop("normals", None)
        info = dict(sol.info, solve_times=[t for s_ in sols for t in s_.info.get("solve_times", [])],
                    guides={s_.info["reference"]: (s_.status, s_.info.get("length_estimate")) for s_ in sols},
                    failures=[f"{s_.info['reference']} guide: {s_.message}" for s_ in failed], _normals=normals)
        if sol.status != "ok":
            info["message"] = "; ".join(f"{s_.info['reference']} guide: {s_.message}" for s_ in sols)
        return sol, info

    def _checked(self, path: Path, scenario: Scenario, info: dict, message: str = "",
                 hints: dict[int, np.ndarray] | None = None, known: dict[int, float] | None = None) -> PlanResult:
        """``path`` as an ok result once verified (``verify``), else "failed" with the numbers (``hints``:
        candidate half-plane normals per obstacle index, ``known``: closed-form curvature maxima per piece id,
        for ``verify_path``)."""
        mode = self.params["verify"]
        if mode != "certificate":
            if mode == "bound":
                ok, kmax, clear = verify_path(path, scenario.obstacles, scenario.kappa_max, hints, known)
            else:
                ok, kmax, clear = verify_exact(path, scenario.obstacles, scenario.kappa_max)
            info.update(verified_max_curvature=kmax, verified_clearance=clear, verify=mode)
            if not ok:  # a bug if it ever happens: the certificate should have held
                return PlanResult("failed", None, f"verification ({mode}) failed: max curvature {kmax:.12g} "
                                  f"1/m (kappa_max {scenario.kappa_max}), clearance {clear:.3g} m", info)
        return PlanResult("ok", path, message, info)

