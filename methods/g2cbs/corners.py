"""G2 continuous cubic Bézier spiral (G2CBS) corner smoothing (Yang & Sukkarieh 2010; seed eqs. 1-20).

Each corner W2 of a polyline W1-W2-W3 is replaced by two cubic Bézier spirals: B0..B3, from B0 on the
incoming leg to the joint B3, and E3..E0, from the joint back out to E0 on the outgoing leg. Curvature rises
monotonically from 0 at B0 to exactly ``kappa_max`` at the joint, so the path is G2 at every joint and its
peak curvature is ``kappa_max`` (errata notes, points 1-5).

Departures from the printed equations (``../shared/notes/g2cbs-errata.md``):

* eq. (14): ``k = 6 c3 cos(gamma/2) d / (c1 + 4)`` (the printed form lacks cos(gamma/2); the spirals would
  not meet);
* eq. (8): ``E3 = E2 - k u_d`` (printed with +);
* eq. (16): c2 = (c1 + 1)(c1 + 4) = 7.235143... exactly by default; ``c2="paper"`` selects the printed,
  rounded 7.2364, which leaves a joint gap of about 1.9e-4 d cos(gamma/2);
* eq. (20): gamma is computed as atan2(|cross|, dot), not arccos, so it is accurate near 0 and pi.

Precision: each spiral is built in its own frame (origin at the corner, x axis along its leg), where
B0, B1, B2 are exactly collinear and the joint's offset comes from sin(gamma/2) directly, so curvature keeps
full relative precision however small the deflection; deflections below 1e-9 rad are treated as straight.

Units: metres, radians, 1/m.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from .geometry import CubicBezier, Line, Path
from .geometry.pieces import frozen

__all__ = [
    "C1", "C2_EXACT", "C2_PAPER", "GAMMA_STRAIGHT", "Corner", "SmoothingError", "LegTooShortError",
    "UTurnError", "constants", "corner_d", "corner_spirals", "deflection", "gamma_max", "peak_curvature",
    "smooth", "smooth_corners", "corner_pieces", "path_from_corners",
]

C1 = 2.0 * (math.sqrt(6.0) - 1.0) / 5.0  # eq. (15)
C2_EXACT = (C1 + 1.0) * (C1 + 4.0)  # eq. (16), exact value (errata 3)
C2_PAPER = 7.2364  # eq. (16) as printed
#: deflections below this (rad) are treated as straight: no spirals are placed (errata 7)
GAMMA_STRAIGHT = 1e-9
#: deflections above pi minus this (rad) are U-turns, which no finite d can smooth (errata 7)
UTURN_MARGIN = 1e-9

C2Choice = Literal["exact", "paper"]


class SmoothingError(ValueError):
    """A polyline cannot be smoothed by G2CBS at the requested curvature."""


class LegTooShortError(SmoothingError):
    """A leg cannot hold the spirals of its two corners: d_i + d_{i+1} > |W_i W_{i+1}|."""

    def __init__(self, leg: int, needed: float, length: float):
        self.leg, self.needed, self.length = leg, needed, length
        super().__init__(f"leg {leg} ({length:.6g} m) cannot hold its corners' spirals ({needed:.6g} m needed)")


class UTurnError(SmoothingError):
    """A corner turns back on itself (deflection = pi): no finite d smooths it."""


def constants(c2: C2Choice | float = "exact") -> tuple[float, float, float, float]:
    """(c1, c2, c3, c4) of eqs. (15)-(18)."""
    if c2 == "exact":
        c2v = C2_EXACT
    elif c2 == "paper":
        c2v = C2_PAPER
    elif isinstance(c2, (int, float)) and not isinstance(c2, bool):
        c2v = float(c2)
    else:
        raise ValueError(f"c2 must be 'exact', 'paper' or a number, got {c2!r}")
    c3 = (C1 + 4.0) / (c2v + 6.0)  # eq. (17)
    c4 = (C1 + 4.0) ** 2 / (54.0 * c3)  # eq. (18)
    return C1, c2v, c3, c4


_CONST = {"exact": constants("exact"), "paper": constants("paper")}


def _const(c2) -> tuple[float, float, float, float]:
    return _CONST[c2] if isinstance(c2, str) and c2 in _CONST else constants(c2)


def _check_kappa(kappa_max) -> float:
    if isinstance(kappa_max, bool) or not isinstance(kappa_max, (int, float, np.floating, np.integer)):
        raise SmoothingError(f"kappa_max must be a number (1/m), got {kappa_max!r}")
    k = float(kappa_max)
    if not (math.isfinite(k) and k > 0.0):
        raise SmoothingError(f"kappa_max must be finite and > 0 (1/m), got {kappa_max!r}")
    return k


def _check_polyline(waypoints) -> np.ndarray:
    try:
        W = np.asarray(waypoints, dtype=float)
    except (TypeError, ValueError):
        raise SmoothingError(f"waypoints must be an (N, 2) array of numbers (m), got {waypoints!r}") from None
    if W.ndim != 2 or W.shape[1] != 2 or W.shape[0] < 2:
        raise SmoothingError(f"waypoints must be an (N, 2) array with N >= 2 (m), got shape {W.shape}")
    if not np.all(np.isfinite(W)):
        raise SmoothingError("waypoints must be finite")
    return W


def _check_point(p, what: str) -> None:
    if len(p) != 2 or not (math.isfinite(float(p[0])) and math.isfinite(float(p[1]))):
        raise SmoothingError(f"{what} must be a finite point (x, y) in metres, got {p!r}")


def deflection(w1, w2, w3) -> float:
    """Deflection angle gamma (rad, in [0, pi]) at corner w2 (eq. 20, computed with atan2)."""
    return _gamma(w1, w2, w3)[0]


def corner_d(gamma: float, kappa_max: float, c2: C2Choice | float = "exact") -> float:
    """Eq. (19): the minimum distance d (m) from the corner to B0 and E0 for deflection gamma (rad) and
    maximum curvature kappa_max (1/m). Infinite for gamma >= pi - 1e-9 (a U-turn)."""
    kappa_max = _check_kappa(kappa_max)
    if not (isinstance(gamma, (int, float, np.floating)) and 0.0 <= gamma <= math.pi):
        raise SmoothingError(f"gamma must be a deflection in [0, pi] rad, got {gamma!r}")
    if gamma > math.pi - UTURN_MARGIN:
        return math.inf
    return _eq19(gamma, kappa_max, _const(c2)[3])


def _eq19(gamma: float, kappa_max: float, c4: float) -> float:
    """Eq. (19) on checked floats: d = c4 tan(gamma/2) / (kappa_max cos(gamma/2)) (m), gamma < pi (rad),
    kappa_max > 0 (1/m). The one home of the formula for every caller."""
    half = 0.5 * gamma
    return c4 * math.tan(half) / (kappa_max * math.cos(half))


def peak_curvature(gamma: float, d: float, c2: C2Choice | float = "exact") -> float:
    """Peak curvature (1/m) of a corner of deflection gamma smoothed with distance d (errata 8):
    c4 sin(gamma/2) / (d cos^2(gamma/2))."""
    c4 = _const(c2)[3]
    half = 0.5 * gamma
    return c4 * math.sin(half) / (d * math.cos(half) ** 2)


def gamma_max(leg_length: float, kappa_max: float, c2: C2Choice | float = "exact") -> float:
    """The largest deflection (rad) a leg of length L (m) can take at one end (errata 7):
    2 arcsin((sqrt(1 + 4 q^2) - 1) / (2 q)), q = L kappa_max / c4."""
    c4 = _const(c2)[3]
    q = leg_length * kappa_max / c4
    if q <= 0:
        return 0.0
    return 2.0 * math.asin((math.sqrt(1.0 + 4.0 * q * q) - 1.0) / (2.0 * q))


def _gamma(w1, w2, w3) -> tuple[float, float, float, float]:
    """Deflection at w2 (eq. 20, via atan2 of the unit legs).

    Returns gamma (rad), the cross product u1 x u2, and the angles of u1 and u2 (rad). Every caller uses
    this one computation, so d (eq. 19) and the spirals always see the same gamma to the last bit.
    """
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
    gamma = math.atan2(abs(cross), -(u1x * u2x + u1y * u2y))
    return gamma, cross, math.atan2(u1y, u1x), math.atan2(u2y, u2x)


def _corner_frame(w1, w2, w3, kappa_max: float, c2, d: float | None):
    """Deflection, turn sign, d and the two frame angles of corner w2 (shared by the public builders)."""
    gamma, cross, phi1, phi2 = _gamma(w1, w2, w3)
    if gamma < GAMMA_STRAIGHT:
        raise SmoothingError(f"corner is straight (gamma = {gamma:.3g} rad): nothing to smooth")
    if gamma > math.pi - UTURN_MARGIN:
        raise UTurnError(f"corner is a U-turn (gamma = {gamma:.12g} rad): no finite d smooths it")
    if d is None:
        d = corner_d(gamma, kappa_max, c2)
    sigma = 1.0 if cross >= 0.0 else -1.0
    return gamma, sigma, float(d), phi1, phi2


def corner_spirals(w1, w2, w3, kappa_max: float, c2: C2Choice | float = "exact",
                   d: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Control points of the two spirals smoothing corner ``w2`` of the polyline w1-w2-w3 (eqs. 1-20).

    Returns ``(B, E)``, two (4, 2) arrays: B0..B3 (the first spiral, from the incoming leg to the joint)
    and E0..E3 (the second, traversed from E3 at the joint back to E0 on the outgoing leg). ``d`` (m)
    overrides eq. (19) (it must be at least eq. (19)'s value for the peak to stay <= kappa_max).
    Raises ``SmoothingError`` for a straight corner (gamma < 1e-9, nothing to smooth), a U-turn, or bad
    input (non-finite points, kappa_max <= 0, d not > 0). A d below eq. (19)'s value is allowed (e.g. for
    unit shapes) and gives a peak curvature above kappa_max, ``peak_curvature(gamma, d)``.
    """
    kappa_max = _check_kappa(kappa_max)
    for p, what in ((w1, "w1"), (w2, "w2"), (w3, "w3")):
        _check_point(p, what)
    if d is not None and not (isinstance(d, (int, float, np.floating)) and math.isfinite(d) and d > 0.0):
        raise SmoothingError(f"d must be a finite distance > 0 m, got {d!r}")
    c1, _, c3, _ = _const(c2)
    gamma, sigma, d, phi1, phi2 = _corner_frame(w1, w2, w3, kappa_max, c2, d)
    Bl, El = _spiral_local(gamma, sigma, d, c1, c3)
    o = (float(w2[0]), float(w2[1]))
    return _to_world(Bl, o, phi1), _to_world(El, o, phi2)


