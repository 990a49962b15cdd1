"""``summary.html``: the run's tables and interactive figures, beside ``summary.md``, opened from disk.

One file with its CSS and script inlined (``benchmark.report.htmlkit``); the figures use plotly from the
shared ``plotly.min.js`` beside it (the bundle of the ``plotly`` package: offline, and written once per run
directory instead of 4.8 MB inside every page). Every table sorts on a header click and follows the filter
bar (family, kappa_max, method); so do the figures. Every row of a table reaches a scenario page: group rows
(a method on a family) link to the group's worst row, rows of one scenario link to its page; a scenario
outside the report's sample (``benchmark.report.scenario_page.sample``) has no page yet, and its cell and
plot points say the ``uuvbench show`` command that makes one.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pandas as pd

from benchmark.metrics import registry
from benchmark.metrics.validity import invalid_reasons, validity_rules

from . import palette
from .htmlkit import Col, clean, esc, figure_div, filter_bar, kappa_key, page, table_spec
from .intervals import wilson
from .scenario_page import length_excess, page_slugs, page_url, row_valid, worst_rows

__all__ = ["summary_html", "frame_table", "rows_table", "figures", "Linker"]

#: header label, unit and scale of the report tables' columns (others: the name with spaces, no unit)
LABELS: Mapping[str, tuple[str, str, float]] = {
    "kappa_max": ("κmax", "1/m", 1.0), "plan_time_median": ("plan median", "ms", 1e3),
    "plan_time_p95": ("plan p95", "ms", 1e3), "length_ratio_median": ("length ratio", "-", 1.0),
    "worst_kappa_ratio": ("worst κ/κmax", "-", 1.0), "min_clearance": ("min clearance", "m", 1.0),
    "n_both_ok": ("n both ok", "", 1.0), "n_missing": ("missing", "", 1.0),
    "median_length_ratio_A_over_B": ("median L_A/L_B", "-", 1.0),
}
#: the columns that name a method in a table (their values are the rows' method filter keys)
METHOD_FIELDS = ("method", "method_label", "A", "B")
TITLES = {"leaderboard": "Leaderboard", "methods": "Methods by family and κmax",
          "paired": "Paired comparisons (identical scenarios)", "degenerate": "Degenerate scenarios",
          "strata": "Success by stratum (random families)"}
STRING_CELLS = {"ok": "good", "valid": "good", "yes": "good", "no": "bad", "invalid": "bad"}


def _label(name: str) -> tuple[str, str, float]:
    if name in LABELS:
        return LABELS[name]
    if name.endswith("_pct"):
        return name[:-4].replace("_", " "), "%", 1.0
    try:
        unit = registry.column(name).unit
    except (KeyError, ValueError):
        unit = ""
    return name.replace("_", " "), unit if unit != "-" else "", 1.0


def family_order(df: pd.DataFrame) -> list[str]:
    """The run's families in the registry's order (``scenarios.family_names``), unknown ones after them."""
    from scenarios.families import family_names

    order = {f: i for i, f in enumerate(family_names())}
    return sorted(dict.fromkeys(df["family"]), key=lambda f: (order.get(f, len(order)), f))


def _scenario_family(df: pd.DataFrame) -> dict[str, str]:
    return dict(zip(df["scenario"], df["family"], strict=False))


@dataclass(frozen=True)
class Linker:
    """Links to scenario pages: ``slugs`` (family, index) -> page stem; ``paged``: the stems whose page the
    report writes. A scenario without a page gets None; the page's ``show_prefix`` + its name is the
    command that makes one."""

    slugs: Mapping[tuple[str, int], str]
    paged: frozenset[str]

    def __call__(self, family: str, index: int) -> str | None:
        """URL of the scenario's page, or None when the report has none."""
        slug = self.slugs.get((family, int(index)))
        return page_url(slug) if slug is not None and slug in self.paged else None


