"""The encounter (issue 16): sonar geometry, the flight kernel, replanning on the move, families, metrics.

Expectations come from outside the code under test: a dense polar sampling of the sonar sector, the
tracking module's own engine (the kernel must reproduce it bit for bit), closed-form turning geometry for
the shortest range any vehicle could use, an independent recomputation of the noise stream, and the
published Wilson interval values.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from benchmark.sim.encounter import EncounterError, EncounterParams, prepare, run_encounter, simulate_encounter
from benchmark.sim.encounter_metrics import (
    ROW_DOC,
    required_range,
    success_by_range,
    sweep_ranges,
    wilson_interval,
)
from benchmark.sim.flight import PathTrack
from benchmark.sim.guidance import GuidanceParams, SampledPaths
from benchmark.sim.replan import START_TOL, switch_route
from benchmark.sim.sonar import ObstacleTracker, SonarError, SonarParams, disc_in_sector, sector_distance
from benchmark.sim.tracking import TrackConfig, simulate
from benchmark.sim.vehicle import REMUS100
from methods import get_method
from methods.geometry import Path
from scenarios import Obstacle, Scenario, ScenarioError
from scenarios.families import generate, get_family, make_scenario

R_MIN = REMUS100.min_turn_radius
KAPPA = 1.0 / (1.25 * R_MIN)
CERTIFIED = ("g2cbs", "dubins-fillet", "casadi-bspline", "convex-bspline")


def straight(obstacles=(), length=400.0) -> Scenario:
    return Scenario([[0.0, 0.0], [length, 0.0]], obstacles, KAPPA, name="straight", speed=REMUS100.U)


def corner() -> Scenario:
    return Scenario([[0.0, 0.0], [420.0, 0.0], [420.0, 300.0]], [Obstacle((300.0, 3.0), 8.0, 4.0)], KAPPA,
                    name="corner", speed=REMUS100.U)


# -- sonar ----------------------------------------------------------------------------------------------------

def _sector_distance_oracle(x, y, psi, cx, cy, D, theta, n=400):
    """Distance from (cx, cy) to a dense polar sampling of the sector (0 if the point is inside it)."""
    rho, ang = math.hypot(cx - x, cy - y), math.atan2(cy - y, cx - x)
    if rho <= D and abs((ang - psi + math.pi) % (2 * math.pi) - math.pi) <= theta:
        return 0.0
    a = psi + np.linspace(-theta, theta, n)
    rr = np.linspace(0.0, D, n)
    A, RR = np.meshgrid(a, rr)
    px, py = x + RR * np.cos(A), y + RR * np.sin(A)
    return float(np.min(np.hypot(px - cx, py - cy)))


@settings(max_examples=150, deadline=None)
@given(st.floats(-50, 50), st.floats(-50, 50), st.floats(-math.pi, math.pi), st.floats(-150, 150),
       st.floats(-150, 150), st.floats(5, 100), st.floats(0.1, 3.0))
def test_sector_distance_matches_dense_sampling(x, y, psi, cx, cy, D, theta):
    exact = sector_distance(x, y, psi, cx, cy, D, theta)
    oracle = _sector_distance_oracle(x, y, psi, cx, cy, D, theta)
    # the sampling's spacing bounds its error: D/400 radially, D * 2 theta / 400 along the arc
    assert exact <= oracle + 1e-9
    assert oracle - exact <= D * (1 + 2 * theta) / 399 + 1e-9


def test_disc_in_sector_closed_forms():
    D, th = 60.0, math.radians(65)
    # straight ahead: visible as soon as the near edge is within D
    assert disc_in_sector(0, 0, 0, 60.0 + 5.0 - 1e-9, 0, 5.0, D, th)
    assert not disc_in_sector(0, 0, 0, 60.0 + 5.0 + 1e-9, 0, 5.0, D, th)
    # beside the edge ray at bearing theta: distance to the ray decides
    b = th + math.radians(10)
    c = 30.0 * np.array([math.cos(b), math.sin(b)])
    perp = 30.0 * math.sin(math.radians(10))
    assert disc_in_sector(0, 0, 0, c[0], c[1], perp + 1e-9, D, th)
    assert not disc_in_sector(0, 0, 0, c[0], c[1], perp - 1e-9, D, th)
    # behind the vehicle: never, however close the centre's range (the disc does not reach the sector)
    assert not disc_in_sector(0, 0, 0, -10.0, 0.0, 5.0, D, th)
    # the same geometry rotated and translated
    q = math.radians(137.0)
    rot = np.array([[math.cos(q), -math.sin(q)], [math.sin(q), math.cos(q)]])
    p = rot @ np.array([64.9, 0.0]) + [5.0, -7.0]
    assert disc_in_sector(5.0, -7.0, q, p[0], p[1], 5.0, D, th)


def test_sonar_params_are_checked():
    for bad in ({"range": 0.0}, {"half_angle": math.pi}, {"ping_period": -1}, {"sigma": -0.1}, {"seed": -1},
                {"range": True}):
        with pytest.raises(SonarError):
            SonarParams(**bad)
    with pytest.raises(EncounterError, match="ping_period"):
        EncounterParams(sonar=SonarParams(ping_period=0.26))
    with pytest.raises(EncounterError, match="latency_mode"):
        EncounterParams(latency_mode="sometimes")
    with pytest.raises(EncounterError, match="max_plans"):
        EncounterParams(max_plans=0)
    with pytest.raises(ValueError, match="unknown tracking parameter"):
        EncounterParams.from_params({"sonar_rang": 40})


def test_noisy_estimates_follow_the_declared_stream():
    obs = [Obstacle((50.0, 0.0), 5.0, 2.0), Obstacle((40.0, 10.0), 3.0, 1.0)]
    sigma, seed = 1.5, 11
    tr = ObstacleTracker(obs, SonarParams(sigma=sigma, seed=seed))
    for _ in range(7):
        assert tr.ping(0.0, 0.0, 0.0, 0.0) == [0, 1]
    for j, o in enumerate(obs):
        rng = np.random.default_rng(np.random.SeedSequence([seed, j]))
        n = np.array([rng.standard_normal(3) for _ in range(7)])
        expect = np.array([o.center[0], o.center[1], o.radius]) + sigma * n.mean(axis=0)
        assert np.allclose(tr.estimate(j), expect, rtol=0, atol=1e-12)
        k = tr.known_obstacle(j)
        assert k.margin == o.margin and k.safety_radius == pytest.approx(expect[2] + o.margin)
    exact = ObstacleTracker(obs, SonarParams())
    exact.ping(0.0, 0.0, 0.0, 0.0)
    assert exact.estimate(0) == (50.0, 0.0, 5.0)
    with pytest.raises(SonarError):
        ObstacleTracker(obs, SonarParams()).estimate(0)


# -- flight kernel ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("method", ["g2cbs", "dubins", "casadi-bspline"])
def test_path_track_equals_sampled_paths(method):
    path = get_method(method).plan(corner()).path
    g = GuidanceParams()
    a, b = PathTrack(path, g), SampledPaths([path])
    for mine, theirs in ((a.X, b.x), (a.Y, b.y), (a.S, b.s), (a.H, b.heading), (a.KA, b.kappa), (a.TX, b.tx),
                         (a.TY, b.ty), (a.L, b.seg_len)):
        assert np.array_equal(np.array(mine), theirs)
    assert (a.w, a.n_back, a.n_ahead, a.max_iter, a.last) == (b.w, b.n_back, b.n_ahead, b.max_iter, b.count[0] - 1)


@pytest.mark.parametrize("track", [{}, {"ilos_gain": 0.5, "rudder_rate": 0.3, "current": (0.1, -0.2)}])
def test_far_obstacle_no_detection_and_the_tracking_modules_track(track):
    """Straight route, obstacle far to the side: nothing seen, no plan, and the flown track is the tracking
    module's track of the same path to the bit."""
    sc = straight([Obstacle((200.0, 150.0), 10.0, 4.0)])
    res = simulate_encounter("g2cbs", sc, dict(track))
    row = res.row
    assert not row["detected"] and row["n_plans"] == 0 and row["n_replans"] == 0 and row["success"]
    ref = simulate(res.base.track.path, TrackConfig.from_params(dict(track)), speed=sc.speed,
                   obstacles=sc.obstacles, record=True, engine="scalar")
    h = res.history
    assert np.array_equal(np.array(h.x), ref.history["x"]) and np.array_equal(np.array(h.y), ref.history["y"])
    assert h.t_finish == ref.metrics["time_to_finish"] == row["mission_time"]
    assert row["max_cte"] == ref.metrics["max_cte"]
    assert row["min_clearance_safety"] == pytest.approx(ref.metrics["min_clearance"], abs=1e-9)
    assert row["rms_cte"] == pytest.approx(ref.metrics["rms_cte"], rel=1e-12)


