"""Closed-loop tracking check: vehicle model, LOS guidance, simulation and metrics (issue 8).

Expectations are derived independently of the simulator: closed-form steady states of the Nomoto + LOS
loop, the exact step response of its linearisation (matrix exponential), exact geometry for clearances,
and symmetry / invariance properties over random paths.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st

from benchmark.sim.guidance import GuidanceError, GuidanceParams, HeadingGains, SampledPaths
from benchmark.sim.tracking import METRIC_KEYS, TrackConfig, simulate, simulate_many, track_metrics, track_metrics_many
from benchmark.sim.vehicle import FOSSEN, REMUS100, VehicleError, VehicleParams, get_vehicle
from methods.geometry import Arc, CubicBezier, Line, Path
from scenarios import Obstacle, Scenario

U = REMUS100.U


def cfg(**kw) -> TrackConfig:
    """A config with guidance keywords ``kw`` (and ``vehicle=``, ``current=`` passed through)."""
    vehicle = kw.pop("vehicle", REMUS100)
    current = kw.pop("current", (0.0, 0.0))
    return TrackConfig(vehicle=vehicle, guidance=GuidanceParams(**kw), current=current)


def steady_circle_error(R: float, v: VehicleParams, g: HeadingGains, delta: float) -> float:
    """Steady cross-track error (m, + left) on a left circle of radius R without feed-forward: the fixed
    point of y = -Delta tan(r (1/K + K_d) / K_p), r = U / (R - y) (derivation in benchmark.guidance)."""
    y = 0.0
    for _ in range(200):
        r = v.U / (R - y)
        y = -delta * math.tan(r * (1.0 / v.K + g.kd) / g.kp)
    return y


def circle(R: float, laps: float, sign: float = 1.0) -> Path:
    return Path([Arc.from_pose([0.0, 0.0], 0.0, sign / R, 2 * math.pi * R * laps)])


# -- vehicle parameter sets ------------------------------------------------------------------------------

def test_parameter_sets_and_turning_radius():
    assert (REMUS100.U, REMUS100.K, REMUS100.T, REMUS100.rudder_tau) == (1.67, 0.42, 0.35, 0.1)
    assert REMUS100.delta_max == pytest.approx(math.radians(15))
    assert (FOSSEN.K, FOSSEN.T) == (0.25, 1.0)
    assert REMUS100.min_turn_radius == pytest.approx(1.67 / (0.42 * math.radians(15)))
    assert 15.0 < REMUS100.min_turn_radius < 15.5
    assert FOSSEN.min_turn_radius == pytest.approx(1.67 / (0.25 * math.radians(15)))
    v = get_vehicle("fossen", T=2.0)
    assert v.T == 2.0 and v.K == 0.25 and FOSSEN.T == 1.0  # overridable, the declared set untouched


@pytest.mark.parametrize("bad", [{"K": 0.0}, {"T": -1.0}, {"U": math.nan}, {"delta_max": 2.0},
                                 {"rudder_tau": -0.1}, {"rudder_rate": 0.0}, {"nope": 1.0}])
def test_bad_vehicle_parameters_raise(bad):
    with pytest.raises(VehicleError):
        get_vehicle("remus100", **bad)


def test_bad_tracking_parameters_raise():
    with pytest.raises(GuidanceError, match="unknown tracking parameter"):
        TrackConfig.from_params({"lookahed": 5.0})
    with pytest.raises(GuidanceError, match="lookahead"):
        TrackConfig.from_params({"lookahead": 0.0})
    with pytest.raises(GuidanceError, match="dt"):
        TrackConfig.from_params({"dt": 0.5})  # too large for the 0.1 s rudder under RK4
    with pytest.raises(VehicleError):
        TrackConfig.from_params({"vehicle": "remus600"})
    with pytest.raises(GuidanceError):
        track_metrics("not a path", Scenario([[0, 0], [1, 0]]))
    with pytest.raises(GuidanceError, match="engine"):
        simulate(Path([Line([0, 0], [10, 0])]), engine="gpu")


def test_gains_from_nomoto_place_the_poles():
    for v in (REMUS100, FOSSEN):
        g = HeadingGains.from_nomoto(v, 1.5, 1.0)
        # closed loop T s^2 + (1 + K Kd) s + K Kp: both roots at -omega_n for zeta = 1
        roots = np.roots([v.T, 1 + v.K * g.kd, v.K * g.kp])
        assert np.allclose(roots, [-1.5, -1.5], atol=1e-6)
    g = HeadingGains.from_nomoto(REMUS100, 1.0, 1.0)  # 2 zeta omega_n T < 1: no rate feedback
    assert g.kd == 0.0 and g.kp == pytest.approx(0.35 / 0.42)


# -- straight path -----------------------------------------------------------------------------------------

@settings(max_examples=8, deadline=None)
@given(offset=st.floats(-8.0, 8.0).filter(lambda o: abs(o) > 0.5), theta=st.floats(-math.pi, math.pi),
       vehicle=st.sampled_from([REMUS100, FOSSEN]))
def test_straight_path_offset_start_error_decays(offset, theta, vehicle):
    d = np.array([math.cos(theta), math.sin(theta)])
    n = np.array([-d[1], d[0]])
    p0 = np.array([3.0, -2.0])
    path = Path([Line(p0, p0 + 250.0 * d)])
    start = p0 + offset * n
    r = simulate(path, cfg(vehicle=vehicle), start=(start[0], start[1], theta), record=True)
    ye = r.history["ye"]
    assert ye[0] == pytest.approx(offset, abs=1e-9)  # + left
    assert r.metrics["max_cte"] == pytest.approx(abs(offset), abs=1e-6)  # LOS never overshoots past start
    t = r.history["t"]
    assert np.all(np.abs(ye[t > 150.0]) < 0.01)
    assert abs(ye[-1]) < 1e-3
    assert r.metrics["finished"] == 1.0


# -- circles -------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("vehicle,R", [(REMUS100, 40.0), (REMUS100, 25.0), (FOSSEN, 60.0)])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_feasible_circle_steady_error_matches_derivation(vehicle, R, sign):
    assert R > 1.3 * vehicle.min_turn_radius
    c = cfg(vehicle=vehicle, feedforward=False)
    r = simulate(circle(R, 1.25, sign), c, record=True)
    ye, t = r.history["ye"], r.history["t"]
    y_ss = sign * steady_circle_error(R, vehicle, c.gains, 10.0)
    assert sign * y_ss < 0  # outwards
    late = ye[t > t[-1] - 60.0]
    assert np.all(np.abs(late - y_ss) < 0.02 * abs(y_ss))
    assert np.max(np.abs(late)) < 1.02 * abs(y_ss)  # below the model-derived bound
    assert r.metrics["rudder_saturation"] < 0.05
    # with curvature feed-forward the steady error vanishes
    rf = simulate(circle(R, 1.25, sign), cfg(vehicle=vehicle, feedforward=True), record=True)
    assert np.all(np.abs(rf.history["ye"][rf.history["t"] > t[-1] - 60.0]) < 1e-3)


def test_circle_tighter_than_the_vehicle_saturates_and_exceeds_the_bound():
    R = 8.0
    R_min = REMUS100.min_turn_radius
    assert R < R_min
    c = cfg(feedforward=False)
    r = simulate(circle(R, 3.0), c, record=True)
    bound = abs(steady_circle_error(R, REMUS100, c.gains, 10.0))
    ye, t = r.history["ye"], r.history["t"]
    sat = np.abs(r.history["delta_c"]) > REMUS100.delta_max
    late = t > 60.0
    assert sat[late].mean() > 0.9
    assert r.metrics["rudder_saturation"] > 0.8
    # a track of curvature <= 1/R_min cannot stay within R_min - R of the circle
    assert np.max(np.abs(ye[late])) >= R_min - R - 0.05
    assert np.max(np.abs(ye[late])) > bound
    assert r.metrics["max_cte"] > bound
    # feed-forward cannot help either
    rf = simulate(circle(R, 3.0), cfg(feedforward=True))
    assert rf.metrics["max_cte"] >= R_min - R - 0.05 and rf.metrics["rudder_saturation"] > 0.8


@pytest.mark.parametrize("engine", ["scalar", "vector"])
def test_rudder_limits_and_rate_limit_are_honoured(engine):
    rate = math.radians(5.0)
    v = REMUS100.with_(rudder_rate=rate)
    path = Path.from_polyline([[0.0, 0.0], [60.0, 0.0], [60.0, 60.0]])  # a 90 degree corner: full rudder
    r = simulate(path, cfg(vehicle=v), record=True, engine=engine)
    d = r.history["delta"]
    assert np.max(np.abs(d)) <= v.delta_max + 1e-12
    assert np.max(np.abs(np.diff(d))) <= rate * 0.05 + 1e-12
    assert np.max(np.abs(np.diff(d))) > 0.9 * rate * 0.05  # the limit is reached, so the check can fail
    free = simulate(path, cfg(), record=True, engine=engine)
    assert np.max(np.abs(np.diff(free.history["delta"]))) > 2 * rate * 0.05
    assert np.max(np.abs(free.history["delta"])) == pytest.approx(REMUS100.delta_max, rel=1e-3)


# -- linearised model --------------------------------------------------------------------------------------

def linear_step_response(v: VehicleParams, g: HeadingGains, delta: float, feedforward: bool, kappa0: float,
                         t: np.ndarray) -> np.ndarray:
    """Cross-track error of the linearised loop for a curvature step kappa0 at t = 0 (exact, via expm).

    z = (y, psi~, r, delta): y' = U psi~, psi~' = r - U kappa, r' = (K delta - r)/T,
    delta' = (delta_c - delta)/tau, delta_c = -Kp (y/Delta + psi~) - Kd r [+ U kappa/K + Kd U kappa]."""
    A = np.array([[0.0, v.U, 0.0, 0.0],
                  [0.0, 0.0, 1.0, 0.0],
                  [0.0, 0.0, -1.0 / v.T, v.K / v.T],
                  [-g.kp / delta / v.rudder_tau, -g.kp / v.rudder_tau, -g.kd / v.rudder_tau, -1.0 / v.rudder_tau]])
    B = np.array([0.0, -v.U, 0.0, 0.0])
    if feedforward:
        B[3] = (v.U / v.K + g.kd * v.U) / v.rudder_tau
    Ainv_B = np.linalg.solve(A, B * kappa0)
    z = lambda tau_: (scipy.linalg.expm(A * tau_) - np.eye(4)) @ Ainv_B  # noqa: E731
    return np.array([z(ti)[0] if ti > 0 else 0.0 for ti in t])


