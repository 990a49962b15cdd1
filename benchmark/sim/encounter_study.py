"""The encounter study for the note (issue 16): which method avoids an obstacle first seen at range D, flown by
the vehicle, and how short may D be; and whether a G2 path tracks better than a G1 one at a flyable kappa_max.

    .venv/bin/python -m benchmark.sim.encounter_study [--n 50] [--seed 0] [--out results/encounter-study.md]

Scenarios: ``--n`` of the ``encounter`` family (seed ``--seed``) and the paper's five cases scaled to the
vehicle (``encounter_cases``). Every method over the sonar ranges ``--ranges``; the default encounter settings
(``docs/encounter.md``). The rows go to ``--rows`` (parquet). The tracking comparison repeats the longest range with
the autopilot's curvature feed-forward off (the textbook LOS loop), where curvature jumps show more.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import subprocess
import time
from pathlib import Path as FsPath

import numpy as np
import pandas as pd

from methods import Capabilities, Method, PlanResult
from methods.g2cbs import smooth
from scenarios.families import generate

from .encounter_cases import scaled_paper_cases
from .encounter_metrics import required_range, success_by_range, sweep_ranges


class HoldCourse(Method):
    """The baseline that never replans: it flies the G2CBS-smoothed route whatever the sonar sees (its
    successes are the scenarios whose route misses every physical circle). Not registered: study only."""

    name = "hold-course"
    capabilities = Capabilities(multiple_obstacles=True, continuity="G2")

    def _plan(self, scenario):
        if not scenario.obstacles:
            return PlanResult("ok", smooth(scenario.waypoints, scenario.kappa_max), "the G2CBS-smoothed route")
        return PlanResult("infeasible", message="baseline: never replans, holds its course")


METHODS = ("g2cbs", "g2cbs-paper", "casadi-bspline", "convex-bspline", "dubins-fillet", "dubins")
G2 = ("g2cbs", "casadi-bspline", "convex-bspline")
G1 = ("dubins-fillet", "dubins")
RANGES = (10.0, 15.0, 20.0, 30.0, 45.0, 60.0, 90.0)


def _fmt_range(x: float) -> str:
    return "> max" if math.isinf(x) else f"{x:g} m"


def range_table(df: pd.DataFrame, ranges) -> list[str]:
    """Required detection range and success (k/n, Wilson 95 %) at each range, per method."""
    s = success_by_range(df.to_dict("records"))
    ss = success_by_range(df.to_dict("records"), "success_safety")
    req, req_s = required_range(s), required_range(ss)
    head = "| method | required D (track clear of the obstacle) | required D (clear of the safety circle) | " + \
        " | ".join(f"D = {D:g} m" for D in ranges) + " |"
    out = [head, "|" + "---|" * (3 + len(ranges))]
    for m in sorted(req, key=lambda k: (req[k], k)):
        cells = []
        for D in ranges:
            r = next((x for x in s if x["method"] == m and x["sonar_range"] == D), None)
            cells.append("–" if r is None else
                         f"{r['successes']}/{r['n']} ({100 * r['low']:.0f}–{100 * r['high']:.0f} %)")
        out.append(f"| {m} | {_fmt_range(req[m])} | {_fmt_range(req_s[m])} | " + " | ".join(cells) + " |")
    return out


def first_plan_table(df: pd.DataFrame, ranges) -> list[str]:
    """Share of encounters whose first plan was ok, per method and range, and the commonest failure."""
    out = ["| method | " + " | ".join(f"D = {D:g} m" for D in ranges) + " | commonest first-plan failure |",
           "|" + "---|" * (2 + len(ranges))]
    for m, g in df.groupby("method"):
        cells = []
        for D in ranges:
            h = g[g["sonar_range"] == D]
            cells.append(f"{100 * (h['first_plan_status'] == 'ok').mean():.0f} %" if len(h) else "–")
        bad = g[(g["first_plan_status"] != "ok") & (g["first_plan_status"] != "")]
        why = bad["first_plan_status"].value_counts()
        common = f"{why.index[0]} ({int(why.iloc[0])} runs)" if len(why) else "–"
        out.append(f"| {m} | " + " | ".join(cells) + f" | {common} |")
    return out


def paper_table(df: pd.DataFrame, ranges) -> list[str]:
    out = ["| case | method | success at D = " + ", ".join(f"{D:g}" for D in ranges) + " m | required D | range to "
           "the obstacle at the start (m) |", "|---|---|---|---|---|"]
    for (case, m), g in df.groupby(["scenario", "method"], sort=True):
        marks = "".join("✓" if bool(g[g["sonar_range"] == D]["success"].any()) else "✗" for D in ranges)
        req = required_range(success_by_range(g.to_dict("records")))[m]
        out.append(f"| {case} | {m} | {marks} | {_fmt_range(req)} | {g['start_range'].iloc[0]:.1f} |")
    return out


def premise_table(df: pd.DataFrame, label: str) -> list[str]:
    """Track errors of G2 against G1 methods on the scenarios every one of them flew with success."""
    ok = df[df["success"] & (df["n_replans"] >= 1)]
    methods = [m for m in (*G2, *G1) if m in set(ok["method"])]
    counts = ok.groupby("scenario")["method"].nunique()
    common = counts[counts == len(methods)].index
    sub = ok[ok["scenario"].isin(common)]
    out = [f"{label}: the {len(common)} scenarios that all of {', '.join(methods)} avoided (one replan or more).",
           "", "| method | class | max cross-track error median / p90 (m) | RMS cross-track error median (m) | "
           "rudder saturated (mean share) | extra distance median (m) |", "|---|---|---|---|---|---|"]
    for m in methods:
        g = sub[sub["method"] == m]
        if not len(g):
            continue
        out.append(f"| {m} | {'G2' if m in G2 else 'G1'} | {g['max_cte'].median():.3f} / "
                   f"{g['max_cte'].quantile(0.9):.3f} | {g['rms_cte'].median():.4f} | "
                   f"{g['rudder_saturation'].mean():.3f} | {g['extra_distance'].median():.1f} |")
    out += ["", "Paired (same scenario): median of the G2 method's error minus the G1 method's, and the share of "
            "scenarios where the G2 path was tracked more closely.", "",
            "| G2 method | G1 method | Δ max error median (m) | G2 smaller (max) | Δ RMS median (m) | "
            "G2 smaller (RMS) |",
            "|---|---|---|---|---|---|"]
    piv = sub.pivot_table(index="scenario", columns="method", values=["max_cte", "rms_cte"])
    for a in (m for m in G2 if m in methods):
        for b in (m for m in G1 if m in methods):
            dmax = piv["max_cte"][a] - piv["max_cte"][b]
            drms = piv["rms_cte"][a] - piv["rms_cte"][b]
            out.append(f"| {a} | {b} | {dmax.median():+.3f} | {100 * (dmax < 0).mean():.0f} % | "
                       f"{drms.median():+.4f} | {100 * (drms < 0).mean():.0f} % |")
    return out


def _start_range(scenarios) -> dict[str, float]:
    out = {}
    for sc in scenarios:
        o = min(sc.obstacles, key=lambda q: float(np.hypot(*(q.center - sc.waypoints[0]))) - q.radius)
        out[sc.name] = float(np.hypot(*(o.center - sc.waypoints[0]))) - o.radius
    return out


def _commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                              check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=50)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--ranges", type=float, nargs="+", default=list(RANGES))
    ap.add_argument("--methods", nargs="+", default=list(METHODS))
    ap.add_argument("--out", default="results/encounter-study.md")
    ap.add_argument("--rows", default="results/encounter-study.parquet", help="every row (parquet)")
    args = ap.parse_args(argv)
    t0 = time.time()
    fam = generate("encounter", args.n, seed=args.seed)
    paper = scaled_paper_cases()

    def progress(done, total):
        print(f"  {done}/{total} (method, scenario) pairs, {time.time() - t0:.0f} s", flush=True)

    rows = sweep_ranges([*args.methods, HoldCourse()], fam + paper, args.ranges, progress=progress)
    longest = max(args.ranges)
    ff_off = sweep_ranges([m for m in args.methods if m in (*G2, *G1)], fam, [longest], {"feedforward": False},
                          progress=progress)
    df = pd.DataFrame(rows)
    df["start_range"] = df["scenario"].map(_start_range(fam + paper))
    FsPath(args.rows).parent.mkdir(parents=True, exist_ok=True)
    pd.concat([df.assign(feedforward=True), pd.DataFrame(ff_off).assign(feedforward=False)]).to_parquet(
        args.rows, index=False)
    enc, pap = df[df["family"] == "encounter"], df[df["family"] == "paper"]
    v_rmin = fam[0].meta["min_turn_radius"]
    load = os.getloadavg()
    lines = [
        "# The encounter: required detection range per method, and G2 against G1 in the vehicle's track", "",
        f"Generated by `python -m benchmark.sim.encounter_study --n {args.n} --seed {args.seed}` at commit "
        f"{_commit()} on {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} ({time.time() - t0:.0f} s; load "
        f"average {load[0]:.2f} / {load[1]:.2f} / {load[2]:.2f} at the end). Rows: `{args.rows}`.", "",
        f"Setting: the REMUS-100-class vehicle (R_min = {v_rmin:.1f} m, U = 1.67 m/s), κmax = 1/(1.25 R_min) = "
        f"{fam[0].kappa_max:.4f} 1/m; forward-looking sonar ±65°, 4 pings/s, no noise; planning latency 0.5 s "
        f"(fixed); a failed plan holds the course and is retried every 2 s (at most 20 plans); LOS lookahead 10 m "
        f"with curvature feed-forward. Success: the mission finishes within its time limit and the *track* never "
        f"enters an obstacle's physical circle. The required detection range is the shortest D of the sweep at "
        f"which a method succeeds in ≥ 95 % of the scenarios, there and at every longer D.", "",
        f"## `encounter` family ({args.n} scenarios, one obstacle of radius 3-30 m, margin 4 m)", "",
        *range_table(enc, args.ranges), "",
        "Cells: successes / scenarios (95 % Wilson interval). `hold-course` is the baseline that never replans "
        "(it flies the G2CBS-smoothed route): its successes are the scenarios whose route misses the physical "
        "circle (the route always crosses the safety circle, not always the obstacle). First plan ok, by range:",
        "",
        *first_plan_table(enc, args.ranges), "",
        "## The paper's five cases scaled to the vehicle", "",
        "Every length × f (f = 9.49, 19 for Case V) so that κmax is the family's. The obstacle is close to the "
        "start in these cases: where the range to it at the start is below D the sonar sees it at once, at less "
        "than D.", "", *paper_table(pap, args.ranges), "",
        "## Does a G2 path track better than a G1 one at a flyable κmax?", "",
        *premise_table(enc[enc["sonar_range"] == longest], f"D = {longest:g} m, curvature feed-forward on"), "",
        *premise_table(pd.DataFrame(ff_off), f"D = {longest:g} m, curvature feed-forward off"), "",
        f"Conditions: Python {platform.python_version()}, numpy {np.__version__}; 2 cores shared with other "
        "agents' jobs; deterministic outcomes (fixed latency; plan times are measured but decide nothing).", ""]
    FsPath(args.out).write_text("\n".join(lines))
    print(f"wrote {args.out} and {args.rows} in {time.time() - t0:.0f} s")


if __name__ == "__main__":
    main()