def _to_world(local: np.ndarray, origin, phi: float) -> np.ndarray:
    c, s = math.cos(phi), math.sin(phi)
    return np.column_stack([origin[0] + c * local[:, 0] - s * local[:, 1],
                            origin[1] + s * local[:, 0] + c * local[:, 1]])


def _spiral_floats(gamma: float, sigma: float, d: float, c1: float, c3: float) -> tuple[float, ...]:
    """Eqs. (1)-(8) in the spirals' own frames, as 16 floats: B0..B3 then E0..E3, (x, y) each.

    Origin at the corner W2, x axis along u1 for B and along u2 for E, sigma = sign of u1 x u2. In these
    frames B0, B1, B2 (E0, E1, E2) lie exactly on the x axis and u_d (eq. 11) is (-cos(gamma/2),
    sigma sin(gamma/2)) for B and (cos(gamma/2), sigma sin(gamma/2)) for E, so the curvature keeps full
    relative precision even for tiny deflections."""
    g = c1 * c3 * d  # eq. (12)
    h = c3 * d  # eq. (13)
    k = 6.0 * c3 * math.cos(0.5 * gamma) * d / (c1 + 4.0)  # eq. (14), with cos(gamma/2) (errata 1)
    r = d - g - h  # |B2 - W2| = |E2 - W2|
    ch, sh = math.cos(0.5 * gamma), math.sin(0.5 * gamma)
    return (d, 0.0,  # eq. (1)
            d - g, 0.0,  # eq. (2)
            r, 0.0,  # eq. (3)
            r - k * ch, sigma * k * sh,  # eq. (4): B2 + k u_d
            d, 0.0,  # eq. (5)
            d - g, 0.0,  # eq. (6)
            r, 0.0,  # eq. (7)
            r - k * ch, -sigma * k * sh)  # eq. (8): E2 - k u_d (errata 2)


