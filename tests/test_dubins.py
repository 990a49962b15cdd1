"""The Dubins primitive, checked against things it does not compute itself.

* endpoints: RK4 integration of x' = cos θ, y' = sin θ, θ' = u/r with the word's controls u ∈ {−1, 0, 1};
* lengths: closed forms (straight ahead, a pure turn of φ ≤ π, paths built forward from known controls),
  the lower bound max(|p1 − p0|, r·|Δθ|) (|θ'| ≤ 1/r);
* symmetry: the mirror y → −y swaps L and R at the same length; the reversed problem has the same length;
* brute force: the minimum over the six words taken separately, and a dense search with root refinement
  over the CSC/CCC constructions (tangent lines and middle circles found numerically, not by formula);
* the numpy batch agrees with the scalar solver; bad input raises DubinsError (a ValueError).
"""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from methods.dubins import (
    SNAP,
    WORDS,
    DubinsError,
    all_paths,
    shortest_path,
    shortest_paths,
    word_path,
)
from methods.geometry import Arc, Line

TURN = {"L": 1, "S": 0, "R": -1}
SWAP = str.maketrans("LR", "RL")


def wrap(a: float) -> float:
    return math.remainder(a, 2.0 * math.pi)


# -- independent references --------------------------------------------------------------------------------
def rk4_endpoint(q0, word: str, segments, r: float, steps_per_radius: int = 40):
    """Integrate the unicycle with unit speed and turn rate u/r along each segment (RK4)."""
    x, y, th = map(float, q0)
    for ch, s in zip(word, segments, strict=True):
        if s <= 0.0:
            continue
        u = TURN[ch] / r
        n = max(8, math.ceil(s / r * steps_per_radius))
        h = s / n

        def f(state, u=u):
            return (math.cos(state[2]), math.sin(state[2]), u)

        for _ in range(n):
            st0 = (x, y, th)
            k1 = f(st0)
            k2 = f(tuple(a + 0.5 * h * b for a, b in zip(st0, k1, strict=True)))
            k3 = f(tuple(a + 0.5 * h * b for a, b in zip(st0, k2, strict=True)))
            k4 = f(tuple(a + h * b for a, b in zip(st0, k3, strict=True)))
            x, y, th = (a + h / 6.0 * (b1 + 2 * b2 + 2 * b3 + b4)
                        for a, b1, b2, b3, b4 in zip(st0, k1, k2, k3, k4, strict=True))
    return x, y, th


def forward(q0, word: str, segments, r: float):
    """End pose of a word driven with given segment lengths, through the geometry home's pieces
    (``Arc.from_pose`` works from the turning centre: a different computation from the solver's own step)."""
    x, y, th = map(float, q0)
    for ch, s in zip(word, segments, strict=True):
        u = TURN[ch]
        if s <= 0.0:
            continue
        if u == 0:
            x, y = x + s * math.cos(th), y + s * math.sin(th)
        else:
            arc = Arc.from_pose((x, y), th, u / r, s)
            (x, y), th = arc.end, th + u * s / r
    return x, y, th


def left_normal(th):
    return np.array([-math.sin(th), math.cos(th)])


def dense_csc_length(q0, q1, r: float, word: str, n: int = 4000) -> float:
    """Shortest path of a CSC word by search: sweep the first arc's angle, find where the departing line is
    tangent to the final circle (sign change of the lateral offset, refined by brentq), keep lines going
    forward. Returns inf if none."""
    s1, s3 = TURN[word[0]], TURN[word[2]]
    p0, p1 = np.array(q0[:2], float), np.array(q1[:2], float)
    c0 = p0 + s1 * r * left_normal(q0[2])
    c1 = p1 + s3 * r * left_normal(q1[2])

    def depart(a):  # pose after turning by angle a (rad) on the first circle
        th = q0[2] + s1 * a
        return c0 - s1 * r * left_normal(th), th

    def lateral(a):
        p, th = depart(a)
        u = np.array([math.cos(th), math.sin(th)])
        d = c1 - p
        return u[0] * d[1] - u[1] * d[0] - s3 * r

    grid = np.linspace(0.0, 2.0 * math.pi, n + 1)
    vals = np.array([lateral(a) for a in grid])
    # a root on a grid point (e.g. a = 0: the goal straight ahead) shows as a rounding-sized value that
    # need not change sign across either neighbouring cell: count it as a root there
    tol = 1e-12 * (r + float(np.hypot(*(c1 - c0))))
    best = math.inf
    for i in range(n):
        if abs(vals[i]) <= tol or vals[i] * vals[i + 1] < 0.0:
            a = grid[i] if abs(vals[i]) <= tol else brentq(lateral, grid[i], grid[i + 1], xtol=1e-14, rtol=1e-15)
            p, th = depart(a)
            u = np.array([math.cos(th), math.sin(th)])
            line = float(np.dot(c1 - p, u))
            if line < -1e-9:
                continue
            q = wrap_turn(s3 * (q1[2] - th))
            best = min(best, r * a + max(line, 0.0) + r * q)
    return best


