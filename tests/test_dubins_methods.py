"""The ``dubins`` and ``dubins-fillet`` methods: geometry of their paths (curvature only 0 or ±κmax, G1
joints, curvature jumps exactly at the expected joints), closed forms of the fillet, clearance checked
independently by dense sampling, the infeasible cases, and the wiring to the shared avoidance waypoints
(a stand-in module until ``methods.g2cbs.corrected`` exists, the real one when it does)."""

from __future__ import annotations

import math
import pickle
import sys
import types

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from methods import get_method
from methods.dubins import interior_headings, shortest_path
from methods.dubins.fillet import fillet_path
from methods.geometry import Arc, Line
from scenarios import Obstacle, Scenario, ScenarioError

METHODS = ("dubins", "dubins-fillet")


def wrap(a):
    return math.remainder(a, 2.0 * math.pi)


def bisector(W, i):
    """Unit-vector bisector heading of the legs at W[i] (independent of the method's formula)."""
    a = (W[i] - W[i - 1]) / np.hypot(*(W[i] - W[i - 1]))
    b = (W[i + 1] - W[i]) / np.hypot(*(W[i + 1] - W[i]))
    m = a + b
    return math.atan2(m[1], m[0])


def dense_clearance(path, obstacle, step=0.005):
    pts = path.sample(step)
    return float(np.min(np.hypot(*(pts - obstacle.center).T))) - obstacle.safety_radius


def check_ok_geometry(result, scenario, step=0.005):
    """What every ok path of both methods must satisfy (clearance also by sampling every ``step`` m)."""
    assert result.status == "ok", result.message
    path = result.path
    k = scenario.kappa_max
    W = scenario.waypoints
    scale = max(1.0, scenario.route_length)
    assert np.allclose(path.start, W[0], atol=1e-9 * scale) and np.allclose(path.end, W[-1], atol=1e-9 * scale)
    assert abs(wrap(path.start_heading - scenario.start_heading)) < 1e-9
    assert abs(wrap(path.end_heading - scenario.end_heading)) < 1e-9
    curv = []
    for piece in path.pieces:
        assert isinstance(piece, (Arc, Line)) and piece.length > 0
        c = float(piece.curvature_at(np.array([0.5 * piece.length]))[0])
        assert c == 0.0 or math.isclose(abs(c), k, rel_tol=1e-12)
        curv.append(0.0 if c == 0.0 else math.copysign(k, c))
    assert path.max_curvature() <= k * (1 + 1e-12)
    joints = path.joints()
    for j in joints:
        assert j.position_gap <= 1e-9 * scale
        assert abs(j.heading_jump) <= 1e-9
        assert math.isclose(j.curvature_jump, curv[j.index + 1] - curv[j.index], abs_tol=1e-12)
    # curvature is constant inside the pieces: jumps happen only at joints
    s = path.stations(0.05)
    kk = path.curvature_at(s)
    assert np.all(np.isclose(np.abs(kk), k, rtol=1e-12) | (kk == 0.0))
    for o in scenario.obstacles:
        assert dense_clearance(path, o, step) >= -1e-9
        assert path.min_distance(o.center) - o.safety_radius >= -1e-9
    # the curvature sequence is what the construction says it is
    r = 1.0 / k
    if "words" in result.info:  # Dubins: the words' controls, zero-length segments left out
        expected = [t / r for w, seg in zip(result.info["words"], result.info["segments"], strict=True)
                    for t, s in zip([{"L": 1, "S": 0, "R": -1}[c] for c in w], seg, strict=True) if s > 1e-10 * r]
        assert np.allclose(curv, expected, atol=1e-12)
    if "deflections" in result.info:  # fillet: one arc per corner, turning its way, lines in between
        arcs = [c for c in curv if c != 0.0]
        assert arcs == [math.copysign(k, g) for g in result.info["deflections"]]
        assert all(a != 0.0 or b != 0.0 for a, b in zip(curv, curv[1:], strict=False))  # no line-line joint
    return curv


# -- scenarios whose route already avoids the obstacles (waypoints="route") --------------------------------
DETOUR = Scenario([(0, 0), (20, 0), (30, 12), (40, 0), (60, 0)], [Obstacle((30, 0), 4.0, 1.0)], kappa_max=0.5,
                  name="detour")
LAWNMOWER = Scenario([(0, 0), (40, 0), (40, 20), (0, 20), (0, 40), (40, 40)], [], kappa_max=0.2, name="mower")
CORNER = Scenario([(0, 0), (10, 0), (10, 10)], [], kappa_max=0.5, name="corner")
ROUTE_CASES = [DETOUR, LAWNMOWER, CORNER]


