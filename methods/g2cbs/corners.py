"""G2 continuous cubic Bézier spiral (G2CBS) corner smoothing: the readable reference (eqs. 1-20).

Each corner W2 of a polyline W1-W2-W3 is replaced by two cubic Bézier spirals: B0..B3, from B0 on the
incoming leg to the joint B3, and E3..E0, from the joint back out to E0 on the outgoing leg. Curvature rises
monotonically from 0 at B0 to exactly ``kappa_max`` at the joint, so the path is G2 at every joint and its
peak curvature is ``kappa_max``. The formulas (with the printed errors of eqs. 8, 14 and 16 corrected) are
``methods.g2cbs.equations``; docs/errata.md lists the departures from the printed text.

Precision: each spiral is built in its own frame (origin at the corner, x axis along its leg), where
B0, B1, B2 are exactly collinear and the joint's offset comes from sin(gamma/2) directly, so curvature keeps
full relative precision however small the deflection; deflections below ``GAMMA_STRAIGHT`` are straight.

Planners that smooth many candidate polylines use ``methods.g2cbs.engine``, the same construction on plain
floats without the checks (tests/test_g2cbs.py checks the two agree).

Units: metres, radians, 1/m.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from ..geometry import CubicBezier, Path, frozen, unchecked
from .equations import (
    GAMMA_STRAIGHT,
    UTURN_MARGIN,
    C2Choice,
    check_kappa,
    constants,
    corner_d,
    corner_frame,
    min_corner_d,
    spiral_points,
)
from .errors import LegTooShortError, SmoothingError, UTurnError

__all__ = ["Corner", "check_polyline", "corner_distances", "corner_pieces", "corner_spirals", "first_short_leg",
           "path_from_corners", "smooth", "smooth_corners", "spiral_pieces", "uturn_message"]


def check_polyline(waypoints) -> np.ndarray:
    """``waypoints`` as a finite (N, 2) float array with N >= 2 (m); ``SmoothingError`` otherwise."""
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


def uturn_message(index: int, gamma: float) -> str:
    """The reason a waypoint's corner cannot be smoothed: it turns back on itself."""
    return f"waypoint {index} is a U-turn (gamma = {gamma:.12g} rad): no finite d smooths it"


def first_short_leg(Wl: list, dl: list[float], rtol: float) -> tuple[int, float, float] | None:
    """The first leg that cannot hold its corners, as (leg index, needed m, leg length m), or None: leg j of
    the polyline ``Wl`` (a list of (x, y) floats) must hold d_j + d_{j+1} <= |W_j W_{j+1}| (1 + rtol), ``dl``
    the d (m) at every waypoint (0 at the ends and at straight corners). The one check of erratum E7
    (docs/errata.md) that every G2CBS user makes."""
    for j in range(len(Wl) - 1):
        leg = math.hypot(Wl[j + 1][0] - Wl[j][0], Wl[j + 1][1] - Wl[j][1])
        need = dl[j] + dl[j + 1]
        if leg <= 0.0 or need > leg * (1.0 + rtol):
            return j, need, leg
    return None


def _to_world(local: np.ndarray, origin, phi: float) -> np.ndarray:
    c, s = math.cos(phi), math.sin(phi)
    return np.column_stack([origin[0] + c * local[:, 0] - s * local[:, 1],
                            origin[1] + s * local[:, 0] + c * local[:, 1]])


def _corner_local(w1, w2, w3, kappa_max: float, c2, d) -> tuple[np.ndarray, np.ndarray, tuple, float, float]:
    """The checks of ``corner_spirals`` and the spirals' control points in the corner's frames: (B, E) (4, 2)
    local to w2 along u1 and u2, the corner point and the legs' directions phi1, phi2 (rad)."""
    kappa_max = check_kappa(kappa_max)
    for p, what in ((w1, "w1"), (w2, "w2"), (w3, "w3")):
        _check_point(p, what)
    if d is not None and not (isinstance(d, (int, float, np.floating)) and math.isfinite(d) and d > 0.0):
        raise SmoothingError(f"d must be a finite distance > 0 m, got {d!r}")
    c1, _, c3, _ = constants(c2)
    gamma, cross, phi1, phi2 = corner_frame(w1, w2, w3)
    if gamma < GAMMA_STRAIGHT:
        raise SmoothingError(f"corner is straight (gamma = {gamma:.3g} rad): nothing to smooth")
    if gamma > math.pi - UTURN_MARGIN:
        raise UTurnError(f"corner is a U-turn (gamma = {gamma:.12g} rad): no finite d smooths it")
    if d is None:
        d = corner_d(gamma, kappa_max, c2)
    B, E = np.array(spiral_points(gamma, 1.0 if cross >= 0.0 else -1.0, float(d), c1, c3)).reshape(2, 4, 2)
    return B, E, (float(w2[0]), float(w2[1])), phi1, phi2