def dense_ccc_length(q0, q1, r: float, word: str, n: int = 4000) -> float:
    """Shortest path of a CCC word by search: sweep the middle circle's centre around the first circle at
    distance 2r, find where it is also 2r from the final circle (brentq), and measure the three arcs."""
    s = TURN[word[0]]
    c0 = np.array(q0[:2], float) + s * r * left_normal(q0[2])
    c1 = np.array(q1[:2], float) + s * r * left_normal(q1[2])

    def cm(w):
        return c0 + 2 * r * np.array([math.cos(w), math.sin(w)])

    def g(w):
        return float(np.hypot(*(cm(w) - c1))) - 2 * r

    grid = np.linspace(-math.pi, math.pi, n + 1)
    vals = np.array([g(w) for w in grid])
    best = math.inf
    for i in range(n):
        if vals[i] * vals[i + 1] < 0.0:
            w = brentq(g, grid[i], grid[i + 1], xtol=1e-14, rtol=1e-15)
            m = cm(w)
            psi1 = w + s * math.pi / 2  # heading at the first tangency (position angle w on circle c0)
            e = m - c1
            psi2 = math.atan2(e[1], e[0]) + s * math.pi / 2  # heading at the second tangency, on circle c1
            t = wrap_turn(s * (psi1 - q0[2]))
            p = wrap_turn(-s * (psi2 - psi1))
            q = wrap_turn(s * (q1[2] - psi2))
            best = min(best, r * (t + p + q))
    return best


def degenerate(q0, q1, r, eps=1e-6) -> bool:
    """Turning circles coincident, touching (2r) or 4r apart: where a sign-change search cannot see roots."""
    for s0 in (1, -1):
        for s1 in (1, -1):
            c0 = np.array(q0[:2], float) + s0 * r * left_normal(q0[2])
            c1 = np.array(q1[:2], float) + s1 * r * left_normal(q1[2])
            D = float(np.hypot(*(c1 - c0))) / r
            if min(abs(D), abs(D - 2.0), abs(D - 4.0)) < eps:
                return True
    return False


def wrap_turn(a: float) -> float:
    """A turn angle in [0, 2 pi), with a full turn lost to rounding (a -> 2 pi within 1e-10 rad, e.g. a
    heading of 1e-285 rad) counted as no turn: the module's documented convention, else a 2 pi loop."""
    m = a % (2 * math.pi)
    return 0.0 if m > 2 * math.pi - 1e-10 else m


def dense_length(q0, q1, r, word):
    return dense_ccc_length(q0, q1, r, word) if word[1] != "S" else dense_csc_length(q0, q1, r, word)


# -- strategies ------------------------------------------------------------------------------------------
coord = st.floats(-30.0, 30.0, allow_nan=False)
heading = st.floats(-4.0, 4.0, allow_nan=False)
pose = st.tuples(coord, coord, heading)
radius = st.floats(0.2, 10.0, allow_nan=False)


def check_endpoint(dp, q1, tol):
    path = dp.path
    assert path is not None
    end = path.end
    assert math.hypot(end[0] - q1[0], end[1] - q1[1]) <= tol
    assert abs(wrap(path.end_heading - q1[2])) <= tol / dp.radius + 1e-12
    # the path leaves out segments no longer than SNAP radii (documented): at most three of them
    assert math.isclose(path.length, dp.length, rel_tol=1e-12, abs_tol=3 * SNAP * dp.radius + 1e-12)


