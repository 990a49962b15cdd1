"""``summary.md``: the run's provenance, the tables of ``benchmark.report.tables`` in Markdown, the figures and
the tracking section. Units and the validity rule come from the metric registry."""

from __future__ import annotations

import math

import pandas as pd

from benchmark.metrics import registry
from benchmark.metrics.validity import validity_rules

__all__ = ["summary_md", "md_table", "fmt"]


def fmt(v, digits: int = 3) -> str:
    """A table cell: "–" for None/NaN, floats to ``digits`` significant digits."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "–"
    if isinstance(v, float):
        return f"{v:.{digits}g}"
    return str(v)


def _load(v) -> str:
    return " / ".join(f"{x:.2f}" for x in v) + " (1/5/15 min)" if isinstance(v, list) else "?"


def _with_missing(r, name, digits=3, scale=1.0) -> str:
    v = r[name]
    v = v * scale if isinstance(v, (int, float)) and not pd.isna(v) else v
    m = int(r[f"{name}_missing"])
    return f"{fmt(v, digits)} ({m})" if m else fmt(v, digits)


def md_table(headers: list[str], rows: list[list[str]]) -> str:
    out = ["| " + " | ".join(headers) + " |", "|" + "|".join("---" for _ in headers) + "|"]
    out += ["| " + " | ".join(str(c).replace("|", "/") for c in r) + " |" for r in rows]
    return "\n".join(out)


def _unit(name: str) -> str:
    return registry.column(name).unit


def _header(df: pd.DataFrame, man: dict) -> list[str]:
    prov = man.get("provenance", {})
    lines = ["# uuvbench run summary", "",
             f"- run: `{' '.join(map(str, man.get('command', [])))}`",
             f"- status: {man.get('status', '?')}, {len(df)} rows, wall time "
             f"{fmt(man.get('wall_time', math.nan), 4)} s, backend {man.get('backend', '?')} with "
             f"{man.get('workers', '?')} workers",
             f"- seed {man.get('seed', '?')}; git {str(prov.get('git_sha', '?'))[:10]}"
             f"{' (dirty)' if prov.get('git_dirty') else ''}; {prov.get('cpu', '?')} x{prov.get('cpu_count', '?')};"
             f" load average at start {_load(prov.get('load_average'))} (the machine may be shared)",
             "- status counts: " + ", ".join(f"{k} {v}" for k, v in sorted(df["status"].value_counts().items())),
             ""]
    unavailable = [m for m in man.get("methods", []) if m.get("error")]
    if unavailable:
        lines += ["Methods that could not be loaded (all their rows are `error`): "
                  + "; ".join(f"`{m['label']}`: {m['error']}" for m in unavailable), ""]
    if "status" in df and (df["status"] == "skipped").any():
        sk = df[df["status"] == "skipped"].groupby(["method_label", "family"]).size()
        lines += ["Declined by the method's declared scope (status `skipped`, in no share): "
                  + "; ".join(f"`{m}` on {n} `{f}` scenarios" for (m, f), n in sk.items()), ""]
    return lines


def _methods_md(mt: pd.DataFrame) -> list[str]:
    rules = "; ".join(f"{text} ({reason})" for reason, text in validity_rules())
    lines = ["## Methods by family and kappa_max", "",
             "Shares in % of the group's rows. `ok %` is the method's own verdict; `valid %` counts the ok "
             f"paths that also pass every check of the harness ({rules}): the success rate to trust. "
             "Plan time: median and 95th percentile of the per-job median "
             "over timed calls (ms). Length ratio: path length / route length. Counts over ok rows. "
             "A number in parentheses is how many rows of the group the statistic could not use "
             "(rows not ok, or no obstacle for the clearance).", ""]
    hdr = ["method", "family", "κmax", "n", "ok %", "valid %", "infeas. %", "failed %", "error %", "timeout %",
           "crashed %", "plan median (ms)", "plan p95 (ms)", "length ratio", "worst κ/κmax", "κ violations",
           "collisions", "in safety circle", "folds", f"min clearance ({_unit('clearance_safety')})"]
    rows = []
    for _, r in mt.iterrows():
        rows.append([r["method"], r["family"], fmt(r["kappa_max"]), r["n"], fmt(r["ok_pct"]),
                     fmt(r["valid_pct"]), fmt(r["infeasible_pct"]), fmt(r["failed_pct"]), fmt(r["error_pct"]),
                     fmt(r["timeout_pct"]), fmt(r.get("crashed_pct", 0.0)),
                     _with_missing(r, "plan_time_median", 3, 1e3),
                     _with_missing(r, "plan_time_p95", 3, 1e3), _with_missing(r, "length_ratio_median", 4),
                     _with_missing(r, "worst_kappa_ratio", 4), _with_missing(r, "curvature_violations"),
                     _with_missing(r, "collisions"), _with_missing(r, "safety_violations"),
                     _with_missing(r, "folds"), _with_missing(r, "min_clearance", 3)])
    return [*lines, md_table(hdr, rows), ""]


def _paired_md(pt: pd.DataFrame) -> list[str]:
    if pt.empty:
        return []
    rows = [[r["family"], r["A"], r["B"], r["n_both_ok"], r["n_missing"], fmt(r["A_shorter_pct"]),
             fmt(r["B_shorter_pct"]), fmt(r["tie_pct"]), fmt(r["median_length_ratio_A_over_B"], 4)]
            for _, r in pt.iterrows()]
    return ["## Paired comparisons (identical scenarios, both ok)", "",
            "Share of scenarios where A's path is shorter than B's; ties (relative 1e-9) apart. "
            "`missing`: scenarios run by both where at least one was not ok.", "",
            md_table(["family", "A", "B", "n both ok", "missing", "A shorter %", "B shorter %", "tie %",
                      "median L_A/L_B"], rows), ""]


def _degenerate_md(dt: pd.DataFrame) -> list[str]:
    if dt.empty:
        return []
    flags = ", ".join(c.flag for c in registry.columns() if c.flag)
    cols = [c for c in dt.columns if c != "scenario"]
    rows = [[r["scenario"], *[fmt(r[c]) if not isinstance(r[c], str) else r[c] for c in cols]]
            for _, r in dt.iterrows()]
    return ["## Degenerate scenarios: each method's outcome", "",
            f"Status, with the flags of an ok path ({flags}) or the method's message (shortened).", "",
            md_table(["scenario", *cols], rows), ""]


def _strata_md(stt: pd.DataFrame, strata_labels) -> list[str]:
    if stt.empty:
        return []
    out = ["## Success by stratum (random families)", "",
           "ok % (rows) per method over the strata labels: `offset` = |lateral offset| / safety radius, "
           "`end` = distance of the obstacle's foot point to the nearer end of its leg (in safety radii), "
           "`kr` = kappa_max x safety radius. All of `table_strata.csv` has the safety-circle entries too.", ""]
    for stratum, g in stt.groupby("stratum", sort=False):
        labels = strata_labels(stratum)
        vals = [v for v in labels if v in set(g["value"])] + sorted(set(g["value"]) - set(labels))
        rows = []
        for m, gm in g.groupby("method"):
            cell = {r["value"]: f"{r['ok_pct']:.3g} ({r['n']})" for _, r in gm.iterrows()}
            rows.append([m, *[cell.get(v, "–") for v in vals]])
        out += [f"`{stratum}`:", "", md_table(["method", *vals], rows), ""]
    return out


def summary_md(df: pd.DataFrame, tables: dict[str, pd.DataFrame], man: dict, figs: list[str], track_note: str,
               strata_labels=lambda stratum: ()) -> str:
    """The whole ``summary.md``. ``tables``: ``methods``, ``paired``, ``degenerate``, ``strata`` frames;
    ``strata_labels(stratum)``: the ordered bin labels of a stratum (for the column order)."""
    lines = _header(df, man)
    lines += _methods_md(tables["methods"])
    lines += _paired_md(tables["paired"])
    lines += _degenerate_md(tables["degenerate"])
    lines += _strata_md(tables["strata"], strata_labels)
    if figs:
        lines += ["## Figures", ""] + [f"![{n}]({n})" for n in figs] + [""]
    # the tracking section (benchmark.report.tracking) brings its own heading
    lines += ([track_note, ""] if track_note.lstrip().startswith("#") else ["## Tracking", "", track_note, ""])
    lines += ["CSV tables: `table_methods.csv`, `table_paired.csv`, `table_degenerate.csv`, `table_strata.csv`; "
              "every row with every column: `runs.parquet`; provenance: `manifest.json`.", ""]
    return "\n".join(lines)
