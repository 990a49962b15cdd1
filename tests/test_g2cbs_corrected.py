"""The corrected G2CBS avoidance strategy (method ``g2cbs``): every ok path is checked with the geometry
home's exact tools (``Path.min_distance``, ``Path.max_curvature``, ``Path.joints``), independently of the
method's own certificate; outcomes on the paper's cases; mirror symmetry; the printed steps as a second
method (``g2cbs`` must succeed wherever their path is collision-free)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from methods import ParameterError, get_method
from methods.g2cbs import smooth
from methods.g2cbs.bounds import bezier_distance_lb
from methods.g2cbs.chains import corner_chain
from methods.g2cbs.corrected import AvoidanceInfeasible, avoidance_waypoints
from methods.g2cbs.frames import LegFrame, contact_points, lateral_distances, paper_side, tangent_points
from methods.geometry import CubicBezier, wrap_angle
from scenarios import Obstacle, Scenario, load_case

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


# -- scenario generation ------------------------------------------------------------------------------------

def make_route(rng: np.random.Generator, n: int, kappa: float) -> np.ndarray:
    pts = [rng.uniform(-50, 50, size=2)]
    h = rng.uniform(-math.pi, math.pi)
    scale = max(1.0, 1.0 / (2.0 * kappa))
    for i in range(n - 1):
        if i:
            h += rng.uniform(-2.2, 2.2)
        L = rng.uniform(15.0, 80.0) * scale
        pts.append(pts[-1] + L * np.array([math.cos(h), math.sin(h)]))
    return np.array(pts)


def place_obstacle(rng: np.random.Generator, W: np.ndarray, mode: str) -> Obstacle:
    """An obstacle on a random leg: mode 'mid' / 'near' (a waypoint) / 'any' along it, and a lateral offset
    of 0 (centred on the leg), +-R (tangent to it) or random within the circle."""
    j = int(rng.integers(0, len(W) - 1))
    A, B = W[j], W[j + 1]
    f = LegFrame.of(A, B)
    r = float(rng.uniform(3.0, 10.0))
    margin = 1.0
    R = r + margin
    frac = {"mid": rng.uniform(0.25, 0.75), "near": rng.choice([rng.uniform(0.0, 0.15), rng.uniform(0.85, 1.0)]),
            "any": rng.uniform(0.0, 1.0)}[mode]
    lateral = rng.choice([0.0, R, -R, rng.uniform(-R, R), rng.uniform(-R, R)])
    return Obstacle(f.to_world((frac * f.L, lateral)), r, margin)


def random_scenario(seed: int, n_obstacles: int = 1, mode: str = "any") -> Scenario:
    rng = np.random.default_rng(seed)
    kappa = float(np.exp(rng.uniform(math.log(0.1), math.log(5.0))))
    W = make_route(rng, int(rng.integers(3, 7)), kappa)
    obs = [place_obstacle(rng, W, mode) for _ in range(n_obstacles)]
    return Scenario(W, obs, kappa, name=f"rand-{seed}")


# -- the checks every ok path must pass ----------------------------------------------------------------------

def check_ok_path(scenario: Scenario, path) -> dict:
    k = scenario.kappa_max
    clear = min((path.min_distance(o.center) - o.safety_radius for o in scenario.obstacles), default=math.inf)
    assert clear >= -1e-9, f"path enters a safety circle by {-clear:.3g} m"
    kmax = path.max_curvature()
    assert kmax <= k * (1.0 + 1e-9), f"max curvature {kmax} > kappa_max {k}"
    for J in path.joints():
        assert J.position_gap <= 1e-9 * max(1.0, path.length)
        assert abs(J.heading_jump) <= 1e-9
        assert abs(J.curvature_jump) <= 1e-9 * max(k, 1.0)
    W = scenario.waypoints
    assert np.allclose(path.start, W[0], rtol=0, atol=1e-9)
    assert np.allclose(path.end, W[-1], rtol=0, atol=1e-9)
    assert abs(wrap_angle(path.start_heading - scenario.start_heading)) <= 1e-9
    assert abs(wrap_angle(path.end_heading - scenario.end_heading)) <= 1e-9
    return {"clearance": clear, "kmax": kmax}


G2CBS = get_method("g2cbs")


def plan_and_check(scenario: Scenario, method=G2CBS):
    r = method.plan(scenario)
    assert r.status in ("ok", "infeasible"), r.message
    if r.status == "ok":
        check_ok_path(scenario, r.path)
    else:
        assert r.message, "an infeasible result must say why"
    return r


@SETTINGS
@given(st.integers(0, 2**31), st.sampled_from(["mid", "near", "any"]))
def test_single_obstacle_paths_are_sound(seed, mode):
    plan_and_check(random_scenario(seed, 1, mode))


@SETTINGS
@given(st.integers(0, 2**31), st.integers(2, 4))
def test_multi_obstacle_paths_are_sound(seed, n):
    plan_and_check(random_scenario(seed, n, "any"))


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**31), st.sampled_from(["max-fit"]), st.sampled_from(["paper", "left", "right"]))
def test_options_paths_are_sound(seed, policy, side):
    plan_and_check(random_scenario(seed, 1, "mid"), get_method("g2cbs", d_policy=policy, side=side))


def test_ok_rate_on_mid_leg_obstacles_is_high():
    """Obstacles mid-leg with the start/end waypoints outside every circle: a wider detour always fits on a
    long enough leg, so infeasible must be rare (it is allowed only where the construction cannot fit)."""
    n_ok = n = 0
    for seed in range(120):
        s = random_scenario(seed, 1, "mid")
        W = s.waypoints
        o = s.obstacles[0]
        if any(math.hypot(*(w - o.center)) < o.safety_radius for w in W):
            continue
        n += 1
        n_ok += plan_and_check(s).status == "ok"
    assert n >= 80
    assert n_ok / n >= 0.95, f"{n_ok}/{n}"


# -- exact cases --------------------------------------------------------------------------------------------

def straight(L=200.0, kappa=0.5, yc=0.0, r=5.0, margin=1.0, x=100.0) -> Scenario:
    return Scenario([[0.0, 0.0], [L, 0.0]], [Obstacle((x, yc), r, margin)], kappa)


def test_centred_obstacle_on_long_leg_is_symmetric_and_tight():
    s = straight()
    r = G2CBS.plan(s)
    assert r.status == "ok"
    check_ok_path(s, r.path)
    g = r.info["groups"][0]
    assert g["theta1"] == pytest.approx(g["theta2"], abs=1e-12)  # symmetric problem -> symmetric detour
    assert g["h"] == pytest.approx(6.0, abs=1e-6)  # the offset line just clears the safety circle's top
    clear = r.path.min_distance((100.0, 0.0)) - 6.0
    assert 0.0 <= clear <= 1e-3  # certified, and not wastefully wide
    # the path is symmetric about x = 100: mirrored stations give mirrored points
    P = r.path.point_at(np.linspace(0, r.path.length, 41))
    assert np.allclose(P[:, 0] + P[::-1, 0], 200.0, atol=1e-6)
    assert np.allclose(P[:, 1], P[::-1, 1], atol=1e-6)


def test_tangent_obstacle_needs_no_detour():
    s = straight(yc=6.0)  # the safety circle touches the leg
    r = G2CBS.plan(s)
    assert r.status == "ok"
    assert r.info["groups"] == []
    assert r.path.length == pytest.approx(200.0)
    assert r.path.min_distance((100.0, 6.0)) - 6.0 >= -1e-9


def test_side_follows_smaller_dp_and_left_right_force_it():
    s = straight(yc=-2.0)  # centre right of the leg: the paper passes left (d_p = 4 < 8)
    assert G2CBS.plan(s).info["groups"][0]["side"] == "left"
    r = get_method("g2cbs", side="right").plan(s)
    assert r.status == "ok" and r.info["groups"][0]["side"] == "right"
    assert r.info["groups"][0]["h"] == pytest.approx(8.0, abs=1e-6)
    assert r.path.length > G2CBS.plan(s).path.length


def test_start_inside_circle_is_infeasible_with_reason():
    s = Scenario([[0.0, 0.0], [100.0, 0.0]], [Obstacle((2.0, 0.0), 5.0, 1.0)], 0.5)
    r = G2CBS.plan(s)
    assert r.status == "infeasible" and "start" in r.message
    with pytest.raises(AvoidanceInfeasible):
        avoidance_waypoints(s)


def test_too_close_to_start_for_kappa_is_infeasible_then_feasible_when_kappa_grows():
    """Case IV's geometry: at kappa_max = 0.5 no certified detour fits between the start and the circle;
    doubling kappa_max shrinks every d (eq. 19) and a detour fits."""
    s = Scenario([[0.0, 0.0], [40.0, 0.0]], [Obstacle((8.0, 0.0), 5.0, 1.0)], 0.5)
    assert G2CBS.plan(s).status == "infeasible"
    r = G2CBS.plan(s.with_(kappa_max=1.0))
    assert r.status == "ok"
    check_ok_path(s.with_(kappa_max=1.0), r.path)


def test_obstacle_inside_route_corner_is_avoided():
    # the obstacle misses both legs but the smoothed corner would cut into it
    W = [[0.0, 0.0], [40.0, 0.0], [40.0, 40.0]]
    s = Scenario(W, [Obstacle((37.3, 2.7), 1.0, 0.5)], 0.2)
    assert smooth(np.array(W), 0.2).min_distance((37.3, 2.7)) < 1.5  # the plain smoothing hits it
    r = plan_and_check(s)
    assert r.status == "ok"


def test_two_obstacles_close_together_share_one_detour():
    s = Scenario([[0.0, 0.0], [200.0, 0.0]], [Obstacle((95.0, 1.0), 4.0, 1.0), Obstacle((104.0, -1.0), 4.0, 1.0)],
                 0.5)
    r = plan_and_check(s)
    assert r.status == "ok"
    assert len(r.info["groups"]) == 1 and sorted(r.info["groups"][0]["obstacles"]) == [0, 1]


def test_two_far_obstacles_get_two_detours_in_route_order():
    s = Scenario([[0.0, 0.0], [300.0, 0.0]], [Obstacle((220.0, 1.0), 4.0, 1.0), Obstacle((80.0, -1.0), 4.0, 1.0)],
                 0.5)
    r = plan_and_check(s)
    assert r.status == "ok" and len(r.info["groups"]) == 2
    W, _ = avoidance_waypoints(s)
    assert np.all(np.diff(W[:, 0]) >= 0.0)  # along the route, no crossing waypoints


# -- the polyline API ---------------------------------------------------------------------------------------

def test_avoidance_waypoints_is_what_g2cbs_smooths():
    s = load_case("paper-I")
    W, info = avoidance_waypoints(s)
    assert np.array_equal(W[0], s.waypoints[0]) and np.array_equal(W[-1], s.waypoints[-1])
    assert len(W) > len(s.waypoints)
    p = smooth(W, s.kappa_max)
    r = G2CBS.plan(s)
    assert p.length == pytest.approx(r.path.length, rel=1e-12)
    assert info["groups"][0]["intermediate_waypoints"]


def test_bad_parameters_raise():
    with pytest.raises(ParameterError):
        get_method("g2cbs", side="up")
    with pytest.raises(ValueError):
        avoidance_waypoints(load_case("paper-I"), side="up")
    with pytest.raises(ValueError):
        avoidance_waypoints(load_case("paper-I"), colour="red")


# -- the paper's five cases ----------------------------------------------------------------------------------

@pytest.mark.parametrize("name, expected", [("paper-I", "ok"), ("paper-II", "ok"), ("paper-III", "ok"),
                                            ("paper-IV", "infeasible"), ("paper-V", "ok")])
def test_paper_cases(name, expected):
    s = load_case(name)
    r = plan_and_check(s)
    assert r.status == expected, r.message


def test_paper_case_ii_removes_w3():
    r = G2CBS.plan(load_case("paper-II"))
    assert r.info["groups"][0]["W3_merged"]  # the detour ends on the second waypoint, as in the paper


# -- mirror symmetry -----------------------------------------------------------------------------------------

def mirror(s: Scenario) -> Scenario:
    W = np.array(s.waypoints) * np.array([1.0, -1.0])
    obs = [Obstacle(np.array(o.center) * np.array([1.0, -1.0]), o.radius, o.margin) for o in s.obstacles]
    return s.with_(waypoints=W, obstacles=obs)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**31), st.integers(1, 2))
def test_mirrored_scenario_gives_mirrored_path(seed, n):
    s = random_scenario(seed, n, "mid")
    a, b = G2CBS.plan(s), G2CBS.plan(mirror(s))
    assert a.status == b.status
    if a.status == "ok":
        Wa = np.array(a.info["waypoints"])
        Wb = np.array(b.info["waypoints"])
        assert Wa.shape == Wb.shape
        assert np.allclose(Wa * [1.0, -1.0], Wb, atol=1e-7)
        assert a.path.length == pytest.approx(b.path.length, rel=1e-9)


# -- against the printed steps -------------------------------------------------------------------------------

def test_succeeds_wherever_printed_steps_are_collision_free():
    from scenarios.families import generate

    paper = get_method("g2cbs-paper")
    free = 0
    scenarios = [random_scenario(10_000 + seed, 1, "mid") for seed in range(300)] + generate("single", 150, 3)
    for seed, s in enumerate(scenarios):
        rp = paper.plan(s)
        if rp.status != "ok":
            continue
        if min(rp.path.min_distance(o.center) - o.safety_radius for o in s.obstacles) < -1e-9:
            continue
        free += 1
        r = G2CBS.plan(s)
        assert r.status == "ok", (seed, r.message)
    assert free >= 30  # the comparison is not vacuous


# -- the shared primitives -----------------------------------------------------------------------------------

def test_contact_and_tangent_points():
    A, B = np.array([0.0, 0.0]), np.array([10.0, 0.0])
    pc = contact_points(A, B, (5.0, 3.0), 5.0)
    assert np.allclose(pc[0], [1.0, 0.0]) and np.allclose(pc[1], [9.0, 0.0])
    assert contact_points(A, B, (5.0, 6.0), 5.0) is None
    t1, t2 = tangent_points(A, B, (5.0, 3.0), 5.0)
    assert np.allclose(t1, [5.0, 8.0]) and np.allclose(t2, [5.0, -2.0])
    assert lateral_distances(A, B, (5.0, 3.0), 5.0) == pytest.approx((8.0, 2.0))
    assert paper_side(A, B, (5.0, 3.0), 5.0) == -1
    assert paper_side(A, B, (5.0, 0.0), 5.0, tie_side=-1) == -1


@settings(max_examples=60, deadline=None)
@given(st.floats(0.02, math.pi / 2), st.floats(-3, 3), st.floats(-3, 3), st.integers(0, 5))
def test_bezier_distance_bound_is_a_lower_bound(theta, px, py, depth):
    from methods.g2cbs import corner_spirals

    B, E = corner_spirals(-np.array([math.cos(theta), math.sin(theta)]), (0.0, 0.0), (1.0, 0.0), 1.0, d=1.0)
    for P in (B, E[::-1]):
        exact = CubicBezier(P).min_distance((px, py))
        lb = bezier_distance_lb(P, px, py, math.inf, depth=depth)
        assert lb <= exact + 1e-12
        if depth >= 4:
            assert lb >= exact - 0.05  # and it converges with depth


@settings(max_examples=80, deadline=None)
@given(st.lists(st.tuples(st.floats(-5, 5), st.floats(-5, 5)), min_size=4, max_size=4),
       st.floats(-6, 6), st.floats(-6, 6), st.integers(0, 4))
def test_bezier_distance_bound_is_a_lower_bound_for_any_cubic(P, px, py, depth):
    """The hull bounds hold for any control polygon (loops, cusps, repeated points), not only spirals."""
    Pa = np.array(P, dtype=float)
    if np.hypot(*(Pa[-1] - Pa[0])) + np.abs(np.diff(Pa, axis=0)).sum() < 1e-6:
        return  # a point, not a curve
    exact = CubicBezier(Pa).min_distance((px, py))
    assert bezier_distance_lb(P, px, py, math.inf, depth=depth) <= exact + 1e-12


def test_chain_sub_arcs_stay_on_the_corner_side():
    """Each sub-arc between consecutive chain vertices lies on the outer (corner) side of its chord."""
    from methods.g2cbs import corner_spirals

    for theta in np.linspace(0.05, math.pi / 2, 12):
        V = corner_chain(float(theta))
        B, E = corner_spirals(-np.array([math.cos(theta), math.sin(theta)]), (0.0, 0.0), (1.0, 0.0), 1.0, d=1.0)
        m = (len(V) - 1) // 2
        for P, verts in ((B, V[: m + 1]), (E[::-1], V[m:])):
            c = CubicBezier(P)
            for k in range(m):
                t = np.linspace(k / m, (k + 1) / m, 201)
                pts = c.point_t(t)
                a, b = verts[k], verts[k + 1]
                e = b - a
                n = np.array([-e[1], e[0]]) / np.hypot(*e)  # left of travel = the corner's side
                assert np.all((pts - a) @ n >= -1e-13)


def test_max_fit_keeps_the_waypoints_and_lowers_curvature():
    """max-fit smooths the same polyline with d >= eq. (19): peak curvature and its rate can only drop."""
    mf = get_method("g2cbs", d_policy="max-fit")
    kept = 0
    for seed in range(40):
        s = random_scenario(20_000 + seed, 1, "mid")
        a, b = G2CBS.plan(s), mf.plan(s)
        assert a.status == b.status
        if not a.success:
            continue
        check_ok_path(s, b.path)
        assert np.array_equal(np.array(a.info["waypoints"]), np.array(b.info["waypoints"]))
        assert b.path.max_curvature() <= a.path.max_curvature() * (1.0 + 1e-9)
        if b.info["d_policy_applied"] == "max-fit":
            kept += 1
            assert b.path.max_curvature_rate() <= a.path.max_curvature_rate() * (1.0 + 1e-6)
            assert b.path.length <= a.path.length * (1.0 + 1e-12)  # deeper corner cuts, never longer
    assert kept >= 10


@settings(max_examples=40, deadline=None)
@given(st.floats(0.1, 5.0), st.floats(-0.99, 0.99), st.floats(3.0, 10.0))
def test_length_estimate_matches_the_exact_length(kappa, off, r):
    """The search ranks placements by h (tan(theta1/2) + tan(theta2/2)) minus the corners' savings; on a
    straight route (no route corner changes) that must equal the exact length change of the smoothed path,
    up to the tabulated corner length f(gamma)."""
    R = r + 1.0
    L = 400.0 + 60.0 / kappa
    s = Scenario([[0.0, 0.0], [L, 0.0]], [Obstacle((L / 2, off * R), r, 1.0)], kappa)
    res = G2CBS.plan(s)
    assert res.status == "ok"
    g = res.info["groups"][0]
    d_scale = max(res.info["d"])
    assert res.path.length - L == pytest.approx(g["length_estimate"], abs=1e-4 * d_scale + 1e-6)


def test_detour_waypoints_never_cross_on_generated_families():
    # issue 4: obstacles whose detours would overlap are handled together "rather than producing crossing
    # waypoints"; multi-00037 (seed 20261212) produced a self-crossing polyline before the check existed
    from methods.geometry.polyline import first_crossing
    from scenarios.families import generate, make_scenario

    m = get_method("g2cbs")
    scenarios = [make_scenario("multi", 20261212, 37)] + generate("multi", 60, 7) + generate("lawnmower", 20, 7)
    for s in scenarios:
        r = m.plan(s)
        if r.status != "ok" or first_crossing(s.waypoints) is not None:
            continue
        assert first_crossing(np.asarray(r.info["waypoints"])) is None, s.name
