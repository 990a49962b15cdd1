"""Dubins paths (six words, closed form) and the ``dubins`` avoidance method.

Frame and units: metres, headings in radians counter-clockwise from +x, curvature in 1/m positive to the
left. A pose is ``(x, y, heading)``.

The primitive
-------------
``shortest_path(q0, q1, radius)`` returns the shortest of the six Dubins words LSL, RSR, LSR, RSL, RLR, LRL
(L: left arc of the given radius, R: right arc, S: straight line) from pose ``q0`` to pose ``q1``.

Each word is solved in the frame where ``q0`` is at the origin, the goal lies on +x at distance ``d`` and
lengths are in units of ``radius`` (α = θ0 − φ, β = θ1 − φ, φ the bearing of the goal). The construction
works with the turning-circle centres (left centre of a pose: (−sin θ, cos θ), right centre: (sin θ, −cos θ)):

* LSL / RSR: line between the two left (right) centres; its heading ω is the line's, its length |v|.
* LSR / RSL: inner tangent between a left and a right circle, |v| ≥ 2: line length √(|v|² − 4), heading
  ω ± atan2(2, line).
* LRL / RLR: a middle circle tangent to both, |v| ≤ 4, centre at c0 + 2(cos(ω ± δ), sin(ω ± δ)),
  δ = acos(|v|/4). Both middle circles are valid paths of the word; the shorter is kept (the other one is
  offered by ``all_paths``).

Conventions (documented choices):

* Ties: the shortest length ``L*`` is found, then the first word in the order LSL, RSR, LSR, RSL, RLR, LRL
  whose length is within ``TIE_RTOL × max(radius, L*)`` of ``L*`` is returned.
* Arc angles are reduced mod 2π into [0, 2π); a result within ``SNAP`` (1e-10 rad) of 0 or of 2π is set to 0
  (a full circle leaves the pose unchanged), so rounding never turns a zero-length arc into a 2π loop. For LSL/RSR,
  when the two centres coincide within ``SNAP`` radii (goal on the start's turning circle, tangent to it) the
  word is the single arc from θ0 to θ1; the same tolerance clamps |v|² − 4 and |v|/4 at tangent circles.
  Poses closer than 1e-10 radii to a turning circle are therefore treated as on it (endpoint error below
  1e-10·radius).
* Start = goal (same point and heading): the length is 0, the word is LSL (first of the tie order) with
  three zero segments, and ``path`` is ``None`` (a ``Path`` needs at least one piece of positive length).
* ``path`` is built lazily on first access: ``Arc.from_pose``/``Line`` pieces, zero-length segments
  skipped.

The method
----------
``DubinsMethod`` (registry name ``dubins``) places the avoidance waypoints of the corrected G2CBS strategy
(``methods.g2cbs_corrected.avoidance_waypoints``), gives each interior waypoint the heading of the bisector of
its two legs (the first and last take the route's headings), and joins consecutive poses by the shortest Dubins
path of radius 1/κmax whose exact clearance holds, trying the other words in order of length when the shortest
enters a safety circle.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from typing import Any

import numpy as np

from scenarios import Scenario

from .base import Capabilities, Method, Param, PlanResult
from .g2cbs import SmoothingError
from .geometry import Arc, Line, Path

__all__ = [
    "WORDS", "TIE_RTOL", "SNAP", "DubinsError", "DubinsPath", "DubinsBatch", "DubinsMethod", "shortest_path",
    "word_path", "all_paths", "shortest_paths", "interior_headings", "route_poses", "avoidance_polyline",
    "connection_clearance", "WaypointsInfeasible", "WaypointsUnavailable",
    "CLEARANCE_TOL",
]

#: the six Dubins words, in the tie-break order
WORDS: tuple[str, ...] = ("LSL", "RSR", "LSR", "RSL", "RLR", "LRL")
_WORD_INDEX = {w: i for i, w in enumerate(WORDS)}
#: relative tolerance of the tie-break (of max(radius, shortest length))
TIE_RTOL = 1e-9
#: angle (rad) / normalised distance below which a quantity is snapped to 0 (see module docstring)
SNAP = 1e-10

_TWO_PI = 2.0 * math.pi
_PI = math.pi
_HALF_PI = 0.5 * math.pi
_SNAP_HI = _TWO_PI - SNAP
_INF = math.inf
# signed curvature (in units of 1/radius) of each segment of each word
_TURNS: dict[str, tuple[int, int, int]] = {
    "LSL": (1, 0, 1), "RSR": (-1, 0, -1), "LSR": (1, 0, -1), "RSL": (-1, 0, 1),
    "RLR": (-1, 1, -1), "LRL": (1, -1, 1),
}


class DubinsError(ValueError):
    """Invalid input to a Dubins solver: a pose that is not three finite numbers (x m, y m, heading rad),
    a radius that is not a finite number > 0 m, or an unknown word."""


# -- input checks ------------------------------------------------------------------------------------------
def _pose(q: Any, what: str) -> tuple[float, float, float]:
    try:
        x, y, h = q
        x, y, h = float(x), float(y), float(h)
    except (TypeError, ValueError):
        raise DubinsError(f"{what} must be a pose (x m, y m, heading rad) of three numbers, got {q!r}") from None
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(h)):
        raise DubinsError(f"{what} must be finite, got {(x, y, h)!r}")
    return x, y, h


def _radius(radius: Any) -> float:
    if isinstance(radius, bool) or not isinstance(radius, (int, float, np.integer, np.floating)):
        raise DubinsError(f"radius must be a finite number > 0 m, got {radius!r}")
    try:
        r = float(radius)
    except (TypeError, ValueError):
        raise DubinsError(f"radius must be a finite number > 0 m, got {radius!r}") from None
    if not (math.isfinite(r) and r > 0.0):
        raise DubinsError(f"radius must be a finite number > 0 m, got {radius!r}")
    return r


# -- the result ----------------------------------------------------------------------------------------------
class DubinsPath:
    """One Dubins path: ``word`` (e.g. "LSR"), ``segments`` (three lengths, m, ≥ 0), ``length`` (m),
    start pose ``q0``, goal pose ``q1`` and ``radius`` (m). ``path`` is the geometry ``Path`` of its pieces
    longer than ``SNAP`` radii (built on first access), or ``None`` when there is none (start = goal)."""

    __slots__ = ("q0", "q1", "radius", "word", "segments", "length", "_path", "_pieces", "_states")

    def __init__(self, q0: tuple[float, float, float], q1: tuple[float, float, float], radius: float,
                 word: str, segments: tuple[float, float, float]):
        self.q0 = q0
        self.q1 = q1
        self.radius = radius
        self.word = word
        self.segments = segments
        self.length = segments[0] + segments[1] + segments[2]
        self._path: Path | None | bool = False
        self._pieces: list | None = None
        self._states: list | None = None

    def __repr__(self) -> str:
        seg = ", ".join(f"{s:.6g}" for s in self.segments)
        return f"DubinsPath({self.word}, segments=({seg}) m, length={self.length:.6g} m)"

    def __reduce__(self):
        return (DubinsPath, (self.q0, self.q1, self.radius, self.word, self.segments))

    @property
    def turns(self) -> tuple[int, int, int]:
        """Sign of the curvature of each segment: +1 left, -1 right, 0 straight."""
        return _TURNS[self.word]

    @property
    def curvatures(self) -> tuple[float, float, float]:
        """Signed curvature (1/m) of each segment."""
        k = 1.0 / self.radius
        return tuple(s * k for s in _TURNS[self.word])  # type: ignore[return-value]

    def states(self, min_length: float | None = None) -> list[tuple[int, float, float, float, float, float, float]]:
        """(turn, length m, x m, y m, heading rad, sin heading, cos heading) at the start of each segment
        longer than ``min_length`` (m; default ``SNAP`` radii), chained from ``q0`` by the closed-form arc and
        line steps (the sine and cosine ride along: the pieces and the clearance bounds reuse them). With
        the default, the pieces are built at once (a connection that is kept needs them all)."""
        if min_length is None:
            if self._states is None:
                self._states = self._chain(SNAP * self.radius)
                self._pieces = [self._build(st) for st in self._states]
            return self._states
        return self._chain(min_length)

    def _chain(self, min_length: float) -> list[tuple[int, float, float, float, float, float, float]]:
        x, y, h = self.q0
        sh, ch = math.sin(h), math.cos(h)
        r = self.radius
        out = []
        for turn, s in zip(_TURNS[self.word], self.segments, strict=True):
            if s <= min_length:
                continue
            out.append((turn, s, x, y, h, sh, ch))
            if turn == 0:
                x, y = x + s * ch, y + s * sh
            else:
                h1 = h + turn * s / r
                sh1, ch1 = math.sin(h1), math.cos(h1)
                x += turn * r * (sh1 - sh)
                y -= turn * r * (ch1 - ch)
                h, sh, ch = h1, sh1, ch1
        return out

    def _build(self, state: tuple[int, float, float, float, float, float, float]) -> Arc | Line:
        # the pieces' trusted builders: a state holds finite floats and a length > SNAP radii, so the checks
        # of Line / Arc.from_pose cannot fail; the arithmetic is Arc.from_pose's, written on floats
        turn, s, x, y, h, sh, ch = state
        if turn == 0:
            return Line._trusted(x, y, s, ch, sh)
        r = self.radius
        return Arc._trusted(x - turn * r * sh, y + turn * r * ch, r, h - turn * _HALF_PI, turn * s / r)

    def piece(self, j: int) -> Arc | Line:
        """Piece ``j`` of ``pieces()``."""
        self.states()
        return self._pieces[j]  # type: ignore[index]

    def pieces(self, min_length: float | None = None) -> list[Arc | Line]:
        """The ``Arc``/``Line`` pieces of the segments longer than ``min_length`` (m; default ``SNAP`` radii),
        chained from ``q0`` (each starts at the closed-form end of the previous: joints meet to rounding)."""
        if min_length is not None:
            return [self._build(st) for st in self.states(min_length)]
        self.states()
        return list(self._pieces)  # type: ignore[arg-type]

    def _piece_list(self) -> list[Arc | Line]:
        """``pieces()`` without the copy (the method's hot path; callers must not modify it)."""
        self.states()
        return self._pieces  # type: ignore[return-value]

    @property
    def path(self) -> Path | None:
        """The geometry ``Path`` (Arc/Line pieces), or None for a zero-length path."""
        if self._path is False:
            pieces = self.pieces()
            self._path = Path(pieces) if pieces else None
        return self._path  # type: ignore[return-value]


# -- closed-form core (normalised: radius 1, q0 at the origin, goal on +x at distance d) -------------------
def _snap(a: float) -> float:
    """An angle reduced to [0, 2 pi), with values within SNAP of 0 or 2 pi set to 0 (no false 2 pi loops)."""
    m = a % _TWO_PI
    return 0.0 if (m > _SNAP_HI or m < SNAP) else m


def _left_words(alpha: float, beta: float, sa: float, ca: float, sb: float, cb: float, d: float) -> tuple:
    """Normalised segments (t, p, q) of LSL, LSR and LRL (None where the word does not exist; for LRL the
    shorter of the two middle circles); sa, ca, sb, cb are sin/cos of alpha and beta. The right-turn words
    are these of the mirrored problem. Angles are snapped as in ``_snap``, written inline (hot path)."""
    T, HI, LO = _TWO_PI, _SNAP_HI, SNAP
    # LSL (and LRL): left centres c0 = (-sa, ca), c1 = (d - sb, cb)
    vx, vy = d - sb + sa, cb - ca
    D2 = vx * vx + vy * vy
    if D2 < SNAP * SNAP:
        t = (beta - alpha) % T
        lsl = (0.0 if (t > HI or t < LO) else t, 0.0, 0.0)
        w_l = 0.0
    else:
        w_l = math.atan2(vy, vx)
        t, q = (w_l - alpha) % T, (beta - w_l) % T
        lsl = (0.0 if (t > HI or t < LO) else t, math.sqrt(D2), 0.0 if (q > HI or q < LO) else q)
    lrl = None
    if D2 <= 16.0 * (1.0 + SNAP):
        c = math.sqrt(D2) * 0.25
        delta = math.acos(c) if c < 1.0 else 0.0
        for sg in (1.0, -1.0):
            psi1 = w_l + sg * delta + _HALF_PI
            psi2 = w_l - sg * delta - _HALF_PI
            t, p, q = (psi1 - alpha) % T, (psi1 - psi2) % T, (beta - psi2) % T
            cand = (0.0 if (t > HI or t < LO) else t, 0.0 if (p > HI or p < LO) else p,
                    0.0 if (q > HI or q < LO) else q)
            if lrl is None or cand[0] + cand[1] + cand[2] < lrl[0] + lrl[1] + lrl[2]:
                lrl = cand
    # LSR: c0 = (-sa, ca) left, c1 = (d + sb, -cb) right; inner tangent
    vx, vy = d + sb + sa, -cb - ca
    D2 = vx * vx + vy * vy - 4.0
    lsr = None
    if D2 >= -SNAP:
        p = math.sqrt(D2) if D2 > 0.0 else 0.0
        psi = math.atan2(vy, vx) + math.atan2(2.0, p)
        t, q = (psi - alpha) % T, (psi - beta) % T
        lsr = (0.0 if (t > HI or t < LO) else t, p, 0.0 if (q > HI or q < LO) else q)
    return lsl, lsr, lrl


def _words(alpha: float, beta: float, d: float) -> list[tuple[float, float, float] | None]:
    """Normalised segments (t, p, q) of each word in ``WORDS`` order (None where the word does not exist).

    Mirroring the plane (y -> -y) maps alpha, beta to -alpha, -beta and swaps L and R, so RSR, RSL and RLR
    are LSL, LSR and LRL of the mirrored problem (same segment lengths, bit for bit)."""
    sa, ca, sb, cb = math.sin(alpha), math.cos(alpha), math.sin(beta), math.cos(beta)
    lsl, lsr, lrl = _left_words(alpha, beta, sa, ca, sb, cb, d)
    rsr, rsl, rlr = _left_words(-alpha, -beta, -sa, ca, -sb, cb, d)
    return [lsl, rsr, lsr, rsl, rlr, lrl]


def _ccc_branches(alpha: float, beta: float, d: float, word: str) -> list[tuple[float, float, float]]:
    """Both middle-circle solutions (normalised t, p, q) of LRL or RLR (empty if the word does not exist)."""
    sa, ca, sb, cb = math.sin(alpha), math.cos(alpha), math.sin(beta), math.cos(beta)
    s = 1.0 if word == "LRL" else -1.0
    vx, vy = d - s * sb + s * sa, s * (cb - ca)
    D2 = vx * vx + vy * vy
    if D2 > 16.0 * (1.0 + SNAP):
        return []
    w = math.atan2(vy, vx) if D2 >= SNAP * SNAP else 0.0
    c = math.sqrt(D2) * 0.25
    delta = math.acos(c) if c < 1.0 else 0.0
    out = []
    for sg in (1.0, -1.0):
        psi1 = w + sg * delta + s * _HALF_PI
        psi2 = w - sg * delta - s * _HALF_PI
        out.append(tuple(_snap(a) for a in (s * (psi1 - alpha), -s * (psi2 - psi1), s * (beta - psi2))))
    return out


def _normalise(q0, q1, radius) -> tuple[tuple, tuple, float, float, float, float]:
    p0 = _pose(q0, "start pose q0")
    p1 = _pose(q1, "goal pose q1")
    r = _radius(radius)
    dx, dy = p1[0] - p0[0], p1[1] - p0[1]
    phi = math.atan2(dy, dx)
    d = math.hypot(dx, dy) / r
    return p0, p1, r, p0[2] - phi, p1[2] - phi, d


def _pick(cands) -> int:
    """Index of the shortest word under the tie rule (None entries skipped)."""
    lengths = [_INF if c is None else c[0] + c[1] + c[2] for c in cands]
    best = min(lengths)
    tol = TIE_RTOL * (best if best > 1.0 else 1.0)
    for i, L in enumerate(lengths):
        if L <= best + tol:
            return i
    raise AssertionError("no Dubins word exists")  # pragma: no cover - LSL and RSR always exist


def shortest_path(q0: Sequence[float], q1: Sequence[float], radius: float) -> DubinsPath:
    """The shortest Dubins path from pose ``q0`` to pose ``q1`` (x m, y m, heading rad) with turning radius
    ``radius`` (m). Ties go to the first of LSL, RSR, LSR, RSL, RLR, LRL within ``TIE_RTOL``. Raises
    ``DubinsError`` for non-finite poses or a radius that is not > 0."""
    p0, p1, r, alpha, beta, d = _normalise(q0, q1, radius)
    return _shortest(p0, p1, r, alpha, beta, d)


def _shortest_checked_poses(p0: tuple[float, float, float], p1: tuple[float, float, float], r: float) -> DubinsPath:
    """``shortest_path`` for poses already known to be tuples of three finite floats and a radius > 0 (the
    method's own poses): the same arithmetic without the input checks."""
    dx, dy = p1[0] - p0[0], p1[1] - p0[1]
    phi = math.atan2(dy, dx)
    return _shortest(p0, p1, r, p0[2] - phi, p1[2] - phi, math.hypot(dx, dy) / r)


def _shortest(p0, p1, r: float, alpha: float, beta: float, d: float) -> DubinsPath:
    cands = _words(alpha, beta, d)
    i = _pick(cands)
    t, p, q = cands[i]  # type: ignore[misc]
    return DubinsPath(p0, p1, r, WORDS[i], (t * r, p * r, q * r))


def word_path(q0: Sequence[float], q1: Sequence[float], radius: float, word: str) -> DubinsPath | None:
    """The Dubins path of one ``word`` (for LRL/RLR the shorter middle circle), or None if the word cannot
    join the poses."""
    if word not in _WORD_INDEX:
        raise DubinsError(f"word must be one of {list(WORDS)}, got {word!r}")
    p0, p1, r, alpha, beta, d = _normalise(q0, q1, radius)
    c = _words(alpha, beta, d)[_WORD_INDEX[word]]
    if c is None:
        return None
    return DubinsPath(p0, p1, r, word, (c[0] * r, c[1] * r, c[2] * r))


def all_paths(q0: Sequence[float], q1: Sequence[float], radius: float) -> list[DubinsPath]:
    """Every Dubins path joining the poses: one per CSC word that exists, both middle circles of LRL/RLR;
    sorted by length, ties in ``WORDS`` order (the first is the one ``shortest_path`` returns)."""
    p0, p1, r, alpha, beta, d = _normalise(q0, q1, radius)
    cands = _words(alpha, beta, d)
    out: list[tuple[float, int, int, tuple]] = []
    for i, c in enumerate(cands[:4]):
        if c is not None:
            out.append((c[0] + c[1] + c[2], i, 0, c))
    for i, w in ((4, "RLR"), (5, "LRL")):
        for j, c in enumerate(_ccc_branches(alpha, beta, d, w)):
            out.append((c[0] + c[1] + c[2], i, j, c))
    best = min(o[0] for o in out)
    tol = TIE_RTOL * max(best, 1.0)
    # lengths within the tie tolerance sort by word order; others by length
    out.sort(key=lambda o: (o[0] if o[0] > best + tol else best, o[1], o[0], o[2]))
    paths = []
    seen = set()
    for _, i, _, c in out:
        key = (i, round(c[0], 12), round(c[1], 12), round(c[2], 12))
        if key in seen:  # the two middle circles coincide when the centres are 4 radii apart
            continue
        seen.add(key)
        paths.append(DubinsPath(p0, p1, r, WORDS[i], (c[0] * r, c[1] * r, c[2] * r)))
    return paths


# -- vectorised batch --------------------------------------------------------------------------------------
class DubinsBatch:
    """Shortest Dubins paths of many pose pairs: ``word_index`` (n,) into ``WORDS``, ``words`` (n,) strings,
    ``segments`` (n, 3) in metres and ``lengths`` (n,) in metres."""

    __slots__ = ("word_index", "segments", "lengths")

    def __init__(self, word_index: np.ndarray, segments: np.ndarray, lengths: np.ndarray):
        self.word_index = word_index
        self.segments = segments
        self.lengths = lengths

    @property
    def words(self) -> np.ndarray:
        return np.array(WORDS)[self.word_index]

    def __len__(self) -> int:
        return self.lengths.shape[0]


def _mod2pi(a: np.ndarray) -> np.ndarray:
    m = np.mod(a, _TWO_PI)
    m[(m > _SNAP_HI) | (m < SNAP)] = 0.0
    return m


def shortest_paths(q0s, q1s, radius: float) -> DubinsBatch:
    """Vectorised ``shortest_path`` over pose pairs ``q0s``, ``q1s`` of shape (n, 3) (x m, y m, heading rad);
    same formulas, tolerances and tie rule as the scalar solver."""
    try:
        A = np.asarray(q0s, dtype=float)
        B = np.asarray(q1s, dtype=float)
    except (TypeError, ValueError):
        raise DubinsError("q0s and q1s must be (n, 3) arrays of poses (x m, y m, heading rad)") from None
    if A.ndim != 2 or A.shape[1] != 3 or B.shape != A.shape:
        raise DubinsError(f"q0s and q1s must be (n, 3) arrays of poses of the same shape, got {A.shape} and "
                          f"{B.shape}")
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B))):
        raise DubinsError("every pose in q0s and q1s must be finite")
    r = _radius(radius)
    n = A.shape[0]
    dx, dy = B[:, 0] - A[:, 0], B[:, 1] - A[:, 1]
    phi = np.arctan2(dy, dx)
    d = np.hypot(dx, dy) / r
    alpha, beta = A[:, 2] - phi, B[:, 2] - phi
    sa, ca, sb, cb = np.sin(alpha), np.cos(alpha), np.sin(beta), np.cos(beta)
    T = np.full((6, n), np.inf)
    P = np.zeros((6, n))
    Q = np.zeros((6, n))

    def same_side(k, vx, vy, s, ccc_k):
        D2 = vx * vx + vy * vy
        deg = D2 < SNAP * SNAP
        w = np.where(deg, 0.0, np.arctan2(vy, vx))
        t = _mod2pi(s * (w - alpha))
        q = _mod2pi(s * (beta - w))
        t = np.where(deg, _mod2pi(s * (beta - alpha)), t)
        q = np.where(deg, 0.0, q)
        T[k], P[k], Q[k] = t, np.where(deg, 0.0, np.sqrt(D2)), q
        ok = D2 <= 16.0 * (1.0 + SNAP)
        if np.any(ok):
            delta = np.arccos(np.minimum(np.sqrt(D2[ok]) * 0.25, 1.0))
            wo, ao, bo = w[ok], alpha[ok], beta[ok]
            best = None
            for sg in (1.0, -1.0):
                psi1 = wo + sg * delta + s * _HALF_PI
                psi2 = wo - sg * delta - s * _HALF_PI
                tt = _mod2pi(s * (psi1 - ao))
                pp = _mod2pi(-s * (psi2 - psi1))
                qq = _mod2pi(s * (bo - psi2))
                if best is None:
                    best = (tt, pp, qq)
                else:
                    better = tt + pp + qq < best[0] + best[1] + best[2]
                    best = tuple(np.where(better, new, old) for new, old in zip((tt, pp, qq), best, strict=True))
            T[ccc_k, ok], P[ccc_k, ok], Q[ccc_k, ok] = best

    same_side(0, d - sb + sa, cb - ca, 1.0, 5)     # LSL, LRL
    same_side(1, d + sb - sa, ca - cb, -1.0, 4)    # RSR, RLR
    for k, s, vx, vy in ((2, 1.0, d + sb + sa, -cb - ca), (3, -1.0, d - sb - sa, cb + ca)):  # LSR, RSL
        D2 = vx * vx + vy * vy - 4.0
        ok = D2 >= -SNAP
        p = np.sqrt(np.maximum(D2, 0.0))
        psi = np.arctan2(vy, vx) + s * np.arctan2(2.0, p)
        T[k] = np.where(ok, _mod2pi(s * (psi - alpha)), np.inf)
        P[k] = np.where(ok, p, 0.0)
        Q[k] = np.where(ok, _mod2pi(-s * (beta - psi)), 0.0)
    L = T + P + Q
    best = L.min(axis=0)
    tol = TIE_RTOL * np.maximum(best, 1.0)
    idx = np.argmax(L <= best + tol, axis=0)
    cols = np.arange(n)
    seg = np.column_stack([T[idx, cols], P[idx, cols], Q[idx, cols]]) * r
    return DubinsBatch(idx.astype(np.int8), seg, best * r if n else best)


