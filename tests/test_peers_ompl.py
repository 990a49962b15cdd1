"""The OMPL peers (methods.peers.ompl): exact paths, route following, seeded repeatability, clean output."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

import methods
from methods import ParameterError
from methods.g2cbs import corner_d, smooth
from methods.geometry import Arc, Line
from methods.peers import ompl as peers_ompl
from methods.peers.route import CHECK_REACH, checked
from scenarios import Obstacle, Scenario, make_scenario

pytest.importorskip("ompl")

SMALL = {"ompl-rrtstar": 200, "ompl-bitstar": 500}


def _plan(name, sc, **kw):
    return methods.get_method(name, budget=kw.pop("budget", SMALL[name]), **kw).plan(sc)


def _pieces_key(path):
    """Every defining float of every piece: identical keys mean identical paths."""
    out = []
    for p in path.pieces:
        if isinstance(p, Line):
            out.append(("L", *p.p0.tolist(), *p.p1.tolist()))
        elif isinstance(p, Arc):
            out.append(("A", *p.center.tolist(), p.radius, p.start_angle, p.sweep))
        else:  # the G2CBS corners of the route outside the windows
            out.append(("B", *p.P.ravel().tolist()))
    return out


def _assert_exact_and_safe(path, sc):
    """G1 at every joint, within kappa_max, outside every safety circle: on the exact geometry, and the
    dense samples (an independent look) agree with the exact clearance."""
    joints = path.joints()
    assert max((j.position_gap for j in joints), default=0.0) <= 1e-9
    assert max((abs(j.heading_jump) for j in joints), default=0.0) <= 1e-9
    assert path.max_curvature() <= sc.kappa_max * (1 + 1e-9)
    assert all(isinstance(p, (Line, Arc)) or p.max_abs_curvature() <= sc.kappa_max * (1 + 1e-9)
               for p in path.pieces)
    if sc.obstacles:
        exact = path.clearance(sc.obstacles)
        assert exact >= -1e-9
        pts = path.sample(0.05)
        dense = min(float(np.min(np.hypot(*(pts - o.center).T))) - o.safety_radius for o in sc.obstacles)
        assert exact <= dense + 1e-12
    np.testing.assert_allclose(path.start, sc.waypoints[0], atol=1e-9)
    np.testing.assert_allclose(path.end, sc.waypoints[-1], atol=1e-9)


def _route_following(path, sc):
    """Each checked interior waypoint within cut(gamma, kappa) + w of the path (w: largest safety radius),
    cut measured on the G2CBS corner of minimum d (the corner's own three-point route smoothed)."""
    W = sc.waypoints
    w = max((o.safety_radius for o in sc.obstacles), default=1.0 / sc.kappa_max)
    for i in range(1, len(W) - 1):
        if checked(W[i], sc):
            cut = smooth(W[i - 1:i + 2], sc.kappa_max).min_distance(W[i])
            assert path.min_distance(W[i]) <= cut + w + 1e-6, f"waypoint {i} missed"


def test_straight_route_gives_the_straight_path():
    sc = Scenario([[0.0, 0.0], [80.0, 0.0]], [], kappa_max=0.5, name="straight")
    for name in SMALL:
        r = _plan(name, sc)
        assert r.status == "ok"
        assert len(r.path.pieces) == 1 and isinstance(r.path.pieces[0], Line)
        assert r.path.length == pytest.approx(80.0, abs=1e-12)


@pytest.mark.parametrize("planner", peers_ompl.PLANNERS)
def test_every_ok_path_is_exact_safe_and_follows_the_route(planner):
    budget = {"RRTstar": 200, "InformedRRTstar": 200, "BITstar": 500, "FMT": 2000}[planner]
    scs = [make_scenario("single", seed=20261212, index=i) for i in range(3)]
    scs.append(make_scenario("multi", seed=20261212, index=0))
    n_ok = 0
    for sc in scs:
        r = methods.get_method("ompl-rrtstar", planner=planner, budget=budget).plan(sc)
        assert r.status in ("ok", "failed"), r.message
        if r.status != "ok":
            assert r.message
            continue
        n_ok += 1
        _assert_exact_and_safe(r.path, sc)
        _route_following(r.path, sc)
        assert r.info["ompl_length_mismatch"] < 1e-9  # OMPL's Dubins distance = the rebuilt motion's length
    assert n_ok >= 3


def test_checked_waypoint_near_a_window_keeps_its_g2cbs_corner():
    # corner at (40, 0); obstacle 15 m before it on the first leg: farther than R + 3/kappa = 12 m (checked),
    # nearer than the window's lead 2R + 3/kappa = 18 m: the window is clamped to end where the corner's
    # spirals begin (d of eq. 19 before the corner), so OMPL plans one stretch and the corner keeps its
    # G2CBS spirals
    sc = Scenario([[0.0, 0.0], [40.0, 0.0], [40.0, 60.0]], [Obstacle((25.0, 0.5), 5.0, 1.0)], kappa_max=0.5,
                  name="corner-in-window")
    assert checked(sc.waypoints[1], sc) and 6.0 + CHECK_REACH / 0.5 < 15.0 < 2 * 6.0 + 3 / 0.5
    r = _plan("ompl-bitstar", sc)
    assert r.status == "ok", r.message
    assert len(r.info["queries"]) == 1
    (entry, exit_), = r.info["windows"]
    assert exit_[0] <= 40.0 - corner_d(math.pi / 2, 0.5) + 1e-9  # the window stops before the corner's spirals
    # the corner cut of a 90 deg corner at kappa 0.5 with the minimum d: 0.5089 tan^2(45 deg) / 0.5 (errata 6)
    assert r.path.min_distance(sc.waypoints[1]) == pytest.approx(0.5089 / 0.5, abs=2e-4)
    assert sum(not isinstance(p, (Line, Arc)) for p in r.path.pieces) == 2  # the corner's two spirals
    _assert_exact_and_safe(r.path, sc)
    _route_following(r.path, sc)


def test_seeded_runs_repeat_exactly_whatever_ran_before():
    a_sc = make_scenario("single", seed=20261212, index=1)
    b_sc = make_scenario("single", seed=20261212, index=2)
    for name in SMALL:
        first = _plan(name, a_sc)
        _plan(name, b_sc)  # OMPL's seed generator has moved on in between
        again = _plan(name, a_sc)
        assert first.status == again.status == "ok"
        assert _pieces_key(first.path) == _pieces_key(again.path)
        other = _plan(name, a_sc, seed=7)
        assert other.status == "ok" and _pieces_key(other.path) != _pieces_key(first.path)


_CHILD = """
import json, methods
from scenarios import make_scenario
out = []
for name, budget in (("ompl-rrtstar", 200), ("ompl-bitstar", 500)):
    r = methods.get_method(name, budget=budget).plan(make_scenario("single", seed=20261212, index=1))
    out.append([r.status, r.path.length, r.path.point_at([0.3 * r.path.length, 0.6 * r.path.length]).tolist()])
print(json.dumps(out))
"""


def test_another_process_gives_the_same_paths_and_prints_nothing_else():
    res = subprocess.run([sys.executable, "-c", _CHILD], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert res.stderr == ""  # no RRT* asymmetry warning, no re-seeding notice, no nanobind leak report
    lines = res.stdout.strip().splitlines()
    assert len(lines) == 1
    child = json.loads(lines[0])
    sc = make_scenario("single", seed=20261212, index=1)
    for (name, budget), (status, length, pts) in zip(SMALL.items(), child, strict=True):
        r = methods.get_method(name, budget=budget).plan(sc)
        assert status == r.status == "ok"
        assert length == r.path.length
        assert pts == r.path.point_at([0.3 * length, 0.6 * length]).tolist()


def test_budget_and_planner_parameters():
    with pytest.raises(ParameterError, match="one of"):
        methods.get_method("ompl-rrtstar", planner="PRMstar")
    with pytest.raises(ParameterError, match=">= 1"):
        methods.get_method("ompl-bitstar", budget=0)
    m = methods.get_method("ompl-bitstar", planner="RRTstar")
    assert m.params["planner"] == "RRTstar" and m.label == "ompl-bitstar[planner=RRTstar]"
    # the budget counts collision checks: RRT* (which never stops early under a path-length objective) ends
    # at its first termination check past it, within one iteration's checks
    sc = make_scenario("single", seed=20261212, index=1)
    evals = []
    for budget in (150, 300):
        q = _plan("ompl-rrtstar", sc, budget=budget).info["queries"][0]
        assert budget < q["checks"] <= budget + 100
        evals.append(q["evaluations"])
    assert evals[1] > evals[0]


def test_no_solution_in_budget_fails_with_the_count():
    # a 1 km turning radius cannot leave a 100 m route round a circle centred on it in a few hundred checks
    sc = Scenario([[0.0, 0.0], [100.0, 0.0]], [Obstacle((50.0, 0.0), 5.0, 1.0)], kappa_max=1e-3, name="tight")
    r = _plan("ompl-bitstar", sc, budget=300)
    assert r.status == "failed" and "collision checks" in r.message


def test_missing_ompl_reports_error_with_install_hint(monkeypatch):
    def boom():
        raise ImportError("No module named 'ompl'")

    monkeypatch.setattr(peers_ompl, "load_ompl", boom)
    r = methods.get_method("ompl-rrtstar").plan(make_scenario("single", seed=20261212, index=0))
    assert r.status == "error" and "pip install ompl" in r.message


def test_bounds_hold_the_section_and_its_circles():
    ob = peers_ompl.load_ompl()["ob"]
    sc = make_scenario("single", seed=20261212, index=0)
    from methods.peers.route import sections
    from methods.spline.window import choose_windows

    sec = sections(sc, choose_windows(sc)[0], 0)[0]
    b = peers_ompl._bounds(ob, sec, sc.obstacles, 8.0)
    lo, hi = np.array(b.low), np.array(b.high)
    for o in sc.obstacles:
        assert np.all(o.center - o.safety_radius - 8.0 >= lo - 1e-12)
        assert np.all(o.center + o.safety_radius + 8.0 <= hi + 1e-12)
    assert np.all(sec.route >= lo + 8.0 - 1e-9) and np.all(sec.route <= hi - 8.0 + 1e-9)
    assert math.isfinite(float(hi[0] - lo[0]))


@pytest.mark.parametrize("name", ["ompl-bitstar", "ompl-rrtstar"])
def test_a_heading_of_exactly_pi_is_inside_the_state_space(name):
    # a route along -x starts and ends at heading pi, just outside OMPL's SO(2) range [-pi, pi): BIT* used to
    # discard such a start state and wait for a valid one until its hang guard (60 s, no CPU)
    sc = Scenario([[200.0, 0.0], [100.0, 0.0], [0.0, 0.0]], [Obstacle((150.0, 1.0), 5.0, 1.0)], kappa_max=0.5)
    assert sc.start_heading == math.pi
    assert peers_ompl._so2(math.pi) == -math.pi and peers_ompl._so2(-math.pi) == -math.pi
    assert peers_ompl._so2(0.5) == 0.5
    r = methods.get_method(name, budget=SMALL[name], hang_guard=10.0).plan(sc)
    assert r.status == "ok", r.message
    assert all(q["time"] < 5.0 for q in r.info["queries"])
    assert abs(math.remainder(r.path.start_heading - math.pi, 2 * math.pi)) < 1e-9