def _spiral_local(gamma: float, sigma: float, d: float, c1: float, c3: float) -> tuple[np.ndarray, np.ndarray]:
    """``_spiral_floats`` as two (4, 2) arrays (B, E)."""
    B, E = np.array(_spiral_floats(gamma, sigma, d, c1, c3)).reshape(2, 4, 2)
    return B, E


class Corner:
    """One smoothed corner: waypoint index, the corner point W (m), deflection gamma (rad), d (m), and the
    spirals' control points in their own frames (``B_local`` at angle ``phi1`` = direction of u1,
    ``E_local`` at ``phi2`` = direction of u2); world control points as ``B``, ``E``.

    ``Corner(index, W, gamma, d, phi1, phi2, B_local, E_local)``. Planners build many corners and draw
    few: ``_smooth_corners`` keeps W and the control points as floats (``Wxy``, ``local_floats``) and the
    arrays are built on first use, read-only (the floats are the one source of the corner)."""

    __slots__ = ("index", "gamma", "d", "phi1", "phi2", "Wxy", "local_floats", "_W", "_BE")

    def __init__(self, index: int, W, gamma: float, d: float, phi1: float, phi2: float, B_local, E_local):
        self.index, self.gamma, self.d, self.phi1, self.phi2 = index, gamma, d, phi1, phi2
        Wa = np.asarray(W, dtype=float)
        self.Wxy = (float(Wa[0]), float(Wa[1]))
        Bl, El = np.asarray(B_local, dtype=float), np.asarray(E_local, dtype=float)
        self.local_floats = tuple(np.concatenate([Bl.ravel(), El.ravel()]).tolist())
        self._W = self._BE = None  # arrays are built from the floats, the one source, on first use

    @classmethod
    def _of(cls, index: int, wx: float, wy: float, gamma: float, d: float, phi1: float, phi2: float,
            local_floats: tuple[float, ...]) -> Corner:
        self = cls.__new__(cls)
        self.index, self.gamma, self.d, self.phi1, self.phi2 = index, gamma, d, phi1, phi2
        self.Wxy, self.local_floats, self._W, self._BE = (wx, wy), local_floats, None, None
        return self

    def __repr__(self) -> str:
        return (f"Corner(index={self.index}, W={list(self.Wxy)}, gamma={self.gamma!r}, d={self.d!r}, "
                f"phi1={self.phi1!r}, phi2={self.phi2!r})")

    def __reduce__(self):
        return (Corner, (self.index, self.W, self.gamma, self.d, self.phi1, self.phi2, self.B_local, self.E_local))

    @property
    def W(self) -> np.ndarray:
        """The corner point (2,) (m)."""
        if self._W is None:
            (self._W,) = frozen(self.Wxy)
        return self._W

    def _arrays(self) -> tuple[np.ndarray, np.ndarray]:
        if self._BE is None:
            (BE,) = frozen(np.reshape(self.local_floats, (2, 4, 2)))
            self._BE = (BE[0], BE[1])
        return self._BE

    @property
    def B_local(self) -> np.ndarray:
        """B0..B3 (4, 2) in the frame at W with x along u1 (m)."""
        return self._arrays()[0]

    @property
    def E_local(self) -> np.ndarray:
        """E0..E3 (4, 2) in the frame at W with x along u2 (m)."""
        return self._arrays()[1]

    @property
    def B(self) -> np.ndarray:
        return _to_world(self.B_local, self.W, self.phi1)

    @property
    def E(self) -> np.ndarray:
        return _to_world(self.E_local, self.W, self.phi2)


