"""Line-of-sight guidance on a continuous path, and the heading autopilot that turns it into a rudder command.

Frames and units: planning frame, metres, radians CCW from +x, curvature 1/m positive to the left. The
cross-track error ``y_e`` (m) is the offset from the closest point along the path normal there, positive
when the vehicle is to the LEFT of the path; on a smooth stretch it equals the distance to the path, at a
corner or cusp of the path it is smaller (the metrics use the distance).

Closest point (cannot jump across a loop)
    Each path is sampled once, densely (``step`` m, default 0.05 m, plus every joint between pieces), with
    points, headings and curvatures taken from the exact geometry (``methods.geometry.Path``). The closest
    point is searched among the samples in a window of arc length, ``[s_far - back, s_prev + ahead]``, where
    s_prev is the previous closest point and s_far the furthest one reached so far (defaults back = 0.5 m,
    ahead = 2 m per control step), then refined on the two polyline segments at the nearest sample (exact
    foot of the perpendicular, heading and curvature interpolated linearly in s). s* therefore never moves
    back by more than ``back`` from its furthest value, and moves forward continuously, so a path that comes
    back near itself (a loop, a hairpin, a leg retraced after a cusp) is never projected onto its earlier or
    later part. Chord error on an arc of radius R is step^2 / (8 R): 1.6e-4 m at R = 2 m, the tightest the
    paper's cases use.

LOS (Fossen; integral variant of Borhaug, Pavlov and Pettersen)
    chi_d = pi_h(s*) - atan((y_e + sigma y_int) / Delta)
    y_int' = Delta y_e / (Delta^2 + (y_e + sigma y_int)^2)          (only when sigma > 0)
    with the lookahead Delta (m, default 10) and the integral gain sigma (dimensionless, default 0 = plain
    LOS). The integral term removes the steady offset a constant current causes.

Heading autopilot (PD with yaw-rate feedback, optional curvature feed-forward)
    delta_c = delta_ff + K_p wrap(chi_d - psi) + K_d (r_d - r)
    with r_d = U kappa(s*) and delta_ff = r_d / K when feed-forward is on (the steady Nomoto rudder for that
    yaw rate), r_d = delta_ff = 0 otherwise.
    Gains from the Nomoto model (rudder lag neglected): T psi'' + psi' = K delta with the law above gives
        T psi'' + (1 + K K_d) psi' + K K_p psi = K K_p chi_d (+ feed-forward terms),
    and matching s^2 + 2 zeta omega_n s + omega_n^2:
        K_p = T omega_n^2 / K,        K_d = (2 zeta omega_n T - 1) / K   (clipped at 0).
    When the open-loop damping 1/T already exceeds 2 zeta omega_n no rate feedback is used and the achieved
    damping ratio is 1 / (2 omega_n T). Defaults omega_n = 1.5 rad/s, zeta = 1: about 9 times the LOS
    loop's bandwidth U/Delta = 0.167 rad/s and well below the rudder's 1/tau = 10 rad/s. For the identified
    REMUS-100 set this gives K_p = 1.875, K_d = 0.119 s; for Fossen's set K_p = 9, K_d = 8 s.

Steady state on a circle of radius R (path turning left, no current), derived from these laws: the vehicle
flies the concentric circle of radius R - y_e with psi = pi_h, so wrap(chi_d - psi) = -atan(y_e / Delta)
and r = U / (R - y_e), delta = r / K. Without feed-forward this gives
    y_e = -Delta tan(r (1/K + K_d) / K_p)        (outwards; about -Delta U (1 + K K_d) / (K K_p R)),
which with the pole-placement gains (K_d unclipped) is about -Delta U kappa 2 zeta / omega_n, the same for
both parameter sets: 0.56 m at R = 40 m with the defaults,
and with feed-forward y_e = 0 exactly (both sides of the balance have opposite signs for y_e != 0). Both
hold only while the steady rudder U / (K (R - y_e)) stays below delta_max, i.e. R above about R_min.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from methods.geometry import Path

from .vehicle import VehicleParams

__all__ = ["GuidanceError", "GuidanceParams", "HeadingGains", "SampledPaths", "Projection", "los_course",
           "ilos_rate", "rudder_command"]


class GuidanceError(ValueError):
    """Invalid guidance or autopilot parameters."""


@dataclass(frozen=True)
class GuidanceParams:
    """LOS and autopilot settings.

    lookahead: Delta (m) > 0. ilos_gain: sigma >= 0 (0 = plain LOS). feedforward: curvature feed-forward
    r_d = U kappa(s*). omega_n (rad/s) > 0 and zeta > 0: heading-loop design values (see module doc).
    sample_step (m) > 0: spacing of the path samples. window_back / window_ahead (m): how far the closest
    point may move back / ahead in one control step.
    """

    lookahead: float = 10.0
    ilos_gain: float = 0.0
    feedforward: bool = True
    omega_n: float = 1.5
    zeta: float = 1.0
    sample_step: float = 0.05
    window_back: float = 0.5
    window_ahead: float = 2.0

    def __post_init__(self):
        for f, low_ok in (("lookahead", False), ("ilos_gain", True), ("omega_n", False), ("zeta", False),
                          ("sample_step", False), ("window_back", True), ("window_ahead", False)):
            v = getattr(self, f)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or \
                    (v < 0 if low_ok else v <= 0):
                raise GuidanceError(f"guidance parameter {f!r} must be a finite number "
                                    f"{'>= 0' if low_ok else '> 0'}, got {v!r}")
            object.__setattr__(self, f, float(v))
        if not isinstance(self.feedforward, bool):
            raise GuidanceError(f"guidance parameter 'feedforward' must be True or False, got {self.feedforward!r}")
        if self.window_ahead < 2 * self.sample_step:
            raise GuidanceError(f"window_ahead ({self.window_ahead} m) must be at least two sample steps "
                                f"({2 * self.sample_step} m)")


@dataclass(frozen=True)
class HeadingGains:
    """PD heading gains: ``kp`` (rad of rudder per rad of heading error), ``kd`` (s)."""

    kp: float
    kd: float

    @classmethod
    def from_nomoto(cls, vehicle: VehicleParams, omega_n: float, zeta: float) -> HeadingGains:
        """Pole placement on the Nomoto model: K_p = T omega_n^2 / K, K_d = max(0, (2 zeta omega_n T - 1)/K)."""
        kp = vehicle.T * omega_n ** 2 / vehicle.K
        kd = max(0.0, (2.0 * zeta * omega_n * vehicle.T - 1.0) / vehicle.K)
        return cls(kp, kd)


@dataclass
class Projection:
    """Closest points for n vehicles: vertex index (local to each path), arc length s* (m), signed
    cross-track error y_e (m, + left, in the path frame at s*: what LOS uses), distance to the closest
    point ``dist`` (m: what the metrics use), path heading (rad, unwrapped) and curvature (1/m) at s*,
    ``beyond_end`` (m): signed distance of the vehicle past the plane through the path's end normal to its
    end heading, and ``on_last``: whether the closest point is on the path's last segment. The vehicle has
    passed the end when both ``on_last`` and ``beyond_end >= 0``."""

    index: np.ndarray
    s: np.ndarray
    ye: np.ndarray
    dist: np.ndarray
    heading: np.ndarray
    kappa: np.ndarray
    beyond_end: np.ndarray
    on_last: np.ndarray


class SampledPaths:
    """Several paths sampled densely into flat arrays (one block per path) for a vectorised projection."""

    def __init__(self, paths: Sequence[Path], step: float = 0.05, back: float = 0.5, ahead: float = 2.0):
        if not paths:
            raise GuidanceError("SampledPaths needs at least one path")
        xs, ys, ss, hs, ks = [], [], [], [], []
        counts = []
        for p in paths:
            if not isinstance(p, Path):
                raise GuidanceError(f"expected a methods.geometry.Path, got {type(p).__name__}")
            st = p.stations(step)
            joints = p.offsets[1:-1]
            if joints.size:  # sample every joint exactly, so a corner or cusp is not cut by a chord
                st = np.union1d(st, joints)
                st = st[np.concatenate([[True], np.diff(st) > 1e-9 * max(p.length, 1.0)])]
            pts = p.point_at(st)
            if not np.all(np.isfinite(pts)):
                raise GuidanceError("path evaluates to non-finite points; cannot track it")
            h = np.unwrap(p.heading_at(st))
            xs.append(pts[:, 0])
            ys.append(pts[:, 1])
            ss.append(st)
            hs.append(h)
            ks.append(p.curvature_at(st))
            counts.append(len(st))
        self.paths = list(paths)
        self.step = float(step)
        self.count = np.array(counts, dtype=np.int64)
        self.base = np.concatenate([[0], np.cumsum(self.count)[:-1]]).astype(np.int64)
        self.x = np.concatenate(xs)
        self.y = np.concatenate(ys)
        self.s = np.concatenate(ss)
        self.heading = np.concatenate(hs)
        self.kappa = np.concatenate(ks)
        self.length = np.array([p.length for p in paths])
        # segment from vertex i to i + 1 (the last vertex of each block gets its predecessor's segment)
        dx = np.diff(self.x, append=self.x[-1])
        dy = np.diff(self.y, append=self.y[-1])
        last = self.base + self.count - 1
        dx[last] = self.x[last] - self.x[last - 1]
        dy[last] = self.y[last] - self.y[last - 1]
        self.seg_len = np.hypot(dx, dy)
        self.seg_len[last] = 0.0
        with np.errstate(invalid="ignore", divide="ignore"):
            self.tx = np.where(self.seg_len > 0, dx / np.where(self.seg_len > 0, self.seg_len, 1.0), 0.0)
            self.ty = np.where(self.seg_len > 0, dy / np.where(self.seg_len > 0, self.seg_len, 1.0), 0.0)
        # the last vertex keeps the direction of the last segment (used for the end test)
        sl = np.hypot(dx[last], dy[last])
        self.tx[last] = dx[last] / sl
        self.ty[last] = dy[last] / sl
        self.n_back = int(math.ceil(back / step))
        self.n_ahead = int(math.ceil(ahead / step))
        self.w = 2  # half-width of the local search window (samples)
        self.small = np.arange(-self.w, self.w + 1, dtype=np.int64)
        self.max_iter = (self.n_back + self.n_ahead) // self.w + 2

    def project(self, px: np.ndarray, py: np.ndarray, index_prev: np.ndarray, track: np.ndarray,
                index_far: np.ndarray | None = None) -> Projection:
        """Closest points of vehicles at (px, py) (m) on the paths ``track`` (indices into the paths),
        searched around their previous vertex indices ``index_prev`` (local to each path); ``index_far``
        (default ``index_prev``) is the furthest vertex reached so far.

        The nearest sample is found by a local search: among the samples within ``w`` of the current one;
        while the nearest is at the edge of that small window the window moves on, down to ``back`` m
        before ``index_far`` and up to ``ahead`` m after ``index_prev``. It then refines on the two
        segments at that sample."""
        if index_far is None:
            index_far = index_prev
        base = self.base[track]
        last = self.count[track] - 1
        v = index_prev.copy()
        todo = np.arange(len(v))
        w = self.w
        for _ in range(self.max_iter):
            cand = np.clip(v[todo, None] + self.small[None, :], 0, last[todo, None])
            g = cand + base[todo, None]
            dx = self.x[g] - px[todo, None]
            dy = self.y[g] - py[todo, None]
            j = np.argmin(dx * dx + dy * dy, axis=1)
            nv = cand[np.arange(len(j)), j]
            lo = index_far[todo] - self.n_back
            hi = index_prev[todo] + self.n_ahead
            nv = np.clip(nv, lo, hi)
            moved = ((j == 0) | (j == 2 * w)) & (nv != v[todo]) & (nv > lo) & (nv < hi)
            v[todo] = nv
            todo = todo[moved]
            if not todo.size:
                break
        # refine on the segments (v-1, v) and (v, v+1), clipped to the path: rows 0 and 1
        seg = np.stack([np.maximum(v - 1, 0), np.minimum(v, last - 1)])
        gi = seg + base
        qx = px - self.x[gi]
        qy = py - self.y[gi]
        tx, ty, L = self.tx[gi], self.ty[gi], self.seg_len[gi]
        u = np.minimum(np.maximum(qx * tx + qy * ty, 0.0), L)
        ex = qx - u * tx
        ey = qy - u * ty
        d2 = ex * ex + ey * ey
        pick = np.argmin(d2, axis=0)
        cols = np.arange(len(v))
        seg, u, L = seg[pick, cols], u[pick, cols], L[pick, cols]
        ex, ey, d2 = ex[pick, cols], ey[pick, cols], d2[pick, cols]
        w_ = u / np.where(L > 0, L, 1.0)
        gi = seg + base
        s = self.s[gi] + w_ * (self.s[gi + 1] - self.s[gi])
        heading = self.heading[gi] + w_ * (self.heading[gi + 1] - self.heading[gi])
        # LOS cross-track error in the path frame at s* (Fossen: y_e = -(x - x_p) sin pi_h + (y - y_p) cos pi_h)
        # and the distance to the closest point; they agree on a smooth stretch, and differ where the foot
        # is clamped at a sample (a corner, a cusp): there the distance also counts the overshoot
        ye = ey * np.cos(heading) - ex * np.sin(heading)
        dist = np.sqrt(d2)
        kappa = self.kappa[gi] + w_ * (self.kappa[gi + 1] - self.kappa[gi])
        ge = base + last
        beyond = (px - self.x[ge]) * self.tx[ge] + (py - self.y[ge]) * self.ty[ge]
        return Projection(v, s, ye, dist, heading, kappa, beyond, seg == last - 1)


def los_course(path_heading, ye, yint, lookahead: float, sigma: float):
    """Desired course (rad): chi_d = pi_h - atan((y_e + sigma y_int) / Delta)."""
    return path_heading - np.arctan((ye + sigma * yint) / lookahead)


def ilos_rate(ye, yint, lookahead: float, sigma: float):
    """ILOS integrator rate (m/s): Delta y_e / (Delta^2 + (y_e + sigma y_int)^2)."""
    e = ye + sigma * yint
    return lookahead * ye / (lookahead * lookahead + e * e)


def rudder_command(chi_d, psi, r, kappa, U, gains: HeadingGains, K: float, feedforward: bool):
    """Unsaturated rudder command (rad): delta_ff + K_p wrap(chi_d - psi) + K_d (r_d - r)."""
    e = np.mod(chi_d - psi + np.pi, 2.0 * np.pi) - np.pi
    if feedforward:
        r_d = U * kappa
        return r_d / K + gains.kp * e + gains.kd * (r_d - r)
    return gains.kp * e - gains.kd * r
