"""``uuvbench report RUN_DIR``: ``summary.md``, CSV tables and PNG figures from ``runs.parquet``.

Tables (CSV, in RUN_DIR):
* ``table_methods.csv``: per method x family x kappa_max: status shares, plan time (median, p95), median
  length ratio, worst max kappa/kappa_max, counts of curvature violations, collisions, safety-circle
  violations and folds, min clearance; every statistic has a ``<name>_missing`` column counting the rows
  of the group it could not use (non-ok rows, scenarios without obstacles, ...).
* ``table_paired.csv``: on identical scenarios (same family, index, replicate) where both are ok, the
  share where method A's path is shorter than B's (ties within 1e-9 relative counted apart).
* ``table_degenerate.csv``: each method's status and short message on each degenerate scenario.
* ``table_strata.csv``: success share per method over the strata of the random families.
Figures (PNG): plan-time box plot (log), length-ratio and clearance distributions, every method's path
on six representative scenarios, their curvature profiles.
"""

from __future__ import annotations

import importlib
import json
import math
from pathlib import Path as FsPath

import numpy as np
import pandas as pd

__all__ = ["write_report", "method_table", "paired_table", "degenerate_table", "strata_table", "load_runs"]

STATUSES = ("ok", "infeasible", "failed", "error", "timeout")
#: rows of jobs a method declined by its declared scope (``Method.skip``): counted apart, in no share


def load_runs(run_dir: str | FsPath) -> pd.DataFrame:
    p = FsPath(run_dir) / "runs.parquet"
    if not p.exists():
        raise FileNotFoundError(f"{p} not found: run `uuvbench run --out {run_dir}` first")
    return pd.read_parquet(p)


def _stat(values: pd.Series, fn) -> tuple[float, int]:
    v = pd.to_numeric(values, errors="coerce")
    miss = int(v.isna().sum())
    v = v.dropna()
    return (float(fn(v)) if len(v) else math.nan), miss


#: an ok path is *valid* when the harness finds nothing wrong with it: curvature within kappa_max, outside
#: every safety circle, no fold, and starting and ending on the route's end points with its headings
VALID_END_TOLERANCE = (1e-3, 1e-3)  # m, rad


def valid_mask(df: pd.DataFrame) -> pd.Series:
    """Rows whose method said ok *and* whose path passed the harness's checks (a NaN flag fails)."""
    ok = df["status"] == "ok"
    for col in ("kappa_violation", "safety_violation", "collision", "folds"):
        if col in df:
            ok &= df[col].astype("float").eq(0.0)
    pos, head = VALID_END_TOLERANCE
    for col, tol in (("start_pos_error", pos), ("end_pos_error", pos), ("start_heading_error", head),
                     ("end_heading_error", head)):
        if col in df:
            ok &= pd.to_numeric(df[col], errors="coerce").le(tol)
    return ok


