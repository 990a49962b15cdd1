"""The seed paper's formulas, each once, with its equation number (Proença, Simas & Martins; the G2CBS
corner of eqs. 1-20 is Yang & Sukkarieh 2010).

Every other module of ``methods`` takes these formulas from here. Where the printed equation is wrong this
module holds the corrected form and says so; docs/errata.md lists every departure with the test that
confirms it. The functions are plain arithmetic on checked inputs (floats, or numpy arrays where said);
``corner_d``, ``deflection`` and the other names re-exported by ``methods.g2cbs`` check their input.

Units: metres, radians, curvature 1/m. Frames: world, or the frame a function names.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from .errors import SmoothingError

__all__ = [
    "C1", "C2_EXACT", "C2_PAPER", "GAMMA_STRAIGHT", "UTURN_MARGIN", "C2Choice", "a_eq27", "alpha_eq32",
    "angle_between", "check_31", "check_33", "check_kappa", "constants", "corner_cut", "corner_d", "corner_frame",
    "d_half_pi", "deflection", "eta_eq30", "gamma_m", "gamma_max", "leg_direction", "min_corner_d",
    "peak_curvature", "printed_waypoints", "spiral_points",
]

# -- constants, eqs. (15)-(18) ----------------------------------------------------------------------------
C1 = 2.0 * (math.sqrt(6.0) - 1.0) / 5.0  # eq. (15)
C2_EXACT = (C1 + 1.0) * (C1 + 4.0)  # eq. (16), exact: (c1 + 1)(c1 + 4)
C2_PAPER = 7.2364  # eq. (16) as printed: the exact value with c1 rounded to 0.58
#: deflections below this (rad) are straight: no spirals are placed (every control point would collapse
#: onto the corner and u_d of eq. 11 would be 0/0)
GAMMA_STRAIGHT = 1e-9
#: deflections above pi minus this (rad) are U-turns, which no finite d of eq. (19) smooths
UTURN_MARGIN = 1e-9

C2Choice = Literal["exact", "paper"]


def _constants_of(c2v: float) -> tuple[float, float, float, float]:
    c3 = (C1 + 4.0) / (c2v + 6.0)  # eq. (17)
    c4 = (C1 + 4.0) ** 2 / (54.0 * c3)  # eq. (18)
    return C1, c2v, c3, c4


_NAMED = {"exact": _constants_of(C2_EXACT), "paper": _constants_of(C2_PAPER)}


def constants(c2: C2Choice | float = "exact") -> tuple[float, float, float, float]:
    """(c1, c2, c3, c4) of eqs. (15)-(18): c2 "exact" = (c1 + 1)(c1 + 4) (the default), "paper" = the
    printed 7.2364, or a number."""
    if isinstance(c2, str) and c2 in _NAMED:
        return _NAMED[c2]
    if isinstance(c2, (int, float)) and not isinstance(c2, bool):
        return _constants_of(float(c2))
    raise ValueError(f"c2 must be 'exact', 'paper' or a number, got {c2!r}")


# -- the corner, eqs. (1)-(14), (19), (20) -----------------------------------------------------------------
def corner_frame(w1, w2, w3) -> tuple[float, float, float, float]:
    """The corner at w2 of w1-w2-w3 (points (x, y), m): deflection gamma (rad, [0, pi]), the cross product
    u1 x u2, and the directions phi1, phi2 (rad) of u1 and u2 (eqs. 9, 10).

    gamma is eq. (20), the angle between W2 - W1 and W3 - W2, computed as atan2(|u1 x u2|, -u1 . u2) rather
    than with the printed arccos, which loses every digit near 0 and pi. Raises ``SmoothingError`` for a
    leg of length 0."""
    x1, y1 = float(w1[0]), float(w1[1])
    x2, y2 = float(w2[0]), float(w2[1])
    x3, y3 = float(w3[0]), float(w3[1])
    l1 = math.hypot(x1 - x2, y1 - y2)
    l2 = math.hypot(x3 - x2, y3 - y2)
    if l1 <= 0.0 or l2 <= 0.0:
        raise SmoothingError("corner legs must have length > 0 m")
    u1x, u1y = (x1 - x2) / l1, (y1 - y2) / l1  # eq. (9)
    u2x, u2y = (x3 - x2) / l2, (y3 - y2) / l2  # eq. (10)
    cross = u1x * u2y - u1y * u2x
    gamma = math.atan2(abs(cross), -(u1x * u2x + u1y * u2y))  # eq. (20)
    return gamma, cross, math.atan2(u1y, u1x), math.atan2(u2y, u2x)


def deflection(w1, w2, w3) -> float:
    """Deflection gamma (rad, in [0, pi]) at corner w2 of w1-w2-w3 (eq. 20, by ``corner_frame``)."""
    return corner_frame(w1, w2, w3)[0]


def min_corner_d(gamma, kappa_max, c4: float):
    """Eq. (19): the least distance d (m) from the corner to B0 and E0 that keeps the peak curvature at
    kappa_max (1/m): d = c4 tan(gamma/2) / (kappa_max cos(gamma/2)). gamma (rad) < pi: a float, or a numpy
    array (then d is one too). Unchecked: ``corner_d`` is the checked form."""
    half = 0.5 * gamma
    tan, cos = (math.tan, math.cos) if isinstance(half, float) else (np.tan, np.cos)
    return c4 * tan(half) / (kappa_max * cos(half))


def check_kappa(kappa_max) -> float:
    """``kappa_max`` as a float > 0 (1/m); ``SmoothingError`` otherwise."""
    if isinstance(kappa_max, bool) or not isinstance(kappa_max, (int, float, np.floating, np.integer)):
        raise SmoothingError(f"kappa_max must be a number (1/m), got {kappa_max!r}")
    k = float(kappa_max)
    if not (math.isfinite(k) and k > 0.0):
        raise SmoothingError(f"kappa_max must be finite and > 0 (1/m), got {kappa_max!r}")
    return k


def corner_d(gamma: float, kappa_max: float, c2: C2Choice | float = "exact") -> float:
    """Eq. (19), checked: the least d (m) for deflection gamma (rad, in [0, pi]) at kappa_max (1/m > 0);
    infinite for gamma > pi - ``UTURN_MARGIN`` (a U-turn). ``SmoothingError`` for other input."""
    kappa_max = check_kappa(kappa_max)
    if not (isinstance(gamma, (int, float, np.floating)) and 0.0 <= gamma <= math.pi):
        raise SmoothingError(f"gamma must be a deflection in [0, pi] rad, got {gamma!r}")
    if gamma > math.pi - UTURN_MARGIN:
        return math.inf
    return min_corner_d(float(gamma), kappa_max, constants(c2)[3])


def spiral_points(gamma: float, sigma: float, d: float, c1: float, c3: float) -> tuple[float, ...]:
    """Eqs. (1)-(14): the control points of a corner's two spirals in their own frames, as 16 floats, B0..B3
    then E0..E3, (x, y) each (m).

    Frames: origin at the corner W2, x axis along u1 for B and along u2 for E; sigma = the sign of u1 x u2.
    In these frames B0, B1, B2 (E0, E1, E2) lie exactly on the x axis and u_d (eq. 11) is (-cos(gamma/2),
    sigma sin(gamma/2)) for B and (cos(gamma/2), sigma sin(gamma/2)) for E, so the curvature keeps full
    relative precision for tiny deflections. Two printed forms are corrected: eq. (14) takes the factor
    cos(gamma/2) (printed without it the spirals miss each other), and eq. (8) is E3 = E2 - k u_d (printed
    with +). With them B3 = E3, on the bisector."""
    g = c1 * c3 * d  # eq. (12)
    h = c3 * d  # eq. (13)
    k = 6.0 * c3 * math.cos(0.5 * gamma) * d / (c1 + 4.0)  # eq. (14), with cos(gamma/2)
    r = d - g - h  # |B2 - W2| = |E2 - W2|
    ch, sh = math.cos(0.5 * gamma), math.sin(0.5 * gamma)
    return (d, 0.0,  # eq. (1)
            d - g, 0.0,  # eq. (2)
            r, 0.0,  # eq. (3)
            r - k * ch, sigma * k * sh,  # eq. (4): B2 + k u_d
            d, 0.0,  # eq. (5)
            d - g, 0.0,  # eq. (6)
            r, 0.0,  # eq. (7)
            r - k * ch, -sigma * k * sh)  # eq. (8): E2 - k u_d


def peak_curvature(gamma: float, d: float, c2: C2Choice | float = "exact") -> float:
    """Peak curvature (1/m) of a corner of deflection gamma (rad) smoothed with distance d (m), reached at the
    joint B3: c4 sin(gamma/2) / (d cos^2(gamma/2)), eq. (19) solved for kappa_max."""
    c4 = constants(c2)[3]
    half = 0.5 * gamma
    return c4 * math.sin(half) / (d * math.cos(half) ** 2)


def gamma_max(leg_length: float, kappa_max: float, c2: C2Choice | float = "exact") -> float:
    """The largest deflection (rad) a leg of length L (m) can hold at one end with the other end straight:
    the gamma whose eq. (19) d equals L, 2 arcsin((sqrt(1 + 4 q^2) - 1) / (2 q)), q = L kappa_max / c4."""
    c4 = constants(c2)[3]
    q = leg_length * kappa_max / c4
    if q <= 0:
        return 0.0
    return 2.0 * math.asin((math.sqrt(1.0 + 4.0 * q * q) - 1.0) / (2.0 * q))


def corner_cut(gamma: float, kappa_max: float, c2: C2Choice | float = "exact", d: float | None = None) -> float:
    """The exact distance (m) from the corner point to its G2CBS curve: |B3 - W2|, the joint B3 on the
    bisector being the curve's point nearest the corner. d (m) defaults to eq. (19)'s least d; 0 for a
    straight corner (gamma < ``GAMMA_STRAIGHT``). About 0.5089 tan^2(gamma/2) / kappa_max with that d,
    more than a circular fillet's (sec(gamma/2) - 1) / kappa_max. ``SmoothingError`` for a U-turn or bad
    input."""
    kappa_max = check_kappa(kappa_max)
    if not (isinstance(gamma, (int, float, np.floating)) and 0.0 <= gamma <= math.pi):
        raise SmoothingError(f"gamma must be a deflection in [0, pi] rad, got {gamma!r}")
    if gamma < GAMMA_STRAIGHT:
        return 0.0
    if gamma > math.pi - UTURN_MARGIN:
        raise SmoothingError(f"gamma = {gamma!r} rad is a U-turn: no finite d smooths it")
    if d is None:
        d = corner_d(gamma, kappa_max, c2)
    elif not (isinstance(d, (int, float, np.floating)) and math.isfinite(d) and d > 0.0):
        raise SmoothingError(f"d must be a finite distance > 0 m, got {d!r}")
    c1, _, c3, _ = constants(c2)
    b3x, b3y = spiral_points(float(gamma), 1.0, float(d), c1, c3)[6:8]
    return math.hypot(b3x, b3y)


# -- the printed avoidance strategy, eqs. (21)-(33) ----------------------------------------------------------
def gamma_m(d_p: float, half_leg: float) -> float:
    """Eq. (21): gamma_m = arctan(2 d_p / |Pm - W|) (rad), d_p (m) the lateral distance to the tangent
    point, |Pm - W| (m) the distance from the leg's waypoint to the midpoint Pm of it and the contact
    point."""
    return math.atan(2.0 * d_p / half_leg)


def d_half_pi(kappa_max: float, c4: float) -> float:
    """Eq. (22): d_pi/2 = c4 sqrt(2) / kappa_max (m), eq. (19) at gamma = pi/2."""
    return c4 * math.sqrt(2.0) / kappa_max


def a_eq27(half_chord: float, dm: float) -> float:
    """Eqs. (27)-(28): a = min(|Pc2 - Pc1| / 2, dm) (m)."""
    return min(half_chord, dm)


def leg_direction(Wi: np.ndarray, Wf: np.ndarray) -> np.ndarray:
    """Eq. (29): u = (W_f - W_i) / |W_f - W_i|, the unit direction of the crossed leg."""
    return (Wf - Wi) / math.hypot(*(Wf - Wi))


def printed_waypoints(Wi: np.ndarray, Wf: np.ndarray, Pc1: np.ndarray, Pc2: np.ndarray, Pt: np.ndarray,
                      u: np.ndarray, d_pi2: float, a_i: float, a_f: float) -> tuple[np.ndarray, ...]:
    """Eqs. (23)-(26) exactly as printed: the intermediate waypoints W0..W3 (m). Kept literal, with what
    docs/errata.md shows wrong: (23)'s first term is negative whenever d_pi/2 + a_i is shorter than the
    half chord, putting W0 past Pc1 inside the circle; (25) uses a_i where symmetry suggests a_f; (26)
    subtracts, putting W3 on the circle's side of Pc2."""
    half_chord = math.hypot(*(Pc2 - Pc1)) / 2.0
    W0 = Pc1 - min(d_pi2 + a_i - half_chord, math.hypot(*(Pc1 - Wi)) / 2.0) * u  # eq. (23)
    W1 = Pt - a_i * u  # eq. (24)
    W2 = Pt + a_i * u  # eq. (25), with a_i as printed
    W3 = Pc2 - min(d_pi2 + a_f - half_chord, math.hypot(*(Wf - Pc2)) / 2.0) * u  # eq. (26), minus as printed
    return W0, W1, W2, W3