# -- endpoints ---------------------------------------------------------------------------------------------
@settings(max_examples=60, deadline=None)
@given(pose, pose, radius)
def test_endpoint_reached_by_integrating_the_controls(q0, q1, r):
    dp = shortest_path(q0, q1, r)
    x, y, th = rk4_endpoint(q0, dp.word, dp.segments, r)
    scale = max(r, dp.length, 1.0)
    assert math.hypot(x - q1[0], y - q1[1]) <= 1e-7 * scale
    assert abs(wrap(th - q1[2])) <= 1e-9


@settings(max_examples=150, deadline=None)
@given(pose, pose, radius)
@example((-1.0, 0.0, 1e-10), (0.0, 0.0, 0.0), 1.0)  # a first arc of exactly SNAP radii, left out
def test_path_pieces_end_at_goal_and_are_G1_with_curvature_in_the_set(q0, q1, r):
    dp = shortest_path(q0, q1, r)
    if dp.length == 0.0:
        assert dp.path is None
        return
    scale = max(r, dp.length, 1.0)
    check_endpoint(dp, q1, 1e-9 * scale)
    path = dp.path
    assert np.allclose(path.start, q0[:2], atol=1e-12 * scale)
    assert abs(wrap(path.start_heading - q0[2])) <= 1e-12
    for piece in path.pieces:
        assert isinstance(piece, (Arc, Line))
        assert piece.length > 0.0
        k = piece.curvature_at(np.array([0.0, piece.length]))
        assert np.all(np.isclose(np.abs(k), 1.0 / r, rtol=1e-12) | (k == 0.0))
    expected = [TURN[ch] / r for ch, s in zip(dp.word, dp.segments, strict=True) if s > SNAP * r]
    assert len(path.pieces) == len(expected)
    assert len(path.joints()) == len(expected) - 1
    for j, joint in enumerate(path.joints()):
        assert joint.position_gap <= 1e-9 * scale
        assert abs(joint.heading_jump) <= 1e-9
        assert math.isclose(joint.curvature_jump, expected[j + 1] - expected[j], abs_tol=1e-9 / r)


# -- closed forms ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("th", [0.0, 0.3, -2.0, math.pi, 5.5])
@pytest.mark.parametrize("dist", [1e-3, 0.7, 10.0, 1234.5])
def test_straight_ahead_is_the_distance_never_a_loop(th, dist):
    q0 = (3.1, -7.2, th)
    q1 = (3.1 + dist * math.cos(th), -7.2 + dist * math.sin(th), th)
    dp = shortest_path(q0, q1, 2.5)
    assert math.isclose(dp.length, dist, rel_tol=1e-9, abs_tol=1e-9)
    assert dp.word == "LSL" and dp.segments[0] == 0.0 and dp.segments[2] == 0.0  # tie rule: LSL first


@pytest.mark.parametrize("side", [1, -1])
@pytest.mark.parametrize("phi", [1e-6, 1e-3, 0.5, 1.0, math.pi / 2, 2.5, math.pi])
@pytest.mark.parametrize("frame", [(0.0, 0.0, 0.0), (12.3, -4.5, 1.1), (-100.0, 250.0, -2.9)])
def test_goal_on_the_turning_circle_is_a_single_arc(side, phi, frame):
    """A pure turn by φ ≤ π is optimal (length ≥ r|Δθ|), so the length is rφ: never a 2π loop, in any
    frame (the rotation and translation put rounding into every quantity)."""
    r = 3.0
    x0, y0, th0 = frame
    th1 = th0 + side * phi
    q1 = (x0 + side * r * (math.sin(th1) - math.sin(th0)), y0 - side * r * (math.cos(th1) - math.cos(th0)), th1)
    dp = shortest_path((x0, y0, th0), q1, r)
    assert math.isclose(dp.length, r * phi, rel_tol=1e-7, abs_tol=1e-9)
    assert dp.length < r * (phi + 1.0)  # not the loop
    assert all(TURN[ch] == side for ch, s in zip(dp.word, dp.segments, strict=True) if s > 0)
    check_endpoint(dp, q1, 1e-8)


def test_half_turn_u_turn_closed_form():
    dp = shortest_path((0.0, 0.0, 0.0), (0.0, 4.0, math.pi), 2.0)
    assert math.isclose(dp.length, 2.0 * math.pi, rel_tol=1e-12)
    assert dp.word == "LSL" and len(dp.path.pieces) == 1


