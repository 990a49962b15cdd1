"""Hostile input for the methods (issue 17): long routes in bounded memory, routes far from the origin, U-turn
and back-and-forth routes. Helpers of a long route (projection, crossing test) are checked against their
all-pairs forms."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import methods.geometry.polyline as pl
from benchmark.speed.bench_scale import big_survey, lawnmower, measure
from methods import STATUSES, get_method
from methods.frame import frame_origin, to_local
from methods.g2cbs import corner_spirals, smooth, spiral_pieces
from methods.geometry import Arc, Bezier, Line
from methods.geometry.piece import Shifted
from methods.holding import held_waypoints
from methods.registry import REGISTRY
from scenarios import Obstacle, Scenario
from scenarios.families import family_names, generate
from scenarios.model import COORD_LIMIT

BUILTIN = sorted(n for n, target in REGISTRY.items() if target.startswith("methods."))


# -- projection and crossings of long polylines: the indexed forms give the all-pairs answers ---------------
def _polyline(seed: int, n: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    steps = rng.normal(size=(n, 2)) * rng.choice([0.05, 1.0, 40.0], size=(n, 1))
    return np.cumsum(steps, axis=0)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(2, 200), st.integers(1, 400))
def test_indexed_projection_equals_all_pairs(seed, n, m):
    W = _polyline(seed, n)
    rng = np.random.default_rng(seed + 1)
    P = np.vstack([rng.uniform(W.min(0) - 5, W.max(0) + 5, size=(m, 2)), W, 0.5 * (W[1:] + W[:-1])])
    direct = pl.project_to_polyline(W, P)
    old = pl.DIRECT_PAIRS
    try:
        pl.DIRECT_PAIRS = 0
        indexed = pl.project_to_polyline(W, P)
    finally:
        pl.DIRECT_PAIRS = old
    for a, b in zip(direct, indexed, strict=True):
        assert np.array_equal(a, b)  # same leg, same station, same distance, to the bit


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(65, 300), st.booleans(), st.sampled_from([3, 500_000]))
def test_sweep_crossing_equals_all_pairs(seed, n, walk, block):
    rng = np.random.default_rng(seed)
    W = np.cumsum(rng.normal(size=(n, 2)), axis=0) if walk else rng.uniform(0, 100, size=(n, 2))
    old = (pl.SWEEP_LEGS, pl._PAIR_BLOCK)
    try:
        pl._PAIR_BLOCK = block
        swept = pl.first_crossing(W.tolist())
        pl.SWEEP_LEGS = 10**9
        pairwise = pl.first_crossing(W.tolist())
    finally:
        pl.SWEEP_LEGS, pl._PAIR_BLOCK = old
    assert swept == pairwise


def test_crossing_of_a_long_survey_route():
    W = lawnmower(400)
    assert pl.first_crossing(W.tolist()) is None
    X = W.copy()
    X[300] = [X[10][0] + 0.5, 15.0]  # a waypoint pulled back across the early lanes
    hit = pl.first_crossing(X.tolist())
    old = pl.SWEEP_LEGS
    try:
        pl.SWEEP_LEGS = 10**9
        assert hit == pl.first_crossing(X.tolist())
    finally:
        pl.SWEEP_LEGS = old
    assert hit is not None and hit[1] in (299, 300)


# -- a 10,000-waypoint route, bounded memory ---------------------------------------------------------------
#: the 10,000-waypoint plan in the test suite: the analytic methods and convex-bspline (whose window choice,
#: reference projection and assembly casadi-bspline shares); every registered method, with times, in
#: ``python -m benchmark.speed.bench_scale`` (results/route-fidelity-methods.md)
SCALE_METHODS = ("g2cbs", "g2cbs-paper", "dubins", "dubins-fillet", "convex-bspline")


@pytest.mark.parametrize("name", SCALE_METHODS)
def test_a_10000_waypoint_route_in_bounded_memory(name):
    out = measure(name, 10_000, timeout=600.0)
    assert out["status"] != "crashed", out["message"]
    # the peak resident memory grew by less than 500 MB while planning (points x legs would be 49 GiB)
    assert out["grew_mb"] < 500.0, out
    if name == "g2cbs-paper":  # the printed strategy avoids one obstacle
        assert out["status"] == "failed" and "one obstacle" in out["message"]
        return
    assert out["status"] == "ok", out
    assert out["start"] < 1e-6 and out["end"] < 1e-6
    assert out["n_pieces"] >= 19_900  # at least a line and one curve per corner: the route's corners are kept
    assert out["n_near"] >= 20 and out["miss"] <= 0.51 + 3.0 + 1e-6, out  # no lane end skipped


def test_windows_and_projection_of_a_10000_waypoint_route_in_bounded_memory():
    import tracemalloc

    from methods.spline.window import choose_windows

    sc = big_survey(10_000)
    ref = get_method("g2cbs").plan(sc).path
    tracemalloc.start()
    try:
        wins = choose_windows(sc, ref)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert len(wins) == 2 and peak < 500e6  # the reference's 320,000 points projected through the k-d tree
    held = np.nonzero(held_waypoints(sc.waypoints, sc.obstacles, sc.kappa_max))[0]
    for w in wins:
        assert not set(w.dropped) & set(held.tolist())


# -- far from the origin ------------------------------------------------------------------------------------
def _far(offset: float) -> Scenario:
    o = np.array([offset, -0.5 * offset])  # offsets the floats hold exactly: a translated copy of one problem
    route = np.array([[0.0, 0.0], [40.0, 0.0], [40.0, 40.0]]) + o
    return Scenario(route, [Obstacle(np.array([20.0, 1.0]) + o, 3.0, 1.0)], 0.5)


@pytest.mark.parametrize("name", BUILTIN)
def test_translation_far_from_the_origin_gives_the_same_path_moved(name):
    """Every method plans a far route in the frame at its first waypoint: the translated copies at 1e3, 1e6
    and 1e9 m are one local problem, so the status and the length are the same to the bit and the path is the
    same moved by the offset, to the float spacing there (the world path's resolution)."""
    m = get_method(name)
    base = m.plan(_far(0.0))
    s = np.linspace(0.0, base.path.length, 101) if base.path is not None else None
    for offset in (1e3, 1e6, COORD_LIMIT - 100.0):
        sc = _far(offset)
        r = m.plan(sc)
        assert r.status == base.status, (offset, r.message)
        if r.path is None:
            continue
        o = np.array([offset, -0.5 * offset])
        assert r.info["frame_origin"] == sc.waypoints[0].tolist()
        assert r.path.length == base.path.length
        spacing = np.spacing(abs(offset))
        assert np.max(np.abs(r.path.point_at(s) - o - base.path.point_at(s))) <= 4 * spacing + 1e-12
        assert np.hypot(*(r.path.start - sc.waypoints[0])) <= 4 * spacing
        assert np.hypot(*(r.path.end - sc.waypoints[-1])) <= 4 * spacing
        assert r.path.max_curvature() <= sc.kappa_max * (1 + 1e-6)
        assert r.path.clearance(sc.obstacles) >= -1e-6 - 4 * spacing
        for j in r.path.joints():
            assert j.position_gap <= 4 * spacing + 1e-9 and abs(j.heading_jump) <= 1e-9


def test_frame_origin_is_the_world_for_every_generated_family_and_the_first_waypoint_far_out():
    for fam in family_names():
        for sc in generate(fam, 3, seed=5):
            assert frame_origin(sc) is None, (fam, sc.name)
    here = _far(0.0)
    assert frame_origin(here) is None
    for offset in (1e3, 1e6, 1e9 - 100.0, -3.3e8):
        sc = _far(offset)
        o = frame_origin(sc)
        assert o is not None and np.array_equal(o, sc.waypoints[0])
        local = to_local(sc, o)
        # the same local problem as the scenario at the origin, to the bit
        assert np.array_equal(local.waypoints, here.waypoints)
        assert np.array_equal(local.obstacles[0].center, here.obstacles[0].center)


def test_translated_pieces_and_paths():
    rng = np.random.default_rng(4)
    p = smooth([[0, 0], [50, 0], [50, 50], [0, 80]], 0.5)
    arc = Arc([3.0, 4.0], 2.0, 0.3, 1.2)
    for offset in (np.array([1e6, -2e6]), np.array([-0.25, 7.5])):
        q = p.translated(offset)
        assert [type(a) for a in q.pieces] == [type(b) for b in p.pieces]
        s = np.linspace(0.0, p.length, 57)
        assert np.max(np.abs(q.point_at(s) - (p.point_at(s) + offset))) <= 1e-9
        assert q.max_curvature() == p.max_curvature()  # computed in the pieces' own frames: bit for bit
        for x in rng.uniform(-20, 90, size=(5, 2)):
            assert q.min_distance(x + offset) == pytest.approx(p.min_distance(x), abs=1e-8)
        a2 = arc.translated(offset)
        assert a2.center == pytest.approx(arc.center + offset) and a2.sweep == arc.sweep
        wrapped = Shifted(Line([0, 0], [1, 0]), offset)
        assert wrapped.start == pytest.approx(offset) and wrapped.min_distance(offset + [0.5, 2.0]) == 2.0
        assert Shifted(wrapped, offset).offset == pytest.approx(2 * offset)


def test_corner_spirals_far_out_world_points_are_rounded_spiral_pieces_are_exact():
    rng = np.random.default_rng(0)
    worst_world = worst_local = 0.0
    for _ in range(300):
        off = 1e6 * rng.uniform(-1, 1, 2)
        g, a = rng.uniform(0.004, 0.05), rng.uniform(-math.pi, math.pi)
        w2 = off
        w1 = w2 - 100.0 * np.array([math.cos(a), math.sin(a)])
        w3 = w2 + 100.0 * np.array([math.cos(a + g), math.sin(a + g)])
        B, E = corner_spirals(w1, w2, w3, 1.0)
        b, e = spiral_pieces(w1, w2, w3, 1.0)
        assert np.max(np.abs(b.P - B)) <= 1e-9 and np.max(np.abs(e.P - E[::-1])) <= 1e-9  # the same spirals
        worst_world = max(worst_world, Bezier(B).max_abs_curvature(), Bezier(E).max_abs_curvature())
        worst_local = max(worst_local, b.max_abs_curvature(), e.max_abs_curvature())
    assert worst_local <= 1.0 + 1e-12  # built in the corner's frame: kappa_max to round-off
    assert worst_world > 1.0 + 1e-7  # what the docstring warns of (rounded world points)


# -- U-turns and back-and-forth routes ----------------------------------------------------------------------
_ROUTES = ([[0, 0], [40, 0], [0, 0]], [[0, 0], [40, 0], [0, 0], [40, 0]], [[0, 0], [40, 0], [10, 0], [60, 0]])


@pytest.mark.parametrize("name", BUILTIN)
def test_u_turn_and_back_and_forth_routes_give_a_status_not_an_exception(name):
    # convex-bspline raised on these before (a degenerate chord guide); with locality="free" its one window
    # swallows the U-turns and the spline turns back (slow for casadi-bspline's IPOPT: not repeated there)
    params = [{}] + ([{"locality": "free"}] if name == "convex-bspline" else [])
    for route in _ROUTES:
        sc = Scenario(route, [Obstacle([20.0, 1.0], 3.0, 1.0)], 0.5)
        for p in params:
            r = get_method(name, **p).plan(sc)
            assert r.status in STATUSES and r.status != "error", (route, p)
            if r.status != "ok":
                assert r.message
            else:
                assert r.path.clearance(sc.obstacles) >= -1e-6