def _frames(W: np.ndarray) -> list[tuple[float, float, float, float]]:
    Wl = W.tolist()  # plain floats: the same values, without per-element numpy scalar conversions
    return [_gamma(Wl[i], Wl[i + 1], Wl[i + 2]) for i in range(len(Wl) - 2)]


def corner_distances(waypoints, kappa_max: float, c2: C2Choice | float = "exact",
                     d_policy: Literal["min", "max-fit"] = "min") -> tuple[np.ndarray, np.ndarray]:
    """Deflection gamma (rad) and d (m) at each interior waypoint; d = 0 at straight corners.

    ``d_policy="min"`` is eq. (19). ``"max-fit"`` gives each corner the largest d its legs allow: each
    leg is shared between its two corners in proportion to their minimum d (an end leg belongs wholly to
    its one corner), which lowers the peak curvature to c4 sin(gamma/2) / (d cos^2(gamma/2)) and its rate.
    Raises ``UTurnError`` for a U-turn; does not check the legs (``smooth_corners`` does).
    """
    W = _check_polyline(waypoints)
    kappa_max = _check_kappa(kappa_max)
    gam = np.array([f[0] for f in _frames(W)]) if len(W) > 2 else np.zeros(0)
    return _distances(W, gam, kappa_max, c2, d_policy)


