"""Each erratum of docs/errata.md confirmed: the printed form failing, the mended one holding.

The printed variants are rebuilt here from the paper's equations (an independent oracle), not taken from
the library.
"""

import math

import numpy as np
import pytest

from methods import get_method
from methods.g2cbs import (
    C1,
    C2_EXACT,
    LegTooShortError,
    UTurnError,
    constants,
    corner_cut,
    corner_d,
    corner_spirals,
    gamma_max,
    smooth,
)
from methods.g2cbs.equations import d_half_pi
from methods.g2cbs.paper import crossed_leg, printed_steps
from methods.geometry import CubicBezier
from scenarios import Obstacle, Scenario


def printed_corner(gamma, kappa, k_with_cos: bool, e3_sign: float, c2="exact"):
    """Eqs. (1)-(20) as printed, with the two choices the errata discuss (corner at the origin)."""
    c1, _, c3, c4 = constants(c2)
    u1 = np.array([-1.0, 0.0])
    u2 = np.array([math.cos(gamma), math.sin(gamma)])
    d = c4 * math.tan(gamma / 2) / (kappa * math.cos(gamma / 2))  # eq. (19)
    g, h = c1 * c3 * d, c3 * d  # eqs. (12), (13)
    k = 6 * c3 * d / (c1 + 4)  # eq. (14) as printed
    if k_with_cos:
        k *= math.cos(gamma / 2)
    B0 = d * u1
    B1 = B0 - g * u1
    B2 = B1 - h * u1
    E0 = d * u2
    E1 = E0 - g * u2
    E2 = E1 - h * u2
    ud = (E2 - B2) / np.linalg.norm(E2 - B2)  # eq. (11)
    B3 = B2 + k * ud  # eq. (4)
    E3 = E2 + e3_sign * k * ud  # eq. (8): printed with +
    return np.array([B0, B1, B2, B3]), np.array([E0, E1, E2, E3])


def gap_and_peak(B, E):
    return float(np.linalg.norm(B[3] - E[3])), max(CubicBezier(B).max_abs_curvature(),
                                                   CubicBezier(E).max_abs_curvature())


def test_erratum_1_k_needs_cos_half_gamma():
    # printed k (with E3's sign mended): the spirals miss each other by 0.84 m, peak only 0.31
    gap, peak = gap_and_peak(*printed_corner(math.pi / 2, 0.5, k_with_cos=False, e3_sign=-1))
    assert gap == pytest.approx(0.84, abs=0.005)
    assert peak == pytest.approx(0.31, abs=0.005)
    # mended: they meet on the bisector and the peak is exactly kappa_max, for every gamma tried
    for deg in range(5, 171, 5):
        g = math.radians(deg)
        B, E = printed_corner(g, 0.5, k_with_cos=True, e3_sign=-1)
        gap, peak = gap_and_peak(B, E)
        assert gap <= 1e-12
        assert peak == pytest.approx(0.5, rel=1e-9)
        bisector = np.array([math.cos(g / 2 + math.pi / 2), math.sin(g / 2 + math.pi / 2)])
        assert abs(B[3][0] * bisector[1] - B[3][1] * bisector[0]) <= 1e-12  # the joint is on the bisector
        # and the library's corner is the same curve
        Bl, El = corner_spirals([-50, 0], [0, 0], 50 * np.array([math.cos(g), math.sin(g)]), 0.5)
        assert Bl == pytest.approx(B, abs=1e-12) and El == pytest.approx(E, abs=1e-12)


def test_erratum_2_e3_takes_a_minus():
    for deg in (30, 90, 150):
        gap_plus, _ = gap_and_peak(*printed_corner(math.radians(deg), 0.5, True, e3_sign=+1))
        gap_minus, _ = gap_and_peak(*printed_corner(math.radians(deg), 0.5, True, e3_sign=-1))
        # with +, E3 = E2 + k u_d lands a whole |E2 - B2| away from B3
        B, E = printed_corner(math.radians(deg), 0.5, True, -1)
        assert gap_plus == pytest.approx(np.linalg.norm(E[2] - B[2]), rel=1e-12)
        assert gap_plus > 0.1
        assert gap_minus <= 1e-12


