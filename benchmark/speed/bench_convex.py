"""Speed and outcome of ``convex-bspline`` on the ``single`` family, against ``g2cbs`` (success) and
``casadi-bspline`` (length).

    .venv/bin/python -m benchmark.speed.bench_convex --n 200 --seed 0 --repeats 5 [--json FILE]

Measured, single thread (BLAS/OpenMP pinned to one thread), on this machine:

* setup: building the default-shape DPP program (fresh instance, ``setup()``), median of ``--setup-repeats``;
* plan: ``plan()`` per scenario, one warm-up call then ``--repeats`` timed calls, the median per scenario,
  then the median (and quartiles) over scenarios; also the time inside ``problem.solve`` per re-solve of the
  cached program (``info["solve_times"]``) and its count per plan;
* success: statuses of convex-bspline and g2cbs on the same scenarios;
* length: convex-bspline / casadi-bspline full-path length on the scenarios both solve.

Every ok path of convex-bspline is re-checked (exact max curvature <= kappa_max (1 + 1e-9), exact clearance
>= -1e-9 m); the count of violations is reported (it must be 0). The load average is recorded: the machine
is shared with other agents, so the timings are upper bounds of what an idle machine gives.
"""

from __future__ import annotations

import argparse
import collections
import datetime as _dt
import json
import math
import os
import platform
import statistics
import subprocess
import time

import numpy as np

from benchmark.harness.timing import pin_threads


def _quartiles(xs):
    if not xs:
        return (math.nan, math.nan, math.nan)
    q = np.percentile(np.asarray(xs, float), [25, 50, 75])
    return tuple(float(v) for v in q)


def _try_method(name: str):
    from methods import get_method

    try:
        m = get_method(name)
        return m, ""
    except Exception as e:  # noqa: BLE001 - a peer method not written yet is reported as missing
        return None, f"{type(e).__name__}: {e}"


def _time_convex(m, scenarios, repeats: int) -> dict:
    """Each scenario: one warm-up plan (also builds any other shape, e.g. a retry's), then ``repeats`` timed
    plans; the per-scenario medians, the solver's own times, statuses, lengths and the re-verified violations."""
    from methods.spline.common import CLEARANCE_TOL as CLEARANCE_ATOL
    from methods.spline.common import KAPPA_RTOL

    r = {"plan_ms": [], "solve_ms": [], "n_solves": [], "status": collections.Counter(), "lengths": {},
         "violations": 0, "n_ctrl": [], "ref_ms": [], "messages": collections.Counter()}
    for i, sc in enumerate(scenarios):
        res = m.plan(sc)
        ts = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            res = m.plan(sc)
            ts.append(time.perf_counter() - t0)
        r["plan_ms"].append(1e3 * statistics.median(ts))
        r["status"][res.status] += 1
        st = res.info.get("solve_times", [])
        if "reference_time" in res.info:
            r["ref_ms"].append(1e3 * res.info["reference_time"])
        r["solve_ms"] += [1e3 * t for t in st]
        r["n_solves"].append(len(st))
        if res.status == "ok":
            r["lengths"][i] = res.path.length
            r["n_ctrl"].append(res.info["n_ctrl"])
            kmax = res.path.max_curvature()
            clear = res.path.clearance(sc.obstacles)
            if kmax > sc.kappa_max * (1 + KAPPA_RTOL) or clear < -CLEARANCE_ATOL:
                r["violations"] += 1
        else:
            r["messages"][res.message.split(";")[0][:90]] += 1
    return r


def _peers(scenarios) -> dict:
    """Status, ok lengths and median plan time (one untimed-warm-up-free call each) of the peer methods."""
    peers = {}
    for name in ("g2cbs", "casadi-bspline"):
        pm, why = _try_method(name)
        if pm is None:
            peers[name] = {"missing": why}
            continue
        pst, plen, pt = collections.Counter(), {}, []
        for i, sc in enumerate(scenarios):
            t0 = time.perf_counter()
            try:
                r = pm.plan(sc)
            except Exception as e:  # noqa: BLE001 - a peer's crash is its own result
                pst[f"raised {type(e).__name__}"] += 1
                continue
            pt.append(time.perf_counter() - t0)
            pst[r.status] += 1
            if r.status == "ok":
                plen[i] = r.path.length
        peers[name] = {"status": dict(pst), "lengths": plen, "plan_ms_median": 1e3 * statistics.median(pt)
                       if pt else math.nan}
    return peers