@pytest.mark.parametrize("name", METHODS)
@pytest.mark.parametrize("scenario", ROUTE_CASES, ids=lambda s: s.name)
def test_ok_paths_have_bang_bang_curvature_and_G1_joints(name, scenario):
    res = get_method(name, waypoints="route").plan(scenario)
    check_ok_geometry(res, scenario)


@pytest.mark.parametrize("scenario", ROUTE_CASES, ids=lambda s: s.name)
def test_dubins_passes_every_waypoint_on_the_bisector_and_jumps_where_words_say(scenario):
    res = get_method("dubins", waypoints="route").plan(scenario)
    check_ok_geometry(res, scenario)
    W = scenario.waypoints
    r = 1.0 / scenario.kappa_max
    # each connection is the shortest Dubins path between the bisector poses (no obstacle in the way here
    # except for DETOUR, whose route keeps clear)
    s_at = np.concatenate([[0.0], np.cumsum([sum(seg) for seg in res.info["segments"]])])
    for i in range(len(W)):
        p = res.path.point_at(s_at[i])[0]
        assert np.allclose(p, W[i], atol=1e-9)
        if 0 < i < len(W) - 1:
            h = res.path.heading_at(min(s_at[i] + 1e-9, res.path.length))[0]
            assert abs(wrap(h - bisector(W, i))) < 1e-6
            assert abs(wrap(res.info["headings"][i] - bisector(W, i))) < 1e-12
    for i in range(len(W) - 1):
        q0 = (*W[i], res.info["headings"][i])
        q1 = (*W[i + 1], res.info["headings"][i + 1])
        assert sum(res.info["segments"][i]) == pytest.approx(shortest_path(q0, q1, r).length, rel=1e-12)


def test_fillet_single_corner_closed_form():
    """90° corner, R = 2: tangent length R·tan 45° = 2, length 16 + π, corner cut R(√2 − 1)."""
    res = get_method("dubins-fillet", waypoints="route").plan(CORNER)
    curv = check_ok_geometry(res, CORNER)
    assert curv == [0.0, 0.5, 0.0]
    assert res.path.length == pytest.approx(16.0 + math.pi, rel=1e-12)
    assert res.path.offsets[1] == pytest.approx(8.0, rel=1e-12)
    assert res.path.min_distance((10.0, 0.0)) == pytest.approx(2.0 * (math.sqrt(2.0) - 1.0), rel=1e-9)
    jumps = [j.curvature_jump for j in res.path.joints()]
    assert jumps == pytest.approx([0.5, -0.5], abs=1e-12)


@settings(max_examples=40, deadline=None)
@given(turn=st.floats(-2.8, 2.8), L1=st.floats(5.0, 40.0), L2=st.floats(5.0, 40.0), k=st.floats(0.1, 1.0),
       th0=st.floats(-3.0, 3.0))
def test_fillet_lengths_and_cut_match_closed_form(turn, L1, L2, k, th0):
    assume(abs(turn) > 1e-3)
    R = 1.0 / k
    T = R * math.tan(abs(turn) / 2)
    assume(T < min(L1, L2) - 1e-6)
    W = np.array([(0.0, 0.0), (L1 * math.cos(th0), L1 * math.sin(th0))])
    W = np.vstack([W, W[1] + L2 * np.array([math.cos(th0 + turn), math.sin(th0 + turn)])])
    sc = Scenario(W, [], kappa_max=k)
    res = get_method("dubins-fillet", waypoints="route").plan(sc)
    curv = check_ok_geometry(res, sc)
    assert curv == [0.0, math.copysign(k, turn), 0.0]
    assert res.path.length == pytest.approx(L1 + L2 - 2 * T + R * abs(turn), rel=1e-10)
    cut = R * (1.0 / math.cos(abs(turn) / 2) - 1.0)
    assert res.path.min_distance(W[1]) == pytest.approx(cut, rel=1e-8, abs=1e-9)
    assert res.info["tangent_lengths"] == pytest.approx([T], rel=1e-12)


@settings(max_examples=30, deadline=None)
@given(pts=st.lists(st.tuples(st.floats(-50, 50), st.floats(-50, 50)), min_size=2, max_size=6),
       k=st.floats(0.05, 2.0))
def test_random_routes_ok_or_a_reason(pts, k):
    W = np.array(pts)
    assume(np.all(np.hypot(*np.diff(W, axis=0).T) > 1e-3))
    sc = Scenario(W, [], kappa_max=k)
    for name in METHODS:
        res = get_method(name, waypoints="route").plan(sc)
        assert res.status in ("ok", "infeasible")
        if res.status == "ok":
            check_ok_geometry(res, sc)
        else:
            assert name == "dubins-fillet" and ("leg" in res.message or "U-turn" in res.message)
    # Dubins connections always exist without obstacles
    assert get_method("dubins", waypoints="route").plan(sc).status == "ok"