def frame_table(table_id: str, frame: pd.DataFrame, df: pd.DataFrame, link: Linker,
                worst: Mapping[tuple[str, str], tuple[str, int]]) -> dict:
    """A report table (``frame``, one of ``benchmark.report.tables``' or the leaderboard) as a sortable,
    filterable table spec: ``X_missing`` columns go into X's cells as "(n)", plan times in ms, a ``worst``
    link column on rows of one method and family, a link on the scenario of rows of one scenario."""
    records = frame.to_dict("records")
    names = list(frame.columns)
    fam_of = _scenario_family(df)
    index_of = {s: int(i) for s, i in zip(df["scenario"], df["index"], strict=False)}
    scen_of = {(f, int(i)): s for f, i, s in zip(df["family"], df["index"], df["scenario"], strict=False)}
    cols: list[Col] = []
    if "scenario" in names:
        cols.append(Col("scenario", "scenario", type="str", link="_link", cmd="scenario"))
    for n in names:
        if n.endswith("_missing") or n == "scenario":
            continue
        label, unit, scale = _label(n)
        numeric = pd.api.types.is_numeric_dtype(frame[n]) and not pd.api.types.is_bool_dtype(frame[n])
        if scale != 1.0 and numeric:
            for r in records:
                r[n] = r[n] * scale if isinstance(r[n], int | float) and not pd.isna(r[n]) else r[n]
        miss = f"{n}_missing" if f"{n}_missing" in names else None
        cols.append(Col(n, label, unit, "num" if numeric else "str", digits=4 if numeric else 3, missing=miss,
                        classes=STRING_CELLS if not numeric else {}))
    has_group = "family" in names and any(m in names for m in ("method", "method_label"))
    if has_group:
        cols.append(Col("_worst", "worst row", type="str", link="_wlink", cmd="_worst",
                        doc="the method's worst row on this family (see the scenario pages section)"))
    for r in records:
        r["_family"] = r.get("family", fam_of.get(r.get("scenario")))
        if "kappa_max" in r and not pd.isna(r["kappa_max"]):
            r["_kappa"] = kappa_key(r["kappa_max"])
        if r.get("scenario") in index_of:
            r["_link"] = link(r["_family"], index_of[r["scenario"]])
        key = worst.get((r.get("method", r.get("method_label")), r.get("family"))) if has_group else None
        if key is not None:
            r["_worst"], r["_wlink"] = scen_of[key], link(*key)
    filters = {"family": ["_family"], "kappa": ["_kappa"], "method": [m for m in METHOD_FIELDS if m in names]}
    return table_spec(table_id, records, cols, filters)


def _reasons(df: pd.DataFrame) -> pd.Series:
    return df["invalid_reason"].fillna("") if "invalid_reason" in df else invalid_reasons(df)


def rows_table(df: pd.DataFrame, link: Linker) -> dict:
    """Every row of the run (one per job): scenario (link), family, kappa_max, method, status, validity and
    the main metrics; 50 rows a page."""
    def col(name: str) -> list:
        return list(df[name]) if name in df else [None] * len(df)

    plan = pd.to_numeric(df["plan_time"], errors="coerce") * 1e3 if "plan_time" in df else col("plan_time")
    recs = [{"scenario": s, "link": link(f, i), "family": f, "kappa_max": k, "_kappa": kappa_key(k), "method": m,
             "status": st, "valid": "yes" if v else ("–" if st == "skipped" else "no"), "why": why, "length": L,
             "length_ratio": lr, "excess": ex, "kappa_ratio": kr, "clearance": c, "deviation": dv, "plan_ms": t,
             "message": str(msg or "")[:90]}
            for s, f, i, k, m, st, v, why, L, lr, ex, kr, c, dv, t, msg in zip(
                df["scenario"], df["family"], df["index"], df["kappa_max"], df["method_label"], df["status"],
                row_valid(df), _reasons(df), col("length"), col("length_ratio"), length_excess(df),
                col("kappa_ratio"), col("clearance_safety"), col("max_route_deviation"), plan, col("message"),
                strict=True)]
    cols = [Col("scenario", "scenario", type="str", link="link", cmd="scenario"), Col("family", "family", type="str"),
            Col("kappa_max", "κmax", "1/m"), Col("method", "method", type="str"),
            Col("status", "status", type="str", classes={"ok": "good", "failed": "bad", "error": "bad"}),
            Col("valid", "valid", type="str", classes=STRING_CELLS), Col("why", "invalid reason", type="str"),
            Col("length", "length", "m", digits=5), Col("length_ratio", "length ratio", "-", digits=4),
            Col("excess", "length excess", "m", doc="over the shortest valid path of the scenario"),
            Col("kappa_ratio", "max κ/κmax", "-", digits=4),
            Col("clearance", "clearance", "m", doc="to the safety circle (< 0 inside)"),
            Col("deviation", "max route deviation", "m"), Col("plan_ms", "plan time", "ms"),
            Col("message", "message", type="str")]
    filters = {"family": ["family"], "kappa": ["_kappa"], "method": ["method"]}
    return table_spec("t-rows", recs, cols, filters, page_size=50)


