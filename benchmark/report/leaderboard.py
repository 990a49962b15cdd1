"""The leaderboard: one row per method per family, best valid share first (``table_leaderboard.csv`` and the
top of ``summary.md``).

Per row, over the scenarios the method attempted (skipped ones counted apart): valid % with its 95 % Wilson
interval; false-infeasible count (the method said infeasible or failed although the physical reference found
a feasible path; when the run has the reference columns); over its valid paths: length excess over the
reference (median, p90; m; with the share of those references that are exact, the others being lower bounds
that over-state the excess), over the best valid path of the same scenario in the run (median, p90; m),
clearance margin to the safety circles (median, m), route departure length (median, max; m), plan time on a
new scenario (``plan_time_first``, median) and repeated (median, p95), the share that is G2. A group of fewer
than ``SMALL`` scenarios is marked ``small``.

kappa_max is a second level only where it changes the ranking: a family gets one row per method and
kappa_max, below its own rows, when some pair of methods is ordered one way by valid % over the family and
the other way at some kappa_max, with their 95 % intervals at that kappa_max apart (a reversal the sample
shows, not one of a few scenarios that chance gives).
"""

from __future__ import annotations

import math
from itertools import combinations

import pandas as pd

from scenarios.families import family_names

from .stats import attempted, best_excess, quantile, valid_of, wilson

__all__ = ["SMALL", "leaderboard", "ranking_changes"]

#: groups of fewer scenarios than this are marked in the leaderboard
SMALL = 10


def _row(g: pd.DataFrame, valid: pd.Series, excess_best: pd.Series, skipped: int) -> dict:
    n = len(g)
    vmask = valid[g.index]
    v = g[vmask]
    k = len(v)
    lo, hi = wilson(k, n)
    r = {"n": n, "skipped": skipped, "small": n < SMALL, "n_valid": k, "valid_pct": 100.0 * k / n if n else math.nan,
         "valid_lo": 100.0 * lo, "valid_hi": 100.0 * hi}
    if "false_infeasible" in g:
        r["false_infeasible"] = int(g["false_infeasible"].astype("boolean").fillna(False).sum())
    if "length_excess" in g:
        r["excess_ref_median"], r["excess_ref_n"] = quantile(v["length_excess"], 0.5)
        r["excess_ref_p90"], _ = quantile(v["length_excess"], 0.9)
        has = pd.to_numeric(v["length_excess"], errors="coerce").notna()
        kinds = v.loc[has, "reference_kind"] if "reference_kind" in v else pd.Series(dtype=object)
        r["excess_ref_exact_pct"] = 100.0 * float((kinds == "exact").mean()) if len(kinds) else math.nan
    r["excess_best_median"], r["excess_best_n"] = quantile(excess_best[v.index], 0.5)
    r["excess_best_p90"], _ = quantile(excess_best[v.index], 0.9)
    r["clearance_median"], r["clearance_n"] = quantile(v["clearance_safety"], 0.5)
    if "route_departure_length" in g:
        r["departure_median"], _ = quantile(v["route_departure_length"], 0.5)
        r["departure_max"], _ = quantile(v["route_departure_length"], 1.0)
    first = v["plan_time_first"] if "plan_time_first" in v else pd.Series(dtype=float)
    r["plan_first_median"], _ = quantile(first, 0.5)
    r["plan_median"], _ = quantile(v["plan_time"], 0.5)
    r["plan_p95"], _ = quantile(v["plan_time"], 0.95)
    r["g2_pct"] = 100.0 * float((v["continuity"] == "G2").mean()) if k and "continuity" in v else math.nan
    return r


def _sorted(rows: list[dict]) -> list[dict]:
    def key(r):
        vp = r["valid_pct"]
        ex = r["excess_best_median"]
        return (-(vp if vp == vp else -1.0), ex if ex == ex else math.inf, r["method"])
    return sorted(rows, key=key)


def ranking_changes(family_rows: list[dict], kappa_rows: dict[float, list[dict]]) -> bool:
    """Whether some pair of methods is ordered one way by valid % over the family and strictly the other way
    at some kappa_max, where their Wilson intervals (``valid_lo``, ``valid_hi``) do not overlap (ties order
    nothing)."""
    fam = {r["method"]: r["valid_pct"] for r in family_rows}
    for rows in kappa_rows.values():
        at = {r["method"]: r for r in rows}
        for a, b in combinations(sorted(set(fam) & set(at)), 2):
            ra, rb = at[a], at[b]
            apart = ra["valid_lo"] > rb["valid_hi"] or rb["valid_lo"] > ra["valid_hi"]
            if apart and (fam[a] - fam[b]) * (ra["valid_pct"] - rb["valid_pct"]) < 0:
                return True
    return False


def _family_order(fams) -> list[str]:
    order = {f: i for i, f in enumerate(family_names())}
    return sorted(fams, key=lambda f: (order.get(f, len(order)), f))


def leaderboard(df: pd.DataFrame) -> pd.DataFrame:
    """The leaderboard frame (see the module docstring): columns family, kappa_max ("all" for a family's own
    rows), rank (within its block), method, then the statistics."""
    valid = valid_of(df)
    ex_best = best_excess(df)
    att = attempted(df)
    out = []
    for fam in _family_order(df["family"].unique()):
        fd = df[df["family"] == fam]
        fa = att[att["family"] == fam]
        rows = []
        for label in sorted(fd["method_label"].unique()):
            g = fa[fa["method_label"] == label]
            skipped = int((fd["method_label"] == label).sum()) - len(g)
            if len(g):
                rows.append({"method": label, **_row(g, valid, ex_best, skipped)})
        by_k: dict[float, list[dict]] = {}
        for k, gk in fa.groupby("kappa_max", sort=True):
            at_k = fd[fd["kappa_max"] == k]
            by_k[float(k)] = [{"method": lab, **_row(g, valid, ex_best,
                                                     int((at_k["method_label"] == lab).sum()) - len(g))}
                              for lab, g in gk.groupby("method_label")]
        blocks = [("all", rows)]
        if len(by_k) > 1 and ranking_changes(rows, by_k):
            blocks += [(k, r) for k, r in by_k.items()]
        for kappa, block in blocks:
            for rank, r in enumerate(_sorted(block), start=1):
                out.append({"family": fam, "kappa_max": kappa if kappa == "all" else f"{kappa:g}", "rank": rank, **r})
    return pd.DataFrame(out)