# -- shared by the dubins and dubins-fillet methods ------------------------------------------------------
def avoidance_polyline(scenario: Scenario, source: str = "avoidance") -> tuple[np.ndarray, dict]:
    """The polyline (N, 2) in metres that a method follows, and facts about it.

    ``source="avoidance"``: the corrected G2CBS strategy's waypoints (``methods.g2cbs_corrected.
    avoidance_waypoints``); its ``AvoidanceInfeasible`` and any other G2CBS ``SmoothingError`` (a U-turn in
    the route) are re-raised as ``WaypointsInfeasible``.
    ``source="route"``: the scenario's own waypoints.
    """
    if source == "route":
        return np.array(scenario.waypoints, dtype=float), {"source": "route"}
    # the module's names, read from the module each call (a patched or reloaded module is seen); the
    # import statement only when it is not loaded yet (it costs ~1 us of import machinery per plan)
    mod = sys.modules.get(f"{__package__}.g2cbs_corrected")
    AvoidanceInfeasible = getattr(mod, "AvoidanceInfeasible", None)
    avoidance_waypoints = getattr(mod, "avoidance_waypoints", None)
    if AvoidanceInfeasible is None or avoidance_waypoints is None:
        try:  # lazy: g2cbs_corrected may import this module
            from .g2cbs_corrected import AvoidanceInfeasible, avoidance_waypoints
        except ModuleNotFoundError as e:
            if e.name != f"{__package__}.g2cbs_corrected":
                raise
            raise WaypointsUnavailable("the corrected G2CBS avoidance strategy (methods.g2cbs_corrected) is "
                                       "not installed; use waypoints='route'") from None

    try:
        poly, info = avoidance_waypoints(scenario)
    except (AvoidanceInfeasible, SmoothingError) as e:  # e.g. a U-turn route: no G2CBS waypoints exist
        raise WaypointsInfeasible(str(e)) from e
    return np.asarray(poly, dtype=float), {"source": "avoidance", **info}  # both fresh per call


