"""Power-basis polynomial helpers of the Bézier geometry (``methods.geometry.bezier``): real roots in an
interval, evaluation in numpy's operation order, and the Bernstein-to-power-basis matrix."""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from numpy.polynomial import polynomial as npoly

__all__ = ["_roots_in_unit", "_polyval", "_horner1", "_poly_sub", "_power_matrix"]


def _roots_in_unit(c: np.ndarray, lo: float = 0.0, hi: float = 1.0, imag_tol: float = 1e-7) -> np.ndarray:
    """Real roots in [lo, hi] of the power-basis polynomial c; leading coefficients negligible against the
    largest (|c_k| < 1e-13 max|c|) are dropped first, so the companion matrix stays finite."""
    c = np.asarray(c, dtype=float)
    scale = np.max(np.abs(c)) if c.size else 0.0
    if scale == 0.0 or not np.isfinite(scale):
        return np.zeros(0)
    keep = np.nonzero(np.abs(c) > 1e-13 * scale)[0]
    c = c[: keep[-1] + 1]
    if len(c) < 2:
        return np.zeros(0)
    r = npoly.polyroots(c / scale)
    r = r.real[np.abs(r.imag) < imag_tol]
    return np.sort(r[(r >= lo) & (r <= hi)])


def _polyval(x, c: np.ndarray):
    """The power-basis polynomial c at x (a float or an array): the operations of ``numpy.polynomial.
    polynomial.polyval`` (c[-1] + 0 x, then c[k] + r x), without its argument handling."""
    c0 = c[-1] + x * 0
    for i in range(2, len(c) + 1):
        c0 = c[-i] + c0 * x
    return c0


def _horner1(c: list[float], t: float) -> float:
    """The power-basis polynomial c (a list of floats) at one t, in plain floats."""
    r = c[-1]
    for k in range(len(c) - 2, -1, -1):
        r = r * t + c[k]
    return r


def _poly_sub(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a - b for power-basis coefficient arrays of any lengths."""
    n = max(len(a), len(b))
    out = np.zeros(n)
    out[: len(a)] += a
    out[: len(b)] -= b
    return out


@lru_cache(maxsize=16)
def _power_matrix(n: int) -> np.ndarray:
    """M (n+1, n+1) with power-basis coefficients a = M @ P: a_j = C(n, j) sum_i C(j, i) (-1)^(j-i) P_i."""
    M = np.zeros((n + 1, n + 1))
    for j in range(n + 1):
        for i in range(j + 1):
            M[j, i] = math.comb(n, j) * math.comb(j, i) * (-1) ** (j - i)
    M.flags.writeable = False
    return M
