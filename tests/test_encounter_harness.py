"""Encounter families in the harness (issue 16, phase B): jobs expanded over the detection ranges, rows of the
encounter through `uuvbench run`, the report's encounter section and the `uuvbench encounter` verb.

Expectations come from outside the code under test: each row is compared with the simulation run directly on
the scenario rebuilt from the registry; the required detection range and the shares are recomputed here from
the rows by their definition; job ids against the plan jobs' own id function.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path as FsPath

import helpers_methods as hm
import pandas as pd
import pytest

from benchmark.cli import main
from benchmark.harness.config import DEFAULT_CONFIG, ConfigError, normalise
from benchmark.harness.encounter_jobs import RANGES, encounter_params, encounter_settings
from benchmark.harness.jobs import build_jobs, job_id, resolve_methods
from benchmark.report.encounter import required_table, split_rows, success_figure, success_table
from benchmark.sim.encounter import run_encounter
from benchmark.sim.encounter_cases import scaled_paper_cases
from benchmark.sim.encounter_metrics import ROW_DOC, wilson_interval
from methods import get_method
from scenarios import ScenarioError
from scenarios.families import FAMILY_KINDS, Family, family_names, generate, get_family, make_scenario

TESTS = str(FsPath(__file__).resolve().parent)
SEED = 5
METHODS = ["g2cbs", "dubins-fillet", "g2cbs-paper"]
SURVEY = {"n_lanes": 3, "lane_factor": 16.0, "spacing_factor": 8.0, "n_obstacles": 2}
#: columns that depend on the clock, the process or the dispatch, not on the computation
CLOCK = {"setup_time", "plan_time", "plan_time_min", "plan_time_warmup", "n_warmup", "n_timed", "metrics_time",
         "track_time", "host", "pid", "finished_at", "backend", "encounter_time", "encounter_cpu_time",
         "plan_time_total", "plan_time_max"}

TINY = f"""
seed = {SEED}
methods = {json.dumps(METHODS)}
jobs = 1
backend = "serial"
time_limit = 20.0
[encounter]
ranges = [60, 20]
[families.encounter]
n = 2
[families.encounter-paper]
n = 1
[families.encounter-survey]
n = 1
params = {{ n_lanes = 3, lane_factor = 16.0, spacing_factor = 8.0, n_obstacles = 2 }}
[families.single]
n = 1
"""


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """A tiny run through `uuvbench run` (three encounter families, one plan family) and its report."""
    d = tmp_path_factory.mktemp("tiny")
    (d / "tiny.toml").write_text(TINY)
    assert main(["run", "--config", str(d / "tiny.toml"), "--out", str(d / "run"), "--no-progress"]) == 0
    assert main(["report", str(d / "run")]) == 0
    return d / "run", normalise(__import__("tomllib").loads(TINY))


def _rows(run_dir) -> pd.DataFrame:
    return pd.read_parquet(FsPath(run_dir) / "runs.parquet")


# -- the Family registry -------------------------------------------------------------------------------------

def test_families_declare_their_kind():
    kinds = {f: get_family(f).kind for f in family_names()}
    assert {f for f, k in kinds.items() if k == "encounter"} == {"encounter", "encounter-survey", "encounter-paper"}
    assert set(kinds.values()) <= set(FAMILY_KINDS)
    with pytest.raises(ScenarioError, match="kind must be one of"):
        Family("bogus", 99, "x", fixed=lambda i: None, count=lambda: 0, kind="flown")


def test_encounter_paper_is_the_scaled_cases():
    fam = get_family("encounter-paper")
    assert fam.size == 5 and not fam.random
    for sc, ref in zip(generate("encounter-paper"), scaled_paper_cases(), strict=True):
        assert sc.name == ref.name and sc.kappa_max == ref.kappa_max and sc.speed == ref.speed
        assert (sc.waypoints == ref.waypoints).all()
        assert [(tuple(o.center), o.radius, o.margin) for o in sc.obstacles] == \
            [(tuple(o.center), o.radius, o.margin) for o in ref.obstacles]
        assert sc.meta["family"] == "encounter-paper" and sc.meta["case"] == ref.name.split("-x")[0]


# -- config and job expansion ---------------------------------------------------------------------------------

def test_encounter_section_defaults_checks_and_errors():
    s = normalise({})["encounter"]
    assert s["ranges"] == list(RANGES) and s["latency"] == 0.5 and s["sonar_half_angle_deg"] == pytest.approx(65.0)
    assert encounter_settings(s) == s  # idempotent: the runner normalises a normalised config again
    assert encounter_settings({"ranges": [45, 10.0, 20]})["ranges"] == [10.0, 20.0, 45.0]
    for bad, why in (({"ranges": []}, "non-empty list"), ({"ranges": [10, -5]}, "> 0"),
                     ({"ranges": [10, 10]}, "distinct"), ({"ranges": "60"}, "list"),
                     ({"latency": -1.0}, "latency"), ({"latency_mode": "sometimes"}, "latency_mode"),
                     ({"sonar_range": 40}, "unknown key"), ({"track": {"lookahed": 5}}, "lookahed"),
                     ({"ping_period": 0.07}, "whole number of control")):
        with pytest.raises(ConfigError, match=re.escape(why)):
            normalise({"encounter": bad})
    p = encounter_params(encounter_settings({"sigma": 0.5, "track": {"lookahead": 12.0}}), 33.0)
    assert p.sonar.range == 33.0 and p.sonar.sigma == 0.5 and p.track.guidance.lookahead == 12.0


def test_jobs_one_per_range_ids_stable_distinct_and_plan_ids_unchanged():
    cfg = normalise({"methods": ["g2cbs"], "seed": 3, "encounter": {"ranges": [15, 45, 90]},
                     "families": {"encounter": {"n": 2}, "single": {"n": 2}}})
    jobs = build_jobs(cfg, resolve_methods(cfg))
    enc = [j for j in jobs if j.encounter]
    plan = [j for j in jobs if not j.encounter]
    assert len(enc) == 2 * 3 and len(plan) == 2 and len({j.job_id for j in jobs}) == len(jobs)
    assert sorted(json.loads(j.encounter)["sonar_range"] for j in enc) == [15.0, 15.0, 45.0, 45.0, 90.0, 90.0]
    assert not any(j.track or j.keep_path for j in enc)
    # a plan job's id is the id function of its identity, as before encounters existed
    pj = json.dumps(get_method("g2cbs").params, sort_keys=True, separators=(",", ":"))
    assert {j.job_id for j in plan} == {job_id("g2cbs", pj, "single", 3, i, "{}", 0) for i in (0, 1)}
    again = build_jobs(cfg, resolve_methods(cfg))
    assert [j.job_id for j in again] == [j.job_id for j in jobs]
    only = normalise({**cfg, "methods": ["g2cbs", "dubins"], "encounter": {**cfg["encounter"], "methods": ["dubins"]}})
    assert {(j.method, bool(j.encounter)) for j in build_jobs(only, resolve_methods(only))} == \
        {("g2cbs", False), ("dubins", False), ("dubins", True)}
    with pytest.raises(ConfigError, match="unknown method"):
        normalise({"encounter": {"methods": ["no-such-method"]}})
    other = normalise({**cfg, "encounter": {**cfg["encounter"], "latency": 1.0}})
    changed = {j.job_id for j in build_jobs(other, resolve_methods(other)) if j.encounter}
    assert not changed & {j.job_id for j in enc}  # another setting is another job


# -- rows of a run ---------------------------------------------------------------------------------------------

def test_run_rows_columns_ids_and_values(tiny):
    run_dir, cfg = tiny
    df = _rows(run_dir)
    ids = {j.job_id for j in build_jobs(cfg, resolve_methods(cfg))}
    assert df["job_id"].is_unique and set(df["job_id"]) == ids
    plan, enc = split_rows(df)
    assert len(enc) == len(METHODS) * (2 + 1 + 1) * 2 and len(plan) == len(METHODS)
    assert set(plan["row_kind"]) == {"plan"} and plan["sonar_range"].isna().all()
    assert plan["length"].notna().any()
    expected = (set(ROW_DOC) - {"method", "scenario", "family", "n_obstacles", "kappa_max", "route_length",
                                "collision"}) | {"encounter_collision", "encounter_status", "encounter_params"}
    assert expected <= set(enc.columns)
    assert (enc.groupby(["method_label", "family", "index"])["job_id"].nunique() == 2).all()  # one id per D
    for _, r in enc.iterrows():
        assert json.loads(r["encounter_params"])["sonar_range"] == r["sonar_range"]
    # skipped: g2cbs-paper declines the survey's two obstacles, at every range, and the row says so
    sk = enc[enc["status"] == "skipped"]
    assert set(zip(sk["method"], sk["family"], strict=True)) == {("g2cbs-paper", "encounter-survey")}
    assert sorted(sk["sonar_range"]) == [20.0, 60.0] and sk["message"].str.contains("one obstacle only").all()
    # every row equals the simulation run directly on the scenario rebuilt from the registry
    for _, r in enc[enc["method"] != "g2cbs-paper"].iterrows():
        over = json.loads(r["overrides"])
        sc = make_scenario(r["family"], SEED, int(r["index"]), **over)
        direct = run_encounter(get_method(r["method"]), sc, {"sonar_range": r["sonar_range"]})
        assert r["scenario"] == sc.name and r["status"] == "ok"
        for col in ("success", "success_safety", "n_plans", "n_replans", "detect_range", "min_clearance_obstacle",
                    "extra_distance", "max_cte", "mission_time"):
            assert r[col] == direct[col], (r["scenario"], r["method"], r["sonar_range"], col)
        assert r["encounter_collision"] == direct["collision"]


def test_run_is_deterministic_twice_and_resumes(tmp_path, capsys):
    cfg = (f'seed = {SEED}\nmethods = ["g2cbs", "dubins"]\njobs = 1\nbackend = "serial"\n[encounter]\n'
           'ranges = [15, 45]\n[families.encounter]\nn = 1\n[families.encounter-paper]\nn = 1\n')
    (tmp_path / "c.toml").write_text(cfg)
    frames = []
    for k in range(2):
        assert main(["run", "--config", str(tmp_path / "c.toml"), "--out", str(tmp_path / f"r{k}"),
                     "--no-progress"]) == 0
        df = _rows(tmp_path / f"r{k}").sort_values("job_id").reset_index(drop=True)
        frames.append(df[sorted(c for c in df.columns if c not in CLOCK)])
    assert len(frames[0]) == 2 * 2 * 2
    pd.testing.assert_frame_equal(frames[0], frames[1])
    # the same ids again: a resumed run finds every encounter job done
    assert main(["run", "--config", str(tmp_path / "c.toml"), "--out", str(tmp_path / "r0"), "--resume",
                 "--no-progress"]) == 0
    assert "0 of 8 jobs run" in capsys.readouterr().out


def test_a_hanging_plan_is_a_timeout_row_and_a_raising_one_holds_course(tmp_path):
    hm.register_all()
    cfg = {"imports": ["helpers_methods"], "python_path": [TESTS], "methods": [hm.HANGS, hm.RAISES],
           "backend": "serial", "jobs": 1, "time_limit": 0.5, "seed": SEED, "encounter": {"ranges": [60]},
           "families": {"encounter": {"n": 1}}}
    from benchmark.harness.runner import run

    s = run(cfg, tmp_path, progress=False)
    df = _rows(tmp_path).set_index("method")
    assert s.exit_code == 2  # a timeout row
    hang, boom = df.loc[hm.HANGS], df.loc[hm.RAISES]
    assert hang["status"] == "timeout" and "0.5 s limit" in hang["message"] and hang["sonar_range"] == 60.0
    assert boom["status"] == "ok" and boom["first_plan_status"] == "error" and "boom" in boom["message"]
    assert boom["n_replans"] == 0 and boom["n_plans"] >= 1


def test_a_plan_held_in_native_code_is_ended_by_the_runner(tmp_path):
    """The process backend: a replan that blocks SIGALRM (held like native code) is ended by the runner at
    its limit plus grace; the encounter job's row is ``timeout`` with its encounter columns."""
    hm.register_all()
    cfg = {"imports": ["helpers_methods"], "python_path": [TESTS], "methods": [hm.STUCK], "backend": "process",
           "jobs": 1, "time_limit": 0.5, "timing": {"grace": 0.5}, "seed": SEED, "encounter": {"ranges": [60]},
           "families": {"encounter": {"n": 1}}}
    from benchmark.harness.runner import run

    run(cfg, tmp_path, progress=False)
    r = _rows(tmp_path).iloc[0]
    assert r["status"] == "timeout" and "worker replaced" in r["message"], r["message"]
    assert r["row_kind"] == "encounter" and r["sonar_range"] == 60.0


