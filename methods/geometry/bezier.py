"""Bézier curves with exact geometry (frame and units as in ``methods.geometry.piece``).

Curvature comes from the curve's analytic derivatives, with the maxima found at the stationary points of
the curvature (polynomial roots) and refined over the continuous parameter; the distance to a point from
the real roots of the derivative of the squared distance (a polynomial), so clearance is exact over the
continuous curve.
"""

from __future__ import annotations

import math
from functools import cached_property

import numpy as np
from numpy.polynomial import polynomial as npoly

from ._poly import _horner1, _poly_sub, _polyval, _power_matrix, _roots_in_unit
from .piece import GeometryError, Piece, as_point

__all__ = ["Bezier", "CubicBezier"]

_GL_X, _GL_W = np.polynomial.legendre.leggauss(10)
_GL_X = 0.5 * (_GL_X + 1.0)
_GL_W = 0.5 * _GL_W
_N_PANELS = 8
_SCAN = np.linspace(0.0, 1.0, 33)
# the constant grids of ``Bezier._sample_grid`` (made once: the same floats as made per call)
_UNIFORM65 = np.linspace(0.0, 1.0, 65)
_ENDS3 = np.array([0.0, 0.5, 1.0])
_CLUSTER = np.geomspace(1e-13, 0.05, 40)
for _a in (_SCAN, _UNIFORM65, _ENDS3, _CLUSTER):
    _a.flags.writeable = False