def test_time_limit_is_never_exceeded():
    p = {"sonar_range": 60.0, "time_limit_factor": 0.4, "time_limit_extra": 0.0}
    res = simulate_encounter("g2cbs", straight([Obstacle((150.0, 0.0), 8.0, 4.0)]), p)
    row = res.row
    assert not row["finished"] and not row["success"] and res.history.reason == "time limit"
    assert row["sim_time"] <= row["time_limit"] + 1e-9
    assert row["time_limit"] == pytest.approx(0.4 * row["initial_length"] / REMUS100.U)
    assert row["sim_time"] > row["time_limit"] - 2 * res.base.params.track.dt


# -- encounters ------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("method", CERTIFIED)
def test_centred_obstacle_seen_early_is_avoided(method):
    sc = straight([Obstacle((250.0, 0.0), 8.0, 4.0)])
    res = simulate_encounter(method, sc, {"sonar_range": 60.0})
    row = res.row
    assert row["detected"] and row["first_plan_status"] == "ok" and row["n_replans"] == 1
    assert row["detect_range"] == pytest.approx(60.0, abs=REMUS100.U * 0.25 + 1e-9)  # one ping's travel
    assert row["success"] and row["success_safety"] and row["min_clearance_safety"] >= 0.0
    # the switch is G1: the new path starts at the switch point on the old path with its heading
    plan = res.plans[0]
    old = res.base.track.path
    P, h = old.point_at(plan.s_start)[0], float(old.heading_at(plan.s_start)[0])
    assert np.hypot(*(plan.path.start - P)) <= START_TOL[0]
    assert abs(math.remainder(plan.path.start_heading - h, 2 * math.pi)) <= START_TOL[1]
    assert plan.s_start - plan.s_event == pytest.approx(REMUS100.U * 0.5)  # the declared latency
    k_switch = res.history.switches[0][0]
    assert res.history.s[k_switch - 1] < plan.s_switch and res.history.pid[k_switch] == 1