#: a figure point's customdata: [page URL or None, scenario, family, kappa key, length (m), plan time (ms)]
_HOVER = ("%{customdata[1]}<br>{method} on %{customdata[2]}, κmax %{customdata[3]} 1/m<br>length "
          "%{customdata[4]:.4g} m, plan %{customdata[5]:.3g} ms{extra}<extra></extra>")
_KEYS = {"family": 2, "kappa": 3}


def _hover(method: str, extra: str = "") -> str:
    return _HOVER.replace("{method}", esc(method)).replace("{extra}", extra)


def _customdata(g: pd.DataFrame, link: Linker) -> list[list]:
    return [[link(f, i), s, f, kappa_key(k), clean(L, 7), clean(t * 1e3, 4)]
            for f, i, s, k, L, t in zip(g["family"], g["index"], g["scenario"], g["kappa_max"], g["length"],
                                        g["plan_time"], strict=True)]


def _valid_bars(df: pd.DataFrame, labels: list[str]) -> list[dict]:
    fams = family_order(df)
    bars = []
    for m in labels:
        x, y, lo, hi, txt = [], [], [], [], []
        for f in fams:
            g = df[(df["method_label"] == m) & (df["family"] == f) & (df["status"] != "skipped")]
            if g.empty:
                continue
            w = wilson(int(row_valid(g).sum()), len(g))
            x.append(f)
            y.append(100 * w.estimate)
            lo.append(100 * (w.estimate - w.low))
            hi.append(100 * (w.high - w.estimate))
            txt.append(f"{m} on {f}: {100 * w.estimate:.1f} % valid of {len(g)} "
                       f"(95 % Wilson {100 * w.low:.1f}–{100 * w.high:.1f} %)")
        bars.append({"type": "bar", "name": m, "x": x, "y": y, "marker": {"color": palette.colour(m)},
                     "error_y": {"type": "data", "array": hi, "arrayminus": lo, "visible": True},
                     "hovertext": txt, "hoverinfo": "text", "method_key": m, "keys": {"family": x}})
    return bars