def _distances(W: np.ndarray, gam: np.ndarray, kappa_max: float, c2, d_policy: str) -> tuple[np.ndarray, np.ndarray]:
    dmin = np.zeros_like(gam)
    for i, g in enumerate(gam.tolist()):
        if g > math.pi - UTURN_MARGIN:
            raise UTurnError(f"waypoint {i + 1} is a U-turn (gamma = {g:.12g} rad): no finite d smooths it")
        if g >= GAMMA_STRAIGHT:
            dmin[i] = corner_d(float(g), kappa_max, c2)
    if d_policy == "min" or len(gam) == 0:
        return gam, dmin
    if d_policy != "max-fit":
        raise ValueError(f"d_policy must be 'min' or 'max-fit', got {d_policy!r}")
    legs = np.hypot(*np.diff(W, axis=0).T)
    n = len(gam)
    d = dmin.copy()
    for i in range(n):
        if dmin[i] == 0.0:
            continue
        # leg i precedes corner i, leg i + 1 follows it
        shares = []
        for leg, other in ((i, i - 1), (i + 1, i + 1)):
            if 0 <= other < n and dmin[other] > 0.0:
                shares.append(legs[leg] * dmin[i] / (dmin[i] + dmin[other]))
            else:
                shares.append(legs[leg])
        d[i] = max(dmin[i], min(shares))
    return gam, d


def smooth_corners(waypoints, kappa_max: float, c2: C2Choice | float = "exact",
                   d_policy: Literal["min", "max-fit"] = "min", rtol: float = 1e-9) -> list[Corner]:
    """The G2CBS corners of a polyline, after checking that every leg holds its corners (errata 7):
    d_i + d_{i+1} <= |W_i W_{i+1}| (and d <= the first and last legs), to relative tolerance ``rtol``.

    Raises ``LegTooShortError`` or ``UTurnError`` (or ``SmoothingError`` for bad input: non-finite or
    badly shaped waypoints, kappa_max not > 0). Straight corners (gamma < 1e-9) are skipped.
    """
    return _smooth_corners(_check_polyline(waypoints), _check_kappa(kappa_max), c2, d_policy, rtol)