def _compare(n: int, lengths: dict, peers: dict) -> dict:
    out = {}
    g = peers.get("g2cbs", {})
    if "status" in g:
        both = [i for i in range(n) if i in lengths and i in g["lengths"]]
        out["g2cbs"] = {"status": g["status"], "plan_ms_median": g["plan_ms_median"],
                        "convex_only": sum(1 for i in lengths if i not in g["lengths"]),
                        "g2cbs_only": sum(1 for i in g["lengths"] if i not in lengths),
                        "length_ratio_convex_over_g2cbs": _quartiles([lengths[i] / g["lengths"][i] for i in both])}
    else:
        out["g2cbs"] = g
    c = peers.get("casadi-bspline", {})
    if "status" in c:
        both = [i for i in range(n) if i in lengths and i in c["lengths"]]
        ratios = [lengths[i] / c["lengths"][i] for i in both]
        out["casadi-bspline"] = {"status": c["status"], "plan_ms_median": c["plan_ms_median"], "both_ok": len(both),
                                 "length_ratio_convex_over_casadi": _quartiles(ratios),
                                 "length_ratio_mean": float(np.mean(ratios)) if ratios else math.nan,
                                 "length_ratio_max": float(np.max(ratios)) if ratios else math.nan}
    else:
        out["casadi-bspline"] = c
    return out


def run(n: int, seed: int, repeats: int, setup_repeats: int, params: dict | None = None) -> dict:
    pin_threads()
    from methods import get_method
    from scenarios.families import generate

    scenarios = generate("single", n, seed)
    setups = []
    for _ in range(setup_repeats):
        m = get_method("convex-bspline", **(params or {}))
        t0 = time.perf_counter()
        m.setup()
        setups.append(time.perf_counter() - t0)
    m._ready = True
    r = _time_convex(m, scenarios, repeats)
    peers = _peers(scenarios)
    out = {
        "when": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "commit": subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                                 text=True).stdout.strip(),
        "python": platform.python_version(), "cpus": os.cpu_count(), "load_avg": os.getloadavg(),
        "n": n, "seed": seed, "repeats": repeats, "params": params or {}, "label": m.label,
        "n_ctrl_quartiles": _quartiles(r["n_ctrl"]),
        "setup_ms": [1e3 * t for t in setups],
        "plan_ms_quartiles": _quartiles(r["plan_ms"]), "solve_ms_quartiles": _quartiles(r["solve_ms"]),
        "reference_ms_quartiles": _quartiles(r["ref_ms"]),
        "solves_per_plan": dict(collections.Counter(r["n_solves"])),
        "status": dict(r["status"]), "violations": r["violations"], "messages": dict(r["messages"]),
    }
    out.update(_compare(n, r["lengths"], peers))
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--setup-repeats", type=int, default=5)
    ap.add_argument("--json", default=None, help="write the raw figures here")
    ap.add_argument("--param", action="append", default=[], metavar="K=V",
                    help="a convex-bspline parameter (numbers parsed as such), repeatable")
    a = ap.parse_args(argv)
    params = {}
    for kv in a.param:
        k, v = kv.split("=", 1)
        try:
            params[k] = int(v)
        except ValueError:
            try:
                params[k] = float(v)
            except ValueError:
                params[k] = v
    out = run(a.n, a.seed, a.repeats, a.setup_repeats, params)
    text = json.dumps(out, indent=1, default=float)
    print(text)
    if a.json:
        with open(a.json, "w") as f:
            f.write(text + "\n")


if __name__ == "__main__":
    main()
