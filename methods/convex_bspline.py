"""``convex-bspline``: a clamped B-spline through the avoidance window, found by one convex program (CVXPY,
solved by Clarabel), whose curvature bound and clearance hold on the whole curve by construction.

The window (entry/exit on the route, G2 end conditions, prefix/suffix) is the one ``casadi-bspline`` uses
(``methods.spline_window``); the reference path that orients the convex constraints is the corrected G2CBS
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
prefix/suffix) is checked for curvature <= kappa_max (1 + 1e-9) and clearance >= -1e-9 m (``verify``:
"bound" proves each Bézier piece by the same argument applied to its own control points (curvature) and
by a half-plane holding its control points, the program's own half-plane normals among the candidates, or
the disc holding them (clearance), and falls back to the exact ``max_abs_curvature`` / ``min_distance`` of
the piece where that is not enough, e.g. the G2CBS spirals that reach kappa_max; "exact" computes
``Path.max_curvature()`` and ``Path.min_distance`` of the whole path; both are rigorous, "bound" is ~5x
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
feasible, so the objective cannot increase); measured gain on ``single``: about 0.05% of path length, so
the default is 0.

Guides (``guides``): the schedule runs with the corrected G2CBS path as guide (the detour guide, the
windowed route with every point inside a safety circle pushed radially out to 1.05 R, when G2CBS has no
path) and, by default ("g2cbs+chord"), once more with the chord guide (the straight entry-exit chord pushed
out of the circles the same way); the shorter certified spline is kept. All use the same window (chosen
with the G2CBS path, as ``casadi-bspline`` does). The direction constraints make the spline follow its
guide's turns, so a G2CBS path with wide detours gives a long spline; measured on 200 ``single``
scenarios against ``casadi-bspline``: with the G2CBS guide alone the length ratio is median 1.0008, mean
1.0040, max 1.148; adding the chord guide gives median 1.0004, mean 0.9995, max 1.024, for about twice the
solves ("g2cbs" alone is the faster option). The chord guide is skipped when the G2CBS stretch is at most
``chord_if_longer`` (1.02) times as long as the chord guide, or when the G2CBS-guided spline (solved first)
is at most ``chord_if_spline_longer`` (1.03) times as long as it, where it rarely helps (measured on
``single``: the second rule skips 18 of 52 chord solves and lengthens 8 full paths, by 0.49% at most). The
certificate holds for any guide; only the length and the feasibility depend on it.

Speed (``benchmark/bench_convex.py``, 200 ``single`` scenarios, seed 0, one BLAS thread, 5 timed calls per
scenario after a warm-up, on 2 cores shared with other agents, load ~1.1-1.3): plan median 4.8 ms (IQR
3.9-5.9 ms), re-solve of a cached shape median 0.71 ms (IQR 0.49-1.07 ms); before the direct re-solve and
the cheaper conversion/verification the plan median was 9.7-12 ms and a re-solve 1.7-3 ms. The rest of a
one-solve plan (~4.4 ms median) goes (cProfile shares, approximate) to the G2CBS reference and the window
choice (~1.2 ms), the solve (~0.8 ms), the exact curvature maxima of the G2CBS spirals in the
prefix/suffix (~0.6 ms) and the guide, certificate, conversion and assembly.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any, ClassVar

import numpy as np

from scenarios import Scenario

from .base import Capabilities, Method, Param, PlanResult
from .g2cbs import SmoothingError, smooth
from .geometry import Bezier, CubicBezier, Line, Path, clamped_knots, derivative_control_points
from .geometry.bspline import basis_matrix, bezier_control_points
from .spline_window import Window, WindowError, assemble, choose_window, end_condition_controls

__all__ = ["ConvexBSpline", "ConvexProgram", "Guide", "SpanParameters", "WindowSolution", "bezier_curvature_bound",
           "bezier_curvature_bounds", "certificate_bound", "detour_points", "detour_reference", "shape_for",
           "solve_window", "span_parameters", "spline_length_estimate", "verify_path"]

#: verification tolerances of the issue (relative curvature, absolute clearance in m)
KAPPA_RTOL = 1e-9
CLEARANCE_ATOL = 1e-9
#: samples of the reference per span used to orient its constraints
_PER_SPAN = 8


def _derivative_maps(n_ctrl: int, degree: int) -> tuple[np.ndarray, list[np.ndarray]]:
    """Knots and the matrices D1, D2, D3 with Q = D1 P, S = D2 P, J = D3 P (derivative control points)."""
    knots = clamped_knots(n_ctrl, degree)
    maps = []
    k, M, p = knots, np.eye(n_ctrl), degree
    for _ in range(min(3, degree)):
        M, k = derivative_control_points(k, p, M)
        p -= 1
        maps.append(M)
    return knots, maps


class ConvexProgram:
    """The parametrised convex program of one shape: ``n_ctrl`` control points of degree ``degree`` and
    ``n_obs`` obstacles, in a scaled frame (coordinates divided by the window's speed scale V).

    ``solve`` takes the parameter values (scaled) and returns the control points (scaled) or None.
    """

    def __init__(self, n_ctrl: int, degree: int, n_obs: int, w_length: float, w_accel: float, w_jerk: float,
                 ends: str = "free"):
        import cvxpy as cp
        import scipy.sparse as sp

        self.n_ctrl, self.degree, self.n_obs, self.ends = n_ctrl, degree, n_obs, ends

        self.knots, dense = _derivative_maps(n_ctrl, degree)
        # sparse: a dense numpy constant would carry its zeros into the conic matrices (and Clarabel's KKT
        # factorisation), which made a 48-point solve 6x slower
        maps = [sp.csr_matrix(M) for M in dense]
        D1, D2 = maps[0], maps[1]
        n, p = n_ctrl, degree
        ns = n - p
        self.n_spans = ns
        z = cp.Variable(2 * n, name="P")  # (x_0..x_{n-1}, y_0..y_{n-1}): a plain variable for quad_form
        X = cp.reshape(z, (n, 2), order="F")
        if ends == "fixed":  # P0..P2 and P_{n-3}..P_{n-1} given
            self.head = cp.Parameter((3, 2), name="head")
            self.tail = cp.Parameter((3, 2), name="tail")
            end_cons = [X[:3] == self.head, X[-3:] == self.tail]
        else:  # P0 = e, P1 = e + a0 t, P2 = e + (a0 + a1) t (likewise at the exit), a >= 0 free
            self.e0, self.t0 = cp.Parameter(2, name="e0"), cp.Parameter(2, name="t0")
            self.e1, self.t1 = cp.Parameter(2, name="e1"), cp.Parameter(2, name="t1")
            self.a = cp.Variable(4, nonneg=True, name="a")
            a = self.a
            end_cons = [X[0] == self.e0, X[1] == self.e0 + a[0] * self.t0,
                        X[2] == self.e0 + (a[0] + a[1]) * self.t0, X[n - 1] == self.e1,
                        X[n - 2] == self.e1 - a[2] * self.t1, X[n - 3] == self.e1 - (a[2] + a[3]) * self.t1]
        self.normals = [cp.Parameter((ns, 2), name=f"a{o}") for o in range(n_obs)]
        self.offsets = [cp.Parameter(ns, name=f"b{o}") for o in range(n_obs)]
        self.tdir = cp.Parameter((ns, 2), name="t")
        self.vmin = cp.Parameter(ns, name="v")
        self.smax = cp.Parameter(n - 2, nonneg=True, name="s")
        Q, S = D1 @ X, D2 @ X
        cons = list(end_cons)
        for a, b in zip(self.normals, self.offsets, strict=True):
            for i in range(p + 1):  # every control point of span j in its half-plane
                cons.append(cp.sum(cp.multiply(a, X[i:i + ns]), axis=1) >= b)
        for i in range(p):  # every r' control point of span j: Q . t_j >= v_j
            cons.append(cp.sum(cp.multiply(self.tdir, Q[i:i + ns]), axis=1) >= self.vmin)
        cons.append(cp.SOC(self.smax, S, axis=1))  # ||S_k|| <= kappa_max v^2 (cone rows straight from D2 P)
        # objective as one constant quadratic form per coordinate, H = sum_k w_k D_k^T D_k / rows_k (no
        # auxiliary variables for Q, S, J in the conic form)
        H = w_length * (D1.T @ D1) / D1.shape[0] + w_accel * (D2.T @ D2) / D2.shape[0]
        if len(maps) > 2 and w_jerk > 0:
            H = H + w_jerk * (maps[2].T @ maps[2]) / maps[2].shape[0]
        H = sp.csc_matrix(0.5 * (H + H.T))
        obj = cp.quad_form(z, sp.csc_matrix(sp.block_diag([H, H])), assume_PSD=True)
        self.X, self.z = X, z
        self.problem = cp.Problem(cp.Minimize(obj), cons)
        assert self.problem.is_dcp(dpp=True)
        self._cp = cp
        self._direct: _Direct | None = None
        self.a_value: np.ndarray | None = None

    def compile(self) -> None:
        """Canonicalise the parametrised problem now (otherwise the first solve does it) and prepare the
        direct Clarabel path (``_Direct``)."""
        if self._direct is None:
            self._direct = _Direct(self)

    def solve(self, ends, normals, offsets, tdir, vmin, smax, backend: str = "direct"
              ) -> tuple[np.ndarray | None, str, float]:
        """(control points or None, solver status, solve wall time in s). ``ends`` = (head, tail) for fixed
        ends, (e0, t0, e1, t1) for free ones; then ``self.a_value`` holds the ray offsets.

        ``backend="direct"``: the parameter values go through CVXPY's compiled parameter-to-data map
        (``_Direct``) into one persistent Clarabel solver whose data are updated in place; "cvxpy":
        ``problem.solve(solver=CLARABEL)`` (the same program and solver, with CVXPY's per-solve overhead)."""
        if self.ends == "fixed":
            values = dict(zip((self.head, self.tail), ends, strict=True))
        else:
            values = dict(zip((self.e0, self.t0, self.e1, self.t1), ends, strict=True))
        for o in range(self.n_obs):
            values[self.normals[o]], values[self.offsets[o]] = normals[o], offsets[o]
        values[self.tdir], values[self.vmin], values[self.smax] = tdir, vmin, smax
        t0 = time.perf_counter()
        if backend == "direct":
            self.compile()
            x, status = self._direct.solve(values)
            dt = time.perf_counter() - t0
            if x is None:
                return None, f"convex program {status}", dt
            self.a_value = x[self._direct.a_cols] if self.ends != "fixed" else None
            return x[self._direct.z_cols].reshape(2, -1).T.copy(), "optimal", dt
        cp = self._cp
        for par, val in values.items():
            par.value = val
        try:
            self.problem.solve(solver=cp.CLARABEL)
        except cp.error.SolverError as e:
            return None, f"solver error: {e}", time.perf_counter() - t0
        dt = time.perf_counter() - t0
        status = self.problem.status
        if status != cp.OPTIMAL or self.z.value is None:
            return None, f"convex program {status}", dt
        self.a_value = np.asarray(self.a.value, dtype=float) if self.ends != "fixed" else None
        return np.array(self.z.value).reshape(2, -1).T.copy(), str(status), dt


class _Direct:
    """Re-solve path of a ``ConvexProgram`` without CVXPY's per-solve work (parameter validation, sparse
    re-assembly, solution unpacking: ~1.5 ms of a 3 ms re-solve).

    CVXPY compiles the DPP problem once (``get_problem_data``); its conic form is min 1/2 x'Px + q'x subject
    to A x + s = b, s in the cones, with P and q constant here and the non-zeros of [A | b] a linear map
    (CVXPY's reduced parameter tensor T) of the parameter vector. A fixed sparsity pattern (explicit zeros
    kept) lets one Clarabel solver be built on the first solve and updated in place (``update(A=, b=)``,
    presolve off) for every later one: no re-allocation, no new symbolic factorisation. The problem solved
    is exactly the one ``problem.solve(solver=CLARABEL)`` solves (same data, same solver; Clarabel keeps
    the first data's equilibration scaling, which changes the iterates, not the problem)."""

    def __init__(self, prog: ConvexProgram):
        import clarabel
        import scipy.sparse as sp
        from cvxpy.reductions.solvers.conic_solvers.clarabel_conif import CLARABEL, dims_to_solver_cones

        cp = prog._cp
        data, _, _ = prog.problem.get_problem_data(cp.CLARABEL)
        pp = data["param_prob"]
        nvar = pp.x.size
        ra = pp.reduced_A
        ra.cache(keep_zeros=True)
        indices, indptr, (m, ncol) = ra.problem_data_index
        if ncol != nvar + 1 or pp.reduced_P.matrix_data[:, :-1].count_nonzero() or \
                pp.q[:, :-1].count_nonzero():
            raise RuntimeError("unexpected conic form: P and q must not depend on the parameters")
        self.T = sp.csr_matrix(ra.reduced_mat)
        self.nnz_a = int(indptr[nvar])
        self.A_index = (np.asarray(indices[:self.nnz_a]), np.asarray(indptr[:nvar + 1]), (m, nvar))
        self.b_rows = np.asarray(indices[self.nnz_a:])
        self.m = m
        self.layout = [(par, pp.param_id_to_col[par.id], pp.param_id_to_size[par.id])
                       for par in prog.problem.parameters()]
        self.vec = np.zeros(pp.total_param_size + 1)
        self.vec[pp.param_id_to_col[-1]] = 1.0  # the constant column (CVXPY's CONSTANT_ID = -1)
        P, q, _, _, _ = pp.apply_parameters(quad_obj=True)
        self.P, self.q = sp.triu(sp.csc_matrix(P)).tocsc(), np.asarray(q, dtype=float)
        self.cones = dims_to_solver_cones(data["dims"])
        cols = {v.id: (pp.var_id_to_col[v.id], v.size) for v in pp.variables}
        z0, nz = cols[prog.z.id]
        self.z_cols = np.arange(z0, z0 + nz)
        a_cols = [c for v in pp.variables if v.name() == "a" for c in [cols[v.id]]]
        self.a_cols = np.arange(a_cols[0][0], a_cols[0][0] + a_cols[0][1]) if a_cols else None
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.presolve_enable = False  # data updates need the unreduced problem
        # no iterative refinement of the KKT solves: halves the solve time (0.75 vs 1.3 ms median on
        # 'single'), same 193 ok and the same lengths there; the certificate is re-checked on the result
        settings.iterative_refinement_enable = False
        self.settings, self._clarabel, self.solver = settings, clarabel, None
        self.status_map = dict(CLARABEL.STATUS_MAP)

    def solve(self, values: dict) -> tuple[np.ndarray | None, str]:
        """(primal x or None, Clarabel's status) for the parameter ``values`` ({Parameter: array})."""
        vec = self.vec
        for par, col, size in self.layout:
            vec[col:col + size] = np.asarray(values[par], dtype=float).ravel(order="F")
        flat = self.T @ vec
        a_data = -flat[:self.nnz_a]  # CVXPY's form is A x + b in K; Clarabel's A x + s = b: A -> -A
        b = np.zeros(self.m)
        b[self.b_rows] = flat[self.nnz_a:]
        if self.solver is None:
            import scipy.sparse as sp

            A = sp.csc_matrix((a_data, *self.A_index[:2]), shape=self.A_index[2])
            self.solver = self._clarabel.DefaultSolver(self.P, self.q, A, b, self.cones, self.settings)
        else:
            self.solver.update(A=a_data, b=b)
        sol = self.solver.solve()
        status = self.status_map.get(str(sol.status), "solver_error")  # CVXPY's names, as problem.status
        if status != "optimal":
            return None, status
        return np.asarray(sol.x, dtype=float), status


@dataclass
class SpanParameters:
    """Per-span choices orienting the convex constraints (metres, unscaled): unit tangents t (ns, 2),
    speeds v (ns,) in m per unit u, and per obstacle unit normals (n_obs, ns, 2) and offsets (n_obs, ns) of
    the half-planes a . x >= b."""

    tdir: np.ndarray
    vmin: np.ndarray
    normals: np.ndarray
    offsets: np.ndarray


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


def span_parameters(points: np.ndarray, tangents: np.ndarray, n_spans: int, obstacles, speed: float,
                    alpha: float) -> SpanParameters:
    """Constraint orientation from a guide curve sampled at ``n_spans * m + 1`` points evenly in u
    (``points``, unit ``tangents``): t_j = mean tangent over span j, v_j = alpha * speed, and for each
    obstacle the normal = mean unit direction from its centre to the span's points (the direction of the
    nearest point when the mean degenerates), offset a . c + R."""
    m = (len(points) - 1) // n_spans
    idx = np.arange(n_spans)[:, None] * m + np.arange(m + 1)[None, :]
    pts, tan = points[idx], tangents[idx]  # (ns, m+1, 2)
    tdir = _unit(tan.mean(axis=1))
    normals = np.zeros((len(obstacles), n_spans, 2))
    offsets = np.zeros((len(obstacles), n_spans))
    for o, ob in enumerate(obstacles):
        c = np.asarray(ob.center, dtype=float)
        rel = pts - c
        d = np.linalg.norm(rel, axis=-1)
        mean = (rel / np.where(d > 0, d, 1.0)[..., None]).mean(axis=1)
        near = rel[np.arange(n_spans), np.argmin(d, axis=1)]
        weak = np.linalg.norm(mean, axis=1) < 0.2
        a = np.where(weak[:, None], near, mean)
        a = _unit(a)
        a[np.linalg.norm(a, axis=1) == 0] = np.array([0.0, 1.0])
        normals[o] = a
        offsets[o] = a @ c + ob.safety_radius
    return SpanParameters(tdir, np.full(n_spans, alpha * speed), normals, offsets)


def _s_bounds(vmin: np.ndarray, n_ctrl: int, degree: int, kappa_max: float) -> np.ndarray:
    """Bound on ||S_k|| (k = 0..n-3): the smallest kappa_max v_j^2 over the spans j holding S_k
    (j = k-p+2..k)."""
    ns = n_ctrl - degree
    out = np.empty(n_ctrl - 2)
    for k in range(n_ctrl - 2):
        js = range(max(0, k - degree + 2), min(ns - 1, k) + 1)
        out[k] = kappa_max * min(vmin[j] for j in js) ** 2
    return out


def certificate_bound(ctrl: np.ndarray, degree: int, tdir: np.ndarray) -> np.ndarray:
    """Per span j, the certified curvature bound max_k ||S_k|| / (min_k Q_k . t_j)^2 (1/m) of the control
    points ``ctrl`` (m) with directions ``tdir``; inf where some Q_k . t_j <= 0."""
    n = len(ctrl)
    knots = clamped_knots(n, degree)
    Q, k1 = derivative_control_points(knots, degree, ctrl)
    S, _ = derivative_control_points(k1, degree - 1, Q)
    ns = n - degree
    # speed_j = min_{i<p} Q_{j+i} . t_j; acc_j = max_{i<p-1} ||S_{j+i}||
    speed = np.min(np.stack([np.einsum("ij,ij->i", Q[i:i + ns], tdir) for i in range(degree)]), axis=0)
    sn = np.hypot(S[:, 0], S[:, 1])
    acc = np.max(np.stack([sn[i:i + ns] for i in range(degree - 1)]), axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(speed > 0, acc / np.where(speed > 0, speed, 1.0) ** 2, np.inf)


def _clearance_margin(ctrl: np.ndarray, degree: int, params: SpanParameters) -> float:
    """min over (span, obstacle) of a . P_k - b over the span's control points (m); >= 0 certifies."""
    if params.normals.shape[0] == 0:
        return math.inf
    ns = len(ctrl) - degree
    worst = math.inf
    for o in range(params.normals.shape[0]):
        for i in range(degree + 1):
            worst = min(worst, float(np.min(np.einsum("ij,ij->i", params.normals[o], ctrl[i:i + ns])
                                            - params.offsets[o])))
    return worst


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
    cls = CubicBezier if degree == 3 else Bezier
    return Path([cls._trusted(b - b[0], b[0].copy(), 0.0) for b in B])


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


@lru_cache(maxsize=16)
def _bernstein(degree: int, per_piece: int) -> np.ndarray:
    """Bernstein basis of ``degree`` at t = 0, 1/per_piece, ..., 1: (per_piece + 1, degree + 1)."""
    t = np.linspace(0.0, 1.0, per_piece + 1)[:, None]
    k = np.arange(degree + 1)[None, :]
    B = np.array([math.comb(degree, j) for j in range(degree + 1)]) * t**k * (1.0 - t) ** (degree - k)
    B.flags.writeable = False
    return B


class Guide:
    """A reference path as a dense polyline (points, unit tangents, cumulative chord length s in m), for
    orienting the constraints cheaply: Bézier pieces are sampled in their own parameter (``per_piece``
    points), arcs and lines in arc length. Its ``project`` and ``sample`` are approximations of the path's
    exact ones to the sampling (the guide only chooses parameters; the certificate does not rely on it)."""

    @classmethod
    def from_points(cls, points: np.ndarray) -> Guide:
        """The guide of a polyline through ``points`` (k, 2), m (tangents: the segments' directions)."""
        g = cls.__new__(cls)
        P = np.asarray(points, dtype=float)
        keep = np.concatenate([[True], np.hypot(*np.diff(P, axis=0).T) > 1e-12])
        P = P[keep]
        seg = _unit(np.diff(P, axis=0))
        g.pts, g.tan = P, np.vstack([seg, seg[-1:]])
        g.s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(P, axis=0).T))])
        return g

    def __init__(self, path: Path, per_piece: int = 48):
        pts: list = [None] * len(path.pieces)
        tan: list = [None] * len(path.pieces)
        beziers: dict[int, list[int]] = {}
        for i, piece in enumerate(path.pieces):
            if isinstance(piece, Bezier):
                beziers.setdefault(piece.degree, []).append(i)
            elif isinstance(piece, Line):
                pts[i] = np.array([piece.start, piece.end])
                d = _unit(piece.end - piece.start)
                tan[i] = np.array([d, d])
            else:
                sl = np.linspace(0.0, piece.length, per_piece + 1)
                pts[i] = piece.point_at(sl)
                h = piece.heading_at(sl)
                tan[i] = np.stack([np.cos(h), np.sin(h)], axis=1)
        for deg, idx in beziers.items():  # all pieces of one degree at once, in their own parameter t
            P = np.stack([path.pieces[i].P for i in idx])  # (k, deg+1, 2)
            B0, B1 = _bernstein(deg, per_piece), _bernstein(deg - 1, per_piece)
            xy = np.einsum("tj,kjc->ktc", B0, P)
            d1 = np.einsum("tj,kjc->ktc", B1, np.diff(P, axis=1))
            for k, i in enumerate(idx):
                pts[i], tan[i] = xy[k], _unit(d1[k])
        P, T = np.concatenate(pts), np.concatenate(tan)
        keep = np.concatenate([[True], np.hypot(*np.diff(P, axis=0).T) > 1e-12])
        self.pts, self.tan = P[keep], T[keep]
        self.s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(self.pts, axis=0).T))])

    @property
    def length(self) -> float:
        return float(self.s[-1])

    def project(self, q, s_min: float = 0.0) -> tuple[float, float]:
        """(s, distance) of the polyline point nearest to q (m), among segments ending after s_min."""
        A, B = self.pts[:-1], self.pts[1:]
        D = B - A
        L2 = np.einsum("ij,ij->i", D, D)
        t = np.clip(np.einsum("ij,ij->i", np.asarray(q, float) - A, D) / L2, 0.0, 1.0)
        d = np.hypot(*(A + t[:, None] * D - q).T)
        d[self.s[1:] < s_min] = np.inf
        k = int(np.argmin(d))
        return float(self.s[k] + t[k] * math.sqrt(L2[k])), float(d[k])

    def sample(self, s0: float, s1: float, count: int) -> tuple[np.ndarray, np.ndarray]:
        """``count`` points and unit tangents evenly spaced in s on [s0, s1]."""
        s = np.linspace(s0, s1, count)
        pts = np.stack([np.interp(s, self.s, self.pts[:, 0]), np.interp(s, self.s, self.pts[:, 1])], axis=1)
        tan = np.stack([np.interp(s, self.s, self.tan[:, 0]), np.interp(s, self.s, self.tan[:, 1])], axis=1)
        return pts, _unit(tan)


