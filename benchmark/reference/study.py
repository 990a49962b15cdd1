"""Study: each method's length excess over the physical reference and its false "infeasible" verdicts.

    python -m benchmark.reference.study [--n-leg 300] [--n-hard 100] [--seed 20261212] [--out results]
    python -m benchmark.reference.study --speed [--n-leg 300]     # reference timing only

On ``leg`` and ``leg-hard`` scenarios it plans with every method of METHODS (defaults), judges each path with
the harness's flags (``benchmark.metrics.path_metrics``: curvature, clearance, fold, end poses within 1e-3)
plus the route-fidelity criterion, and compares valid paths with the reference. For every method it reports
the valid share, the median / p90 / max length excess (m, valid paths only), the false-infeasible count
(the method said infeasible or failed although the reference built a feasible path) and, for its largest
excesses, the facts that explain them: the clearance it keeps (padding), whether it passes the circle on
the reference's side, its total turning against the reference's (loops), how far it strays from the
reference's witness, the number of pieces. The output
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
from scipy.spatial import cKDTree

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


def _farthest(path, ref_path, step: float = 0.05) -> float:
    """The largest distance (m) from a point of ``path`` to the reference's witness (both sampled every
    ``step`` m: within step/2)."""
    return float(cKDTree(ref_path.sample(step)).query(path.sample(step))[0].max())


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
                    row["ref_distance"] = _farthest(res.path, ref.path)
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
    """Per family and method: valid share, the excess over the reference (valid paths), verdict counts."""
    out = []
    for (fam, name), g in df.groupby(["family", "method"], sort=False):
        ex = g["length_excess"]
        out.append({"family": fam, "method": name, "n": len(g), "valid %": 100.0 * g["valid"].mean(),
                    "ok, invalid": int(((g["status"] == "ok") & ~g["valid"]).sum()),
                    "median excess (m)": _q(ex, 0.5), "p90 excess (m)": _q(ex, 0.9), "max excess (m)": _q(ex, 1.0),
                    "false infeasible": int(g["false_infeasible"].sum()),
                    "infeasible": int((g["status"] == "infeasible").sum()),
                    "failed": int((g["status"] == "failed").sum())})
    return pd.DataFrame(out)


def by_kappa(df: pd.DataFrame, family: str = "leg") -> pd.DataFrame:
    """Median and p90 excess (m) of the valid paths per method and kappa_max on one family."""
    v = df[(df["family"] == family) & df["valid"]]
    rows = []
    for (name, k), g in v.groupby(["method", "kappa_max"], sort=False):
        ex = g["length_excess"]
        rows.append({"method": name, "kappa_max": k, "n valid": len(g), "median excess (m)": _q(ex, 0.5),
                     "p90 excess (m)": _q(ex, 0.9)})
    return pd.DataFrame(rows).sort_values(["method", "kappa_max"], kind="stable")


def cause(r) -> str:
    """A first reading of why a path is longer than the reference, from the facts measured on it."""
    notes = []
    if r["turning"] > r["ref_turning"] + 1.9 * math.pi:
        notes.append(f"loop: {r['turning'] - r['ref_turning']:.2f} rad more turning than the reference")
    elif r["turning"] > r["ref_turning"] + 0.5:
        notes.append(f"wanders: {r['turning'] - r['ref_turning']:.2f} rad more turning")
    if r["clearance"] > 0.1:
        notes.append(f"clearance padding: {r['clearance']:.2f} m from the circle")
    if r["same_side"] is False or r["same_side"] == 0:
        notes.append("passes on the far side")
    if not notes:
        notes.append(f"the reference's shape, {r['ref_distance']:.2f} m off it at most (its detour corners "
                     "and transitions)")
    return "; ".join(notes)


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


def worst(df: pd.DataFrame, k: int = 4) -> pd.DataFrame:
    """The largest excesses of each method over *exact* references (so the excess is the true one)."""
    cols = ["method", "family", "scenario", "kappa_max", "length_excess", "clearance", "same_side", "turning",
            "ref_turning", "ref_distance", "pieces"]
    v = df[df["valid"] & (df["reference_kind"] == "exact")]
    parts = []
    for _, g in v.groupby("method", sort=False):
        w = g.nlargest(k, "length_excess")[cols].copy()
        w["reading"] = [cause(r) for _, r in w.iterrows()]
        parts.append(w)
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


def write_markdown(df: pd.DataFrame, path: FsPath, conditions: str, piv: dict) -> None:
    refs = df.drop_duplicates("scenario")
    kinds = refs.groupby("family").agg(n=("scenario", "size"),
                                       exact=("reference_kind", lambda k: int((k == "exact").sum())),
                                       feasible=("reference_feasible", "sum"))
    text = [
        "# Length excess over the physical reference and false \"infeasible\" verdicts",
        "",
        "Generated by `python -m benchmark.reference.study` (" + conditions + "). Validity: the harness's flags "
        "(curvature, clearance, fold, end poses within 1e-3) and the route-fidelity criterion. Excess = length - "
        "`length_ref` over valid paths only; a false infeasible is a method's `infeasible`/`failed` on a "
        "scenario where the reference built a verified path with >= 1 cm clearance.",
        "",
        "## The references",
        "",
        _table(kinds.reset_index().rename(columns={"exact": "exact references", "feasible": "feasible (witness)"})),
        "",
        "Where the reference is a bound (not exact) the excess is measured against a lower bound, so it may "
        "overstate the method's true excess.",
        "",
        "## Per method and family",
        "",
        _table(summary(df)),
        "",
        "## Per kappa_max on `leg`",
        "",
        _table(by_kappa(df)),
        "",
        "## The largest excesses over exact references",
        "",
        _table(worst(df)),
        "",
        "## paper-IV",
        "",
        f"The paper calls case IV infeasible at kappa_max 0.5. Reference: feasible = {piv['feasible']}, witness "
        f"clearance {piv['clearance']:.4f} m (the witness keeps 1 cm by construction); a witness is still "
        f"found with the margin grown until the clearance reaches {piv['max_clearance']:.3f} m (bisection to "
        "1 mm; the start's left turning circle, centre (0, 2), passes sqrt(68) - 2 - 6 = 0.246 m outside the "
        f"safety circle). length_ref = {piv['length_ref']:.3f} m ({piv['kind']}).",
        "",
    ]
    path.write_text("\n".join(text))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n-leg", type=int, default=300)
    ap.add_argument("--n-hard", type=int, default=100)
    ap.add_argument("--seed", type=int, default=SEED)
    ap.add_argument("--out", default="results")
    ap.add_argument("--from-csv", help="rewrite the Markdown from a study CSV instead of planning again")
    ap.add_argument("--conditions", default="", help="run conditions to state (with --from-csv)")
    ap.add_argument("--speed", action="store_true", help="time the reference only")
    a = ap.parse_args(argv)
    if a.speed:
        print(speed(a.n_leg, a.seed))
        return
    out = FsPath(a.out)
    out.mkdir(parents=True, exist_ok=True)
    if a.from_csv:
        df = pd.read_csv(a.from_csv)
        conditions = a.conditions
    else:
        t0, load0 = time.perf_counter(), os.getloadavg()
        df = run(a.n_leg, a.n_hard, a.seed)
        df.to_csv(out / "reference-study.csv", index=False)
        conditions = (f"{a.n_leg} leg + {a.n_hard} leg-hard scenarios, seed {a.seed}, one process, "
                      f"{time.perf_counter() - t0:.0f} s, load average {load0[0]:.1f} before / "
                      f"{os.getloadavg()[0]:.1f} after")
    write_markdown(df, out / "reference-study.md", conditions, paper_iv())
    print((out / "reference-study.md").read_text())


if __name__ == "__main__":
    main()