def angle_between(a, b) -> float:
    """The angle (rad, [0, pi]) between vectors a and b, as atan2(|a x b|, a . b) (the printed arccos of
    eqs. 20, 30 and 32 loses every digit near 0 and pi)."""
    return math.atan2(abs(a[0] * b[1] - a[1] * b[0]), a[0] * b[0] + a[1] * b[1])


def eta_eq30(Wh: np.ndarray, Wi: np.ndarray, Wf: np.ndarray, form: str = "printed") -> float:
    """Eq. (30): eta (rad). ``form="printed"``: the angle between W_h - W_i and W_f - W_i, as printed (the
    interior angle at W_i, pi on a straight route); ``"deflection"``: the angle between W_i - W_h and
    W_f - W_i, the deflection eq. (19) expects."""
    if form == "printed":
        return angle_between(Wh - Wi, Wf - Wi)
    return angle_between(Wi - Wh, Wf - Wi)


def alpha_eq32(last: np.ndarray, Wf: np.ndarray, Wg: np.ndarray) -> float:
    """Eq. (32): alpha (rad), the angle between W_f - W_3 and W_g - W_f (``last`` = W3, or W2 once W3 is
    removed)."""
    return angle_between(Wf - last, Wg - Wf)


def check_31(W0: np.ndarray, Wi: np.ndarray, dm_i: float, d_eta: float) -> bool:
    """Check (31): True (the printed strategy finds no path) when |W0 - W_i| < dm_i + d_eta (m)."""
    return math.hypot(*(W0 - Wi)) < dm_i + d_eta


def check_33(Wf: np.ndarray, last: np.ndarray, dm_f: float, d_alpha: float) -> bool:
    """Check (33): True when |W_f - W_3| < dm_f + d_alpha (m) (``last`` = W3, or W2 once W3 is removed)."""
    return math.hypot(*(Wf - last)) < dm_f + d_alpha