def _guide_from_path(ref: Guide, s0: float, s1: float, n_spans: int) -> tuple[np.ndarray, np.ndarray]:
    return ref.sample(s0, s1, n_spans * _PER_SPAN + 1)


def _guide_from_spline(ctrl: np.ndarray, degree: int, n_spans: int) -> tuple[np.ndarray, np.ndarray]:
    knots = clamped_knots(len(ctrl), degree)
    u = np.linspace(0.0, 1.0, n_spans * _PER_SPAN + 1)
    return basis_matrix(knots, degree, u) @ ctrl, _unit(basis_matrix(knots, degree, u, 1) @ ctrl)


def _mirror(points: np.ndarray, tangents: np.ndarray, a: np.ndarray, b: np.ndarray):
    """Reflect points and tangents across the line through a and b."""
    e = _unit(b - a)
    rel = points - a
    along = rel @ e
    pts = a + 2.0 * along[:, None] * e - rel
    tan = 2.0 * (tangents @ e)[:, None] * e - tangents
    return pts, tan


class _Solver:
    """The per-shape program cache of one ConvexBSpline instance."""

    def __init__(self, degree: int, weights: tuple[float, float, float], tighten: float, ends: str = "free",
                 backend: str = "direct"):
        self.degree, self.weights, self.tighten, self.ends, self.backend = degree, weights, tighten, ends, backend
        self.programs: dict[tuple[int, int], ConvexProgram] = {}

    def program(self, n_ctrl: int, n_obs: int) -> ConvexProgram:
        key = (n_ctrl, n_obs)
        if key not in self.programs:
            self.programs[key] = ConvexProgram(n_ctrl, self.degree, n_obs, *self.weights, ends=self.ends)
        return self.programs[key]

    def attempt(self, window: Window, kappa_max: float, n_ctrl: int, params: SpanParameters,
                speed: float, obstacles) -> tuple[np.ndarray | None, str, float]:
        """One solve with the given orientation (``params`` is adjusted in place at the fixed ends, see
        ``_fit_ends``): (control points in m or None, status, solve time s)."""
        p = self.degree
        prog = self.program(n_ctrl, len(params.normals))
        o, V = window.entry, speed  # scaled frame: x' = (x - o) / V
        te, tx = window.entry_tangent, window.exit_tangent
        if self.ends == "fixed":
            h = 1.0 / (n_ctrl - p)
            head, tail = end_condition_controls(window, n_ctrl, p, step=speed * h / p, ratio=2.0)
            ends = ((head - o) / V, (tail - o) / V)
        else:
            head, tail = np.array([window.entry]), np.array([window.exit])
            ends = (np.zeros(2), te, (window.exit - o) / V, tx)
        reason = _fit_ends(params, head, tail, p, window, obstacles, speed)
        if reason:
            return None, reason, 0.0
        eps = self.tighten
        normals = params.normals
        # tightened: b + eps (|b| + 1) in the scaled frame (always stricter, whatever the sign of b)
        offsets = []
        for k in range(len(normals)):
            b = (params.offsets[k] - normals[k] @ o) / V
            offsets.append(b + eps * (np.abs(b) + 1.0))
        vmin = params.vmin / V
        smax = _s_bounds(vmin, n_ctrl, p, kappa_max * V) * (1 - eps)
        X, status, dt = prog.solve(ends, list(normals), offsets, params.tdir, vmin * (1 + eps), smax,
                                   backend=self.backend)
        if X is None:
            return None, status, dt
        ctrl = o + V * X
        if self.ends == "fixed":
            ctrl[:3], ctrl[-3:] = head, tail  # the end conditions exactly
        else:  # exactly on the entry/exit rays
            a = np.maximum(prog.a_value, 0.0) * V
            ctrl[0], ctrl[1], ctrl[2] = window.entry, window.entry + a[0] * te, window.entry + (a[0] + a[1]) * te
            ctrl[-1], ctrl[-2] = window.exit, window.exit - a[2] * tx
            ctrl[-3] = window.exit - (a[2] + a[3]) * tx
        return ctrl, status, dt


