"""The G2CBS corners on plain floats, for planners that smooth many candidate polylines.

The same construction as ``methods.g2cbs.corners.smooth_corners`` with d from eq. (19) (the readable
reference; tests/test_g2cbs.py checks that both give the same corners and the same errors), without its
input checks and array conversions: the caller holds a finite polyline as a list of (x, y) floats and a
kappa_max > 0 (1/m). Units: metres, radians.
"""

from __future__ import annotations

import math

from .corners import Corner, first_short_leg, uturn_message
from .equations import GAMMA_STRAIGHT, UTURN_MARGIN, C2Choice, constants, corner_frame, min_corner_d, spiral_points
from .errors import LegTooShortError, UTurnError

__all__ = ["corners_of", "min_distances", "smooth_corners_min"]


def min_distances(Wl: list, kappa_max: float, c4: float) -> tuple[list, list[float]]:
    """The corner frames (``equations.corner_frame``) at the interior waypoints of ``Wl`` and eq. (19)'s d
    (m) at every waypoint (0 at the two ends and at straight corners). Raises ``UTurnError`` at the first
    U-turn."""
    frames = [corner_frame(Wl[i], Wl[i + 1], Wl[i + 2]) for i in range(len(Wl) - 2)]
    dl = [0.0]
    for i, f in enumerate(frames):
        g = f[0]
        if g > math.pi - UTURN_MARGIN:
            raise UTurnError(uturn_message(i + 1, g), i + 1)
        dl.append(min_corner_d(g, kappa_max, c4) if g >= GAMMA_STRAIGHT else 0.0)
    dl.append(0.0)
    return frames, dl


def smooth_corners_min(Wl: list, kappa_max: float, c2: C2Choice | float = "exact",
                       rtol: float = 1e-9) -> list[Corner]:
    """``smooth_corners(Wl, kappa_max, c2, "min", rtol)`` for a checked polyline ``Wl`` (list of (x, y)
    floats) and kappa_max (float > 0, 1/m): raises ``LegTooShortError`` / ``UTurnError`` as it does."""
    frames, dl = min_distances(Wl, kappa_max, constants(c2)[3])
    return corners_of(Wl, frames, dl, c2, rtol)


def corners_of(Wl: list, frames: list, dl: list[float], c2: C2Choice | float = "exact",
               rtol: float = 1e-9) -> list[Corner]:
    """The corners of the polyline ``Wl`` from its frames and d (``min_distances``), after checking that
    every leg holds its corners (``LegTooShortError``)."""
    c1, _, c3, _ = constants(c2)
    short = first_short_leg(Wl, dl, rtol)
    if short is not None:
        raise LegTooShortError(*short)
    out = []
    for i, (gamma, cross, phi1, phi2) in enumerate(frames):
        if gamma >= GAMMA_STRAIGHT:
            di = dl[i + 1]
            wx, wy = Wl[i + 1]
            out.append(Corner(i + 1, wx, wy, gamma, di, phi1, phi2,
                              spiral_points(gamma, 1.0 if cross >= 0.0 else -1.0, di, c1, c3)))
    return out