def corner_spirals(w1, w2, w3, kappa_max: float, c2: C2Choice | float = "exact",
                   d: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Control points of the two spirals smoothing corner ``w2`` of the polyline w1-w2-w3 (eqs. 1-20).

    Returns ``(B, E)``, two (4, 2) arrays (world frame, m): B0..B3 (the first spiral, from the incoming leg
    to the joint) and E0..E3 (the second, traversed from E3 at the joint back to E0 on the outgoing leg).

    World coordinates are rounded to the float spacing at the corner (1.2e-10 m at 1e6 m, 1.2e-7 m at 1e9
    m); a ``Bezier`` rebuilt from them inherits that rounding relative to the spiral's size, so a small
    spiral far out peaks above kappa_max (measured at 1e6 m, kappa_max 1 1/m: 7e-5 relative for a
    0.3-degree corner, tests/test_scale.py; sharper corners, larger spirals, less). For geometry
    (curvature, planning) use ``spiral_pieces``: the same spirals built in the corner's own frames, exact to
    round-off of their size whatever the position. These arrays are for drawing and inspection.
    ``d`` (m) overrides eq. (19); a d below eq. (19)'s value is allowed (e.g. for unit shapes) and gives a
    peak curvature above kappa_max, ``peak_curvature(gamma, d)``. Raises ``SmoothingError`` for a straight
    corner (gamma < ``GAMMA_STRAIGHT``, nothing to smooth), a U-turn, or bad input (non-finite points,
    kappa_max <= 0, d not > 0).
    """
    B, E, o, phi1, phi2 = _corner_local(w1, w2, w3, kappa_max, c2, d)
    return _to_world(B, o, phi1), _to_world(E, o, phi2)


def spiral_pieces(w1, w2, w3, kappa_max: float, c2: C2Choice | float = "exact",
                  d: float | None = None) -> tuple[CubicBezier, CubicBezier]:
    """The two spirals of ``corner_spirals`` as path pieces built in the corner's frames (control points
    local to w2 along each leg, ``equations.spiral_points``), in travel order (B0->B3, then E3->E0): their
    curvature is computed from the local points, so a corner far from the origin peaks at kappa_max to the
    round-off of the spiral's size (``corner_spirals`` explains why world control points do not). Same
    arguments and errors as ``corner_spirals``."""
    B, E, o, phi1, phi2 = _corner_local(w1, w2, w3, kappa_max, c2, d)
    return unchecked.bezier(B.copy(), np.array(o), phi1), unchecked.bezier(E[::-1].copy(), np.array(o), phi2)


class Corner:
    """One smoothed corner: waypoint ``index``, the corner point (``Wxy``, m), deflection ``gamma`` (rad),
    ``d`` (m), the directions ``phi1`` of u1 and ``phi2`` of u2 (rad), and ``local_floats``: the spirals'
    16 control-point coordinates in their own frames (``equations.spiral_points``: B0..B3 in the frame at
    W with x along u1, then E0..E3 with x along u2).

    The floats are the one source of the corner; the arrays ``W``, ``B_local``, ``E_local`` (read-only) and
    the world control points ``B``, ``E`` are built from them on first use (planners build many corners and
    draw few). ``Corner.from_arrays`` builds one from arrays."""

    __slots__ = ("index", "gamma", "d", "phi1", "phi2", "Wxy", "local_floats", "_W", "_BE")

    def __init__(self, index: int, wx: float, wy: float, gamma: float, d: float, phi1: float, phi2: float,
                 local_floats: tuple[float, ...]):
        self.index, self.gamma, self.d, self.phi1, self.phi2 = index, gamma, d, phi1, phi2
        self.Wxy, self.local_floats, self._W, self._BE = (wx, wy), local_floats, None, None

    @classmethod
    def from_arrays(cls, index: int, W, gamma: float, d: float, phi1: float, phi2: float, B_local,
                    E_local) -> Corner:
        """A corner from its point W (2,) and local control points B_local, E_local (4, 2) each (m)."""
        Wa = np.asarray(W, dtype=float)
        Bl, El = np.asarray(B_local, dtype=float), np.asarray(E_local, dtype=float)
        return cls(index, float(Wa[0]), float(Wa[1]), gamma, d, phi1, phi2,
                   tuple(np.concatenate([Bl.ravel(), El.ravel()]).tolist()))

    def __repr__(self) -> str:
        return (f"Corner(index={self.index}, W={list(self.Wxy)}, gamma={self.gamma!r}, d={self.d!r}, "
                f"phi1={self.phi1!r}, phi2={self.phi2!r})")

    def __reduce__(self):
        return (Corner, (self.index, *self.Wxy, self.gamma, self.d, self.phi1, self.phi2, self.local_floats))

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
        """B0..B3 (4, 2), world frame (m)."""
        return _to_world(self.B_local, self.W, self.phi1)

    @property
    def E(self) -> np.ndarray:
        """E0..E3 (4, 2), world frame (m)."""
        return _to_world(self.E_local, self.W, self.phi2)


def _frames(Wl: list) -> list[tuple[float, float, float, float]]:
    """``corner_frame`` at every interior waypoint of the polyline ``Wl`` (a list of (x, y) floats)."""
    return [corner_frame(Wl[i], Wl[i + 1], Wl[i + 2]) for i in range(len(Wl) - 2)]


def corner_distances(waypoints, kappa_max: float, c2: C2Choice | float = "exact",
                     d_policy: Literal["min", "max-fit"] = "min") -> tuple[np.ndarray, np.ndarray]:
    """Deflection gamma (rad) and d (m) at each interior waypoint; d = 0 at straight corners.

    ``d_policy="min"`` is eq. (19). ``"max-fit"`` gives each corner the largest d its legs allow: each
    leg is shared between its two corners in proportion to their minimum d (an end leg belongs wholly to
    its one corner), which lowers the peak curvature to c4 sin(gamma/2) / (d cos^2(gamma/2)) and its rate.
    Raises ``UTurnError`` for a U-turn; does not check the legs (``smooth_corners`` does).
    """
    W = check_polyline(waypoints)
    kappa_max = check_kappa(kappa_max)
    gam = np.array([f[0] for f in _frames(W.tolist())]) if len(W) > 2 else np.zeros(0)
    return gam, _distances(W, gam, kappa_max, c2, d_policy)


def _distances(W: np.ndarray, gam: np.ndarray, kappa_max: float, c2, d_policy: str) -> np.ndarray:
    """d (m) at each interior waypoint of W for its deflections ``gam`` (rad), by ``d_policy``."""
    if d_policy not in ("min", "max-fit"):
        raise ValueError(f"d_policy must be 'min' or 'max-fit', got {d_policy!r}")
    c4 = constants(c2)[3]
    dmin = np.zeros_like(gam)
    for i, g in enumerate(gam.tolist()):
        if g > math.pi - UTURN_MARGIN:
            raise UTurnError(uturn_message(i + 1, g), i + 1)
        if g >= GAMMA_STRAIGHT:
            dmin[i] = min_corner_d(g, kappa_max, c4)
    if d_policy == "min" or len(gam) == 0:
        return dmin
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
    return d


def smooth_corners(waypoints, kappa_max: float, c2: C2Choice | float = "exact",
                   d_policy: Literal["min", "max-fit"] = "min", rtol: float = 1e-9) -> list[Corner]:
    """The G2CBS corners of a polyline (m), after checking that every leg holds its corners (erratum E7 of
    docs/errata.md): d_i + d_{i+1} <= |W_i W_{i+1}| (and d <= the first and last legs), to relative tolerance
    ``rtol``.

    Raises ``LegTooShortError`` or ``UTurnError`` (or ``SmoothingError`` for bad input: non-finite or
    badly shaped waypoints, kappa_max not > 0). Straight corners (gamma < ``GAMMA_STRAIGHT``) are skipped.
    """
    W = check_polyline(waypoints)
    kappa_max = check_kappa(kappa_max)
    Wl = W.tolist()
    frames = _frames(Wl)
    d = _distances(W, np.array([f[0] for f in frames]), kappa_max, c2, d_policy)
    dl = [0.0, *d.tolist(), 0.0]
    short = first_short_leg(Wl, dl, rtol)
    if short is not None:
        raise LegTooShortError(*short)
    c1, _, c3, _ = constants(c2)
    corners = []
    for i, (gamma, cross, phi1, phi2) in enumerate(frames):
        if gamma >= GAMMA_STRAIGHT:
            local = spiral_points(gamma, 1.0 if cross >= 0.0 else -1.0, dl[i + 1], c1, c3)
            corners.append(Corner(i + 1, *Wl[i + 1], gamma, dl[i + 1], phi1, phi2, local))
    return corners


def corner_pieces(corner: Corner) -> tuple[CubicBezier, CubicBezier]:
    """The two spirals of a corner as path pieces, in travel order (B0->B3, then E3->E0)."""
    return (unchecked.bezier(corner.B_local, corner.W, corner.phi1),
            unchecked.bezier(corner.E_local[::-1].copy(), corner.W, corner.phi2))


def smooth(waypoints, kappa_max: float, c2: C2Choice | float = "exact",
           d_policy: Literal["min", "max-fit"] = "min") -> Path:
    """The G2CBS-smoothed path through a polyline (m): lines along the legs, two spirals per corner.

    The path starts at the first waypoint and ends at the last with the legs' headings. Raises
    ``LegTooShortError`` / ``UTurnError`` (both ``SmoothingError``) when the polyline cannot be smoothed.
    """
    W = np.asarray(waypoints, dtype=float)
    return path_from_corners(W, smooth_corners(W, kappa_max, c2, d_policy))


def _spiral_pieces_of(corners: list[Corner]) -> list[tuple[CubicBezier, CubicBezier]]:
    """``corner_pieces`` of every corner, their arrays cut from one read-only block (one numpy call for
    all corners instead of four per corner; the same floats)."""
    if not corners:
        return []
    n = len(corners)
    loc = np.array([c.local_floats for c in corners]).reshape(n, 2, 4, 2)
    org = np.array([c.Wxy for c in corners])
    rev = loc[:, 1, ::-1].copy()  # E3..E0: the second spiral in travel order, contiguous
    for a in (loc, org, rev):
        a.flags.writeable = False
    return [(unchecked.bezier(loc[i, 0], org[i], c.phi1), unchecked.bezier(rev[i], org[i], c.phi2))
            for i, c in enumerate(corners)]


def path_from_corners(waypoints, corners: list[Corner]) -> Path:
    """The path through a polyline (m) given its smoothed corners (from ``smooth_corners``).

    Straight parts run along the legs' exact unit directions (the same floats the spirals' frames use), so
    a connecting line that is very short (a leg exactly holding its two corners) adds no heading jump.
    """
    W = np.asarray(waypoints, dtype=float)
    scale = max(float(np.max(np.abs(W))), 1.0)
    eps = 1e-12 * scale
    Wl = W.tolist()
    spirals = _spiral_pieces_of(corners)
    pieces: list = []
    cx, cy = Wl[0]
    for k, c in enumerate([*corners, None]):
        if c is not None:
            # B0 = W + d (cos phi1, sin phi1): the same floats as the first spiral's P0
            tx, ty = c.Wxy[0] + c.d * math.cos(c.phi1), c.Wxy[1] + c.d * math.sin(c.phi1)
            j = c.index - 1  # the leg into the corner
        else:
            tx, ty = Wl[-1]
            j = len(Wl) - 2
        dx, dy = Wl[j + 1][0] - Wl[j][0], Wl[j + 1][1] - Wl[j][1]
        length = math.hypot(dx, dy)
        ux, uy = dx / length, dy / length
        ax, ay = tx - cx, ty - cy
        run = math.hypot(ax, ay)
        # a leg holding its corners only to the tolerance of smooth_corners leaves no line (or a tiny
        # overlap, ax u < 0): the spirals then meet directly
        if run > eps and ax * ux + ay * uy > 0.0:
            pieces.append(unchecked.line(cx, cy, run, ux, uy))
        if c is not None:
            pieces += spirals[k]
            # E0 = W + d (cos phi2, sin phi2): where the second spiral ends
            cx, cy = c.Wxy[0] + c.d * math.cos(c.phi2), c.Wxy[1] + c.d * math.sin(c.phi2)
    return Path(pieces)
