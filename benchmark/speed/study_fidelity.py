"""Route fidelity of every method on the default run's scenarios: replan each job of the default config in one
process (the jobs of ``benchmark/configs/default.toml``: paper, degenerate, 500 single, 100 lawnmower, 50
multi at seed 20261212) and record, per path, its status, length, the harness's metrics (``path_metrics``:
curvature, clearance, folds, ends, joints) and the route-fidelity columns (``benchmark.fidelity``); a path is
*valid* when ok, within the deciding groups' checks, G1 (position gap <= 1e-6 m, heading jump <= 1e-6 rad)
and ``route_following``. Also stores 401 points per path at fixed arc-length fractions, so that two runs
(two versions of the code, or two orders) can be compared path by path.

usage: python -m benchmark.speed.study_fidelity OUT.parquet [--repo DIR] [--limit N] [--methods a,b]
       python -m benchmark.speed.study_fidelity --summary BEFORE.parquet AFTER.parquet

``--repo DIR`` plans with the code of another checkout (put first on ``sys.path``); the metrics are always
this checkout's, so both versions are judged by the same criterion.
"""

from __future__ import annotations

import argparse
import sys
import time

FAMILIES = (("paper", 5), ("degenerate", 29), ("single", 500), ("lawnmower", 100), ("multi", 50))
METHODS = ("g2cbs-paper", "g2cbs", "dubins", "dubins-fillet", "casadi-bspline", "convex-bspline")
SEED = 20261212
G1_TOL = (1e-6, 1e-6)


def _judge(path, scenario) -> dict:
    import numpy as np
    import pandas as pd

    from benchmark.fidelity import fidelity_metrics
    from benchmark.metrics import path_metrics
    from benchmark.metrics.validity import invalid_reasons

    m = path_metrics(path, scenario)
    f = fidelity_metrics(path, scenario)
    df = pd.DataFrame([{**m, "status": "ok"}])
    reasons = [r for r in invalid_reasons(df).iloc[0].split(",") if r]
    if not (m["max_position_gap"] <= G1_TOL[0] and m["max_heading_jump"] <= G1_TOL[1]):
        reasons.append("continuity")
    if not f["route_following"]:
        reasons.append("route")
    S = np.linspace(0.0, 1.0, 401)
    xy = path.point_at(S * path.length)
    return {"length": path.length, "n_pieces": len(path), "max_waypoint_miss": f["max_waypoint_miss"],
            "waypoint_miss_excess": f["waypoint_miss_excess"], "route_following": f["route_following"],
            "route_departure_length": f["route_departure_length"], "invalid_reason": ",".join(reasons),
            "valid": not reasons, "xs": xy[:, 0].tolist(), "ys": xy[:, 1].tolist()}


def run(out: str, limit: int | None, names: tuple[str, ...]) -> None:
    import pandas as pd

    import methods
    from scenarios import make_scenario

    rows = []
    t0 = time.time()
    for name in names:
        m = methods.get_method(name)
        m.setup()
        for fam, n in FAMILIES:
            if fam == "multi" and not m.capabilities.multiple_obstacles:
                continue
            for i in range(n if limit is None else min(n, limit)):
                sc = make_scenario(fam, SEED, i)
                t = time.perf_counter()
                try:
                    r = m.plan(sc)
                    st, msg, p, info = r.status, r.message, r.path, r.info
                except Exception as e:  # recorded, as the harness does
                    st, msg, p, info = "raised", f"{type(e).__name__}: {e}", None, {}
                row = {"method": name, "family": fam, "index": i, "status": st, "message": str(msg)[:160],
                       "plan_time": time.perf_counter() - t, "route_length": float(sum(
                           ((sc.waypoints[k + 1] - sc.waypoints[k]) ** 2).sum() ** 0.5
                           for k in range(len(sc.waypoints) - 1)))}
                row.update(iterations=float(info.get("iterations", float("nan"))),
                           n_windows=float(len(info["windows"])) if isinstance(info.get("windows"), list) else
                           float("nan"))
                if p is not None:
                    row.update(_judge(p, sc))
                rows.append(row)
        print(name, f"{time.time() - t0:.1f} s", flush=True)
    pd.DataFrame(rows).to_parquet(out)


def summary(before: str, after: str) -> str:
    """Markdown: per method and family, valid % and the median length (over scenarios valid in both runs)."""
    import pandas as pd

    a, b = pd.read_parquet(before), pd.read_parquet(after)
    key = ["method", "family", "index"]
    m = a.merge(b, on=key, suffixes=("_a", "_b"))
    lines = ["| method | family | n | valid before | valid after | route-invalid before | after | "
             "median length before / after (m, valid in both) | n both |", "|---|---|---|---|---|---|---|---|---|"]
    for (meth, fam), g in list(m.groupby(["method", "family"], sort=False)) + \
            [((meth, "all"), g) for meth, g in m.groupby("method", sort=False)]:
        va, vb = g["valid_a"].fillna(False).astype(bool), g["valid_b"].fillna(False).astype(bool)
        ra = g["invalid_reason_a"].fillna("").str.contains("route")
        rb = g["invalid_reason_b"].fillna("").str.contains("route")
        both = g[va & vb]
        la = both["length_a"].median() if len(both) else float("nan")
        lb = both["length_b"].median() if len(both) else float("nan")
        lines.append(f"| {meth} | {fam} | {len(g)} | {100 * va.mean():.1f} % | {100 * vb.mean():.1f} % | "
                     f"{int(ra.sum())} | {int(rb.sum())} | {la:.2f} / {lb:.2f} | {len(both)} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", nargs="?")
    ap.add_argument("--repo")
    ap.add_argument("--limit", type=int)
    ap.add_argument("--methods")
    ap.add_argument("--summary", nargs=2)
    a = ap.parse_args(argv)
    if a.summary:
        print(summary(*a.summary))
        return
    if a.repo:
        sys.path.insert(0, a.repo)
        for mod in [k for k in sys.modules if k == "methods" or k.startswith(("methods.", "scenarios"))]:
            del sys.modules[mod]
    run(a.out, a.limit, tuple(a.methods.split(",")) if a.methods else METHODS)


if __name__ == "__main__":
    main()