@pytest.mark.parametrize("vehicle", [REMUS100, FOSSEN])
@pytest.mark.parametrize("feedforward", [False, True])
def test_linearised_model_matches_simulation_for_a_small_curvature_step(vehicle, feedforward):
    kappa0 = 0.002  # R = 500 m: rudder far from its limit
    L0 = 40.0
    path = Path([Line([0.0, 0.0], [L0, 0.0]), Arc.from_pose([L0, 0.0], 0.0, kappa0, 150.0)])
    c = cfg(vehicle=vehicle, feedforward=feedforward)
    r = simulate(path, c, record=True)
    t, ye = r.history["t"], r.history["ye"]
    sel = (t > L0 / vehicle.U - 1.0) & (t < L0 / vehicle.U + 60.0)
    ts, ys = t[sel], ye[sel]
    yl = linear_step_response(vehicle, c.gains, 10.0, feedforward, kappa0, ts[::20] - L0 / vehicle.U)
    peak = np.max(np.abs(yl))
    assert peak > 1e-4
    assert np.max(np.abs(ys[::20] - yl)) <= 0.10 * peak
    assert np.max(np.abs(ys)) == pytest.approx(peak, rel=0.10)


# -- currents ----------------------------------------------------------------------------------------------

def test_cross_current_offset_and_ilos():
    vc = 0.3
    path = Path([Line([0.0, 0.0], [400.0, 0.0])])
    r = simulate(path, cfg(current=(0.0, vc)), record=True)
    # steady state: y' = U sin(psi) + vc = 0, r = delta = 0 -> psi = chi_d = -atan(y/Delta)
    y_exp = 10.0 * vc / math.sqrt(U * U - vc * vc)
    assert r.history["ye"][-1] == pytest.approx(y_exp, rel=1e-3)
    ri = simulate(path, cfg(current=(0.0, vc), ilos_gain=0.5), record=True)
    assert abs(ri.history["ye"][-1]) < 0.01
    assert abs(ri.history["ye"][-1]) < 0.05 * y_exp


