"""The tracking simulation for ONE vehicle in plain Python floats (no per-step numpy calls).

Numpy's per-call overhead dominates a vectorised step when there is a single track (about 100 calls per
step); this kernel runs the same algorithm as ``benchmark.sim.vector_engine`` (the reference), operation for
operation (windowed nearest-sample search, segment refinement, LOS, autopilot, zero-order hold, RK4 plant,
chord clearances, finish test), without numpy. The tests check that both give the same results. Its speed:
``results/tracking-speed.md``. Units and frames as in ``benchmark.sim.tracking``.
"""

from __future__ import annotations

import math

from .batch import HISTORY_KEYS, TrackBatch

__all__ = ["run_one"]

_TWO_PI = 2.0 * math.pi


def _projector(b: TrackBatch, track: int):
    """The projection of ``SampledPaths.project`` on one sampled path, as a closure over its samples (Python
    lists; a closure's variables are the fastest to read): ``project(x, y, idx, idx_far) -> (vertex,
    segment, s* (m), heading at s* (rad), LOS cross-track error y_e (m), distance to the closest point (m),
    curvature at s* (1/m))``. Also returns the index of the last sample and the end (x, y, tx, ty)."""
    sp = b.sp
    b0, n_pts = int(sp.base[track]), int(sp.count[track])
    sl = slice(b0, b0 + n_pts)
    last = n_pts - 1
    X, Y, S = sp.x[sl].tolist(), sp.y[sl].tolist(), sp.s[sl].tolist()
    H, KA = sp.heading[sl].tolist(), sp.kappa[sl].tolist()
    TX, TY, L = sp.tx[sl].tolist(), sp.ty[sl].tolist(), sp.seg_len[sl].tolist()
    w, n_back, n_ahead, max_iter = sp.w, sp.n_back, sp.n_ahead, sp.max_iter
    cos, sin, sqrt, inf = math.cos, math.sin, math.sqrt, math.inf

    def project(x: float, y: float, idx: int, idx_far: int):
        # nearest sample: a window of +-w samples that moves on while the nearest is at its edge, from
        # n_back before idx_far to n_ahead after idx
        lo, hi = idx_far - n_back, idx + n_ahead
        cur = idx
        for _ in range(max_iter):
            best_j, best_d2, best_c = 0, inf, cur
            first = cur - w
            if first >= 0 and cur + w <= last:  # window inside the path: no clipping needed
                for c in range(first, cur + w + 1):
                    ddx = X[c] - x
                    ddy = Y[c] - y
                    d2 = ddx * ddx + ddy * ddy
                    if d2 < best_d2:
                        best_d2, best_c = d2, c
                best_j = best_c - first
            else:
                for j in range(2 * w + 1):
                    c = min(max(first + j, 0), last)
                    ddx = X[c] - x
                    ddy = Y[c] - y
                    d2 = ddx * ddx + ddy * ddy
                    if d2 < best_d2:
                        best_j, best_d2, best_c = j, d2, c
            nv = min(max(best_c, lo), hi)
            moved = (best_j == 0 or best_j == 2 * w) and nv != cur and lo < nv < hi
            cur = nv
            if not moved:
                break
        vtx = cur
        # refine on the segments (vtx-1, vtx) and (vtx, vtx+1)
        best = None
        for seg in (max(vtx - 1, 0), min(vtx, last - 1)):
            qx, qy = x - X[seg], y - Y[seg]
            tx, ty, ln = TX[seg], TY[seg], L[seg]
            u = min(max(qx * tx + qy * ty, 0.0), ln)
            ex, ey = qx - u * tx, qy - u * ty
            d2 = ex * ex + ey * ey
            if best is None or d2 < best[0]:
                best = (d2, seg, u, ln, ex, ey)
        d2, seg, u, ln, ex, ey = best
        wf = u / ln if ln > 0 else 0.0
        s_star = S[seg] + wf * (S[seg + 1] - S[seg])
        hd = H[seg] + wf * (H[seg + 1] - H[seg])
        ye = ey * cos(hd) - ex * sin(hd)  # LOS cross-track error in the path frame at s*
        kap = KA[seg] + wf * (KA[seg + 1] - KA[seg])
        return vtx, seg, s_star, hd, ye, sqrt(d2), kap

    return project, last, (X[last], Y[last], TX[last], TY[last])


