"""The batched geometry (``methods.geometry.batch``, the sorted ``Path.project``/``min_distance``) against the
per-piece methods it replaces: the same floats, bit for bit, on random and near-cusp Béziers."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from benchmark import fidelity
from methods.geometry import Bezier, Line, Path
from methods.geometry.batch import curvature_maxima, max_abs_curvature_rates, max_abs_curvatures, prime_lengths

coord = st.floats(-50, 50, allow_nan=False)
ctrl = st.lists(st.tuples(coord, coord), min_size=4, max_size=4)


def _same(a, b) -> bool:
    """Equal floats, NaN equal to NaN."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return bool(np.all((a == b) | (np.isnan(a) & np.isnan(b))))


def _near_cusp(P, eps: float) -> np.ndarray:
    """P with its inner control points swapped towards each other: a loop about to close into a cusp (eps
    = the distance left between the hodograph and zero, relative)."""
    P = np.array(P, dtype=float)
    m = 0.5 * (P[1] + P[2])
    P[1], P[2] = m + eps * (P[1] - m), m - eps * (P[1] - m)
    return P


@given(st.lists(ctrl, min_size=1, max_size=8), st.integers(0, 3), st.floats(1e-9, 1e-2))
@settings(max_examples=80, deadline=None)
def test_batched_maxima_equal_the_scalar_ones_bit_for_bit(polys, n_cusp, eps):
    pieces = []
    for k, P in enumerate(polys):
        P = np.array(P)
        if len(np.unique(P, axis=0)) < 2:
            continue
        pieces.append(Bezier(_near_cusp(P, eps) if k < n_cusp else P))
    if not pieces:
        return
    k, r = curvature_maxima(pieces)
    fresh = [Bezier(p.P) for p in pieces]  # no cache shared with the batch
    assert _same(k, [p.max_abs_curvature() for p in fresh])
    assert _same(r, [p.max_abs_curvature_rate() for p in fresh])


def test_batched_maxima_mixed_degrees_cusps_and_flat_pieces():
    rng = np.random.default_rng(7)
    pieces = [Bezier(rng.normal(size=(n + 1, 2)) * 10) for n in (2, 3, 3, 4, 5, 1)]
    pieces.append(Bezier([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]]))     # straight: kappa 0 everywhere
    pieces.append(Bezier([[0.0, 0.0], [2.0, 1.0], [0.0, 1.0], [2.0, 0.0]]))     # an exact cusp at t = 1/2
    pieces.append(Bezier([[0.0, 0.0], [0.0, 0.0], [1.0, 1.0], [2.0, 0.0]]))     # zero speed at an end
    k, r = max_abs_curvatures(pieces), max_abs_curvature_rates(pieces)
    fresh = [Bezier(p.P) for p in pieces]
    assert _same(k, [p.max_abs_curvature() for p in fresh])
    assert _same(r, [p.max_abs_curvature_rate() for p in fresh])
    assert k[6] == 0.0 and math.isinf(k[7])
    # the closed form of a circle-like check: a parabola B(t) = (t, t^2) has its peak 2 at the vertex
    par = Bezier([[0.0, 0.0], [0.5, 0.0], [1.0, 1.0]])
    assert max_abs_curvatures([par])[0] == pytest.approx(2.0, rel=1e-12)


@given(st.lists(ctrl, min_size=1, max_size=10))
@settings(max_examples=80, deadline=None)
def test_primed_lengths_are_the_scalar_quadrature(polys):
    pieces = [Bezier(np.array(P)) for P in polys if len(np.unique(np.array(P), axis=0)) >= 2]
    if not pieces:
        return
    prime_lengths(pieces)
    for p in pieces:
        fresh = Bezier(p.P)
        e, c = fresh._panels
        e2, c2 = p._panels
        assert np.array_equal(e, e2) and np.array_equal(c, c2)
        assert p.length == fresh.length


def test_spiral_like_pieces_are_primed():
    # G2CBS-like spirals (B0, B1, B2 collinear, then a turn): a speed minimum inside or a failed first split
    # leaves a piece to its own quadrature; the rest (16 of these 50) are stored by the batch, equal
    rng = np.random.default_rng(3)
    pieces = []
    for _ in range(50):
        a, b, th = rng.uniform(2, 10), rng.uniform(2, 10), rng.uniform(0.05, 0.8)
        pieces.append(Bezier([[0, 0], [a, 0], [2 * a, 0], [2 * a + b * math.cos(th), b * math.sin(th)]]))
    prime_lengths(pieces)
    primed = [p for p in pieces if "_panels" in p.__dict__]
    assert len(primed) >= 10
    for p in pieces:
        assert p.length == Bezier(p.P).length


def _scan_in_path_order(path: Path, q, s_min=0.0, s_max=None):
    """The projection as a scan in path order keeping the first strict improvement (the old rule)."""
    s_max = path.length if s_max is None else s_max
    best = (math.inf, math.inf)
    off = path.offsets
    for k, piece in enumerate(path.pieces):
        a, b = off[k], off[k + 1]
        if b < s_min or a > s_max:
            continue
        if a >= s_min and b <= s_max:
            s_loc, d = piece.project(q)
        else:
            s_loc, d = piece.project_window(q, max(a, s_min) - a, min(b, s_max) - a)
        if d < best[1]:
            best = (float(a + s_loc), float(d))
    return best