def method_table(df: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for (label, fam, k), g_all in df.groupby(["method_label", "family", "kappa_max"], sort=True):
        skipped = g_all["status"] == "skipped"
        g = g_all[~skipped]
        if g.empty:
            continue
        ok = g[g["status"] == "ok"]
        r = {"method": label, "family": fam, "kappa_max": k, "n": len(g), "skipped": int(skipped.sum())}
        for s in STATUSES:
            r[f"{s}_pct"] = 100.0 * float((g["status"] == s).mean())
        r["valid_pct"] = 100.0 * float(valid_mask(g).mean())
        r["plan_time_median"], r["plan_time_median_missing"] = _stat(g["plan_time"], np.median)
        r["plan_time_p95"], r["plan_time_p95_missing"] = _stat(g["plan_time"], lambda v: np.percentile(v, 95))
        miss_ok = len(g) - len(ok)
        r["length_ratio_median"], m = _stat(ok["length_ratio"], np.median)
        r["length_ratio_median_missing"] = m + miss_ok
        r["worst_kappa_ratio"], m = _stat(ok["kappa_ratio"], np.max)
        r["worst_kappa_ratio_missing"] = m + miss_ok
        for col, name in (("kappa_violation", "curvature_violations"), ("collision", "collisions"),
                          ("safety_violation", "safety_violations"), ("folds", "folds")):
            v = ok[col].astype("float")
            r[name] = int(v.fillna(0).sum())
            r[f"{name}_missing"] = int(v.isna().sum()) + miss_ok
        r["min_clearance"], m = _stat(ok["clearance_safety"], np.min)
        r["min_clearance_missing"] = m + miss_ok
        rows.append(r)
    return pd.DataFrame(rows)


def paired_table(df: pd.DataFrame) -> pd.DataFrame:
    key = ["family", "index", "replicate"]
    labels = sorted(df["method_label"].unique())
    st = df.pivot_table(index=key, columns="method_label", values="status", aggfunc="first")
    wide = df.pivot_table(index=key, columns="method_label", values="length", aggfunc="first")
    wide = wide.reindex(index=st.index, columns=st.columns)
    rows = []
    for fam in sorted(df["family"].unique()):
        in_fam = st.index.get_level_values("family") == fam
        for i, a in enumerate(labels):
            for b in labels[i + 1:]:
                if a not in wide or b not in wide:
                    continue
                sa, sb = st.loc[in_fam, a], st.loc[in_fam, b]
                both = (sa == "ok") & (sb == "ok")
                la, lb = wide.loc[in_fam, a][both], wide.loc[in_fam, b][both]
                n_sc = int((sa.notna() & sb.notna()).sum())
                if n_sc == 0:
                    continue
                n = int(both.sum())
                tie = np.isclose(la, lb, rtol=1e-9, atol=0.0)
                rows.append({"family": fam, "A": a, "B": b, "n_both_ok": n, "n_missing": n_sc - n,
                             "A_shorter_pct": 100.0 * float(((la < lb) & ~tie).mean()) if n else math.nan,
                             "B_shorter_pct": 100.0 * float(((lb < la) & ~tie).mean()) if n else math.nan,
                             "tie_pct": 100.0 * float(tie.mean()) if n else math.nan,
                             "median_length_ratio_A_over_B": float(np.median(la / lb)) if n else math.nan})
    return pd.DataFrame(rows)


def _outcome(r) -> str:
    msg = str(r["message"] or "")
    msg = msg if len(msg) <= 60 else msg[:57] + "..."
    flags = []
    if r["status"] == "ok":
        for col, name in (("kappa_violation", "kappa>max"), ("safety_violation", "in safety circle"),
                          ("collision", "COLLISION"), ("folds", "folds")):
            if bool(r.get(col)) and not pd.isna(r.get(col)):
                flags.append(name)
    s = r["status"] + (f" ({', '.join(flags)})" if flags else "")
    return s if not msg or r["status"] == "ok" else f"{s}: {msg}"


def degenerate_table(df: pd.DataFrame) -> pd.DataFrame:
    d = df[df["family"] == "degenerate"]
    if d.empty:
        return pd.DataFrame()
    d = d.assign(outcome=[_outcome(r) for _, r in d.iterrows()])
    t = d.pivot_table(index=["index", "scenario"], columns="method_label", values="outcome", aggfunc="first")
    return t.reset_index().drop(columns="index")


def strata_table(df: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for col in ("meta_stratum_offset", "meta_stratum_end", "meta_stratum_kr"):
        if col not in df:
            continue
        d = df[df[col].notna()]
        for (label, val), g in d.groupby(["method_label", col]):
            rows.append({"method": label, "stratum": col[len("meta_stratum_"):], "value": val, "n": len(g),
                         "ok_pct": 100.0 * float((g["status"] == "ok").mean()),
                         "safety_violations": int(g["safety_violation"].astype(float).fillna(0).sum())})
    return pd.DataFrame(rows)


# -- markdown ----------------------------------------------------------------------------------------------------
def _fmt(v, digits=3) -> str:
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
    return f"{_fmt(v, digits)} ({m})" if m else _fmt(v, digits)


def _md_table(headers: list[str], rows: list[list[str]]) -> str:
    out = ["| " + " | ".join(headers) + " |", "|" + "|".join("---" for _ in headers) + "|"]
    out += ["| " + " | ".join(str(c).replace("|", "/") for c in r) + " |" for r in rows]
    return "\n".join(out)


def _strata_md(stt: pd.DataFrame) -> list[str]:
    if stt.empty:
        return []
    out = ["## Success by stratum (random families)", "",
           "ok % (rows) per method over the strata labels: `offset` = |lateral offset| / safety radius, "
           "`end` = distance of the obstacle's foot point to the nearer end of its leg (in safety radii), "
           "`kr` = kappa_max x safety radius. All of `table_strata.csv` has the safety-circle entries too.", ""]
    for stratum, g in stt.groupby("stratum", sort=False):
        from scenarios.families import STRATA_BINS
        labels = STRATA_BINS.get(stratum, ((), ()))[1]
        vals = [v for v in labels if v in set(g["value"])] + sorted(set(g["value"]) - set(labels))
        rows = []
        for m, gm in g.groupby("method"):
            cell = {r["value"]: f"{r['ok_pct']:.3g} ({r['n']})" for _, r in gm.iterrows()}
            rows.append([m, *[cell.get(v, "–") for v in vals]])
        out += [f"`{stratum}`:", "", _md_table(["method", *vals], rows), ""]
    return out


def _summary_md(df, mt, pt, dt, man, figs, track_note, stt=None) -> str:
    lines = ["# uuvbench run summary", ""]
    prov = man.get("provenance", {})
    lines += [f"- run: `{' '.join(map(str, man.get('command', [])))}`",
              f"- status: {man.get('status', '?')}, {len(df)} rows, wall time "
              f"{_fmt(man.get('wall_time', math.nan), 4)} s, backend {man.get('backend', '?')} with "
              f"{man.get('workers', '?')} workers",
              f"- seed {man.get('seed', '?')}; git {str(prov.get('git_sha', '?'))[:10]}"
              f"{' (dirty)' if prov.get('git_dirty') else ''}; {prov.get('cpu', '?')} x{prov.get('cpu_count', '?')};"
              f" load average at start {_load(prov.get('load_average'))} (the machine may be shared)",
              "- status counts: " + ", ".join(f"{k} {v}" for k, v in sorted(df["status"].value_counts().items())),
              ""]
    unavailable = [m for m in man.get("methods", []) if m.get("error")]
    if unavailable:
        lines.append("Methods that could not be loaded (all their rows are `error`): "
                     + "; ".join(f"`{m['label']}`: {m['error']}" for m in unavailable))
        lines.append("")
    if "status" in df and (df["status"] == "skipped").any():
        sk = df[df["status"] == "skipped"].groupby(["method_label", "family"]).size()
        lines.append("Declined by the method's declared scope (status `skipped`, in no share): "
                     + "; ".join(f"`{m}` on {n} `{f}` scenarios" for (m, f), n in sk.items()))
        lines.append("")
    lines += ["## Methods by family and kappa_max", "",
              "Shares in % of the group's rows. `ok %` is the method's own verdict; `valid %` counts the ok "
              "paths that also pass the harness's checks (max κ within κmax, outside every safety circle, no "
              "fold, on the route's end points and headings within 1e-3 m / rad): the success rate to trust. "
              "Plan time: median and 95th percentile of the per-job median "
              "over timed calls (ms). Length ratio: path length / route length. Counts over ok rows. "
              "A number in parentheses is how many rows of the group the statistic could not use "
              "(rows not ok, or no obstacle for the clearance).", ""]
    hdr = ["method", "family", "κmax", "n", "ok %", "valid %", "infeas. %", "failed %", "error %", "timeout %",
           "plan median (ms)", "plan p95 (ms)", "length ratio", "worst κ/κmax", "κ violations", "collisions",
           "in safety circle", "folds", "min clearance (m)"]
    rows = []
    for _, r in mt.iterrows():
        rows.append([r["method"], r["family"], _fmt(r["kappa_max"]), r["n"], _fmt(r["ok_pct"]),
                     _fmt(r["valid_pct"]), _fmt(r["infeasible_pct"]), _fmt(r["failed_pct"]), _fmt(r["error_pct"]),
                     _fmt(r["timeout_pct"]), _with_missing(r, "plan_time_median", 3, 1e3),
                     _with_missing(r, "plan_time_p95", 3, 1e3), _with_missing(r, "length_ratio_median", 4),
                     _with_missing(r, "worst_kappa_ratio", 4), _with_missing(r, "curvature_violations"),
                     _with_missing(r, "collisions"), _with_missing(r, "safety_violations"),
                     _with_missing(r, "folds"), _with_missing(r, "min_clearance", 3)])
    lines += [_md_table(hdr, rows), ""]
    if not pt.empty:
        lines += ["## Paired comparisons (identical scenarios, both ok)", "",
                  "Share of scenarios where A's path is shorter than B's; ties (relative 1e-9) apart. "
                  "`missing`: scenarios run by both where at least one was not ok.", ""]
        rows = [[r["family"], r["A"], r["B"], r["n_both_ok"], r["n_missing"], _fmt(r["A_shorter_pct"]),
                 _fmt(r["B_shorter_pct"]), _fmt(r["tie_pct"]), _fmt(r["median_length_ratio_A_over_B"], 4)]
                for _, r in pt.iterrows()]
        lines += [_md_table(["family", "A", "B", "n both ok", "missing", "A shorter %", "B shorter %", "tie %",
                             "median L_A/L_B"], rows), ""]
    if not dt.empty:
        lines += ["## Degenerate scenarios: each method's outcome", "",
                  "Status, with the flags of an ok path (κ>max, in safety circle, COLLISION, folds) or the "
                  "method's message (shortened).", ""]
        cols = [c for c in dt.columns if c != "scenario"]
        rows = [[r["scenario"], *[_fmt(r[c]) if not isinstance(r[c], str) else r[c] for c in cols]]
                for _, r in dt.iterrows()]
        lines += [_md_table(["scenario", *cols], rows), ""]
    lines += _strata_md(stt if stt is not None else pd.DataFrame())
    if figs:
        lines += ["## Figures", ""] + [f"![{n}]({n})" for n in figs] + [""]
    # a section from benchmark.tracking brings its own heading
    lines += ([track_note, ""] if track_note.lstrip().startswith("#") else ["## Tracking", "", track_note, ""])
    lines += ["CSV tables: `table_methods.csv`, `table_paired.csv`, `table_degenerate.csv`, `table_strata.csv`; "
              "every row with every column: `runs.parquet`; provenance: `manifest.json`.", ""]
    return "\n".join(lines)


def _tracking_section(df: pd.DataFrame, out: FsPath) -> str:
    track_cols = [c for c in df.columns if c.startswith("track_") and c not in ("track_error", "track_time")]
    if not track_cols:
        if "track_error" in df and df["track_error"].notna().any():
            errs = df["track_error"].dropna()
            errs = errs[errs != ""]
            if len(errs):
                return f"Tracking was requested but produced no values: {errs.iloc[0]}"
        return "No tracking columns in this run (tracking off, or `benchmark.tracking` unavailable)."
    try:
        tracking = importlib.import_module("benchmark.tracking")
        section = tracking.report_section
    except (ImportError, AttributeError):
        return (f"Tracking columns present ({', '.join(track_cols)}), but `benchmark.tracking.report_section` "
                "is unavailable to summarise them.")
    try:
        return str(section(df, out))
    except Exception as e:  # noqa: BLE001 - a failing section must not lose the rest of the report
        return f"The tracking section failed: {type(e).__name__}: {e}"


def write_report(run_dir: str | FsPath, figures: bool = True) -> FsPath:
    """Write the tables, figures and ``summary.md`` of a run; returns the summary's path."""
    out = FsPath(run_dir)
    df = load_runs(out)
    try:
        man = json.loads((out / "manifest.json").read_text())
    except (OSError, ValueError):
        man = {}
    mt, pt, dt, stt = method_table(df), paired_table(df), degenerate_table(df), strata_table(df)
    mt.to_csv(out / "table_methods.csv", index=False)
    pt.to_csv(out / "table_paired.csv", index=False)
    dt.to_csv(out / "table_degenerate.csv", index=False)
    stt.to_csv(out / "table_strata.csv", index=False)
    figs = []
    if figures:
        from .figures import write_figures
        figs = write_figures(df, out)
    track_note = _tracking_section(df, out)
    p = out / "summary.md"
    p.write_text(_summary_md(df, mt, pt, dt, man, figs, track_note, stt), encoding="utf-8")
    return p
