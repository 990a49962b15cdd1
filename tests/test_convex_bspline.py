"""convex-bspline: the certificate (curvature and clearance by the convex-hull property) checked numerically,
independently of the optimiser (scipy's B-spline evaluation on dense grids), on random scenarios."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.interpolate import BSpline

from methods import ParameterError, get_method
from methods.geometry import CubicBezier, Line, Path, clamped_knots
from methods.spline.certificate import bezier_curvature_bound, certificate_bound, verify_path
from methods.spline.common import CLEARANCE_TOL, verify_exact
from methods.spline.convex import ConvexBSpline, Schedule, solve_window, spline_length_estimate
from methods.spline.program import ProgramCache
from methods.spline.window import Window
from scenarios import Obstacle, Scenario

#: what the certificate promises (kappa <= kappa_max, to rounding): tighter than the ok tolerance of
#: methods.spline.common
CERT_RTOL = 1e-9


@pytest.fixture(scope="module")
def method() -> ConvexBSpline:
    m = get_method("convex-bspline")
    m.setup()
    m._ready = True
    return m


def dense_curvature(ctrl: np.ndarray, degree: int = 3, n: int = 20001) -> np.ndarray:
    """|kappa| of the clamped B-spline on a dense u grid, from scipy's own derivatives (independent of
    ``bspline_to_path`` and of the certificate)."""
    spl = BSpline(clamped_knots(len(ctrl), degree), ctrl, degree)
    u = np.linspace(0.0, 1.0, n)
    d1, d2 = spl.derivative(1)(u), spl.derivative(2)(u)
    return np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / np.hypot(d1[:, 0], d1[:, 1]) ** 3


def dense_clearance(ctrl: np.ndarray, obstacles, degree: int = 3, n: int = 20001) -> float:
    spl = BSpline(clamped_knots(len(ctrl), degree), ctrl, degree)
    pts = spl(np.linspace(0.0, 1.0, n))
    return min(float(np.min(np.hypot(*(pts - ob.center).T))) - ob.safety_radius for ob in obstacles)


def check_ok_result(res, sc: Scenario) -> None:
    """Every ok result: exact and dense curvature <= kappa_max (1 + 1e-9), clearance >= -1e-9 m, on the
    spline and on the assembled path; the path starts and ends on the route's ends with its headings."""
    k = sc.kappa_max
    path = res.path
    assert path.max_curvature() <= k * (1 + CERT_RTOL)
    assert np.max(np.abs(path.curvature(0.05))) <= k * (1 + CERT_RTOL)
    for ob in sc.obstacles:
        assert path.min_distance(ob.center) - ob.safety_radius >= -1e-9
        pts = path.sample(0.05)
        assert np.min(np.hypot(*(pts - ob.center).T)) - ob.safety_radius >= -1e-9
    ctrl = res.info.get("ctrl")
    if ctrl is not None:
        assert np.max(dense_curvature(ctrl)) <= k * (1 + CERT_RTOL)
        assert dense_clearance(ctrl, sc.obstacles) >= -1e-9
    assert np.allclose(path.start, sc.waypoints[0], atol=1e-6)
    assert np.allclose(path.end, sc.waypoints[-1], atol=1e-6)
    for j in path.joints():
        assert j.position_gap < 1e-6 and abs(j.heading_jump) < 1e-6
        assert abs(j.curvature_jump) < 1e-6 * max(k, 1.0)  # G2 everywhere (zero-curvature spline ends)
    # the fast rigorous check used inside plan agrees with the exact one
    ok, kb, cl = verify_path(path, sc.obstacles, k)
    assert ok and kb >= path.max_curvature() * (1 - 1e-12)