def test_lead_in_start_on_a_curve_is_g1():
    """Dubins straights are not on the route legs, so a replan starts with a lead-in along the heading."""
    res = simulate_encounter("dubins", corner(), {"sonar_range": 60.0})
    plan = res.plans[0]
    assert plan.status == "ok" and plan.lead_in > 0
    assert plan.start_gap <= START_TOL[0] and plan.start_heading_error <= START_TOL[1]
    W = plan.scenario.waypoints
    assert math.atan2(W[1, 1] - W[0, 1], W[1, 0] - W[0, 0]) == pytest.approx(plan.start[2], abs=1e-12)


def test_range_below_the_turning_minimum_fails_for_every_method():
    """An obstacle centred on the route, seen when even a full-rudder turn at R_min could not clear its
    physical circle: x_c >= sqrt(r^2 + 2 R_min r) is needed (turning circle tangent to the obstacle)."""
    r = 8.0
    d_geo = math.sqrt(r * r + 2 * R_MIN * r) - r  # range to the near edge at which a turn just clears it
    D = 0.5 * d_geo
    sc = straight([Obstacle((250.0, 0.0), r, 4.0)])
    for method in CERTIFIED:
        row = run_encounter(method, sc, {"sonar_range": D, "retry_period": math.inf})
        assert row["status"] == "ok" and row["detected"] and row["detect_range"] <= D
        assert not row["success"] and row["collision"], method
        assert row["first_plan_status"] != "ok" and row["message"], method


def test_deterministic_and_seeded():
    sc = corner()
    drop = {"plan_time_total", "plan_time_max"}

    def rows(**p):
        return {k: v for k, v in run_encounter("g2cbs", sc, {"sonar_range": 45.0, **p}).items() if k not in drop}

    assert rows() == rows()
    noisy = rows(sigma=2.0, noise_seed=3)
    assert noisy == rows(sigma=2.0, noise_seed=3)
    other = rows(sigma=2.0, noise_seed=4)
    assert noisy["flown_distance"] != other["flown_distance"]
    assert noisy["n_plans"] >= 1


def test_noise_drift_triggers_replans_within_the_cap():
    res = simulate_encounter("g2cbs", corner(), {"sonar_range": 60.0, "sigma": 3.0, "noise_seed": 1,
                                                 "replan_threshold": 0.5, "max_plans": 4})
    assert 2 <= res.row["n_plans"] <= 4
    # every plan after the first was triggered by a drift of the estimate beyond the threshold
    assert all(p.known == (0,) for p in res.plans)


