"""The report's tables (pandas frames; ``write_report`` saves them as CSV in the run directory).

* ``method_table`` -> ``table_methods.csv``: per method x family x kappa_max: status shares, valid share,
  plan time (median, p95), median length ratio, worst max kappa/kappa_max, counts of the flag columns
  (curvature violations, collisions, safety-circle entries, folds), min clearance; every statistic has a
  ``<name>_missing`` column counting the rows of the group it could not use (non-ok rows, scenarios
  without obstacles, ...). Skipped rows are counted apart (``skipped``), in no share.
* ``paired_table`` -> ``table_paired.csv``: on identical scenarios (same family, index, replicate) where
  both are ok, the share where method A's path is shorter than B's (ties within 1e-9 relative apart).
* ``degenerate_table`` -> ``table_degenerate.csv``: each method's outcome on each degenerate scenario.
* ``strata_table`` -> ``table_strata.csv``: success share per method over the strata of the random families.

Column names, units, flags and validity come from the metric registry (``benchmark.metrics.registry``).
"""

from __future__ import annotations

import math
from pathlib import Path as FsPath

import numpy as np
import pandas as pd

from benchmark.metrics import registry
from benchmark.metrics.validity import valid_mask

__all__ = ["STATUSES", "FLAG_COUNTS", "method_table", "paired_table", "degenerate_table", "strata_table", "load_runs"]

#: the statuses whose shares the method table gives (``skipped`` rows, declined by the method's declared
#: scope, are counted apart and are in no share)
STATUSES = ("ok", "infeasible", "failed", "error", "timeout", "crashed")

#: flag columns of the registry counted over ok rows in the method table, and the table's column for each
FLAG_COUNTS = (("kappa_violation", "curvature_violations"), ("collision", "collisions"),
               ("safety_violation", "safety_violations"), ("folds", "folds"))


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
        for col, name in FLAG_COUNTS:
            v = ok[registry.column(col).name].astype("float")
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
        for c in registry.columns():
            if c.flag and bool(r.get(c.name)) and not pd.isna(r.get(c.name)):
                flags.append(c.flag)
    s = r["status"] + (f" ({', '.join(flags)})" if flags else "")
    return s if not msg or r["status"] == "ok" else f"{s}: {msg}"


def degenerate_table(df: pd.DataFrame) -> pd.DataFrame:
    """Each method's outcome (status, flags or message) on each scenario of the families whose scenarios say
    what edge case they test (scenario meta ``what``: the degenerate family): one row per scenario."""
    if "meta_what" not in df:
        return pd.DataFrame()
    d = df[df["family"].isin(df.loc[df["meta_what"].notna(), "family"].unique())]
    if d.empty:
        return pd.DataFrame()
    d = d.assign(outcome=[_outcome(r) for _, r in d.iterrows()])
    t = d.pivot_table(index=["family", "index", "scenario"], columns="method_label", values="outcome",
                      aggfunc="first")
    return t.reset_index().drop(columns=["family", "index"])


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