def test_fillet_infeasible_when_a_leg_cannot_hold_its_arcs_or_u_turn():
    short = Scenario([(0, 0), (10, 0), (10, 1.5), (20, 1.5)], [], kappa_max=0.5)  # needs 2 + 2 m on 1.5 m
    res = get_method("dubins-fillet", waypoints="route").plan(short)
    assert res.status == "infeasible" and "leg 1" in res.message and res.path is None
    uturn = Scenario([(0, 0), (10, 0), (0, 0)], [], kappa_max=0.5)
    res = get_method("dubins-fillet", waypoints="route").plan(uturn)
    assert res.status == "infeasible" and "U-turn" in res.message
    # the Dubins method still joins them (bisector of a U-turn: turned left by π/2)
    for sc in (short, uturn):
        check_ok_geometry(get_method("dubins", waypoints="route").plan(sc), sc)
    assert interior_headings(uturn.waypoints, 0.0, math.pi)[1] == pytest.approx(math.pi / 2)
    assert interior_headings(np.array([(0, 0), (10, 0), (0, -0.0)]), 0.0, math.pi)[1] == pytest.approx(math.pi / 2)


def test_fillet_infeasible_when_the_arc_cuts_a_safety_circle():
    sc = Scenario([(0, 0), (10, 0), (10, 10)], [Obstacle((9.6, 0.4), 0.3, 0.0)], kappa_max=0.5)
    res = get_method("dubins-fillet", waypoints="route").plan(sc)
    assert res.status == "infeasible" and "safety circle 0" in res.message
    # cross-check: the unchecked fillet does enter it
    p = fillet_path(sc.waypoints, 2.0)
    assert dense_clearance(p, sc.obstacles[0]) < 0


def _swinging_case():
    """A route whose first Dubins connection swings wide; a small obstacle on the swing's outermost point."""
    base = Scenario([(0, 0), (6, 0), (6, -6)], [], kappa_max=0.5)
    r = 2.0
    h = interior_headings(base.waypoints, base.start_heading, base.end_heading)
    dp = shortest_path((0, 0, h[0]), (6, 0, h[1]), r)
    pts = dp.path.sample(0.01)
    i = int(np.argmax(np.abs(pts[:, 1])))
    return base.with_(obstacles=[Obstacle(pts[i], 0.2, 0.05)]), dp


def test_dubins_tries_other_words_when_the_shortest_hits():
    sc, first = _swinging_case()
    res = get_method("dubins", waypoints="route").plan(sc)
    check_ok_geometry(res, sc)
    assert res.info["alternatives_used"] >= 1
    assert res.info["words"][0] != first.word or sum(res.info["segments"][0]) > first.length + 1e-9
    assert dense_clearance(first.path, sc.obstacles[0]) < 0  # the shortest really hits
    res_no = get_method("dubins", waypoints="route", alternatives=False).plan(sc)
    assert res_no.status == "infeasible" and "connection 0" in res_no.message and first.word in res_no.message


def test_dubins_infeasible_when_no_word_clears():
    sc = Scenario([(0, 0), (20, 0), (40, 0)], [Obstacle((20, 0), 3.0, 1.0)], kappa_max=0.5)  # on a waypoint
    res = get_method("dubins", waypoints="route").plan(sc)
    assert res.status == "infeasible" and res.path is None
    assert "connection 0" in res.message and "safety circle 0" in res.message
    assert res.info["stage"] == "connection"


# -- wiring to the shared avoidance waypoints -------------------------------------------------------------
class _Infeasible(ValueError):
    pass


def _stand_in_avoidance(scenario, **params):
    """A simple trapezoid detour on the first leg crossing an obstacle (stand-in for methods.g2cbs.corrected)."""
    W = np.asarray(scenario.waypoints, float)
    out = [W[0]]
    for A, B in zip(W[:-1], W[1:], strict=True):
        u = (B - A) / np.hypot(*(B - A))
        v = np.array([-u[1], u[0]])
        for o in scenario.obstacles:
            x, y = (o.center - A) @ u, (o.center - A) @ v
            rho = o.safety_radius
            if abs(y) < rho and 0 < x < np.hypot(*(B - A)):
                side = -1.0 if y >= 0 else 1.0
                H = rho + abs(y) + 1.0 / scenario.kappa_max
                D1, D2 = rho + 2 * H + 3.0 / scenario.kappa_max, rho + 1.0 / scenario.kappa_max
                if x - D1 <= 0 or x + D1 >= np.hypot(*(B - A)):
                    raise _Infeasible("stand-in: detour does not fit the leg")
                out += [A + (x - D1) * u, A + (x - D2) * u + side * H * v, A + (x + D2) * u + side * H * v,
                        A + (x + D1) * u]
        out.append(B)
    return np.array(out), {"stand_in": True}