# -- the report --------------------------------------------------------------------------------------------------

def _required_by_definition(g: pd.DataFrame, column: str) -> float:
    """The shortest D with share >= 95 % there and at every longer D, over rows not skipped."""
    g = g[g["status"] != "skipped"]
    shares = {D: float(((h["status"] == "ok") & h[column].astype(bool)).mean()) if len(h) else math.nan
              for D, h in g.groupby("sonar_range")}
    req = math.inf
    for D in sorted(shares, reverse=True):
        if not shares[D] >= 0.95:
            break
        req = D
    return req


def test_report_section_leads_with_the_required_range(tiny):
    run_dir, _ = tiny
    text = (run_dir / "summary.md").read_text()
    sec = text[text.index("## Encounter: required detection range"):]
    table = [ln for ln in sec.splitlines() if ln.startswith("| ")]
    assert table[0].startswith("| family | method | class | n | skipped | required D")
    _, enc = split_rows(_rows(run_dir))
    cells = {(c[0], c[1]): c for c in ([x.strip() for x in ln.strip("|").split("|")] for ln in table[1:])
             if c[0] in set(enc["family"]) and len(c) == 7}
    assert len(cells) == enc.groupby(["family", "method_label"]).ngroups
    for (fam, label), g in enc.groupby(["family", "method_label"]):
        c = cells[(fam, label)]
        for column, cell in (("success", c[5]), ("success_safety", c[6])):
            req = _required_by_definition(g, column)
            at = g["sonar_range"].max() if math.isinf(req) else req
            h = g[(g["sonar_range"] == at) & (g["status"] != "skipped")]
            k = int(((h["status"] == "ok") & h[column].astype(bool)).sum())
            head = f"> {at:g} m" if math.isinf(req) else f"{req:g} m"
            assert cell.startswith(f"{head}: {k}/{len(h)} " if len(h) else f"{head}: – (0 rows)"), (fam, label, cell)
        assert int(c[3]) == len(g[g["status"] != "skipped"]) // 2 and int(c[4]) == (g["status"] == "skipped").sum() // 2
    assert c[2] in ("G1", "G2")
    # the plan tables leave the encounter rows out; the encounter tables and figures are there
    assert set(pd.read_csv(run_dir / "table_methods.csv")["family"]) == {"single"}
    assert set(pd.read_csv(run_dir / "table_encounter_required.csv")["family"]) == set(enc["family"])
    for f in ("encounter_success.png", "encounter_case_paper-I.png"):
        assert (run_dir / f).stat().st_size > 10_000 and f"]({f})" in sec


