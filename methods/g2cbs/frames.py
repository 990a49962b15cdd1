"""The local frame of a route leg, and the paper's contact points Pc1/Pc2, tangent points Pt1/Pt2 and
lateral distance d_p of a safety circle in it (steps a-c of section 4.1).

Frame and units: metres, radians CCW from +x. A leg frame has x along the leg (from its first waypoint A)
and y to the left of it (CCW normal); "side" +1 is the left of the leg, -1 the right.
"""

from __future__ import annotations

import math

import numpy as np

from ..geometry import frozen

__all__ = ["LegFrame", "contact_points", "lateral_distances", "paper_side", "tangent_points"]


class LegFrame:
    """Local frame of the leg A -> B (points (x, y), m): origin A, unit direction u, unit left normal v,
    length L (m); ``ValueError`` when A = B.

    ``floats`` = (Ax, Ay, ux, uy) as floats, for the scalar fast paths; the arrays ``A``, ``u``, ``v`` are
    built on first use (planners mostly need the floats), read-only."""

    __slots__ = ("floats", "L", "_arrays")

    def __init__(self, A, B):
        ax, ay = float(A[0]), float(A[1])
        dx, dy = float(B[0]) - ax, float(B[1]) - ay
        L = math.hypot(dx, dy)
        if L <= 0.0:
            raise ValueError("a leg frame needs two distinct waypoints")
        self.floats = (ax, ay, dx / L, dy / L)
        self.L = L
        self._arrays = None

    def __repr__(self) -> str:
        ax, ay, ux, uy = self.floats
        return f"LegFrame(A=({ax}, {ay}), u=({ux}, {uy}), L={self.L})"

    @classmethod
    def of(cls, A, B) -> LegFrame:
        """The frame of the leg A -> B (the same as ``LegFrame(A, B)``)."""
        return cls(A, B)

    def _arr(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self._arrays is None:
            ax, ay, ux, uy = self.floats
            self._arrays = frozen((ax, ay), (ux, uy), (-uy, ux))
        return self._arrays

    @property
    def A(self) -> np.ndarray:
        return self._arr()[0]

    @property
    def u(self) -> np.ndarray:
        return self._arr()[1]

    @property
    def v(self) -> np.ndarray:
        return self._arr()[2]

    def local_xy(self, p) -> tuple[float, float]:
        """(x, y) in the leg frame of one world point p (m), as floats (fast path)."""
        ax, ay, ux, uy = self.floats
        qx, qy = float(p[0]) - ax, float(p[1]) - ay
        return qx * ux + qy * uy, -qx * uy + qy * ux

    def world_xy(self, x: float, y: float) -> np.ndarray:
        """World point (2,) of leg-frame coordinates (x, y) (m) (fast path)."""
        ax, ay, ux, uy = self.floats
        return np.array((ax + x * ux - y * uy, ay + x * uy + y * ux))

    def to_local(self, p) -> np.ndarray:
        """(x, y) in the leg frame of world point(s) p (m); works on (2,) or (n, 2)."""
        q = np.asarray(p, dtype=float) - self.A
        return np.stack([q @ self.u, q @ self.v], axis=-1)

    def to_world(self, xy) -> np.ndarray:
        """World point(s) of leg-frame coordinates (x, y) (m); (2,) or (n, 2)."""
        xy = np.asarray(xy, dtype=float)
        return self.A + xy[..., :1] * self.u + xy[..., 1:2] * self.v


def contact_points(A, B, center, radius: float) -> tuple[np.ndarray, np.ndarray] | None:
    """Pc1, Pc2: where the line through the leg A -> B meets the circle (centre (m), radius (m)), in the
    order of travel; None if the line misses the circle (a tangent line gives Pc1 = Pc2). The points may lie
    beyond A or B (the paper's step a is about the leg's line)."""
    f = LegFrame.of(A, B)
    xc, yc = f.to_local(center)
    disc = radius * radius - yc * yc
    if disc < 0.0:
        return None
    w = math.sqrt(disc)
    return f.to_world((xc - w, 0.0)), f.to_world((xc + w, 0.0))


def tangent_points(A, B, center, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Pt1, Pt2: the points of the circle where its tangent is parallel to the leg A -> B: Pt1 on the left
    (centre + radius v), Pt2 on the right (centre - radius v)."""
    f = LegFrame.of(A, B)
    c = np.asarray(center, dtype=float)
    return c + radius * f.v, c - radius * f.v


def lateral_distances(A, B, center, radius: float) -> tuple[float, float]:
    """d_p of the paper's step c for the left and right tangent points: how far (m) the path must move to
    the left / to the right of the leg's line to pass the circle, i.e. max(0, yc + R) and max(0, R - yc)
    with yc the centre's lateral offset. (The paper's |yc +- R| differs only for circles that do not cross
    the line, where the far-side detour is the only one that clears the circle.)"""
    f = LegFrame.of(A, B)
    yc = float(f.to_local(center)[1])
    return max(0.0, yc + radius), max(0.0, radius - yc)


def paper_side(A, B, center, radius: float, tie_side: int = 1, rtol: float = 1e-9) -> int:
    """The side (+1 left, -1 right) the paper picks: the smaller d_p, i.e. away from the centre. A tie (the
    centre on the leg's line, to ``rtol`` relative) goes to ``tie_side``."""
    dl, dr = lateral_distances(A, B, center, radius)
    if abs(dl - dr) <= rtol * max(radius, 1e-300):
        return tie_side
    return 1 if dl < dr else -1