def _fit_ends(params: SpanParameters, head: np.ndarray, tail: np.ndarray, degree: int, window: Window,
              obstacles, speed: float) -> str:
    """Make the spans holding fixed control points consistent with them (in place), or say why not.

    Directions: a span whose fixed r' control points (Q_0 = Q_1 = V t_entry, V = ``speed``, likewise at the exit) fail
    Q . t >= v gets the entry (exit) tangent. Half-planes: a span whose fixed control points are not all in
    its half-plane gets the normal pointing from the centre to its nearest fixed point, if that holds them
    all. Returns "" or the reason no choice works (a fixed point inside a safety circle)."""
    ns = len(params.tdir)
    n = ns + degree
    if len(head) == 3:  # fixed ends: Q_0 = Q_1 = V t
        fixed = {0: head[0], 1: head[1], 2: head[2], n - 3: tail[0], n - 2: tail[1], n - 1: tail[2]}
    else:  # free ends: only P_0 and P_{n-1} fixed; Q_0, Q_1 along t with free length
        fixed = {0: head[0], n - 1: tail[-1]}
    for j in range(ns):
        for k in (0, 1, n - 3, n - 2):  # r' control points along the end tangents (indices of Q)
            if j <= k <= j + degree - 1:
                t_end = window.entry_tangent if k < 2 else window.exit_tangent
                c = float(np.dot(t_end, params.tdir[j]))
                if (len(head) == 3 and speed * c < params.vmin[j] * (1 + 1e-5)) or (len(head) == 1 and c < 0.7):
                    params.tdir[j] = t_end
    for o, ob in enumerate(obstacles):
        c, R = np.asarray(ob.center, dtype=float), ob.safety_radius
        for j in range(ns):
            pts = [fixed[k] for k in range(j, j + degree + 1) if k in fixed]
            if not pts:
                continue
            P = np.array(pts)
            a, b = params.normals[o, j], params.offsets[o, j]
            if np.min(P @ a) - b >= 1e-9 * R:
                continue
            d = np.linalg.norm(P - c, axis=1)
            if np.min(d) <= R * (1 + 1e-6):
                return (f"a fixed end control point ({P[np.argmin(d)].tolist()}) is within the safety circle of "
                        f"obstacle {o}: the end conditions leave no room at this n_ctrl")
            a = (P[np.argmin(d)] - c) / np.min(d)
            b = float(a @ c + R)
            if np.min(P @ a) - b < 1e-9 * R:
                return f"the fixed end control points of span {j} fit in no half-plane outside obstacle {o}"
            params.normals[o, j], params.offsets[o, j] = a, b
    return ""


