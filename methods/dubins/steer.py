"""The Dubins steering primitive: the six words, in closed form.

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
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..geometry import Arc, Line, Path, unchecked

__all__ = [
    "SNAP", "TIE_RTOL", "WORDS", "DubinsBatch", "DubinsError", "DubinsPath", "all_paths", "shortest_path",
    "shortest_path_unchecked", "shortest_paths", "word_path",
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
        # the unchecked builders: a state holds finite floats and a length > SNAP radii, so the checks of
        # Line / Arc.from_pose cannot fail; the arithmetic is Arc.from_pose's, written on floats
        turn, s, x, y, h, sh, ch = state
        if turn == 0:
            return unchecked.line(x, y, s, ch, sh)
        r = self.radius
        return unchecked.arc(x - turn * r * sh, y + turn * r * ch, r, h - turn * _HALF_PI, turn * s / r)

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

    def pieces_view(self) -> list[Arc | Line]:
        """``pieces()`` without the copy, for callers that only read it (the dubins method)."""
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


def shortest_path_unchecked(p0: tuple[float, float, float], p1: tuple[float, float, float], r: float) -> DubinsPath:
    """``shortest_path`` for poses already known to be tuples of three finite floats (x m, y m, heading rad)
    and a radius r > 0 (m), e.g. a method's own poses: the same arithmetic without the input checks."""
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
