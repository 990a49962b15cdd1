"""Verdicts users can trust (issue 13): continuity and route fidelity decide validity, every row carries its
verdict, the statistics use valid rows only, the leaderboard, Wilson intervals."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from benchmark.metrics import path_metrics
from benchmark.metrics.continuity import continuity_class, singular_points
from benchmark.metrics.registry import Check, Column, MetricError, MetricGroup, groups
from benchmark.metrics.validity import invalid_reasons, reasons, row_verdict, valid_mask
from benchmark.report.leaderboard import leaderboard, ranking_changes
from benchmark.report.stats import best_excess, wilson
from methods.g2cbs import smooth
from methods.geometry import Arc, Bezier, CubicBezier, Line, Path
from scenarios import Obstacle, Scenario


def _verdict(path: Path, sc: Scenario) -> dict:
    return row_verdict("ok", path_metrics(path, sc))


# -- the paths a vehicle cannot follow are never valid ------------------------------------------------------------
def test_a_polyline_route_with_right_angle_corners_is_invalid_as_corner_only():
    W = [[0.0, 0.0], [40.0, 0.0], [40.0, 40.0], [80.0, 40.0]]
    sc = Scenario(W, [], 0.5)
    m = path_metrics(Path.from_polyline(W), sc)
    # it passes through every waypoint, ends exactly on the end poses, has zero curvature and does not fold
    # (90 degrees is not a reversal): only the corners reject it
    assert m["max_heading_jump"] == pytest.approx(math.pi / 2) and m["continuity"] == "G0"
    assert m["route_following"] and m["max_waypoint_miss"] == 0.0
    assert row_verdict("ok", m) == {"valid": False, "invalid_reason": "corner"}


def test_a_small_heading_jump_is_a_corner_and_a_tangent_joint_is_not():
    # a kink of 0.01 rad (the route's own polyline) against the same route smoothed by G2CBS
    W = [[0.0, 0.0], [50.0, 0.0], [100.0, 50.0 * math.tan(0.01)]]
    sc = Scenario(W, [], 0.5)
    assert _verdict(Path.from_polyline(W), sc) == {"valid": False, "invalid_reason": "corner"}
    smooth_path = smooth(W, 0.5)
    m = path_metrics(smooth_path, sc)
    assert m["continuity"] == "G2" and row_verdict("ok", m)["valid"]


@pytest.mark.parametrize("gap", [1e-3, 5.83])
def test_a_path_with_a_gap_is_invalid_as_gap(gap):
    sc = Scenario([[0.0, 0.0], [40.0, 0.0]], [], 0.5)
    p = Path([Line([0.0, 0.0], [20.0 - gap, 0.0]), Line([20.0, 0.0], [40.0, 0.0])])
    m = path_metrics(p, sc)
    assert m["max_position_gap"] == pytest.approx(gap) and m["continuity"] == "none"
    # headings agree across the gap: the gap alone rejects it
    assert row_verdict("ok", m) == {"valid": False, "invalid_reason": "gap"}


def test_a_gap_below_the_tolerance_is_g0_and_valid():
    sc = Scenario([[0.0, 0.0], [40.0, 0.0]], [], 0.5)
    p = Path([Line([0.0, 0.0], [20.0 - 5e-7, 0.0]), Line([20.0, 0.0], [40.0, 0.0])])
    assert _verdict(p, sc)["valid"]


def test_a_bezier_with_a_cusp_inside_is_not_g1():
    # B'(1/2) = 0 for these control points: the tangent reverses at the cusp
    cusp = CubicBezier([[0.0, 0.0], [1.0, 1.0], [0.0, 1.0], [1.0, 0.0]])
    assert np.allclose(cusp.d1_t(np.array([0.5])), 0.0)
    assert singular_points(Path([cusp])) == 1
    m = path_metrics(Path([cusp]), Scenario([[0.0, 0.0], [1.0, 0.0]], [], 0.5))
    assert m["continuity"] == "G0" and "corner" in row_verdict("ok", m)["invalid_reason"].split(",")
    # a near-cusp is regular (its curvature is finite; the curvature check rejects it) and a smooth S is fine
    near = CubicBezier([[0.0, 0.0], [1.0, 1.0], [0.0, 1.0 - 1e-3], [1.0, 0.0]])
    assert singular_points(Path([near])) == 0 and math.isfinite(near.max_abs_curvature())
    s_curve = Bezier([[0.0, 0.0], [1.0, 0.3], [2.0, -0.3], [3.0, 0.2], [4.0, 0.0]])
    assert singular_points(Path([s_curve])) == 0


def test_coincident_control_points_make_a_zero_speed_end():
    b = CubicBezier([[0.0, 0.0], [0.0, 0.0], [1.0, 1.0], [2.0, 0.0]])
    assert np.hypot(*b.d1_t(np.array([0.0]))[0]) == 0.0 and singular_points(Path([b])) == 1


def test_a_path_that_skips_survey_lanes_is_invalid_as_route():
    # a lawnmower of four lanes 20 m apart, and a smooth G2 path that goes from the first lane's end straight
    # to the last lane: it misses the skipped lanes' far ends by the lane spacing, more than the tolerance
    W = [[0, 0], [100, 0], [100, 20], [0, 20], [0, 40], [100, 40], [100, 60], [0, 60]]
    sc = Scenario(W, [], 0.2)
    skip = smooth([[0, 0], [100, 0], [100, 60], [0, 60]], 0.2)
    m = path_metrics(skip, sc)
    assert m["continuity"] == "G2" and not m["kappa_violation"] and m["end_pos_error"] < 1e-9
    assert not m["route_following"] and m["max_waypoint_miss"] == pytest.approx(20.0, abs=1e-6)
    assert row_verdict("ok", m) == {"valid": False, "invalid_reason": "route"}
    # the same route flown lane by lane is valid, and reports no departure from it
    full = path_metrics(smooth(W, 0.2), sc)
    assert row_verdict("ok", full)["valid"] and full["route_departure_length"] == pytest.approx(0.0, abs=1e-9)
    assert m["route_departure_length"] > 200.0


def test_a_corner_cut_by_more_than_the_tolerance_fails_and_within_passes():
    # one 90 degree corner at (50, 0), no obstacle: w = 1/kappa = 5 m; cut(pi/2, 0.2) = 0.5089 * 1 / 0.2 m
    kappa = 0.2
    W = [[0.0, 0.0], [50.0, 0.0], [50.0, 50.0]]
    sc = Scenario(W, [], kappa)
    from benchmark.fidelity import corner_cut
    tol = corner_cut(math.pi / 2, kappa) + 1.0 / kappa + 1e-6
    assert corner_cut(math.pi / 2, kappa) == pytest.approx(0.5089 / kappa, rel=2e-3)

    def arc_corner(r):  # line, quarter arc of radius r tangent to both legs, line
        return Path([Line([0.0, 0.0], [50.0 - r, 0.0]), Arc([50.0 - r, r], r, -math.pi / 2, math.pi / 2),
                     Line([50.0, r], [50.0, 50.0])])

    # a quarter arc of radius r misses the corner by r (sqrt(2) - 1)
    r_in = (tol - 1e-3) / (math.sqrt(2) - 1)
    r_out = (tol + 1e-3) / (math.sqrt(2) - 1)
    assert _verdict(arc_corner(r_in), sc)["valid"]
    assert _verdict(arc_corner(r_out), sc) == {"valid": False, "invalid_reason": "route"}


def test_waypoints_near_an_obstacle_are_not_checked():
    # the middle waypoint lies within R + 3/kappa of the circle: a detour may replace it
    W = [[0.0, 0.0], [50.0, 0.0], [100.0, 0.0]]
    sc = Scenario(W, [Obstacle([50.0, 8.0], 3.0, 1.0)], 0.5)
    m = path_metrics(smooth([[0.0, 0.0], [100.0, 0.0]], 0.5), sc)
    assert m["max_waypoint_miss"] == 0.0 and m["route_following"]


def test_a_nan_metric_fails_its_check():
    good = path_metrics(Path.from_polyline([[0.0, 0.0], [10.0, 0.0]]), Scenario([[0, 0], [10, 0]], [], 0.5))
    assert row_verdict("ok", good)["valid"]
    for col in ("max_position_gap", "max_heading_jump", "start_pos_error"):
        assert not row_verdict("ok", dict(good, **{col: math.nan}))["valid"]
    for col in ("route_following", "kappa_violation", "folds"):
        assert not row_verdict("ok", dict(good, **{col: None}))["valid"]
    assert row_verdict("infeasible", good) == {"valid": False, "invalid_reason": ""}


def test_continuity_classes_at_their_tolerances():
    k = 0.5
    assert continuity_class(0.0, 0.0, 0.0, 0, k) == "G2"
    assert continuity_class(0.0, 0.0, 1e-6 * k, 0, k) == "G2"
    assert continuity_class(0.0, 0.0, 1.01e-6 * k, 0, k) == "G1"
    assert continuity_class(0.0, 1e-6, 0.0, 0, k) == "G2"
    assert continuity_class(0.0, 1.01e-6, 0.0, 0, k) == "G0"
    assert continuity_class(0.0, 0.0, 0.0, 1, k) == "G0"
    assert continuity_class(1.01e-6, 0.0, 0.0, 0, k) == "none"
    assert continuity_class(math.nan, 0.0, 0.0, 0, k) == "none"
    assert continuity_class(0.0, math.nan, 0.0, 0, k) == "G0"


# -- the registry's checks, row by row and table-wise -------------------------------------------------------------
_VAL = st.one_of(st.none(), st.booleans(), st.floats(allow_nan=True, allow_infinity=True, width=32))


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(_VAL, _VAL, _VAL), min_size=1, max_size=8))
def test_row_and_table_checks_agree(rows):
    check = Check(false=("a",), true=("b",), at_most={"x": 0.5})
    df = pd.DataFrame(rows, columns=["a", "b", "x"], dtype=object)
    table = check.passes(df).tolist()
    by_row = [check.row_passes(dict(zip(["a", "b", "x"], r, strict=True))) for r in rows]
    assert table == by_row


def test_a_group_may_reject_on_several_labelled_grounds():
    col = Column("toy_v", "m", "float", "a toy")
    g = MetricGroup("toy", "d", (col,), lambda ctx: {}, checks={"toy_low": Check(at_most={"toy_v": 1.0})})
    assert g.decides_validity and [r for r, _ in g.verdicts] == ["toy_low"]
    with pytest.raises(MetricError, match="given twice"):
        MetricGroup("toy", "d", (col,), lambda ctx: {}, invalid_reason="x", check=Check(at_most={"toy_v": 1.0}),
                    checks={"x": Check(at_most={"toy_v": 2.0})})
    with pytest.raises(MetricError, match=r"check 'y' reads \['length'\]"):
        MetricGroup("toy", "d", (col,), lambda ctx: {}, checks={"y": Check(false=("length",))})
    from benchmark.metrics.registry import register
    with pytest.raises(MetricError, match=r"label\(s\) \['gap'\] already belong to \['continuity'\]"):
        register(MetricGroup("toy", "d", (col,), lambda ctx: {}, checks={"gap": Check(at_most={"toy_v": 1.0})}))
    assert "toy" not in [x.name for x in groups()]


def test_every_label_the_issue_names_is_a_check():
    assert set(reasons()) == {"kappa", "clearance", "fold", "gap", "corner", "route", "ends"}
    df = pd.DataFrame([dict(status="ok", max_position_gap=1.0, max_heading_jump=0.0, singular_points=0,
                            route_following=False)])
    assert invalid_reasons(df).tolist() == ["gap,route"] and not valid_mask(df).iloc[0]


# -- statistics -------------------------------------------------------------------------------------------------
def test_wilson_interval_closed_forms():
    z2 = 1.959963984540054 ** 2
    assert wilson(0, 10) == pytest.approx((0.0, z2 / (10 + z2)))
    assert wilson(10, 10) == pytest.approx((10 / (10 + z2), 1.0))
    lo, hi = wilson(50, 100)
    assert (lo + hi) / 2 == pytest.approx(0.5) and hi - lo == pytest.approx(2 * 0.0961, abs=5e-4)
    assert all(math.isnan(v) for v in wilson(0, 0))


@given(st.integers(1, 2000).flatmap(lambda n: st.tuples(st.integers(0, n), st.just(n))))
def test_wilson_is_symmetric_and_contains_the_share(kn):
    k, n = kn
    lo, hi = wilson(k, n)
    lo2, hi2 = wilson(n - k, n)
    assert lo == pytest.approx(1 - hi2, abs=1e-12) and hi == pytest.approx(1 - lo2, abs=1e-12)
    assert 0.0 <= lo <= k / n <= hi <= 1.0


def _rows(spec):
    """Rows of a toy run: (method, family, index, kappa, status, valid, length)."""
    return pd.DataFrame([dict(method_label=m, method=m, family=f, index=i, replicate=0, kappa_max=k, status=s,
                              valid=v, length=L, plan_time=1e-3, plan_time_first=2e-3, clearance_safety=1.0,
                              continuity="G2" if v else "", scenario=f"{f}-{i}")
                         for m, f, i, k, s, v, L in spec])


def test_excess_over_the_best_valid_path_ignores_invalid_and_other_scenarios():
    df = _rows([("a", "f", 0, 0.5, "ok", True, 10.0), ("b", "f", 0, 0.5, "ok", True, 12.0),
                ("c", "f", 0, 0.5, "ok", False, 5.0), ("a", "f", 1, 0.5, "ok", True, 30.0),
                ("b", "f", 1, 0.5, "infeasible", False, math.nan)])
    ex = best_excess(df)
    assert ex.tolist()[:2] == [0.0, 2.0] and math.isnan(ex.iloc[2]) and ex.iloc[3] == 0.0 and math.isnan(ex.iloc[4])


def test_leaderboard_sorts_by_valid_share_and_counts_skipped_apart():
    spec = []
    for i in range(12):
        spec += [("good", "single", i, 0.5, "ok", True, 10.0), ("bad", "single", i, 0.5, "ok", i < 3, 11.0),
                 ("picky", "single", i, 0.5, "skipped" if i < 6 else "ok", i >= 6, 10.5)]
    lb = leaderboard(_rows(spec))
    assert list(lb["method"]) == ["good", "picky", "bad"] and list(lb["rank"]) == [1, 2, 3]
    picky = lb[lb["method"] == "picky"].iloc[0]
    assert picky["n"] == 6 and picky["skipped"] == 6 and picky["valid_pct"] == 100.0 and picky["small"]
    bad = lb[lb["method"] == "bad"].iloc[0]
    assert not bad["small"]  # 12 scenarios attempted; picky attempted 6
    assert bad["valid_pct"] == pytest.approx(25.0) and (bad["valid_lo"], bad["valid_hi"]) == \
        pytest.approx(tuple(100 * x for x in wilson(3, 12)))
    assert bad["excess_best_median"] == pytest.approx(1.0) and set(lb["kappa_max"]) == {"all"}


def test_kappa_level_only_where_it_changes_the_ranking():
    same = [(m, "f", i, k, "ok", ok, 1.0) for i in range(4) for k in (0.5, 1.0)
            for m, ok in (("a", True), ("b", i < 2))]
    assert set(leaderboard(_rows(same))["kappa_max"]) == {"all"}
    # a wins overall, but b wins at kappa 1.0, clearly (intervals apart)
    flip = ([("a", "f", i, 0.5, "ok", True, 1.0) for i in range(40)] +
            [("b", "f", i, 0.5, "ok", False, 1.0) for i in range(40)] +
            [("a", "f", i, 1.0, "ok", i < 1, 1.0) for i in range(12)] +
            [("b", "f", i, 1.0, "ok", True, 1.0) for i in range(12)])
    lb = leaderboard(_rows(flip))
    assert list(lb["kappa_max"]) == ["all", "all", "0.5", "0.5", "1", "1"]
    assert list(lb.loc[lb["kappa_max"] == "1", "method"]) == ["b", "a"]
    assert not lb.loc[lb["kappa_max"] == "1", "small"].any()
    # the same reversal on 3 scenarios is within chance: no second level
    few = flip[:80] + [("a", "f", i, 1.0, "ok", i < 1, 1.0) for i in range(3)] + \
        [("b", "f", i, 1.0, "ok", True, 1.0) for i in range(3)]
    assert set(leaderboard(_rows(few))["kappa_max"]) == {"all"}

    def r(m, pct, lo, hi):
        return {"method": m, "valid_pct": pct, "valid_lo": lo, "valid_hi": hi}
    assert not ranking_changes([r("a", 50.0, 40, 60), r("b", 50.0, 40, 60)],
                               {1.0: [r("a", 10.0, 5, 15), r("b", 90.0, 85, 95)]})  # a tie orders nothing
