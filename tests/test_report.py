"""The report reads the run and only the run, writes the same tables every time, and its shares are the
shares of rows that pass every check (recomputed here from the row's columns, independently of the
registry); the worker records the first plan of a scenario (issue 13)."""

from __future__ import annotations

import helpers_methods as hm
import numpy as np
import pandas as pd
import pytest

import methods
from benchmark.harness.runner import run
from benchmark.report import TABLES, write_report
from benchmark.report.stats import shorter_than_reference, wilson

TESTS = str(__import__("pathlib").Path(__file__).resolve().parent)


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    hm.register_all()
    out = tmp_path_factory.mktemp("run")
    cfg = {"methods": ["g2cbs", "dubins", "g2cbs-paper", hm.POLYLINE, hm.LANE_SKIPPER], "imports": ["helpers_methods"],
           "python_path": [TESTS], "backend": "serial", "track": True, "tracking": {"first": 1},
           "families": {"paper": {}, "single": {"n": 4}, "lawnmower": {"n": 2}, "multi": {"n": 1}},
           "timing": {"warmup": 0, "repeats": 1, "budget": 0.0}}
    run(cfg, out, progress=False)
    yield out
    hm.unregister_all()


def _independent_valid(df: pd.DataFrame) -> pd.Series:
    """The validity rule written out from the issue and CONTRACTS.md, column by column."""
    def false(c):
        return df[c].map(lambda v: v is not None and v == v and not bool(v))

    def at_most(c, lim):
        return pd.to_numeric(df[c], errors="coerce") <= lim

    return ((df["status"] == "ok") & false("kappa_violation") & false("safety_violation") & false("collision")
            & false("folds") & at_most("max_position_gap", 1e-6) & at_most("max_heading_jump", 1e-6)
            & at_most("singular_points", 0) & df["route_following"].map(lambda v: v is True or v == 1)
            & at_most("start_pos_error", 1e-3) & at_most("end_pos_error", 1e-3)
            & at_most("start_heading_error", 1e-3) & at_most("end_heading_error", 1e-3))


def test_every_methods_valid_share_is_the_share_of_rows_passing_every_check(small_run):
    df = pd.read_parquet(small_run / "runs.parquet")
    mine = _independent_valid(df)
    assert (df["valid"].astype(bool) == mine).all()
    # the run has valid rows and rows rejected for several different reasons
    assert mine.sum() >= 10 and {"corner", "route", "fold"} <= set(",".join(df["invalid_reason"]).split(","))
    write_report(small_run, figures=False, html=False)
    lb = pd.read_csv(small_run / "table_leaderboard.csv")
    mt = pd.read_csv(small_run / "table_methods.csv")
    att = df[df["status"] != "skipped"]
    for (label, fam), g in att.groupby(["method_label", "family"]):
        row = lb[(lb["method"] == label) & (lb["family"] == fam) & (lb["kappa_max"] == "all")]
        k, n = int(mine[g.index].sum()), len(g)
        assert row["n"].item() == n and row["n_valid"].item() == k
        assert row["valid_pct"].item() == pytest.approx(100.0 * k / n)
        assert (row["valid_lo"].item(), row["valid_hi"].item()) == pytest.approx(tuple(100 * x for x in wilson(k, n)))
        # lengths over valid rows only
        v = g[mine[g.index]]
        if len(v):
            best = df[mine].groupby(["family", "index", "replicate"])["length"].min()
            ex = v["length"].to_numpy() - best.loc[list(zip(v["family"], v["index"], v["replicate"],
                                                            strict=True))].to_numpy()
            assert row["excess_best_median"].item() == pytest.approx(float(np.median(ex)), abs=1e-12)
    for (label, fam, kap), g in att.groupby(["method_label", "family", "kappa_max"]):
        row = mt[(mt["method"] == label) & (mt["family"] == fam) & (mt["kappa_max"] == kap)]
        assert row["valid_pct"].item() == pytest.approx(100.0 * float(mine[g.index].mean()))
    # skipped rows are in no share and counted apart
    sk = df[df["status"] == "skipped"]
    assert len(sk) and not sk["valid"].any()
    multi = lb[(lb["family"] == "multi") & (lb["method"] == "g2cbs-paper")]
    assert multi.empty or multi["n"].item() == 0


def test_the_report_reads_only_the_run_and_writes_identical_tables(small_run, monkeypatch):
    def no_planning(*a, **k):
        raise AssertionError("the report must not plan")

    monkeypatch.setattr(methods.Method, "plan", no_planning)
    monkeypatch.setattr(methods, "get_method", no_planning)
    p = write_report(small_run, figures=True)  # with the HTML pages: they read the stored paths too
    text = p.read_text()
    assert (small_run / "summary.html").stat().st_size > 10_000
    first = {t: (small_run / f"table_{t}.csv").read_bytes() for t in TABLES}
    write_report(small_run, figures=False, html=False)  # the figures are drawn once: rendering is the slow part
    summary = p.read_text()
    write_report(small_run, figures=False, html=False)
    assert {t: (small_run / f"table_{t}.csv").read_bytes() for t in TABLES} == first
    assert p.read_text() == summary
    assert text.index("## Leaderboard") < text.index("## Methods by family")
    assert "Route fidelity:" in text and "0.5089" in text and "largest safety radius" in text
    for f in ("paths_overlay.png", "clearance.png", "valid_by_stratum.png", "time_vs_excess.png",
              "tracking-paper-I.png"):
        assert (small_run / f).stat().st_size > 5000, f
    assert "### Paths beyond the vehicle" in text


def test_the_first_plan_of_a_scenario_is_recorded_beside_the_repeated_median(tmp_path):
    hm.register_all()
    try:
        cfg = {"methods": [hm.FIRST_SLOW], "imports": ["helpers_methods"], "python_path": [TESTS],
               "backend": "serial", "families": {"single": {"n": 3}}, "track": False,
               "timing": {"warmup": 1, "repeats": 3, "budget": 1.0}}
        run(cfg, tmp_path, progress=False)
        df = pd.read_parquet(tmp_path / "runs.parquet")
        # the method sleeps 50 ms on a scenario it has not seen: the first call of every job, warm-up or not
        assert (df["plan_time_first"] >= 0.05).all() and (df["plan_time"] < 0.02).all()
        assert (df["n_warmup"] == 1).all() and (df["plan_time_first"] == df["plan_time_warmup"]).all()
        # new scenarios (another seed: in a serial run the method instance of this process has seen the others)
        run(dict(cfg, seed=99, timing={"warmup": 0, "repeats": 3, "budget": 1.0}), tmp_path / "cold",
            progress=False)
        cold = pd.read_parquet(tmp_path / "cold" / "runs.parquet")
        assert (cold["plan_time_first"] >= 0.05).all() and cold["plan_time_warmup"].isna().all()
    finally:
        hm.unregister_all()


def test_valid_paths_shorter_than_the_reference_are_counted():
    df = pd.DataFrame({"status": ["ok", "ok", "ok", "ok", "infeasible"], "valid": [True, True, False, True, False],
                       "length": [10.0, 9.0, 1.0, 5.0, np.nan], "length_ref": [10.0, 9.5, 9.0, np.inf, 3.0]})
    n, bad = shorter_than_reference(df)
    assert n == 2 and list(bad.index) == [1]
