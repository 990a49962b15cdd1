"""Study: each method's length excess over the physical reference and its false "infeasible" verdicts.

    python -m benchmark.reference.study [--n-leg 300] [--n-hard 100] [--seed 20261212] [--out results]
    python -m benchmark.reference.study --speed [--n-leg 300]     # reference timing only

On ``leg`` and ``leg-hard`` scenarios it plans with every method of METHODS (defaults), judges each path with
the harness's flags (``benchmark.metrics.path_metrics``: curvature, clearance, fold, end poses within 1e-3)
plus the route-fidelity criterion, and compares valid paths with the reference. For every method it reports
the valid share, the median / p90 / max length excess (m, valid paths only), the false-infeasible count
(the method said infeasible or failed although the reference built a feasible path) and, for its largest
excesses, the facts that explain them: the clearance it keeps (padding), whether it passes the circle on
the reference's side, its total turning against the reference's (loops), the number of pieces. The output
is written to ``results/reference-study.md`` and ``results/reference-study.csv``.

Timing (``--speed``): the reference of each scenario computed once untimed, then timed 5 times in this
process; the median per scenario and over scenarios are reported with the load average.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time
from pathlib import Path as FsPath

import numpy as np
import pandas as pd

from benchmark.fidelity import fidelity_metrics
from benchmark.metrics import path_metrics, total_turning
from methods import get_method
from scenarios import Scenario, load_case
from scenarios.families import generate

from . import reference, reference_columns
from .witness import WITNESS_CLEARANCE

METHODS = ("g2cbs", "dubins", "dubins-fillet", "casadi-bspline", "convex-bspline")
SEED = 20261212


def _side(path, sc: Scenario) -> float:
    """Which side of the leg the path passes the circle on: the sign of its lateral offset where it is
    nearest the circle's centre (+1 left of the leg, -1 right)."""
    c = sc.obstacles[0].center
    s, _ = path.project(c)
    p = path.point_at(s)[0]
    a, b = sc.waypoints[0], sc.waypoints[-1]
    u = (b - a) / np.hypot(*(b - a))
    return float(np.sign(-u[1] * (p[0] - c[0]) + u[0] * (p[1] - c[1])))


def _valid(m: dict, f: dict) -> bool:
    return bool(not (m["kappa_violation"] or m["safety_violation"] or m["collision"] or m["folds"])
                and max(m["start_pos_error"], m["end_pos_error"]) <= 1e-3
                and max(m["start_heading_error"], m["end_heading_error"]) <= 1e-3 and f["route_following"])


def run(n_leg: int, n_hard: int, seed: int) -> pd.DataFrame:
    """One row per (method, scenario)."""
    scenarios = generate("leg", n_leg, seed=seed) + generate("leg-hard", n_hard, seed=seed)
    refs = [reference(sc) for sc in scenarios]
    rows = []
    for name in METHODS:
        method = get_method(name)
        method.setup()
        for sc, ref in zip(scenarios, refs, strict=True):
            res = method.plan(sc)
            row = {"method": name, "family": sc.meta["family"], "scenario": sc.name, "kappa_max": sc.kappa_max,
                   "status": res.status, "offset_ratio": sc.meta["offset_ratio"], "end_gap": sc.meta["end_gap"]}
            length = None
            if res.status == "ok" and res.path is not None:
                m, f = path_metrics(res.path, sc), fidelity_metrics(res.path, sc)
                row["valid"] = _valid(m, f)
                length = res.path.length
                row.update(clearance=m["clearance_safety"], turning=m["total_turning"], pieces=m["n_pieces"],
                           folds=m["folds"], invalid=";".join(k for k in ("kappa_violation", "safety_violation",
                                                                           "folds") if m[k]))
                if ref.path is not None:
                    row["same_side"] = _side(res.path, sc) == _side(ref.path, sc)
                    row["ref_turning"] = total_turning(ref.path)
            else:
                row["valid"] = False
                row["message"] = res.message[:120]
            row.update(reference_columns(sc, ref, res.status, length))
            if not row["valid"]:
                row["length_excess"] = math.nan
            rows.append(row)
    return pd.DataFrame(rows)


def _q(x: pd.Series, q: float) -> float:
    x = x.dropna()
    return float(np.quantile(x, q)) if len(x) else math.nan


