"""Builders of pieces from numbers the caller already knows to be valid (the planners' inner loops).

Each returns the object the validated constructor returns for the same numbers, without its checks and
array conversions (``tests/test_geometry.py`` checks that the two agree). The caller vouches for what the
constructor would check: finite floats, a length or radius > 0, a unit direction, a non-zero sweep,
control points as an (n+1, 2) float array it does not modify afterwards.

Units and frames as in ``methods.geometry.piece``.
"""

from __future__ import annotations

import numpy as np

from .arc import Arc
from .bezier import Bezier, CubicBezier
from .line import Line

__all__ = ["arc", "bezier", "line"]


def line(x0: float, y0: float, length: float, ux: float, uy: float) -> Line:
    """The segment from (x0, y0) (m) along the unit direction (ux, uy) for ``length`` m: the Line that
    ``Line(p0, p1, direction=(ux, uy))`` builds when |p1 - p0| is ``length`` (its end is p0 + length u)."""
    piece = Line.__new__(Line)
    piece._assign(x0, y0, x0 + length * ux, y0 + length * uy, ux, uy, length)
    return piece


def arc(cx: float, cy: float, radius: float, start_angle: float, sweep: float) -> Arc:
    """The same as ``Arc((cx, cy), radius, start_angle, sweep)`` (m, rad)."""
    piece = Arc.__new__(Arc)
    piece._assign(cx, cy, radius, start_angle, sweep)
    return piece


def bezier(local: np.ndarray, origin: np.ndarray, angle: float) -> Bezier:
    """The same as ``Bezier(local, origin, angle)`` (a ``CubicBezier`` for four control points): control
    points ``local`` (n+1, 2) (m) in the frame at ``origin`` (2,) rotated by ``angle`` (rad); the arrays are
    kept, not copied."""
    cls = CubicBezier if local.shape[0] == 4 else Bezier
    piece = cls.__new__(cls)
    piece._assign(local, origin, angle)
    return piece