# -- the certificate itself, on arbitrary control points -----------------------------------------------------
@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(7, 16))
def test_certificate_bounds_the_dense_curvature_of_any_spline(seed, n):
    """The argument of the docstring: on span j, kappa <= max ||S|| / (min Q . t_j)^2 for any unit t_j with
    min Q . t_j > 0. Random control points (a wiggly walk), t_j = the span's mean r' direction."""
    rng = np.random.default_rng(seed)
    steps = rng.normal([3.0, 0.0], [1.0, 1.5], size=(n - 1, 2))
    ctrl = np.concatenate([[[0.0, 0.0]], np.cumsum(steps, axis=0)])
    knots = clamped_knots(n, 3)
    spl = BSpline(knots, ctrl, 3)
    d1 = spl.derivative(1)
    ns = n - 3
    tdir = np.empty((ns, 2))
    for j in range(ns):
        mid = d1(np.linspace(knots[j + 3], knots[j + 4], 9)).mean(axis=0)
        tdir[j] = mid / np.linalg.norm(mid)
    bound = certificate_bound(ctrl, 3, tdir)
    kap = dense_curvature(ctrl, n=ns * 400 + 1)
    u = np.linspace(0.0, 1.0, ns * 400 + 1)
    span = np.minimum((u * ns).astype(int), ns - 1)
    finite = np.isfinite(bound)
    assume(finite.any())  # a span whose r' turns back has no certificate (bound inf): nothing to check there
    for j in np.nonzero(finite)[0]:
        assert np.max(kap[span == j]) <= bound[j] * (1 + 1e-9)


def test_certificate_of_a_straight_spline_is_zero():
    """Collinear control points: r'' parallel to r', curvature 0; the bound is 0 only if r'' = 0, so use
    the uniform-speed spacing of a clamped cubic (0, h/3, h, 2h, ..., 1 - h/3, 1 with h = 1/6)."""
    h = 1 / 6
    x = np.array([0, h / 3, h, 2 * h, 3 * h, 4 * h, 5 * h, 1 - h / 3, 1]) * 10
    ctrl = np.column_stack([x, np.zeros(9)])
    tdir = np.tile([1.0, 0.0], (6, 1))
    assert np.max(certificate_bound(ctrl, 3, tdir)) < 1e-13
    assert np.max(dense_curvature(ctrl)) == 0.0


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(-10, 10), st.floats(-10, 10)), min_size=4, max_size=4))
def test_bezier_bound_is_an_upper_bound_of_the_exact_curvature(pts):
    P = np.array(pts)
    assume(np.min(np.hypot(*np.diff(P, axis=0).T)) > 1e-3)
    b = bezier_curvature_bound(CubicBezier(P))
    if math.isfinite(b):
        assert CubicBezier(P).max_abs_curvature() <= b * (1 + 1e-9)


def test_verify_path_rejects_what_the_exact_check_rejects():
    """A Bézier turning tighter than kappa_max, and one crossing a circle: both checks say no."""
    tight = CubicBezier([[0, 0], [2, 0], [2, 2], [0, 2]])  # max curvature ~ 1.3 1/m
    path = Path([Line([-5, 0], [0, 0]), tight])
    kmax = path.max_curvature()
    for check in (verify_path, verify_exact):
        assert not check(path, (), 0.5 * kmax)[0]
        assert check(path, (), 1.01 * kmax)[0]
    ob = Obstacle([1.0, 1.0], 0.5, 0.4)  # the curve passes ~0.5 m from (1, 1): inside 0.9
    exact = path.min_distance(ob.center) - 0.9
    assert exact < 0
    ok, _, clear = verify_path(path, (ob,), 10.0)
    assert not ok and clear == pytest.approx(exact, abs=1e-12)


# -- the optimiser on hand-made windows ----------------------------------------------------------------------
def straight_window(L: float = 60.0, heading: float = 0.3, obstacles=()) -> tuple[Window, Path]:
    e = np.array([10.0, -5.0])
    t = np.array([math.cos(heading), math.sin(heading)])
    x = e + L * t
    w = Window(entry=e, exit=x, entry_heading=heading, exit_heading=heading, entry_leg=0, exit_leg=0,
               prefix=np.array([e]), suffix=np.array([x]), obstacles=tuple(obstacles), entry_s=0.0, exit_s=L)
    return w, Path.from_polyline([e, x])


