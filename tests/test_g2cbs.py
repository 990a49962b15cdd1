"""The G2CBS curvature guarantee (the regression the users asked for) and smoothing preconditions."""

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from methods.g2cbs import (
    LegTooShortError,
    SmoothingError,
    UTurnError,
    constants,
    corner_d,
    corner_distances,
    corner_pieces,
    corner_spirals,
    gamma_max,
    peak_curvature,
    smooth,
    smooth_corners,
)
from methods.geometry import CubicBezier


def corner(gamma: float, heading: float, l1: float, l2: float, origin=(0.0, 0.0)):
    """w1, w2, w3 with deflection gamma (rad, a left turn) at w2 = origin."""
    o = np.asarray(origin, dtype=float)
    u_in = np.array([math.cos(heading), math.sin(heading)])
    u_out = np.array([math.cos(heading + gamma), math.sin(heading + gamma)])
    return o - l1 * u_in, o, o + l2 * u_out


def dense_curvature(P: np.ndarray, n: int = 2001) -> np.ndarray:
    return CubicBezier(P).curvature_t(np.linspace(0.0, 1.0, n))


corner_args = st.tuples(
    st.floats(1e-6, math.pi - 1e-3),  # gamma
    st.floats(0.01, 10.0),  # kappa_max
    st.floats(-math.pi, math.pi),  # orientation
    st.sampled_from([1.0, -1.0]),  # left or right turn
)


@given(corner_args)
@example((1e-06, 2.960867327297724, -2.4973031834737505, 1.0))  # world-frame noise 1.02e-9 relative
@settings(max_examples=300, deadline=None)
def test_peak_curvature_is_kappa_max_at_the_joint_and_monotone(args):
    gamma, kappa, heading, turn = args
    d = corner_d(gamma, kappa)
    w1, w2, w3 = corner(turn * gamma, heading, 2 * d + 1.0, 2 * d + 1.0)
    B, E = corner_spirals(w1, w2, w3, kappa)
    # the guarantee, on the pieces a path is made of (spirals in their own frames): strict
    (corner_,) = smooth_corners(np.array([w1, w2, w3]), kappa)
    for piece in corner_pieces(corner_):
        kmax = piece.max_abs_curvature()
        assert kappa * (1 - 1e-6) <= kmax <= kappa * (1 + 1e-9)
    # rounding noise of a curvature computed from points d apart grows like eps/gamma relative to kappa
    noise = kappa * (1e-9 + 1e-13 / gamma)
    # the world control points that corner_spirals returns carry that noise (1e-9 relative at gamma = 1e-6)
    first, second = CubicBezier(B), CubicBezier(E[::-1])
    for piece in (first, second):
        kmax = piece.max_abs_curvature()
        assert kmax <= kappa + noise
        assert kmax >= kappa * (1 - 1e-6)
    # curvature rises monotonically from 0 at B0 to kappa_max at the joint, and falls back to 0 at E0
    k1 = np.abs(dense_curvature(B))
    k2 = np.abs(dense_curvature(E))  # E0 -> E3: also rising towards the joint
    for k in (k1, k2):
        assert k[0] == pytest.approx(0.0, abs=noise)
        assert np.all(np.diff(k) >= -noise)
        assert k[-1] == pytest.approx(kappa, rel=1e-6)
    # the two spirals meet: joint gap at rounding level with the exact c2
    assert np.hypot(*(B[3] - E[3])) <= 1e-9 * d
    # and turn the same way (sign of curvature = sign of the turn)
    assert np.sign(first.curvature_t(0.5)[0]) == turn


@given(st.floats(0.05, math.pi - 0.05), st.floats(0.05, 5.0))
@settings(max_examples=100, deadline=None)
def test_rounded_c2_leaves_the_printed_joint_gap(gamma, kappa):
    w1, w2, w3 = corner(gamma, 0.3, 1e3, 1e3)
    B, E = corner_spirals(w1, w2, w3, kappa, c2="paper")
    d = corner_d(gamma, kappa, "paper")
    gap = np.hypot(*(B[3] - E[3]))
    # errata 3: about 1.9e-4 d cos(gamma/2). In closed form: |E2 - B2| = 2 d cos(gamma/2) (1 - c3 (c1 + 1))
    # and 2 k = 12 c3 cos(gamma/2) d / (c1 + 4), so the gap is 2 d cos(gamma/2) (c2p - c2) / (c2p + 6).
    _, c2e, _, _ = constants("exact")
    expected = 2 * d * math.cos(gamma / 2) * (7.2364 - c2e) / (7.2364 + 6)
    assert gap == pytest.approx(expected, rel=1e-6)
    assert gap == pytest.approx(1.9e-4 * d * math.cos(gamma / 2), rel=0.02)


