"""The route-fidelity criterion (benchmark.fidelity) against closed forms and hand-built paths."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from benchmark.fidelity import (
    FIDELITY_COLUMNS,
    FLOOR,
    FidelityError,
    avoidance_windows,
    corner_cut,
    corridor_width,
    fidelity_metrics,
    route_criterion,
    route_departure_length,
)
from methods.g2cbs import C1, C2_EXACT, corner_d, smooth
from methods.geometry import Line, Path
from scenarios import Obstacle, Scenario


def _joint_distance(gamma: float, kappa: float) -> float:
    """|W - B3| from eqs. (12)-(14) and (19) written out: in the frame of the incoming leg, B3 = (r - k cos,
    k sin)(gamma/2) with r = d - g - h, g = c1 c3 d, h = c3 d, k = 6 c3 cos(gamma/2) d / (c1 + 4)."""
    c3 = (C1 + 4.0) / (C2_EXACT + 6.0)
    d = corner_d(gamma, kappa)
    g, h = C1 * c3 * d, c3 * d
    k = 6.0 * c3 * math.cos(gamma / 2) * d / (C1 + 4.0)
    r = d - g - h
    return math.hypot(r - k * math.cos(gamma / 2), k * math.sin(gamma / 2))


@pytest.mark.parametrize("gamma_deg", [5.0, 30.0, 60.0, 90.0, 120.0, 150.0, 170.0])
@pytest.mark.parametrize("kappa", [0.2, 0.5, 2.0])
def test_corner_cut_is_the_distance_to_the_spiral_joint(gamma_deg, kappa):
    g = math.radians(gamma_deg)
    cut = corner_cut(g, kappa)
    # the curve's nearest point to the corner is the joint B3 on the bisector
    assert cut == pytest.approx(_joint_distance(g, kappa), rel=1e-9, abs=1e-12)
    # errata 6: about 0.5089 tan^2(gamma/2) / kappa (the exact constant differs in the 4th digit)
    assert cut == pytest.approx(0.5089 * math.tan(g / 2) ** 2 / kappa, rel=2e-3)


def test_corner_cut_limits_and_bad_input():
    assert corner_cut(0.0, 1.0) == 0.0 and corner_cut(1e-10, 1.0) == 0.0
    assert corner_cut(math.pi, 1.0) == math.inf
    assert corner_cut(1.0, 0.25) == pytest.approx(4.0 * corner_cut(1.0, 1.0), rel=1e-12)
    for bad in (-0.1, 4.0, float("nan")):
        with pytest.raises(FidelityError, match="gamma"):
            corner_cut(bad, 1.0)
    with pytest.raises(FidelityError, match="kappa_max"):
        corner_cut(1.0, 0.0)


@settings(max_examples=40, deadline=None)
@given(st.floats(0.05, 3.0), st.floats(0.05, 3.0))
def test_corner_cut_grows_with_the_deflection(g1, g2):
    lo, hi = sorted((g1, g2))
    assert corner_cut(lo, 0.5) <= corner_cut(hi, 0.5) + 1e-12


def _corner_route(turn_deg=90.0, L=60.0):
    a = math.radians(turn_deg)
    return [[0.0, 0.0], [L, 0.0], [L + L * math.cos(a), L * math.sin(a)]]


def test_checked_waypoints_and_tolerances():
    kappa = 0.5
    W = [[0.0, 0.0], [60.0, 0.0], [60.0, 60.0], [120.0, 60.0]]
    # obstacle 6 m safety radius: near radius 6 + 3/0.5 = 12 m; waypoint 2 at 12 m exactly is near (<=)
    ob = Obstacle((60.0, 48.0), 5.0, 1.0)
    sc = Scenario(W, [ob], kappa)
    crit = route_criterion(sc)
    assert crit.near == (False, False, True, False)
    assert crit.checked == (1,)
    assert crit.corridor == 6.0
    assert crit.tolerances[0] == pytest.approx(corner_cut(math.pi / 2, kappa) + 6.0 + FLOOR, rel=1e-15)
    # a centre 1 um farther: waypoint 2 is checked again
    sc2 = Scenario(W, [Obstacle((60.0, 48.0 - 1e-6), 5.0, 1.0)], kappa)
    assert route_criterion(sc2).checked == (1, 2)
    # no obstacle: the corridor defaults to 1/kappa; an explicit corridor wins
    free = Scenario(W, [], kappa)
    assert corridor_width(free) == 2.0 and route_criterion(free, corridor=0.5).corridor == 0.5
    with pytest.raises(FidelityError, match="corridor"):
        route_criterion(free, corridor=-1.0)
    with pytest.raises(FidelityError, match="corridor"):
        route_criterion(free, corridor=True)


def test_the_route_itself_and_its_g2cbs_corner_pass():
    kappa = 0.5
    W = _corner_route(100.0)
    sc = Scenario(W, [], kappa)
    m = fidelity_metrics(Path.from_polyline(W), sc)
    assert set(m) == set(FIDELITY_COLUMNS)
    assert m["max_waypoint_miss"] == 0.0 and m["route_following"]
    assert m["route_departure_length"] == 0.0
    # the G2CBS corner with eq. (19)'s d misses the corner by exactly the cut: it passes with a zero corridor
    p = smooth(W, kappa)
    m0 = fidelity_metrics(p, sc, corridor=0.0)
    cut = corner_cut(math.radians(100.0), kappa)
    assert m0["max_waypoint_miss"] == pytest.approx(cut, rel=1e-9)
    assert m0["route_following"] and -FLOOR - 1e-9 <= m0["waypoint_miss_excess"] <= 0.0


def test_a_lane_skipping_path_fails():
    kappa, spacing = 0.5, 20.0
    W = [[0.0, 0.0], [100.0, 0.0], [100.0, spacing], [0.0, spacing], [0.0, 2 * spacing], [100.0, 2 * spacing]]
    sc = Scenario(W, [], kappa)
    # skip the middle lane: from (100, 0) straight up to (100, 2 spacing), then along the last lane and back
    skip = Path.from_polyline([[0.0, 0.0], [100.0, 0.0], [100.0, 2 * spacing], [0.0, 2 * spacing],
                               [100.0, 2 * spacing]])
    m = fidelity_metrics(skip, sc)
    # waypoint (0, spacing) is missed by the spacing (the path's nearest point is (0, 2 spacing) or (0, 0))
    assert m["max_waypoint_miss"] == pytest.approx(spacing, rel=1e-12)
    assert not m["route_following"]
    tol = corner_cut(math.pi / 2, kappa) + 1.0 / kappa + FLOOR
    assert m["waypoint_miss_excess"] == pytest.approx(spacing - tol, rel=1e-12)
    # farther than w = 1/kappa = 2 m from the path: the skipped lane for x < 98 (its other points are 20 m
    # from the lanes at y = 0 and y = 40) and the transit x = 0 for y < 38 (within 2 m of the last lane above)
    assert m["route_departure_length"] == pytest.approx((100.0 - 2.0) + (spacing - 2.0), abs=0.06)


def test_departure_length_of_an_offset_path_and_the_windows():
    kappa, w = 1.0, 3.0
    W = [[0.0, 0.0], [100.0, 0.0]]
    ob = Obstacle((50.0, 40.0), 1.0, 0.0)  # far from the route: window radius 1 + 3 = 4 m misses it
    sc = Scenario(W, [ob], kappa)
    assert avoidance_windows(sc) == [[]]
    # a path 5 m to the left between x = 20 and x = 70 (vertical jumps: the criterion does not judge gaps)
    path = Path([Line((0.0, 0.0), (20.0, 0.0)), Line((20.0, 0.0), (20.0, 5.0)), Line((20.0, 5.0), (70.0, 5.0)),
                 Line((70.0, 5.0), (70.0, 0.0)), Line((70.0, 0.0), (100.0, 0.0))])
    # route points farther than 3 m from the path: x in (20, 70), minus within 3 m of the vertical jumps
    got = route_departure_length(path, sc, route_criterion(sc, corridor=w))
    assert got == pytest.approx(50.0 - 2 * 3.0, abs=0.06)
    # an obstacle on the route: its window [50 - 9, 50 + 9] (R + 3/kappa = 9 m) is left out of the count
    sc2 = Scenario(W, [Obstacle((50.0, 0.0), 5.0, 1.0)], kappa)
    crit2 = route_criterion(sc2, corridor=w)
    assert avoidance_windows(sc2, crit2) == [[(41.0, 59.0)]]
    assert route_departure_length(path, sc2, crit2) == pytest.approx(50.0 - 6.0 - 18.0, abs=0.06)


@settings(max_examples=30, deadline=None)
@given(st.floats(10.0, 170.0), st.floats(0.0, 20.0), st.floats(0.0, 20.0))
def test_tolerance_grows_with_the_corridor(turn, w1, w2):
    sc = Scenario(_corner_route(turn), [], 0.5)
    lo, hi = sorted((w1, w2))
    t_lo = route_criterion(sc, corridor=lo).tolerances[0]
    t_hi = route_criterion(sc, corridor=hi).tolerances[0]
    assert t_hi - t_lo == pytest.approx(hi - lo, abs=1e-12)


def test_a_path_far_from_the_route_fails():
    sc = Scenario(_corner_route(), [], 0.5)
    p = Path.from_polyline(np.array(sc.waypoints) + [0.0, 1e3])
    m = fidelity_metrics(p, sc)
    assert not m["route_following"] and m["max_waypoint_miss"] == pytest.approx(1e3, rel=1e-12)


def test_waypoints_must_be_passed_in_route_order():
    # a survey of 4 lanes 4 m apart with a 4.5 m corridor: each lane end's tolerance disc (4.5 m + the cut)
    # covers the next lane's end, so a path walking first the column of right-hand ends, then the left-hand
    # ones, passes within tolerance of every waypoint, but not in route order
    kappa, sp, L, w = 2.0, 4.0, 60.0, 4.5
    W = [[0.0, 0.0], [L, 0.0], [L, sp], [0.0, sp], [0.0, 2 * sp], [L, 2 * sp], [L, 3 * sp], [0.0, 3 * sp]]
    sc = Scenario(W, [], kappa)
    columns = Path.from_polyline([[0.0, 0.0], [L, 0.0], [L, 3 * sp], [0.0, 3 * sp], [0.0, 0.5 * sp],
                                  [0.0, 3 * sp]])
    m = fidelity_metrics(columns, sc, corridor=w)
    assert m["waypoint_miss_excess"] <= 0.0  # every checked waypoint is passed within its tolerance...
    assert not m["waypoints_in_order"] and not m["route_following"]  # ...but not in the route's order
    # the route itself, and its G2CBS smoothing, pass in order with the same corridor
    for p in (Path.from_polyline(W), smooth(W, kappa)):
        m = fidelity_metrics(p, sc, corridor=w)
        assert m["waypoints_in_order"] and m["route_following"]
    # the same route flown backwards (end to start) visits the lane ends in reverse: out of order
    back = Path.from_polyline(W[::-1])
    assert not fidelity_metrics(back, sc, corridor=w)["waypoints_in_order"]