def test_parallel_offset_lsl_closed_form():
    """Goal offset to the left and turned fully round (heading π), farther than 2r sideways: L(π/2) S L(π/2)
    with the straight part = offset − 2r, length πr + offset − 2r; and the mirror image for RSR."""
    r, h = 2.0, 11.0
    dp = shortest_path((0.0, 0.0, 0.0), (0.0, h, math.pi), r)
    assert dp.word == "LSL"
    assert np.allclose(dp.segments, (r * math.pi / 2, h - 2 * r, r * math.pi / 2), atol=1e-12)
    mirrored = shortest_path((0.0, 0.0, 0.0), (0.0, -h, -math.pi), r)
    assert mirrored.word == "RSR" and math.isclose(mirrored.length, dp.length, rel_tol=1e-12)


@pytest.mark.parametrize("word", WORDS)
@settings(max_examples=25, deadline=None)
@given(q0=pose, r=radius, u=st.tuples(st.floats(0.05, 0.95), st.floats(0.05, 0.95), st.floats(0.05, 0.95)))
def test_word_recovers_segments_of_a_path_built_from_controls(word, q0, r, u):
    """Drive a word with known segments; the solver's word must reproduce them (CSC: unique) or find one no
    longer (CCC: two middle circles); the shortest path is never longer."""
    if word[1] == "S":
        seg = (u[0] * 2 * math.pi * r, u[1] * 20.0, u[2] * 2 * math.pi * r)
    else:
        seg = (u[0] * 2 * math.pi * r, (1.0 + u[1]) * math.pi * r, u[2] * 2 * math.pi * r)
    q1 = forward(q0, word, seg, r)
    wp = word_path(q0, q1, r, word)
    assert wp is not None
    total = sum(seg)
    if word[1] == "S":
        assert np.allclose(wp.segments, seg, atol=1e-7 * max(r, total))
    else:
        assert wp.length <= total + 1e-7 * max(r, total)
        branches = [p.segments for p in all_paths(q0, q1, r) if p.word == word]
        assert any(np.allclose(b, seg, atol=1e-6 * max(r, total)) for b in branches)
    assert shortest_path(q0, q1, r).length <= total + 1e-9 * max(r, total)


@settings(max_examples=200, deadline=None)
@given(pose, pose, radius)
def test_length_lower_bounds(q0, q1, r):
    dp = shortest_path(q0, q1, r)
    dist = math.hypot(q1[0] - q0[0], q1[1] - q0[1])
    turn = r * abs(wrap(q1[2] - q0[2]))
    assert dp.length >= max(dist, turn) * (1.0 - 1e-9) - 1e-9
    # a shortest Dubins path never needs more than one full loop's worth of arcs per segment
    assert all(0.0 <= s for s in dp.segments)
    arcs = [s for ch, s in zip(dp.word, dp.segments, strict=True) if ch != "S"]
    assert all(s < 2 * math.pi * r for s in arcs)


def test_start_equals_goal_is_zero_length_without_path():
    for q in [(0.0, 0.0, 0.0), (5.0, -3.0, 2.0), (1e6, 1e6, -7.0)]:
        dp = shortest_path(q, q, 1.7)
        assert dp.length == 0.0 and dp.segments == (0.0, 0.0, 0.0)
        assert dp.word == "LSL" and dp.path is None
    # same point, other heading: a real path (turn in place is impossible), ending at the pose
    dp = shortest_path((1.0, 2.0, 0.0), (1.0, 2.0, 1.0), 1.0)
    assert dp.length > 1.0 and dp.path is not None
    check_endpoint(dp, (1.0, 2.0, 1.0), 1e-9)


# -- symmetry ------------------------------------------------------------------------------------------------
@settings(max_examples=150, deadline=None)
@given(pose, pose, radius)
def test_mirror_swaps_left_and_right(q0, q1, r):
    dp = shortest_path(q0, q1, r)
    m0, m1 = (q0[0], -q0[1], -q0[2]), (q1[0], -q1[1], -q1[2])
    dm = shortest_path(m0, m1, r)
    tol = 1e-8 * max(r, dp.length)
    assert abs(dm.length - dp.length) <= tol
    swapped = word_path(m0, m1, r, dp.word.translate(SWAP))
    assert swapped is not None and abs(swapped.length - dp.length) <= tol


