"""The physical reference in the harness's rows (issue 14): columns on every attempted row, computed once per
scenario per worker process (cached by the scenario's identity), the witness path in the path store, and the
report's check that no valid path is shorter than the reference."""

from __future__ import annotations

import math

import helpers_methods as hm
import numpy as np
import pandas as pd
import pytest

import benchmark.reference as reference_module
from benchmark import load_paths
from benchmark.harness import worker
from benchmark.harness.runner import run
from benchmark.reference import REFERENCE_COLUMNS
from benchmark.report import write_report
from scenarios.families import make_scenario

TESTS = str(__import__("pathlib").Path(__file__).resolve().parent)


@pytest.fixture(autouse=True)
def _registered():
    hm.register_all()
    yield
    hm.unregister_all()


def test_reference_columns_once_per_scenario_and_the_witness_stored(tmp_path, monkeypatch):
    calls = []
    real = reference_module.reference

    def counting(sc, corridor=None):
        calls.append((sc.name, sc.kappa_max, corridor))
        return real(sc, corridor)

    monkeypatch.setattr(reference_module, "reference", counting)
    worker._REFERENCES.clear()
    cfg = {"methods": ["g2cbs", "dubins", "g2cbs-paper"], "backend": "serial", "track": False,
           "families": {"leg": {"n": 4}, "multi": {"n": 1}}, "timing": {"warmup": 0, "repeats": 1, "budget": 0.0}}
    run(cfg, tmp_path, progress=False)
    df = pd.read_parquet(tmp_path / "runs.parquet")
    # one reference per scenario although three methods ran on each (g2cbs-paper skips multi: still a row)
    assert len(calls) == 5 and len(set(calls)) == 5
    assert set(REFERENCE_COLUMNS) <= set(df.columns) and (df["reference_error"] == "").all()
    for _, g in df.groupby(["family", "index"]):
        assert g["length_ref"].nunique() == 1 and g["reference_kind"].nunique() == 1
    ok = df[df["status"] == "ok"]
    assert np.allclose(ok["length_excess"], ok["length"] - ok["length_ref"])
    assert (df.loc[df["status"] != "ok", "length_excess"].isna()).all()
    fi = df["false_infeasible"].astype(bool)
    assert (fi == (df["reference_feasible"].astype(bool) & df["status"].isin(["infeasible", "failed"]))).all()
    # the witness beside each ok path with a feasible reference, in the path store
    refs = load_paths(tmp_path, role="reference")
    with_witness = ok[ok["reference_feasible"].astype(bool)]
    assert set(refs) == set(with_witness["job_id"]) and len(refs) > 0
    for jid, p in refs.items():
        r = df.set_index("job_id").loc[jid]
        sc = make_scenario(r["family"], int(r["seed"]), int(r["index"]))
        assert p.clearance(sc.obstacles) >= 0.01 - 1e-9  # the witness keeps 1 cm
    # valid paths are never shorter than the reference, and the report says so
    valid = df[df["valid"].astype(bool) & np.isfinite(df["length_ref"])]
    assert len(valid) and (valid["length"] >= valid["length_ref"] - 1e-6).all()
    write_report(tmp_path, figures=True, html=False)
    text = (tmp_path / "summary.md").read_text()
    assert f"0 of the {len(valid)} valid paths with a finite reference are shorter" in text
    lb = pd.read_csv(tmp_path / "table_leaderboard.csv")
    assert {"excess_ref_median", "excess_ref_p90", "false_infeasible"} <= set(lb.columns)
    for f in ("length_excess_ecdf.png", "worst_excess.png"):
        assert (tmp_path / f).stat().st_size > 5000


def test_the_cache_key_is_the_scenarios_identity_not_the_object(monkeypatch):
    calls = []
    monkeypatch.setattr(reference_module, "reference", lambda sc, corridor=None: calls.append(sc.name) or
                        reference_module.Reference(1.0, "bound", 1.0, False, None))
    worker._REFERENCES.clear()
    from benchmark.harness.jobs import Job
    settings = worker.WorkerSettings()
    a = Job("a", "g2cbs", "g2cbs", "{}", "single", 1, 0)
    b = Job("b", "dubins", "dubins", "{}", "single", 1, 0)                      # same scenario, another method
    c = Job("c", "g2cbs", "g2cbs", "{}", "single", 1, 0, overrides_json='{"kappa_set":[2.0]}')
    for job in (a, b, c, a):
        import json
        sc = make_scenario(job.family, job.seed, job.index, **json.loads(job.overrides_json))
        worker._reference(job, settings, sc)
    assert len(calls) == 2


def test_the_cli_fails_the_report_when_a_valid_path_is_shorter_than_the_reference(tmp_path, capsys):
    from benchmark.cli import main

    cfg_rows = pd.DataFrame({"job_id": ["a", "b"], "method": ["m", "m"], "method_label": ["m", "m"],
                             "family": ["single", "single"], "index": [0, 1], "replicate": [0, 0],
                             "seed": [1, 1], "overrides": ["{}", "{}"], "scenario": ["s0", "s1"],
                             "kappa_max": [0.5, 0.5], "status": ["ok", "ok"], "valid": [True, True],
                             "length": [10.0, 9.0], "length_ref": [10.0, 9.5], "length_excess": [0.0, -0.5],
                             "plan_time": [1e-3, 1e-3], "plan_time_first": [1e-3, 1e-3],
                             "clearance_safety": [1.0, 1.0], "continuity": ["G2", "G2"], "message": ["", ""],
                             "length_ratio": [1.0, 1.0], "invalid_reason": ["", ""]})
    cfg_rows.to_parquet(tmp_path / "runs.parquet")
    assert main(["report", str(tmp_path), "--no-figures"]) == 1
    out = capsys.readouterr()
    assert "1 of 2 valid paths are shorter than the physical reference" in out.out
    assert math.isfinite(cfg_rows["length_ref"].iloc[0])