def test_erratum_3_and_4_constants():
    c1, c2, c3, c4 = constants("exact")
    assert c1 == pytest.approx(0.5797959, abs=1e-7)
    assert c2 == pytest.approx((c1 + 1) * (c1 + 4), rel=1e-15)
    assert c2 == pytest.approx(7.235143, abs=1e-6)
    assert round(c1, 2) == 0.58 and (round(c1, 2) + 1) * (round(c1, 2) + 4) == pytest.approx(7.2364)
    assert c3 == pytest.approx((c1 + 4) / (c2 + 6))
    assert c4 == pytest.approx((c1 + 4) ** 2 / (54 * c3))
    # The notes quote c4 = 1.12259; that is the value with the printed, rounded c2. With the exact c2 it is
    # 1.12249 (a finding of this project, recorded in docs/g2cbs-paper.md).
    assert c4 == pytest.approx(1.12249, abs=1e-5)
    assert constants("paper")[3] == pytest.approx(1.12259, abs=1e-5)
    # the rounded c2 leaves a joint gap of 4.3e-4 m at gamma = 90 deg, kappa = 0.5
    W = ([-50, 0], [0, 0], [0, 50])
    Bp, Ep = corner_spirals(*W, 0.5, c2="paper")
    assert np.linalg.norm(Bp[3] - Ep[3]) == pytest.approx(4.3e-4, abs=0.05e-4)
    Be, Ee = corner_spirals(*W, 0.5)
    assert np.linalg.norm(Be[3] - Ee[3]) <= 1e-14
    assert C2_EXACT == (C1 + 1) * (C1 + 4)


def test_erratum_6_corner_cut_exceeds_a_fillets():
    for deg in (20, 60, 90, 140):
        g = math.radians(deg)
        kappa = 0.5
        B, _ = corner_spirals([-100, 0], [0, 0], 100 * np.array([math.cos(g), math.sin(g)]), kappa)
        cut = np.linalg.norm(B[3])  # the joint is the curve's closest point to the corner
        assert cut == pytest.approx(0.5089 * math.tan(g / 2) ** 2 / kappa, rel=1e-3)
        assert cut > (1 / math.cos(g / 2) - 1) / kappa
        # the curve runs inside the corner (towards the inside of the turn)
        inward = np.array([math.cos(g / 2 + math.pi / 2), math.sin(g / 2 + math.pi / 2)])
        assert np.dot(B[3], inward) > 0


@pytest.mark.parametrize("deg", [3, 20, 60, 90, 140, 170])
@pytest.mark.parametrize("kappa", [0.05, 0.5, 2.0])
def test_corner_cut_is_the_distance_from_the_corner_to_the_curve(deg, kappa):
    """corner_cut against an independent measure: the least distance from the corner point to 20001 points
    of each spiral of the smoothed corner, and against errata 6's approximation 0.5089 tan^2(gamma/2) /
    kappa (good to 1e-3 up to 140 degrees, the approximation's own range)."""
    g = math.radians(deg)
    B, E = printed_corner(g, kappa, k_with_cos=True, e3_sign=-1)  # eqs. (1)-(19) from this file, corner at 0
    t = np.linspace(0.0, 1.0, 20001)[:, None]
    bern = np.hstack([(1 - t) ** 3, 3 * (1 - t) ** 2 * t, 3 * (1 - t) * t ** 2, t ** 3])
    dense = min(np.min(np.hypot(*(bern @ P).T)) for P in (B, E))
    cut = corner_cut(g, kappa)
    assert cut == pytest.approx(dense, rel=1e-9, abs=1e-12)  # the nearest point is the joint, a sample
    assert cut <= dense + 1e-12
    if deg <= 140:
        assert cut == pytest.approx(0.5089 * math.tan(g / 2) ** 2 / kappa, rel=1e-3)
    # with a larger d the cut grows in proportion (every control point scales with d)
    d = corner_d(g, kappa)
    assert corner_cut(g, kappa, d=2.0 * d) == pytest.approx(2.0 * cut, rel=1e-12)


def test_corner_cut_edges_and_bad_input():
    assert corner_cut(0.0, 0.5) == 0.0  # straight: no spirals, the curve passes the corner
    with pytest.raises(ValueError):
        corner_cut(math.pi, 0.5)  # U-turn
    with pytest.raises(ValueError):
        corner_cut(1.0, -0.5)
    with pytest.raises(ValueError):
        corner_cut(1.0, 0.5, d=0.0)


def test_eq22_is_eq19_at_a_right_angle():
    for c2 in ("exact", "paper"):
        for kappa in (0.1, 0.5, 3.0):
            assert d_half_pi(kappa, constants(c2)[3]) == pytest.approx(corner_d(math.pi / 2, kappa, c2), rel=1e-14)