@settings(max_examples=150, deadline=None)
@given(pose, pose, radius)
def test_reversal_has_the_same_length(q0, q1, r):
    """Driving the path backwards: from q1 to q0 with both headings turned by π, the word read backwards
    with L and R swapped."""
    dp = shortest_path(q0, q1, r)
    b0, b1 = (q1[0], q1[1], q1[2] + math.pi), (q0[0], q0[1], q0[2] + math.pi)
    db = shortest_path(b0, b1, r)
    tol = 1e-8 * max(r, dp.length)
    assert abs(db.length - dp.length) <= tol
    rev = word_path(b0, b1, r, dp.word[::-1].translate(SWAP))
    assert rev is not None and abs(rev.length - dp.length) <= tol


# -- brute force ---------------------------------------------------------------------------------------------
@settings(max_examples=150, deadline=None)
@given(pose, pose, radius)
def test_shortest_is_min_over_words_with_tie_rule(q0, q1, r):
    dp = shortest_path(q0, q1, r)
    lengths = {}
    for w in WORDS:
        p = word_path(q0, q1, r, w)
        lengths[w] = math.inf if p is None else p.length
    best = min(lengths.values())
    tol = 1e-9 * max(best, r)  # the tie rule may return a word up to this much longer than the minimum
    first = next(w for w in WORDS if lengths[w] <= best + tol)
    assert dp.word == first and dp.length == lengths[first]
    assert best <= dp.length <= best + tol
    ap = all_paths(q0, q1, r)[0]
    assert ap.word == first and ap.length == pytest.approx(dp.length, rel=1e-12, abs=1e-12)


@settings(max_examples=12, deadline=None)
@given(pose, pose, st.floats(0.5, 5.0))
@example((-1.0, 0.0, 6.50810217785734e-285), (0.0, 0.0, 0.0), 1.0)  # heading 1e-285: no 2 pi loop
@example((-1.0, 1.0, 0.0), (0.0, 1.0, 0.0), 1.5587539746006935)  # straight ahead: a root at a = 0
def test_each_word_matches_a_dense_search(q0, q1, r):
    assume(not degenerate(q0, q1, r))
    for w in WORDS:
        p = word_path(q0, q1, r, w)
        ref = dense_length(q0, q1, r, w)
        if p is None:
            assert ref == math.inf
        else:
            assert p.length == pytest.approx(ref, rel=1e-7, abs=1e-7)


@pytest.mark.parametrize("seed", range(4))
def test_shortest_matches_dense_search_over_all_words(seed):
    rng = np.random.default_rng(seed)
    for _ in range(5):
        q0 = (*rng.uniform(-6, 6, 2), rng.uniform(-math.pi, math.pi))
        q1 = (*rng.uniform(-6, 6, 2), rng.uniform(-math.pi, math.pi))  # close: CCC words often win
        r = float(rng.uniform(0.5, 3.0))
        ref = min(dense_length(q0, q1, r, w) for w in WORDS)
        assert shortest_path(q0, q1, r).length == pytest.approx(ref, rel=1e-7, abs=1e-7)


# -- batch ---------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("seed", range(3))
def test_batch_matches_scalar(seed):
    rng = np.random.default_rng(100 + seed)
    n = 600
    A = np.column_stack([rng.uniform(-20, 20, (n, 2)), rng.uniform(-7, 7, n)])
    B = np.column_stack([rng.uniform(-20, 20, (n, 2)), rng.uniform(-7, 7, n)])
    # special rows: start = goal, straight ahead, pure turn, U-turn
    A[:4] = [(0, 0, 0), (1, 1, 0.5), (0, 0, 0), (0, 0, 0)]
    B[:4] = [(0, 0, 0), (1 + 5 * math.cos(0.5), 1 + 5 * math.sin(0.5), 0.5),
             (2 * math.sin(1.0), 2 * (1 - math.cos(1.0)), 1.0), (0, 4, math.pi)]
    r = 2.0
    batch = shortest_paths(A, B, r)
    assert len(batch) == n and batch.segments.shape == (n, 3)
    for i in range(n):
        dp = shortest_path(A[i], B[i], r)
        assert batch.lengths[i] == pytest.approx(dp.length, rel=1e-9, abs=1e-9)
        assert batch.words[i] == dp.word
        assert np.allclose(batch.segments[i], dp.segments, atol=1e-8)
    assert batch.lengths[0] == 0.0 and batch.words[0] == "LSL"
    assert batch.lengths[1] == pytest.approx(5.0) and batch.lengths[2] == pytest.approx(2.0)