def polyline_strategy():
    # turns of 0 (straight), tiny (1e-9..1e-6 rad, where rounding would show if spirals were not built in
    # their own frames) or ordinary
    turn = st.one_of(st.just(0.0), st.floats(1e-9, 1e-6), st.floats(1e-6, 1.0), st.floats(-1.0, -1e-6))
    return st.lists(st.tuples(turn, st.floats(30.0, 120.0)), min_size=1, max_size=6)


@given(polyline_strategy(), st.floats(0.2, 5.0), st.sampled_from(["min", "max-fit"]))
@settings(max_examples=120, deadline=None)
def test_smoothed_polyline_is_g2_and_bounded(turns, kappa, policy):
    heading, p = 0.0, np.zeros(2)
    W = [p.copy()]
    for dtheta, length in [(0.0, 80.0)] + turns:
        heading += dtheta * 1.5
        p = p + length * np.array([math.cos(heading), math.sin(heading)])
        W.append(p.copy())
    W = np.array(W)
    try:
        path = smooth(W, kappa, d_policy=policy)
    except LegTooShortError:
        return
    assert path.max_curvature() <= kappa * (1 + 1e-9)
    scale = max(np.max(np.abs(W)), 1.0)
    for j in path.joints():
        assert j.position_gap <= 1e-9 * scale
        assert abs(j.heading_jump) <= 1e-9
        assert abs(j.curvature_jump) <= 1e-9 * kappa
    assert path.start == pytest.approx(W[0], abs=1e-9)
    assert path.end == pytest.approx(W[-1], abs=1e-9)
    assert math.cos(path.start_heading - math.atan2(*(W[1] - W[0])[::-1])) == pytest.approx(1.0)
    assert math.cos(path.end_heading - math.atan2(*(W[-1] - W[-2])[::-1])) == pytest.approx(1.0)


def test_leg_too_short_raises_with_the_numbers():
    kappa = 0.5
    d = corner_d(math.pi / 2, kappa)
    W = np.array([[0, 0], [10, 0], [10, 1.5 * d], [20, 1.5 * d]])  # middle leg holds 1.5 d of 2 d
    with pytest.raises(LegTooShortError) as exc:
        smooth(W, kappa)
    assert exc.value.leg == 1
    assert exc.value.needed == pytest.approx(2 * d)
    assert exc.value.length == pytest.approx(1.5 * d)
    # the end legs count a single corner
    with pytest.raises(LegTooShortError):
        smooth(np.array([[0, 0], [0.9 * d, 0], [0.9 * d, 50]]), kappa)
    smooth(np.array([[0, 0], [1.01 * d, 0], [1.01 * d, 50]]), kappa)


def test_u_turn_and_straight_corners():
    with pytest.raises(UTurnError):
        smooth(np.array([[0, 0], [50, 0], [0, 0.0]]), 0.5)
    with pytest.raises(UTurnError):
        corner_spirals([0, 0], [50, 0], [0, 0.0], 0.5)
    # gamma below 1e-9 is straight: no spirals, one line
    path = smooth(np.array([[0, 0], [50, 0], [100, 1e-12]]), 0.5)
    assert path.max_curvature() == 0.0
    assert path.length == pytest.approx(math.hypot(100, 1e-12))
    with pytest.raises(SmoothingError):
        corner_spirals([0, 0], [50, 0], [100, 0.0], 0.5)


@given(st.floats(0.5, 500.0), st.floats(0.05, 5.0))
@settings(max_examples=100, deadline=None)
def test_gamma_max_is_the_largest_deflection_a_leg_can_hold(L, kappa):
    g = gamma_max(L, kappa)
    assert 0 < g < math.pi
    assert corner_d(g, kappa) == pytest.approx(L, rel=1e-9)