def _plant(b: TrackBatch):
    """One classical RK4 step of ``dt`` of kinematics, Nomoto yaw and rudder lag with the command held, as a
    closure: ``step(x, y, psi, r, delta, dc, U) -> (x, y, psi, r, delta)`` (m, rad, rad/s; ``dc`` the
    unsaturated command, saturated here). x' = U cos psi + vx, y' = U sin psi + vy, psi' = r,
    r' = (K d - r)/T, d' = (dcs - d)/tau (rate-limited); an ideal rudder (tau = 0) follows dcs at once."""
    v = b.vehicle
    K, T, dmax = v.K, v.T, v.delta_max
    ideal = v.rudder_tau == 0.0
    tau = 1.0 if ideal else v.rudder_tau
    rate = 0.0 if ideal else v.rudder_rate
    limited = rate != math.inf
    vx, vy = b.current
    dt = b.dt
    h2, h6 = 0.5 * dt, dt / 6.0
    cos, sin = math.cos, math.sin

    def step(x: float, y: float, psi: float, r: float, d: float, dc: float, U: float):
        dcs = min(max(dc, -dmax), dmax)
        if ideal:
            d = dcs
        a1 = (K * d - r) / T
        b1 = (dcs - d) / tau
        if limited:
            b1 = min(max(b1, -rate), rate)
        p2, r2, d2_ = psi + h2 * r, r + h2 * a1, d + h2 * b1
        a2 = (K * d2_ - r2) / T
        b2 = (dcs - d2_) / tau
        if limited:
            b2 = min(max(b2, -rate), rate)
        p3, r3, d3_ = psi + h2 * r2, r + h2 * a2, d + h2 * b2
        a3 = (K * d3_ - r3) / T
        b3 = (dcs - d3_) / tau
        if limited:
            b3 = min(max(b3, -rate), rate)
        p4, r4, d4_ = psi + dt * r3, r + dt * a3, d + dt * b3
        a4 = (K * d4_ - r4) / T
        b4 = (dcs - d4_) / tau
        if limited:
            b4 = min(max(b4, -rate), rate)
        xn = x + h6 * ((U * cos(psi) + vx) + 2.0 * ((U * cos(p2) + vx) + (U * cos(p3) + vx)) + (U * cos(p4) + vx))
        yn = y + h6 * ((U * sin(psi) + vy) + 2.0 * ((U * sin(p2) + vy) + (U * sin(p3) + vy)) + (U * sin(p4) + vy))
        return (xn, yn, psi + h6 * (r + 2.0 * (r2 + r3) + r4), r + h6 * (a1 + 2.0 * (a2 + a3) + a4),
                d + h6 * (b1 + 2.0 * (b2 + b3) + b4))

    return step


def _chord_clearance(obstacles: list[tuple[float, float]], clear: list[float], x, y, xn, yn) -> None:
    """Lower ``clear[i]`` to the distance from obstacle centre i to the chord (x, y) -> (xn, yn)."""
    cdx, cdy = xn - x, yn - y
    L2 = cdx * cdx + cdy * cdy
    for i, (ocx, ocy) in enumerate(obstacles):
        qx, qy = ocx - x, ocy - y
        tt = min(max((qx * cdx + qy * cdy) / (L2 if L2 > 0 else 1.0), 0.0), 1.0)
        ex, ey = qx - tt * cdx, qy - tt * cdy
        dist = math.sqrt(ex * ex + ey * ey)
        if dist < clear[i]:
            clear[i] = dist


def run_one(b: TrackBatch, track: int) -> dict:
    """Simulate track ``track`` of the batch; returns the raw accumulators (max_ye, int_ye2, int_abs, n_sat,
    n_steps, t_finish, t_end, clear: min chord distance per obstacle centre) and, when the batch records,
    the history lists (``HISTORY_KEYS``)."""
    gd, dt = b.guidance, b.dt
    lookahead, sigma, feedforward = gd.lookahead, gd.ilos_gain, gd.feedforward
    K, kp, kd, dmax = b.vehicle.K, b.gains.kp, b.gains.kd, b.vehicle.delta_max
    U, limit = float(b.U[track]), float(b.limit[track])
    obstacles = [tuple(o.center.tolist()) for o in b.obstacles[track]]
    project, last, (xe, ye_end, txe, tye) = _projector(b, track)
    step = _plant(b)
    x, y, psi, r, d = (float(q) for q in b.X0[:, track])
    idx = idx_far = 0
    yint = 0.0
    prev_beyond = -math.inf
    max_ye = int_ye2 = int_abs = 0.0
    n_sat = n_steps = 0
    t_finish = math.nan
    clear = [math.inf] * len(obstacles)
    hist = {key: [] for key in HISTORY_KEYS} if b.record else None
    k = 0
    while True:
        t = k * dt
        vtx, seg, s_star, hd, ye, dist, kap = project(x, y, idx, idx_far)
        beyond = (x - xe) * txe + (y - ye_end) * tye
        if k > 0 and seg == last - 1 and beyond >= 0.0:  # passed the end plane on the last segment
            pb = prev_beyond
            frac = -pb / (beyond - pb if beyond - pb > 0 else 1.0) if pb < 0.0 else 1.0
            t_finish = t - dt + dt * min(max(frac, 0.0), 1.0)
            break
        if (k + 1) * dt > limit + 1e-9:
            break
        idx, prev_beyond = vtx, beyond
        if vtx > idx_far:
            idx_far = vtx
        # LOS and autopilot
        chi_d = hd - math.atan((ye + sigma * yint) / lookahead)
        e = (chi_d - psi + math.pi) % _TWO_PI - math.pi
        if feedforward:
            r_d = U * kap
            dc = r_d / K + kp * e + kd * (r_d - r)
        else:
            dc = kp * e - kd * r
        if dist > max_ye:
            max_ye = dist
        int_ye2 += dist * dist * dt
        int_abs += dist * dt
        n_sat += abs(dc) > dmax
        n_steps += 1
        if hist is not None:
            for key, val in (("t", t), ("x", x), ("y", y), ("psi", psi), ("r", r), ("delta", d),
                             ("delta_c", dc), ("s", s_star), ("ye", ye), ("cte", math.copysign(dist, ye))):
                hist[key].append(val)
        if sigma > 0.0:
            eo = ye + sigma * yint
            yint = yint + dt * (lookahead * ye / (lookahead * lookahead + eo * eo))
        xn, yn, psi, r, d = step(x, y, psi, r, d, dc, U)
        if obstacles:
            _chord_clearance(obstacles, clear, x, y, xn, yn)
        x, y = xn, yn
        k += 1
    return {"max_ye": max_ye, "int_ye2": int_ye2, "int_abs": int_abs, "n_sat": n_sat, "n_steps": n_steps,
            "t_finish": t_finish, "t_end": t, "clear": clear, "hist": hist}
