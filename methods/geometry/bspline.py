"""Clamped B-splines: knots, basis matrices for optimisers, and exact conversion to Bézier pieces.

A clamped B-spline of degree p with n control points uses the knot vector
``[0]*(p+1) + interior + [1]*(p+1)`` on the parameter u in [0, 1]; its spans are polynomials of degree p,
each converted exactly (to rounding) to one ``Bezier`` piece, so every metric of the geometry home
(exact curvature maxima, exact distances) applies to splines too.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy.interpolate import BSpline as _SciBSpline
from scipy.special import comb

from .bezier import Bezier, CubicBezier
from .path import Path
from .piece import GeometryError

__all__ = ["clamped_knots", "basis_matrix", "derivative_control_points", "bspline_to_path", "bezier_control_points",
           "BSplineCurve"]


def clamped_knots(n_ctrl: int, degree: int) -> np.ndarray:
    """Uniform clamped knot vector on [0, 1] for ``n_ctrl`` control points of degree ``degree``."""
    if degree < 1 or n_ctrl < degree + 1:
        raise GeometryError(f"a degree-{degree} clamped B-spline needs at least {degree + 1} control points, "
                            f"got {n_ctrl}")
    n_int = n_ctrl - degree - 1
    interior = np.linspace(0.0, 1.0, n_int + 2)[1:-1]
    return np.concatenate([np.zeros(degree + 1), interior, np.ones(degree + 1)])


def basis_matrix(knots: np.ndarray, degree: int, u: np.ndarray, derivative: int = 0) -> np.ndarray:
    """Dense matrix A (len(u), n_ctrl) with A @ ctrl = the spline's ``derivative``-th derivative at u."""
    knots = np.asarray(knots, dtype=float)
    n_ctrl = len(knots) - degree - 1
    u = np.clip(np.asarray(u, dtype=float), knots[degree], knots[-degree - 1])
    eye = np.eye(n_ctrl)
    spl = _SciBSpline(knots, eye, degree, extrapolate=False)
    if derivative:
        spl = spl.derivative(derivative)
    out = spl(u)
    return np.nan_to_num(out)


def derivative_control_points(knots: np.ndarray, degree: int, ctrl: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Control points and knots of the derivative spline (degree - 1):
    Q_i = p (P_{i+1} - P_i) / (t_{i+p+1} - t_{i+1})."""
    knots = np.asarray(knots, dtype=float)
    ctrl = np.asarray(ctrl, dtype=float)
    denom = knots[degree + 1:-1] - knots[1:-degree - 1]
    Q = degree * np.diff(ctrl, axis=0) / denom[:, None]
    return Q, knots[1:-1]


def _bernstein_matrix(degree: int, t: np.ndarray) -> np.ndarray:
    k = np.arange(degree + 1)
    return comb(degree, k) * t[:, None] ** k * (1.0 - t[:, None]) ** (degree - k)


def bspline_to_path(knots: np.ndarray, degree: int, ctrl: np.ndarray) -> Path:
    """Exact Bézier decomposition of a clamped B-spline: one ``Bezier`` per non-empty knot span.

    Each span is a polynomial of degree p; its Bernstein coefficients are found by interpolating p+1
    values in the span (a square, well-conditioned Bernstein system).
    """
    ctrl = np.asarray(ctrl, dtype=float)
    knots = np.asarray(knots, dtype=float)
    spl = _SciBSpline(knots, ctrl, degree)
    breaks = np.unique(knots[degree:-degree])
    tau = np.linspace(0.0, 1.0, degree + 1)
    M = _bernstein_matrix(degree, tau)
    pieces = []
    cls = CubicBezier if degree == 3 else Bezier
    for a, b in zip(breaks[:-1], breaks[1:], strict=True):
        vals = spl(a + (b - a) * tau)
        coeffs = np.linalg.solve(M, vals)
        coeffs[0], coeffs[-1] = vals[0], vals[-1]
        pieces.append(cls(coeffs))
    return Path(pieces)


@lru_cache(maxsize=128)
def _bezier_maps(knots_key: bytes, degree: int) -> np.ndarray:
    """K (spans * (p+1), n_ctrl) with K @ ctrl = the stacked Bernstein coefficients of every non-empty span
    (the same interpolation as ``bspline_to_path``, done once on the identity; end rows are the basis rows
    at the breaks themselves)."""
    knots = np.frombuffer(knots_key, dtype=float)
    breaks = np.unique(knots[degree:-degree])
    tau = np.linspace(0.0, 1.0, degree + 1)
    M = _bernstein_matrix(degree, tau)
    rows = []
    for a, b in zip(breaks[:-1], breaks[1:], strict=True):
        vals = basis_matrix(knots, degree, a + (b - a) * tau)  # (p+1, n_ctrl)
        C = np.linalg.solve(M, vals)
        C[0], C[-1] = vals[0], vals[-1]
        rows.append(C)
    K = np.vstack(rows)
    K.flags.writeable = False
    return K


def bezier_control_points(knots: np.ndarray, degree: int, ctrl: np.ndarray) -> np.ndarray:
    """Bernstein control points (spans, p+1, 2), m, of the non-empty knot spans of the B-spline: the pieces
    of ``bspline_to_path`` without building them, by one cached linear map per knot vector (so a caller
    converting many splines of one shape pays the interpolation once). Consecutive spans share their
    joining point exactly."""
    knots = np.ascontiguousarray(knots, dtype=float)
    ctrl = np.asarray(ctrl, dtype=float)
    K = _bezier_maps(knots.tobytes(), int(degree))
    B = (K @ ctrl).reshape(-1, degree + 1, ctrl.shape[1])
    B[1:, 0] = B[:-1, -1]
    return B


class BSplineCurve:
    """A clamped B-spline (knots, degree, control points (n, 2) in metres) with its exact Bézier ``Path``."""

    def __init__(self, ctrl, degree: int = 3, knots: np.ndarray | None = None):
        self.ctrl = np.asarray(ctrl, dtype=float)
        if self.ctrl.ndim != 2 or self.ctrl.shape[1] != 2:
            raise GeometryError(f"B-spline control points must be (n, 2), got {self.ctrl.shape}")
        if not np.all(np.isfinite(self.ctrl)):
            raise GeometryError("B-spline control points must be finite")
        self.degree = int(degree)
        self.knots = clamped_knots(len(self.ctrl), self.degree) if knots is None else np.asarray(knots, float)

    def to_path(self) -> Path:
        return bspline_to_path(self.knots, self.degree, self.ctrl)

    def __call__(self, u, derivative: int = 0) -> np.ndarray:
        return basis_matrix(self.knots, self.degree, np.atleast_1d(u), derivative) @ self.ctrl