class WaypointsInfeasible(ValueError):
    """The avoidance strategy found no waypoint placement (its reason is the message)."""


class WaypointsUnavailable(RuntimeError):
    """The avoidance strategy's module is missing."""


def interior_headings(polyline: np.ndarray, start_heading: float, end_heading: float) -> np.ndarray:
    """Heading (rad) at every point of the polyline: ``start_heading``/``end_heading`` at the ends, the
    bisector of the two legs at each interior point, θ_in + δ/2 with δ = atan2(cross, dot) the signed
    deflection in (−π, π] (for a U-turn, δ = π: the heading turns left by π/2). Raises ``DubinsError``
    unless the polyline is (N, 2) with N >= 2."""
    return np.array(_headings(_polyline_list(polyline), start_heading, end_heading))


def _polyline_list(polyline) -> list:
    W = np.asarray(polyline, dtype=float)
    if W.ndim != 2 or W.shape[1] != 2 or W.shape[0] < 2:
        raise DubinsError(f"polyline must be an (N, 2) array of points (m) with N >= 2, got shape {W.shape}")
    return W.tolist()


def _headings(W: list, start_heading: float, end_heading: float) -> list[float]:
    """``interior_headings`` on a list of [x, y] floats (plain floats: a few points, scalar arithmetic)."""
    h = [float(start_heading)]
    for (x0, y0), (x1, y1), (x2, y2) in zip(W, W[1:], W[2:], strict=False):
        ax, ay, bx, by = x1 - x0, y1 - y0, x2 - x1, y2 - y1
        th_in = math.atan2(ay, ax)
        delta = math.atan2(ax * by - ay * bx, ax * bx + ay * by)
        if delta == -math.pi:  # exact U-turn with a negative zero cross product: keep the rule "left"
            delta = math.pi
        h.append(th_in + 0.5 * delta)
    h.append(float(end_heading))  # (callers pass N >= 2 points)
    return h


