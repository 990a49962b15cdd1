"""The parametrised convex program of ``convex-bspline`` (one per shape: control points, degree, obstacles)
and its re-solve for one window (the module docstring of ``methods.spline.convex`` derives it).

Frame: the program is posed in a frame scaled by the window's speed scale V (x' = (x - entry) / V); the
results are control points in metres. Units: metres, radians, 1/m.
"""

from __future__ import annotations

import time

import numpy as np

from ..geometry import clamped_knots, derivative_control_points
from .certificate import SpanParameters
from .clarabel_direct import DirectClarabel
from .common import ray_controls
from .window import Window, end_condition_controls

__all__ = ["ConvexProgram", "ProgramCache", "derivative_maps", "fit_ends", "s_bounds"]


def derivative_maps(n_ctrl: int, degree: int) -> tuple[np.ndarray, list[np.ndarray]]:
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

        self.knots, dense = derivative_maps(n_ctrl, degree)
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
            head, tail = ray_controls(self.e0, self.t0, self.e1, self.t1, self.a)
            end_cons = [X[0] == head[0], X[1] == head[1], X[2] == head[2], X[n - 1] == tail[2],
                        X[n - 2] == tail[1], X[n - 3] == tail[0]]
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
        self._direct: DirectClarabel | None = None
        self.a_value: np.ndarray | None = None

    def compile(self) -> None:
        """Canonicalise the parametrised problem now (otherwise the first solve does it) and prepare the
        direct Clarabel path (``clarabel_direct.DirectClarabel``)."""
        if self._direct is None:
            self._direct = DirectClarabel(self.problem, self.z)

    def solve(self, ends, normals, offsets, tdir, vmin, smax, backend: str = "direct"
              ) -> tuple[np.ndarray | None, str, float]:
        """(control points or None, solver status, solve wall time in s). ``ends`` = (head, tail) for fixed
        ends, (e0, t0, e1, t1) for free ones; then ``self.a_value`` holds the ray offsets.

        ``backend="direct"``: the parameter values go through CVXPY's compiled parameter-to-data map
        (``DirectClarabel``) into one persistent Clarabel solver whose data are updated in place; "cvxpy":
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


def s_bounds(vmin: np.ndarray, n_ctrl: int, degree: int, kappa_max: float) -> np.ndarray:
    """Bound on ||S_k|| (k = 0..n-3): the smallest kappa_max v_j^2 over the spans j holding S_k
    (j = k-p+2..k)."""
    ns = n_ctrl - degree
    out = np.empty(n_ctrl - 2)
    for k in range(n_ctrl - 2):
        js = range(max(0, k - degree + 2), min(ns - 1, k) + 1)
        out[k] = kappa_max * min(vmin[j] for j in js) ** 2
    return out


class ProgramCache:
    """The programs of one ``convex-bspline`` instance, one per shape (n_ctrl, n_obs), built on first use,
    and one solve of a window with a given orientation (``attempt``)."""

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
        ``fit_ends``): (control points in m or None, status, solve time s)."""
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
        reason = fit_ends(params, head, tail, p, window, obstacles, speed)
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
        smax = s_bounds(vmin, n_ctrl, p, kappa_max * V) * (1 - eps)
        X, status, dt = prog.solve(ends, list(normals), offsets, params.tdir, vmin * (1 + eps), smax,
                                   backend=self.backend)
        if X is None:
            return None, status, dt
        ctrl = o + V * X
        if self.ends == "fixed":
            ctrl[:3], ctrl[-3:] = head, tail  # the end conditions exactly
        else:  # exactly on the entry/exit rays
            head, tail = ray_controls(window.entry, te, window.exit, tx, np.maximum(prog.a_value, 0.0) * V)
            ctrl[:3], ctrl[-3:] = head, tail
        return ctrl, status, dt


def fit_ends(params: SpanParameters, head: np.ndarray, tail: np.ndarray, degree: int, window: Window,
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