def test_no_obstacle_gives_the_straight_chord():
    w, ref = straight_window()
    sol = solve_window(w, 0.5, ref, ProgramCache(3, (1.0, 1e-3, 1e-6), 1e-6), Schedule(alpha=0.85))
    assert sol.status == "ok"
    e, x = w.entry, w.exit
    u = (x - e) / np.linalg.norm(x - e)
    off = (sol.ctrl - e) @ np.array([-u[1], u[0]])
    assert np.max(np.abs(off)) < 1e-6  # every control point on the chord
    assert sol.path.length == pytest.approx(w.chord, rel=1e-7)
    assert sol.path.max_curvature() < 1e-6


def test_no_obstacle_scenario_is_the_straight_route(method):
    sc = Scenario([[0, 0], [100, 0]], [Obstacle([50, 30], 5, 1)], kappa_max=0.5)
    res = method.plan(sc)
    assert res.status == "ok"
    assert res.path.length == pytest.approx(100.0, rel=1e-12)
    assert res.path.max_curvature() == 0.0


def test_obstacle_on_a_straight_window_is_cleared_with_certificate():
    ob = Obstacle([40.0, 4.0], 5.0, 1.0)
    w, ref = straight_window(heading=0.0, obstacles=[ob])
    w = Window(entry=np.array([0.0, 0.0]), exit=np.array([80.0, 0.0]), entry_heading=0.0, exit_heading=0.0,
               entry_leg=0, exit_leg=0, prefix=np.array([[0.0, 0.0]]), suffix=np.array([[80.0, 0.0]]),
               obstacles=(ob,), entry_s=0.0, exit_s=80.0)
    # reference: below the obstacle
    ref = Path.from_polyline([[0, 0], [25, 0], [33, -4], [47, -4], [55, 0], [80, 0]])
    sol = solve_window(w, 0.3, ref, ProgramCache(3, (1.0, 1e-3, 1e-6), 1e-6), Schedule(alpha=0.85))
    assert sol.status == "ok"
    assert sol.path.max_curvature() <= 0.3 * (1 + CERT_RTOL)
    assert np.max(dense_curvature(sol.ctrl)) <= 0.3 * (1 + CERT_RTOL)
    assert sol.path.min_distance(ob.center) >= ob.safety_radius - 1e-9
    assert sol.info["certified_kappa"] <= 0.3
    # the cheap length used to pick among guides agrees with the exact Bézier path's length
    assert spline_length_estimate(sol.ctrl, 3) == pytest.approx(sol.path.length, rel=1e-9)
    # below the obstacle, as the reference
    assert sol.path.point_at(np.array([sol.path.length / 2]))[0][1] < 0


# -- the method on scenarios ------------------------------------------------------------------------------------
@st.composite
def single_obstacle_scenarios(draw):
    L1 = draw(st.floats(50.0, 150.0))
    turn = draw(st.floats(-2.0, 2.0))
    L2 = draw(st.floats(40.0, 120.0))
    heading = draw(st.floats(-math.pi, math.pi))
    W1 = np.array([0.0, 0.0])
    W2 = W1 + L1 * np.array([math.cos(heading), math.sin(heading)])
    W3 = W2 + L2 * np.array([math.cos(heading + turn), math.sin(heading + turn)])
    R = draw(st.floats(3.0, 10.0))
    t = draw(st.floats(0.25, 0.75))
    off = draw(st.floats(-0.9, 0.9))
    n = np.array([-math.sin(heading), math.cos(heading)])
    c = W1 + t * (W2 - W1) + off * R * n
    kappa = draw(st.sampled_from([0.2, 0.5, 1.0, 2.0]))
    return Scenario([W1, W2, W3], [Obstacle(c, R - 1.0, 1.0)], kappa_max=kappa)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(single_obstacle_scenarios())
