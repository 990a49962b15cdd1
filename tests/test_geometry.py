"""The geometry home against closed forms, quadrature and dense sampling."""

import math

import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st
from scipy.integrate import quad
from scipy.interpolate import BSpline

from methods.geometry import (
    Arc,
    Bezier,
    BSplineCurve,
    CubicBezier,
    GeometryError,
    Line,
    Path,
    bspline_to_path,
    clamped_knots,
    unchecked,
)

coord = st.floats(-100, 100, allow_nan=False)
point = st.tuples(coord, coord)


def test_arc_curvature_length_and_end_pose_closed_form():
    R, sweep = 7.5, -2.0
    a = Arc([1.0, 2.0], R, 0.3, sweep)
    assert a.length == pytest.approx(R * 2.0, rel=1e-15)
    assert np.all(a.curvature_at(np.linspace(0, a.length, 9)) == pytest.approx(-1 / R, rel=1e-15))
    assert a.max_abs_curvature() == pytest.approx(1 / R)
    end_angle = 0.3 + sweep
    assert a.end == pytest.approx([1 + R * math.cos(end_angle), 2 + R * math.sin(end_angle)], abs=1e-12)
    # clockwise arc: heading is the radius angle minus pi/2
    assert math.cos(a.end_heading - (end_angle - math.pi / 2)) == pytest.approx(1.0)


@given(st.floats(0.01, 10), st.floats(-math.pi, math.pi), st.floats(0.1, 50), point)
@settings(max_examples=60, deadline=None)
def test_arc_from_pose_starts_at_pose(kappa, heading, length, p):
    for sign in (1, -1):
        a = Arc.from_pose(p, heading, sign * kappa, length)
        assert a.start == pytest.approx(p, abs=1e-9)
        assert math.cos(a.start_heading - heading) == pytest.approx(1.0, abs=1e-12)
        assert a.length == pytest.approx(length, rel=1e-12)
        # the heading turns by curvature x length
        turned = a.end_heading - a.start_heading
        assert math.cos(turned - sign * kappa * length) == pytest.approx(1.0, abs=1e-9)


@given(point, point, point)
@settings(max_examples=100, deadline=None)
def test_line_distance_closed_form(p0, p1, q):
    p0, p1, q = map(np.array, (p0, p1, q))
    if np.hypot(*(p1 - p0)) < 1e-3:
        return
    seg = Line(p0, p1)
    u = (p1 - p0) / np.linalg.norm(p1 - p0)
    t = np.dot(q - p0, u)
    if 0 <= t <= seg.length:
        expected = abs(u[0] * (q - p0)[1] - u[1] * (q - p0)[0])
    else:
        expected = min(np.linalg.norm(q - p0), np.linalg.norm(q - p1))
    assert seg.min_distance(q) == pytest.approx(expected, abs=1e-9)


@given(point, st.floats(0.5, 30), st.floats(-math.pi, math.pi), st.floats(0.05, 6.2), point)
@settings(max_examples=100, deadline=None)
def test_arc_distance_matches_dense_sampling(c, R, a0, sweep, q):
    for sgn in (1, -1):
        arc = Arc(c, R, a0, sgn * sweep)
        dense = arc.point_at(np.linspace(0, arc.length, 20001))
        d_dense = np.min(np.hypot(*(dense - q).T))
        d = arc.min_distance(q)
        assert d <= d_dense + 1e-12
        assert d == pytest.approx(d_dense, abs=arc.length / 20000 + 1e-9)


def test_arc_distance_closed_form_inside_span():
    arc = Arc([0, 0], 5.0, 0.0, math.pi)
    assert arc.min_distance([0, 2]) == pytest.approx(3.0)  # on the span, inside
    assert arc.min_distance([0, 9]) == pytest.approx(4.0)  # on the span, outside
    assert arc.min_distance([0, -3]) == pytest.approx(math.hypot(5, 3))  # off the span: an end point
    assert arc.min_distance([0, 0]) == pytest.approx(5.0)


bez_pts = st.lists(point, min_size=4, max_size=4).map(np.array)


@pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")  # convergence is asserted below
@given(bez_pts)
@example(np.array([(1.0, 1.0), (8.0, 0.0), (0.0, 1.0), (0.0, 1.0)]))  # P2 = P3: speed 0 at t = 1
@example(np.array([(0.0, 0.0), (0.0, 0.0078125), (16.0, 0.0), (0.0, 0.0)]))  # a near-cusp at t = 2/3
@example(np.array([(1.0, 0.0), (0.0, 0.0), (36.0, 1.0), (0.0, 0.0)]))  # speed 9e-3 at t = 0.665
@settings(max_examples=60, deadline=None)
def test_bezier_length_against_adaptive_quadrature(P):
    b = CubicBezier(P)
    if b.length < 1e-3:
        return
    # independent reference: |B'|^2 is a quartic; fit it exactly from samples of the derivative, and give
    # its stationary points (where a near-cusp puts a kink in the speed) to the adaptive quadrature
    t = np.linspace(0, 1, 9)
    d = 3 * (1 - t)[:, None] ** 2 * (P[1] - P[0]) + 6 * (t * (1 - t))[:, None] * (P[2] - P[1]) \
        + 3 * (t ** 2)[:, None] * (P[3] - P[2])
    quartic = np.polynomial.Polynomial.fit(t, (d ** 2).sum(axis=1), 4, domain=[0, 1], window=[0, 1])
    # (a stationary point at an end, e.g. P2 = P3, is one already: a break 1e-15 inside it starves quad)
    pts = [r.real for r in quartic.deriv().roots() if abs(r.imag) < 1e-9 and 1e-6 < r.real < 1 - 1e-6]
    # one quad per interval between them, with geometric sub-breaks on either side (a near-cusp minimum
    # is a near-kink: sqrt(a (t - t0)^2 + eps^2) bends on the scale eps, which quad alone cannot find)
    near = [r + sg * 10.0 ** -k for r in pts for sg in (-1.0, 1.0) for k in range(1, 8)]
    edges = sorted({0.0, 1.0, *pts, *(x for x in near if 0.0 < x < 1.0)})
    parts = [quad(lambda x: b.speed_t(x)[0], a, c, epsabs=1e-14, epsrel=1e-14, limit=2000)
             for a, c in zip(edges, edges[1:], strict=False)]
    ref, err = sum(p[0] for p in parts), sum(p[1] for p in parts)
    assert err <= 1e-9 * max(ref, 1.0)  # the reference itself is converged
    assert b.length == pytest.approx(ref, rel=1e-8)
    # and the polyline through dense points is never longer than the curve
    chord = np.hypot(*np.diff(b.point_t(np.linspace(0, 1, 20001)), axis=0).T).sum()
    assert chord <= b.length * (1 + 1e-12)


@given(bez_pts, point)
@example(np.array([(0.0, -4.0), (0.0, 0.0), (0.0, 0.0), (0.0, 1e-07)]), (0.0, 0.0))  # slow through q
@example(np.array([(11.0, -2.0), (0.0, 0.0), (0.0, 0.0), (0.0, 1e-07)]), (0.0, 0.0))  # a root the roots miss
@settings(max_examples=80, deadline=None)
def test_bezier_distance_is_exact_minimum(P, q):
    b = CubicBezier(P)
    t = np.linspace(0, 1, 200001)
    d_dense = np.min(np.hypot(*(b.point_t(t) - q).T))
    d = b.min_distance(q)
    assert d <= d_dense + 1e-9
    # the dense grid can only overestimate, by at most its spacing times the speed
    assert d >= d_dense - np.max(b.speed_t(t)) / 200000 - 1e-9


@given(bez_pts)
@example(np.array([(0.0, 0.0), (31.0, 0.0), (30.0, 85.0), (4.0, 90.0)]))  # a narrow peak grids missed
@example(np.array([(17.0, 0.0), (0.0, 0.0), (0.0, 0.0), (0.0, 1e-05)]))  # a root far off its peak
@settings(max_examples=60, deadline=None)
def test_bezier_max_curvature_bounds_dense_samples(P):
    b = CubicBezier(P)
    k_dense = np.max(np.abs(b.curvature_t(np.linspace(0, 1, 200001))))
    if not np.isfinite(k_dense):
        return  # an exact cusp: curvature is unbounded
    k = b.max_abs_curvature()
    assert k >= k_dense * (1 - 1e-12)  # the exact maximum is never below a sample
    speed = b.speed_t(np.linspace(0, 1, 2001))
    if speed.min() > 1e-2 * speed.mean():  # away from near-cusps the dense grid resolves the peak
        assert k <= k_dense * (1 + 1e-4) + 1e-12