def _certified(ctrl: np.ndarray, degree: int, params: SpanParameters, kappa_max: float) -> tuple[bool, float, float]:
    kb = float(np.max(certificate_bound(ctrl, degree, params.tdir)))
    cm = _clearance_margin(ctrl, degree, params)
    return (kb <= kappa_max and cm >= 0.0), kb, cm


def _refined(ctrl: np.ndarray, degree: int, old: SpanParameters, obstacles, kappa_max: float) -> SpanParameters:
    """Directions, speeds and half-planes re-centred on the solution ``ctrl``, span by span, kept only where
    ``ctrl`` satisfies them (so the previous solution stays feasible and the objective cannot increase)."""
    n = len(ctrl)
    ns = n - degree
    pts, tan = _guide_from_spline(ctrl, degree, ns)
    new = span_parameters(pts, tan, ns, obstacles, 1.0, 0.0)
    knots = clamped_knots(n, degree)
    Q, _ = derivative_control_points(knots, degree, ctrl)
    tdir, vmin = old.tdir.copy(), old.vmin.copy()
    for j in range(ns):
        v_new = 0.999 * float(np.min(Q[j:j + degree] @ new.tdir[j]))  # 0.999: room for the tightening
        if v_new >= old.vmin[j]:  # keeps Q . t >= v and ||S|| <= kappa_max v^2 for the old solution
            tdir[j], vmin[j] = new.tdir[j], v_new
    normals, offsets = old.normals.copy(), old.offsets.copy()
    for o in range(len(obstacles)):
        for j in range(ns):
            a, b = new.normals[o, j], new.offsets[o, j]
            if np.min(ctrl[j:j + degree + 1] @ a) - b >= 0.0:
                normals[o, j], offsets[o, j] = a, b
    return SpanParameters(tdir, vmin, normals, offsets)