@given(st.floats(0.05, math.pi - 0.05), st.floats(1.0, 4.0), st.floats(0.1, 3.0))
@settings(max_examples=60, deadline=None)
def test_larger_d_lowers_the_peak_to_its_formula(gamma, factor, kappa):
    d = factor * corner_d(gamma, kappa)
    w1, w2, w3 = corner(gamma, 1.0, 3 * d, 3 * d)
    B, E = corner_spirals(w1, w2, w3, kappa, d=d)
    peak = max(CubicBezier(B).max_abs_curvature(), CubicBezier(E).max_abs_curvature())
    assert peak == pytest.approx(peak_curvature(gamma, d), rel=1e-9)
    assert peak == pytest.approx(kappa / factor, rel=1e-9)


def test_max_fit_uses_the_legs_and_lowers_peak_curvature():
    W = np.array([[0, 0], [60, 0], [60, 60], [0, 60.0]])
    kappa = 0.5
    _, dmin = corner_distances(W, kappa, d_policy="min")
    _, dfit = corner_distances(W, kappa, d_policy="max-fit")
    assert np.all(dfit >= dmin)
    # equal corners share the middle leg equally and take the whole end legs: d = 30 m each
    assert dfit == pytest.approx([30.0, 30.0])
    p_min, p_fit = smooth(W, kappa), smooth(W, kappa, d_policy="max-fit")
    assert p_min.max_curvature() == pytest.approx(kappa, rel=1e-9)
    assert p_fit.max_curvature() == pytest.approx(peak_curvature(math.pi / 2, 30.0), rel=1e-9)
    assert p_fit.max_curvature_rate() < p_min.max_curvature_rate()


@pytest.mark.parametrize("bad", [
    lambda: smooth([[0, 0], [50, 0], [50, 50]], float("nan")),
    lambda: smooth([[0, 0], [50, 0], [50, 50]], 0.0),
    lambda: smooth([[0, 0], [50, 0], [50, 50]], -1.0),
    lambda: smooth([[0, 0], [50, 0], [50, 50]], "a"),
    lambda: smooth([[0, 0], [50, float("nan")], [50, 50]], 0.5),
    lambda: smooth([[0, 0]], 0.5),
    lambda: smooth([[0, 0, 0], [1, 1, 1]], 0.5),
    lambda: corner_spirals([0, 0], [50, float("nan")], [50, 50], 0.5),
    lambda: corner_spirals([0, 0], [50, 0], [50, 50], 0.5, d=-1.0),
    lambda: corner_d(1.0, 0.0),
    lambda: corner_d(-0.1, 0.5),
])
def test_bad_input_raises_smoothing_error(bad):
    with pytest.raises(SmoothingError):
        bad()


def test_corner_d_is_infinite_for_a_u_turn():
    assert corner_d(math.pi, 0.5) == math.inf


# -- the float engine against the readable reference ----------------------------------------------------------
_polyline = st.lists(st.tuples(st.floats(-200, 200), st.floats(-200, 200)), min_size=2, max_size=7)


@settings(max_examples=200, deadline=None)
@given(_polyline, st.floats(0.01, 5.0), st.sampled_from(["exact", "paper"]))
@example([(0.0, 0.0), (50.0, 0.0), (0.0, 1e-12)], 0.5, "exact")  # a U-turn to rounding
@example([(0.0, 0.0), (10.0, 0.0), (10.0, 10.0)], 5.0, "exact")  # legs that hold their corners
def test_engine_gives_the_reference_corners_and_errors(pts, kappa, c2):
    """``engine.smooth_corners_min`` (plain floats, no checks) builds the very corners of the readable
    ``smooth_corners`` (every float equal), and fails with the same error on the same waypoint or leg."""
    from methods.g2cbs import engine

    W = np.array(pts, dtype=float)
    if np.any(np.hypot(*np.diff(W, axis=0).T) == 0.0):
        with pytest.raises(SmoothingError):
            smooth_corners(W, kappa, c2)
        return
    try:
        ref = smooth_corners(W, kappa, c2)
    except (LegTooShortError, UTurnError) as e:
        with pytest.raises(type(e)) as got:
            engine.smooth_corners_min(W.tolist(), kappa, c2)
        assert str(got.value) == str(e)
        return
    fast = engine.smooth_corners_min(W.tolist(), kappa, c2)
    assert [c.__reduce__() for c in fast] == [c.__reduce__() for c in ref]
    frames, dl = engine.min_distances(W.tolist(), kappa, constants(c2)[3])
    gam, d = corner_distances(W, kappa, c2)
    assert [f[0] for f in frames] == gam.tolist() and dl[1:-1] == d.tolist()