def test_sweep_branches_equal_separate_runs():
    sc = corner()
    ranges = (20.0, 45.0, 90.0)
    rows = sweep_ranges(["g2cbs"], [sc], ranges, {"sigma": 1.0, "noise_seed": 2})
    for D, row in zip(ranges, rows, strict=True):
        alone = run_encounter("g2cbs", sc, {"sonar_range": D, "sigma": 1.0, "noise_seed": 2})
        for k in ROW_DOC:
            if k not in ("plan_time_total", "plan_time_max"):
                assert row[k] == alone[k] or (row[k] != row[k] and alone[k] != alone[k]), (D, k)
    base = prepare("g2cbs", sc, {})
    with pytest.raises(EncounterError, match="other tracking"):
        simulate_encounter("g2cbs", sc, {"dt": 0.025}, base=base)


def test_measured_latency_switches_no_earlier_than_declared():
    res = simulate_encounter("g2cbs", corner(), {"sonar_range": 60.0, "latency_mode": "measured",
                                                 "latency": 0.2})
    p = res.plans[0]
    assert p.latency == max(0.2, p.wall_time)
    assert p.s_switch == pytest.approx(p.s_event + REMUS100.U * p.latency)


def test_route_without_any_path_is_reported_not_raised():
    from methods import Method, PlanResult

    class Never(Method):
        name = "never"

        def _plan(self, scenario):
            return PlanResult("failed", message="never plans")

    sc = Scenario([[0.0, 0.0], [30.0, 0.0], [30.0, 1.0]], [], KAPPA, name="hairpin")  # G2CBS cannot either
    row = run_encounter(Never(), sc)
    assert row["status"] == "no-route" and row["initial_source"] == "none" and "never plans" in row["message"]
    assert not row["success"]
    row = run_encounter(Never(), straight())
    assert row["status"] == "ok" and row["initial_source"] == "g2cbs-fallback" and row["success"]


def test_declined_scenarios_are_skipped_not_failed():
    two = corner().with_(obstacles=(Obstacle((300.0, 3.0), 8.0, 4.0), Obstacle((420.0, 150.0), 5.0, 4.0)))
    row = run_encounter("g2cbs-paper", two)
    assert row["status"] == "skipped" and "one obstacle" in row["message"] and row["sim_time"] == 0.0
    rows = [row, run_encounter("g2cbs-paper", corner(), {"sonar_range": 60.0})]
    summary = success_by_range(rows)
    assert summary == [{**summary[0], "n": 1, "skipped": 1}] and summary[0]["successes"] == int(rows[1]["success"])


# -- replanning geometry ---------------------------------------------------------------------------------------

def test_switch_route_rules():
    W = [(1, np.array([100.0, 0.0])), (2, np.array([100.0, 100.0]))]
    on_leg = switch_route(np.array([10.0, 0.0]), 0.0, W, KAPPA, 2.0, 2.5)
    assert on_leg.lead_in == 0.0 and on_leg.route_index == (1, 2)
    tilted = switch_route(np.array([10.0, 0.0]), 0.05, W, KAPPA, 2.0, 2.5)
    Q = tilted.waypoints[1]
    assert tilted.route_index == (-1, 1, 2) and tilted.lead_in >= 2.0
    assert math.atan2(Q[1], Q[0] - 10.0) == pytest.approx(0.05, abs=1e-14)
    # on a straight of the current path the lead-in follows it, up to half the way to the next waypoint
    along = switch_route(np.array([10.0, 0.0]), 0.05, W, KAPPA, 2.0, 2.5, straight=500.0)
    assert along.lead_in == pytest.approx(0.5 * (90.0 * math.cos(0.05)))
    # a waypoint not beyond the lead-in is dropped; the route's last one never is
    past = switch_route(np.array([99.0, 5.0]), math.pi / 2, W, KAPPA, 2.0, 2.5)
    assert past.skipped == (1,) and past.route_index[-1] == 2
    assert switch_route(np.array([100.0, 99.0]), math.pi, W[1:], KAPPA, 2.0, 2.5).route_index[-1] == 2


# -- families --------------------------------------------------------------------------------------------------