class Bezier(Piece):
    """Bézier curve of degree n >= 1 with control points P (n+1, 2) in metres.

    The curve's own parameter t in [0, 1] is available through the ``*_t`` methods; the ``Piece`` methods
    take arc length s. Arc length is computed by composite Gauss-Legendre quadrature (24 panels x 10 nodes,
    with the speed's minima as extra panel edges) and inverted by Newton's method.
    """

    def __init__(self, control_points, origin=None, angle: float = 0.0):
        """``control_points`` (n+1, 2) in metres. With ``origin`` (2,) they are offsets from it, in a local
        frame rotated by ``angle`` (rad, CCW) from the world frame: world = origin + R(angle) @ local.

        All evaluation is relative to an origin (the given one, else P0), and curvature is computed in the
        local frame: a small curve far from the frame's origin keeps full relative precision, and a builder
        that knows exact local coordinates (e.g. G2CBS control points in the frame of their incoming leg,
        where B0, B1, B2 are exactly collinear) can pass them without rounding them first.
        """
        rel = np.array(control_points, dtype=float)
        if rel.ndim != 2 or rel.shape[1] != 2 or rel.shape[0] < 2:
            raise GeometryError(f"Bézier control points must be an (n+1, 2) array with n >= 1, got {rel.shape}")
        if origin is None:
            o = rel[0].copy()
            rel = rel - o
            angle = 0.0
        else:
            o = np.array(origin, dtype=float)
            if o.shape != (2,):
                raise GeometryError(f"Bézier origin must be a point (x, y), got shape {o.shape}")
        if not (math.isfinite(float(rel.sum())) and math.isfinite(float(o.sum())) and math.isfinite(angle)):
            raise GeometryError("Bézier control points must be finite")
        self._assign(rel, o, float(angle))

    def _assign(self, local: np.ndarray, origin: np.ndarray, angle: float) -> None:
        """The one state layout of a Bézier, set by ``__init__`` after its checks and by
        ``methods.geometry.unchecked.bezier`` without them: local control points (n+1, 2), origin (2,) and
        frame angle (rad), as given (no copies)."""
        self.origin = origin
        self.angle = angle
        self._cs = (math.cos(angle), math.sin(angle))
        self._rel = local
        self.degree = local.shape[0] - 1

    def translated(self, offset) -> Bezier:
        """The same curve moved by ``offset`` (m): only the frame's origin moves; the local control points
        (and so the curvature, computed in the local frame) are kept bit for bit."""
        o = self.origin + as_point(offset, "translation offset")
        piece = type(self).__new__(type(self))
        piece._assign(self._rel, o, self.angle)
        return piece

    # Power-basis coefficients (rows a_0..a_n, local frame) of B and of its first three derivatives,
    # computed on first use (a planner builds many pieces it never evaluates); evaluation is by Horner's
    # rule, as accurate as Bernstein sums for degrees <= 5.
    @cached_property
    def P(self) -> np.ndarray:
        """Control points (n+1, 2), world frame, metres."""
        P = self.origin + self._rotate(self._rel)
        P.flags.writeable = False
        return P

    @cached_property
    def _power(self) -> np.ndarray:
        return _power_matrix(self.degree) @ self._rel

    @cached_property
    def _c1(self) -> np.ndarray:
        return self._power[1:] * np.arange(1, self.degree + 1)[:, None]

    @cached_property
    def _c2(self) -> np.ndarray:
        n = self.degree
        return self._c1[1:] * np.arange(1, n)[:, None] if n >= 2 else np.zeros((1, 2))

    @cached_property
    def _c3(self) -> np.ndarray:
        n = self.degree
        return self._c2[1:] * np.arange(1, n - 1)[:, None] if n >= 3 else np.zeros((1, 2))

    def _rotate(self, v: np.ndarray) -> np.ndarray:
        if self.angle == 0.0:
            return v
        c, s = self._cs
        return v @ np.array(((c, s), (-s, c)))

    def _to_local(self, p) -> tuple[float, float]:
        dx, dy = float(p[0]) - self.origin[0], float(p[1]) - self.origin[1]
        c, s = self._cs
        return c * dx + s * dy, -s * dx + c * dy

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.P.tolist()})"

    # -- parameter-domain evaluation ------------------------------------------------------------------
    @staticmethod
    def _horner(c: np.ndarray, t) -> np.ndarray:
        # the leading row times t, plus the next row, times t, ... (the first product written as one: the
        # same floats as a copy of the leading row multiplied in place)
        t = np.atleast_1d(np.asarray(t, dtype=float))[:, None]
        if c.shape[0] == 1:
            return np.broadcast_to(c[-1], (t.shape[0], 2)).copy()
        out = c[-1] * t
        out += c[-2]
        for j in range(c.shape[0] - 3, -1, -1):
            out *= t
            out += c[j]
        return out

    def point_t(self, t) -> np.ndarray:
        """Points (n, 2), world frame, at parameters t."""
        return self.origin + self._rotate(self._horner(self._power, t))

    def d1_t(self, t) -> np.ndarray:
        """First derivative dB/dt (world frame) at parameters t."""
        return self._rotate(self._horner(self._c1, t))

    def d2_t(self, t) -> np.ndarray:
        return self._rotate(self._horner(self._c2, t))

    def d3_t(self, t) -> np.ndarray:
        return self._rotate(self._horner(self._c3, t))

    def speed_t(self, t) -> np.ndarray:
        d = self._horner(self._c1, t)
        return np.hypot(d[:, 0], d[:, 1])

    def curvature_t(self, t) -> np.ndarray:
        """Signed curvature (1/m) at parameters t: (x'y'' - y'x'') / (x'^2 + y'^2)^(3/2)."""
        d1, d2 = self._horner(self._c1, t), self._horner(self._c2, t)  # local frame: exact collinearity
        num = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
        den = (d1[:, 0] ** 2 + d1[:, 1] ** 2) ** 1.5
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(den > 0, num / np.where(den > 0, den, 1.0), np.inf * np.sign(num + 0.0))

    def curvature_rate_t(self, t) -> np.ndarray:
        """d curvature / ds (1/m^2) at parameters t, from the analytic third derivative."""
        d1, d2, d3 = (self._horner(c, t) for c in (self._c1, self._c2, self._c3))
        N = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
        dN = d1[:, 0] * d3[:, 1] - d1[:, 1] * d3[:, 0]
        D = d1[:, 0] ** 2 + d1[:, 1] ** 2
        dD = 2.0 * (d1[:, 0] * d2[:, 0] + d1[:, 1] * d2[:, 1])
        with np.errstate(divide="ignore", invalid="ignore"):
            dk_dt = dN / D**1.5 - 1.5 * N * dD / D**2.5
            return dk_dt / np.sqrt(D)

    # -- arc length ------------------------------------------------------------------------------------
    @cached_property
    def _panels(self) -> tuple[np.ndarray, np.ndarray]:
        """Panel edges on [0, 1] and the arc length at each edge. The minima of the speed (roots of the
        derivative of |B'|^2, a polynomial) are added as edges, so that a near-cusp, where the speed has a
        kink-like minimum, never sits inside a Gauss-Legendre panel."""
        edges = np.unique(np.concatenate([np.linspace(0.0, 1.0, _N_PANELS + 1), self._speed_minima]))
        # Adaptive refinement: split every panel whose 10-node estimate disagrees with the sum over its two
        # halves (the halves are then the new panels, with their estimates kept).
        a, b = edges[:-1], edges[1:]
        whole = self._gl(a, b)
        if not np.all(np.isfinite(whole)):
            raise GeometryError("Bézier arc length is not finite (non-finite control points)")
        done_a, done_v = [], []
        for _ in range(40):
            m = 0.5 * (a + b)
            both = self._gl(np.concatenate([a, m]), np.concatenate([m, b]))  # one evaluation for both halves
            left, right = both[: len(a)], both[len(a):]
            halves = left + right
            tol = 1e-13 * max(float(np.sum(halves)), 1e-300) / len(halves)
            ok = np.abs(whole - halves) <= tol
            done_a += [a[ok], m[ok]]
            done_v += [left[ok], right[ok]]
            if ok.all() or len(a) > 4096:  # converged, or as close as double precision allows
                ok[:] = True
                done_a[-2:] = [a, m]
                done_v[-2:] = [left, right]
                break
            bad = ~ok
            a, b = np.concatenate([a[bad], m[bad]]), np.concatenate([m[bad], b[bad]])
            whole = np.concatenate([left[bad], right[bad]])
        starts = np.concatenate(done_a)
        vals = np.concatenate(done_v)
        order = np.argsort(starts)
        edges = np.concatenate([starts[order], [1.0]])
        cum = np.concatenate([[0.0], np.cumsum(vals[order])])
        return edges, cum

    @cached_property
    def _speed_minima(self) -> np.ndarray:
        """Interior stationary points of the speed |B'(t)| (roots of d|B'|^2/dt): where near-cusps and
        sharp curvature peaks sit."""
        if self.degree < 2:
            return np.zeros(0)
        d1 = self._c1
        sp2 = npoly.polyadd(npoly.polymul(d1[:, 0], d1[:, 0]), npoly.polymul(d1[:, 1], d1[:, 1]))
        der = npoly.polyder(sp2)
        # a speed minimum is a - to + sign change of d|B'|^2/dt: skip the companion-matrix roots when a
        # 33-point scan finds no sign change at all (the common case of a curve far from any cusp)
        scan = _polyval(_SCAN, der)
        if np.all(scan > 0) or np.all(scan < 0):
            return np.zeros(0)
        return _roots_in_unit(der, 1e-9, 1.0 - 1e-9, imag_tol=1e-9)

    def _gl(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Gauss-Legendre estimate of the arc length over each [a_k, b_k]."""
        h = b - a
        t = (a[:, None] + h[:, None] * _GL_X[None, :]).ravel()
        return h * (self.speed_t(t).reshape(len(h), -1) @ _GL_W)

    @property
    def length(self) -> float:
        return float(self._panels[1][-1])

    def arclength_t(self, t) -> np.ndarray:
        """Arc length (m) from t = 0 to each t."""
        t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), 0.0, 1.0)
        edges, cum = self._panels
        k = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, len(edges) - 2)
        a = edges[k]
        h = t - a
        nodes = a[:, None] + h[:, None] * _GL_X[None, :]
        speed = self.speed_t(nodes.ravel()).reshape(nodes.shape)
        return cum[k] + h * (speed @ _GL_W)

    def t_at(self, s) -> np.ndarray:
        """Parameter t at arc lengths s (m), by table look-up and Newton iterations on S(t) = s."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        edges, cum = self._panels
        L = cum[-1]
        s = np.clip(s, 0.0, L)
        k = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(edges) - 2)
        span = cum[k + 1] - cum[k]
        with np.errstate(divide="ignore", invalid="ignore"):
            frac = np.where(span > 0, (s - cum[k]) / np.where(span > 0, span, 1.0), 0.0)
        lo, hi = edges[k], edges[k + 1]
        t = lo + frac * (hi - lo)
        for _ in range(8):
            f = self.arclength_t(t) - s
            if np.max(np.abs(f)) < 1e-13 * max(L, 1.0):
                break
            sp = self.speed_t(t)
            step = np.where(sp > 0, f / np.where(sp > 0, sp, 1.0), 0.0)
            t = np.clip(t - step, lo, hi)
        return t

    # -- Piece interface -------------------------------------------------------------------------------
    def point_at(self, s) -> np.ndarray:
        return self.point_t(self.t_at(s))

    def heading_at(self, s) -> np.ndarray:
        d = self.d1_t(self.t_at(s))
        return np.arctan2(d[:, 1], d[:, 0])

    def curvature_at(self, s) -> np.ndarray:
        return self.curvature_t(self.t_at(s))

    @property
    def start(self) -> np.ndarray:
        return self.P[0].copy()

    @property
    def end(self) -> np.ndarray:
        return self.P[-1].copy()

    @property
    def start_heading(self) -> float:
        d = self.d1_t(np.array([0.0]))[0]
        return math.atan2(d[1], d[0])

    @property
    def end_heading(self) -> float:
        d = self.d1_t(np.array([1.0]))[0]
        return math.atan2(d[1], d[0])

    @property
    def start_curvature(self) -> float:
        return float(self.curvature_t(np.array([0.0]))[0])

    @property
    def end_curvature(self) -> float:
        return float(self.curvature_t(np.array([1.0]))[0])

    def _samples_abs(self, which: str, samples: int = 64) -> tuple[np.ndarray, np.ndarray]:
        """|fun(t)| on a dense grid (uniform, plus geometric clusters where the speed is smallest: near a
        speed minimum, interior or at an end where two control points coincide, curvature can peak
        sharply). Cached per function name."""
        cache = self.__dict__.setdefault("_sample_cache", {})
        if which not in cache:
            t = self._sample_grid(samples)
            cache[which] = (t, np.abs(getattr(self, which)(t)))
        return cache[which]

    def _sample_grid(self, samples: int = 64) -> np.ndarray:
        """The parameters of ``_samples_abs``: ``samples`` + 1 uniform ones, the interior speed minima, and
        geometric clusters (1e-13 to 0.05) on both sides of each minimum and of each end slower than a tenth
        of the largest of the speeds at t = 0, 0.5, 1; sorted, unique."""
        uniform = _UNIFORM65 if samples == 64 else np.linspace(0.0, 1.0, samples + 1)
        t = np.concatenate([uniform, self._speed_minima])
        # clusters where the speed is small against its mean: interior minima, and an end only when
        # it is nearly a cusp (elsewhere the uniform grid resolves the curvature)
        sp = self.speed_t(_ENDS3)
        near_cusp_ends = [r for r, v in ((0.0, sp[0]), (1.0, sp[2])) if v < 0.1 * max(sp.max(), 1e-300)]
        # down to 1e-13 of the parameter: a near-cusp peak can sit 1e-11 from an end
        off = _CLUSTER
        t = np.concatenate([t] + [np.clip(r + sgn * off, 0.0, 1.0)
                                  for r in (*near_cusp_ends, *self._speed_minima) for sgn in (-1.0, 1.0)])
        return np.unique(t)

    @cached_property
    def _curvature_polys(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Power-basis polynomials (local frame) S, D and dD/dt with D = |d1|^2 and dk/dt = S / D^(5/2),
        S = (d1 x d3) D - 3 (d1 x d2) (d1 . d2); d1, d2, d3 the first three derivatives of B(t)."""
        c1, c2, c3 = self._c1, self._c2, self._c3
        mul = np.convolve  # power-basis product (the polynomial module's wrappers cost ~10x more here)
        cr12 = mul(c1[:, 0], c2[:, 1]) - mul(c1[:, 1], c2[:, 0])
        cr13 = mul(c1[:, 0], c3[:, 1]) - mul(c1[:, 1], c3[:, 0])
        D = mul(c1[:, 0], c1[:, 0]) + mul(c1[:, 1], c1[:, 1])
        dot12 = mul(c1[:, 0], c2[:, 0]) + mul(c1[:, 1], c2[:, 1])
        return _poly_sub(mul(cr13, D), 3.0 * mul(cr12, dot12)), D, 2.0 * dot12

    @cached_property
    def _curvature_rate_stationary(self) -> np.ndarray:
        """Parameters in [0, 1] where d/dt (dk/ds) = 0: dk/ds = S / D^3, so the real roots of
        S' D - 3 S D' (degree <= 6n - 9: 9 for a cubic)."""
        if self.degree < 2:
            return np.zeros(0)
        S, D, dD = self._curvature_polys
        dS = S[1:] * np.arange(1, len(S)) if len(S) > 1 else np.zeros(1)
        T = _poly_sub(np.convolve(dS, D), 3.0 * np.convolve(S, dD))
        return _roots_in_unit(T, 0.0, 1.0, imag_tol=1e-5)

    @cached_property
    def _curvature_stationary(self) -> np.ndarray:
        """Parameters in [0, 1] where d curvature / dt = 0. With d1, d2, d3 the first three derivatives of
        B(t), dk/dt = S / |d1|^5 and S = (d1 x d3) |d1|^2 - 3 (d1 x d2) (d1 . d2), a polynomial of degree
        <= 4n - 6 (6 for a cubic): its real roots."""
        if self.degree < 2:
            return np.zeros(0)
        # near-double roots (flat curvature tops) come back with small imaginary parts: keep them
        return _roots_in_unit(self._curvature_polys[0], 0.0, 1.0, imag_tol=1e-5)

    def max_abs_curvature(self) -> float:
        """Exact maximum |curvature| (1/m): over the dense sample grid (which holds both ends) and at the
        stationary points of the curvature (``_curvature_stationary``), as ``_max_abs_at`` locates them; inf
        at an exact cusp."""
        return self._max_abs_at("curvature_t", self._curvature_stationary)

    def _max_abs_at(self, which: str, roots: np.ndarray) -> float:
        """max |fun| on [0, 1]: the dense samples (both ends included), refined by nested 9-point grids
        (bracket shrunk 4x per round) in two sets of brackets at once: +-1e-6 about each stationary point
        (a companion-matrix root carries ~1e-8 relative error, more near a cusp) and the neighbours of
        each sampled local maximum of at least half the sampled maximum (what the roots miss when their
        polynomial is ill-conditioned: near a cusp a root can sit well outside +-1e-6 of its peak). inf if a
        value is not finite (a cusp)."""
        t, v = self._samples_abs(which)
        if not np.all(np.isfinite(v)):
            return math.inf
        best = float(v.max())
        peaks = np.nonzero((v[1:-1] >= v[:-2]) & (v[1:-1] >= v[2:]))[0] + 1
        peaks = peaks[v[peaks] >= 0.5 * best]
        lo = np.concatenate([roots - 1e-6, t[peaks - 1]])
        hi = np.concatenate([roots + 1e-6, t[peaks + 1]])
        if lo.size == 0:
            return best
        lo, hi = np.clip(lo, 0.0, 1.0), np.clip(hi, 0.0, 1.0)
        fun = getattr(self, which)
        grid = np.linspace(0.0, 1.0, 9)
        rows = np.arange(lo.size)
        # a sample bracket (<= 1/32 wide) needs 16 rounds to ~1e-11; root brackets (2e-6) need 8
        for _ in range(16 if len(peaks) else 8):
            pts = lo[:, None] + (hi - lo)[:, None] * grid[None, :]
            vals = np.abs(fun(pts.ravel())).reshape(pts.shape)
            if not np.all(np.isfinite(vals)):
                return math.inf
            best = max(best, float(vals.max()))
            centre = pts[rows, np.argmax(vals, axis=1)]
            half = (hi - lo) / 8.0
            lo, hi = np.maximum(centre - half, 0.0), np.minimum(centre + half, 1.0)
        return best

    def max_abs_curvature_rate(self) -> float:
        """Exact maximum |dk/ds| (1/m^2): the dense samples and the stationary points of dk/ds
        (``_curvature_rate_stationary``)."""
        return self._max_abs_at("curvature_rate_t", self._curvature_rate_stationary)


    @cached_property
    def _bound(self) -> tuple[np.ndarray, float]:
        """A disc containing the control polygon (hence the curve): centre and radius."""
        c = self.P.mean(axis=0)
        return c, float(np.max(np.hypot(*(self.P - c).T)))

    def project_t(self, p, t_lo: float = 0.0, t_hi: float = 1.0) -> tuple[float, float]:
        """Closest point to p over t in [t_lo, t_hi] (default the whole curve): (t, distance). Exact: the
        stationary points of the squared distance are the real roots of its derivative, a polynomial of
        degree 2n - 1; the best three are polished by Newton steps on (B - p) . B' (companion-matrix roots
        carry ~1e-8 relative error, far more where the curve is slow near p)."""
        a = self._power
        ax = a[:, 0].copy()
        ay = a[:, 1].copy()
        px, py = self._to_local(p)
        ax[0] -= px
        ay[0] -= py
        sq = npoly.polyadd(npoly.polymul(ax, ax), npoly.polymul(ay, ay))
        dsq = npoly.polyder(sq)
        roots = _roots_in_unit(dsq, t_lo - 1e-9, t_hi + 1e-9, 1e-6)
        c1 = self._c1
        tc = np.concatenate([[t_lo, t_hi], np.clip(roots, t_lo, t_hi)])
        # Distances from the evaluated points, not from the expanded polynomial (which cancels badly when
        # the point is close to the curve).
        vals = _polyval(tc, ax) ** 2 + _polyval(tc, ay) ** 2
        i = int(np.argmin(vals))
        t_best, v_best = float(tc[i]), float(vals[i])
        if t_best in (t_lo, t_hi) and t_lo < t_hi:
            # the best is an end, yet the distance falls going inwards: the companion roots missed an
            # interior minimum (an ill-conditioned derivative, e.g. a curve that nearly stops near p).
            # Find the minima as - to + sign changes of f = (B - p) . B' on a scan, then bisect them.
            f_end = self._dist_rate(ax, ay, t_best)
            if (t_best == t_hi and f_end > 0.0) or (t_best == t_lo and f_end < 0.0):
                t_best, v_best = self._scan_min(ax, ay, t_lo, t_hi, t_best, v_best)
        # Polish the three best interior candidates by Newton on the geometric form f(t) = (B(t) - p) .
        # B'(t), f' = |B'|^2 + (B - p) . B'' (the roots come from the expanded polynomial, which cancels where
        # the curve is slow near p: two near-minima at two slow points can swap ranks until polished)
        order = np.argsort(vals)
        starts = [float(tc[k]) for k in order[:3] if t_lo < tc[k] < t_hi]
        if t_lo < t_best < t_hi and t_best not in starts:
            starts.append(t_best)
        if starts:
            cx, cy = ax.tolist(), ay.tolist()
            dx, dy = c1[:, 0].tolist(), c1[:, 1].tolist()
            ex, ey = self._c2[:, 0].tolist(), self._c2[:, 1].tolist()
            for t in starts:
                for _ in range(8):
                    rx, ry, ux, uy = _horner1(cx, t), _horner1(cy, t), _horner1(dx, t), _horner1(dy, t)
                    h = ux * ux + uy * uy + rx * _horner1(ex, t) + ry * _horner1(ey, t)
                    if not h > 0:
                        break
                    t_new = min(max(t - (rx * ux + ry * uy) / h, t_lo), t_hi)
                    if t_new == t:
                        break
                    t = t_new
                v = float(_polyval(t, ax) ** 2 + _polyval(t, ay) ** 2)
                if v < v_best:
                    t_best, v_best = t, v
        return t_best, math.sqrt(max(v_best, 0.0))

    def _dist_rate(self, ax, ay, t):
        """f = (B(t) - p) . B'(t), half the derivative of the squared distance (ax, ay: power coefficients of
        B - p, local frame); t a float or an array."""
        c1 = self._c1
        return _polyval(t, ax) * _polyval(t, c1[:, 0]) + _polyval(t, ay) * _polyval(t, c1[:, 1])

    def _scan_min(self, ax, ay, t_lo: float, t_hi: float, t_best: float, v_best: float) -> tuple[float, float]:
        """The least squared distance at the - to + sign changes of f = (B - p) . B' over a 65-point scan
        of [t_lo, t_hi], each bisected to 1e-15 (ax, ay: power coefficients of B - p, local frame)."""
        ts = np.linspace(t_lo, t_hi, 65)
        fs = self._dist_rate(ax, ay, ts)
        k = np.nonzero((fs[:-1] < 0.0) & (fs[1:] >= 0.0))[0]
        if k.size == 0:
            return t_best, v_best
        # each bracket bisected in Python floats: the operations of ``_dist_rate`` on one element (polyval's
        # order), so the same floats as the array form; stopped once an iteration leaves the bracket
        # unchanged (a fixed point: every later one would too)
        cs = [c.tolist() for c in (ax, self._c1[:, 0], ay, self._c1[:, 1])]

        def f(x: float) -> float:
            v = []
            for c in cs:
                r = c[-1] + x * 0.0
                for i in range(2, len(c) + 1):
                    r = c[-i] + r * x
                v.append(r)
            return v[0] * v[1] + v[2] * v[3]

        lo, hi = ts[k].tolist(), ts[k + 1].tolist()
        for j in range(len(lo)):
            a, b = lo[j], hi[j]
            for _ in range(60):
                mid = 0.5 * (a + b)
                na, nb = (mid, b) if f(mid) < 0.0 else (a, mid)
                if na == a and nb == b:
                    break
                a, b = na, nb
            lo[j], hi[j] = a, b
        for t in np.array(lo + hi):
            v = float(_polyval(t, ax) ** 2 + _polyval(t, ay) ** 2)
            if v < v_best:
                t_best, v_best = float(t), v
        return t_best, v_best

    def min_distance(self, p) -> float:
        return self.project_t(p)[1]

    def distance_lower_bound(self, p) -> float:
        """A cheap lower bound on the distance from p to the curve (from a disc holding the control points)."""
        c, r = self._bound
        return float(math.hypot(p[0] - c[0], p[1] - c[1]) - r)

    def project(self, p) -> tuple[float, float]:
        t, d = self.project_t(p)
        return float(self.arclength_t(t)[0]), d

    def project_window(self, p, s_lo: float, s_hi: float) -> tuple[float, float]:
        t_lo, t_hi = (float(x) for x in self.t_at(np.array([s_lo, s_hi])))
        t, d = self.project_t(p, t_lo, t_hi)
        return float(np.clip(self.arclength_t(t)[0], s_lo, s_hi)), d

    def split(self, t: float) -> tuple[Bezier, Bezier]:
        """De Casteljau split at parameter t into two Béziers of the same degree."""
        pts = self._rel.copy()
        left, right = [pts[0]], [pts[-1]]
        while pts.shape[0] > 1:
            pts = (1 - t) * pts[:-1] + t * pts[1:]
            left.append(pts[0])
            right.append(pts[-1])
        return (type(self)(np.array(left), origin=self.origin, angle=self.angle),
                type(self)(np.array(right[::-1]), origin=self.origin, angle=self.angle))


class CubicBezier(Bezier):
    """Cubic Bézier curve with control points P0..P3, (4, 2) in metres."""

    def __init__(self, control_points, origin=None, angle: float = 0.0):
        super().__init__(control_points, origin, angle)
        if self.degree != 3:
            raise GeometryError(f"a CubicBezier needs 4 control points, got {self.degree + 1}")