def summary(df: pd.DataFrame) -> pd.DataFrame:
    out = []
    for (fam, name), g in df.groupby(["family", "method"], sort=False):
        ex = g["length_excess"]
        out.append({"family": fam, "method": name, "n": len(g), "valid %": 100.0 * g["valid"].mean(),
                    "ref exact %": 100.0 * (g["reference_kind"] == "exact").mean(),
                    "ref feasible": int(g["reference_feasible"].sum()),
                    "median excess (m)": _q(ex, 0.5), "p90 excess (m)": _q(ex, 0.9), "max excess (m)": _q(ex, 1.0),
                    "false infeasible": int(g["false_infeasible"].sum()),
                    "infeasible": int((g["status"] == "infeasible").sum()),
                    "failed": int((g["status"] == "failed").sum())})
    return pd.DataFrame(out)


def _fmt(x) -> str:
    if isinstance(x, (bool, np.bool_)):
        return "yes" if x else "no"
    if isinstance(x, (float, np.floating)):
        return "—" if not math.isfinite(x) else (f"{x:.3g}" if abs(x) < 1000 else f"{x:.0f}")
    return str(x)


def _table(df: pd.DataFrame) -> str:
    lines = ["| " + " | ".join(df.columns) + " |", "|" + "---|" * len(df.columns)]
    for _, r in df.iterrows():
        lines.append("| " + " | ".join(_fmt(v) for v in r.values) + " |")
    return "\n".join(lines)


def worst(df: pd.DataFrame, k: int = 5) -> pd.DataFrame:
    cols = ["method", "family", "scenario", "kappa_max", "length_excess", "reference_kind", "clearance",
            "same_side", "turning", "ref_turning", "pieces", "offset_ratio"]
    parts = [g.nlargest(k, "length_excess")[cols] for _, g in df[df["valid"]].groupby("method", sort=False)]
    return pd.concat(parts)


def paper_iv() -> dict:
    """paper-IV: the reference's verdict, its witness clearance, and the largest extra margin (m) for which
    a witness is still found (bisection to 1 mm)."""
    sc = load_case("paper-IV")
    ref = reference(sc)
    o = sc.obstacles[0]
    lo, hi = 0.0, 2.0
    while hi - lo > 1e-3:
        mid = 0.5 * (lo + hi)
        grown = Scenario(sc.waypoints, [type(o)(o.center, o.radius, o.margin + mid)], sc.kappa_max)
        lo, hi = (mid, hi) if reference(grown).feasible else (lo, mid)
    return {"feasible": ref.feasible, "clearance": ref.path.clearance(sc.obstacles) if ref.path else math.nan,
            "max_clearance": lo + WITNESS_CLEARANCE, "length_ref": ref.length_ref, "kind": ref.kind}


def speed(n: int, seed: int, repeats: int = 5) -> dict:
    scenarios = generate("leg", n, seed=seed)
    per = []
    load0 = os.getloadavg()
    for sc in scenarios:
        reference(sc)  # untimed first call (caches, imports)
        ts = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            reference(sc)
            ts.append(time.perf_counter() - t0)
        per.append(statistics.median(ts))
    load1 = os.getloadavg()
    return {"n": n, "repeats": repeats, "median_ms": 1e3 * statistics.median(per),
            "p90_ms": 1e3 * float(np.quantile(per, 0.9)), "max_ms": 1e3 * max(per), "load_before": load0,
            "load_after": load1}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n-leg", type=int, default=300)
    ap.add_argument("--n-hard", type=int, default=100)
    ap.add_argument("--seed", type=int, default=SEED)
    ap.add_argument("--out", default="results")
    ap.add_argument("--speed", action="store_true", help="time the reference only")
    a = ap.parse_args(argv)
    if a.speed:
        print(speed(a.n_leg, a.seed))
        return
    t0 = time.perf_counter()
    df = run(a.n_leg, a.n_hard, a.seed)
    out = FsPath(a.out)
    out.mkdir(parents=True, exist_ok=True)
    df.to_csv(out / "reference-study.csv", index=False)
    print(_table(summary(df)))
    print(_table(worst(df)))
    print(paper_iv())
    print(f"{time.perf_counter() - t0:.0f} s, load {os.getloadavg()}")


if __name__ == "__main__":
    main()
