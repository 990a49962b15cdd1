"""casadi-bspline: exact straight segments, symmetry, dense verification of every ok path, time limit,
several obstacles, pickling. Every check uses the geometry home's exact functions, not the method's info."""

from __future__ import annotations

import math
import pickle
import time

import numpy as np
import pytest

from methods import ParameterError, get_method
from scenarios import Obstacle, Scenario
from scenarios.families import generate


@pytest.fixture(scope="module")
def method():
    m = get_method("casadi-bspline")
    m.setup()
    return m


def check_path(sc: Scenario, path, k_rtol=1e-3, c_tol=1e-3):
    """Independent dense check of a returned path (exact per-piece maxima and distances)."""
    assert path.max_curvature() <= sc.kappa_max * (1.0 + k_rtol)
    for o in sc.obstacles:
        assert path.min_distance(o.center) - o.safety_radius >= -c_tol
    assert np.allclose(path.start, sc.waypoints[0], atol=1e-6)
    assert np.allclose(path.end, sc.waypoints[-1], atol=1e-6)
    assert abs(math.remainder(path.start_heading - sc.start_heading, 2 * math.pi)) < 1e-6
    assert abs(math.remainder(path.end_heading - sc.end_heading, 2 * math.pi)) < 1e-6
    for j in path.joints():  # G2 everywhere: pieces meet in position, heading and curvature
        assert j.position_gap < 1e-6 and abs(j.heading_jump) < 1e-6 and abs(j.curvature_jump) < 1e-4


@pytest.mark.parametrize("far", [None, [50.0, 30.0]])
def test_straight_route_without_obstacle_on_it_is_the_straight_segment(method, far):
    a, b = np.array([3.0, -2.0]), np.array([90.0, 41.0])
    obs = [] if far is None else [Obstacle(far, 3.0, 1.0)]
    sc = Scenario([a, b], obs, 0.5)
    r = method.plan(sc)
    assert r.status == "ok"
    dist = float(np.hypot(*(b - a)))
    assert r.path.length == pytest.approx(dist, rel=1e-6)
    assert r.path.max_curvature() == 0.0


def _mirror_distance(path, reflect) -> float:
    """Largest distance from the reflected samples of ``path`` to the path itself (m)."""
    pts = path.sample(path.length / 400.0)
    return max(path.min_distance(reflect(p)) for p in pts[::8])


def test_symmetric_scenario_gives_a_mirror_symmetric_path(method):
    # straight route, obstacle centred on it: symmetric under x -> 100 - x (with the direction reversed)
    sc = Scenario([[0.0, 0.0], [100.0, 0.0]], [Obstacle([50.0, 0.0], 5.0, 1.0)], 0.5)
    r = method.plan(sc)
    assert r.status == "ok"
    check_path(sc, r.path)
    # the problem and the initial guess (G2CBS fit or detour polyline) are mirror-symmetric, and IPOPT's
    # iterates keep an exact symmetry up to rounding (measured 2e-11 m); 1e-6 m allows for accumulated
    # rounding over refinement rounds while still catching any asymmetric construction (window, guess, fit)
    assert _mirror_distance(r.path, lambda p: np.array([100.0 - p[0], p[1]])) < 1e-6
    # and the detour really goes round the obstacle
    assert np.max(np.abs(r.path.sample(0.5)[:, 1])) > 6.0


def test_reflected_scenario_gives_the_reflected_path(method):
    # obstacle offset to the left of the route -> path passes right; reflecting y -> -y reflects the path
    sc = Scenario([[0.0, 0.0], [120.0, 0.0]], [Obstacle([55.0, 2.0], 5.0, 1.0)], 0.5)
    sm = Scenario([[0.0, 0.0], [120.0, 0.0]], [Obstacle([55.0, -2.0], 5.0, 1.0)], 0.5)
    r, rm = method.plan(sc), method.plan(sm)
    assert r.status == rm.status == "ok"
    assert r.path.length == pytest.approx(rm.path.length, rel=1e-6)
    pts = r.path.sample(r.path.length / 50.0)
    assert max(rm.path.min_distance(np.array([p[0], -p[1]])) for p in pts) < 1e-6
    assert np.min(pts[:, 1]) < 2.0 - 6.0  # passes below, on the side away from the centre
    check_path(sc, r.path)


def test_random_single_scenarios_every_ok_path_verified_dense(method):
    scs = generate("single", 16, seed=11)
    g = get_method("g2cbs")
    n_ok = n_ref = 0
    for sc in scs:
        r = method.plan(sc)
        assert r.status in ("ok", "failed", "infeasible"), r.message
        if r.status == "ok":
            n_ok += 1
            check_path(sc, r.path)
            # its own check is stricter than the (kappa_rtol 1e-6, clearance_tol 1e-6 m)
            assert r.path.max_curvature() <= sc.kappa_max * (1.0 + 1e-6)
        else:
            assert r.message
        n_ref += g.plan(sc).status == "ok"
    # at least as many successes as the corrected G2CBS on this sample, minus one
    assert n_ok >= n_ref - 1 and n_ok >= 12