@pytest.mark.parametrize("engine", ["scalar", "vector"])
def test_time_limit_is_never_exceeded(engine):
    path = Path([Line([0.0, 0.0], [100.0, 0.0])])
    c = cfg(current=(-2.0, 0.0))  # a head current faster than the vehicle: it can never finish
    r = simulate(path, c, record=True, engine=engine)
    assert r.time_limit == pytest.approx(3 * 100.0 / U + 60.0)
    assert r.metrics["finished"] == 0.0 and math.isnan(r.metrics["time_to_finish"])
    assert r.simulated_time <= r.time_limit
    assert r.history["t"][-1] + c.dt <= r.time_limit + 1e-9
    assert r.simulated_time > r.time_limit - c.dt
    # a finishing track stops at the end, long before its limit
    rf = simulate(path, cfg(), engine=engine)
    assert rf.metrics["time_to_finish"] == pytest.approx(100.0 / U, abs=0.01)
    assert rf.simulated_time < rf.metrics["time_to_finish"] + 2 * c.dt


# -- projection -----------------------------------------------------------------------------------------------

def test_projection_does_not_jump_across_a_loop():
    # 1.5 laps of a circle: after one lap every point is at distance 0 of two stretches of the path
    R = 30.0
    path = circle(R, 1.5)
    r = simulate(path, cfg(), record=True)
    s = r.history["s"]
    assert np.all(np.diff(s) > 0.0)
    assert np.max(np.abs(np.diff(s) - U * 0.05)) < 0.01
    assert r.metrics["time_to_finish"] == pytest.approx(path.length / U, abs=0.05)