def test_batch_empty_and_bad_input():
    out = shortest_paths(np.zeros((0, 3)), np.zeros((0, 3)), 1.0)
    assert len(out) == 0
    with pytest.raises(DubinsError, match="same shape"):
        shortest_paths(np.zeros((3, 3)), np.zeros((2, 3)), 1.0)
    with pytest.raises(DubinsError, match="finite"):
        shortest_paths(np.array([[0, 0, np.nan]]), np.zeros((1, 3)), 1.0)
    with pytest.raises(DubinsError, match="radius"):
        shortest_paths(np.zeros((1, 3)), np.ones((1, 3)), -1.0)


# -- validation and misc ---------------------------------------------------------------------------------
@pytest.mark.parametrize("q0, q1, r, match", [
    ((0, 0, float("nan")), (1, 0, 0), 1.0, "finite"),
    ((0, float("inf"), 0), (1, 0, 0), 1.0, "finite"),
    ((0, 0, 0), (1, 0), 1.0, "three numbers"),
    ((0, 0, 0), "abc", 1.0, "three numbers"),
    ((0, 0, 0), (1, 0, 0), 0.0, "> 0"),
    ((0, 0, 0), (1, 0, 0), -2.0, "> 0"),
    ((0, 0, 0), (1, 0, 0), float("nan"), "> 0"),
    ((0, 0, 0), (1, 0, 0), float("inf"), "> 0"),
    ((0, 0, 0), (1, 0, 0), True, "> 0"),
    ((0, 0, 0), (1, 0, 0), "2", "> 0"),
])
def test_bad_input_raises_typed_error(q0, q1, r, match):
    with pytest.raises(DubinsError, match=match) as e:
        shortest_path(q0, q1, r)
    assert isinstance(e.value, ValueError)


def test_unknown_word_and_pickling():
    with pytest.raises(DubinsError, match="word"):
        word_path((0, 0, 0), (1, 0, 0), 1.0, "LLL")
    dp = shortest_path((0, 0, 0), (3, 4, 1), 1.5)
    back = pickle.loads(pickle.dumps(dp))
    assert back.word == dp.word and back.segments == dp.segments and back.path.length == dp.path.length


def test_all_paths_sorted_and_all_reach_goal():
    rng = np.random.default_rng(7)
    for _ in range(30):
        q0 = (*rng.uniform(-5, 5, 2), rng.uniform(-4, 4))
        q1 = (*rng.uniform(-5, 5, 2), rng.uniform(-4, 4))
        paths = all_paths(q0, q1, 1.3)
        lengths = [p.length for p in paths]
        assert lengths[0] == pytest.approx(shortest_path(q0, q1, 1.3).length)
        assert all(a <= b + 1e-9 for a, b in zip(lengths, lengths[1:], strict=False))
        assert {p.word for p in paths} >= {"LSL", "RSR"}
        for p in paths:
            if p.length > 0:
                check_endpoint(p, q1, 1e-8 * max(1.0, p.length))


@settings(max_examples=150, deadline=None)
@given(q0=pose, r=radius, phi=st.floats(1e-6, 2 * math.pi - 1e-6), side=st.sampled_from([1, -1]))
def test_goal_on_turning_circle_never_costs_an_extra_loop(q0, r, phi, side):
    """Any goal reached by a single arc of φ: the shortest path is never longer than that arc."""
    q1 = forward(q0, "LSL" if side == 1 else "RSR", (r * phi, 0.0, 0.0), r)
    assert shortest_path(q0, q1, r).length <= r * phi * (1 + 1e-9) + 1e-9 * r


@settings(max_examples=150, deadline=None)
@given(q0=pose, r=radius, word=st.sampled_from(WORDS), seg=st.tuples(*[st.sampled_from([0.0, 0.3, 1.0, 2.5])] * 3))
def test_zero_segments_are_not_turned_into_loops(q0, r, word, seg):
    """Paths built with some segments exactly 0 (rounding then puts angles at 2π − ε): the solver's path is
    never longer than the built one, and its arcs are all shorter than a full circle."""
    built = tuple(s * r if ch != "S" else s * 4 * r for ch, s in zip(word, seg, strict=True))
    q1 = forward(q0, word, built, r)
    dp = shortest_path(q0, q1, r)
    assert dp.length <= sum(built) + 1e-9 * max(r, sum(built))
    if dp.length > 0:
        check_endpoint(dp, q1, 1e-8 * max(r, dp.length))