def route_poses(polyline: np.ndarray, start_heading: float, end_heading: float) -> list[tuple[float, float, float]]:
    """Poses (x m, y m, heading rad) at the polyline's points, with ``interior_headings``."""
    P = _polyline_list(polyline)
    h = _headings(P, start_heading, end_heading)
    return [(x, y, t) for (x, y), t in zip(P, h, strict=True)]


def _circles(scenario: Scenario) -> list[tuple[float, float, float, np.ndarray]]:
    """(x m, y m, safety radius m, centre array) of every obstacle, as plain floats."""
    return [(float(o.center[0]), float(o.center[1]), float(o.safety_radius), o.center) for o in scenario.obstacles]


def connection_clearance(dp: DubinsPath, scenario: Scenario, circles: list | None = None) -> tuple[float, int]:
    """Clearance (m) of the Dubins path ``dp`` to the scenario's safety circles and the index of the obstacle
    that sets it (-1 without obstacles).

    Cheap lower bounds decide which pieces need the exact distance: an obstacle farther from the start than
    the path's length plus its safety radius is out of reach; an arc is no closer to a point than the point's
    distance to the arc's full circle, a line no closer than to its infinite line. Every piece whose bound is
    inside the safety circle is measured exactly (``Piece.min_distance`` of the geometry home). So a negative
    value is the exact (most negative) clearance of the path, and a non-negative value is a lower bound on
    it: the clear / not-clear verdict is exact. ``circles``: ``_circles(scenario)``, when the caller checks
    many connections against one scenario.
    """
    best, which = math.inf, -1
    if circles is None:
        circles = _circles(scenario)
    if not circles:
        return best, which
    sx, sy = dp.q0[0], dp.q0[1]
    r = dp.radius
    states = None
    for k, (cx, cy, R, center) in enumerate(circles):
        reach = math.hypot(cx - sx, cy - sy) - dp.length - R
        if reach >= best:
            continue
        if reach > 0.0:
            c = reach
        else:
            if states is None:
                states = dp.states()
            c = math.inf
            for j, (turn, _s, x, y, _h, sh, ch) in enumerate(states):
                if turn == 0:  # distance to the infinite line through (x, y) along h
                    lb = abs((cx - x) * sh - (cy - y) * ch)
                else:
                    ax, ay = x - turn * r * sh, y + turn * r * ch
                    lb = abs(math.hypot(cx - ax, cy - ay) - r)
                if lb - R >= c:
                    continue
                if lb >= R:
                    c = lb - R
                else:
                    c = min(c, dp.piece(j).min_distance(center) - R)
        if c < best:
            best, which = c, k
    return best, which