def test_cusp_is_sampled_and_the_error_is_the_distance_to_the_path():
    # out 50 m and back: the vehicle overshoots the cusp and turns at full rudder on a circle of R_min, so
    # it gets one turning diameter 2 R_min away from the path before it is back on it
    path = Path.from_polyline([[0.0, 0.0], [50.0, 0.0], [0.0, 1e-4]])
    sp = SampledPaths([path], step=0.05)
    assert np.min(np.hypot(sp.x - 50.0, sp.y)) == 0.0  # the cusp itself is a sample
    for engine in ("scalar", "vector"):
        r = simulate(path, cfg(), record=True, engine=engine)
        h = r.history
        assert r.metrics["finished"] == 1.0
        D = 2 * REMUS100.min_turn_radius
        assert D * 0.97 <= r.metrics["max_cte"] <= D * 1.05
        # the error reported is the distance to the path (exact for this polyline), not only its lateral part
        exact = np.array([path.min_distance(q) for q in np.column_stack([h["x"], h["y"]])[::50]])
        assert np.allclose(np.abs(h["cte"][::50]), exact, atol=1e-6)
        # s* never goes back by more than the window from the furthest point reached
        assert np.all(h["s"] >= np.maximum.accumulate(h["s"]) - 0.5 - 0.05)


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_sampled_projection_matches_exact_geometry(seed):
    rng = np.random.default_rng(seed)
    P = np.cumsum(rng.uniform([5, -8], [25, 8], size=(4, 2)), axis=0)
    path = Path([CubicBezier(P)])
    sp = SampledPaths([path], step=0.05, back=0.5, ahead=2.0)
    s_true = rng.uniform(0.2 * path.length, 0.8 * path.length, 20)
    q = path.point_at(s_true)
    nrm = np.column_stack([-np.sin(path.heading_at(s_true)), np.cos(path.heading_at(s_true))])
    off = rng.uniform(-1.0, 1.0, 20)
    pts = q + off[:, None] * nrm
    guess = np.searchsorted(sp.s, s_true)  # a nearby start: the window then finds the closest sample
    pr = sp.project(pts[:, 0], pts[:, 1], guess, np.zeros(20, dtype=np.int64))
    for i in range(20):
        s_ex, d_ex = path.project(pts[i], s_true[i] - 3.0, s_true[i] + 3.0)
        assert abs(pr.ye[i]) == pytest.approx(d_ex, abs=2e-3)
        assert pr.s[i] == pytest.approx(s_ex, abs=5e-3)
        assert pr.heading[i] == pytest.approx(path.heading_at(s_ex)[0], abs=1e-3) or \
            abs((pr.heading[i] - path.heading_at(s_ex)[0] + math.pi) % (2 * math.pi) - math.pi) < 1e-3