def test_every_ok_result_is_certified_on_random_scenarios(method, sc):
    res = method.plan(sc)
    assert res.status in ("ok", "infeasible"), res.message
    if res.status == "ok":
        check_ok_result(res, sc)
    else:
        assert res.message


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.integers(0, 10_000))
def test_two_obstacles_are_both_cleared(method, seed):
    rng = np.random.default_rng(seed)
    sc = Scenario([[0, 0], [160, 0]], [Obstacle([60, rng.uniform(-3, 3)], rng.uniform(3, 6), 1.0),
                                      Obstacle([100, rng.uniform(-3, 3)], rng.uniform(3, 6), 1.0)],
                  kappa_max=float(rng.choice([0.5, 1.0])))
    res = method.plan(sc)
    assert res.status in ("ok", "infeasible"), res.message
    if res.status == "ok":
        check_ok_result(res, sc)


def test_mirror_symmetry(method):
    """Reflecting the scenario across the route reflects the path (same length, mirrored points)."""
    a = Scenario([[0, 0], [100, 0]], [Obstacle([50, 2.0], 5, 1)], kappa_max=0.5)
    b = Scenario([[0, 0], [100, 0]], [Obstacle([50, -2.0], 5, 1)], kappa_max=0.5)
    ra, rb = method.plan(a), method.plan(b)
    assert ra.status == rb.status == "ok"
    assert ra.path.length == pytest.approx(rb.path.length, rel=1e-6)
    s = np.linspace(0, ra.path.length, 101)
    pa, pb = ra.path.point_at(s), rb.path.point_at(s)
    assert np.allclose(pa[:, 0], pb[:, 0], atol=1e-4) and np.allclose(pa[:, 1], -pb[:, 1], atol=1e-4)
    assert pa[50, 1] < 0  # away from the obstacle's side


def test_scale_invariance(method):
    """Scaling lengths by k and kappa_max by 1/k scales the path by k (the program is solved in a frame
    scaled by the window, so it is the same problem)."""
    base = Scenario([[0, 0], [80, 0], [80, 60]], [Obstacle([35, 1], 5, 1)], kappa_max=0.5)
    k = 3.0
    big = Scenario(base.waypoints * k, [Obstacle(np.array([35, 1]) * k, 5 * k, 1 * k)], kappa_max=0.5 / k)
    ra, rb = method.plan(base), method.plan(big)
    assert ra.status == rb.status == "ok"
    assert rb.path.length == pytest.approx(k * ra.path.length, rel=1e-5)
    check_ok_result(rb, big)


def test_end_point_at_the_circle_is_infeasible_with_a_reason(method):
    """The last waypoint just outside the safety circle, the route through it: the fixed end controls (the
    G2 end conditions) sit inside the circle, so no certified spline exists in the schedule."""
    sc = Scenario([[0, 0], [60, 0]], [Obstacle([54.3, 2.0], 5, 1)], kappa_max=1.0)
    res = method.plan(sc)
    assert res.status == "infeasible"
    assert "circle" in res.message or "infeasible" in res.message


def test_pickle_drops_the_cache_and_plans_again(method):
    sc = Scenario([[0, 0], [100, 0]], [Obstacle([50, 1.0], 5, 1)], kappa_max=0.5)
    m2 = pickle.loads(pickle.dumps(method))
    assert not hasattr(m2, "_solver")
    r1, r2 = method.plan(sc), m2.plan(sc)
    assert r1.status == r2.status == "ok"
    # the same program rebuilt: equal to the solver's tolerance (a first solve canonicalises afresh)
    assert r2.path.length == pytest.approx(r1.path.length, rel=1e-7)


