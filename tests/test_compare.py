"""``uuvbench compare``: two synthetic runs whose differences are known give those differences, verdicts and
gate failures; no common job or a bad threshold is a clear error."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from benchmark.cli import main
from benchmark.report.compare import ALL, CompareError, Thresholds, compare_frames, write_compare
from benchmark.report.intervals import wilson

N = 60  # scenarios per family


def _run(seed: int = 0) -> pd.DataFrame:
    """A synthetic run: methods m1, m2 on families f1, f2, every row ok and valid, lengths 100 + index/10 m,
    clearance 1 m, plan times around 10 ms (multiplicative noise, seeded)."""
    rng = np.random.default_rng(seed)
    rows = []
    for m in ("m1", "m2"):
        for f in ("f1", "f2"):
            for i in range(N):
                rows.append({"job_id": f"{m}-{f}-{i}", "method": m, "method_label": m, "family": f, "index": i,
                             "replicate": 0, "scenario": f"{f}-{i:05d}", "scenario_seed": 1000 * (f == "f2") + i,
                             "kappa_max": 0.5, "status": "ok", "message": "", "length": 100.0 + i / 10,
                             "clearance_safety": 1.0, "kappa_violation": False, "safety_violation": False,
                             "collision": False, "folds": False, "plan_time": 0.010 * float(rng.lognormal(0, 0.05))})
    return pd.DataFrame(rows)


def _cell(res, method, family):
    t = res.table
    return t[(t["method"] == method) & (t["family"] == family)].iloc[0]


@pytest.fixture(scope="module")
def runs():
    a = _run(0)
    b = _run(1)  # other timing noise, same scenarios and paths
    sel = (b["method"] == "m1") & (b["family"] == "f1")
    b.loc[sel & (b["index"] < 20), "kappa_violation"] = True        # 20 of 60 paths become invalid
    sel = (b["method"] == "m2") & (b["family"] == "f2")
    b.loc[sel, "plan_time"] *= 1.5                                    # 50 % slower
    sel = (b["method"] == "m2") & (b["family"] == "f1")
    b.loc[sel, "length"] -= 0.5                                       # 0.5 m shorter
    b.loc[sel, "clearance_safety"] += 0.25                            # and 0.25 m more room
    return a, b


def test_known_differences_give_their_values_and_verdicts(runs):
    a, b = runs
    res = compare_frames(a, b)
    assert res.n_pairs == 4 * N and res.n_only_a == res.n_only_b == 0
    c = _cell(res, "m1", "f1")
    assert c["n"] == N and c["valid_a"] == 100.0 and c["valid_b"] == pytest.approx(100 * 40 / 60)
    wb = wilson(40, 60)
    assert (c["valid_b_low"], c["valid_b_high"]) == pytest.approx((100 * wb.low, 100 * wb.high))
    assert c["valid_change"] == pytest.approx(-100 * 20 / 60) and c["valid_change_high"] < 0
    assert c["valid_verdict"] == "worse" and c["n_valid_both"] == 40
    s = _cell(res, "m2", "f1")
    assert s["valid_verdict"] == "same" and s["length_change"] == pytest.approx(-0.5)
    assert s["length_change_low"] == pytest.approx(-0.5) and s["length_verdict"] == "better"
    assert s["clearance_change"] == pytest.approx(0.25) and s["clearance_verdict"] == "better"
    # excess over the best valid path of the scenario in either run: B's path is the best, A's 0.5 m longer
    assert s["excess_a"] == pytest.approx(0.5) and s["excess_b"] == pytest.approx(0.0)
    t = _cell(res, "m2", "f2")
    assert t["time_ratio"] == pytest.approx(1.5, rel=0.05) and t["time_ratio_low"] > 1.2
    assert t["time_verdict"] == "worse" and t["length_verdict"] == "same"
    u = _cell(res, "m1", "f2")  # untouched: same everywhere, timing noise inside the band
    assert (u["valid_verdict"], u["length_verdict"], u["clearance_verdict"], u["time_verdict"]) == ("same",) * 4
    assert u["valid_change"] == 0 and u["length_change"] == 0
    pooled = _cell(res, "m1", ALL)
    assert pooled["n"] == 2 * N and pooled["valid_change"] == pytest.approx(-100 * 20 / 120)


def test_the_gate_names_the_crossed_thresholds(runs):
    a, b = runs
    res = compare_frames(a, b)
    assert len([f for f in res.failures if "valid % down" in f]) == 2  # m1 on f1 and m1 pooled
    assert any(f.startswith("m1 on f1: valid % down 33.3 points") for f in res.failures)
    assert any(f.startswith("m2 on f2: plan time up x1.5") for f in res.failures)
    assert not any(f.startswith(("m2 on f1", "m1 on f2")) for f in res.failures)
    # looser thresholds: the drop of 33 points is inside 40 allowed, 1.5x inside 60 %
    loose = compare_frames(a, b, Thresholds(valid_drop=40, time_increase=0.6))
    assert loose.failures == []
    # the same run against itself passes, every verdict "same"
    self_ = compare_frames(a, a)
    assert self_.failures == [] and set(self_.table["valid_verdict"]) == {"same"}
    assert set(self_.table["time_verdict"]) == {"same"} and (self_.table["time_ratio"] == 1).all()


def test_only_common_same_scenario_jobs_are_paired(runs):
    a, b = runs
    b2 = b[b["index"] < 50].copy()
    b2.loc[(b2["family"] == "f2") & (b2["index"] == 3), "scenario_seed"] = 999999  # another scenario
    b2.loc[b2["family"] == "f1", "status"] = np.where(b2.loc[b2["family"] == "f1", "index"] == 0, "skipped", "ok")
    res = compare_frames(a, b2)
    assert any("different scenario" in n for n in res.notes)
    assert _cell(res, "m1", "f2")["n"] == 49 and _cell(res, "m1", "f1")["n"] == 49
    with pytest.raises(CompareError, match="no job in common"):
        compare_frames(a, b.assign(family=b["family"] + "-other"))
    with pytest.raises(CompareError, match="valid_drop"):
        Thresholds(valid_drop=-1)
    with pytest.raises(CompareError, match="resamples"):
        Thresholds(resamples=5)


def test_a_validity_column_in_one_run_only_is_named(runs):
    a, b = runs
    res = compare_frames(a.drop(columns=["folds"]), b)
    assert any("only B has ['folds']" in n for n in res.notes)


def test_cli_writes_compare_md_and_html_and_exits_3_on_a_failed_gate(runs, tmp_path, capsys):
    a, b = runs
    for name, d in (("a", a), ("b", b)):
        (tmp_path / name).mkdir()
        d.to_parquet(tmp_path / name / "runs.parquet", index=False)
        (tmp_path / name / "manifest.json").write_text(json.dumps({"seed": 0, "provenance": {"git_sha": name * 12}}))
    assert main(["compare", str(tmp_path / "a"), str(tmp_path / "b")]) == 3
    out, err = capsys.readouterr()
    assert "gate FAILED" in out and "m1 on f1: valid % down" in err
    md = (tmp_path / "b" / "compare.md").read_text()
    assert "**Gate: failed**" in md and "aaaaaaaaaa" in md and "bbbbbbbbbb" in md
    line = next(x for x in md.splitlines() if x.startswith("| m1 | f1 |"))
    assert "| worse |" in line and "66.7" in line
    html = (tmp_path / "b" / "compare.html").read_text()
    assert "verdict-worse" in html and "Gate: failed" in html
    assert main(["compare", str(tmp_path / "a"), str(tmp_path / "a"), "--out", str(tmp_path / "same")]) == 0
    assert "Gate: passed" in (tmp_path / "same" / "compare.md").read_text()
    assert main(["compare", str(tmp_path / "a"), str(tmp_path / "b"), "--valid-drop", "40", "--time-increase", "0.6",
                 "--out", str(tmp_path / "loose")]) == 0
    assert main(["compare", str(tmp_path / "a"), str(tmp_path / "b"), "--valid-drop", "nan"]) == 1
    assert "valid_drop" in capsys.readouterr().err


def test_write_compare_returns_the_files(runs, tmp_path):
    a, b = runs
    for name, d in (("a", a), ("b", b)):
        (tmp_path / name).mkdir()
        d.to_parquet(tmp_path / name / "runs.parquet", index=False)
    res, files = write_compare(tmp_path / "a", tmp_path / "b", tmp_path / "out")
    assert [f.name for f in files] == ["compare.md", "compare.html"] and all(f.stat().st_size for f in files)
    assert not math.isnan(_cell(res, "m2", "f2")["time_a_ms"])