def figures(df: pd.DataFrame, link: Linker) -> list[dict]:
    """The interactive figures: valid % by method and family with Wilson 95 % intervals; plan time against
    length excess (valid paths; excess below 1 um drawn at 1 um on the log axis); clearance to the safety
    circle (ok paths, the axis on the 1st-99th percentile)."""
    labels = sorted(df["method_label"].unique())
    d = df.assign(_valid=row_valid(df), _excess=length_excess(df))
    d = d[d["status"] == "ok"]
    scatter, boxes = [], []
    for m in labels:
        g = d[d["method_label"] == m]
        gv = g[g["_valid"]]
        if len(gv):
            scatter.append({"type": "scatter", "mode": "markers", "name": m,
                            "x": [clean(t * 1e3, 4) for t in gv["plan_time"]],
                            "y": [clean(max(e, 1e-6), 4) for e in gv["_excess"]],
                            "marker": {"color": palette.colour(m), "size": 5, "opacity": 0.7},
                            "customdata": _customdata(gv, link), "hovertemplate": _hover(m),
                            "method_key": m, "key_fields": _KEYS})
        gc = g[g["clearance_safety"].notna()] if "clearance_safety" in g else g.iloc[:0]
        if len(gc):
            boxes.append({"type": "box", "name": m, "y": [clean(c, 5) for c in gc["clearance_safety"]],
                          "boxpoints": "all", "jitter": 0.5, "pointpos": 0,
                          "marker": {"color": palette.colour(m), "size": 3}, "line": {"color": palette.colour(m)},
                          "customdata": _customdata(gc, link),
                          "hovertemplate": _hover(m, "<br>clearance %{y:.4g} m"),
                          "method_key": m, "key_fields": _KEYS})
    clear = d["clearance_safety"].dropna() if "clearance_safety" in d else pd.Series(dtype=float)
    yr = None
    if len(clear) > 20:  # one far outlier must not flatten the rest: show p1..p99, zoom out to see all
        lo_, hi_ = np.percentile(clear, [1, 99])
        pad = 0.08 * max(hi_ - lo_, 1e-3)
        yr = [float(lo_ - pad), float(hi_ + pad)]
    legend = {"orientation": "h", "y": -0.22}
    return [
        {"id": "fig-valid", "data": _valid_bars(df, labels), "layout": {
            "barmode": "group", "yaxis": {"title": {"text": "valid (% of rows)"}, "range": [0, 105]},
            "xaxis": {"title": {"text": "family"}}, "legend": legend, "margin": {"t": 20}}},
        {"id": "fig-tradeoff", "data": scatter, "layout": {
            "xaxis": {"title": {"text": "plan time (ms, median of the timed calls)"}, "type": "log"},
            "yaxis": {"title": {"text": "length excess over the best valid path (m)"}, "type": "log"},
            "legend": legend, "hovermode": "closest", "margin": {"t": 20}}},
        {"id": "fig-clearance", "data": boxes, "layout": {
            "yaxis": {"title": {"text": "clearance to the safety circle (m)"}, **({"range": yr} if yr else {})},
            "showlegend": False, "hovermode": "closest", "margin": {"t": 20}}},
    ]


def _code(text: str) -> str:
    """Markdown's `code` spans as HTML (the rest escaped)."""
    parts = str(text).split("`")
    return "".join(f"<code>{esc(p)}</code>" if i % 2 else esc(p) for i, p in enumerate(parts))


def _header(df: pd.DataFrame, man: dict) -> str:
    prov = man.get("provenance", {})
    counts = ", ".join(f"{k} {v}" for k, v in sorted(df["status"].value_counts().items()))
    rules = "; ".join(f"{_code(text)} (<code>{esc(reason)}</code>)" for reason, text in validity_rules())
    command = " ".join(map(str, man.get("command", [])))
    return (f"<h1>uuvbench run summary</h1><p class=\"note\">Run <code>{esc(command)}</code>: status "
            f"{esc(man.get('status', '?'))}, {len(df)} rows ({esc(counts)}); seed "
            f"{esc(man.get('seed', '?'))}; git {esc(str(prov.get('git_sha', '?'))[:10])}"
            f"{' (dirty)' if prov.get('git_dirty') else ''}; {esc(prov.get('cpu', '?'))} x"
            f"{esc(prov.get('cpu_count', '?'))}; backend {esc(man.get('backend', '?'))} with "
            f"{esc(man.get('workers', '?'))} workers. Same numbers as <a href=\"summary.md\">summary.md</a>.</p>"
            f"<p class=\"note\"><b>valid</b> = the method said ok and the harness's own checks passed: {rules}. "
            "Click a column header to sort (again to reverse); the filters above apply to every table and "
            "figure. A scenario in blue opens its page.</p>")


def _section(title: str, anchor: str, note: str, inner: str) -> str:
    return f'<h2 id="{anchor}">{esc(title)}</h2>' + (f'<p class="note">{note}</p>' if note else "") + inner