def test_bad_parameters_are_rejected():
    with pytest.raises(ParameterError):
        get_method("convex-bspline", alpha=1.5)
    with pytest.raises(ParameterError):
        get_method("convex-bspline", degree=2)
    with pytest.raises(ParameterError):
        get_method("convex-bspline", n_ctrl=5)


def test_degree_four_is_certified_too():
    m = get_method("convex-bspline", degree=4, n_ctrl=16, setup_shapes_max=0)
    sc = Scenario([[0, 0], [90, 0], [120, 40]], [Obstacle([45, -1.0], 4, 1)], kappa_max=0.5)
    res = m.plan(sc)
    assert res.status == "ok", res.message
    assert res.path.max_curvature() <= 0.5 * (1 + CERT_RTOL)
    assert np.max(dense_curvature(res.info["ctrl"], degree=4)) <= 0.5 * (1 + CERT_RTOL)
    assert res.path.min_distance(sc.obstacles[0].center) >= 5 - 1e-9


def test_fixed_end_spacing_variant_is_certified_and_ends_on_the_rays():
    m = get_method("convex-bspline", ends="fixed", setup_shapes_max=0)
    sc = Scenario([[0, 0], [100, 0], [130, 50]], [Obstacle([50, 2.0], 5, 1)], kappa_max=0.5)
    res = m.plan(sc)
    assert res.status == "ok", res.message
    check_ok_result(res, sc)
    ctrl = res.info["ctrl"]
    # P0, P1, P2 on the entry ray with |P2 - P1| = 2 |P1 - P0| (end_condition_controls, ratio 2)
    d1, d2 = ctrl[1] - ctrl[0], ctrl[2] - ctrl[1]
    assert abs(d1[1]) < 1e-12 and abs(d2[1]) < 1e-12 and d1[0] > 0
    assert np.hypot(*d2) == pytest.approx(2 * np.hypot(*d1), rel=1e-12)


def test_free_ends_lie_on_the_entry_and_exit_rays(method):
    sc = Scenario([[0, 0], [100, 0], [130, 50]], [Obstacle([50, 2.0], 5, 1)], kappa_max=0.5)
    res = method.plan(sc)
    assert res.status == "ok"
    ctrl = res.info["ctrl"]
    # entry on leg 0 (the x axis), P0..P2 in order along it
    assert np.all(np.abs(ctrl[:3, 1]) < 1e-12) and np.all(np.diff(ctrl[:3, 0]) >= 0)
    # exit: P_{n-3}, P_{n-2}, P_{n-1} collinear along one of the legs, in order
    legs = np.diff(sc.waypoints, axis=0)
    legs = legs / np.hypot(*legs.T)[:, None]
    d = ctrl[-1] - ctrl[-3]
    d = d / np.hypot(*d)
    assert min(abs(d[0] * u[1] - d[1] * u[0]) for u in legs) < 1e-9
    e = ctrl[-2] - ctrl[-3]
    assert abs(e[0] * d[1] - e[1] * d[0]) < 1e-9 and e @ d >= 0


def test_refinement_and_both_guides_stay_certified():
    sc = Scenario([[0, 0], [90, 0], [150, 40]], [Obstacle([45, 1.5], 5, 1)], kappa_max=0.5)
    base = get_method("convex-bspline", setup_shapes_max=0).plan(sc)
    for kw in ({"refine": 2}, {"guides": "all"}):
        res = get_method("convex-bspline", setup_shapes_max=0, **kw).plan(sc)
        assert res.status == "ok", res.message
        check_ok_result(res, sc)
        # both variants only add options the default also has: never much longer (solver tolerance aside)
        assert res.path.length <= base.path.length * (1 + 1e-3)


@pytest.mark.parametrize("seed", [3, 11])
def test_generated_single_family_results_are_certified(method, seed):
    """The benchmark's own random family: every ok result certified; every other one explained."""
    from scenarios.families import generate

    n_ok = 0
    for sc in generate("single", 8, seed):
        res = method.plan(sc)
        assert res.status in ("ok", "infeasible"), res.message
        if res.status == "ok":
            n_ok += 1
            check_ok_result(res, sc)
        else:
            assert res.message
    assert n_ok >= 6  # measured: 193 of 200 ok on seed 0; a collapse would be a regression