def test_several_obstacles(method):
    sc = Scenario([[0.0, 0.0], [80.0, 0.0], [80.0, 90.0]],
                  [Obstacle([30.0, 1.0], 4.0, 1.0), Obstacle([50.0, -1.5], 4.0, 1.0), Obstacle([80.0, 45.0], 5.0, 1.0)],
                  0.5)
    r = method.plan(sc)
    assert r.status == "ok", r.message
    check_path(sc, r.path)
    assert r.info["n_obstacles"] == 3


def test_tiny_hang_guard_times_out_quickly_not_hangs():
    m = get_method("casadi-bspline", max_wall_time=1e-4, refine_rounds=0)
    sc = Scenario([[0.0, 0.0], [100.0, 0.0]], [Obstacle([50.0, 0.0], 5.0, 1.0)], 0.5)
    m.setup()
    t0 = time.perf_counter()
    r = m.plan(sc)
    assert time.perf_counter() - t0 < 5.0  # returns, well inside a generous bound: no hang
    # the wall-time limit is only a hang guard: its outcome is its own status, never "failed"
    assert r.status == "timeout"
    assert r.info["ipopt_status"] == "Maximum_WallTime_Exceeded"
    assert "hang guard" in r.message and "Maximum_WallTime_Exceeded" in r.message
    assert r.info["iterations"] >= 0 and r.info["solver_time"] > 0


def test_degree_five_option():
    m = get_method("casadi-bspline", degree=5, n_ctrl=14)
    sc = Scenario([[0.0, 0.0], [100.0, 0.0]], [Obstacle([50.0, 2.0], 5.0, 1.0)], 0.5)
    r = m.plan(sc)
    assert r.status == "ok", r.message
    check_path(sc, r.path)
    assert all(p.degree == 5 for p in r.path.pieces if hasattr(p, "degree") and p.degree > 1)


def test_parameters_validated():
    with pytest.raises(ParameterError):
        get_method("casadi-bspline", colloc_per_ctrl=4)
    with pytest.raises(ParameterError):
        get_method("casadi-bspline", degree=4)


def test_pickle_carries_params_only_and_plans_the_same(method):
    sc = Scenario([[0.0, 0.0], [100.0, 0.0]], [Obstacle([50.0, 1.0], 5.0, 1.0)], 0.5)
    m2 = pickle.loads(pickle.dumps(method))
    assert m2.params == method.params
    r1, r2 = method.plan(sc), m2.plan(sc)
    assert r1.status == r2.status == "ok"
    assert r1.path.length == pytest.approx(r2.path.length, rel=1e-9)


def test_first_waypoint_inside_a_circle_is_infeasible(method):
    sc = Scenario([[0.0, 0.0], [100.0, 0.0]], [Obstacle([1.0, 0.0], 5.0, 1.0)], 0.5)
    r = method.plan(sc)
    assert r.status == "infeasible" and "first waypoint" in r.message


def test_far_apart_obstacles_are_avoided_in_two_windows(method):
    sc = Scenario([[0.0, 0.0], [120.0, 0.0], [120.0, 150.0]],
                  [Obstacle([40.0, 0.5], 5.0, 1.0), Obstacle([120.0, 100.0], 5.0, 1.0)], 1.0)
    r = method.plan(sc)
    assert r.status == "ok", r.message
    assert len(r.info["windows"]) == 2
    check_path(sc, r.path)


def test_obstacle_met_only_by_the_smoothed_corner_is_avoided(method):
    c = np.array([60.0 - 1.8 / math.sqrt(2), 1.8 / math.sqrt(2)])
    sc = Scenario([[0.0, 0.0], [60.0, 0.0], [60.0, 60.0]], [Obstacle(c, 0.5, 0.5)], 0.5)
    r = method.plan(sc)
    assert r.status == "ok", r.message
    check_path(sc, r.path)


def test_assembled_clearance_is_the_exact_clearance_with_many_obstacles(method):
    """The assembled check measures a window's spline only against the obstacles that could lower the least
    clearance found (its control points' bounding disc): the reported clearance is still the whole path's
    exact clearance to every obstacle."""
    obs = [Obstacle((40.0 * (j + 1), 1.0 if j % 2 else -1.0), 3.0) for j in range(4)]
    sc = Scenario([(0.0, 0.0), (200.0, 0.0)], obs, kappa_max=0.5)
    r = method.plan(sc)
    assert r.status == "ok" and len(r.info["windows"]) == 4
    assert r.info["clearance"] == pytest.approx(r.path.clearance(sc.obstacles), rel=1e-12, abs=1e-12)