def test_erratum_7_preconditions():
    kappa = 0.5
    d90 = corner_d(math.pi / 2, kappa)
    with pytest.raises(LegTooShortError):  # d_i + d_{i+1} > leg
        smooth([[0, 0], [20, 0], [20, 1.9 * d90], [40, 1.9 * d90]], kappa)
    with pytest.raises(UTurnError):  # d -> infinity as gamma -> pi
        smooth([[0, 0], [20, 0], [10, 0]], kappa)
    assert corner_d(math.pi - 1e-6, kappa) > 1e6
    # gamma -> 0: control points collapse onto the corner, no NaN, treated as straight below 1e-9
    p = smooth([[0, 0], [20, 0], [40, 1e-11]], kappa)
    assert len(p.pieces) == 1 and np.isfinite(p.length)
    # atan2, not arccos: a 1e-8 rad corner is resolved (arccos of the rounded cosine gives 0)
    w = np.array([[0, 0], [20, 0], [40, 20 * math.tan(1e-8)]])
    a, b = w[1] - w[0], w[2] - w[1]
    assert math.acos(min(1.0, np.dot(a, b) / np.linalg.norm(a) / np.linalg.norm(b))) == 0.0
    p = smooth(w, kappa)
    assert len(p.pieces) == 4 and p.max_curvature() == pytest.approx(kappa, rel=1e-6)
    # the largest deflection a leg of length L can take at one end
    for L in (1.0, 10.0, 100.0):
        g = gamma_max(L, kappa)
        q = L * kappa / constants()[3]
        assert g == pytest.approx(2 * math.asin((math.sqrt(1 + 4 * q * q) - 1) / (2 * q)))
        far = 3 * L + 50  # a second leg long enough for whatever the first one holds
        smooth([[0, 0], [L, 0], [L + far * math.cos(g * 0.999), far * math.sin(g * 0.999)]], kappa)
        with pytest.raises(LegTooShortError):
            smooth([[0, 0], [L, 0], [L + far * math.cos(g * 1.001), far * math.sin(g * 1.001)]], kappa)


def test_erratum_8_minimum_d_makes_slight_corners_abrupt():
    kappa = 0.5

    def rate(deg):
        g = math.radians(deg)
        return smooth([[-100, 0], [0, 0], 100 * np.array([math.cos(g), math.sin(g)])], kappa).max_curvature_rate()

    assert rate(10) / rate(90) == pytest.approx(45, rel=0.1)


# --- the avoidance strategy, steps a-p -------------------------------------------------------------------

NOTES_ROUTE = np.array([[0.0, 0.0], [80.0, 0.0], [80.0, 60.0]])
NOTES_OBSTACLE = Obstacle([35.0, 1.0], 5.0, 1.0)


def test_strategy_eq23_puts_w0_inside_the_circle_and_w1w2_cannot_hold_its_corners():
    st = printed_steps(NOTES_ROUTE, NOTES_OBSTACLE, 0.5, leg=0)
    half_chord = np.linalg.norm(st.Pc2 - st.Pc1) / 2
    assert st.d_pi2 == pytest.approx(3.18, abs=0.01)
    assert st.a_i == pytest.approx(0.7, abs=0.05)
    assert half_chord == pytest.approx(5.9, abs=0.05)
    assert st.d_pi2 + st.a_i - half_chord < 0  # the min() of eq. (23) is negative ...
    assert np.linalg.norm(st.W0 - NOTES_OBSTACLE.center) < NOTES_OBSTACLE.safety_radius  # ... W0 inside
    assert np.dot(st.W0 - st.Pc1, st.u) > 0  # past Pc1
    # a_i from eq. (27) makes the leg W1-W2 2 a_i ~ 1.3-1.5 m long; its corners need more
    assert np.linalg.norm(st.W2 - st.W1) == pytest.approx(2 * st.a_i)
    r = get_method("g2cbs-paper").plan(Scenario(NOTES_ROUTE, [NOTES_OBSTACLE], 0.5))
    assert r.status == "failed" and "cannot hold" in r.message


