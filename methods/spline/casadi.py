"""``casadi-bspline``: clamped B-splines around the obstacle(s), optimised by CasADi/IPOPT, dense-verified.

Each spline replaces the route between an entry and an exit point (``methods.spline.window``; one window
per cluster of obstacles, ``choose_windows``); its first and last three control points lie on the
entry/exit rays, so it leaves and rejoins the straight legs G2 (position, heading, zero curvature). The rest
of the route is G2CBS-smoothed. One parametric NLP per shape (degree, control points, collocation count,
obstacle count) is built once (``setup`` builds those for one and two obstacles) and re-solved with the
scenario's numbers as parameters.

NLP (in a frame with origin at the entry and unit length = the initial guess's length, so |r'(u)| is about
1 and every quantity is O(1)):

* variables z: the along-ray offsets of P1, P2 (P1 = e + a1 t_e, P2 = e + (a1 + a2) t_e, a1 >= a_min,
  a2 >= 0), likewise at the exit, and the free interior control points;
* objective: ∫|r'(u)|² du / 2 (a smooth length proxy: the length squared at uniform speed, with the
  length's gradient there) + w ∫ (κ/κmax)² ds, w = ``curvature_weight``; both by quadrature at the
  collocation points;
* at each collocation point u_k (``colloc_per_ctrl`` per control point, uniform in u):
  curvature, squared and scaled: (x'y'' − y'x'')² / κb² ≤ (x'² + y'²)³;
  clearance to every safety circle: (|r − c|² − R'²) / R'² ≥ 0, R' = R inflated by the sagitta of the
  collocation spacing;
  speed against cusps: x'² + y'² ≥ v_min².
* initial guess: a least-squares fit (end structure kept) to the corrected G2CBS path between entry and
  exit (``common.ReferencePath``), else to the detour guess (``common.detour_points``: the windowed route
  moved out of the safety circles, away from the centres, then to the left, then to the right); never
  zeros. IPOPT starts from it with ``warm_start_init_point``.

Deterministic outcomes: IPOPT stops on its iteration count (``max_iter``) and tolerances, never on the clock,
and the plan tries a fixed list of initial guesses until one verifies or the plan's ``iter_budget`` of IPOPT
iterations is spent, so the same scenario gives the same status and path whatever the machine's load or the
job order. ``max_wall_time`` (default 60 s) is only a hang guard: a solve
or a plan past it returns status ``timeout`` (never ``failed``).

Windows follow the route (``locality="local"``, the default): no window contains a held waypoint
(``methods.spline.window``, ``methods.holding``), so a survey's lane ends and far route corners keep their
G2CBS corners; ``locality="free"`` gives the windows of before (they may swallow any waypoint).

IPOPT's success never makes a result ok: the spline's exact Bézier decomposition is checked for its exact
maximum curvature and exact distance to every obstacle; on a violation the curvature bound κb is tightened
by the measured overshoot (a large overshoot switches to doubled collocation) and radii inflated by the
measured intrusion, and the NLP re-solved from the last primal-dual point, up to ``refine_rounds`` times.
The assembled full path is verified again (smoothed route parts, all obstacles) before returning ok. The
end-ray parametrisation, the no-obstacle plan and the verification tolerances are those of
``methods.spline.common``, shared with ``convex-bspline``.

Units: metres, radians (CCW from +x), curvature 1/m.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from scenarios import Scenario

from ..base import Capabilities, Method, Param, PlanResult
from ..g2cbs import SmoothingError, design_kernel
from ..geometry import Path, basis_matrix, bspline_to_path, clamped_knots
from .common import (
    CLEARANCE_TOL,
    KAPPA_RTOL,
    ReferencePath,
    detour_points,
    held_fallback,
    no_obstacle_result,
    ray_controls,
)
from .window import (
    Window,
    WindowError,
    assemble_windows_peak,
    choose_windows,
    path_polyline,
    project_to_route,
    route_stations,
)

__all__ = ["CasadiBSpline", "SplineNLP"]

#: minimum along-ray offset of P1 from P0 (normalised units: the initial guess's length)
A_MIN = 1e-3
#: IPOPT options of every NLP (besides quiet output and the limits); the study varies them
#: (the initial point is a least-squares fit to a nearby path, so IPOPT starts from it as a warm start;
#: results/casadi-study.md)
IPOPT_OPTIONS: dict[str, Any] = {"ipopt.tol": 1e-7, "ipopt.acceptable_tol": 1e-5, "ipopt.mu_strategy": "adaptive",
                                 "ipopt.warm_start_init_point": "yes", "ipopt.warm_start_bound_push": 1e-6,
                                 "ipopt.warm_start_mult_bound_push": 1e-6}
#: IPOPT statuses after which the solution is worth verifying
_SOLVED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


class SplineNLP:
    """One parametric IPOPT problem for a shape (degree, n_ctrl, n_colloc, n_obs).

    Parameter vector p = [e (2), t_e (2), x (2), t_x (2), κb, κw, v_min², w, ℓ, (c_x, c_y, R) × n_obs], all in
    the normalised frame (origin at entry, unit = the initial guess's length): e/x entry and exit, t_e/t_x
    their unit tangents, κb the curvature bound of the constraints, κw the κmax normalising the objective's
    curvature term, w its weight, ℓ the length scale of the energy term. Basis matrices enter as sparse
    constants; ``build_time`` (s) records the construction.
    """

    def __init__(self, degree: int, n_ctrl: int, n_colloc: int, n_obs: int, max_wall_time: float,
                 max_iter: int = 1000):
        import casadi as ca

        t0 = time.perf_counter()
        self.degree, self.n_ctrl, self.n_colloc, self.n_obs = degree, n_ctrl, n_colloc, n_obs
        self.knots = clamped_knots(n_ctrl, degree)
        self.u = np.linspace(0.0, 1.0, n_colloc + 2)[1:-1]
        self.B = [basis_matrix(self.knots, degree, self.u, k) for k in range(3)]
        n_free = n_ctrl - 6
        self.nz = 4 + 2 * n_free
        self.np_ = 13 + 3 * n_obs
        z = ca.SX.sym("z", self.nz)
        p = ca.SX.sym("p", self.np_)
        e, te, x, tx = p[0:2], p[2:4], p[4:6], p[6:8]
        kb, kw, vmin2, w, ell = p[8], p[9], p[10], p[11], p[12]
        head, tail = ray_controls(e, te, x, tx, (z[0], z[1], z[2], z[3]))
        rows = [q.T for q in head] + [ca.horzcat(z[4 + 2 * i], z[5 + 2 * i]) for i in range(n_free)]
        rows += [q.T for q in tail]
        ctrl = ca.vertcat(*rows)  # (n_ctrl, 2)
        B0, B1, B2 = (ca.sparsify(ca.DM(b)) for b in self.B)
        r, d1, d2 = B0 @ ctrl, B1 @ ctrl, B2 @ ctrl
        s2 = d1[:, 0] ** 2 + d1[:, 1] ** 2
        cross = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
        g = [s2 ** 3 - (cross / kb) ** 2, s2 - vmin2]
        for j in range(n_obs):
            c, R = p[13 + 3 * j: 15 + 3 * j], p[15 + 3 * j]
            g.append(((r[:, 0] - c[0]) ** 2 + (r[:, 1] - c[1]) ** 2 - R ** 2) / R ** 2)
        energy = ca.sum1(s2) / n_colloc
        bend = ca.sum1(cross ** 2 / (s2 ** 2.5)) / n_colloc / kw ** 2
        f = energy / (2 * ell) + w * bend
        opts = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False,
                "ipopt.max_wall_time": float(max_wall_time), "ipopt.max_iter": int(max_iter),
                "error_on_fail": False}
        opts.update(IPOPT_OPTIONS)
        self.solver = ca.nlpsol("spline", "ipopt", {"x": z, "p": p, "f": f, "g": ca.vertcat(*g)}, opts)
        self.ng = n_colloc * (2 + n_obs)
        self.lbx = np.full(self.nz, -np.inf)
        self.lbx[[0, 2]] = A_MIN
        self.lbx[[1, 3]] = 0.0
        self.ubx = np.full(self.nz, np.inf)
        self.build_time = time.perf_counter() - t0

    # -- maps between z and control points (normalised frame) ----------------------------------------------
    def ctrl(self, z: np.ndarray, e, te, x, tx) -> np.ndarray:
        """Control points (n_ctrl, 2) of the variables z (normalised frame; ``common.ray_controls`` at the
        ends)."""
        z = np.asarray(z, dtype=float)
        head, tail = ray_controls(e, te, x, tx, z[:4])
        return np.vstack([head, z[4:].reshape(-1, 2), tail])

    def fit(self, u: np.ndarray, pts: np.ndarray, e, te, x, tx) -> np.ndarray:
        """Least-squares z whose spline passes near ``pts`` (m, 2) at parameters u (the end structure kept)."""
        A = basis_matrix(self.knots, self.degree, u, 0)  # (m, n)
        n = self.n_ctrl
        # ctrl = const + sum_k z_k * dir_k ; build the (2m, nz) design matrix
        const = np.zeros((n, 2))
        const[0] = const[1] = const[2] = e
        const[-1] = const[-2] = const[-3] = x
        cols = []
        for rows, vec in [([1, 2], te), ([2], te), ([n - 2, n - 3], -tx), ([n - 3], -tx)]:
            d = np.zeros((n, 2))
            d[rows] = vec
            cols.append((A @ d).ravel())
        for i in range(n - 6):
            for c in range(2):
                d = np.zeros((n, 2))
                d[3 + i, c] = 1.0
                cols.append((A @ d).ravel())
        M = np.column_stack(cols)
        rhs = (pts - A @ const).ravel()
        z, *_ = np.linalg.lstsq(M, rhs, rcond=None)
        z[0] = max(z[0], 10 * A_MIN)
        z[2] = max(z[2], 10 * A_MIN)
        z[1] = max(z[1], 0.0)
        z[3] = max(z[3], 0.0)
        return z

    def solve(self, z0: np.ndarray, p: np.ndarray, lam_x0=None, lam_g0=None) -> dict[str, Any]:
        args = {"x0": z0, "p": p, "lbx": self.lbx, "ubx": self.ubx, "lbg": 0.0, "ubg": np.inf}
        if lam_x0 is not None:
            args["lam_x0"] = lam_x0
        if lam_g0 is not None:
            args["lam_g0"] = lam_g0
        t0 = time.perf_counter()
        sol = self.solver(**args)
        wall = time.perf_counter() - t0
        st = self.solver.stats()
        return {"z": np.asarray(sol["x"]).ravel(), "lam_x": np.asarray(sol["lam_x"]).ravel(),
                "lam_g": np.asarray(sol["lam_g"]).ravel(), "f": float(sol["f"]),
                "status": str(st.get("return_status", "?")), "iterations": int(st.get("iter_count", -1)),
                "time": wall, "success": bool(st.get("success", False))}


class CasadiBSpline(Method):
    """Clamped B-spline avoidance optimised by CasADi/IPOPT with exact dense verification (module docstring)."""

    name = "casadi-bspline"
    capabilities = Capabilities(multiple_obstacles=True, continuity="G2", needs_setup=True)
    parameters = {
        "degree": Param(3, "B-spline degree", choices=(3, 5)),
        "n_ctrl": Param(13, "number of control points of the spline", low=7, high=200),
        "colloc_per_ctrl": Param(5, "collocation points per control point (>= 5)", low=5, high=50),
        "curvature_weight": Param(0.1, "weight w of ∫(κ/κmax)² ds against length (dimensionless)",
                                  low=0.0, high=1e3),
        "v_min": Param(0.3, "speed lower bound |r'(u)|, in units of the initial guess's length (u in [0, 1])",
                       low=1e-3, high=0.9),
        "max_wall_time": Param(60.0, "hang guard (s): IPOPT's wall-time limit per solve, and the plan's; past it "
                               "the plan returns 'timeout' (results never depend on it below)", low=1e-4,
                               high=3600.0),
        "max_iter": Param(1000, "IPOPT iteration limit per solve", low=1, high=100_000),
        "iter_budget": Param(1500, "IPOPT iterations per window set (all guesses and rounds): once spent, no "
                             "further solve is started (a deterministic bound on a plan's work: at most "
                             "iter_budget + max_iter iterations)", low=1, high=1_000_000),
        "refine_rounds": Param(4, "re-solves after a failed dense verification", low=0, high=20),
        "densify_above": Param(0.02, "a relative curvature overshoot above this switches to doubled collocation",
                               low=0.0, high=10.0),
        "kappa_safety": Param(0.995, "first solve uses the bound kappa_safety * κmax", low=0.5, high=1.0),
        "kappa_rtol": Param(KAPPA_RTOL, "ok needs exact max curvature <= κmax (1 + kappa_rtol)", low=0.0, high=0.1),
        "clearance_tol": Param(CLEARANCE_TOL, "ok needs exact clearance >= -clearance_tol (m)", low=0.0, high=1.0),
        "radius_pad": Param(1e-4, "safety radii are inflated by this fraction in the NLP", low=0.0, high=0.5),
        "radius_pad_sagitta": Param(1.5, "safety radii are also inflated by this multiple of h²/(8R), h the "
                                    "collocation spacing (m)", low=0.0, high=10.0),
        "lead_factor": Param(3.0, "window lead before/after the obstacles, in turning radii 1/κmax (+ R)",
                             low=0.0, high=50.0),
        "locality": Param("local", "'local' = no window contains a held waypoint (methods.holding; the "
                          "reference is g2cbs with the same locality); 'free' = windows may swallow any waypoint",
                          choices=("local", "free")),
        "initial_guess": Param("g2cbs", "initial guess: 'g2cbs' = fit to the corrected G2CBS path, falling back "
                               "to the detour guess; 'offset' = the detour guess only (common.detour_points)",
                               choices=("g2cbs", "offset")),
    }

    def __init__(self, **params: Any):
        super().__init__(**params)
        self._nlps: dict[tuple, SplineNLP] = {}
        self._reference = ReferencePath(locality=self.params["locality"]) \
            if self.params["initial_guess"] == "g2cbs" else None

    # -- NLP cache -------------------------------------------------------------------------------------
    @property
    def n_colloc(self) -> int:
        return int(self.params["n_ctrl"] * self.params["colloc_per_ctrl"])

    def nlp(self, n_obs: int, dense: bool = False) -> SplineNLP:
        """The cached NLP for ``n_obs`` obstacles (built on first use); ``dense`` doubles the collocation."""
        n_colloc = self.n_colloc * (2 if dense else 1)
        key = (self.params["degree"], self.params["n_ctrl"], n_colloc, n_obs, self.params["max_wall_time"],
               self.params["max_iter"])
        if key not in self._nlps:
            self._nlps[key] = SplineNLP(*key)
        return self._nlps[key]

    def setup(self) -> None:
        """Builds the NLPs for one and two obstacles, normal and dense (others are built on first use), and
        loads the reference path's compiled detour design (``methods.g2cbs.design_kernel``)."""
        for n in (1, 2):
            self.nlp(n)
            self.nlp(n, dense=True)
        design_kernel.warm_up()  # the reference path's detour design

    # -- initial guesses -------------------------------------------------------------------------------
    @staticmethod
    def _resample(points: np.ndarray, m: int) -> np.ndarray:
        seg = np.hypot(*np.diff(points, axis=0).T)
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        s = np.linspace(0.0, cum[-1], m)
        return np.column_stack([np.interp(s, cum, points[:, 0]), np.interp(s, cum, points[:, 1])])

    def _guesses(self, scenario: Scenario, win: Window, reference: Path | None):
        """Initial point sets (m, 2) in metres along the window, best first: the reference (corrected
        G2CBS) between entry and exit, then the detour guess (``common.detour_points``: away from the
        centres, then left, then right)."""
        m = 4 * self.params["n_ctrl"]
        out = []
        if reference is not None:
            poly = path_polyline(reference)
            (s_e, s_x), dist = project_to_route(poly, np.array([win.entry, win.exit]))
            tol = 1e-6 * max(1.0, float(np.max(np.abs(poly))))
            if np.all(dist < tol) and s_x > s_e:
                cum = route_stations(poly)
                s = np.linspace(s_e, s_x, m)
                out.append(("g2cbs", np.column_stack([np.interp(s, cum, poly[:, 0]), np.interp(s, cum, poly[:, 1])])))
        out.append(("detour", self._resample(detour_points(scenario, win), m)))
        for sd in (1.0, -1.0):
            pts = self._resample(detour_points(scenario, win, side=sd), m)
            if not any(np.allclose(pts, q, rtol=0.0, atol=1e-9) for _, q in out):  # skip a repeated side
                out.append((f"detour-{'left' if sd > 0 else 'right'}", pts))
        return out

    # -- planning --------------------------------------------------------------------------------------
    def _plan(self, scenario: Scenario) -> PlanResult:
        t_start = time.perf_counter()
        prm = self.params
        reference = self._reference(scenario) if self._reference is not None else None
        local = prm["locality"] == "local"
        try:
            wins = choose_windows(scenario, reference, prm["lead_factor"], hold=local)
        except WindowError as exc:
            res = PlanResult("infeasible", message=str(exc))
            wins = None
        else:
            if not wins:
                return no_obstacle_result(scenario)
            res = self._plan_windows(scenario, wins, reference, t_start)
        if local and res.status in ("infeasible", "failed"):
            return held_fallback(scenario, res, wins, lambda: choose_windows(scenario, reference, prm["lead_factor"],
                                                                              hold=False),
                                 lambda w: self._plan_windows(scenario, w, reference, t_start))
        return res

    def _plan_windows(self, scenario: Scenario, wins: list[Window], reference: Path | None,
                      t_start: float) -> PlanResult:
        """The splines of the windows ``wins``, assembled and verified (or why not)."""
        prm = self.params
        info: dict[str, Any] = {"windows": [(w.entry.tolist(), w.exit.tolist()) for w in wins],
                                "n_obstacles": sum(len(w.obstacles) for w in wins), "attempts": [],
                                "iterations": 0, "solver_time": 0.0, "reference": reference is not None,
                                "guess": [], "rounds": [], "control_points": [],
                                "spline_max_curvature": 0.0, "spline_clearance": math.inf}
        info["window"] = info["windows"][0]
        guard = t_start + prm["max_wall_time"]  # hang guard only: every other stop is an iteration count
        splines = []
        for k, win in enumerate(wins):
            last = "no attempt"
            for guess_name, pts in self._guesses(scenario, win, reference):
                res = self._solve_from(scenario, win, guess_name, pts, info, k)
                if not isinstance(res, str):
                    splines.append(res)
                    break
                last = res
                if info["iterations"] >= prm["iter_budget"]:
                    if "budget" not in last:
                        last += f"; the plan's iteration budget ({prm['iter_budget']}) is spent"
                    break
                if info.get("ipopt_status") == "Maximum_WallTime_Exceeded" or time.perf_counter() > guard:
                    info["plan_time"] = time.perf_counter() - t_start
                    return PlanResult("timeout", message=f"hang guard: past max_wall_time = {prm['max_wall_time']} "
                                      f"s ({last})", info=info)
            if len(splines) <= k:
                info["plan_time"] = time.perf_counter() - t_start
                where = f" (window {k + 1} of {len(wins)})" if len(wins) > 1 else ""
                return PlanResult("failed", message=f"no verified spline{where}: {last}", info=info)
        return self._finish(scenario, wins, splines, info, t_start)

    def _solve_from(self, scenario: Scenario, win: Window, guess_name: str, pts: np.ndarray,
                    info: dict, k: int = 0) -> Path | str:
        """Solve and refine from one initial point set: the verified spline, or the reason it failed."""
        prm = self.params
        kappa = scenario.kappa_max
        # normalised frame: origin at entry, unit = the guess's length (so |r'(u)| is about 1)
        L = float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))
        org = win.entry
        te, tx = win.entry_tangent, win.exit_tangent
        e_n, x_n = np.zeros(2), (win.exit - org) / L
        pts_n = (pts - org) / L
        nlp = self.nlp(len(win.obstacles))
        z = nlp.fit(np.linspace(0.0, 1.0, len(pts_n)), pts_n, e_n, te, x_n, tx)
        kb = prm["kappa_safety"] * kappa * L
        # radii inflated by the sagitta of a circle chord between collocation points (h^2 / 8R, h the spacing
        # of the guess) times radius_pad_sagitta, plus the relative pad
        h = L / nlp.n_colloc
        pad = np.array([(o.safety_radius * (1.0 + prm["radius_pad"]) + prm["radius_pad_sagitta"] * h * h
                         / (8.0 * o.safety_radius)) / L for o in win.obstacles])
        centres = np.array([(o.center - org) / L for o in win.obstacles]).reshape(-1, 2)
        lam_x = lam_g = None
        dense = False
        reason = ""
        for rnd in range(prm["refine_rounds"] + 1):
            if info["iterations"] >= prm["iter_budget"]:
                spent = f"the plan's iteration budget ({prm['iter_budget']}) is spent"
                return f"{reason}; {spent}" if reason else spent
            p = np.concatenate([e_n, te, x_n, tx, [kb, kappa * L, prm["v_min"] ** 2, prm["curvature_weight"], 1.0],
                                np.column_stack([centres, pad]).ravel()])
            sol = nlp.solve(z, p, lam_x, lam_g)
            info["iterations"] += sol["iterations"]
            info["solver_time"] += sol["time"]
            att = {"window": k, "guess": guess_name, "round": rnd, "status": sol["status"],
                   "iterations": sol["iterations"], "time": sol["time"], "kappa_bound": kb / L,
                   "n_colloc": nlp.n_colloc}
            info["attempts"].append(att)
            info["ipopt_status"] = sol["status"]
            if sol["status"] not in _SOLVED:
                # (no time in the message: a row's text must not depend on the clock; info has the times)
                return f"IPOPT {sol['status']} after {sol['iterations']} iterations"
            ctrl = org + L * nlp.ctrl(sol["z"], e_n, te, x_n, tx)
            spline = bspline_to_path(nlp.knots, nlp.degree, ctrl)
            kmax = spline.max_curvature()
            clr_each = [spline.min_distance(o.center) - o.safety_radius for o in win.obstacles]
            clr = min(clr_each)
            att.update(max_curvature=kmax, clearance=clr)
            k_ok = kmax <= kappa * (1.0 + prm["kappa_rtol"])
            c_ok = clr >= -prm["clearance_tol"]
            if k_ok and c_ok:
                info["spline_max_curvature"] = max(info["spline_max_curvature"], kmax)
                info["spline_clearance"] = min(info["spline_clearance"], clr)
                info["guess"].append(guess_name)
                info["rounds"].append(rnd)
                info["control_points"].append(ctrl)
                return spline
            reason = (f"dense check after {rnd + 1} solve(s): max curvature {kmax:.9g} (bound {kappa:.9g}), "
                      f"clearance {clr:.3g} m")
            z, lam_x, lam_g = sol["z"], sol["lam_x"], sol["lam_g"]
            # refine: a large overshoot lies between collocation points -> denser collocation; a small one
            # -> tighten the bound by the measured overshoot; an intrusion -> inflate that radius by it
            if not k_ok and math.isfinite(kmax) and kmax > kappa * (1.0 + prm["densify_above"]) and not dense:
                nlp = self.nlp(len(win.obstacles), dense=True)
                dense = True
                lam_x = lam_g = None
            elif not k_ok and math.isfinite(kmax) and kmax > 0:
                kb *= (kappa / kmax) * (1.0 - 1e-4)
            for j, cj in enumerate(clr_each):
                if cj < -prm["clearance_tol"]:
                    pad[j] += (-cj + 1e-4 * win.obstacles[j].safety_radius) / L
                    lam_x = lam_g = None
        return reason

    def _finish(self, scenario: Scenario, wins: list[Window], splines: list[Path], info: dict,
                t_start: float) -> PlanResult:
        """Assemble and verify the parts the spline checks did not cover: the smoothed route outside the
        windows (its corners' exact peak curvature by the closed form of errata E5, its exact clearance to
        every obstacle) and each spline's clearance to the obstacles outside its window."""
        prm = self.params
        kappa = scenario.kappa_max
        try:
            full, k_other = assemble_windows_peak(scenario, wins, splines)
        except SmoothingError as exc:
            return PlanResult("failed", message=f"route outside the windows cannot be smoothed: {exc}", info=info)
        ids = {id(p) for sp in splines for p in sp.pieces}
        others = [p for p in full.pieces if id(p) not in ids]
        kfull = max(k_other, info["spline_max_curvature"])
        clr = [info["spline_clearance"]]
        if others:
            rest = Path(others)
            clr += [rest.min_distance(o.center) - o.safety_radius for o in scenario.obstacles]
        best = min(clr)
        for w, sp, ctrl in zip(wins, splines, info["control_points"], strict=True):
            mine = {id(q) for q in w.obstacles}
            # the spline lies in the convex hull of its control points, so in their bounding disc: an obstacle
            # farther than the least clearance so far cannot lower it and is not measured (the same minimum)
            ctr = ctrl.mean(axis=0)
            rad = float(np.max(np.hypot(*(ctrl - ctr).T)))
            for o in scenario.obstacles:
                if id(o) in mine:
                    continue
                oc = o.center
                if math.hypot(oc[0] - ctr[0], oc[1] - ctr[1]) - rad - o.safety_radius >= best:
                    continue
                best = min(best, sp.min_distance(oc) - o.safety_radius)
        c_all = best
        info.update(max_curvature=kfull, clearance=c_all, plan_time=time.perf_counter() - t_start)
        if kfull > kappa * (1.0 + prm["kappa_rtol"]) or c_all < -prm["clearance_tol"]:
            return PlanResult("failed", message=f"assembled path fails the dense check: max curvature {kfull:.9g} "
                              f"(bound {kappa:.9g}), clearance {c_all:.3g} m", info=info)
        return PlanResult("ok", full, "verified B-spline avoidance", info)