# -- metrics, API, determinism ---------------------------------------------------------------------------------

def test_clearance_and_collision_against_exact_geometry():
    path = Path([Line([0.0, 0.0], [200.0, 0.0])])
    far = Scenario([[0, 0], [200, 0]], [Obstacle([120.0, 10.0], 3.0, 2.0), Obstacle([60.0, -7.0], 1.0, 0.5)])
    m = track_metrics(path, far)
    assert set(m) == set(METRIC_KEYS)
    assert m["min_clearance"] == pytest.approx(min(10.0 - 5.0, 7.0 - 1.5), abs=1e-9)
    assert m["min_clearance_obstacle"] == pytest.approx(min(10.0 - 3.0, 7.0 - 1.0), abs=1e-9)
    assert m["collision"] == 0.0
    hit = Scenario([[0, 0], [200, 0]], [Obstacle([100.0, 0.5], 2.0, 1.0)])
    mh = track_metrics(path, hit)
    assert mh["collision"] == 1.0
    assert mh["min_clearance_obstacle"] == pytest.approx(0.5 - 2.0, abs=1e-9)
    assert mh["min_clearance"] == pytest.approx(0.5 - 3.0, abs=1e-9)
    free = track_metrics(path, Scenario([[0, 0], [200, 0]]))
    assert free["min_clearance"] == math.inf and free["min_clearance_obstacle"] == math.inf
    assert free["max_cte"] < 1e-9 and free["rudder_saturation"] == 0.0
    assert free["time_to_finish"] == pytest.approx(200.0 / 1.67, abs=0.01)


def test_scenario_speed_is_used_and_U_overrides_it():
    path = Path([Line([0.0, 0.0], [100.0, 0.0])])
    sc = Scenario([[0, 0], [100, 0]], speed=2.0)
    assert track_metrics(path, sc)["time_to_finish"] == pytest.approx(50.0, abs=0.01)
    assert track_metrics(path, sc, {"U": 1.0})["time_to_finish"] == pytest.approx(100.0, abs=0.01)


def random_arc_path(rng, n: int, kmax: float) -> Path:
    pieces, p, h = [], np.zeros(2), 0.0
    for _ in range(n):
        k, L = rng.uniform(-kmax, kmax), rng.uniform(10.0, 40.0)
        a = Arc.from_pose(p, h, k, L) if abs(k) > 1e-3 else Line(p, p + L * np.array([math.cos(h), math.sin(h)]))
        pieces.append(a)
        p, h = a.end, a.end_heading
    return Path(pieces)