@given(st.lists(ctrl, min_size=1, max_size=6), st.tuples(coord, coord), st.floats(0, 1), st.floats(0, 1))
@settings(max_examples=60, deadline=None)
def test_sorted_projection_equals_the_scan_in_path_order(polys, q, f0, f1):
    pieces, prev = [], None
    for P in polys:
        P = np.array(P)
        if prev is not None:
            P = P - P[0] + prev  # chained: each piece starts where the last ended
        if len(np.unique(P, axis=0)) < 2:
            continue
        pieces.append(Bezier(P))
        prev = P[-1]
    if not pieces:
        return
    path = Path(pieces)
    q = np.array(q)
    assert path.project(q) == _scan_in_path_order(path, q)
    assert path.min_distance(q) == min(p.min_distance(q) for p in pieces)
    lo, hi = sorted((f0 * path.length, f1 * path.length))
    assert path.project(q, lo, hi) == _scan_in_path_order(path, q, lo, hi)


def test_projection_tie_goes_to_the_first_piece_in_path_order():
    # (5, 1) lies 1 m from the first and the third leg: s on the first (5 m), not on the third (17 m)
    path = Path.from_polyline([[0.0, 0.0], [10.0, 0.0], [10.0, 2.0], [0.0, 2.0]])
    assert path.project([5.0, 1.0]) == (5.0, 1.0)
    # reversed, the first piece in path order is the upper leg: s = 5 m there
    back = Path.from_polyline([[0.0, 2.0], [10.0, 2.0], [10.0, 0.0], [0.0, 0.0]])
    assert back.project([5.0, 1.0]) == (5.0, 1.0)
    assert isinstance(path.pieces[0], Line)


@given(st.integers(0, 10_000), st.floats(0.5, 8.0), st.sampled_from([0.05, 0.1, 0.25]))
@settings(max_examples=40, deadline=None)
def test_coarse_route_distances_decide_as_the_full_query(seed, w, step):
    rng = np.random.default_rng(seed)
    pts = np.cumsum(rng.normal(scale=0.3, size=(400, 2)), axis=0)
    tree = cKDTree(pts)
    a, b = pts[0] + rng.normal(scale=3, size=2), pts[-1] + rng.normal(scale=3, size=2)
    L = float(np.hypot(*(b - a)))
    s = np.linspace(0.0, L, max(int(math.ceil(L / step)), 1) + 1)
    q = a[None, :] + s[:, None] * ((b - a) / L)[None, :]
    full, _ = tree.query(q)
    d = fidelity._sample_distances(tree, q, s, w, step)
    assert np.array_equal(d > w, full > w)
    assert np.array_equal(d - 0.5 * step <= w, full - 0.5 * step <= w)
    doubt = (full > w) & (full - 0.5 * step <= w)
    assert np.array_equal(d[doubt], full[doubt])


@given(st.tuples(coord, coord), st.floats(0.1, 100), st.floats(-7, 7), st.floats(-6, 6), st.tuples(coord, coord))
@settings(max_examples=80, deadline=None)
def test_line_and_arc_end_poses_are_the_generic_ones(c, r, a0, sweep, p1):
    from methods.geometry import Arc
    from methods.geometry.piece import Piece

    if abs(sweep) < 1e-6:
        return
    pieces = [Arc(c, r, a0, sweep)]
    if math.hypot(p1[0] - c[0], p1[1] - c[1]) > 1e-6:
        pieces.append(Line(c, p1))
    for p in pieces:
        # (a line's start and end are its own points p0, p1, as before: only its headings are new)
        names = ("start_heading", "end_heading", "start_curvature", "end_curvature")
        for name in names if isinstance(p, Line) else ("start", "end", *names):
            generic = getattr(Piece, name).fget(p)
            assert np.array_equal(getattr(p, name), generic), name


@given(ctrl, st.tuples(coord, coord))
@settings(max_examples=150, deadline=None)
def test_hull_bound_is_a_lower_bound_and_tighter_than_the_disc(P, q):
    from methods.geometry.path import _hull_distance

    P = np.array(P)
    if len(np.unique(P, axis=0)) < 2:
        return
    b = Bezier(P)
    q = np.array(q)
    h = float(_hull_distance(b.P[None], q)[0])
    exact = b.min_distance(q)
    assert h <= exact + 1e-9 * (exact + 1.0)
    # the hull lies inside the disc: never looser, up to round-off
    assert h >= b.distance_lower_bound(q) - 1e-9 * (abs(exact) + 1.0)
    # a point far outside: the bound is the distance to the nearest control-polygon edge or point, > 0
    far = b.P.mean(axis=0) + 1e3
    assert _hull_distance(b.P[None], far)[0] > 0.0


@given(st.lists(ctrl, min_size=1, max_size=8), st.integers(0, 3), st.floats(1e-9, 1e-2))
@settings(max_examples=60, deadline=None)
def test_batched_end_curvatures_are_the_pieces_own(polys, n_cusp, eps):
    from methods.geometry.batch import end_curvatures

    pieces = [Bezier(_near_cusp(np.array(P), eps) if k < n_cusp else np.array(P)) for k, P in enumerate(polys)
              if len(np.unique(np.array(P), axis=0)) >= 2]
    if not pieces:
        return
    k = end_curvatures(pieces)
    assert _same(k[:, 0], [p.start_curvature for p in pieces])
    assert _same(k[:, 1], [p.end_curvature for p in pieces])