def test_encounter_family_is_flyable_and_as_declared():
    for sc in generate("encounter", 25, seed=5):
        R = sc.meta["min_turn_radius"]
        assert R == pytest.approx(R_MIN) and sc.kappa_max == pytest.approx(1.0 / (1.25 * R))
        assert sc.speed == REMUS100.U and 2 <= len(sc.waypoints) <= 5 and len(sc.obstacles) == 1
        assert np.all(sc.leg_lengths >= 8 * R - 1e-9)
        o = sc.obstacles[0]
        assert 3.0 <= o.radius <= 30.0 and o.margin == 4.0
        assert np.hypot(*(o.center - sc.waypoints[0])) - o.radius >= 120.0
        leg = sc.meta["obstacle_leg"]
        room = o.safety_radius + 3.0 / sc.kappa_max
        assert room <= sc.meta["along"] <= sc.leg_lengths[leg] - room + 1e-9
        assert sc.meta["offset_ratio"] < 1.0  # the route crosses the safety circle
        assert Path.from_polyline(sc.waypoints).min_distance(o.center) < o.safety_radius
    assert make_scenario("encounter", 5, 3) == generate("encounter", 4, seed=5)[3]
    with pytest.raises(ScenarioError, match="allowed"):
        make_scenario("encounter", 0, 0, radius_max=3)
    with pytest.raises(ScenarioError, match="kappa_factor"):
        make_scenario("encounter", 0, 0, kappa_factor=0.5)


def test_survey_family_lanes_and_obstacles():
    fam = get_family("encounter-survey")
    assert fam.random and fam.family_id == 17
    for sc in generate("encounter-survey", 12, seed=2):
        R = sc.meta["min_turn_radius"]
        assert np.all(sc.leg_lengths >= 8 * R - 1e-9) and len(sc.waypoints) % 2 == 0
        assert 1 <= len(sc.obstacles) <= 3
        lanes = [(sc.waypoints[i], sc.waypoints[i + 1]) for i in range(0, len(sc.waypoints), 2)]
        for o in sc.obstacles:
            on_lane = min(Path.from_polyline([a, b]).min_distance(o.center) for a, b in lanes)
            assert on_lane < o.safety_radius
        for i, a in enumerate(sc.obstacles):
            for b in sc.obstacles[i + 1:]:
                assert np.hypot(*(a.center - b.center)) >= a.safety_radius + b.safety_radius + 1 / sc.kappa_max


def test_scaled_paper_cases_are_the_tracking_reports_scaling():
    from benchmark.report.tracking import scaled_scenario
    from benchmark.sim.encounter_cases import scaled_paper_cases
    from scenarios import case_names, load_case

    cases = scaled_paper_cases()
    assert [c.meta["family"] for c in cases] == ["paper"] * len(case_names())
    for sc, name in zip(cases, case_names(), strict=True):
        assert sc.kappa_max == pytest.approx(KAPPA)
        ref = scaled_scenario(load_case(name), sc.meta["scaled_by"])
        assert np.array_equal(sc.waypoints, ref.waypoints) and sc.obstacles == ref.obstacles
        assert sc.kappa_max == ref.kappa_max and sc.name == ref.name


def test_the_encounter_never_imports_the_report_or_the_harness():
    import subprocess
    import sys

    code = ("import sys; import benchmark.sim.encounter, benchmark.sim.encounter_metrics, "
            "benchmark.sim.encounter_cases, benchmark.sim.encounter_study, benchmark.sim.encounter_plot; "
            "print(sorted(m for m in sys.modules if m.startswith(('benchmark.report', 'benchmark.harness', "
            "'benchmark.metrics', 'matplotlib'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


# -- statistics ------------------------------------------------------------------------------------------------

def test_wilson_interval_values_and_symmetry():
    lo, hi = wilson_interval(0, 10)
    assert lo == 0.0 and hi == pytest.approx(0.27753, abs=1e-5)
    lo, hi = wilson_interval(8, 10)
    assert (lo, hi) == pytest.approx((0.49016, 0.94332), abs=1e-5)
    for k in range(0, 21):
        a, b = wilson_interval(k, 20)
        c, d = wilson_interval(20 - k, 20)
        assert a == pytest.approx(1 - d, abs=1e-12) and b == pytest.approx(1 - c, abs=1e-12)
        assert a <= k / 20 <= b
    with pytest.raises(ValueError):
        wilson_interval(3, 2)


def test_required_range_needs_the_level_at_every_longer_range():
    rows = [{"method": "a", "sonar_range": D, "success": s} for D, s in
            [(10, False), (10, False), (20, True), (20, False), (30, True), (30, True), (60, True), (60, True)]]
    rows += [{"method": "b", "sonar_range": D, "success": s} for D, s in [(10, True), (30, False), (60, True)]]
    summary = success_by_range(rows)
    assert [s["share"] for s in summary if s["method"] == "a"] == [0.0, 0.5, 1.0, 1.0]
    assert required_range(summary) == {"a": 30.0, "b": 60.0}
    assert required_range(success_by_range(rows[:4])) == {"a": math.inf}