@settings(max_examples=6, deadline=None)
@given(seed=st.integers(0, 10_000), angle=st.floats(-math.pi, math.pi))
def test_mirror_and_rotation_invariance_and_batch_equals_single(seed, angle):
    rng = np.random.default_rng(seed)
    path = random_arc_path(rng, 4, 0.08)  # includes curvatures beyond the vehicle's (0.066 1/m)
    ca, sa = math.cos(angle), math.sin(angle)

    def transform(pc, mirror):
        out = []
        for pc_ in pc.pieces:
            f = (lambda q: np.array([q[0], -q[1]])) if mirror else \
                (lambda q: np.array([ca * q[0] - sa * q[1], sa * q[0] + ca * q[1]]))
            if isinstance(pc_, Line):
                out.append(Line(f(pc_.start), f(pc_.end)))
            else:
                h = -pc_.start_heading if mirror else pc_.start_heading + angle
                k = -pc_.start_curvature if mirror else pc_.start_curvature
                out.append(Arc.from_pose(f(pc_.start), h, k, pc_.length))
        return Path(out)

    mirrored, rotated = transform(path, True), transform(path, False)
    c = cfg(feedforward=bool(seed % 2))
    res = simulate_many([path, mirrored, rotated], c, record=True, engine="vector")
    base, mir, rot = res
    assert np.allclose(mir.history["ye"], -base.history["ye"], atol=1e-6)
    assert np.allclose(rot.history["ye"], base.history["ye"], atol=1e-6)
    for key in ("max_cte", "rms_cte", "iae_cte", "time_to_finish"):
        assert mir.metrics[key] == pytest.approx(base.metrics[key], rel=1e-6, abs=1e-6)
        assert rot.metrics[key] == pytest.approx(base.metrics[key], rel=1e-6, abs=1e-6)
    single = simulate(path, c, record=True, engine="scalar")
    for key in METRIC_KEYS:
        assert single.metrics[key] == pytest.approx(base.metrics[key], rel=1e-9, abs=1e-9)
    assert np.allclose(single.history["ye"], base.history["ye"], rtol=0, atol=1e-9)


@pytest.mark.parametrize("options", [
    {},
    {"current": (0.2, -0.3), "ilos_gain": 0.4},
    {"vehicle": REMUS100.with_(rudder_rate=math.radians(10.0)), "feedforward": False},
    {"vehicle": FOSSEN.with_(rudder_tau=0.0), "lookahead": 6.0},
])
def test_scalar_and_vector_engines_agree(options):
    rng = np.random.default_rng(11)
    paths = [random_arc_path(rng, 5, 0.15) for _ in range(3)]
    obstacles = [[Obstacle(p.point_at(p.length * f)[0] + [0.0, 4.0], 1.5, 1.0) for f in (0.3, 0.7)]
                 for p in paths]
    obstacles[1] = []
    c = cfg(**dict(options))
    vec = simulate_many(paths, c, obstacles=obstacles, speeds=[1.67, 1.2, 2.0], engine="vector", record=True)
    sca = simulate_many(paths, c, obstacles=obstacles, speeds=[1.67, 1.2, 2.0], engine="scalar", record=True)
    for a, b in zip(vec, sca, strict=True):
        assert a.simulated_time == b.simulated_time
        for key in METRIC_KEYS:
            assert a.metrics[key] == pytest.approx(b.metrics[key], rel=1e-9, abs=1e-9, nan_ok=True)
        for key in a.history:
            assert np.allclose(a.history[key], b.history[key], rtol=0, atol=1e-9)


def test_deterministic_and_batched_api_agrees():
    rng = np.random.default_rng(3)
    paths = [random_arc_path(rng, 3, 0.1) for _ in range(3)]
    scs = [Scenario([[0, 0], [1, 0]], [Obstacle(p.point_at(p.length / 2)[0] + [0.0, 6.0], 2.0, 1.0)])
           for p in paths]
    a = [track_metrics(p, s) for p, s in zip(paths, scs, strict=True)]
    b = [track_metrics(p, s) for p, s in zip(paths, scs, strict=True)]
    c = track_metrics_many(list(zip(paths, scs, strict=True)))
    assert a == b
    vec1 = simulate_many(paths, cfg(), engine="vector")
    vec2 = simulate_many(paths, cfg(), engine="vector")
    assert [r.metrics for r in vec1] == [r.metrics for r in vec2]
    for x, y in zip(a, c, strict=True):
        for key in METRIC_KEYS:
            assert x[key] == pytest.approx(y[key], rel=1e-12, abs=1e-12)