def test_success_table_intervals_and_skips():
    rows = []
    for D, wins in ((10.0, [1, 0, 0, 0]), (30.0, [1, 1, 1, 0]), (60.0, [1, 1, 1, 1])):
        for i, w in enumerate(wins):
            rows.append({"family": "f", "method_label": "m", "sonar_range": D, "status": "ok", "success": bool(w),
                         "success_safety": False, "index": i})
        rows.append({"family": "f", "method_label": "m", "sonar_range": D, "status": "skipped", "success": False,
                     "success_safety": False, "index": 9})
    rows.append({"family": "f", "method_label": "m", "sonar_range": 30.0, "status": "error", "success": None,
                 "success_safety": None, "index": 8})
    st = success_table(pd.DataFrame(rows))
    by = st.set_index("sonar_range")
    assert list(by["n"]) == [4, 5, 4] and list(by["skipped"]) == [1, 1, 1]  # the error row counts, as a failure
    assert list(by["successes"]) == [1, 3, 4]
    # Wilson 95 % for 4/4: (n / (n + z^2), 1) with z = 1.95996...
    z2 = 1.959963984540054 ** 2
    assert by.loc[60.0, "low"] == pytest.approx(4 / (4 + z2), abs=1e-12) and by.loc[60.0, "high"] == 1.0
    rq = required_table(st).iloc[0]
    assert rq["required"] == 60.0 and rq["at_successes"] == 4 and math.isinf(rq["safety_required"])