def test_strategy_eq26_minus_and_a_i_readings():
    st = printed_steps(NOTES_ROUTE, NOTES_OBSTACLE, 0.5, leg=0)
    half_chord = np.linalg.norm(st.Pc2 - st.Pc1) / 2
    step = min(st.d_pi2 + st.a_f - half_chord, np.linalg.norm(NOTES_ROUTE[1] - st.Pc2) / 2)
    assert st.W3 == pytest.approx(st.Pc2 - step * st.u)  # eq. (26) as printed
    # the reading symmetric with eq. (23), Pc2 + min(...) u, fails the same way W0 does: the min is
    # negative here, so it puts W3 back inside the safety circle
    assert step < 0
    assert np.linalg.norm(st.Pc2 + step * st.u - NOTES_OBSTACLE.center) < NOTES_OBSTACLE.safety_radius
    # every reading: smoothed without the leg check, the path enters the safety circle by metres
    for w2_a, w3_sign in (("a_i", -1), ("a_i", +1), ("a_f", -1), ("a_f", +1)):
        a = st.a_i if w2_a == "a_i" else st.a_f
        half_chord = np.linalg.norm(st.Pc2 - st.Pc1) / 2
        W3 = st.Pc2 + w3_sign * min(st.d_pi2 + st.a_f - half_chord,
                                    np.linalg.norm(NOTES_ROUTE[1] - st.Pc2) / 2) * st.u
        W = np.array([NOTES_ROUTE[0], st.W0, st.W1, st.Pt + a * st.u, W3, NOTES_ROUTE[1], NOTES_ROUTE[2]])
        path = _smooth_ignoring_legs(W, 0.5)
        penetration = NOTES_OBSTACLE.safety_radius - path.min_distance(NOTES_OBSTACLE.center)
        assert 1.5 < penetration < 3.0, (w2_a, w3_sign, penetration)
        assert penetration > NOTES_OBSTACLE.margin  # into the obstacle itself


def _smooth_ignoring_legs(W, kappa):
    """G2CBS through W without the leg check (overlapping corners allowed), to measure clearance."""
    from methods.g2cbs import corner_pieces, smooth_corners
    from methods.geometry import Path
    corners = smooth_corners(W, kappa, rtol=np.inf)
    pieces = []
    for c in corners:
        pieces += list(corner_pieces(c))
    return Path(pieces)


def random_notes_scenario(rng):
    """The notes' random set: 3-6 waypoints, kappa 0.2-2, obstacle radius 3-10 m (+1 m margin) on a leg."""
    n = rng.integers(3, 7)
    heading, p, W = 0.0, np.zeros(2), [np.zeros(2)]
    for _ in range(n - 1):
        p = p + rng.uniform(40, 150) * np.array([math.cos(heading), math.sin(heading)])
        W.append(p.copy())
        heading += rng.choice([-1, 1]) * rng.uniform(math.radians(15), math.radians(120))
    W = np.array(W)
    leg = rng.integers(0, n - 1)
    r = rng.uniform(3, 10)
    a, b = W[leg], W[leg + 1]
    u = (b - a) / np.linalg.norm(b - a)
    L = np.linalg.norm(b - a)
    along = rng.uniform(r + 2, L - r - 2)
    c = a + along * u + rng.uniform(-(r + 1), r + 1) * 0.95 * np.array([-u[1], u[0]])
    return Scenario(W, [Obstacle(c, r, 1.0)], rng.uniform(0.2, 2.0))


def test_strategy_on_random_routes_mostly_fails_and_never_clears():
    rng = np.random.default_rng(20261212)
    m = get_method("g2cbs-paper")
    counts = {"ok": 0, "infeasible": 0, "failed": 0}
    ok_clearances = []
    for _ in range(300):
        s = random_notes_scenario(rng)
        if crossed_leg(s.waypoints, s.obstacles[0]) is None:
            continue
        res = m.plan(s)
        counts[res.status] += 1
        if res.status == "ok":
            ok_clearances.append(res.path.min_distance(s.obstacles[0].center) - s.obstacles[0].safety_radius)
    total = sum(counts.values())
    # the notes: ~85% legs cannot hold their corners, ~5% rejected by (31)/(33), the rest cut in
    # measured on 2000 such scenarios: 80% failed, 7% infeasible, 13% ok with median clearance -3.4 m
    assert counts["failed"] / total > 0.6
    assert counts["ok"] > 0
    assert np.all(np.array(ok_clearances) <= 1e-9)  # not one printed path keeps clear of the circle
    assert np.median(ok_clearances) < -1.0  # typically it cuts into the obstacle itself


