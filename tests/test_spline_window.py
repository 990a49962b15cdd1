"""The shared avoidance window: entry/exit placement, G2 end controls, assembly."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from methods.g2cbs import corner_d, deflection, smooth
from methods.geometry import Line, Path, bspline_to_path, clamped_knots
from methods.spline.window import (
    Window,
    WindowError,
    assemble,
    choose_window,
    end_condition_controls,
    obstacle_interval,
    path_polyline,
    project_to_route,
    route_stations,
)
from scenarios import Obstacle, Scenario
from scenarios.families import generate


def straight(obstacles, kappa=0.5, L=100.0):
    return Scenario([[0.0, 0.0], [L, 0.0]], obstacles, kappa)


def test_no_obstacle_gives_no_window():
    assert choose_window(straight([])) is None
    # an obstacle well away from the route does not open a window either
    assert choose_window(straight([Obstacle([50.0, 20.0], 5.0, 1.0)])) is None


def test_centred_obstacle_window_on_the_route_with_the_lead():
    sc = straight([Obstacle([50.0, 0.0], 5.0, 1.0)], kappa=0.5)
    w = choose_window(sc, lead_factor=3.0)
    # inflated radius 2 R + 3 / kappa = 12 + 6 = 18 m around the centre, along the route
    assert w.entry == pytest.approx([32.0, 0.0], abs=1e-12)
    assert w.exit == pytest.approx([68.0, 0.0], abs=1e-12)
    assert w.entry_heading == 0.0 and w.exit_heading == 0.0
    assert (w.entry_leg, w.exit_leg) == (0, 0)
    assert w.prefix[0] == pytest.approx([0, 0]) and w.prefix[-1] == pytest.approx(w.entry)
    assert w.suffix[0] == pytest.approx(w.exit) and w.suffix[-1] == pytest.approx([100, 0])
    assert w.obstacles == sc.obstacles
    assert w.chord == pytest.approx(36.0)
    assert w.route.shape == (2, 2)


def test_obstacle_interval_closed_form():
    # circle radius 5 at (50, 3): the line y = 0 is inside for |x - 50| < 4
    assert obstacle_interval([[0, 0], [100, 0]], [50, 3], 5.0) == pytest.approx((46.0, 54.0))
    assert obstacle_interval([[0, 0], [100, 0]], [50, 5], 5.0) is None  # tangent counts as outside


def test_end_waypoint_inside_a_circle_raises():
    with pytest.raises(WindowError, match="first waypoint"):
        choose_window(straight([Obstacle([2.0, 0.0], 5.0, 1.0)]))
    with pytest.raises(WindowError, match="last waypoint"):
        choose_window(straight([Obstacle([99.0, 0.0], 5.0, 1.0)]))


def test_lead_factor_validated():
    with pytest.raises(WindowError, match="lead_factor"):
        choose_window(straight([Obstacle([50.0, 0.0], 5.0, 1.0)]), lead_factor=-1.0)


def test_window_spanning_a_corner_drops_it_and_leaves_the_other_corners_their_d():
    # obstacle just after the corner at (80, 0): the corner lies inside the window and is dropped
    W = [[0.0, 0.0], [80.0, 0.0], [80.0, 60.0], [140.0, 60.0]]
    sc = Scenario(W, [Obstacle([80.0, 8.0], 3.0, 1.0)], 0.5)
    w = choose_window(sc)
    assert 1 in w.dropped and w.entry_leg == 0 and w.exit_leg == 1
    assert w.inner == pytest.approx(np.array([[80.0, 0.0]]))
    d2 = corner_d(deflection(*np.array(W[1:4])), 0.5)
    assert 60.0 - w.exit[1] >= d2 - 1e-9  # room for the G2CBS corner at (80, 60)
    # the suffix (exit, (80, 60), (140, 60)) is smoothable
    smooth(w.suffix, 0.5)


def test_entry_inside_a_corner_zone_moves_before_the_corner():
    # corner at (60, 0) turning 90 degrees; the obstacle on the second leg close to the corner puts the raw
    # entry within d after the corner: it must move to d before it
    W = [[0.0, 0.0], [60.0, 0.0], [60.0, 100.0]]
    kappa = 0.5
    d1 = corner_d(math.pi / 2, kappa)
    sc = Scenario(W, [Obstacle([60.0, 30.0], 3.0, 1.0)], kappa)
    w = choose_window(sc, lead_factor=0.1)
    # raw entry at y = 30 - (2*4 + 0.2) = 21.8 >= d1 (3.175 m): stays on leg 1
    assert w.entry_leg == 1 and w.entry[1] == pytest.approx(30.0 - 8.2)
    assert 2.3 < d1 < 3.8  # eq. (19): c4 tan(45°) / (kappa cos 45°), about 3.17 m
    sc2 = Scenario(W, [Obstacle([60.0, 10.5], 3.0, 1.0)], kappa)
    w2 = choose_window(sc2, lead_factor=0.1)
    # raw entry y = 2.3 < d1: moved to d1 before the corner on leg 0
    assert w2.entry_leg == 0 and w2.entry == pytest.approx([60.0 - d1, 0.0])
    assert 1 in w2.dropped


def test_two_obstacles_one_window_covering_both():
    sc = straight([Obstacle([30.0, 0.0], 4.0, 1.0), Obstacle([70.0, 1.0], 4.0, 1.0),
                   Obstacle([50.0, 40.0], 2.0, 0.0)], L=150.0)
    w = choose_window(sc, lead_factor=2.0)
    iv1 = obstacle_interval(sc.waypoints, [30.0, 0.0], 10.0 + 4.0)
    iv2 = obstacle_interval(sc.waypoints, [70.0, 1.0], 10.0 + 4.0)
    assert w.entry_s == pytest.approx(iv1[0]) and w.exit_s == pytest.approx(iv2[1])
    # the far obstacle (34 m from the route, lead 4 + 5 m) is not one the spline must clear
    assert len(w.obstacles) == 2


def test_reference_widens_the_window_to_where_it_leaves_the_route():
    sc = straight([Obstacle([50.0, 0.0], 5.0, 1.0)])
    # a reference leaving the route at x = 20 and rejoining at x = 85 (a polyline is enough here)
    ref = Path.from_polyline([[0, 0], [20, 0], [50, 9], [85, 0], [100, 0]])
    w = choose_window(sc, reference=ref)
    assert w.entry_s == pytest.approx(20.0) and w.exit_s == pytest.approx(85.0)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000))
def test_random_windows_are_on_the_route_before_and_after_every_obstacle(index):
    sc = generate("single", 1, seed=index)[0]
    try:
        w = choose_window(sc)
    except WindowError:
        return
    if w is None:
        return
    W = sc.waypoints
    (s_e, s_x), dist = project_to_route(W, np.array([w.entry, w.exit]))
    assert np.all(dist < 1e-9)
    assert s_e == pytest.approx(w.entry_s, abs=1e-9) and s_x == pytest.approx(w.exit_s, abs=1e-9)
    for ob in w.obstacles:
        iv = obstacle_interval(W, ob.center, ob.safety_radius)
        if iv is not None:
            assert w.entry_s < iv[0] and w.exit_s > iv[1]
    cum = route_stations(W)
    inside = [k for k in range(len(W)) if w.entry_s < cum[k] < w.exit_s]
    assert set(inside) <= set(w.dropped)
    # prefix and suffix hold their corners (the route's own legs permitting)
    try:
        smooth(W, sc.kappa_max)
    except ValueError:
        return
    if len(w.prefix) > 2:
        smooth(w.prefix, sc.kappa_max)
    if len(w.suffix) > 2:
        smooth(w.suffix, sc.kappa_max)


def _window(entry, h_e, exit_, h_x) -> Window:
    e, x = np.asarray(entry, float), np.asarray(exit_, float)
    return Window(e, x, h_e, h_x, 0, 0, e[None], x[None], ())


@settings(max_examples=30, deadline=None)
@given(st.sampled_from([3, 5]), st.integers(7, 14), st.floats(-math.pi, math.pi), st.floats(-math.pi, math.pi),
       st.floats(0.2, 3.0), st.integers(0, 2**31 - 1))
def test_end_controls_give_position_heading_and_zero_curvature(degree, n, h_e, h_x, ratio, seed):
    w = _window([1.0, 2.0], h_e, [40.0, -5.0], h_x)
    head, tail = end_condition_controls(w, n, degree, ratio=ratio)
    rng = np.random.default_rng(seed)
    inner = rng.uniform(-20, 50, size=(n - 6, 2))
    ctrl = np.vstack([head, inner, tail])
    path = bspline_to_path(clamped_knots(n, degree), degree, ctrl)
    assert path.start == pytest.approx(w.entry, abs=1e-9) and path.end == pytest.approx(w.exit, abs=1e-9)
    assert math.remainder(path.start_heading - h_e, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
    assert math.remainder(path.end_heading - h_x, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
    assert abs(path.pieces[0].start_curvature) < 1e-9
    assert abs(path.pieces[-1].end_curvature) < 1e-9


def test_end_controls_validation():
    w = _window([0, 0], 0.0, [10, 0], 0.0)
    with pytest.raises(ValueError, match="n_ctrl"):
        end_condition_controls(w, 5)
    with pytest.raises(ValueError, match="degree"):
        end_condition_controls(w, 8, degree=1)


def test_assemble_is_g2_at_the_spline_joints():
    W = [[0.0, 0.0], [60.0, 0.0], [60.0, 80.0], [120.0, 80.0]]
    sc = Scenario(W, [Obstacle([60.0, 40.0], 4.0, 1.0)], 0.5)
    w = choose_window(sc)
    n = 10
    head, tail = end_condition_controls(w, n, 3)
    inner = np.linspace(head[-1], tail[0], n - 4)[1:-1] + np.array([8.0, 0.0])
    spline = bspline_to_path(clamped_knots(n, 3), 3, np.vstack([head, inner, tail]))
    full = assemble(sc, w, spline)
    assert full.start == pytest.approx(W[0]) and full.end == pytest.approx(W[-1])
    for j in full.joints():
        assert j.position_gap < 1e-9 and abs(j.heading_jump) < 1e-9 and abs(j.curvature_jump) < 1e-8


def test_assemble_with_entry_at_the_first_waypoint():
    w = _window([0.0, 0.0], 0.0, [30.0, 0.0], 0.0)
    w = Window(w.entry, w.exit, 0.0, 0.0, 0, 0, np.array([[0.0, 0.0]]), np.array([[30.0, 0.0], [50.0, 0.0]]), ())
    full = assemble(straight([], L=50.0), w, Path([Line([0, 0], [30, 0])]))
    assert full.length == pytest.approx(50.0)


def test_path_polyline_points_lie_on_the_path():
    p = smooth([[0, 0], [50, 0], [50, 50], [0, 80]], 0.5)
    pts = path_polyline(p)
    assert max(p.min_distance(q) for q in pts[::3]) < 1e-9
    assert pts[0] == pytest.approx(p.start) and pts[-1] == pytest.approx(p.end)


def test_far_apart_obstacles_get_separate_windows_and_near_ones_merge():
    from methods.spline.window import assemble_windows, between, choose_windows

    far = straight([Obstacle([40.0, 0.0], 4.0, 1.0), Obstacle([160.0, 1.0], 4.0, 1.0)], L=200.0)
    ws = choose_windows(far, lead_factor=2.0)
    assert len(ws) == 2 and ws[0].exit_s < ws[1].entry_s
    # each window is the one choose_window gives the obstacle alone
    for w, ob in zip(ws, far.obstacles, strict=True):
        alone = choose_window(far.with_(obstacles=[ob]), lead_factor=2.0)
        assert w.entry_s == pytest.approx(alone.entry_s) and w.exit_s == pytest.approx(alone.exit_s)
    assert between(far, ws[0].exit_s, ws[1].entry_s) == pytest.approx(np.array([ws[0].exit, ws[1].entry]))
    # the single-window rule spans both
    one = choose_window(far, lead_factor=2.0)
    assert one.entry_s == pytest.approx(ws[0].entry_s) and one.exit_s == pytest.approx(ws[1].exit_s)
    # straight "splines" in each window assemble into the straight route
    full = assemble_windows(far, ws, [Path([Line(w.entry, w.exit)]) for w in ws])
    assert full.length == pytest.approx(200.0) and full.start == pytest.approx([0, 0])
    near = straight([Obstacle([40.0, 0.0], 4.0, 1.0), Obstacle([60.0, 1.0], 4.0, 1.0)], L=200.0)
    assert len(choose_windows(near, lead_factor=2.0)) == 1
    assert choose_windows(straight([])) == []
    with pytest.raises(ValueError, match="one spline per window"):
        assemble_windows(far, ws, [])


def test_obstacle_met_only_by_the_smoothed_corner_opens_a_window():
    # centre on the inner bisector of a 90-degree corner, 1.8 m from it: 1.27 m from both legs (outside its
    # 1 m safety circle) but the G2CBS curve cuts the corner by about 1 m at kappa 0.5 (errata 6)
    c = np.array([60.0 - 1.8 / math.sqrt(2), 1.8 / math.sqrt(2)])
    sc = Scenario([[0.0, 0.0], [60.0, 0.0], [60.0, 60.0]], [Obstacle(c, 0.5, 0.5)], 0.5)
    assert float(project_to_route(sc.waypoints, c)[1][0]) > 1.0
    assert smooth(sc.waypoints, 0.5).min_distance(c) < 1.0
    w = choose_window(sc)
    assert w is not None and 1 in w.dropped and w.entry_leg == 0 and w.exit_leg == 1
