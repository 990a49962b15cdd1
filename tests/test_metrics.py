"""Harness metrics against closed forms and brute-force references."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from benchmark.metrics import METRIC_COLUMNS, kappa_excess_length, path_metrics, polyline_self_intersects, total_turning
from methods.geometry import Arc, CubicBezier, Line, Path
from scenarios import Obstacle, Scenario


def _line_arc_line(r=2.0, sweep=math.pi / 2):
    """A 20 m line, a left arc of radius r, a 20 m line."""
    l1 = Line((0.0, 0.0), (20.0, 0.0))
    arc = Arc.from_pose((20.0, 0.0), 0.0, 1.0 / r, r * sweep)
    end = arc.end
    h = arc.end_heading
    l2 = Line(end, end + 20.0 * np.array([math.cos(h), math.sin(h)]))
    return Path([l1, arc, l2])


def test_arc_of_known_radius():
    r, sweep = 4.0, 1.2
    p = Path([Arc.from_pose((0.0, 0.0), 0.0, 1.0 / r, r * sweep)])
    end = p.end
    sc = Scenario([[0.0, 0.0], end.tolist()], [], kappa_max=0.2)
    m = path_metrics(p, sc)
    assert set(m) == set(METRIC_COLUMNS)
    assert m["max_kappa"] == pytest.approx(1.0 / r, rel=1e-12)
    assert m["kappa_ratio"] == pytest.approx(1.25, rel=1e-12)
    assert m["kappa_violation"] and m["kappa_excess_length"] == pytest.approx(r * sweep, rel=1e-12)
    assert m["length"] == pytest.approx(r * sweep, rel=1e-12)
    assert m["length_ratio"] == pytest.approx(r * sweep / (2 * r * math.sin(sweep / 2)), rel=1e-12)
    assert m["total_turning"] == pytest.approx(sweep, rel=1e-12)
    assert m["turning_per_length"] == pytest.approx(1.0 / r, rel=1e-12)
    # sagitta of the arc over its chord: r (1 - cos(sweep / 2)); sampled to within kappa h^2 / 8
    assert m["max_route_deviation"] == pytest.approx(r * (1 - math.cos(sweep / 2)), abs=0.25**2 / (8 * r) + 1e-9)
    # the route runs along the chord: start heading error is half the sweep
    assert m["start_heading_error"] == pytest.approx(sweep / 2, rel=1e-12)
    assert m["end_heading_error"] == pytest.approx(sweep / 2, rel=1e-12)
    assert m["start_pos_error"] < 1e-12 and m["end_pos_error"] < 1e-12
    assert not m["folds"] and math.isnan(m["clearance_safety"]) and not m["collision"]


def test_curvature_jump_and_excess_on_line_arc_line():
    r = 2.0
    p = _line_arc_line(r)
    W = [[0.0, 0.0], [22.0, 0.0], p.end.tolist()]
    sc = Scenario(W, [], kappa_max=0.4)
    m = path_metrics(p, sc)
    assert m["max_kappa_jump"] == pytest.approx(1.0 / r, rel=1e-12)  # G1 but not G2: jumps 0 -> 1/r -> 0
    assert m["max_heading_jump"] < 1e-12 and m["max_position_gap"] < 1e-12
    assert m["kappa_excess_length"] == pytest.approx(r * math.pi / 2, rel=1e-12)
    assert m["max_kappa_rate"] == 0.0
    assert m["total_turning"] == pytest.approx(math.pi / 2, rel=1e-12)
    sc_ok = sc.with_(kappa_max=0.5)
    m2 = path_metrics(p, sc_ok)
    assert not m2["kappa_violation"] and m2["kappa_excess_length"] == 0.0


def test_known_clearance_and_collision():
    p = Path.from_polyline([[0.0, 0.0], [100.0, 0.0]])
    sc = Scenario([[0.0, 0.0], [100.0, 0.0]], [Obstacle((50.0, 8.0), 5.0, 1.0), Obstacle((30.0, -20.0), 2.0)], 0.5)
    m = path_metrics(p, sc)
    assert m["clearance_safety"] == pytest.approx(2.0, abs=1e-12)
    assert m["clearance_obstacle"] == pytest.approx(3.0, abs=1e-12)
    assert not m["collision"] and not m["safety_violation"]
    sc2 = sc.with_(obstacles=[Obstacle((50.0, 5.5), 5.0, 1.0)])
    m2 = path_metrics(p, sc2)
    assert m2["clearance_safety"] == pytest.approx(-0.5) and m2["clearance_obstacle"] == pytest.approx(0.5)
    assert m2["safety_violation"] and not m2["collision"]
    sc3 = sc.with_(obstacles=[Obstacle((50.0, 4.0), 5.0, 1.0)])
    m3 = path_metrics(p, sc3)
    assert m3["collision"] and m3["clearance_obstacle"] == pytest.approx(-1.0)
    # clearance is exact on a curve: the arc of radius 10 around an obstacle at its centre
    arc = Path([Arc((0.0, 0.0), 10.0, -math.pi / 2, math.pi)])
    sc4 = Scenario([[0.0, -10.0], [0.0, 10.0]], [Obstacle((0.0, 0.0), 7.0, 1.0)], 0.2)
    assert path_metrics(arc, sc4)["clearance_safety"] == pytest.approx(2.0, abs=1e-12)


def test_end_point_errors_and_route_deviation():
    p = Path.from_polyline([[0.5, 0.0], [50.0, 3.0], [100.0, -0.25]])
    sc = Scenario([[0.0, 0.0], [100.0, 0.0]], [], 0.5)
    m = path_metrics(p, sc)
    assert m["start_pos_error"] == pytest.approx(0.5) and m["end_pos_error"] == pytest.approx(0.25)
    assert m["start_heading_error"] == pytest.approx(math.atan2(3.0, 49.5))
    assert m["max_route_deviation"] == pytest.approx(3.0, abs=1e-12)  # a vertex is always sampled
    # turning: the polyline turns at one joint by the angle between its legs
    h1, h2 = math.atan2(3.0, 49.5), math.atan2(-3.25, 50.0)
    assert m["total_turning"] == pytest.approx(abs(h2 - h1), rel=1e-12)
    assert m["kappa_excess_length"] == 0.0 and m["max_kappa"] == 0.0


@settings(max_examples=30, deadline=None)
@given(pts=st.lists(st.tuples(st.floats(-10, 10), st.floats(-10, 10)), min_size=4, max_size=4),
       kfrac=st.floats(0.2, 0.9))
def test_bezier_excess_length_matches_dense_integration(pts, kfrac):
    P = np.array(pts)
    if np.min(np.hypot(*np.diff(P, axis=0).T)) < 0.5:
        return
    b = CubicBezier(P)
    t = np.linspace(0.0, 1.0, 50001)
    k = np.abs(b.curvature_t(t))
    if not np.all(np.isfinite(k)) or k.max() > 1e3:
        return
    kmax = kfrac * float(k.max())
    speed = b.speed_t(t)
    ref = float(np.sum(0.5 * ((k[1:] > kmax) * speed[1:] + (k[:-1] > kmax) * speed[:-1]) * np.diff(t)))
    got = kappa_excess_length(Path([b]), kmax, rtol=0.0)
    assert got == pytest.approx(ref, abs=2e-3 * b.length + 1e-6)


def test_total_turning_of_s_curve_is_sum_of_both_turns():
    a1 = Arc.from_pose((0.0, 0.0), 0.0, 0.5, 2.0)       # +1 rad
    a2 = Arc.from_pose(a1.end, a1.end_heading, -0.25, 6.0)  # -1.5 rad
    assert total_turning(Path([a1, a2])) == pytest.approx(2.5, rel=1e-12)
    # a Bézier S-curve: total variation of its heading, against a dense sum
    b = CubicBezier([[0, 0], [10, 10], [20, -10], [30, 0]])
    h = np.unwrap(np.arctan2(*b.d1_t(np.linspace(0, 1, 100001))[:, ::-1].T))
    assert total_turning(Path([b])) == pytest.approx(float(np.sum(np.abs(np.diff(h)))), rel=1e-6)


def test_folds_flagged_for_retrace_and_loop_not_for_a_smooth_detour():
    sc = Scenario([[0.0, 0.0], [100.0, 0.0]], [], 0.5)
    retrace = Path.from_polyline([[0.0, 0.0], [60.0, 0.0], [40.0, 0.0], [100.0, 0.0]])
    m = path_metrics(retrace, sc)
    assert m["folds"] and "reverses" in m["fold_reason"]
    # a full circle of radius 2 between two lines: the path passes (50, 0) twice
    loop = Path([Line((0.0, 0.0), (50.0, 0.0)), Arc.from_pose((50.0, 0.0), 0.0, 0.5, 4 * math.pi),
                 Line((50.0, 0.0), (100.0, 0.0))])
    m = path_metrics(loop, sc)
    assert m["folds"] and "crosses" in m["fold_reason"]
    # three quarters of a circle, then straight down across the first line
    arc = Arc.from_pose((50.0, 0.0), 0.0, 0.5, 3 * math.pi)
    cross = Path([Line((0.0, 0.0), (50.0, 0.0)), arc, Line(arc.end, arc.end + np.array([0.0, -10.0]))])
    m = path_metrics(cross, sc)
    assert m["folds"] and "crosses" in m["fold_reason"]
    # pieces meeting to round-off (a 1e-14 m sliver) are not a fold
    sliver = Path.from_polyline([[0.0, 0.0], [10.0, 0.0], [10.0 + 1e-14, 1e-14], [20.0, 10.0]])
    m = path_metrics(sliver, Scenario([[0.0, 0.0], [10.0, 0.0], [20.0, 10.0]], [], 0.5))
    assert not m["folds"], m["fold_reason"]
    smooth = _line_arc_line(5.0, 0.5)
    m = path_metrics(smooth, Scenario([[0.0, 0.0], smooth.end.tolist()], [], 0.5))
    assert not m["folds"] and m["fold_reason"] == ""


def _brute_intersects(P):
    def o(p, q, r):
        return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])

    n = len(P) - 1
    for i in range(n):
        for j in range(i + 2, n):
            d1, d2 = o(P[j], P[j + 1], P[i]), o(P[j], P[j + 1], P[i + 1])
            d3, d4 = o(P[i], P[i + 1], P[j]), o(P[i], P[i + 1], P[j + 1])
            if d1 * d2 <= 0 and d3 * d4 <= 0 and (d1, d2, d3, d4) != (0, 0, 0, 0):
                return True
    return False


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10**6), n=st.integers(4, 40))
def test_self_intersection_matches_brute_force_on_random_walks(seed, n):
    P = np.cumsum(np.random.default_rng(seed).normal(size=(n, 2)), axis=0)
    assert polyline_self_intersects(P) == _brute_intersects(P)


def test_valid_share_excludes_ok_paths_that_fail_the_harness_checks():
    import pandas as pd

    from benchmark.metrics.validity import valid_mask

    base = {"status": "ok", "kappa_violation": False, "safety_violation": False, "collision": False,
            "folds": False, "start_pos_error": 0.0, "end_pos_error": 0.0, "start_heading_error": 0.0,
            "end_heading_error": 0.0}
    rows = [dict(base), dict(base, safety_violation=True), dict(base, collision=True),
            dict(base, folds=True), dict(base, kappa_violation=True), dict(base, end_pos_error=0.5),
            dict(base, status="infeasible"), dict(base, folds=None)]
    assert valid_mask(pd.DataFrame(rows)).tolist() == [True] + [False] * 7


def test_nan_distances_count_as_violations():
    path = Path([Line([0, 0], [10, 0])])
    s = Scenario([[0, 0], [10, 0]], [Obstacle([5, 1], 0.5, 0.1)], 0.5)
    m = path_metrics(path, s)
    assert not m["collision"] and not m["safety_violation"]
    path.min_distance = lambda c: float("nan")  # a broken distance must not pass as clear
    m = path_metrics(path, s)
    assert m["collision"] and m["safety_violation"]


# -- the metric registry ----------------------------------------------------------------------------------------
def _paths_and_scenarios():
    """A few paths of every piece kind, with and without obstacles, some of them flawed."""
    sc = Scenario([[0.0, 0.0], [100.0, 0.0]], [Obstacle((50.0, 8.0), 5.0, 1.0)], 0.5)
    smooth = _line_arc_line(5.0, 0.5)
    yield Path.from_polyline([[0.0, 0.0], [100.0, 0.0]]), sc
    yield Path.from_polyline([[0.0, 0.0], [60.0, 0.0], [40.0, 0.0], [100.0, 0.0]]), sc.with_(obstacles=[])
    yield smooth, Scenario([[0.0, 0.0], smooth.end.tolist()], [Obstacle((10.0, -4.0), 1.0, 0.5)], 0.1)
    yield Path([CubicBezier([[0, 0], [10, 10], [20, -10], [30, 0]])]), Scenario([[0, 0], [30, 0]], [], 0.05)


def test_every_value_has_its_declared_type_and_every_column_is_returned_once():
    from benchmark.metrics import empty_metrics, registry

    cols = list(registry.columns())
    assert [c.name for c in cols] == list(METRIC_COLUMNS) and len({c.name for c in cols}) == len(cols)
    kinds = {"float": (float,), "int": (int,), "bool": (bool,), "str": (str,)}
    for path, sc in _paths_and_scenarios():
        m = path_metrics(path, sc)
        assert list(m) == list(METRIC_COLUMNS)
        for c in cols:
            v = m[c.name]
            assert isinstance(v, kinds[c.dtype]) and (c.dtype != "int" or not isinstance(v, bool)), (c.name, v)
    empty = empty_metrics()
    assert [k for k, v in empty.items() if v is None] == [c.name for c in cols if c.dtype == "bool"]
    assert all(math.isnan(empty[c.name]) for c in cols if c.dtype in ("float", "int"))
    # units: the ones the harness's docs promise
    assert (METRIC_COLUMNS["max_kappa"], METRIC_COLUMNS["clearance_safety"], METRIC_COLUMNS["folds"]) == \
        ("1/m", "m", "bool")


def test_joints_and_samples_are_computed_once_per_path():
    from benchmark.metrics import context

    path, sc = next(_paths_and_scenarios())
    calls = {"joints": 0, "samples": 0}
    joints, sample = path.joints, context.sample_points

    def counting_joints():
        calls["joints"] += 1
        return joints()

    def counting_samples(p, step):
        calls["samples"] += 1
        return sample(p, step)

    path.joints = counting_joints
    context.sample_points = counting_samples
    try:
        m = path_metrics(path, sc)
    finally:
        context.sample_points = sample
    # three groups read the joints (continuity, route turning, folds) and two the samples (route, folds)
    assert calls == {"joints": 1, "samples": 1}
    assert m["max_heading_jump"] == 0.0 and m["max_route_deviation"] == pytest.approx(0.0, abs=1e-12)


def test_settings_reach_their_groups_and_unknown_ones_are_refused():
    from benchmark.metrics import MetricError, metric_settings

    assert metric_settings() == {"step": 0.25, "kappa_rtol": 1e-6, "clearance_tol": 1e-6, "corridor": None,
                                 "departure_step": 0.05}
    r = 4.0
    p = Path([Arc.from_pose((0.0, 0.0), 0.0, 1.0 / r, 2.0)])
    sc = Scenario([[0.0, 0.0], p.end.tolist()], [Obstacle((1.0, 1.5), 1.0, 0.0)], kappa_max=0.249)
    # |kappa| = 0.25 is 0.4 % over 0.249: a violation at the default tolerance, none at kappa_rtol = 1e-2
    assert path_metrics(p, sc)["kappa_violation"] and not path_metrics(p, sc, kappa_rtol=1e-2)["kappa_violation"]
    clear = path_metrics(p, sc)["clearance_obstacle"]
    assert path_metrics(p, sc)["collision"] == (clear < -1e-6)
    assert path_metrics(p, sc, clearance_tol=-clear + 1e-9)["collision"] is False
    with pytest.raises(MetricError, match=r"unknown metric setting\(s\) \['stpe'\].*allowed.*step"):
        path_metrics(p, sc, stpe=0.5)


def test_malformed_groups_are_refused_with_the_reason():
    from benchmark.metrics.registry import Check, Column, MetricError, MetricGroup, groups, register

    col = Column("toy_x", "m", "float", "a toy")
    with pytest.raises(MetricError, match="dtype must be one of"):
        Column("toy_x", "m", "double", "a toy")
    with pytest.raises(MetricError, match="only a bool column has a flag"):
        Column("toy_x", "m", "float", "a toy", flag="x")
    with pytest.raises(MetricError, match="identifier"):
        Column("toy x", "m", "float", "a toy")
    with pytest.raises(MetricError, match="declares a column twice"):
        MetricGroup("toy", "d", (col, col), lambda ctx: {})
    with pytest.raises(MetricError, match="both an invalid_reason and a check"):
        MetricGroup("toy", "d", (col,), lambda ctx: {}, invalid_reason="toy")
    with pytest.raises(MetricError, match=r"reads \['length'\], which are not its columns"):
        MetricGroup("toy", "d", (col,), lambda ctx: {}, invalid_reason="toy", check=Check(false=("length",)))
    with pytest.raises(MetricError, match="finite number"):
        Check(at_most={"toy_x": math.nan})
    with pytest.raises(MetricError, match="already registered"):
        register(MetricGroup("size", "d", (col,), lambda ctx: {}))
    with pytest.raises(MetricError, match=r"column\(s\) \['length'\] already belong to \['size'\]"):
        register(MetricGroup("toy", "d", (Column("length", "m", "float", "x"),), lambda ctx: {}))
    with pytest.raises(MetricError, match="'step' defaults to 1.0, but 0.25"):
        register(MetricGroup("toy", "d", (col,), lambda ctx: {}, settings={"step": 1.0}))
    assert "toy" not in [g.name for g in groups()]  # a refused group leaves the registry as it was


def test_a_group_returning_other_columns_than_it_declares_is_an_error():
    from benchmark.metrics.registry import Column, MetricError, MetricGroup, register, unregister

    register(MetricGroup("toy-wrong", "d", (Column("toy_a", "-", "int", "a"),), lambda ctx: {"toy_b": 1}))
    try:
        path, sc = next(_paths_and_scenarios())
        with pytest.raises(MetricError, match=r"'toy-wrong' returned \['toy_b'\], but declares \['toy_a'\]"):
            path_metrics(path, sc)
    finally:
        unregister("toy-wrong")
    assert "toy_a" not in METRIC_COLUMNS


def test_checks_fail_missing_values_and_skip_absent_columns():
    import pandas as pd

    from benchmark.metrics.registry import Check

    df = pd.DataFrame({"a": [False, True, None, False], "b": [True, True, True, None], "x": [0.5, 0.5, 2.0, math.nan]})
    assert Check(false=("a",)).passes(df).tolist() == [True, False, False, True]
    assert Check(true=("b",)).passes(df).tolist() == [True, True, True, False]
    assert Check(at_most={"x": 1.0}).passes(df).tolist() == [True, True, False, False]
    assert Check(false=("a",), at_most={"x": 1.0}).passes(df).tolist() == [True, False, False, False]
    assert Check(false=("not_there",)).passes(df).all()
    assert Check(false=("a",), true=("b",), at_most={"x": 1.0}).describe({"x": "m"}) == \
        "`a` false and `b` true and `x` <= 1 m"


def test_invalid_reasons_name_every_failed_check():
    import pandas as pd

    from benchmark.metrics.validity import invalid_reasons, valid_mask

    base = {"status": "ok", "kappa_violation": False, "safety_violation": False, "collision": False,
            "folds": False, "start_pos_error": 0.0, "end_pos_error": 0.0, "start_heading_error": 0.0,
            "end_heading_error": 0.0}
    rows = [dict(base), dict(base, kappa_violation=True, folds=True), dict(base, collision=True),
            dict(base, end_heading_error=0.01), dict(base, status="failed", folds=True)]
    df = pd.DataFrame(rows)
    assert invalid_reasons(df).tolist() == ["", "kappa,fold", "clearance", "ends", ""]
    assert valid_mask(df).tolist() == [r == "" and s == "ok" for r, s in zip(invalid_reasons(df), df["status"],
                                                                              strict=True)]


def test_results_readme_documents_every_registered_column():
    from pathlib import Path as FsPath

    from benchmark.metrics import column_docs, registry

    text = (FsPath(__file__).resolve().parents[1] / "results" / "README.md").read_text(encoding="utf-8")
    section = column_docs.readme_section(text)
    # generated from the registry: run `python -m benchmark.metrics.column_docs` when this fails
    assert section == column_docs.columns_markdown()
    for c in registry.columns():
        assert f"| `{c.name}` | {c.unit} | {c.dtype} |" in section
    for g in registry.groups():
        for reason, _ in g.verdicts:
            assert f"- `{reason}`: " in section


def test_metrics_import_neither_the_harness_nor_the_report_nor_the_simulation():
    import subprocess
    import sys

    code = ("import sys, benchmark.metrics, benchmark.metrics.validity; benchmark.metrics.registry.groups(); "
            "print([m for m in sys.modules if m.startswith(('benchmark.harness', 'benchmark.report', "
            "'benchmark.sim'))])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
