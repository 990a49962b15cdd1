"""The runner: one row per job, errors and hangs recorded, resume after a kill, dask = process pool, seeded reruns."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path as FsPath

import helpers_methods as hm
import numpy as np
import pandas as pd
import pytest

import methods
from benchmark.harness.config import normalise
from benchmark.harness.jobs import build_jobs, resolve_methods
from benchmark.harness.runner import run
from benchmark.report import write_report
from scenarios import case_names
from scenarios.families import degenerate_names

TESTS = str(FsPath(__file__).resolve().parent)
ROOT = FsPath(TESTS).parent
#: columns that depend on the clock, the process or the dispatch, not on the computation
CLOCK = {"setup_time", "plan_time", "plan_time_min", "plan_time_first", "plan_time_warmup", "n_warmup", "n_timed",
         "metrics_time",
         "track_time", "host", "pid", "finished_at", "backend"}


@pytest.fixture(autouse=True)
def _registered():
    hm.register_all()
    yield
    hm.unregister_all()


def _cfg(**kw):
    base = {"imports": ["helpers_methods"], "python_path": [TESTS], "jobs": 2, "backend": "serial",
            "time_limit": 5.0, "timing": {"warmup": 1, "repeats": 2, "budget": 0.0}}
    base.update(kw)
    return base


def _expected_ids(cfg):
    cfg = normalise(cfg)
    jobs = build_jobs(cfg, resolve_methods(cfg))
    return {j.job_id for j in jobs}


def _comparable(df):
    cols = sorted(c for c in df.columns if c not in CLOCK)
    return df.sort_values("job_id").reset_index(drop=True)[cols]


def test_one_row_per_job_identity_metrics_and_per_scenario_skip(tmp_path):
    cfg = _cfg(methods=[hm.POLYLINE, "g2cbs-paper"], families={"degenerate": {}, "single": {"n": 4}, "multi": {"n": 2}},
               variants=[{"method": hm.POLYLINE, "params": {"scale": 2.0}}])
    s = run(cfg, tmp_path, progress=False)
    df = pd.read_parquet(tmp_path / "runs.parquet")
    assert df["job_id"].is_unique and set(df["job_id"]) == _expected_ids(cfg)
    nd = len(degenerate_names())
    # every method has a row on every scenario; both declare one obstacle only, so each scenario with
    # several (all of multi, two degenerate ones) is a `skipped` row with the method's reason
    assert len(df) == 3 * (nd + 4 + 2) == s.n_jobs
    assert set(df["method_label"]) == {hm.POLYLINE, f"{hm.POLYLINE}[scale=2.0]", "g2cbs-paper"}
    several = df["n_obstacles"] > 1
    assert (df.loc[several, "status"] == "skipped").all() and (df.loc[~several, "status"] != "skipped").all()
    assert set(df.loc[several, "scenario"]) == {"multi-00000", "multi-00001", "overlapping-obstacles",
                                                  "nested-obstacles"}
    assert df.loc[several, "message"].str.contains("one obstacle only").all()
    man = json.loads((tmp_path / "manifest.json").read_text())
    assert man["status"] == "complete" and man["provenance"]["packages"]["numpy"]
    assert json.loads(df.loc[df["method_label"] == f"{hm.POLYLINE}[scale=2.0]", "method_params"].iloc[0]) == \
        {"scale": 2.0}
    ok = df[df["status"] == "ok"]
    assert ok["max_kappa"].notna().all() and ok["plan_time"].gt(0).all() and ok["n_timed"].ge(1).all()
    poly = df[(df["method"] == hm.POLYLINE) & ~several]
    assert (poly["status"] == "ok").all()
    # straight lines through the waypoints: length ratio 1, no deviation, start/end exact
    assert np.allclose(poly["length_ratio"], 1.0) and np.allclose(poly["max_route_deviation"], 0.0, atol=1e-9)
    # the polyline runs through the obstacle of "centred-on-route": a collision the harness sees
    row = poly[(poly["scenario"] == "centred-on-route")].iloc[0]
    assert row["collision"] and row["clearance_obstacle"] == pytest.approx(-5.0)
    # u-turn: straight lines retrace the route, the harness flags the fold
    assert poly.loc[poly["scenario"] == "u-turn", "folds"].all()
    assert df.loc[df["family"] == "single", "meta_offset_ratio"].between(0, 1).all()
    assert s.exit_code == 0


def test_raising_hanging_and_stuck_methods_recorded_and_run_completes(tmp_path):
    cfg = _cfg(methods=[hm.RAISES, hm.HANGS, hm.STUCK, hm.POLYLINE], families={"single": {"n": 2}},
               backend="process", time_limit=0.5, timing={"warmup": 1, "repeats": 2, "budget": 0.0, "grace": 0.5})
    t0 = time.perf_counter()
    s = run(cfg, tmp_path, progress=False)
    assert time.perf_counter() - t0 < 60
    df = pd.read_parquet(tmp_path / "runs.parquet").set_index("method")
    assert s.exit_code == 2 and len(df) == 8
    assert (df.loc[hm.RAISES, "status"] == "error").all()
    assert df.loc[hm.RAISES, "message"].str.contains("boom").all()
    assert (df.loc[hm.HANGS, "status"] == "timeout").all()
    assert df.loc[hm.HANGS, "message"].str.contains("0.5 s").all()
    # SIGALRM blocked: the pool kills the worker, records the row and carries on
    assert (df.loc[hm.STUCK, "status"] == "timeout").all()
    assert df.loc[hm.STUCK, "message"].str.contains("worker replaced").all()
    assert (df.loc[hm.POLYLINE, "status"] == "ok").all()


def test_setup_stuck_in_c_code_is_a_timeout_row(tmp_path):
    cfg = _cfg(methods=[hm.STUCK_SETUP, hm.POLYLINE], families={"single": {"n": 1}}, backend="process", jobs=1,
               time_limit=0.5, timing={"warmup": 0, "repeats": 1, "budget": 0.0, "grace": 0.5})
    s = run(cfg, tmp_path, progress=False)
    df = pd.read_parquet(tmp_path / "runs.parquet").set_index("method")
    assert s.exit_code == 2 and len(df) == 2
    assert df.loc[hm.STUCK_SETUP, "status"] == "timeout"
    assert "setup exceeded" in df.loc[hm.STUCK_SETUP, "message"]
    assert df.loc[hm.POLYLINE, "status"] == "ok"


def test_resume_after_a_killed_run_has_exactly_one_row_per_job(tmp_path):
    out = tmp_path / "run"
    args = ["--methods", hm.SLOW, "--import", "helpers_methods", "--family", "single", "-n", "120", "-j", "2",
            "--seed", "3", "--out", str(out), "--no-progress"]
    env = dict(os.environ, PYTHONPATH=TESTS + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.Popen([sys.executable, "-m", "benchmark.cli", "run", *args], cwd=ROOT, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while not list((out / "shards").glob("shard-*.parquet")) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert proc.poll() is None, "the run finished before it could be killed"
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the run and its workers, mid-run
        proc.wait()
    before = pd.concat([pd.read_parquet(f) for f in (out / "shards").glob("shard-*.parquet")])
    assert 0 < len(before) < 120 and not (out / "runs.parquet").exists()
    from benchmark.cli import build_parser, config_from_args
    cfg = config_from_args(build_parser().parse_args(["run", *args]))
    s = run(cfg, out, resume=True, progress=False)
    assert s.n_run == 120 - before["job_id"].nunique()
    df = pd.read_parquet(out / "runs.parquet")
    assert len(df) == 120 and df["job_id"].is_unique and set(df["job_id"]) == _expected_ids(cfg)
    # the rows written before the kill were kept, not recomputed
    kept = df.set_index("job_id").loc[before["job_id"], "finished_at"]
    assert list(kept) == list(before["finished_at"])
    assert (df["status"] == "ok").all()


def test_dask_local_cluster_gives_the_same_values_as_the_process_pool(tmp_path):
    cfg = _cfg(methods=[hm.POLYLINE, "g2cbs-paper"], families={"paper": {}, "single": {"n": 6}}, track=True,
               variants=[{"method": hm.HANGS}], time_limit=0.5)
    cfg["families"]["single"]["params"] = {"n_waypoints": [2, 3]}
    run(dict(cfg, backend="process"), tmp_path / "process", progress=False)
    run(dict(cfg, backend="dask"), tmp_path / "dask", progress=False)
    a = pd.read_parquet(tmp_path / "process" / "runs.parquet")
    b = pd.read_parquet(tmp_path / "dask" / "runs.parquet")
    assert set(a["backend"]) == {"process"} and set(b["backend"]) == {"dask"}
    assert (a["status"] == "ok").sum() > 5
    # a hang is a timeout on dask too (there the plan runs on a helper thread that is abandoned)
    assert (b.loc[b["method"] == hm.HANGS, "status"] == "timeout").sum() == 11
    pd.testing.assert_frame_equal(_comparable(a), _comparable(b))


def test_seed_rerun_reproduces_every_non_timing_column(tmp_path):
    from benchmark.cli import main
    common = ["run", "--methods", hm.POLYLINE, "g2cbs-paper", "--import", "helpers_methods", "--family", "single",
              "degenerate", "-n", "8", "--backend", "serial", "--no-progress", "--track"]
    assert main([*common, "--seed", "5", "--out", str(tmp_path / "a")]) == 0
    assert main([*common, "--seed", "5", "--out", str(tmp_path / "b")]) == 0
    assert main([*common, "--seed", "6", "--out", str(tmp_path / "c")]) == 0
    a, b, c = (pd.read_parquet(tmp_path / d / "runs.parquet") for d in "abc")
    pd.testing.assert_frame_equal(_comparable(a), _comparable(b))
    sa = a[a["family"] == "single"].sort_values(["method_label", "index"])
    sc = c[c["family"] == "single"].sort_values(["method_label", "index"])
    assert not np.allclose(sa["route_length"].to_numpy(), sc["route_length"].to_numpy())
    # tracking ran on the tracking subset only, outside the plan timing
    tracked = a[a["tracked"] & (a["status"] == "ok")]
    assert len(tracked) and tracked["track_max_cte"].notna().all() and tracked["track_time"].gt(0).all()
    assert a.loc[~a["tracked"], "track_max_cte"].isna().all()


def test_unavailable_method_gives_error_rows_not_a_crash(tmp_path, capsys):
    methods.registry.REGISTRY["test-broken"] = "no_such_module_for_uuvbench:Nope"
    try:
        cfg = _cfg(methods=["test-broken", hm.POLYLINE], families={"single": {"n": 3}, "paper": {}})
        s = run(cfg, tmp_path, progress=False)
        assert "warning: method 'test-broken' is unavailable" in capsys.readouterr().err
        df = pd.read_parquet(tmp_path / "runs.parquet")
        bad = df[df["method"] == "test-broken"]
        assert len(bad) == 3 + len(case_names()) and (bad["status"] == "error").all()
        # the rows still name their scenarios, so the tables group them with the others
        assert set(bad["scenario"]) == set(df.loc[df["method"] == hm.POLYLINE, "scenario"])
        assert bad["kappa_max"].notna().all()
        assert bad["message"].str.contains("ModuleNotFoundError").all()
        assert s.exit_code == 2
    finally:
        methods.unregister("test-broken")


def test_report_writes_tables_figures_and_degenerate_outcomes(tmp_path):
    cfg = _cfg(methods=[hm.POLYLINE, "g2cbs-paper", hm.RAISES],
               families={"paper": {}, "degenerate": {}, "single": {"n": 5}})
    run(cfg, tmp_path, progress=False)
    p = write_report(tmp_path)
    text = p.read_text()
    for section in ("## Leaderboard", "Methods by family", "Paired comparisons", "Degenerate scenarios",
                    "## Tracking", "Valid share by stratum", "Why ok paths were rejected"):
        assert section in text
    for f in ("table_leaderboard.csv", "table_methods.csv", "table_reasons.csv", "table_paired.csv",
              "table_degenerate.csv", "plan_time_box.png", "paths_overlay.png", "curvature_profiles.png",
              "length_ratio.png", "clearance.png"):
        assert (tmp_path / f).stat().st_size > 0
    deg = pd.read_csv(tmp_path / "table_degenerate.csv")
    assert list(deg["scenario"]) == degenerate_names()
    from scenarios.families import generate
    has_obstacle = [bool(sc.obstacles) for sc in generate("degenerate")]
    assert list(deg[hm.RAISES].str.startswith("error: RuntimeError: boom")) == has_obstacle
    assert deg.loc[~np.array(has_obstacle), hm.RAISES].str.startswith("ok").all()
    mt = pd.read_csv(tmp_path / "table_methods.csv")
    raises = mt[(mt["method"] == hm.RAISES) & (mt["family"] == "single")]
    assert (raises["error_pct"] == 100).all() and (raises["n_valid"] == 0).all()
    assert raises["length_ratio_median"].isna().all()
    pt = pd.read_csv(tmp_path / "table_paired.csv")
    both = pt[(pt["family"] == "single") & (pt["A"] == "g2cbs-paper") & (pt["B"] == hm.POLYLINE)]
    assert len(both) == 1
    assert both["n_both_valid"].iloc[0] + both["n_one_valid"].iloc[0] + both["n_neither"].iloc[0] == 5


def test_resume_refuses_a_different_row_config(tmp_path):
    from benchmark.harness.config import ConfigError, normalise
    from benchmark.harness.runner import run

    cfg = normalise({"methods": [hm.POLYLINE], "imports": ["helpers_methods"], "backend": "serial",
                     "families": {"single": {"n": 2}}, "track": False})
    out = tmp_path / "r"
    assert run(cfg, out, progress=False).exit_code == 0
    changed = normalise({**{k: cfg[k] for k in ("methods", "imports", "backend", "families")}, "track": True})
    with pytest.raises(ConfigError, match="track"):
        run(changed, out, resume=True, progress=False)
    assert run(cfg, out, resume=True, progress=False).exit_code == 0  # the same config resumes


def test_a_plugin_metric_group_is_a_column_of_every_row_and_decides_validity(tmp_path):
    """Adding a metric = one module that registers a group (here named in `imports`, so the worker processes
    import it too): its column in every row, its setting from [metrics], its check in `valid`."""
    import plugins_bench

    from benchmark.metrics.validity import invalid_reasons, valid_mask

    plugins_bench.register_all()
    try:
        cfg = _cfg(methods=[hm.POLYLINE, "g2cbs-paper"], families={"paper": {}, "single": {"n": 3}},
                   imports=["helpers_methods", "plugins_bench"], backend="process", metrics={"toy_max_joints": 2})
        run(cfg, tmp_path, progress=False)
        df = pd.read_parquet(tmp_path / "runs.parquet")
        man = json.loads((tmp_path / "manifest.json").read_text())
        assert man["config"]["metrics"]["toy_max_joints"] == 2 and man["config"]["metrics"]["step"] == 0.25
        ok = df["status"] == "ok"
        assert ok.sum() >= 8 and (~ok).sum() >= 1  # g2cbs-paper fails on a paper case: a row without a path
        # a path of n pieces has n - 1 joints
        assert (df.loc[ok, "toy_n_joints"] == df.loc[ok, "n_pieces"] - 1).all()
        assert df.loc[~ok, "toy_n_joints"].isna().all() and df.loc[~ok, "toy_few_joints"].isna().all()
        few = df["n_pieces"] - 1 <= 2
        assert (df.loc[ok, "toy_few_joints"] == few[ok]).all()
        # the toy check decides validity beside the shipped ones, recomputed here from the flags
        ends = ["start_pos_error", "end_pos_error", "start_heading_error", "end_heading_error"]
        shipped = ok & ~df["kappa_violation"].astype(bool) & ~df["safety_violation"].astype(bool) & \
            ~df["collision"].astype(bool) & ~df["folds"].astype(bool) & df["route_following"].astype(bool) & \
            (df[ends] <= 1e-3).all(axis=1) & (df[["max_position_gap", "max_heading_jump"]] <= 1e-6).all(axis=1) & \
            (df["singular_points"] == 0)
        assert (valid_mask(df) == (shipped & few)).all() and (df["valid"] == (shipped & few)).all()
        assert ((invalid_reasons(df).str.contains("toy")) == (ok & ~few)).all() and (ok & ~few).any()
        write_report(tmp_path, figures=False)
        mt = pd.read_csv(tmp_path / "table_methods.csv")
        groups = df[df["status"] != "skipped"].groupby(["method_label", "family", "kappa_max"])
        assert len(groups) == len(mt) >= 4
        for (label, fam, k), g in groups:
            row = mt[(mt["method"] == label) & (mt["family"] == fam) & (mt["kappa_max"] == k)]
            assert row["valid_pct"].item() == pytest.approx(100.0 * float((shipped & few)[g.index].mean()))
        assert "`toy`: `toy_few_joints` true" in (tmp_path / "summary.md").read_text()
    finally:
        plugins_bench.unregister_all()


def test_the_harness_does_not_import_the_report():
    code = ("import sys, benchmark.harness.runner, benchmark.harness.dispatch; "
            "print(sorted(m for m in sys.modules if m.startswith(('benchmark.report', 'benchmark.cli', "
            "'benchmark.speed'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT).stdout
    assert out.strip() == "[]"