#: clearance (m) a connection may miss a safety circle by and still count as clear (rounding only)
CLEARANCE_TOL = 1e-9


_WAYPOINTS_PARAM = Param("avoidance", "polyline to follow: 'avoidance' = the corrected G2CBS strategy's "
                         "avoidance waypoints (shared code), 'route' = the scenario's own waypoints",
                         choices=("avoidance", "route"))


class WaypointFollower(Method):
    """Base of the methods that follow the shared avoidance polyline (``dubins``, ``dubins-fillet``): it
    fetches the polyline and turns the strategy's failures into statuses; subclasses implement ``follow``."""

    parameters = {"waypoints": _WAYPOINTS_PARAM}
    capabilities = Capabilities(multiple_obstacles=True, continuity="G1")
    endpoint_tolerance = (1e-6, 1e-6)

    def _plan(self, scenario: Scenario) -> PlanResult:
        try:
            poly, winfo = avoidance_polyline(scenario, self.params["waypoints"])
        except WaypointsInfeasible as e:
            return PlanResult("infeasible", None, f"no avoidance waypoints: {e}",
                              {"stage": "waypoints", "reason": str(e)})
        except WaypointsUnavailable as e:
            return PlanResult("failed", None, str(e), {"stage": "waypoints"})
        return self.follow(scenario, poly, winfo)

    def follow(self, scenario: Scenario, poly: np.ndarray, winfo: dict | None = None) -> PlanResult:
        raise NotImplementedError  # pragma: no cover - abstract


