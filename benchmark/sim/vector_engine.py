"""The tracking simulation for many vehicles at once: one numpy loop over the control samples, each step
applied to every track still running (the reference engine; ``benchmark.sim.scalar_engine`` runs the same
algorithm one track at a time in plain floats, and the tests check that both agree).

Per control sample: project each vehicle on its path (windowed search, ``SampledPaths.project``), stop the
tracks that passed their path's end plane (finish time interpolated within the step) or reach their time
limit, then for the others the LOS course, the autopilot's rudder command (held over the step), the
accumulated errors, the RK4 step of the plant and the chord clearances. Units and frames as in
``benchmark.sim.tracking``.
"""

from __future__ import annotations

import numpy as np

from .batch import TrackAccumulators, TrackBatch
from .guidance import ilos_rate, los_course, rudder_command
from .vehicle import rk4_step

__all__ = ["run_vector"]


def _chord_distance(ax, ay, bx, by, cx, cy):
    """Distance (n, m) from centres (cx, cy) (n, m) to the chords a -> b (n,)."""
    dx = (bx - ax)[:, None]
    dy = (by - ay)[:, None]
    qx = cx - ax[:, None]
    qy = cy - ay[:, None]
    L2 = dx * dx + dy * dy
    t = np.clip((qx * dx + qy * dy) / np.where(L2 > 0, L2, 1.0), 0.0, 1.0)
    ex = qx - t * dx
    ey = qy - t * dy
    return np.sqrt(ex * ex + ey * ey)


class _Active:
    """The working arrays of the tracks still running: their ids in the batch, states X (N_STATES, k),
    nearest-sample index and furthest index reached (s* never goes back more than window_back), ILOS
    integral, distance beyond the end plane at the previous sample, speed, time limit, obstacle centres."""

    def __init__(self, b: TrackBatch):
        n = b.n
        self.ids = np.arange(n)
        self.X = b.X0.copy()
        self.idx = np.zeros(n, dtype=np.int64)
        self.idx_far = np.zeros(n, dtype=np.int64)
        self.yint = np.zeros(n)
        self.prev_beyond = np.full(n, -np.inf)
        self.U, self.lim = b.U.copy(), b.limit.copy()
        self.cx, self.cy = b.ocx, b.ocy

    def keep(self, keep: np.ndarray, pr) -> None:
        """Drop the stopped tracks (``keep`` False) after the projection ``pr`` of every active one."""
        self.ids, self.X, self.idx = self.ids[keep], self.X[:, keep], pr.index[keep]
        self.yint, self.U, self.lim = self.yint[keep], self.U[keep], self.lim[keep]
        self.idx_far = np.maximum(self.idx_far[keep], self.idx)
        self.prev_beyond = pr.beyond_end[keep]
        if self.cx.shape[1] > 0:
            self.cx, self.cy = self.cx[keep], self.cy[keep]


def _stop(b: TrackBatch, acc: TrackAccumulators, a: _Active, pr, k: int):
    """Stop the tracks that finished or reached their limit at sample ``k``; returns the projection's
    (s, ye, dist, heading, kappa) of the tracks that go on (None when none does)."""
    dt, t = b.dt, k * b.dt
    # finished: passed the end plane this step (the first sample cannot finish)
    done = (pr.on_last & (pr.beyond_end >= 0.0)) if k > 0 else np.zeros(a.ids.size, dtype=bool)
    if done.any():
        pb = a.prev_beyond[done]
        bn = pr.beyond_end[done]
        # crossing time within the last step, linear in the plane distance (pb < 0 <= bn)
        frac = np.where(pb < 0.0, -pb / np.where(bn - pb > 0, bn - pb, 1.0), 1.0)
        acc.t_finish[a.ids[done]] = t - dt + dt * np.clip(frac, 0.0, 1.0)
    stop = done | ((k + 1) * dt > a.lim + 1e-9)
    if not stop.any():
        a.idx, a.prev_beyond = pr.index, pr.beyond_end
        a.idx_far = np.maximum(a.idx_far, a.idx)
        return pr.s, pr.ye, pr.dist, pr.heading, pr.kappa
    acc.t_end[a.ids[stop]] = t
    keep = ~stop
    a.keep(keep, pr)
    if not a.ids.size:
        return None
    return pr.s[keep], pr.ye[keep], pr.dist[keep], pr.heading[keep], pr.kappa[keep]


def run_vector(b: TrackBatch, acc: TrackAccumulators) -> None:
    """Simulate every track of ``b`` to its finish or its limit, filling ``acc``."""
    v, gd, dt = b.vehicle, b.guidance, b.dt
    vx, vy = b.current
    have_obs = b.ocx.shape[1] > 0
    a = _Active(b)
    k = 0
    while a.ids.size:
        t = k * dt
        pr = b.sp.project(a.X[0], a.X[1], a.idx, a.ids, a.idx_far)
        going = _stop(b, acc, a, pr, k)
        if going is None:
            break
        pr_s, ye, dist, hd, kap = going
        ids, X = a.ids, a.X
        chi_d = los_course(hd, ye, a.yint, gd.lookahead, gd.ilos_gain)
        dc = rudder_command(chi_d, X[2], X[3], kap, a.U, b.gains, v.K, gd.feedforward)
        acc.max_ye[ids] = np.maximum(acc.max_ye[ids], dist)
        acc.int_ye2[ids] += dist * dist * dt
        acc.int_abs[ids] += dist * dt
        acc.n_sat[ids] += np.abs(dc) > v.delta_max
        acc.n_steps[ids] += 1
        if acc.hist is not None:
            for key, val in (("t", t), ("x", X[0]), ("y", X[1]), ("psi", X[2]), ("r", X[3]), ("delta", X[4]),
                             ("delta_c", dc), ("s", pr_s), ("ye", ye), ("cte", np.copysign(dist, ye))):
                acc.hist[key][k, ids] = val
        if gd.ilos_gain > 0.0:
            a.yint = a.yint + dt * ilos_rate(ye, a.yint, gd.lookahead, gd.ilos_gain)
        Xn = rk4_step(X, dc, dt, v, U=a.U, vx=vx, vy=vy)
        if have_obs:
            d = _chord_distance(X[0], X[1], Xn[0], Xn[1], a.cx, a.cy)
            acc.clear[ids] = np.minimum(acc.clear[ids], d)
        a.X = Xn
        k += 1
