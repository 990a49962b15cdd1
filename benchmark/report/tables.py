"""The report's detailed tables (pandas frames; ``write_report`` saves them as CSV in the run directory).

Every share is of the rows a method attempted (``skipped`` rows are counted apart, in no share); success is
``valid``; every length, clearance and time statistic is over valid rows and says how many it used
(``benchmark.report.stats``).

* ``method_table`` -> ``table_methods.csv``: per method x family x kappa_max: status shares, valid share with
  its 95 % Wilson interval, the count of ok rows rejected for each reason (``invalid_<reason>``; collisions
  apart), and over the valid rows: plan time (median, p95; first plan median), length ratio and length excess
  over the reference (medians), clearance to the safety circles (median, min), G2 share.
* ``paired_table`` -> ``table_paired.csv``: on identical scenarios (same family, index, replicate) valid for
  both, the share where method A's path is shorter than B's (ties within 1e-9 relative apart).
* ``degenerate_table`` -> ``table_degenerate.csv``: each method's outcome on each degenerate scenario.
* ``strata_table`` -> ``table_strata.csv``: valid share (Wilson interval, n) per method over the strata of the
  random families.
* ``reasons_table`` -> ``table_reasons.csv``: per method and family, why ok paths were rejected.
"""

from __future__ import annotations

import math
from pathlib import Path as FsPath

import numpy as np
import pandas as pd

from benchmark.metrics.validity import invalid_reasons, reasons

from .stats import SCENARIO_KEY, attempted, quantile, valid_of, wilson

__all__ = ["STATUSES", "method_table", "paired_table", "degenerate_table", "strata_table", "reasons_table",
           "load_runs", "reason_lists"]

#: the statuses whose shares the method table gives (``skipped`` rows, declined by the method's declared
#: scope, are counted apart and are in no share)
STATUSES = ("ok", "infeasible", "failed", "error", "timeout", "crashed")

#: the strata columns the random families write, in the order the report shows them
STRATA = ("meta_stratum_offset", "meta_stratum_end", "meta_stratum_kr")


def load_runs(run_dir: str | FsPath) -> pd.DataFrame:
    p = FsPath(run_dir) / "runs.parquet"
    if not p.exists():
        raise FileNotFoundError(f"{p} not found: run `uuvbench run --out {run_dir}` first")
    return pd.read_parquet(p)


def reason_lists(df: pd.DataFrame) -> pd.Series:
    """Per row, the list of invalid_reason labels (empty for valid rows and rows that are not ok): the
    harness's column, else recomputed from the metric columns."""
    col = df["invalid_reason"] if "invalid_reason" in df.columns else invalid_reasons(df)
    return col.fillna("").astype(str).map(lambda s: [r for r in s.split(",") if r])


def _valid_stats(v: pd.DataFrame, r: dict) -> None:
    """The statistics of a group's valid rows ``v`` into the table row ``r``."""
    r["n_valid"] = len(v)
    r["plan_time_median"], _ = quantile(v["plan_time"], 0.5)
    r["plan_time_p95"], _ = quantile(v["plan_time"], 0.95)
    r["plan_time_first_median"], _ = quantile(v["plan_time_first"] if "plan_time_first" in v else v["plan_time"],
                                              0.5)
    r["length_ratio_median"], _ = quantile(v["length_ratio"], 0.5)
    if "length_excess" in v:
        r["length_excess_median"], r["length_excess_n"] = quantile(v["length_excess"], 0.5)
    r["clearance_median"], r["clearance_n"] = quantile(v["clearance_safety"], 0.5)
    c = pd.to_numeric(v["clearance_safety"], errors="coerce").dropna()
    r["clearance_min"] = float(c.min()) if len(c) else math.nan
    r["g2_pct"] = 100.0 * float((v["continuity"] == "G2").mean()) if len(v) and "continuity" in v else math.nan


def method_table(df: pd.DataFrame) -> pd.DataFrame:
    labels = reasons()
    rl = reason_lists(df)
    valid = valid_of(df)
    rows = []
    for (label, fam, k), g_all in df.groupby(["method_label", "family", "kappa_max"], sort=True):
        skipped = g_all["status"] == "skipped"
        g = g_all[~skipped]
        if g.empty:
            continue
        n = len(g)
        nv = int(valid[g.index].sum())
        lo, hi = wilson(nv, n)
        r = {"method": label, "family": fam, "kappa_max": k, "n": n, "skipped": int(skipped.sum())}
        for s in STATUSES:
            r[f"{s}_pct"] = 100.0 * float((g["status"] == s).mean())
        r.update(valid_pct=100.0 * nv / n, valid_lo=100.0 * lo, valid_hi=100.0 * hi)
        ok = g["status"] == "ok"
        for lab in labels:
            r[f"invalid_{lab}"] = int(sum(lab in x for x in rl[g.index[ok]]))
        r["collisions"] = int(g.loc[ok, "collision"].astype(float).fillna(0).sum()) if "collision" in g else 0
        if "false_infeasible" in g:
            r["false_infeasible"] = int(g["false_infeasible"].astype("boolean").fillna(False).sum())
        _valid_stats(g[valid[g.index]], r)
        rows.append(r)
    return pd.DataFrame(rows)