def _smooth_corners(W: np.ndarray, kappa_max: float, c2, d_policy: str = "min", rtol: float = 1e-9,
                    Wl: list | None = None) -> list[Corner]:
    """``smooth_corners`` on inputs already checked (W a finite (N, 2) float array, kappa_max a float > 0):
    planners that build their own polylines call this on every candidate (``Wl``: ``W.tolist()`` when the
    caller has it)."""
    if Wl is None:
        Wl = W.tolist()  # plain floats: a few corners, scalar arithmetic
    frames = [_gamma(Wl[i], Wl[i + 1], Wl[i + 2]) for i in range(len(Wl) - 2)]
    if d_policy == "min":  # eq. (19) per corner
        c4 = _const(c2)[3]
        dl = [0.0]
        for i, f in enumerate(frames):
            g = f[0]
            if g > math.pi - UTURN_MARGIN:
                raise UTurnError(f"waypoint {i + 1} is a U-turn (gamma = {g:.12g} rad): no finite d smooths it")
            dl.append(_eq19(g, kappa_max, c4) if g >= GAMMA_STRAIGHT else 0.0)
        dl.append(0.0)
    else:
        _, d = _distances(W, np.array([f[0] for f in frames]), kappa_max, c2, d_policy)
        dl = [0.0, *d.tolist(), 0.0]
    for j in range(len(Wl) - 1):
        leg = math.hypot(Wl[j + 1][0] - Wl[j][0], Wl[j + 1][1] - Wl[j][1])
        need = dl[j] + dl[j + 1]
        if leg <= 0.0 or need > leg * (1.0 + rtol):
            raise LegTooShortError(j, need, leg)
    c1, _, c3, _ = _const(c2)
    out = []
    for i, (gamma, cross, phi1, phi2) in enumerate(frames):
        if gamma < GAMMA_STRAIGHT:
            continue
        di = dl[i + 1]
        wx, wy = Wl[i + 1]
        out.append(Corner._of(i + 1, wx, wy, gamma, di, phi1, phi2,
                              _spiral_floats(gamma, 1.0 if cross >= 0.0 else -1.0, di, c1, c3)))
    return out


def corner_pieces(corner: Corner) -> tuple[CubicBezier, CubicBezier]:
    """The two spirals of a corner as path pieces, in travel order (B0->B3, then E3->E0)."""
    return (CubicBezier._trusted(corner.B_local, corner.W, corner.phi1),
            CubicBezier._trusted(corner.E_local[::-1].copy(), corner.W, corner.phi2))


def smooth(waypoints, kappa_max: float, c2: C2Choice | float = "exact",
           d_policy: Literal["min", "max-fit"] = "min") -> Path:
    """The G2CBS-smoothed path through a polyline (m): lines along the legs, two spirals per corner.

    The path starts at the first waypoint and ends at the last with the legs' headings. Raises
    ``LegTooShortError`` / ``UTurnError`` (both ``SmoothingError``) when the polyline cannot be smoothed.
    """
    W = np.asarray(waypoints, dtype=float)
    return path_from_corners(W, smooth_corners(W, kappa_max, c2, d_policy))


def path_from_corners(waypoints, corners: list[Corner]) -> Path:
    """The path through a polyline (m) given its smoothed corners (from ``smooth_corners``).

    Straight parts run along the legs' exact unit directions (the same floats the spirals' frames use), so
    a connecting line that is very short (a leg exactly holding its two corners) adds no heading jump.
    """
    W = np.asarray(waypoints, dtype=float)
    scale = max(float(np.max(np.abs(W))), 1.0)
    eps = 1e-12 * scale
    pieces: list = []
    cx, cy = float(W[0][0]), float(W[0][1])
    for c in corners + [None]:
        if c is not None:
            # B0 = W + d (cos phi1, sin phi1): the same floats as the first spiral's P0
            tx, ty = c.Wxy[0] + c.d * math.cos(c.phi1), c.Wxy[1] + c.d * math.sin(c.phi1)
            j = c.index - 1  # the leg into the corner
        else:
            tx, ty = float(W[-1][0]), float(W[-1][1])
            j = len(W) - 2
        dx, dy = float(W[j + 1][0]) - float(W[j][0]), float(W[j + 1][1]) - float(W[j][1])
        length = math.hypot(dx, dy)
        ux, uy = dx / length, dy / length
        ax, ay = tx - cx, ty - cy
        run = math.hypot(ax, ay)
        # a leg holding its corners only to the tolerance of smooth_corners leaves no line (or a tiny
        # overlap, ax u < 0): the spirals then meet directly
        if run > eps and ax * ux + ay * uy > 0.0:
            pieces.append(Line._trusted(cx, cy, run, ux, uy))
        if c is not None:
            pieces += corner_pieces(c)
            # E0 = W + d (cos phi2, sin phi2): where the second spiral ends
            cx, cy = c.Wxy[0] + c.d * math.cos(c.phi2), c.Wxy[1] + c.d * math.sin(c.phi2)
    return Path(pieces)