class DubinsMethod(WaypointFollower):
    """Dubins paths of radius 1/κmax through the avoidance waypoints, headings along the leg bisectors.

    Poses: the polyline's points, the first and last with the route's start/end headings, each interior one
    with ``interior_headings`` (bisector of its legs). Connection i joins pose i to pose i+1 by the shortest
    Dubins path; if it enters a safety circle (``connection_clearance`` < −``CLEARANCE_TOL``), the other
    paths of ``all_paths`` are tried in order of length (``alternatives=True``). The path is G1, with
    curvature 0 or ±κmax on every piece, jumping at the word's joints (and at a waypoint when the words on
    either side end and start with different turns).

    Statuses: ``ok``; ``infeasible`` when the shared strategy places no waypoints (its reason is quoted) or
    when no Dubins path of some connection clears the safety circles (each rejected word and its depth in the
    message); ``failed`` when ``methods.g2cbs_corrected`` is missing. Through fixed poses a Dubins path must
    loop (≈ 2π/κmax) when two waypoints are closer than the turn their headings need: such paths are valid
    and reported as they are.

    ``info``: ``waypoints`` (N, 2), ``headings`` (rad), ``words``, ``segments`` (m) and
    ``connection_clearance`` (m; a lower bound when ≥ 0) per connection, ``alternatives_used`` (connections
    that did not take their shortest word), ``radius`` (m), and the strategy's facts prefixed ``waypoints_``.
    """

    name = "dubins"
    parameters = {
        "waypoints": _WAYPOINTS_PARAM,
        "alternatives": Param(True, "when the shortest word of a connection enters a safety circle, try the "
                              "other Dubins paths of that pair in order of length", choices=(True, False)),
    }

    def follow(self, scenario: Scenario, poly: np.ndarray, winfo: dict | None = None) -> PlanResult:
        return self.connect(scenario, poly, winfo)

    def connect(self, scenario: Scenario, poly: np.ndarray, winfo: dict | None = None) -> PlanResult:
        """The Dubins part of the plan: poses on the polyline ``poly`` (N, 2) (m) and their connections,
        checked against ``scenario``'s safety circles (``_plan`` = ``avoidance_polyline`` + this)."""
        winfo = {} if winfo is None else winfo
        radius = 1.0 / scenario.kappa_max
        P = np.asarray(poly, dtype=float).tolist()
        heads = _headings(P, scenario.start_heading, scenario.end_heading)
        circles = _circles(scenario)
        pieces: list = []
        words: list[str] = []
        segments: list[tuple[float, float, float]] = []
        clearances: list[float] = []
        alternatives_used = 0
        q1 = (P[0][0], P[0][1], heads[0])
        for i in range(len(P) - 1):
            q0, q1 = q1, (P[i + 1][0], P[i + 1][1], heads[i + 1])
            cand = _shortest_checked_poses(q0, q1, radius)  # poses of floats; the scenario is validated
            if not cand.states():  # repeated pose in the polyline: nothing to join
                words.append(cand.word)
                segments.append(cand.segments)
                clearances.append(math.inf)
                continue
            c, which = connection_clearance(cand, scenario, circles)
            if c < -CLEARANCE_TOL:  # the shortest word enters a safety circle: the other words, by length
                rejected = [f"{cand.word} ({cand.length:.6g} m) enters safety circle {which} by {-c:.3g} m"]
                alt = self._alternative(cand, scenario, circles, rejected) if self.params["alternatives"] else None
                if alt is None:
                    return PlanResult(
                        "infeasible", None,
                        f"connection {i} (waypoint {i} -> {i + 1}): no Dubins path of radius {radius:.6g} m clears "
                        f"the safety circles: " + "; ".join(rejected),
                        {"stage": "connection", "connection": i, "waypoints": poly, "headings": heads,
                         "words": words, "rejected": rejected, **_prefixed(winfo)})
                cand, c = alt
                alternatives_used += 1
            pieces += cand._piece_list()
            words.append(cand.word)
            segments.append(cand.segments)
            clearances.append(c)
        info = {"waypoints": poly, "headings": heads, "words": words, "segments": segments,
                "connection_clearance": clearances, "alternatives_used": alternatives_used, "radius": radius,
                **_prefixed(winfo)}
        return PlanResult("ok", Path(pieces), "", info)

    @staticmethod
    def _alternative(first: DubinsPath, scenario: Scenario, circles: list,
                     rejected: list[str]) -> tuple[DubinsPath, float] | None:
        """The shortest other Dubins path of ``first``'s pose pair that clears the safety circles, with its
        clearance; each rejected word is appended to ``rejected``."""
        for cand in all_paths(first.q0, first.q1, first.radius):
            if cand.word == first.word and _same_segments(cand, first):
                continue
            c, which = connection_clearance(cand, scenario, circles)
            if c >= -CLEARANCE_TOL:
                return cand, c
            rejected.append(f"{cand.word} ({cand.length:.6g} m) enters safety circle {which} by {-c:.3g} m")
        return None


def _same_segments(a: DubinsPath, b: DubinsPath) -> bool:
    tol = 1e-9 * max(a.radius, a.length)
    return all(abs(x - y) <= tol for x, y in zip(a.segments, b.segments, strict=True))


def _prefixed(winfo: dict) -> dict:
    return {f"waypoints_{k}": v for k, v in winfo.items()}