def summary_html(df: pd.DataFrame, tables: Mapping[str, pd.DataFrame], man: dict, run_arg: str,
                 pages: Mapping[str, list[str]], figs: list[str]) -> str:
    """The whole ``summary.html``. ``tables``: the report's frames by name (``leaderboard`` first when there
    is one); ``run_arg``: the run directory as the ``uuvbench show`` hints print it; ``pages``: slug -> why
    for the scenario pages this report writes; ``figs``: the PNG files written beside it."""
    slugs = page_slugs(df)
    link = Linker(slugs, frozenset(pages))
    worst = worst_rows(df)
    specs, parts = [], []
    order = [n for n in ("leaderboard", "methods", "paired", "degenerate", "strata") if n in tables]
    order += [n for n in tables if n not in order]
    for name in order:
        t = tables[name]
        if t is None or t.empty:
            continue
        tid = f"t-{name}"
        specs.append(frame_table(tid, t, df, link, worst))
        parts.append(_section(TITLES.get(name, name), tid + "-h", f"<code>table_{esc(name)}.csv</code>; "
                              "a number in parentheses: rows of the group the statistic could not use.",
                              f'<div id="{tid}"></div>'))
    specs.append(rows_table(df, link))
    fig_specs = figures(df, link)
    by_slug = {v: k for k, v in slugs.items()}
    sample_recs = []
    for slug, why in pages.items():
        fam, idx = by_slug[slug]
        sample_recs.append({"scenario": df.loc[(df["family"] == fam) & (df["index"] == idx), "scenario"].iloc[0],
                            "link": page_url(slug), "family": fam, "why": "; ".join(why)})
    specs.append(table_spec("t-pages", sample_recs, [Col("scenario", "scenario", type="str", link="link"),
                                                     Col("family", "family", type="str"),
                                                     Col("why", "in the sample as", type="str")],
                            {"family": ["family"]}))
    fig_html = ('<div class="ub-grid"><div><h3>valid % by family (95 % Wilson intervals; all κmax)</h3>'
                + figure_div("fig-valid") + "</div><div><h3>plan time against length excess (valid paths)</h3>"
                + figure_div("fig-tradeoff") + "</div></div><h3>clearance to the safety circle (ok paths; the axis "
                "shows the 1st–99th percentile: double-click to see all)</h3>" + figure_div("fig-clearance", 420))
    static = "".join(f'<a href="{esc(f)}"><img src="{esc(f)}" alt="{esc(f)}" style="max-width:31%;margin:0.3%"></a>'
                     for f in figs)
    body = (_header(df, man)
            + filter_bar(family_order(df), df["kappa_max"].dropna().unique(),
                         sorted(df["method_label"].unique()))
            + '<nav class="toc note">' + " ".join(f'<a href="#{a}">{t}</a>' for a, t in (
                ("figs", "figures"), ("tables", "tables"), ("rows", "every row"), ("pages", "scenario pages"),
                ("static", "static figures"))) + "</nav>"
            + _section("Figures", "figs", "Hover a point for its scenario, method, length and plan time; click it to "
                       "open the scenario's page (or to see the command that makes it).", fig_html)
            + '<div id="tables"></div>' + "".join(parts)
            + _section("Every row", "rows", "One row per job; <code>runs.parquet</code> has every column.",
                       '<details open><summary>rows</summary><div id="t-rows"></div></details>')
            + _section("Scenario pages", "pages", "The report's declared sample: every paper case, and each method's "
                       "worst row on each family (an ok path the harness found invalid, else a row that is not ok, "
                       "else the largest length excess). Any other scenario: <code>uuvbench show "
                       f"{esc(run_arg)} SCENARIO</code>.", '<div id="t-pages"></div>')
            + _section("Static figures", "static", "The PNG figures of <code>summary.md</code>.", static))
    return page("uuvbench run summary", body, {"tables": specs, "figures": fig_specs},
                show_prefix=f"uuvbench show {run_arg} ")

