"""A guide of ``convex-bspline``: a reference path (or polyline) as a dense polyline of points and unit
tangents, sampled cheaply, that orients the convex program's constraints; and the samples of a spline's
own curve, and of a mirrored guide, for the same purpose. Approximations to the sampling: the
certificate does not rely on them.

Units: metres, radians; world frame.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from ..geometry import Bezier, Line, Path, basis_matrix, clamped_knots
from .common import unit

__all__ = ["PER_SPAN", "Guide", "bernstein", "guide_from_path", "guide_from_spline", "mirror"]

#: samples of the reference per span used to orient its constraints
PER_SPAN = 8


@lru_cache(maxsize=16)
def bernstein(degree: int, per_piece: int) -> np.ndarray:
    """Bernstein basis of ``degree`` at t = 0, 1/per_piece, ..., 1: (per_piece + 1, degree + 1)."""
    t = np.linspace(0.0, 1.0, per_piece + 1)[:, None]
    k = np.arange(degree + 1)[None, :]
    B = np.array([math.comb(degree, j) for j in range(degree + 1)]) * t**k * (1.0 - t) ** (degree - k)
    B.flags.writeable = False
    return B


class Guide:
    """A reference path as a dense polyline (points, unit tangents, cumulative chord length s in m), for
    orienting the constraints cheaply: Bézier pieces are sampled in their own parameter (``per_piece``
    points), arcs and lines in arc length. Its ``project`` and ``sample`` are approximations of the path's
    exact ones to the sampling (the guide only chooses parameters; the certificate does not rely on it)."""

    @classmethod
    def from_points(cls, points: np.ndarray) -> Guide:
        """The guide of a polyline through ``points`` (k, 2), m (tangents: the segments' directions)."""
        g = cls.__new__(cls)
        P = np.asarray(points, dtype=float)
        keep = np.concatenate([[True], np.hypot(*np.diff(P, axis=0).T) > 1e-12])
        P = P[keep]
        seg = unit(np.diff(P, axis=0))
        g.pts, g.tan = P, np.vstack([seg, seg[-1:]])
        g.s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(P, axis=0).T))])
        return g

    def __init__(self, path: Path, per_piece: int = 48):
        pts: list = [None] * len(path.pieces)
        tan: list = [None] * len(path.pieces)
        beziers: dict[int, list[int]] = {}
        for i, piece in enumerate(path.pieces):
            if isinstance(piece, Bezier):
                beziers.setdefault(piece.degree, []).append(i)
            elif isinstance(piece, Line):
                pts[i] = np.array([piece.start, piece.end])
                d = unit(piece.end - piece.start)
                tan[i] = np.array([d, d])
            else:
                sl = np.linspace(0.0, piece.length, per_piece + 1)
                pts[i] = piece.point_at(sl)
                h = piece.heading_at(sl)
                tan[i] = np.stack([np.cos(h), np.sin(h)], axis=1)
        for deg, idx in beziers.items():  # all pieces of one degree at once, in their own parameter t
            P = np.stack([path.pieces[i].P for i in idx])  # (k, deg+1, 2)
            B0, B1 = bernstein(deg, per_piece), bernstein(deg - 1, per_piece)
            xy = np.einsum("tj,kjc->ktc", B0, P)
            d1 = np.einsum("tj,kjc->ktc", B1, np.diff(P, axis=1))
            for k, i in enumerate(idx):
                pts[i], tan[i] = xy[k], unit(d1[k])
        P, T = np.concatenate(pts), np.concatenate(tan)
        keep = np.concatenate([[True], np.hypot(*np.diff(P, axis=0).T) > 1e-12])
        self.pts, self.tan = P[keep], T[keep]
        self.s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(self.pts, axis=0).T))])

    @property
    def length(self) -> float:
        return float(self.s[-1])

    def project(self, q, s_min: float = 0.0) -> tuple[float, float]:
        """(s, distance) of the polyline point nearest to q (m), among segments ending after s_min."""
        A, B = self.pts[:-1], self.pts[1:]
        D = B - A
        L2 = np.einsum("ij,ij->i", D, D)
        t = np.clip(np.einsum("ij,ij->i", np.asarray(q, float) - A, D) / L2, 0.0, 1.0)
        d = np.hypot(*(A + t[:, None] * D - q).T)
        d[self.s[1:] < s_min] = np.inf
        k = int(np.argmin(d))
        return float(self.s[k] + t[k] * math.sqrt(L2[k])), float(d[k])

    def sample(self, s0: float, s1: float, count: int) -> tuple[np.ndarray, np.ndarray]:
        """``count`` points and unit tangents evenly spaced in s on [s0, s1]."""
        s = np.linspace(s0, s1, count)
        pts = np.stack([np.interp(s, self.s, self.pts[:, 0]), np.interp(s, self.s, self.pts[:, 1])], axis=1)
        tan = np.stack([np.interp(s, self.s, self.tan[:, 0]), np.interp(s, self.s, self.tan[:, 1])], axis=1)
        return pts, unit(tan)


def guide_from_path(ref: Guide, s0: float, s1: float, n_spans: int) -> tuple[np.ndarray, np.ndarray]:
    return ref.sample(s0, s1, n_spans * PER_SPAN + 1)


def guide_from_spline(ctrl: np.ndarray, degree: int, n_spans: int) -> tuple[np.ndarray, np.ndarray]:
    knots = clamped_knots(len(ctrl), degree)
    u = np.linspace(0.0, 1.0, n_spans * PER_SPAN + 1)
    return basis_matrix(knots, degree, u) @ ctrl, unit(basis_matrix(knots, degree, u, 1) @ ctrl)


def mirror(points: np.ndarray, tangents: np.ndarray, a: np.ndarray, b: np.ndarray):
    """Reflect points and tangents across the line through a and b."""
    e = unit(b - a)
    rel = points - a
    along = rel @ e
    pts = a + 2.0 * along[:, None] * e - rel
    tan = 2.0 * (tangents @ e)[:, None] * e - tangents
    return pts, tan