def test_wilson_interval_holds_the_share_exactly_at_the_ends():
    for n in range(1, 301):
        assert wilson_interval(0, n)[0] == 0.0 and wilson_interval(n, n)[1] == 1.0
        for k in range(0, n + 1, max(1, n // 7)):
            lo, hi = wilson_interval(k, n)
            assert lo <= k / n <= hi


def test_success_figure_with_every_share_and_empty_groups(tmp_path):
    """k = 0 and k = n for many n (the ends of Wilson's interval), and a method with no rows (all skipped)."""
    rows = []
    for n in range(1, 31):
        for D, k in ((20.0, 0), (40.0, n)):
            lo, hi = wilson_interval(k, n)
            rows.append({"family": "f", "method": f"m{n:02d}", "sonar_range": D, "n": n, "skipped": 0,
                         "successes": k, "share": k / n, "low": lo, "high": hi, "safety_successes": k,
                         "safety_share": k / n, "safety_low": lo, "safety_high": hi})
    rows.append({"family": "f", "method": "none", "sonar_range": 20.0, "n": 0, "skipped": 3, "successes": 0,
                 "share": math.nan, "low": 0.0, "high": 1.0, "safety_successes": 0, "safety_share": math.nan,
                 "safety_low": 0.0, "safety_high": 1.0})
    assert success_figure(pd.DataFrame(rows), ["f"], tmp_path) == "encounter_success.png"
    assert (tmp_path / "encounter_success.png").stat().st_size > 10_000


# -- the CLI verb ------------------------------------------------------------------------------------------------

def test_encounter_verb_prints_the_row_and_draws(tmp_path, capsys):
    out = tmp_path / "e.png"
    assert main(["encounter", "paper-I", "--method", "g2cbs", "--range", "40", "--plot", str(out)]) == 0
    text = capsys.readouterr().out
    sc = [s for s in scaled_paper_cases() if s.meta.get("scaled_by") and s.name.startswith("paper-I-")][0]
    row = run_encounter("g2cbs", sc, {"sonar_range": 40.0})
    assert f"encounter of {sc.name} by g2cbs, D = 40 m" in text
    assert f"detected: yes, at {row['detect_range']:.1f} m" in text
    assert f"success: {'yes' if row['success'] else 'no'} (least clearance to the obstacle " \
           f"{row['min_clearance_obstacle']:.2f} m)" in text
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # a random family's scenario by FAMILY:INDEX under the run configs' seed
    assert main(["encounter", "encounter:1", "--method", "dubins-fillet", "--range", "30"]) == 0
    name = make_scenario("encounter", DEFAULT_CONFIG["seed"], 1).name
    assert f"encounter of {name} by dubins-fillet, D = 30 m" in capsys.readouterr().out
    for bad in (["encounter", "no-such-case"], ["encounter", "paper-I", "--range", "-3"],
                ["encounter", "paper-I", "--method", "no-such-method"], ["encounter", "paper-I", "--latency", "-1"]):
        assert main(bad) == 1
        err = capsys.readouterr().err
        assert "Traceback" not in err and "uuvbench:" in err
