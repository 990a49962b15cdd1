"""Straight segments."""

from __future__ import annotations

import math

import numpy as np

from .piece import GeometryError, Piece, as_point, frozen

__all__ = ["Line"]


class Line(Piece):
    """Straight segment from p0 to p1 (metres). Curvature 0.

    ``direction`` (a unit vector) may be given when it is known more precisely than p1 - p0 conveys, e.g.
    the direction of the route leg a short connecting segment lies on; the segment then runs from p0 along
    it for |p1 - p0| metres.

    The defining floats are the one source of the geometry; ``p0``, ``p1`` are read-only (2,) arrays built
    from them on first use (planners build many lines and sample few).
    """

    def __init__(self, p0, p1, direction=None):
        a0 = as_point(p0, "Line start")
        a1 = as_point(p1, "Line end")
        delta = a1 - a0
        self._length = float(math.hypot(delta[0], delta[1]))
        if self._length <= 0.0:
            raise GeometryError("a Line needs two distinct end points")
        if direction is None:
            u = delta / self._length
        else:
            u = as_point(direction, "Line direction")
            n = math.hypot(u[0], u[1])
            if abs(n - 1.0) > 1e-12:
                raise GeometryError(f"a Line direction must be a unit vector, got norm {n}")
            if float(np.dot(u, delta)) <= 0.0:
                raise GeometryError("a Line direction must point from p0 towards p1")
            a1 = a0 + self._length * u
        self._assign(float(a0[0]), float(a0[1]), float(a1[0]), float(a1[1]), float(u[0]), float(u[1]),
                     self._length)

    def _assign(self, x0: float, y0: float, x1: float, y1: float, ux: float, uy: float, length: float) -> None:
        """The one state layout of a Line, set by ``__init__`` after its checks and by
        ``methods.geometry.unchecked.line`` without them: end points, unit direction and length as floats."""
        self._f = (x0, y0, x1, y1, ux, uy)
        self._arr = None  # built from _f on first use: the floats are the one source of the geometry
        self._length = length
        self._heading = math.atan2(uy, ux)

    def translated(self, offset) -> Line:
        """The same segment moved by ``offset`` (m): end points moved, direction and length kept."""
        ox, oy = (float(v) for v in as_point(offset, "translation offset"))
        x0, y0, x1, y1, ux, uy = self._f
        piece = Line.__new__(Line)
        piece._assign(x0 + ox, y0 + oy, x1 + ox, y1 + oy, ux, uy, self._length)
        return piece

    def _arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        # the (2,) arrays p0, p1, u, built on first use: planners build many pieces, few are sampled
        if self._arr is None:
            x0, y0, x1, y1, ux, uy = self._f
            self._arr = frozen((x0, y0), (x1, y1), (ux, uy))
        return self._arr

    @property
    def p0(self) -> np.ndarray:
        """Start point (2,) (m)."""
        return self._arrays()[0]

    @property
    def p1(self) -> np.ndarray:
        """End point (2,) (m)."""
        return self._arrays()[1]

    @property
    def _u(self) -> np.ndarray:
        return self._arrays()[2]

    def __repr__(self) -> str:
        return f"Line({self.p0.tolist()}, {self.p1.tolist()})"

    @property
    def length(self) -> float:
        return self._length

    @property
    def start(self) -> np.ndarray:
        return self.p0.copy()

    @property
    def end(self) -> np.ndarray:
        return self.p1.copy()

    # the end poses without the array round trip of the generic ``Piece`` properties (the same floats)
    @property
    def start_heading(self) -> float:
        return self._heading

    @property
    def end_heading(self) -> float:
        return self._heading

    @property
    def start_curvature(self) -> float:
        return 0.0

    @property
    def end_curvature(self) -> float:
        return 0.0

    def point_at(self, s) -> np.ndarray:
        s = np.atleast_1d(np.asarray(s, dtype=float))
        return self.p0 + s[:, None] * self._u

    def heading_at(self, s) -> np.ndarray:
        return np.full(np.atleast_1d(s).shape, self._heading)

    def curvature_at(self, s) -> np.ndarray:
        return np.zeros(np.atleast_1d(s).shape)

    def max_abs_curvature(self) -> float:
        return 0.0

    def max_abs_curvature_rate(self) -> float:
        return 0.0

    def project(self, p) -> tuple[float, float]:
        # scalar arithmetic, as in Arc.project: called per obstacle and per piece by every clearance check
        px, py = float(p[0]), float(p[1])
        x0, y0, _, _, ux, uy = self._f
        s = (px - x0) * ux + (py - y0) * uy
        s = 0.0 if s < 0.0 else (self._length if s > self._length else s)
        return s, math.hypot(px - (x0 + s * ux), py - (y0 + s * uy))

