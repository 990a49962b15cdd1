"""A path: consecutive pieces (lines, arcs, Béziers, clothoids) parametrised by total arc length (metres)."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .arc import Arc
from .bezier import Bezier, CubicBezier
from .clothoid import Clothoid
from .line import Line
from .piece import GeometryError, Piece, wrap_angle

__all__ = ["Path", "Joint"]

_PIECE_TYPES = frozenset({Line, Arc, Bezier, CubicBezier, Clothoid})
_BEZIER_TYPES = frozenset({Bezier, CubicBezier})


_PAIRS = (np.array([0, 0, 0, 1, 1, 2]), np.array([1, 2, 3, 2, 3, 3]))
_TRIANGLES = np.array([[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]])
_NEXT = _TRIANGLES[:, [1, 2, 0]]


def _hull_data(Q: np.ndarray) -> tuple[np.ndarray, ...]:
    """What ``_hull_distance`` needs of each set of 4 points Q (k, 4, 2), computed once per path: the 6
    segments between the points (starts, directions, squared lengths), the 4 triangles' corners and edges, and
    which triangles have a non-zero area."""
    A = Q[:, _PAIRS[0]]
    AB = Q[:, _PAIRS[1]] - A
    L2 = AB[..., 0] ** 2 + AB[..., 1] ** 2
    T = Q[:, _TRIANGLES]
    E = Q[:, _NEXT] - T
    area = E[..., 0, 0] * E[..., 1, 1] - E[..., 0, 1] * E[..., 1, 0]
    return A, AB, np.where(L2 > 0, L2, 1.0), T, E, area != 0.0


def _hull_distance(Q: np.ndarray, p: np.ndarray, data: tuple[np.ndarray, ...] | None = None) -> np.ndarray:
    """Distance (m) from p to the convex hull of each set of 4 points Q (k, 4, 2) (``data``: their
    ``_hull_data``, computed when not given): 0 inside one of the four triangles of the points (their union
    is the hull; a triangle of zero area holds no interior and is skipped: its points lie on the segments),
    else the least distance to the 6 segments between the points (the hull's edges are among them, the
    others lie inside it)."""
    A, AB, L2, T, E, solid = _hull_data(Q) if data is None else data
    px, py = float(p[0]), float(p[1])
    APx, APy = px - A[..., 0], py - A[..., 1]
    t = np.clip((APx * AB[..., 0] + APy * AB[..., 1]) / L2, 0.0, 1.0)
    Fx, Fy = APx - t * AB[..., 0], APy - t * AB[..., 1]
    d = np.sqrt(np.min(Fx * Fx + Fy * Fy, axis=1))
    cr = E[..., 0] * (py - T[..., 1]) - E[..., 1] * (px - T[..., 0])    # (k, 4 triangles, 3 edges)
    inside = np.any((np.all(cr >= 0, axis=2) | np.all(cr <= 0, axis=2)) & solid, axis=1)
    return np.where(inside, 0.0, d)


@dataclass(frozen=True)
class Joint:
    """The meeting of piece ``index`` and piece ``index + 1`` at arc length ``s`` (m).

    ``position_gap`` (m) is the distance between the end of one and the start of the next, ``heading_jump``
    (rad, wrapped to [-pi, pi)) and ``curvature_jump`` (1/m) the change across the joint.
    """

    index: int
    s: float
    position_gap: float
    heading_jump: float
    curvature_jump: float


class Path:
    """Consecutive pieces; ``s`` runs from 0 at the first piece's start to ``length`` at the last's end.

    The pieces are expected to join end to start; ``joints()`` reports how well they do (a path made by a
    method is graded by the benchmark, not trusted).
    """

    def __init__(self, pieces: Iterable[Piece]):
        self.pieces: tuple[Piece, ...] = tuple(pieces)
        if not self.pieces:
            raise GeometryError("a Path needs at least one piece")
        for p in self.pieces:
            # the exact type first: ABC isinstance costs more than the rest of a planner's Path
            if type(p) not in _PIECE_TYPES and not isinstance(p, Piece):
                raise GeometryError(f"a Path is made of Piece objects, got {type(p).__name__}")

    @cached_property
    def _offsets(self) -> np.ndarray:
        # computed on first use: a planner builds a Path cheaply, the benchmark pays for arc lengths (the
        # Béziers' quadratures all together: the same values as piece by piece)
        from .batch import prime_lengths

        prime_lengths([p for p in self.pieces if type(p) in _BEZIER_TYPES])
        lengths = np.array([p.length for p in self.pieces], dtype=float)
        if not np.all(np.isfinite(lengths)):
            raise GeometryError("every piece of a Path must have a finite length")
        return np.concatenate([[0.0], np.cumsum(lengths)])

    @classmethod
    def from_polyline(cls, points: Sequence) -> Path:
        """Straight lines through the points (m); repeated consecutive points are an error."""
        pts = np.asarray(points, dtype=float)
        return cls(Line(pts[i], pts[i + 1]) for i in range(len(pts) - 1))

    def translated(self, offset) -> Path:
        """The same path moved by ``offset`` (dx, dy) (m), piece by piece (``Piece.translated``)."""
        return Path(p.translated(offset) for p in self.pieces)

    def __repr__(self) -> str:
        return f"Path({len(self.pieces)} pieces, length={self.length:.6g} m)"

    def __len__(self) -> int:
        return len(self.pieces)

    @property
    def length(self) -> float:
        """Total arc length (m)."""
        return float(self._offsets[-1])

    @property
    def offsets(self) -> np.ndarray:
        """Arc length (m) at the start of each piece, and the total length last."""
        return self._offsets.copy()

    @property
    def start(self) -> np.ndarray:
        return self.pieces[0].start

    @property
    def end(self) -> np.ndarray:
        return self.pieces[-1].end

    @property
    def start_heading(self) -> float:
        return self.pieces[0].start_heading

    @property
    def end_heading(self) -> float:
        return self.pieces[-1].end_heading

    # -- evaluation at arc length ---------------------------------------------------------------------
    def _locate(self, s: np.ndarray) -> np.ndarray:
        idx = np.searchsorted(self._offsets, s, side="right") - 1
        return np.clip(idx, 0, len(self.pieces) - 1)

    def _eval(self, s, attr: str, width: int) -> np.ndarray:
        s = np.clip(np.atleast_1d(np.asarray(s, dtype=float)), 0.0, self.length)
        idx = self._locate(s)
        out = np.empty((s.shape[0], width)) if width > 1 else np.empty(s.shape[0])
        for k in np.unique(idx):
            m = idx == k
            out[m] = getattr(self.pieces[k], attr)(s[m] - self._offsets[k])
        return out

    def point_at(self, s) -> np.ndarray:
        """Points (n, 2) in metres at arc lengths s (m)."""
        return self._eval(s, "point_at", 2)

    def heading_at(self, s) -> np.ndarray:
        """Headings (rad, CCW from +x) at arc lengths s (m)."""
        return self._eval(s, "heading_at", 1)

    def curvature_at(self, s) -> np.ndarray:
        """Signed curvature (1/m) at arc lengths s (m)."""
        return self._eval(s, "curvature_at", 1)

    def stations(self, step: float) -> np.ndarray:
        """Arc lengths evenly spaced no more than ``step`` metres apart, both ends included."""
        if not (isinstance(step, (int, float, np.floating)) and math.isfinite(step) and step > 0):
            raise GeometryError(f"sampling step must be a finite number > 0 m, got {step!r}")
        n = max(int(math.ceil(self.length / step - 1e-12)), 1) + 1
        return np.linspace(0.0, self.length, n)

    def sample(self, step: float) -> np.ndarray:
        """Points (N, 2) evenly spaced in arc length, at most ``step`` m apart, including both ends."""
        return self.point_at(self.stations(step))

    def curvature(self, step: float) -> np.ndarray:
        """Signed curvature (1/m) at the points returned by ``sample(step)``."""
        return self.curvature_at(self.stations(step))

    def headings(self, step: float) -> np.ndarray:
        """Headings (rad) at the points returned by ``sample(step)``."""
        return self.heading_at(self.stations(step))

    # -- exact extrema ---------------------------------------------------------------------------------
    @cached_property
    def _piece_maxima(self) -> tuple[list[float], list[float]]:
        """Per piece its exact max |curvature| (1/m) and max |d curvature / ds| (1/m^2): lines, arcs and other
        pieces by their own methods, all Béziers together (``batch.curvature_maxima``, equal to their own
        methods bit for bit). No piece is skipped on a sampled bound: near a cusp a peak can exceed every
        sample by far."""
        from .batch import curvature_maxima

        k = [0.0] * len(self.pieces)
        r = [0.0] * len(self.pieces)
        bez = [i for i, p in enumerate(self.pieces) if isinstance(p, Bezier)]
        if bez:
            kb, rb = curvature_maxima([self.pieces[i] for i in bez])
            for j, i in enumerate(bez):
                k[i], r[i] = float(kb[j]), float(rb[j])
        for i, p in enumerate(self.pieces):
            if not isinstance(p, Bezier):
                k[i], r[i] = p.max_abs_curvature(), p.max_abs_curvature_rate()
        return k, r

    def max_curvature(self) -> float:
        """Exact maximum |curvature| (1/m) over the continuous path, piece by piece (the first of equal or
        NaN-incomparable values as Python's ``max`` keeps it)."""
        return max(self._piece_maxima[0], default=0.0)

    def max_curvature_rate(self) -> float:
        """Maximum |d curvature / ds| (1/m^2) inside the pieces (jumps at joints are in ``joints()``)."""
        return max(self._piece_maxima[1], default=0.0)

    def project(self, point, s_min: float = 0.0, s_max: float | None = None) -> tuple[float, float]:
        """Closest point of the continuous path to ``point``: (s, distance) in metres.

        ``s_min``/``s_max`` restrict the search to a window of arc length (exact over the part of the path
        inside it), which lets a tracker follow a path that comes back near itself.

        The pieces are visited in the order of their distance lower bounds (``_lower_bounds``), nearest
        first, and the search stops at the first bound that reaches the best distance found (no later
        piece can be nearer). Tie rule: of pieces at the same least distance, the first in path order
        gives s (the answer of a scan in path order that keeps the first strict improvement).
        """
        p = np.asarray(point, dtype=float)
        s_max = self.length if s_max is None else s_max
        best, best_k = (math.inf, math.inf), len(self.pieces)
        lb = self._lower_bounds(p)
        for k in np.argsort(lb, kind="stable").tolist():
            if lb[k] >= best[1]:
                break
            a, b = self._offsets[k], self._offsets[k + 1]
            if b < s_min or a > s_max:
                continue
            piece = self.pieces[k]
            if a >= s_min and b <= s_max:
                s_loc, d = piece.project(p)
            else:  # piece partly inside the window: exact over its part in the window
                lo, hi = max(a, s_min) - a, min(b, s_max) - a
                s_loc, d = piece.project_window(p, lo, hi)
            if d < best[1] or (d == best[1] and k < best_k):
                best, best_k = (float(a + s_loc), float(d)), k
        return best

    def min_distance(self, point) -> float:
        """Exact minimum distance (m) from ``point`` to the continuous path.

        The least of the pieces' exact distances, visiting the pieces in the order of their cheap lower
        bounds (``_lower_bounds``) and stopping at the first bound that reaches the best distance found (no
        later piece can be nearer): usually one or two exact distances, whatever the path's length."""
        p = np.asarray(point, dtype=float)
        best = math.inf
        lb = self._lower_bounds(p)
        for i in np.argsort(lb, kind="stable").tolist():
            if lb[i] >= best:
                break
            best = min(best, self.pieces[i].min_distance(p))
        return best

    @cached_property
    def _bound_data(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per piece: a kind code (0 segment, 1 disc or circle, 2 none), and its numbers: a segment's ends
        (ax, ay, bx, by); for an arc its circle (cx, cy, r), for a Bézier the disc (cx, cy, r) holding its
        control points."""
        n = len(self.pieces)
        kind, segs, discs = np.full(n, 2), np.zeros((n, 4)), np.zeros((n, 3))
        for i, piece in enumerate(self.pieces):
            if isinstance(piece, Line):
                kind[i] = 0
                segs[i] = (*piece.start, *piece.end)
            elif isinstance(piece, Arc):
                kind[i] = 1
                discs[i] = (*piece.center, -piece.radius)  # negative: a circle, |d - r|
            elif isinstance(piece, Bezier):
                kind[i] = 1
                c, r = piece._bound
                discs[i] = (c[0], c[1], r)
        return kind, segs, discs

    @cached_property
    def _hulls(self) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, ...]]:
        """The cubic Béziers' indices, control points (k, 4, 2) (m) and their ``_hull_data``: each curve lies in
        the convex hull of its control points, a tighter bound than the disc holding them."""
        idx = [i for i, p in enumerate(self.pieces) if isinstance(p, Bezier) and p.degree == 3]
        pts = np.array([self.pieces[i].P for i in idx]) if idx else np.zeros((0, 4, 2))
        return np.array(idx, dtype=int), pts, _hull_data(pts)

    def _lower_bounds(self, p: np.ndarray) -> np.ndarray:
        """A lower bound (m) on the distance from ``p`` to each piece: the distance to a line's segment, to an
        arc's full circle, to the disc holding a Bézier's control points (-inf for other pieces), lowered by
        1e-9 relative so that round-off never makes it exceed the piece's exact distance."""
        kind, segs, discs = self._bound_data
        lb = np.full(len(kind), -np.inf)
        A, B = segs[:, :2], segs[:, 2:]
        AB = B - A
        L2 = np.einsum("ij,ij->i", AB, AB)
        with np.errstate(invalid="ignore", divide="ignore"):
            t = np.clip(np.einsum("ij,ij->i", p - A, AB) / np.where(L2 > 0, L2, 1.0), 0.0, 1.0)
        d_seg = np.hypot(*(A + t[:, None] * AB - p).T)
        dc = np.hypot(discs[:, 0] - p[0], discs[:, 1] - p[1])
        d_disc = np.where(discs[:, 2] < 0, np.abs(dc + discs[:, 2]), dc - discs[:, 2])
        lb = np.where(kind == 0, d_seg, np.where(kind == 1, d_disc, lb))
        idx, Q, data = self._hulls
        if len(idx):
            lb[idx] = np.maximum(lb[idx], _hull_distance(Q, p, data))
        return lb - 1e-9 * (np.abs(lb) + 1.0)

    def obstacle_distances(self, obstacles) -> np.ndarray:
        """Exact minimum distance (m) from the continuous path to each obstacle's centre (objects with a
        ``center``; e.g. ``scenarios.Obstacle``)."""
        return np.array([self.min_distance(o.center) for o in obstacles], dtype=float)

    def clearance(self, obstacles, physical: bool = False) -> float:
        """Exact clearance (m): the least distance from the continuous path to any obstacle's safety circle
        (``safety_radius``), or to its physical circle (``radius``) with ``physical=True``; negative inside,
        +inf without obstacles, NaN if a distance is NaN (never silently dropped)."""
        if not obstacles:
            return math.inf
        radii = [o.radius if physical else o.safety_radius for o in obstacles]
        return float(np.min(self.obstacle_distances(obstacles) - radii))

    def joints(self) -> list[Joint]:
        """Position gap (m), heading jump (rad) and curvature jump (1/m) at every joint between pieces."""
        from .batch import end_curvatures

        # the Béziers' end curvatures all together (the floats of their start_/end_curvature)
        bez = [i for i, p in enumerate(self.pieces) if type(p) in _BEZIER_TYPES]
        kb = end_curvatures([self.pieces[i] for i in bez]) if bez else np.zeros((0, 2))
        k_end = dict(zip(bez, kb.tolist(), strict=True))

        def start_k(i: int) -> float:
            return k_end[i][0] if i in k_end else self.pieces[i].start_curvature

        def end_k(i: int) -> float:
            return k_end[i][1] if i in k_end else self.pieces[i].end_curvature

        out = []
        for k in range(len(self.pieces) - 1):
            a, b = self.pieces[k], self.pieces[k + 1]
            gap = float(np.hypot(*(b.start - a.end)))
            dh = float(wrap_angle(b.start_heading - a.end_heading))
            dk = float(start_k(k + 1) - end_k(k))
            out.append(Joint(k, float(self._offsets[k + 1]), gap, dh, dk))
        return out

    @cached_property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounding box (lower, upper) of a dense sample (for plots)."""
        pts = self.sample(max(self.length / 2000.0, 1e-6))
        return pts.min(axis=0), pts.max(axis=0)
