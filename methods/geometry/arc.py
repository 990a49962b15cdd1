"""Circular arcs."""

from __future__ import annotations

import math

import numpy as np

from .piece import TWO_PI, GeometryError, Piece, as_point, frozen, wrap_angle

__all__ = ["Arc"]


class Arc(Piece):
    """Circular arc: centre (m), radius (m) > 0, start angle (rad) of the start point seen from the centre,
    and signed sweep (rad): positive counter-clockwise (a left turn, curvature +1/radius). ``center`` is a
    read-only (2,) array built on first use from the centre's floats, which the scalar paths read."""

    def __init__(self, center, radius: float, start_angle: float, sweep: float):
        c = as_point(center, "Arc centre")
        if not (math.isfinite(radius) and radius > 0.0):
            raise GeometryError(f"Arc radius must be a finite number > 0 m, got {radius!r}")
        if not (math.isfinite(start_angle) and math.isfinite(sweep)) or sweep == 0.0:
            raise GeometryError(f"Arc start angle and sweep must be finite and the sweep non-zero, got "
                                f"{start_angle!r}, {sweep!r}")
        self._assign(float(c[0]), float(c[1]), float(radius), float(start_angle), float(sweep))

    def _assign(self, cx: float, cy: float, radius: float, start_angle: float, sweep: float) -> None:
        """The one state layout of an Arc, set by ``__init__`` after its checks and by
        ``methods.geometry.unchecked.arc`` without them (floats; radius > 0, sweep non-zero)."""
        self._cx, self._cy, self._center = cx, cy, None  # the floats are the one source of the centre
        self.radius = radius
        self.start_angle = start_angle
        self.sweep = sweep
        self._sign = 1.0 if sweep > 0 else -1.0

    def translated(self, offset) -> Arc:
        """The same arc moved by ``offset`` (m): centre moved, radius, start angle and sweep kept."""
        ox, oy = (float(v) for v in as_point(offset, "translation offset"))
        piece = Arc.__new__(Arc)
        piece._assign(self._cx + ox, self._cy + oy, self.radius, self.start_angle, self.sweep)
        return piece

    @property
    def center(self) -> np.ndarray:
        """Centre (2,) (m) (built on first use for arcs from the trusted builder)."""
        if self._center is None:
            (self._center,) = frozen((self._cx, self._cy))
        return self._center

    @classmethod
    def from_pose(cls, point, heading: float, curvature: float, length: float) -> Arc:
        """The arc leaving ``point`` with ``heading`` (rad) at signed ``curvature`` (1/m) for ``length`` m."""
        if curvature == 0.0 or not math.isfinite(curvature):
            raise GeometryError(f"an Arc needs a finite non-zero curvature, got {curvature!r}")
        if not (math.isfinite(length) and length > 0.0):
            raise GeometryError(f"an Arc needs a length > 0 m, got {length!r}")
        p = as_point(point, "Arc start")
        r = 1.0 / abs(curvature)
        sign = 1.0 if curvature > 0 else -1.0
        # The centre lies to the left of the heading for a left turn, to the right for a right turn.
        center = p + sign * r * np.array([-math.sin(heading), math.cos(heading)])
        start_angle = heading - sign * math.pi / 2.0
        return cls(center, r, start_angle, sign * length / r)

    def __repr__(self) -> str:
        return (f"Arc(center={self.center.tolist()}, radius={self.radius}, start_angle={self.start_angle}, "
                f"sweep={self.sweep})")

    @property
    def length(self) -> float:
        return self.radius * abs(self.sweep)

    def _angle(self, s) -> np.ndarray:
        return self.start_angle + self._sign * np.atleast_1d(np.asarray(s, dtype=float)) / self.radius

    def point_at(self, s) -> np.ndarray:
        a = self._angle(s)
        return self.center + self.radius * np.column_stack([np.cos(a), np.sin(a)])

    def heading_at(self, s) -> np.ndarray:
        return wrap_angle(self._angle(s) + self._sign * math.pi / 2.0)

    def curvature_at(self, s) -> np.ndarray:
        return np.full(np.atleast_1d(s).shape, self._sign / self.radius)

    def _ends(self) -> tuple[np.ndarray, np.ndarray]:
        """Points (2, 2) and headings (2,) at s = 0 and s = length, from ``point_at``/``heading_at`` in one
        call each (elementwise: the floats of the generic ``Piece`` end properties), kept after first use."""
        e = self.__dict__.get("_ends_cache")
        if e is None:
            s = np.array([0.0, self.length])
            e = self.__dict__["_ends_cache"] = (self.point_at(s), self.heading_at(s))
        return e

    @property
    def start(self) -> np.ndarray:
        return self._ends()[0][0].copy()

    @property
    def end(self) -> np.ndarray:
        return self._ends()[0][1].copy()

    @property
    def start_heading(self) -> float:
        return float(self._ends()[1][0])

    @property
    def end_heading(self) -> float:
        return float(self._ends()[1][1])

    @property
    def start_curvature(self) -> float:
        return float(self.curvature_at(np.array([0.0]))[0])

    @property
    def end_curvature(self) -> float:
        return self.start_curvature

    def max_abs_curvature(self) -> float:
        return 1.0 / self.radius

    def max_abs_curvature_rate(self) -> float:
        return 0.0

    def project(self, p) -> tuple[float, float]:
        # Scalar arithmetic (same formulas as point_at for the two end points): this is called per obstacle
        # and per piece by every clearance check, and numpy's per-call overhead dominated it.
        px, py = float(p[0]), float(p[1])
        cx, cy = self._cx, self._cy
        r = self.radius
        vx, vy = px - cx, py - cy
        rho = math.hypot(vx, vy)
        a0 = self.start_angle
        a1 = a0 + self._sign * self.length / r
        best_s, best_d = 0.0, math.hypot(px - (cx + r * math.cos(a0)), py - (cy + r * math.sin(a0)))
        d_end = math.hypot(px - (cx + r * math.cos(a1)), py - (cy + r * math.sin(a1)))
        if d_end < best_d:
            best_s, best_d = self.length, d_end
        if rho > 0.0:
            # Angle of p measured along the sweep direction from the start angle, in [0, 2 pi).
            phi = (self._sign * (math.atan2(vy, vx) - self.start_angle)) % TWO_PI
            if phi <= abs(self.sweep):
                d = abs(rho - self.radius)
                if d < best_d:
                    best_s, best_d = phi * self.radius, d
        else:  # p at the centre: every point of the arc is at distance radius
            best_s, best_d = 0.0, self.radius
        return best_s, best_d

    def project_window(self, p, s_lo: float, s_hi: float) -> tuple[float, float]:
        """Exact over [s_lo, s_hi]: the window's ends and the foot point of p when it lies inside."""
        px, py = float(p[0]), float(p[1])
        q = self.point_at(np.array([s_lo, s_hi]))
        cand = [(s_lo, math.hypot(q[0, 0] - px, q[0, 1] - py)), (s_hi, math.hypot(q[1, 0] - px, q[1, 1] - py))]
        vx, vy = px - self._cx, py - self._cy
        rho = math.hypot(vx, vy)
        if rho > 0.0:
            phi = (self._sign * (math.atan2(vy, vx) - self.start_angle)) % TWO_PI
            s_foot = phi * self.radius
            if s_lo <= s_foot <= s_hi and phi <= abs(self.sweep):
                cand.append((s_foot, abs(rho - self.radius)))
        return min(cand, key=lambda c: c[1])


