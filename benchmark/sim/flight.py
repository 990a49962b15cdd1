"""The encounter's flight kernel: one vehicle, plain Python floats, resumable, able to switch paths.

It runs the algorithm of the tracking module's scalar engine (``benchmark.sim.scalar_engine``)
operation for operation (windowed nearest-sample search on the densely sampled path, refinement on the two
segments, LOS course, PD autopilot with curvature feed-forward, rudder saturation and zero-order hold,
classical RK4 of the Nomoto plant, end-plane finish test, time limit), so a flight that never switches
paths gives the tracking module's track (tested). What it adds:

* a ping callback every ``ping_steps`` control steps (the sonar and the replanning decision live in
  ``benchmark.sim.encounter``), which may hand back a *pending switch*: a new path and the arc length
  s_switch (m) on the current path where it begins;
* the switch: at the first control sample whose closest point on the current path has s* >= s_switch, the
  vehicle's path becomes the new one (closest-point search restarted at its start, the ILOS integrator kept)
  and that same sample is projected on it, so no control step is lost;
* a resumable state (``FlightState``), so a flight can start from a snapshot of another (the range sweep
  starts every detection range from the shared obstacle-blind flight), and snapshots at ping samples.

Units and frames as in ``benchmark.sim.tracking``: metres, seconds, rad (CCW from +x), 1/m.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from methods.geometry import Bezier, Path

from .guidance import GuidanceError, GuidanceParams, HeadingGains
from .vehicle import VehicleParams

__all__ = ["PathTrack", "FlightState", "Pending", "History", "fly"]

_TWO_PI = 2.0 * math.pi


def _evaluate(path: Path, st: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points (n, 2), headings and curvatures at arc lengths ``st`` (m): what ``path.point_at``,
    ``heading_at`` and ``curvature_at`` give (same pieces, same formulas), with each Bezier's arc-length
    inversion done once instead of three times."""
    off = path.offsets
    s = np.clip(st, 0.0, path.length)
    idx = np.clip(np.searchsorted(off, s, side="right") - 1, 0, len(path.pieces) - 1)
    pts, hd, ka = np.empty((len(s), 2)), np.empty(len(s)), np.empty(len(s))
    # s is sorted, so each piece's samples are one slice (Path._eval's masks, without the masks)
    ks = np.flatnonzero(np.diff(idx)) + 1
    for a, b in zip(np.concatenate([[0], ks]).tolist(), np.concatenate([ks, [len(s)]]).tolist(), strict=True):
        k = int(idx[a])
        m = slice(a, b)
        piece, local = path.pieces[k], s[m] - off[k]
        if isinstance(piece, Bezier):
            t = piece.t_at(local)
            d = piece.d1_t(t)
            pts[m], hd[m], ka[m] = piece.point_t(t), np.arctan2(d[:, 1], d[:, 0]), piece.curvature_t(t)
        else:
            pts[m], hd[m], ka[m] = piece.point_at(local), piece.heading_at(local), piece.curvature_at(local)
    return pts, hd, ka


