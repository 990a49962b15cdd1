"""The piece interface every path is made of, and the helpers all pieces share.

Frame and units: a right-handed planar frame, coordinates in metres, headings in radians measured
counter-clockwise from the +x axis, curvature in 1/m, positive for a left (counter-clockwise) turn. Every
piece is parametrised by arc length ``s`` in ``[0, length]``.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np

__all__ = ["GeometryError", "Piece", "TWO_PI", "as_point", "frozen", "wrap_angle"]

TWO_PI = 2.0 * math.pi


class GeometryError(ValueError):
    """A piece was built from invalid data (non-finite values, zero length, bad shapes)."""


def as_point(p, what: str) -> np.ndarray:
    """``p`` as a finite (2,) float array (m); ``GeometryError`` naming ``what`` otherwise."""
    a = np.asarray(p, dtype=float)
    if a.shape != (2,):
        raise GeometryError(f"{what} must be a point (x, y) in metres, got shape {a.shape}")
    if not (math.isfinite(a[0]) and math.isfinite(a[1])):  # (scalar checks: ~10x faster than np.all)
        raise GeometryError(f"{what} must be finite, got {a.tolist()}")
    return a


def frozen(*values) -> tuple[np.ndarray, ...]:
    """Read-only float arrays of ``values`` (copies): the array views of an object whose floats are the one
    source of its geometry (writing a view would split the two)."""
    out = tuple(np.array(v, dtype=float) for v in values)
    for a in out:
        a.flags.writeable = False
    return out


def wrap_angle(a):
    """Wrap an angle (radians) to [-pi, pi)."""
    return (np.asarray(a) + math.pi) % TWO_PI - math.pi



class Piece(ABC):
    """One piece of a path, parametrised by arc length s in [0, length] (metres)."""

    @property
    @abstractmethod
    def length(self) -> float:
        """Arc length in metres."""

    @abstractmethod
    def point_at(self, s) -> np.ndarray:
        """Points (n, 2) at arc lengths s (m) measured from the piece's start."""

    @abstractmethod
    def heading_at(self, s) -> np.ndarray:
        """Tangent headings (rad, CCW from +x) at arc lengths s."""

    @abstractmethod
    def curvature_at(self, s) -> np.ndarray:
        """Signed curvature (1/m, positive turning left) at arc lengths s."""

    @abstractmethod
    def max_abs_curvature(self) -> float:
        """Exact maximum of |curvature| over the piece (1/m)."""

    @abstractmethod
    def max_abs_curvature_rate(self) -> float:
        """Maximum of |d curvature / ds| over the piece (1/m^2); 0 for lines and arcs."""

    @abstractmethod
    def project(self, p) -> tuple[float, float]:
        """Closest point of the continuous piece to p: returns (s, distance) in metres."""

    def min_distance(self, p) -> float:
        """Exact minimum distance (m) from point p to the continuous piece."""
        return self.project(p)[1]

    def project_window(self, p, s_lo: float, s_hi: float) -> tuple[float, float]:
        """Closest point to p over the part s in [s_lo, s_hi] of the piece: (s, distance), exact.

        Generic form: the unrestricted projection when it falls in the window, else the nearer of the
        window's ends and the interior stationary points (subclasses with several stationary points
        override it)."""
        s, d = self.project(p)
        if s_lo <= s <= s_hi:
            return s, d
        q = self.point_at(np.array([s_lo, s_hi]))
        dd = np.hypot(q[:, 0] - p[0], q[:, 1] - p[1])
        i = int(np.argmin(dd))
        return (s_lo, s_hi)[i], float(dd[i])

    @property
    def start(self) -> np.ndarray:
        return self.point_at(np.array([0.0]))[0]

    @property
    def end(self) -> np.ndarray:
        return self.point_at(np.array([self.length]))[0]

    @property
    def start_heading(self) -> float:
        return float(self.heading_at(np.array([0.0]))[0])

    @property
    def end_heading(self) -> float:
        return float(self.heading_at(np.array([self.length]))[0])

    @property
    def start_curvature(self) -> float:
        return float(self.curvature_at(np.array([0.0]))[0])

    @property
    def end_curvature(self) -> float:
        return float(self.curvature_at(np.array([self.length]))[0])