def _verify(path: Path, obstacles, kappa_max: float) -> tuple[bool, float, float]:
    """Exact max curvature (1/m) and exact clearance (m) of ``path``; ok when within the issue's bounds."""
    kmax = path.max_curvature()
    clear = path.clearance(obstacles)
    return (kmax <= kappa_max * (1 + KAPPA_RTOL) and clear >= -CLEARANCE_ATOL), kmax, clear


def bezier_curvature_bounds(P: np.ndarray) -> np.ndarray:
    """Upper bounds (1/m) on |curvature| over Bézier pieces from their own control points P (m, deg+1, 2):
    with D1, D2 the control points of B' and B'' and t the unit mean of D1,
    kappa <= max ||D2|| / (min D1 . t)^2 (the argument of the module docstring applied to the piece);
    inf where some D1 . t <= 0."""
    deg = P.shape[1] - 1
    if deg < 2:
        return np.zeros(len(P))
    D1 = deg * np.diff(P, axis=1)
    D2 = (deg - 1) * np.diff(D1, axis=1)
    t = _unit(D1.mean(axis=1))
    v = np.min(np.einsum("mkj,mj->mk", D1, t), axis=1)
    a = np.max(np.hypot(D2[..., 0], D2[..., 1]), axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(v > 0, a / np.where(v > 0, v, 1.0) ** 2, np.inf)


def bezier_curvature_bound(piece: Bezier) -> float:
    """``bezier_curvature_bounds`` of one piece (1/m)."""
    return float(bezier_curvature_bounds(piece.P[None])[0])


def verify_path(path: Path, obstacles, kappa_max: float,
                normals: dict[int, np.ndarray] | None = None) -> tuple[bool, float, float]:
    """Rigorous check of the exact path, piece by piece: curvature <= kappa_max (1 + 1e-9) and clearance >=
    -1e-9 m. A Bézier piece passes on ``bezier_curvature_bounds`` when that bound holds, otherwise on its
    exact maximum (``max_abs_curvature``); lines and arcs on their exact curvature. Clearance of a Bézier
    piece from obstacle o (centre c, safety radius R), first proof that holds: (1) a half-plane
    a . (x - c) >= R holding all its control points, for a unit normal a among ``normals[o]`` (k, 2)
    (candidates, e.g. the convex program's half-plane normals; any unit vector is a valid candidate, the
    check is what proves it) and the direction from c to the nearest control point; the half-plane excludes
    the disc and holds the curve's convex hull; (2) the disc holding its control points is outside the
    circle; (3) its exact distance (``min_distance``). Lines and arcs on their exact distance. Returns (ok,
    an upper bound on the max curvature, a lower bound on the clearance); both are exact values where the
    exact computation was needed."""
    k_lim = kappa_max * (1 + KAPPA_RTOL)
    kmax, clear = 0.0, math.inf
    groups: dict[int, list] = {}
    for piece in path.pieces:
        if isinstance(piece, Bezier):
            groups.setdefault(piece.degree, []).append(piece)
        else:
            kmax = max(kmax, piece.max_abs_curvature())
            for ob in obstacles:
                clear = min(clear, piece.min_distance(ob.center) - ob.safety_radius)
    for pieces in groups.values():
        P = np.stack([pc.P for pc in pieces])
        kb = bezier_curvature_bounds(P)
        for i in np.nonzero(kb > k_lim)[0]:
            kb[i] = pieces[i].max_abs_curvature()
        kmax = max(kmax, float(np.max(kb)))
        cen = P.mean(axis=1)
        rad = np.max(np.hypot(*(P - cen[:, None, :]).transpose(2, 0, 1)), axis=1)
        for o, ob in enumerate(obstacles):
            R = ob.safety_radius
            c = np.asarray(ob.center, dtype=float)
            rel = P - c  # (m, deg+1, 2)
            dist = np.hypot(rel[..., 0], rel[..., 1])
            near = rel[np.arange(len(P)), np.argmin(dist, axis=1)]
            cand = [_unit(near)[:, None, :]]  # (m, 1, 2)
            if normals is not None and o in normals and len(normals[o]):
                cand.append(np.broadcast_to(_unit(np.asarray(normals[o], float))[None], (len(P), len(normals[o]), 2)))
            A = np.concatenate(cand, axis=1)  # (m, k, 2) candidate unit normals per piece
            # half-plane margin per (piece, candidate): min over control points of a . (P - c) - R
            hp = np.min(np.einsum("mkc,mjc->mkj", A, rel), axis=2).max(axis=1) - R
            lb = np.maximum(hp, np.hypot(*(cen - c).T) - rad - R)
            for i in np.nonzero(lb < -CLEARANCE_ATOL)[0]:
                lb[i] = pieces[i].min_distance(ob.center) - R
            clear = min(clear, float(np.min(lb)))
    return (kmax <= k_lim and clear >= -CLEARANCE_ATOL), kmax, clear


def shape_for(length: float, kappa_max: float, degree: int, n_min: int, density: float, n_max: int) -> int:
    """Control points for a window whose reference stretch is ``length`` m: at least ``n_min``, and at least
    ``density`` spans per turning radius 1/kappa_max of the stretch, rounded up to a multiple of 4 (so few
    shapes are built), at most ``n_max``."""
    n = max(n_min, degree + 1 + int(math.ceil(density * length * kappa_max)))
    return int(min(max(n_max, n_min), 4 * math.ceil(n / 4)))


def solve_window(window: Window, kappa_max: float, reference: Path | Guide, solver: _Solver, n_ctrl: int,
                 alpha: float, refine: int = 1, obstacles=None, density: float = 0.0,
                 n_max: int = 160, stretch: tuple[float, float] | None = None) -> WindowSolution:
    """The certified spline for ``window`` following the retry schedule of the module docstring.

    ``reference`` orients the constraints over the stretch between the projections of entry and exit on it.
    ``obstacles`` defaults to ``window.obstacles``; ``stretch`` = (s0, s1), the reference's arc lengths (m) at
    entry and exit when already known.
    """
    p = solver.degree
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
            pts, tan = _guide_from_path(reference, s0, s1, ns)
            if side == "mirrored":
                pts, tan = _mirror(pts, tan, window.entry, window.exit)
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
                ok, kb, cm = _certified(ctrl, p, params, kappa_max)
                if not ok:  # would be a bug: tightening too small for the solver's tolerance
                    return WindowSolution("failed", message=f"certificate violated after solve: bound {kb:.9g} "
                                          f"vs kappa_max {kappa_max}, clearance margin {cm:.3g} m", info=info)
                for _ in range(refine):
                    new = _refined(ctrl, p, params, obstacles, kappa_max)
                    c2, status2, dt2 = solver.attempt(window, kappa_max, n, new, speed, obstacles)
                    info["solve_time"] += dt2
                    info["solve_times"].append(dt2)
                    if c2 is None:
                        break
                    ok2, kb2, cm2 = _certified(c2, p, new, kappa_max)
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


def detour_points(scenario: Scenario, window: Window | None = None, base: str = "route") -> np.ndarray:
    """A guide when G2CBS gives none (or a second opinion): the route (``base="route"``, within the window
    if given) or the window's entry-exit chord (``base="chord"``) densely sampled, every sample inside a
    safety circle (times 1.05) pushed radially out to it (on the side the line passes the centre; right of
    it if through it). Its curvature is not bounded: it only orients the convex constraints."""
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
        # points at (numerically) the centre are pushed to the right of their leg
        k = np.nonzero(inside)[0]
        tangent = _unit(pts[np.minimum(k + 1, len(pts) - 1)] - pts[np.maximum(k - 1, 0)])
        right = np.stack([tangent[:, 1], -tangent[:, 0]], axis=1)
        dirs = np.where((d[k] > 1e-9 * R)[:, None], rel[k] / np.maximum(d[k], 1e-300)[:, None], right)
        pts[k] = c + R * dirs
    keep = np.concatenate([[True], np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-9])
    return pts[keep]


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
        "alpha": Param(0.6, "v_min as a fraction of the reference stretch's length (m per unit u); 0.5-0.6 "
                       "gave the shortest paths on 'single' (0.85: +0.2% mean length, 0.4: more infeasible)",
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
                                 "times the chord guide (measured: skips ~70% of second solves on 'single' for "
                                 "at most 0.6% of spline length; 0 = always)", low=0.0, high=100.0),
        "chord_if_spline_longer": Param(1.03, "the chord guide is tried only when the G2CBS-guided spline (solved "
                                        "first) is longer than this times the chord guide (0 = always; measured "
                                        "on 'single': skips 18 of 52 second solves, at most 1.4% of spline "
                                        "length, in 8 scenarios)", low=0.0, high=100.0),
        "ends": Param("free", "end conditions: 'free' = P1, P2 on the entry ray (P_{n-2}, P_{n-3} on the exit ray) "
                      "at optimised offsets, as casadi-bspline; 'fixed' = end_condition_controls with spacing "
                      "V h / p and ratio 2 (r'' = 0 at the ends)", choices=("free", "fixed")),
        "tighten": Param(1e-6, "relative tightening of every constraint against solver tolerance",
                         low=0.0, high=1e-2),
        "lead_factor": Param(3.0, "window lead before/after the obstacles in turning radii (spline_window)",
                             low=0.0, high=50.0),
        "verify": Param("bound", "check of the assembled path before ok: 'bound' = every piece proven by a "
                        "control-point bound or else its exact maximum / distance (verify_path); 'exact' = exact "
                        "max_curvature() and min_distance() of the whole path; 'certificate' = only the "
                        "program's certificate inequalities", choices=("bound", "exact", "certificate")),
        "c2": Param("exact", "G2CBS constant c2 for prefix/suffix/reference", choices=("exact", "paper")),
        "backend": Param("direct", "re-solve path: 'direct' = CVXPY's compiled parameter-to-data map into one "
                         "persistent Clarabel solver updated in place; 'cvxpy' = problem.solve(solver=CLARABEL) "
                         "(same program and solver, ~1.5 ms more per solve)", choices=("direct", "cvxpy")),
    }

    def setup(self) -> None:
        p = self.params
        self._solver = _Solver(p["degree"], (p["w_length"], p["w_accel"], p["w_jerk"]), p["tighten"], p["ends"],
                              p["backend"])
        t0 = time.perf_counter()
        # build and compile (CVXPY canonicalises a DPP problem once, on its first data request) the
        # one-obstacle shapes a plan most likely needs: n_ctrl and the multiples of 4 up to setup_shapes_max
        shapes = {p["n_ctrl"]} | set(range(4 * math.ceil(p["n_ctrl"] / 4), p["setup_shapes_max"] + 1, 4))
        for n in sorted(shapes):
            self._solver.program(n, 1).compile()
        self.setup_time = time.perf_counter() - t0

    def _reference(self, scenario: Scenario) -> tuple[Path | None, str]:
        from . import get_method

        try:
            if getattr(self, "_g2cbs", None) is None:
                self._g2cbs = get_method("g2cbs", c2=self.params["c2"])
            res = self._g2cbs.plan(scenario)
        except (ImportError, KeyError, ValueError):  # g2cbs not available (or without a c2 parameter)
            res = None
        if res is not None and res.status == "ok":
            return res.path, "g2cbs"
        return None, "detour"

    def _plan(self, scenario: Scenario) -> PlanResult:
        p = self.params
        t0 = time.perf_counter()
        ref, ref_kind = self._reference(scenario)
        t_ref = time.perf_counter() - t0
        try:
            window = choose_window(scenario, ref, lead_factor=p["lead_factor"], c2=p["c2"])
        except WindowError as e:
            return PlanResult("infeasible", message=f"no avoidance window: {e}")
        if window is None:  # nothing to avoid: the G2CBS-smoothed route
            try:
                path = smooth(scenario.waypoints, scenario.kappa_max, p["c2"])
            except SmoothingError as e:
                return PlanResult("infeasible", message=f"route cannot be smoothed: {e}")
            return self._checked(path, scenario, {"window": None}, "no obstacle touches the route")
        # the reference only orients the constraints: it must pass near entry and exit, not exactly
        tol = 1e-3 * max(window.chord, 1.0)
        guides = []
        if ref is not None:
            g = Guide(ref)
            s0, d0 = g.project(window.entry)
            s1, d1 = g.project(window.exit, s_min=s0)
            if max(d0, d1) <= tol:
                guides.append(("g2cbs", g, (s0, s1)))
        wanted = {"all": ("detour", "chord")}.get(p["guides"], tuple(p["guides"].split("+")[1:]))
        if not guides and "detour" not in wanted:
            wanted = ("detour",) + wanted
        for kind in wanted:
            base = "chord" if kind == "chord" else "route"
            g = Guide.from_points(detour_points(scenario, window, base))
            if kind == "chord" and guides and guides[0][0] == "g2cbs":
                s0, s1 = guides[0][2]
                if s1 - s0 <= p["chord_if_longer"] * g.length:
                    continue  # the G2CBS stretch is about as short as the chord detour: one solve is enough
            guides.append((kind, g, None))
        sols = []
        for kind, g, stretch in guides:
            if kind == "chord" and sols and sols[0].status == "ok" and \
                    sols[0].info["length_estimate"] <= p["chord_if_spline_longer"] * g.length:
                continue  # the G2CBS-guided spline is about as short as the chord guide: it rarely loses
            sol = solve_window(window, scenario.kappa_max, g, self._solver, p["n_ctrl"], p["alpha"], p["refine"],
                               density=p["ctrl_density"], n_max=p["n_ctrl_max"], stretch=stretch)
            sol.info["reference"] = kind
            sols.append(sol)
        oks = [s for s in sols if s.status == "ok"]
        failed = [s for s in sols if s.status == "failed"]
        sol = min(oks, key=lambda s: s.info["length_estimate"]) if oks else (failed or sols)[-1]
        normals = sol.info.get("normals")
        for s_ in sols:  # arrays kept out of the result's info
            s_.info.pop("normals", None)
        info = dict(sol.info, reference_time=t_ref, window=(window.entry_s, window.exit_s),
                    solve_times=[t for s in sols for t in s.info.get("solve_times", [])],
                    guides={s.info["reference"]: (s.status, s.info.get("length_estimate")) for s in sols},
                    failures=[f"{s.info['reference']} guide: {s.message}" for s in failed])
        if sol.status != "ok":
            return PlanResult(sol.status, None, "; ".join(f"{s.info['reference']} guide: {s.message}"
                                                          for s in sols), info)
        try:
            full = assemble(scenario, window, sol.path, p["c2"])
        except SmoothingError as e:
            return PlanResult("infeasible", None, f"prefix/suffix cannot be smoothed: {e}", info)
        info["ctrl"] = sol.ctrl
        # the program's half-plane normals as candidates for the clearance proof of the spline's pieces
        hints = {k: normals[o] for o, wob in enumerate(window.obstacles)
                 for k, ob in enumerate(scenario.obstacles) if ob is wob or ob == wob} if normals is not None else None
        return self._checked(full, scenario, info, hints=hints)

    def _checked(self, path: Path, scenario: Scenario, info: dict, message: str = "",
                 hints: dict[int, np.ndarray] | None = None) -> PlanResult:
        """``path`` as an ok result once verified (``verify``), else "failed" with the numbers (``hints``:
        candidate half-plane normals per obstacle index for ``verify_path``)."""
        mode = self.params["verify"]
        if mode != "certificate":
            if mode == "bound":
                ok, kmax, clear = verify_path(path, scenario.obstacles, scenario.kappa_max, hints)
            else:
                ok, kmax, clear = _verify(path, scenario.obstacles, scenario.kappa_max)
            info.update(verified_max_curvature=kmax, verified_clearance=clear, verify=mode)
            if not ok:  # a bug if it ever happens: the certificate should have held
                return PlanResult("failed", None, f"verification ({mode}) failed: max curvature {kmax:.12g} "
                                  f"1/m (kappa_max {scenario.kappa_max}), clearance {clear:.3g} m", info)
        return PlanResult("ok", path, message, info)