class PathTrack:
    """A path sampled for the kernel as float lists: the samples, headings, curvatures, segment tangents and
    lengths, and search-window sizes of the tracking module's ``SampledPaths`` of that one path, to the bit
    (tested), computed faster (``_evaluate``)."""

    __slots__ = ("path", "X", "Y", "S", "H", "KA", "TX", "TY", "L", "last", "w", "n_back", "n_ahead", "max_iter",
                 "length", "tag", "_xy", "_s")

    def __init__(self, path: Path, guidance: GuidanceParams, tag: object = None):
        if not isinstance(path, Path):
            raise GuidanceError(f"expected a methods.geometry.Path, got {type(path).__name__}")
        step = guidance.sample_step
        st = path.stations(step)
        joints = path.offsets[1:-1]
        if joints.size:  # every joint sampled exactly (as SampledPaths does)
            st = np.union1d(st, joints)
            st = st[np.concatenate([[True], np.diff(st) > 1e-9 * max(path.length, 1.0)])]
        pts, hd, ka = _evaluate(path, st)
        if not np.all(np.isfinite(pts)):
            raise GuidanceError("path evaluates to non-finite points; cannot track it")
        x, y = pts[:, 0], pts[:, 1]
        last = len(st) - 1
        dx, dy = np.diff(x, append=x[-1]), np.diff(y, append=y[-1])
        dx[last], dy[last] = x[last] - x[last - 1], y[last] - y[last - 1]
        seg = np.hypot(dx, dy)
        seg[last] = 0.0
        pos = seg > 0
        tx = np.where(pos, dx / np.where(pos, seg, 1.0), 0.0)
        ty = np.where(pos, dy / np.where(pos, seg, 1.0), 0.0)
        sl = np.hypot(dx[last], dy[last])
        tx[last], ty[last] = dx[last] / sl, dy[last] / sl
        self.path = path
        self.X, self.Y, self.S = x.tolist(), y.tolist(), st.tolist()
        self.H, self.KA = np.unwrap(hd).tolist(), ka.tolist()
        self.TX, self.TY, self.L = tx.tolist(), ty.tolist(), seg.tolist()
        self.last = last
        self.w = 2
        self.n_back = int(math.ceil(guidance.window_back / step))
        self.n_ahead = int(math.ceil(guidance.window_ahead / step))
        self.max_iter = (self.n_back + self.n_ahead) // self.w + 2
        self.length = float(path.length)
        self.tag = tag  # the caller's record of what this path is (its plan)
        self._xy = pts
        self._s = st

    def stations(self, points) -> list[float]:
        """Arc length (m) of the closest point of the sampled path to each of ``points`` (m) in order, each
        search over the samples from the previous result on (the polyline through the samples: within
        step^2 / (8 R) of the path), so a path that comes back near itself is not confused."""
        out, i0 = [], 0
        xy, s = self._xy, self._s
        for p in points:
            q = np.asarray(p, dtype=float)
            d2 = np.sum((xy[i0:] - q) ** 2, axis=1)
            i = i0 + int(np.argmin(d2))
            best_s, best = s[i], d2[i - i0]
            for a in (i - 1, i):  # refine on the two segments at the nearest sample
                if a < i0 or a + 1 >= len(s):
                    continue
                e = xy[a + 1] - xy[a]
                L2 = float(e @ e)
                u = min(max(float((q - xy[a]) @ e) / L2, 0.0), 1.0) if L2 > 0 else 0.0
                dd = float(np.sum((xy[a] + u * e - q) ** 2))
                if dd < best:
                    best, best_s = dd, s[a] + u * (s[a + 1] - s[a])
            out.append(float(best_s))
            i0 = i
        return out


@dataclass
class FlightState:
    """Everything the kernel carries from one control sample to the next: vehicle state x, y (m), psi (rad,
    unwrapped), r (rad/s), d (rudder, rad); closest-point bookkeeping idx, idx_far (sample indices on the
    current path), prev_beyond (m, signed distance past the end plane at the previous sample); ILOS
    integrator yint (m)."""

    x: float
    y: float
    psi: float
    r: float
    d: float
    idx: int = 0
    idx_far: int = 0
    prev_beyond: float = -math.inf
    yint: float = 0.0


@dataclass
class Pending:
    """A planned switch: fly ``track`` from the sample where the closest point on the current path reaches
    ``s_switch`` (m)."""

    s_switch: float
    track: PathTrack


@dataclass
class History:
    """Per control sample k (time k dt): position x, y (m), heading psi (rad), unsaturated rudder command dc
    (rad), signed distance to the closest point of the path being followed cte (m, + left), that point's arc
    length s (m) and the index of the path (``paths``); then the position after the last step (x_end, y_end),
    the samples where the path changed (``switches``: (k, path index)), the finish time (s, NaN if not) and
    the reason the flight ended ("finished" | "time limit"). ``snapshots`` (optional): the FlightState at
    each ping sample, by k."""

    x: list[float] = field(default_factory=list)
    y: list[float] = field(default_factory=list)
    psi: list[float] = field(default_factory=list)
    dc: list[float] = field(default_factory=list)
    cte: list[float] = field(default_factory=list)
    s: list[float] = field(default_factory=list)
    pid: list[int] = field(default_factory=list)
    paths: list[PathTrack] = field(default_factory=list)
    switches: list[tuple[int, int]] = field(default_factory=list)
    x_end: float = math.nan
    y_end: float = math.nan
    k_end: int = 0
    t_finish: float = math.nan
    reason: str = ""
    snapshots: dict[int, FlightState] | None = None

    def prefix(self, k: int) -> History:
        """A copy of the first k samples (the paths and switches before k), to continue from sample k."""
        h = History(self.x[:k], self.y[:k], self.psi[:k], self.dc[:k], self.cte[:k], self.s[:k], self.pid[:k])
        h.paths = self.paths[:(max(self.pid[:k]) + 1) if k else 1]
        h.switches = [sw for sw in self.switches if sw[0] < k]
        return h


