"""The tracking simulation for ONE vehicle in plain Python floats (no per-step numpy calls).

Numpy's per-call overhead dominates a vectorised step when there is a single track (about 100 calls per
step); this kernel runs the same algorithm as ``benchmark.tracking.simulate_many``'s vectorised loop,
operation for operation (windowed nearest-sample search, segment refinement, LOS, autopilot, zero-order
hold, RK4 plant, chord clearances, finish test), in about a tenth of the time. The tests check that both
give the same results. Units and frames as in ``benchmark.tracking``.
"""

from __future__ import annotations

import math

from .guidance import HeadingGains, SampledPaths
from .vehicle import VehicleParams

__all__ = ["run_one"]

_TWO_PI = 2.0 * math.pi


def run_one(sp: SampledPaths, track: int, v: VehicleParams, gains: HeadingGains, *, lookahead: float,
            sigma: float, feedforward: bool, dt: float, U: float, current: tuple[float, float],
            start: tuple[float, float, float, float, float], limit: float,
            obstacles: list[tuple[float, float]], record: bool) -> dict:
    """Simulate path ``track`` of ``sp``; returns the raw accumulators (max_ye, int_ye2, int_abs, n_sat,
    n_steps, t_finish, t_end, clear: min chord distance per obstacle centre) and, with ``record``, the
    history lists (t, x, y, psi, r, delta, delta_c, s, ye, cte)."""
    b0 = int(sp.base[track])
    n_pts = int(sp.count[track])
    last = n_pts - 1
    sl = slice(b0, b0 + n_pts)
    X, Y, S = sp.x[sl].tolist(), sp.y[sl].tolist(), sp.s[sl].tolist()
    H, KA = sp.heading[sl].tolist(), sp.kappa[sl].tolist()
    TX, TY, L = sp.tx[sl].tolist(), sp.ty[sl].tolist(), sp.seg_len[sl].tolist()
    w, n_back, n_ahead, max_iter = sp.w, sp.n_back, sp.n_ahead, sp.max_iter
    xe, ye_end, txe, tye = X[last], Y[last], TX[last], TY[last]

    K, T, dmax = v.K, v.T, v.delta_max
    ideal = v.rudder_tau == 0.0
    tau = 1.0 if ideal else v.rudder_tau
    rate = 0.0 if ideal else v.rudder_rate
    limited = rate != math.inf
    kp, kd = gains.kp, gains.kd
    vx, vy = current
    h2, h6 = 0.5 * dt, dt / 6.0

    x, y, psi, r, d = start
    idx = idx_far = 0
    yint = 0.0
    prev_beyond = -math.inf
    max_ye = int_ye2 = int_abs = 0.0
    n_sat = n_steps = 0
    t_finish = math.nan
    clear = [math.inf] * len(obstacles)
    hist = {key: [] for key in ("t", "x", "y", "psi", "r", "delta", "delta_c", "s", "ye", "cte")} if record else None

    cos, sin = math.cos, math.sin

    k = 0
    while True:
        t = k * dt
        # -- nearest sample: windowed search around the previous one (as SampledPaths.project)
        lo, hi = idx_far - n_back, idx + n_ahead
        cur = idx
        for _ in range(max_iter):
            best_j, best_d2, best_c = 0, math.inf, cur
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
        # -- refine on the segments (vtx-1, vtx) and (vtx, vtx+1)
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
        dist = math.sqrt(d2)  # distance to the closest point (the metrics)
        kap = KA[seg] + wf * (KA[seg + 1] - KA[seg])
        beyond = (x - xe) * txe + (y - ye_end) * tye
        # -- end of the track
        if k > 0 and seg == last - 1 and beyond >= 0.0:
            pb = prev_beyond
            frac = -pb / (beyond - pb if beyond - pb > 0 else 1.0) if pb < 0.0 else 1.0
            t_finish = t - dt + dt * min(max(frac, 0.0), 1.0)
            break
        if (k + 1) * dt > limit + 1e-9:
            break
        idx, prev_beyond = vtx, beyond
        if vtx > idx_far:
            idx_far = vtx
        # -- LOS and autopilot
        chi_d = hd - math.atan((ye + sigma * yint) / lookahead)
        e = (chi_d - psi + math.pi) % _TWO_PI - math.pi
        if feedforward:
            r_d = U * kap
            dc = r_d / K + kp * e + kd * (r_d - r)
        else:
            dc = kp * e - kd * r
        a = dist
        if a > max_ye:
            max_ye = a
        int_ye2 += a * a * dt
        int_abs += a * dt
        n_sat += abs(dc) > dmax
        n_steps += 1
        if record:
            for key, val in (("t", t), ("x", x), ("y", y), ("psi", psi), ("r", r), ("delta", d),
                             ("delta_c", dc), ("s", s_star), ("ye", ye), ("cte", math.copysign(dist, ye))):
                hist[key].append(val)
        if sigma > 0.0:
            eo = ye + sigma * yint
            yint = yint + dt * (lookahead * ye / (lookahead * lookahead + eo * eo))
        # -- RK4 with the saturated command held
        dcs = min(max(dc, -dmax), dmax)
        if ideal:
            d = dcs
        # (inlined: x' = U cos psi + vx, y' = U sin psi + vy, psi' = r, r' = (K d - r)/T, d' = (dcs - d)/tau)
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
        psi = psi + h6 * (r + 2.0 * (r2 + r3) + r4)
        r = r + h6 * (a1 + 2.0 * (a2 + a3) + a4)
        d = d + h6 * (b1 + 2.0 * (b2 + b3) + b4)
        # -- clearance of the chord (x, y) -> (xn, yn)
        if obstacles:
            cdx, cdy = xn - x, yn - y
            L2 = cdx * cdx + cdy * cdy
            for i, (ocx, ocy) in enumerate(obstacles):
                qx, qy = ocx - x, ocy - y
                tt = min(max((qx * cdx + qy * cdy) / (L2 if L2 > 0 else 1.0), 0.0), 1.0)
                ex, ey = qx - tt * cdx, qy - tt * cdy
                dist = math.sqrt(ex * ex + ey * ey)
                if dist < clear[i]:
                    clear[i] = dist
        x, y = xn, yn
        k += 1

    return {"max_ye": max_ye, "int_ye2": int_ye2, "int_abs": int_abs, "n_sat": n_sat, "n_steps": n_steps,
            "t_finish": t_finish, "t_end": t, "clear": clear, "hist": hist}