# -- report ----------------------------------------------------------------------------------------------------

def test_scaled_scenario_is_similar():
    from benchmark.report.tracking import flyable_factor, scaled_scenario
    from scenarios import load_case

    sc = load_case("paper-I")
    f = flyable_factor(sc, TrackConfig())
    assert sc.kappa_max / f == pytest.approx(0.8 * REMUS100.max_curvature)
    s2 = scaled_scenario(sc, f)
    assert np.allclose(s2.waypoints, sc.waypoints * f)
    assert s2.obstacles[0].radius == pytest.approx(sc.obstacles[0].radius * f)
    assert s2.obstacles[0].margin == pytest.approx(sc.obstacles[0].margin * f)
    assert s2.kappa_max * f == pytest.approx(sc.kappa_max)
    with pytest.raises(ValueError):
        scaled_scenario(sc, 0.0)


def test_report_section_table_and_figures(tmp_path):
    import json

    import pandas as pd

    from benchmark.report.tracking import report_section
    from methods import get_method
    from scenarios import load_case

    sc = load_case("paper-I")
    res = get_method("g2cbs").plan(sc)
    assert res.status == "ok"
    m = track_metrics(res.path, sc)
    rows = [dict(job_id="a", method="g2cbs", family="paper", scenario="paper-I", status="ok", valid=True,
                 kappa_max=sc.kappa_max, params=json.dumps({}), **{f"track_{k}": v for k, v in m.items()}),
            dict(job_id="b", method="g2cbs", family="random", scenario="r-1", status="infeasible", valid=False,
                 kappa_max=0.01, params="{}", **{f"track_{k}": math.nan for k in METRIC_KEYS})]
    md = report_section(pd.DataFrame(rows), tmp_path, paths={"a": res.path})
    assert "| g2cbs | 1 | 1/1 |" in md and "**0 have κmax within what the vehicle can fly**" in md
    assert md.index("### Paths beyond the vehicle") < md.index("Vehicle `remus100`")
    assert f"{m['max_cte']:.2f}" in md
    assert "tracking-paper-I.png" in md
    assert (tmp_path / "tracking-paper-I.png").stat().st_size > 10_000
    # the same row at a curvature the vehicle can fly comes first, under its own heading
    rows[0]["kappa_max"] = 0.05
    md_fly = report_section(pd.DataFrame(rows), tmp_path, paths={"a": res.path})
    assert md_fly.index("### Paths the vehicle can fly") < md_fly.index("Vehicle `remus100`")
    assert "### Paths beyond" not in md_fly
    # without tracking columns the section says so instead of inventing numbers
    md2 = report_section(pd.DataFrame([dict(method="g2cbs", family="paper", scenario="paper-I", status="ok")]),
                         tmp_path)
    assert "tracking was off" in md2


def test_the_flyable_study_replans_the_scaled_cases(tmp_path):
    from benchmark.report.flyable import flyable_md, flyable_rows

    rows = flyable_rows([("g2cbs", "g2cbs", {})], tmp_path)
    assert [r[0] for r in rows] == ["paper-I", "paper-II", "paper-III", "paper-IV", "paper-V"]
    assert (tmp_path / "tracking-paper-I-flyable.png").stat().st_size > 10_000
    md = "\n".join(flyable_md(rows, TrackConfig()))
    assert "curvature the vehicle can fly" in md and "| paper-I |" in md


def test_the_simulation_never_imports_the_report_or_the_harness():
    """The simulation is a library the harness and the report use, never the other way round (issue 12)."""
    import subprocess
    import sys

    code = ("import sys; from benchmark.sim import N_STATES, GuidanceParams, HeadingGains, SampledPaths, TrackConfig, "
            "VehicleParams, get_vehicle, los_course, rk4_step, rudder_command, simulate, simulate_many, "
            "track_metrics, track_metrics_many; "
            "print(sorted(m for m in sys.modules if m.startswith(('benchmark.report', 'benchmark.harness', "
            "'benchmark.metrics', 'matplotlib'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
