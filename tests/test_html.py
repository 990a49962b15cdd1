"""summary.html and the scenario pages: the data they carry equals the run's tables and geometry, every link
resolves, the declared sample is what the docstring says, and `uuvbench show` makes any other page."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path as FsPath

import helpers_methods as hm
import numpy as np
import pandas as pd
import pytest

from benchmark.cli import main
from benchmark.harness.runner import run
from benchmark.metrics.validity import valid_mask
from benchmark.report import palette, write_report
from benchmark.report.htmlkit import page
from benchmark.report.scenario_page import worst_rows
from methods import get_method
from scenarios import case_names, load_case

TESTS = str(FsPath(__file__).resolve().parent)
METHODS = [hm.POLYLINE, "g2cbs-paper", "g2cbs"]


def page_data(path: FsPath) -> dict:
    text = path.read_text(encoding="utf-8")
    m = re.search(r'<script type="application/json" id="ub-data">(.*?)</script>', text, re.S)
    assert m, f"{path} carries no data"
    return json.loads(m.group(1))


def table(data: dict, table_id: str) -> tuple[list[str], list[dict]]:
    """(column labels, rows as {label: value}) of a table spec."""
    t = next(t for t in data["tables"] if t["id"] == table_id)
    labels = [c["label"] for c in t["columns"]]
    return labels, [{c["label"]: r[c["key"]] for c in t["columns"]} | {"_row": r, "_cols": t["columns"]}
                    for r in t["rows"]]


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    hm.register_all()
    out = tmp_path_factory.mktemp("html") / "run"
    cfg = {"imports": ["helpers_methods"], "python_path": [TESTS], "methods": METHODS, "backend": "serial",
           "families": {"paper": {}, "single": {"n": 4}, "degenerate": {}},
           "timing": {"warmup": 0, "repeats": 1, "budget": 0.0}, "paths": {"first": 2, "all_of": ["paper"]}}
    run(cfg, out, progress=False)
    write_report(out)
    yield out, pd.read_parquet(out / "runs.parquet")
    hm.unregister_all()


def test_summary_tables_carry_the_csv_values_and_every_row(report):
    out, df = report
    data = page_data(out / "summary.html")
    assert (out / "plotly.min.js").stat().st_size > 1_000_000  # plotly's offline bundle, shared by the pages
    _, rows = table(data, "t-methods")
    csv = pd.read_csv(out / "table_methods.csv")
    assert len(rows) == len(csv)
    for r, (_, c) in zip(rows, csv.iterrows(), strict=True):
        assert (r["method"], r["family"]) == (c["method"], c["family"])
        assert r["valid"] == pytest.approx(c["valid_pct"], rel=1e-6)
        assert (r["plan median"] is None and math.isnan(c["plan_time_median"])) or \
            r["plan median"] == pytest.approx(1e3 * c["plan_time_median"], rel=1e-6)
    _, every = table(data, "t-rows")
    assert len(every) == len(df)
    mask = valid_mask(df)
    got = {(r["scenario"], r["method"]): r["valid"] for r in every}
    assert got == {(s, m): "yes" if v else "–" if st == "skipped" else "no"  # skipped: in no share
                   for s, m, v, st in zip(df["scenario"], df["method_label"], mask, df["status"], strict=True)}
    assert "–" in got.values()  # the polyline method declines scenarios with several obstacles


def test_every_link_resolves_and_the_sample_is_declared(report):
    out, df = report
    data = page_data(out / "summary.html")
    links = set()
    for t in data["tables"]:
        for c in t["columns"]:
            if "link" in c:
                links |= {r[c["link"]] for r in t["rows"] if r[c["link"]]}
    assert links and all((out / u).is_file() for u in links)
    _, pages = table(data, "t-pages")
    names = {r["scenario"] for r in pages}
    assert set(case_names()) <= names  # every paper case
    for (label, fam), (f, i) in worst_rows(df).items():  # each method's worst on each family
        scen = df.loc[(df["family"] == f) & (df["index"] == i), "scenario"].iloc[0]
        assert scen in names and any(f"worst of {label} on {fam}" in r["in the sample as"] for r in pages)
    # group rows link to their worst row
    _, rows = table(data, "t-methods")
    assert all(r["worst row"] for r in rows)
    # figure points of scenarios with a page carry its URL; the others carry the scenario name for the hint
    trade = next(f for f in data["figures"] if f["id"] == "fig-tradeoff")
    cds = [cd for tr in trade["data"] for cd in tr["customdata"]]
    assert any(cd[0] for cd in cds) and all((out / cd[0]).is_file() for cd in cds if cd[0])
    assert data["show_prefix"] == f"uuvbench show {out} "


def test_scenario_page_geometry_equals_the_scenario_and_an_independent_replan(report):
    out, df = report
    data = page_data(out / "scenarios" / "paper-I.html")
    sc = load_case("paper-I")
    traces = {t["name"]: t for t in next(f for f in data["figures"] if f["id"] == "fig-scene")["data"]}
    np.testing.assert_allclose(traces["route"]["x"], sc.waypoints[:, 0], atol=1e-4)
    np.testing.assert_allclose(traces["route"]["y"], sc.waypoints[:, 1], atol=1e-4)
    o = sc.obstacles[0]
    for name, r in (("obstacle 0", o.radius), ("safety circle 0", o.safety_radius)):
        d = np.hypot(np.array(traces[name]["x"]) - o.center[0], np.array(traces[name]["y"]) - o.center[1])
        assert np.max(np.abs(d - r)) < 2e-4
    path = get_method("g2cbs").plan(sc).path
    kappa_traces = next(f for f in data["figures"] if f["id"] == "fig-kappa")["data"]
    kap = {t["name"]: t for t in kappa_traces}
    s = np.array(kap["g2cbs"]["x"])
    pts = path.point_at(s)
    np.testing.assert_allclose(traces["g2cbs"]["x"], pts[:, 0], atol=2e-3)
    np.testing.assert_allclose(traces["g2cbs"]["y"], pts[:, 1], atol=2e-3)
    k = np.array(kap["g2cbs"]["y"])
    assert np.max(np.abs(k)) <= path.max_curvature() * (1 + 1e-6) and np.max(np.abs(k)) >= 0.9 * path.max_curvature()
    assert sorted(tuple(t["y"]) for t in kappa_traces if t["name"] == "±κmax") == [(-sc.kappa_max,) * 2,
                                                                                   (sc.kappa_max,) * 2]
    for label in METHODS:
        if label in traces:
            assert traces[label]["line"]["color"] == palette.colour(label)
    _, metrics = table(data, "metrics")
    row = df[(df["scenario"] == "paper-I") & (df["method_label"] == "g2cbs")].iloc[0]
    length = next(r for r in metrics if r["metric"] == "length")["g2cbs"]
    assert float(length) == pytest.approx(row["length"], rel=1e-3)


def test_show_writes_any_page_and_the_next_report_links_it(report, capsys):
    out, df = report
    pages = {p.stem for p in (out / "scenarios").glob("*.html")}
    other = next(s for s in df["scenario"].unique() if s not in pages)
    assert main(["show", str(out), other]) == 0
    assert (out / "scenarios" / f"{other}.html").is_file()
    write_report(out, figures=False)
    _, rows = table(page_data(out / "summary.html"), "t-pages")
    assert any(r["scenario"] == other and "uuvbench show" in r["in the sample as"] for r in rows)
    capsys.readouterr()
    assert main(["show", str(out), "no-such-scenario"]) == 1
    assert "has no scenario 'no-such-scenario'" in capsys.readouterr().err


def _rows(spec):
    """A synthetic run: (method, family, index, status, valid flag, length)."""
    return pd.DataFrame([{"method_label": m, "family": f, "index": i, "replicate": 0, "status": st,
                          "kappa_violation": not ok, "length": L, "scenario": f"{f}-{i}"}
                         for m, f, i, st, ok, L in spec])


def test_worst_row_rule():
    df = _rows([("a", "F", 0, "ok", True, 10.0), ("a", "F", 1, "ok", False, 5.0), ("a", "F", 2, "failed", True, None),
                ("b", "F", 0, "ok", True, 12.0), ("b", "F", 1, "failed", True, None), ("b", "F", 2, "infeasible",
                                                                                       True, None),
                ("c", "F", 0, "ok", True, 11.0), ("c", "F", 1, "ok", True, 9.0), ("c", "F", 2, "skipped", True, None)])
    # best valid lengths: F-0 10 (a), F-1 9 (c); c's excesses: 1 on F-0, 0 on F-1
    assert worst_rows(df) == {("a", "F"): ("F", 1),   # the ok path the harness rejects
                              ("b", "F"): ("F", 1),   # no invalid ok path: the first row that is not ok
                              ("c", "F"): ("F", 0)}   # all valid: the largest length excess


def test_palette_is_fixed_for_shipped_methods_and_stable_for_others():
    fixed = [palette.colour(m) for m in ("g2cbs", "g2cbs-paper", "dubins", "dubins-fillet", "casadi-bspline",
                                        "convex-bspline")]
    assert len(set(fixed)) == 6
    other = palette.colour("my-plugin[x=1]")
    assert other == palette.colour("my-plugin[x=1]") and other in palette.SPARE and other not in fixed
    assert set(palette.SPARE).isdisjoint(palette.METHOD_COLOURS.values())
    with pytest.raises(ValueError, match="non-empty string"):
        palette.colour("")


def test_page_data_cannot_end_its_script_early():
    html = page("t", "<p>x</p>", {"tables": [], "figures": [], "evil": "</script><script>alert(1)</script>"},
                plotly_src=None)
    assert html.count("</script>") == 2  # the data block and the page script, nothing from the data
    m = re.search(r'id="ub-data">(.*?)</script>', html, re.S)
    assert json.loads(m.group(1))["evil"] == "</script><script>alert(1)</script>"
