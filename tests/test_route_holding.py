"""The methods follow the route (issue 13 item 9): a detour replaces only the waypoints near an obstacle.

``g2cbs`` never merges W0/W3 with, nor cuts, a held waypoint; the spline optimisers' windows never contain
one. Checked against the benchmark's own route-fidelity criterion (``benchmark.fidelity``, an independent
implementation) and against the scenarios that failed it before."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from benchmark.fidelity import fidelity_metrics, route_criterion
from methods import get_method
from methods.g2cbs import corner_d, deflection
from methods.geometry import Path
from methods.holding import NEAR_TURNS, held_excess, held_tolerances, held_waypoints, near_obstacles
from methods.spline.window import WindowError, choose_windows, obstacle_passes, route_stations
from scenarios import Obstacle, Scenario, make_scenario

SEED = 20261212


def test_near_and_held_waypoints_closed_form():
    W = [[0, 0], [50, 0], [50, 50], [100, 50], [100, 0], [60, 0]]
    # safety radius 5, kappa 0.5: near within 5 + 3 / 0.5 = 11 m of the centre (52, 45): W2 (7.3 m)
    obs = [Obstacle([52.0, 45.0], 4.0, 1.0)]
    assert near_obstacles(W, obs, 0.5).tolist() == [False, False, True, False, False, False]
    held = held_waypoints(W, obs, 0.5)
    assert held.tolist() == [False, True, False, True, True, False]  # ends never, W2 near
    # exactly on the boundary counts as near (<=); a U-turn is never held
    on = [Obstacle([50.0, 11.0], 4.0, 1.0)]
    assert near_obstacles([[0, 0], [50, 0], [100, 0]], on, 0.5)[1]
    assert not held_waypoints([[0, 0], [50, 0], [0, 0.0]], [], 0.5)[1]
    assert NEAR_TURNS == 3.0
    with pytest.raises(ValueError, match="kappa_max"):
        near_obstacles(W, obs, 0.0)


def test_obstacle_passes_two_passes_and_one_through_a_waypoint():
    W = [[0.0, 0.0], [100.0, 0.0], [100.0, 10.0], [0.0, 10.0]]
    h = math.sqrt(36.0 - 25.0)  # the circle r 6 at (50, 5) cuts y = 0 and y = 10 at x = 50 -+ h
    p = obstacle_passes(W, [50.0, 5.0], 6.0)
    assert np.array(p) == pytest.approx(np.array([(50 - h, 50 + h), (110 + 50 - h, 110 + 50 + h)]))
    # a circle holding the corner (100, 0): one pass from the first leg into the second
    q = obstacle_passes(W, [99.0, 1.0], 3.0)
    assert len(q) == 1 and q[0][0] < 100.0 < q[0][1]
    assert obstacle_passes(W, [50.0, 30.0], 3.0) == []


def _windows_leave_held_corners_free(sc: Scenario) -> int:
    try:
        wins = choose_windows(sc)
    except WindowError:
        return 0
    W = sc.waypoints
    cum = route_stations(W)
    held = held_waypoints(W, sc.obstacles, sc.kappa_max)
    for k in np.nonzero(held)[0]:
        d = corner_d(deflection(W[k - 1], W[k], W[k + 1]), sc.kappa_max) if \
            deflection(W[k - 1], W[k], W[k + 1]) > 1e-9 else 0.0
        for w in wins:
            assert k not in w.dropped
            # the window ends before the corner zone of W_k begins, or starts after it ends
            assert w.exit_s <= cum[k] - d + 1e-9 or w.entry_s >= cum[k] + d - 1e-9, (sc.name, k)
    return len(wins)


@settings(max_examples=40, deadline=None)
@given(st.sampled_from(["single", "lawnmower", "multi"]), st.integers(0, 400))
def test_windows_never_contain_a_held_waypoint(family, index):
    _windows_leave_held_corners_free(make_scenario(family, SEED, index))


def test_a_pass_inside_a_held_corner_zone_is_refused_with_the_reason():
    # kappa 0.2: the 150-degree corner at (100, 0) has d of about 70 m; the obstacle's pass lies within it
    sc = Scenario([[0.0, 0.0], [100.0, 0.0], [-100.0, 60.0]], [Obstacle([80.0, 0.0], 2.0, 1.0)], 0.2)
    assert held_waypoints(sc.waypoints, sc.obstacles, sc.kappa_max)[1]
    with pytest.raises(WindowError, match="held waypoint 1"):
        choose_windows(sc)


# -- g2cbs: no merge with, no cut of, a held waypoint ------------------------------------------------------
def test_lawnmower_00004_lane_end_kept():
    """Issue 13: W0 merged into waypoint 6, 75.7 m from the safety circle, a 90-degree lane end became a 151-degree
    corner missing the waypoint by 7.81 m."""
    sc = make_scenario("lawnmower", SEED, 4)
    free = get_method("g2cbs", locality="free").plan(sc)
    assert free.status == "ok" and any(g["W0_merged"] for g in free.info["groups"])  # the behaviour before
    assert fidelity_metrics(free.path, sc)["max_waypoint_miss"] == pytest.approx(7.81, abs=0.01)
    local = get_method("g2cbs").plan(sc)
    assert local.status == "ok" and not any(g["W0_merged"] or g["W3_merged"] for g in local.info["groups"])
    f = fidelity_metrics(local.path, sc)
    assert f["route_following"] and f["max_waypoint_miss"] <= 0.52  # only the 90-degree corner cuts (0.51 m)
    # every route waypoint is still a vertex of the smoothed polyline
    wp = np.array(local.info["waypoints"])
    assert all(np.min(np.hypot(*(wp - p).T)) == 0.0 for p in sc.waypoints)


@settings(max_examples=60, deadline=None)
@given(st.sampled_from(["single", "lawnmower", "multi"]), st.integers(0, 10_000))
def test_g2cbs_and_its_followers_pass_every_held_waypoint(family, index):
    sc = make_scenario(family, SEED, index)
    held = held_waypoints(sc.waypoints, sc.obstacles, sc.kappa_max)
    crit = route_criterion(sc)
    assert set(np.nonzero(held)[0]) <= set(crit.checked)  # held = checked, minus U-turns
    for name in ("g2cbs", "dubins-fillet"):
        r = get_method(name).plan(sc)
        if r.status != "ok":
            continue
        if name == "g2cbs":
            replaced = [g["leg"] for g in r.info["groups"] if g["W0_merged"] and held[g["leg"]]]
            replaced += [g["leg"] + 1 for g in r.info["groups"] if g["W3_merged"] and held[g["leg"] + 1]]
            replaced += [c["waypoint"] for c in r.info.get("corner_cuts", []) if held[c["waypoint"]]]
            # a held waypoint is replaced only by the fallback, which must still pass it within tolerance
            assert not replaced or r.info.get("held_fallback"), (sc.name, replaced)
        assert fidelity_metrics(r.path, sc)["route_following"], (name, sc.name)


def test_g2cbs_falls_back_to_a_merge_only_within_the_tolerance():
    """single-00160: the circle comes within 6.36 m of held waypoint 1, too close for a detour that keeps
    its corner; the merge with it passes the waypoint within its tolerance, so it is taken (and said)."""
    sc = make_scenario("single", SEED, 160)
    r = get_method("g2cbs").plan(sc)
    assert r.status == "ok" and r.info.get("held_fallback")
    tol = dict(held_tolerances(sc.waypoints, sc.obstacles, sc.kappa_max))
    assert 1 in tol and r.path.min_distance(sc.waypoints[1]) <= tol[1]
    assert held_excess(r.path, sc.waypoints, sc.obstacles, sc.kappa_max) <= 0.0
    # the benchmark's criterion agrees (its default corridor is the same largest safety radius)
    assert fidelity_metrics(r.path, sc)["route_following"]
    assert get_method("g2cbs", locality="free").plan(sc).status == "ok"  # the fallback is the free search


def test_held_tolerances_closed_form():
    W = [[0.0, 0.0], [100.0, 0.0], [100.0, 100.0]]
    (i, tol), = held_tolerances(W, [Obstacle([50.0, 30.0], 4.0, 1.0)], 0.5)
    cut = 0.5089 * math.tan(math.pi / 4) ** 2 / 0.5  # errata 6: about 0.5089 tan^2(gamma/2) / kappa
    assert i == 1 and tol == pytest.approx(cut + 5.0 + 1e-6, rel=1e-3)
    assert held_tolerances(W, [], 0.5)[0][1] == pytest.approx(cut + 2.0 + 1e-6, rel=1e-3)  # w = 1/kappa
    assert held_excess(Path.from_polyline(W), W, [], 0.5) == pytest.approx(-(cut + 2.0 + 1e-6), rel=1e-3)


# -- the spline optimisers on the scenarios whose windows swallowed lanes and corners before ----------------
@pytest.mark.parametrize("name", ["casadi-bspline", "convex-bspline"])
@pytest.mark.parametrize("family,index", [("lawnmower", 0), ("single", 0), ("multi", 1)])
def test_spline_windows_follow_the_route(name, family, index):
    sc = make_scenario(family, SEED, index)
    before = get_method(name, locality="free").plan(sc)
    assert before.status == "ok" and not fidelity_metrics(before.path, sc)["route_following"]
    r = get_method(name).plan(sc)
    assert r.status == "ok", r.message
    f = fidelity_metrics(r.path, sc)
    assert f["route_following"], f
    route = float(np.sum(np.hypot(*np.diff(sc.waypoints, axis=0).T)))
    assert r.path.length > 0.97 * route  # not shorter than the route by a skipped lane or corner
    assert r.path.max_curvature() <= sc.kappa_max * (1 + 1e-6) and r.path.clearance(sc.obstacles) >= -1e-6