@given(bez_pts)
@example(np.array([(0.0, 0.0), (31.0, 0.0), (30.0, 85.0), (4.0, 90.0)]))
@example(np.array([(34.0, 0.0), (1.0, 1.0), (0.0, 0.0), (0.0, 0.25)]))  # a degree-9 root 1e-6 off its peak
@settings(max_examples=60, deadline=None)
def test_bezier_max_curvature_rate_bounds_dense_samples(P):
    """|dk/ds| at its stationary points: never below a dense sample, and resolved by it away from cusps."""
    b = CubicBezier(P)
    r_dense = np.max(np.abs(b.curvature_rate_t(np.linspace(0, 1, 200001))))
    if not np.isfinite(r_dense):
        return  # an exact cusp
    r = b.max_abs_curvature_rate()
    assert r >= r_dense * (1 - 1e-12)
    speed = b.speed_t(np.linspace(0, 1, 2001))
    if speed.min() > 1e-2 * speed.mean():
        assert r <= r_dense * (1 + 1e-4) + 1e-12


def test_bezier_curvature_closed_form_parabola():
    # A quadratic Bézier (0,0),(1,0),(2,2) is the parabola y = x^2/2: curvature 1/(1+x^2)^(3/2), max 1 at x=0.
    b = Bezier([[0, 0], [1, 0], [2, 2]])
    assert b.max_abs_curvature() == pytest.approx(1.0, rel=1e-12)
    x = b.point_t(0.5)[0, 0]
    assert b.curvature_t(0.5)[0] == pytest.approx(1 / (1 + x * x) ** 1.5, rel=1e-12)


def test_bezier_arclength_inversion_roundtrip():
    b = CubicBezier([[0, 0], [3, 0], [5, 4], [6, 9]])
    s = np.linspace(0, b.length, 101)
    assert b.arclength_t(b.t_at(s)) == pytest.approx(s, abs=1e-11)


def test_sample_spacing_and_ends():
    p = Path([Line([0, 0], [10, 0]), Arc.from_pose([10, 0], 0.0, 0.2, 7.0),
              CubicBezier([[0, 0], [1, 0], [2, 1], [3, 3]])])
    # the Bézier does not start where the arc ends: sampling works on arc length regardless
    pts = p.sample(0.37)
    s = p.stations(0.37)
    assert s[0] == 0.0 and s[-1] == pytest.approx(p.length)
    assert np.all(np.diff(s) <= 0.37 + 1e-12)
    assert np.allclose(np.diff(s), np.diff(s)[0])
    assert pts[0] == pytest.approx([0, 0]) and pts[-1] == pytest.approx([3, 3])
    assert pts.shape == (len(s), 2)
    # spacing along the continuous pieces equals the chord for the line part
    line_part = pts[s <= 10]
    assert np.allclose(np.hypot(*np.diff(line_part, axis=0).T), np.diff(s)[0])
    assert p.curvature(0.37).shape == (len(s),)


def test_joints_report_gap_heading_and_curvature_jumps():
    line = Line([0, 0], [10, 0])
    arc = Arc.from_pose([10, 0], 0.0, 0.25, 3.0)
    off = Line([20, 1], [30, 1])
    j = Path([line, arc, off]).joints()
    assert j[0].position_gap == pytest.approx(0, abs=1e-12)
    assert j[0].heading_jump == pytest.approx(0, abs=1e-12)
    assert j[0].curvature_jump == pytest.approx(0.25)
    assert j[1].position_gap == pytest.approx(np.hypot(*(np.array([20, 1]) - arc.end)))
    assert j[1].heading_jump == pytest.approx(-0.75, abs=1e-12)
    assert j[1].curvature_jump == pytest.approx(-0.25)


def test_path_project_window_and_min_distance():
    # a hairpin: the far leg passes near the start
    p = Path.from_polyline([[0, 0], [10, 0], [10, 1], [0, 1]])
    s, d = p.project([2, 0.4])
    assert d == pytest.approx(0.4) and s == pytest.approx(2.0)
    s2, d2 = p.project([2, 0.4], s_min=11.0)
    assert s2 == pytest.approx(11 + 8) and d2 == pytest.approx(0.6)
    assert p.min_distance([5, 3]) == pytest.approx(2.0)