# -- the fast paths against their slow references --------------------------------------------------------
def test_direct_clarabel_backend_solves_the_same_program_as_cvxpy():
    """The direct re-solve (CVXPY's compiled parameter map into one persistent Clarabel solver) and
    ``problem.solve(solver=CLARABEL)`` give the same spline, scenario after scenario (the persistent
    solver's data are really replaced each time)."""
    from scenarios.families import generate

    a = get_method("convex-bspline", backend="direct", setup_shapes_max=0)
    b = get_method("convex-bspline", backend="cvxpy", setup_shapes_max=0)
    n_ok = 0
    for sc in generate("single", 6, 5):
        ra, rb = a.plan(sc), b.plan(sc)
        assert ra.status == rb.status, (ra.message, rb.message)
        if ra.status == "ok":
            n_ok += 1
            assert ra.info["ctrl"].shape == rb.info["ctrl"].shape
            scale = np.max(np.abs(rb.info["ctrl"]))
            assert np.max(np.abs(ra.info["ctrl"] - rb.info["ctrl"])) <= 1e-5 * scale
            assert ra.path.length == pytest.approx(rb.path.length, rel=1e-7)
    assert n_ok >= 4


@pytest.mark.parametrize("n, degree, seed", [(7, 3, 0), (36, 3, 1), (12, 4, 2), (9, 5, 3)])
def test_spline_path_pieces_equal_bspline_to_path(n, degree, seed):
    """The cached span maps give the Bézier control points of ``bspline_to_path`` (rounding aside), and
    the pieces join (to the rounding of storing a piece relative to its first point)."""
    from methods.geometry import bspline_to_path
    from methods.spline.convex import spline_path

    ctrl = np.random.default_rng(seed).normal(size=(n, 2)) * 30.0
    fast = spline_path(ctrl, degree)
    slow = bspline_to_path(clamped_knots(n, degree), degree, ctrl)
    assert len(fast.pieces) == len(slow.pieces) == n - degree
    for pf, ps in zip(fast.pieces, slow.pieces, strict=True):
        assert np.max(np.abs(pf.P - ps.P)) <= 1e-12 * 30.0 * n
    for p, q in zip(fast.pieces[:-1], fast.pieces[1:], strict=True):
        assert np.max(np.abs(p.P[-1] - q.P[0])) <= 1e-13 * 30.0 * n
    assert np.array_equal(fast.pieces[0].P[0], ctrl[0])
    assert np.max(np.abs(fast.pieces[-1].P[-1] - ctrl[-1])) <= 1e-13 * 30.0 * n


@settings(max_examples=40, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(-math.pi, math.pi), st.floats(0.1, 3.0))
def test_verify_path_normal_hints_cannot_pass_a_crossing_curve(ang1, ang2, r):
    """Whatever candidate normals are offered, a curve entering the safety circle fails verify_path, and a
    hint never changes the verdict of the exact check."""
    path = Path([CubicBezier([[-4, 0.2], [-1, 0.2], [1, 0.2], [4, 0.2]])])  # passes 0.2 m from (0, 0)
    ob = Obstacle([0.0, 0.0], r, 0.0)
    hints = {0: np.array([[math.cos(ang1), math.sin(ang1)], [math.cos(ang2), math.sin(ang2)], [0.0, 1.0]])}
    exact_ok = verify_exact(path, (ob,), 1.0)[0]
    ok, _, clear = verify_path(path, (ob,), 1.0, hints)
    assert ok == exact_ok == (r <= 0.2 + CLEARANCE_TOL)
    assert clear <= path.min_distance(ob.center) - r + 1e-12