@pytest.fixture
def stand_in(monkeypatch):
    mod = types.ModuleType("methods.g2cbs.corrected")
    mod.avoidance_waypoints = _stand_in_avoidance
    mod.AvoidanceInfeasible = _Infeasible
    monkeypatch.setitem(sys.modules, "methods.g2cbs.corrected", mod)
    return mod


STRAIGHT = Scenario([(0, 0), (100, 0)], [Obstacle((50, 1.0), 5.0, 1.0)], kappa_max=0.5, name="straight")


@pytest.mark.parametrize("name", METHODS)
def test_methods_use_the_shared_avoidance_waypoints(stand_in, name):
    res = get_method(name).plan(STRAIGHT)
    check_ok_geometry(res, STRAIGHT)
    poly, _ = _stand_in_avoidance(STRAIGHT)
    assert np.array_equal(res.info["waypoints"], poly) and res.info["waypoints_stand_in"] is True
    assert len(poly) == 6


@pytest.mark.parametrize("name", METHODS)
def test_avoidance_infeasible_becomes_infeasible(stand_in, name):
    tight = Scenario([(0, 0), (20, 0)], [Obstacle((10, 0.0), 5.0, 1.0)], kappa_max=0.5)
    res = get_method(name).plan(tight)
    assert res.status == "infeasible" and "does not fit the leg" in res.message


@pytest.mark.parametrize("name", METHODS)
def test_missing_avoidance_module_is_failed_not_a_crash(monkeypatch, name):
    monkeypatch.setitem(sys.modules, "methods.g2cbs.corrected", None)
    res = get_method(name).plan(CORNER)
    assert res.status == "failed" and "methods.g2cbs.corrected" in res.message




@pytest.mark.parametrize("name", METHODS)
@pytest.mark.parametrize("case", ["paper-I", "paper-II", "paper-III", "paper-IV", "paper-V"])
def test_paper_cases_with_the_real_avoidance_waypoints(name, case):
    from scenarios.cases import load_case

    sc = load_case(case)
    res = get_method(name).plan(sc)
    assert res.status in ("ok", "infeasible"), res.message
    if res.status == "ok":
        check_ok_geometry(res, sc)
    else:
        assert res.message




@pytest.mark.parametrize("family, n", [("single", 12), ("multi", 8), ("lawnmower", 4), ("degenerate", None)])
def test_generated_scenarios_ok_with_valid_geometry_or_a_reason(family, n):
    from scenarios.families import generate

    counts = {}
    for sc in generate(family, n, seed=3):
        for name in METHODS:
            res = get_method(name).plan(sc)
            counts[res.status] = counts.get(res.status, 0) + 1
            assert res.status in ("ok", "infeasible"), (sc.name, name, res.message)
            if res.status == "ok":
                check_ok_geometry(res, sc, step=0.02)
                assert np.array_equal(res.info["waypoints"][[0, -1]], sc.waypoints[[0, -1]])
            else:
                assert res.message and res.path is None
    assert counts.get("ok", 0) > 0


# -- interface ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", METHODS)
def test_deterministic_pickles_and_validates(name):
    m = get_method(name, waypoints="route")
    a, b = m.plan(DETOUR), pickle.loads(pickle.dumps(m)).plan(DETOUR)
    assert a.status == b.status == "ok"
    assert a.path.length == b.path.length and len(a.path.pieces) == len(b.path.pieces)
    assert pickle.loads(pickle.dumps(a)).path.length == a.path.length
    with pytest.raises(ScenarioError):
        m.plan("not a scenario")
    with pytest.raises(ValueError):
        get_method(name, waypoints="nope")


def test_headings_reject_a_polyline_that_is_not_n_by_2():
    from methods.dubins import DubinsError, route_poses

    for bad in ([(0.0, 0.0)], np.zeros((3, 3)), np.zeros(4)):
        with pytest.raises(DubinsError, match=r"\(N, 2\)"):
            interior_headings(bad, 0.0, 0.0)
        with pytest.raises(DubinsError, match=r"\(N, 2\)"):
            route_poses(bad, 0.0, 0.0)


def test_avoidance_waypoints_are_read_from_the_strategy_module_each_call(monkeypatch):
    """A patched strategy function is used (nothing caches the function itself)."""
    import methods.g2cbs.corrected as gc
    from methods.dubins import avoidance_polyline

    real, _ = avoidance_polyline(STRAIGHT)  # the strategy is imported and has been used once
    calls = []

    def fake(scenario, **params):
        calls.append(scenario)
        return np.array(scenario.waypoints, dtype=float), {"fake": True}

    monkeypatch.setattr(gc, "avoidance_waypoints", fake)
    poly, info = avoidance_polyline(STRAIGHT)
    assert calls == [STRAIGHT] and info["fake"] is True
    assert np.array_equal(poly, STRAIGHT.waypoints) and len(real) > len(poly)