def test_bspline_decomposition_matches_scipy():
    rng = np.random.default_rng(3)
    for degree in (3, 5):
        ctrl = rng.normal(size=(9, 2)) * 10
        knots = clamped_knots(9, degree)
        path = bspline_to_path(knots, degree, ctrl)
        spl = BSpline(knots, ctrl, degree)
        # each Bézier span reproduces the spline (compare at the spans' own parameters)
        breaks = np.unique(knots[degree:-degree])
        for piece, a, b in zip(path.pieces, breaks[:-1], breaks[1:], strict=True):
            t = np.linspace(0, 1, 7)
            assert piece.point_t(t) == pytest.approx(spl(a + (b - a) * t), abs=1e-10)
        curve = BSplineCurve(ctrl, degree)
        assert curve(0.3) == pytest.approx(spl(0.3)[None], abs=1e-12)
        assert curve(0.3, derivative=2) == pytest.approx(spl.derivative(2)(0.3)[None], abs=1e-9)


@pytest.mark.parametrize("bad", [
    lambda: Line([0, 0], [0, 0]),
    lambda: Line([0, np.nan], [1, 0]),
    lambda: Arc([0, 0], 0.0, 0.0, 1.0),
    lambda: Arc([0, 0], 1.0, 0.0, 0.0),
    lambda: CubicBezier([[0, 0], [1, 1], [2, 2]]),
    lambda: Bezier([[0, 0], [np.inf, 1]]),
    lambda: Path([]),
    lambda: Path.from_polyline([[0, 0], [1, 1]]).sample(0.0),
    lambda: Path.from_polyline([[0, 0], [1, 1]]).sample(float("nan")),
])
def test_bad_geometry_raises_typed_error(bad):
    with pytest.raises(GeometryError):
        bad()


def test_windowed_projection_is_exact_over_the_window():
    # the unwindowed foot point lies outside the window: the windowed minimum is elsewhere
    arc = Arc([0, 0], 10.0, 0.0, 1.9 * math.pi)
    q = 12 * np.array([math.cos(1.85 * math.pi), math.sin(1.85 * math.pi)])
    L = arc.length
    path = Path([arc])
    s, d = path.project(q, s_min=0.05 * L, s_max=0.5 * L)
    ss = np.linspace(0.05 * L, 0.5 * L, 200001)
    dense = np.hypot(*(arc.point_at(ss) - q).T)
    assert d == pytest.approx(dense.min(), abs=1e-6)
    assert s == pytest.approx(ss[np.argmin(dense)], abs=1e-3)
    # a Bézier window and a line window against dense sampling
    b = CubicBezier([[0, 0], [10, 10], [20, -10], [30, 0]])
    line = Line([30, 0], [40, 0])
    p2 = Path([b, line])
    rng = np.random.default_rng(0)
    for _ in range(20):
        lo, hi = np.sort(rng.uniform(0, p2.length, 2))
        pt = rng.uniform(-5, 45, 2)
        s, d = p2.project(pt, s_min=lo, s_max=hi)
        ss = np.linspace(lo, hi, 20001)
        dense = np.hypot(*(p2.point_at(ss) - pt).T)
        assert lo - 1e-9 <= s <= hi + 1e-9
        assert d <= dense.min() + 1e-9
        assert d == pytest.approx(dense.min(), abs=(hi - lo) / 20000 * 2 + 1e-9)


def test_clearance_to_obstacles():
    from scenarios import Obstacle

    path = Path.from_polyline([[0, 0], [10, 0]])
    obs = [Obstacle([5, 3], 1.0, 0.5), Obstacle([12, 0], 1.0)]
    assert path.obstacle_distances(obs) == pytest.approx([3.0, 2.0])
    assert path.clearance(obs) == pytest.approx(1.0)  # min(3 - 1.5, 2 - 1)
    assert path.clearance(obs, physical=True) == pytest.approx(1.0)
    assert path.clearance([Obstacle([5, 0.5], 1.0, 1.0)]) == pytest.approx(-1.5)
    assert path.clearance([]) == math.inf