#: ping callback: (k, t, x, y, psi, s_star, busy) -> a Pending switch or None; ``busy`` = a switch is pending
PingCallback = Callable[[int, float, float, float, float, float, bool], "Pending | None"]


def fly(track: PathTrack, st: FlightState, k: int, hist: History, *, v: VehicleParams, gains: HeadingGains,
        guidance: GuidanceParams, dt: float, U: float, current: tuple[float, float], k_last: int,
        ping_steps: int = 1, on_ping: PingCallback | None = None, snapshots: bool = False) -> History:
    """Fly from control sample ``k`` in state ``st`` on ``track`` (its index in ``hist.paths`` is the last
    one) until the vehicle passes the end of the path it is following or sample ``k_last`` would end after
    the time limit; append every sample to ``hist`` and return it.

    One hot loop: the tracking scalar engine's steps (its projection and its RK4 plant, ``_plant``) inlined
    with the ping and switch tests, hence its length: calling the engine's step closure instead measured 6.5 %
    more CPU for a set of 22 encounters (farm-bench, 7 pairs). The copy is held to the engine bit for bit by
    ``tests/test_encounter.py::test_far_obstacle_no_detection_and_the_tracking_modules_track``.
    """
    K, T, dmax = v.K, v.T, v.delta_max
    ideal = v.rudder_tau == 0.0
    tau = 1.0 if ideal else v.rudder_tau
    rate = 0.0 if ideal else v.rudder_rate
    limited = rate != math.inf
    kp, kd = gains.kp, gains.kd
    lookahead, sigma, feedforward = guidance.lookahead, guidance.ilos_gain, guidance.feedforward
    vx, vy = current
    h2, h6 = 0.5 * dt, dt / 6.0
    cos, sin, atan, sqrt = math.cos, math.sin, math.atan, math.sqrt
    hx, hy, hpsi, hdc = hist.x.append, hist.y.append, hist.psi.append, hist.dc.append
    hcte, hs, hpid = hist.cte.append, hist.s.append, hist.pid.append
    if snapshots and hist.snapshots is None:
        hist.snapshots = {}

    x, y, psi, r, d = st.x, st.y, st.psi, st.r, st.d
    idx, idx_far, prev_beyond, yint = st.idx, st.idx_far, st.prev_beyond, st.yint
    pid = len(hist.paths) - 1
    pending: Pending | None = None

    def unpack(tr: PathTrack):
        return (tr.X, tr.Y, tr.S, tr.H, tr.KA, tr.TX, tr.TY, tr.L, tr.last, tr.w, tr.n_back, tr.n_ahead,
                tr.max_iter, tr.X[tr.last], tr.Y[tr.last], tr.TX[tr.last], tr.TY[tr.last])

    X, Y, S, H, KA, TX, TY, L, last, w, n_back, n_ahead, max_iter, xe, ye_end, txe, tye = unpack(track)
    while True:
        t = k * dt
        if snapshots and k % ping_steps == 0 and k not in hist.snapshots:
            # the state as this sample starts (before its projection): a flight resumed from it repeats it
            hist.snapshots[k] = FlightState(x, y, psi, r, d, idx, idx_far, prev_beyond, yint)
        # -- nearest sample: windowed search around the previous one (as SampledPaths.project)
        lo, hi = idx_far - n_back, idx + n_ahead
        cur = idx
        for _ in range(max_iter):
            first = cur - w
            if w == 2 and first >= 0 and cur + 2 <= last:  # the usual case, unrolled (same comparisons)
                ddx, ddy = X[first] - x, Y[first] - y
                best_d2, best_c = ddx * ddx + ddy * ddy, first
                for c in (first + 1, first + 2, first + 3, first + 4):
                    ddx = X[c] - x
                    ddy = Y[c] - y
                    d2 = ddx * ddx + ddy * ddy
                    if d2 < best_d2:
                        best_d2, best_c = d2, c
                best_j = best_c - first
            else:
                best_j, best_d2, best_c = 0, math.inf, cur
                for j in range(2 * w + 1):
                    c = first + j
                    c = 0 if c < 0 else (last if c > last else c)
                    ddx = X[c] - x
                    ddy = Y[c] - y
                    d2 = ddx * ddx + ddy * ddy
                    if d2 < best_d2:
                        best_j, best_d2, best_c = j, d2, c
            nv = lo if best_c < lo else (hi if best_c > hi else best_c)
            moved = (best_j == 0 or best_j == 2 * w) and nv != cur and lo < nv < hi
            cur = nv
            if not moved:
                break
        vtx = cur
        # -- refine on the segments (vtx-1, vtx) and (vtx, vtx+1); the first wins a tie (as there)
        seg = vtx - 1 if vtx > 0 else 0
        qx, qy = x - X[seg], y - Y[seg]
        tx, ty, ln = TX[seg], TY[seg], L[seg]
        u = qx * tx + qy * ty
        u = ln if u > ln else (u if u > 0.0 else 0.0)
        ex, ey = qx - u * tx, qy - u * ty
        d2 = ex * ex + ey * ey
        seg1 = vtx if vtx < last - 1 else last - 1
        qx, qy = x - X[seg1], y - Y[seg1]
        tx, ty, ln1 = TX[seg1], TY[seg1], L[seg1]
        u1 = qx * tx + qy * ty
        u1 = ln1 if u1 > ln1 else (u1 if u1 > 0.0 else 0.0)
        ex1, ey1 = qx - u1 * tx, qy - u1 * ty
        d21 = ex1 * ex1 + ey1 * ey1
        if d21 < d2:
            d2, seg, u, ln, ex, ey = d21, seg1, u1, ln1, ex1, ey1
        wf = u / ln if ln > 0 else 0.0
        s_star = S[seg] + wf * (S[seg + 1] - S[seg])
        # -- switch to the pending path: the same sample, projected on the new path from its start
        if pending is not None and s_star >= pending.s_switch:
            track = pending.track
            hist.paths.append(track)
            pid = len(hist.paths) - 1
            hist.switches.append((k, pid))
            X, Y, S, H, KA, TX, TY, L, last, w, n_back, n_ahead, max_iter, xe, ye_end, txe, tye = unpack(track)
            idx = idx_far = 0
            prev_beyond = -math.inf
            pending = None
            continue
        hd = H[seg] + wf * (H[seg + 1] - H[seg])
        ye = ey * cos(hd) - ex * sin(hd)
        dist = sqrt(d2)
        kap = KA[seg] + wf * (KA[seg + 1] - KA[seg])
        beyond = (x - xe) * txe + (y - ye_end) * tye
        if k > 0 and seg == last - 1 and beyond >= 0.0:
            pb = prev_beyond
            frac = -pb / (beyond - pb if beyond - pb > 0 else 1.0) if pb < 0.0 else 1.0
            hist.t_finish = t - dt + dt * min(max(frac, 0.0), 1.0)
            hist.reason = "finished"
            break
        if k > k_last:
            hist.reason = "time limit"
            break
        idx, prev_beyond = vtx, beyond
        if vtx > idx_far:
            idx_far = vtx
        if on_ping is not None and k % ping_steps == 0:
            p = on_ping(k, t, x, y, psi, s_star, pending is not None)
            if p is not None:
                pending = p
        # -- LOS and autopilot
        chi_d = hd - atan((ye + sigma * yint) / lookahead)
        e = (chi_d - psi + math.pi) % _TWO_PI - math.pi
        if feedforward:
            r_d = U * kap
            dc = r_d / K + kp * e + kd * (r_d - r)
        else:
            dc = kp * e - kd * r
        hx(x)
        hy(y)
        hpsi(psi)
        hdc(dc)
        hcte(dist if ye >= 0.0 else -dist)
        hs(s_star)
        hpid(pid)
        if sigma > 0.0:
            eo = ye + sigma * yint
            yint = yint + dt * (lookahead * ye / (lookahead * lookahead + eo * eo))
        # -- RK4 with the saturated command held
        dcs = dmax if dc > dmax else (-dmax if dc < -dmax else dc)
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
        x = x + h6 * ((U * cos(psi) + vx) + 2.0 * ((U * cos(p2) + vx) + (U * cos(p3) + vx)) + (U * cos(p4) + vx))
        y = y + h6 * ((U * sin(psi) + vy) + 2.0 * ((U * sin(p2) + vy) + (U * sin(p3) + vy)) + (U * sin(p4) + vy))
        psi = psi + h6 * (r + 2.0 * (r2 + r3) + r4)
        r = r + h6 * (a1 + 2.0 * (a2 + a3) + a4)
        d = d + h6 * (b1 + 2.0 * (b2 + b3) + b4)
        k += 1
    hist.x_end, hist.y_end, hist.k_end = x, y, k
    return hist
