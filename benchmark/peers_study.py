"""The peers study: the independent peers against the G2CBS family on the ``single`` family.

    python -m benchmark.peers_study [--n 100] [--seed 20261212] [--out results/peers-study.md]

For each scenario and each method (every registered method at its defaults, plus the peers' budget variants
of ``VARIANTS``), one plan on a fresh scenario after ``setup()`` (timed: the plan time a user sees on a new
scenario), in one process, sequentially. Per row: the harness's metrics (``benchmark.metrics.path_metrics``),
*valid* = today's checks (ok, curvature, safety circle, obstacle, fold, end poses within 1e-3 m / rad) plus
G1 continuity (joint gaps <= 1e-6 m, heading jumps <= 1e-6 rad) and the route-fidelity criterion of
``benchmark.fidelity`` (``route_following``: every checked waypoint within cut(gamma, kappa) + w of the path;
w the largest safety radius). Per method: valid %, length excess over the best valid path of the same scenario
among all methods (median, p90, m), first-plan time (median, p95), G2 share of valid paths, and the share of
scenarios (both ok) where it passes the obstacle on the other side from ``g2cbs``.

Writes the Markdown table (with the run's conditions) to ``--out`` and the rows to the same name with
``.json``. Units: metres, seconds.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path as FsPath
from typing import Any

import numpy as np

import methods
from benchmark.fidelity import fidelity_metrics
from benchmark.metrics import path_metrics
from methods.spline.window import point_at_station, project_to_route
from scenarios import Scenario, make_scenario

__all__ = ["VARIANTS", "PEERS", "pass_side", "evaluate", "summarise", "main"]

PEERS = ("ompl-rrtstar", "ompl-bitstar", "clothoid-g2")
#: the budgets of benchmark/configs/peers.toml ("1 s" per query, calibrated on this machine type)
VARIANTS: tuple[tuple[str, dict[str, Any]], ...] = (
    ("ompl-rrtstar", {"budget": 1300}),
    ("ompl-bitstar", {"budget": 3300}),
)
END_TOL = (1e-3, 1e-3)  # m, rad
G1_TOL = (1e-6, 1e-6)  # m, rad
G2_TOL = 1e-6  # x kappa_max


def pass_side(path, sc: Scenario) -> int:
    """+1 when the path's point nearest the (first) obstacle's centre lies left of the centre, seen along the
    route leg nearest the centre; -1 right; 0 without obstacles."""
    if not sc.obstacles:
        return 0
    c = sc.obstacles[0].center
    s, _ = path.project(c)
    q = path.point_at(s)[0]
    st, _ = project_to_route(sc.waypoints, c)
    _, leg = point_at_station(sc.waypoints, float(st[0]))
    u = sc.waypoints[leg + 1] - sc.waypoints[leg]
    cr = u[0] * (q[1] - c[1]) - u[1] * (q[0] - c[0])
    return 1 if cr > 0 else (-1 if cr < 0 else 0)


def _valid(m: dict, fid: dict) -> tuple[bool, str]:
    checks = (("kappa", m["kappa_violation"]), ("clearance", m["safety_violation"] or m["collision"]),
              ("fold", m["folds"]),
              ("ends", not (m["start_pos_error"] <= END_TOL[0] and m["end_pos_error"] <= END_TOL[0]
                            and m["start_heading_error"] <= END_TOL[1] and m["end_heading_error"] <= END_TOL[1])),
              ("gap", not m["max_position_gap"] <= G1_TOL[0]), ("corner", not m["max_heading_jump"] <= G1_TOL[1]),
              ("route", not fid["route_following"]))
    bad = [name for name, failed in checks if failed]
    return not bad, ",".join(bad)


def evaluate(label: str, inst, sc: Scenario) -> dict[str, Any]:
    """One row: the first plan of ``sc`` by the set-up ``inst``, timed, and its verdicts."""
    c0, t0 = time.process_time(), time.perf_counter()
    r = inst.plan(sc)
    dt, dc = time.perf_counter() - t0, time.process_time() - c0
    row: dict[str, Any] = {"method": label, "scenario": sc.name, "status": r.status, "message": r.message[:200],
                           "plan_time": dt, "plan_cpu": dc, "valid": False, "invalid_reason": r.status}
    if r.status != "ok":
        return row
    m = path_metrics(r.path, sc)
    fid = fidelity_metrics(r.path, sc)
    ok, why = _valid(m, fid)
    g2 = ok and m["max_kappa_jump"] <= G2_TOL * sc.kappa_max
    row.update(valid=ok, invalid_reason=why, length=m["length"], clearance=m["clearance_safety"], g2=g2,
               side=pass_side(r.path, sc), **{k: (bool(v) if k == "route_following" else float(v))
                                              for k, v in fid.items()})
    if "queries" in r.info:
        row["checks"] = sum(q.get("checks", 0) for q in r.info["queries"])
    return row


def _q(v, p) -> float:
    return float(np.percentile(v, p)) if len(v) else math.nan


def summarise(rows: list[dict]) -> list[dict]:
    """Per method: n, valid %, excess over the scenario's best valid length (median, p90), first-plan time
    (median, p95), G2 share of valid rows, other side from g2cbs (both valid)."""
    best: dict[str, float] = {}
    for r in rows:
        if r["valid"]:
            best[r["scenario"]] = min(best.get(r["scenario"], math.inf), r["length"])
    ref = {r["scenario"]: r.get("side") for r in rows if r["method"] == "g2cbs" and r["status"] == "ok"}
    out = []
    for label in dict.fromkeys(r["method"] for r in rows):
        g = [r for r in rows if r["method"] == label]
        v = [r for r in g if r["valid"]]
        exc = np.array([r["length"] - best[r["scenario"]] for r in v])
        t = np.array([r["plan_time"] for r in g])
        c = np.array([r["plan_cpu"] for r in g])
        both = [r for r in g if r["status"] == "ok" and r["scenario"] in ref and ref[r["scenario"]] != 0]
        other = sum(r["side"] != ref[r["scenario"]] for r in both)
        reasons: dict[str, int] = {}
        for r in g:
            if not r["valid"]:
                for why in r["invalid_reason"].split(","):
                    reasons[why] = reasons.get(why, 0) + 1
        out.append({"method": label, "n": len(g), "valid_pct": 100.0 * len(v) / len(g),
                    "excess_median": _q(exc, 50), "excess_p90": _q(exc, 90),
                    "time_median": _q(t, 50), "time_p95": _q(t, 95), "cpu_median": _q(c, 50), "cpu_p95": _q(c, 95),
                    "g2_pct": 100.0 * sum(r["g2"] for r in v) / len(v) if v else math.nan,
                    "other_side": other, "other_side_n": len(both), "invalid": reasons})
    return out


def _version(pkg: str) -> str:
    try:
        return metadata.version(pkg)
    except metadata.PackageNotFoundError:
        return "not installed"


def _markdown(summary: list[dict], cond: dict) -> str:
    lines = ["# Peers study: independent planners against the G2CBS family", "",
             f"{cond['n']} `single` scenarios (seed {cond['seed']}); every method plans each scenario once after "
             "`setup()` (the plan time of a new scenario), sequentially in one process. *Valid* = today's harness "
             "checks (curvature, safety circle, fold, end poses within 1e-3 m / rad) + G1 continuity (1e-6 m, "
             "1e-6 rad) + the route-fidelity criterion of issue 13 (checked waypoints within cut(gamma, kappa) "
             "+ w, w = the largest safety radius). Excess: length minus the shortest valid path of the same "
             "scenario among all rows (m). Times: wall and process CPU time of the one plan (the machine is shared: "
             "CPU time is the steadier figure). Other side: scenarios where both this method and `g2cbs` return a "
             "path (ok) and this one passes the obstacle on the other side.", "",
             f"Conditions: {cond['host']}; {cond['cpus']} CPUs shared with other work, load average "
             f"{cond['load_before']} before and {cond['load_after']} after; Python {cond['python']}, ompl "
             f"{cond['ompl']}, pyclothoids {cond['pyclothoids']}; {cond['date']}; wall time {cond['wall']:.0f} s.",
             "", "| method | n | valid % | excess median (m) | excess p90 (m) | wall median (s) | wall p95 (s) | "
             "CPU median (s) | CPU p95 (s) | G2 % of valid | other side from g2cbs | invalid (reason: count) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for s in summary:
        inv = ", ".join(f"{k}: {v}" for k, v in sorted(s["invalid"].items())) or "-"
        lines.append(f"| `{s['method']}` | {s['n']} | {s['valid_pct']:.0f} | {s['excess_median']:.3g} | "
                     f"{s['excess_p90']:.3g} | {s['time_median']:.3g} | {s['time_p95']:.3g} | {s['cpu_median']:.3g} | "
                     f"{s['cpu_p95']:.3g} | {s['g2_pct']:.0f} | "
                     f"{s['other_side']} of {s['other_side_n']} | {inv} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=100, help="scenarios of the single family")
    ap.add_argument("--seed", type=int, default=20261212)
    ap.add_argument("--out", default="results/peers-study.md")
    ap.add_argument("--methods", nargs="*", default=None, help="registry names (default: all)")
    args = ap.parse_args(argv)
    names = args.methods or [n for n in methods.available() if not n.startswith("test-")]
    insts = [(n, methods.get_method(n)) for n in names]
    insts += [(methods.get_method(n, **p).label, methods.get_method(n, **p)) for n, p in VARIANTS if n in names]
    for _, inst in insts:
        inst.setup()
    cond = {"n": args.n, "seed": args.seed, "host": platform.platform(), "cpus": os.cpu_count(),
            "load_before": " / ".join(f"{x:.1f}" for x in os.getloadavg()), "python": platform.python_version(),
            "ompl": _version("ompl"), "pyclothoids": _version("pyclothoids"),
            "date": datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")}
    t0 = time.perf_counter()
    rows = []
    for i in range(args.n):
        sc = make_scenario("single", seed=args.seed, index=i)
        for label, inst in insts:
            rows.append(evaluate(label, inst, sc))
        print(f"\r{i + 1}/{args.n} scenarios", end="", file=sys.stderr, flush=True)
    print(file=sys.stderr)
    cond["wall"] = time.perf_counter() - t0
    cond["load_after"] = " / ".join(f"{x:.1f}" for x in os.getloadavg())
    summary = summarise(rows)
    out = FsPath(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(_markdown(summary, cond), encoding="utf-8")
    out.with_suffix(".json").write_text(json.dumps({"conditions": cond, "summary": summary, "rows": rows},
                                                   indent=1, default=float), encoding="utf-8")
    print(out.read_text(encoding="utf-8"))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