def test_near_cusp_extremes_found_by_a_stress_run():
    """Cases an independent stress run (6000 cubics against exact rational arithmetic) found missed: a
    curvature peak 6.4e-10 from the end, and two near-minima of the distance at two slow points."""
    P = np.array([[18.774517970366944, -21.77406492693298], [29.84555304489976, 49.99193273297426],
                  [-40.848228970747414, -39.00741741526449], [-40.848228888297356, -39.007417295695525]])
    assert CubicBezier(P).max_abs_curvature() == pytest.approx(7.876759532196298e17, rel=1e-3)
    P = np.array([[-27.0648441883892, -51.52130447551276], [-21.340749673004638, 2.5995223335470516],
                  [-29.135278967688624, -71.09708921547727], [-26.155626226149675, -42.92472604910199]])
    d = CubicBezier(P).min_distance((-26.860516705714744, -49.589406126249784))
    assert d == pytest.approx(6.190644458607281e-08, abs=1e-12)  # the dense, refined reference


def test_line_and_arc_arrays_are_read_only_views_of_their_floats():
    """The scalar paths (project) and the array paths (point_at) read one geometry: a caller's array is
    copied, and the piece's own arrays cannot be written."""
    p0, p1 = np.array([0.0, 0.0]), np.array([4.0, 0.0])
    line = Line(p0, p1)
    p0[1] = 5.0  # the caller's array, changed after construction
    assert line.project((2.0, 1.0)) == (2.0, 1.0) and np.array_equal(line.point_at(0.0)[0], [0.0, 0.0])
    c = np.array([1.0, 2.0])
    arc = Arc(c, 2.0, 0.0, math.pi / 2)
    c[0] = -9.0
    assert arc.min_distance((1.0, 2.0)) == pytest.approx(2.0) and np.array_equal(arc.center, [1.0, 2.0])
    for a in (line.p0, line.p1, arc.center, unchecked.line(0.0, 0.0, 1.0, 1.0, 0.0).p1):
        with pytest.raises(ValueError):
            a[0] = 1.0


# -- the unchecked builders give the objects the validated constructors give -----------------------------
_fin = st.floats(-1e3, 1e3, allow_nan=False)


def _same_piece(a, b):
    """Two pieces of the same type with the same geometry, to the last bit (state, ends, samples)."""
    assert type(a) is type(b)
    assert a.length == b.length and a.start_heading == b.start_heading and a.end_heading == b.end_heading
    s = np.linspace(0.0, a.length, 7)
    assert np.array_equal(a.point_at(s), b.point_at(s)) and np.array_equal(a.curvature_at(s), b.curvature_at(s))
    q = (3.0, -2.0)
    assert a.project(q) == b.project(q)


@settings(max_examples=60, deadline=None)
@given(_fin, _fin, st.floats(1e-6, 1e3), st.floats(-math.pi, math.pi))
def test_unchecked_line_is_the_validated_line(x0, y0, length, phi):
    ux, uy = math.cos(phi), math.sin(phi)
    ref = Line((x0, y0), (x0 + length * ux, y0 + length * uy), direction=(ux, uy))
    got = unchecked.line(x0, y0, ref.length, ux, uy)  # the length the constructor measured
    assert got._f == ref._f and got.p1.tolist() == ref.p1.tolist()
    _same_piece(got, ref)


@settings(max_examples=60, deadline=None)
@given(_fin, _fin, st.floats(1e-3, 1e3), st.floats(-math.pi, math.pi),
       st.floats(-6.0, 6.0).filter(lambda x: abs(x) > 1e-6))
def test_unchecked_arc_is_the_validated_arc(cx, cy, r, a0, sweep):
    ref = Arc((cx, cy), r, a0, sweep)
    got = unchecked.arc(cx, cy, r, a0, sweep)
    assert got.center.tolist() == ref.center.tolist() and (got.radius, got.sweep) == (ref.radius, ref.sweep)
    _same_piece(got, ref)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(_fin, _fin), min_size=3, max_size=5, unique=True), _fin, _fin,
       st.floats(-math.pi, math.pi))
def test_unchecked_bezier_is_the_validated_bezier(pts, ox, oy, angle):
    local = np.array(pts, dtype=float)
    assume(np.min(np.hypot(*np.diff(local, axis=0).T)) > 1e-3)
    origin = np.array([ox, oy])
    ref = (CubicBezier if len(pts) == 4 else Bezier)(local, origin=origin, angle=angle)
    got = unchecked.bezier(local.copy(), origin.copy(), angle)
    assert np.array_equal(got.P, ref.P)
    _same_piece(got, ref)