def paired_table(df: pd.DataFrame) -> pd.DataFrame:
    """Pairs of methods on identical scenarios valid for both (n_both_valid; n_one_valid: attempted by both,
    valid for one only; n_neither: attempted by both, valid for neither)."""
    d = attempted(df).assign(_valid=valid_of(df))
    v = d.pivot_table(index=SCENARIO_KEY, columns="method_label", values="_valid", aggfunc="first")
    wide = d.pivot_table(index=SCENARIO_KEY, columns="method_label", values="length", aggfunc="first")
    wide = wide.reindex(index=v.index, columns=v.columns)
    labels = sorted(v.columns)
    rows = []
    for fam in sorted(d["family"].unique()):
        in_fam = v.index.get_level_values("family") == fam
        for i, a in enumerate(labels):
            for b in labels[i + 1:]:
                va, vb = v.loc[in_fam, a], v.loc[in_fam, b]
                run_both = va.notna() & vb.notna()
                if not run_both.any():
                    continue
                va, vb = va.fillna(False).astype(bool), vb.fillna(False).astype(bool)
                both = run_both & va & vb
                la, lb = wide.loc[in_fam, a][both], wide.loc[in_fam, b][both]
                n = int(both.sum())
                tie = np.isclose(la, lb, rtol=1e-9, atol=0.0)
                rows.append({"family": fam, "A": a, "B": b, "n_both_valid": n,
                             "n_one_valid": int((run_both & (va ^ vb)).sum()),
                             "n_neither": int((run_both & ~va & ~vb).sum()),
                             "A_only_valid": int((run_both & va & ~vb).sum()),
                             "B_only_valid": int((run_both & vb & ~va).sum()),
                             "A_shorter_pct": 100.0 * float(((la < lb) & ~tie).mean()) if n else math.nan,
                             "B_shorter_pct": 100.0 * float(((lb < la) & ~tie).mean()) if n else math.nan,
                             "tie_pct": 100.0 * float(tie.mean()) if n else math.nan,
                             "median_length_ratio_A_over_B": float(np.median(la / lb)) if n else math.nan})
    return pd.DataFrame(rows)


def _outcome(r, rl: list[str]) -> str:
    msg = str(r["message"] or "")
    msg = msg if len(msg) <= 60 else msg[:57] + "..."
    if r["status"] == "ok":
        return "ok, valid" if not rl else f"ok, invalid: {', '.join(rl)}"
    return f"{r['status']}: {msg}" if msg else r["status"]


def degenerate_table(df: pd.DataFrame) -> pd.DataFrame:
    """Each method's outcome (status and verdict, or the method's message) on each scenario of the families
    whose scenarios say what edge case they test (scenario meta ``what``: the degenerate family)."""
    if "meta_what" not in df:
        return pd.DataFrame()
    d = df[df["family"].isin(df.loc[df["meta_what"].notna(), "family"].unique())]
    if d.empty:
        return pd.DataFrame()
    rl = reason_lists(d)
    d = d.assign(outcome=[_outcome(r, rl[i]) for i, r in d.iterrows()])
    t = d.pivot_table(index=["family", "index", "scenario"], columns="method_label", values="outcome",
                      aggfunc="first")
    return t.reset_index().drop(columns=["family", "index"])


def strata_table(df: pd.DataFrame) -> pd.DataFrame:
    """Valid share per method over each stratum's bins (rows the method attempted)."""
    d_all = attempted(df)
    valid = valid_of(df)
    rows = []
    for col in STRATA:
        if col not in d_all:
            continue
        d = d_all[d_all[col].notna()]
        for (label, val), g in d.groupby(["method_label", col]):
            k, n = int(valid[g.index].sum()), len(g)
            lo, hi = wilson(k, n)
            rows.append({"method": label, "stratum": col[len("meta_stratum_"):], "value": val, "n": n, "valid": k,
                         "valid_pct": 100.0 * k / n, "valid_lo": 100.0 * lo, "valid_hi": 100.0 * hi,
                         "ok_pct": 100.0 * float((g["status"] == "ok").mean())})
    return pd.DataFrame(rows)


def reasons_table(df: pd.DataFrame) -> pd.DataFrame:
    """Per method and family: ok rows, valid rows, and how many ok rows each check rejected (a row may fail
    several)."""
    rl = reason_lists(df)
    valid = valid_of(df)
    rows = []
    for (label, fam), g in attempted(df).groupby(["method_label", "family"], sort=True):
        ok = g.index[g["status"] == "ok"]
        r = {"method": label, "family": fam, "n": len(g), "ok": len(ok), "valid": int(valid[g.index].sum())}
        for lab in reasons():
            r[lab] = int(sum(lab in x for x in rl[ok]))
        rows.append(r)
    return pd.DataFrame(rows)