def test_strategy_eq30_is_the_interior_angle():
    """Eq. (30) as printed measures the angle between W_h - W_i and W_f - W_i: pi for a route running
    straight through W_i, so d_eta is infinite and check (31) always fails; the deflection reading
    (eta="deflection") gives 0 there, as eq. (32) does for alpha."""
    W = np.array([[-50.0, 0.0], [0.0, 0.0], [80.0, 0.0], [80.0, 60.0]])  # W_h, W_i, W_f, W_g: straight at W_i
    ob = Obstacle([35.0, 1.0], 5.0, 1.0)
    printed = printed_steps(W, ob, 0.5, leg=1)
    assert printed.eta == pytest.approx(math.pi) and math.isinf(printed.d_eta) and printed.failed_check == 31
    reading = printed_steps(W, ob, 0.5, leg=1, eta_form="deflection")
    assert reading.eta == pytest.approx(0.0, abs=1e-12) and reading.d_eta == 0.0 and reading.failed_check != 31
    sc = Scenario(W, [ob], 0.5)
    assert get_method("g2cbs-paper").plan(sc).status == "infeasible"
    assert get_method("g2cbs-paper", eta="deflection").plan(sc).info["failed_check"] != 31


def test_strategy_eq21_eq27_a_i_shrinks_as_w_i_moves_away():
    """a_i = min(chord/2, dm_i) with dm_i from gamma_m = arctan(2 d_p / |Pm_i - W_i|) (eqs. 21, 27): the
    farther W_i is from the circle, the smaller gamma_m, dm_i and a_i, while the deflection the printed
    W0-W1 leg really makes stays the same; so W1W2 = 2 a_i gets shorter than its two corners need."""
    ob = Obstacle([0.0, 1.0], 5.0, 1.0)
    a, turn, need = [], [], []
    for start in (-20.0, -40.0, -80.0, -160.0):
        W = np.array([[start, 0.0], [60.0, 0.0], [60.0, 60.0]])
        st = printed_steps(W, ob, 0.5, leg=0)
        assert st.failed_check is None  # checks (31), (33) pass: they never look at W1W2
        a.append(st.a_i)
        g1 = math.atan2(abs((st.W1 - st.W0)[1]), (st.W1 - st.W0)[0])  # the turn at W1 (W1W2 is along u)
        g2 = math.atan2(abs((st.W3 - st.W2)[1]), (st.W3 - st.W2)[0])  # the turn at W2
        turn.append(g1)
        need.append(corner_d(g1, 0.5) + corner_d(g2, 0.5))  # what W1W2 must hold
    assert all(x > y for x, y in zip(a, a[1:], strict=False))  # a_i halves as the distance doubles
    assert max(turn) - min(turn) < 1e-9 and math.degrees(turn[0]) == pytest.approx(57.6, abs=0.1)
    assert 2 * a[0] > need[0] and all(2 * x < y for x, y in zip(a[1:], need[1:], strict=True))


def test_paper_method_interpretations_where_the_text_is_silent():
    """g2cbs-paper's readings (docs/errata.md): the first crossed leg, a tangent circle does not cross, no
    contact point on the leg is `failed`, a centre on the route goes left, several crossing circles are
    `failed`."""
    m = get_method("g2cbs-paper")
    W = np.array([[0.0, 0.0], [80.0, 0.0], [80.0, 80.0]])
    r = m.plan(Scenario(W, [Obstacle([80.0, 40.0], 5.0, 1.0)], 0.5))  # crosses the second leg only
    assert r.info["leg"] == 1
    tangent = m.plan(Scenario(W, [Obstacle([40.0, 6.0], 5.0, 1.0)], 0.5))  # centre exactly R from the leg
    assert tangent.status == "ok" and "no safety circle crosses" in tangent.message
    inside = m.plan(Scenario(W, [Obstacle([4.0, 1.0], 5.0, 1.0)], 0.5))  # W_i inside the safety circle
    assert inside.status == "failed" and "inside the safety circle" in inside.message
    st = printed_steps(W, Obstacle([40.0, 0.0], 5.0, 1.0), 0.5, leg=0)  # centre on the route: a tie
    assert st.side == "left" and st.Pt == pytest.approx([40.0, 6.0])
    two = m.plan(Scenario(np.array([[0.0, 0.0], [160.0, 0.0]]), [Obstacle([40.0, 1.0], 5.0, 1.0),
                                                               Obstacle([120.0, -1.0], 5.0, 1.0)], 0.5))
    assert two.status == "failed" and "one obstacle" in two.message
    assert m.skip(Scenario(np.array([[0.0, 0.0], [160.0, 0.0]]), [Obstacle([40.0, 1.0], 5.0, 1.0),
                                                                Obstacle([120.0, -1.0], 5.0, 1.0)], 0.5))
