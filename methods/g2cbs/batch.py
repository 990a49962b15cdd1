"""Many G2CBS corners at once: ``corner_spirals_batch``, the array form of ``corners.corner_spirals``.

The same formulas in the same order as the per-corner reference (``equations.corner_frame``, eq. 19's d by
``equations.min_corner_d``, ``equations.spiral_points``, then the rotation into the world frame), written on
(n,) arrays: one numpy call per formula for all corners, instead of ~30 Python-level calls per corner.
tests/test_g2cbs_batch.py checks it against ``corner_spirals`` corner by corner (equal to within a few ulp of
the corner's size: numpy's vectorised hypot, atan2, tan, cos and sin may round differently from the C
library's in the last bit). Units: metres, radians, 1/m; world frame.
"""

from __future__ import annotations

import numpy as np

from .equations import GAMMA_STRAIGHT, UTURN_MARGIN, C2Choice, check_kappa, constants
from .errors import SmoothingError, UTurnError

__all__ = ["BLOCK", "corner_spirals_batch"]

#: corners per block: the temporaries of a block (64 kB each) stay in the cache and in memory the allocator
#: reuses (one pass over 1e5 corners page-faults fresh memory for every temporary: about half its time)
BLOCK = 8192


def _points(name: str, a) -> np.ndarray:
    try:
        P = np.asarray(a, dtype=float)
    except (TypeError, ValueError):
        raise SmoothingError(f"{name} must be an (n, 2) array of points (m), got {type(a).__name__}") from None
    if P.ndim != 2 or P.shape[1] != 2:
        raise SmoothingError(f"{name} must be an (n, 2) array of points (m), got shape {P.shape}")
    if not np.isfinite(P).all():
        raise SmoothingError(f"{name} must be finite (row {int(np.argmin(np.isfinite(P).all(axis=1)))} is not)")
    return P


def corner_spirals_batch(W1, W2, W3, kappa_max: float,
                         c2: C2Choice | float = "exact") -> tuple[np.ndarray, np.ndarray]:
    """Control points of the two spirals smoothing each corner W2[i] of W1[i]-W2[i]-W3[i] (eqs. 1-20), with
    d from eq. (19) at ``kappa_max`` (1/m > 0).

    ``W1, W2, W3``: (n, 2) arrays of points (m, world frame). Returns ``(B, E)``, two (n, 4, 2) arrays
    (world frame, m): row i is ``corner_spirals(W1[i], W2[i], W3[i], kappa_max, c2)``. Raises
    ``SmoothingError`` for bad input (shapes, non-finite points, kappa_max not > 0, a leg of length 0, a
    straight corner, gamma < ``GAMMA_STRAIGHT``) and ``UTurnError`` for a U-turn (gamma > pi -
    ``UTURN_MARGIN``), naming the first such row.
    """
    kappa = check_kappa(kappa_max)
    P1, P2, P3 = _points("W1", W1), _points("W2", W2), _points("W3", W3)
    if not (P1.shape == P2.shape == P3.shape):
        raise SmoothingError(f"W1, W2, W3 must have the same shape (n, 2), got {P1.shape}, {P2.shape}, {P3.shape}")
    n = len(P1)
    B, E = np.empty((n, 4, 2)), np.empty((n, 4, 2))
    consts = constants(c2)
    for lo in range(0, n, BLOCK):
        hi = min(lo + BLOCK, n)
        B[lo:hi], E[lo:hi] = _block(P1[lo:hi], P2[lo:hi], P3[lo:hi], kappa, consts, lo)
    return B, E


def _block(P1: np.ndarray, P2: np.ndarray, P3: np.ndarray, kappa: float, consts: tuple, row0: int):
    """``corner_spirals_batch`` on one block of corners (rows from ``row0``, for the error messages)."""
    c1, _, c3, c4 = consts
    x2, y2 = P2[:, 0], P2[:, 1]
    ax, ay = P1[:, 0] - x2, P1[:, 1] - y2
    bx, by = P3[:, 0] - x2, P3[:, 1] - y2
    l1, l2 = np.hypot(ax, ay), np.hypot(bx, by)
    zero = (l1 <= 0.0) | (l2 <= 0.0)
    if zero.any():
        raise SmoothingError(f"corner legs must have length > 0 m (row {row0 + int(np.argmax(zero))} has one of "
                             "0 m)")
    u1x, u1y = ax / l1, ay / l1  # eq. (9)
    u2x, u2y = bx / l2, by / l2  # eq. (10)
    cross = u1x * u2y - u1y * u2x
    gamma = np.arctan2(np.abs(cross), -(u1x * u2x + u1y * u2y))  # eq. (20), as corner_frame computes it
    bad = gamma < GAMMA_STRAIGHT
    if bad.any():
        i = int(np.argmax(bad))
        raise SmoothingError(f"corner {row0 + i} is straight (gamma = {gamma[i]:.3g} rad): nothing to smooth")
    bad = gamma > np.pi - UTURN_MARGIN
    if bad.any():
        i = int(np.argmax(bad))
        raise UTurnError(f"corner {row0 + i} is a U-turn (gamma = {gamma[i]:.12g} rad): no finite d smooths it",
                         row0 + i)
    half = 0.5 * gamma
    ch, sh = np.cos(half), np.sin(half)
    d = c4 * np.tan(half) / (kappa * ch)  # eq. (19)
    g = c1 * c3 * d  # eq. (12)
    h = c3 * d  # eq. (13)
    k = 6.0 * c3 * ch * d / (c1 + 4.0)  # eq. (14), with cos(gamma/2)
    r = d - g - h
    sk = np.where(cross >= 0.0, k * sh, -(k * sh))  # sigma k sin(gamma/2)
    lx = np.stack([d, d - g, r, r - k * ch], axis=1)  # (n, 4): the same x for B and E (eqs. 1-8)
    return _to_world(lx, sk, x2, y2, u1x, u1y), _to_world(lx, -sk, x2, y2, u2x, u2y)


def _to_world(lx: np.ndarray, y3: np.ndarray, ox: np.ndarray, oy: np.ndarray, ux: np.ndarray,
              uy: np.ndarray) -> np.ndarray:
    """World points (n, 4, 2) of the local points (lx[:, j], 0) for j < 3 and (lx[:, 3], y3) in the frame at
    (ox, oy) with x along the unit direction (ux, uy), rotated as ``corners._to_world`` rotates them (by the
    cos and sin of the direction's angle; a local y of 0 adds exactly 0, so it is left out)."""
    phi = np.arctan2(uy, ux)
    c, s = np.cos(phi)[:, None], np.sin(phi)[:, None]
    x = c * lx
    x += ox[:, None]
    y = s * lx
    y += oy[:, None]
    x[:, 3] -= s[:, 0] * y3
    y[:, 3] += c[:, 0] * y3
    return np.stack((x, y), axis=2)
