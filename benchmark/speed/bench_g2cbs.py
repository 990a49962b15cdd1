"""Speed of the corrected G2CBS strategy (method ``g2cbs``), and what ``d_policy="max-fit"`` changes.

    .venv/bin/python -m benchmark.speed.bench_g2cbs [--n 200] [--repeats 7] [--clock wall|cpu] [--seed 0]
                                              [--json results/bench_g2cbs.json]

Timing (single thread: BLAS/OpenMP pinned to one thread): for each scenario one untimed warm-up ``plan()``,
then ``--repeats`` timed calls; the median per scenario, then the median (and 90th percentile) over the
scenarios of a set. Sets: the paper's cases I-V; ``--n`` scenarios of the ``single`` family (one obstacle,
``scenarios.families``), split into those whose route the obstacle blocks (a detour is designed) and those
it does not (the route is smoothed and certified only); ``--n`` of the ``multi`` family. The returned
``Path`` is lazy (arc lengths are computed on first use, by whoever grades it), so the figures are the
construction, certification and piece building. ``--clock cpu`` uses ``time.process_time`` (this process's
CPU time), less sensitive to other processes taking the cores. The load average is printed: the machine is
shared with other agents, so the figures are upper bounds of what an idle machine gives.

max-fit (``--n`` ``single`` scenarios where both policies are ok): path length ratio max-fit / min, peak
curvature ratio, and the ratio of the largest |dkappa/ds| (exact per piece), with how often the max-fit d
could be kept (it is pulled back to the minimum d when the clearance certificate fails for it).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time

import numpy as np

CLOCK = {"wall": time.perf_counter, "cpu": time.process_time}


def _time_plans(method, scenarios, repeats: int, clock) -> list[tuple[float, str]]:
    out = []
    for s in scenarios:
        method.plan(s)  # warm-up
        ts = []
        r = None
        for _ in range(repeats):
            t0 = clock()
            r = method.plan(s)
            ts.append(clock() - t0)
        out.append((statistics.median(ts), r.status, bool(r.info.get("groups"))))
    return out


def _summary(rows) -> dict:
    if not rows:
        return {"n": 0}
    t = np.array([r[0] for r in rows]) * 1e6
    return {"n": len(rows), "median_us": float(np.median(t)), "p90_us": float(np.percentile(t, 90)),
            "min_us": float(np.min(t)), "ok": sum(r[1] == "ok" for r in rows)}


def bench_speed(n: int, repeats: int, seed: int, clock) -> dict:
    from methods import get_method
    from scenarios import case_names, load_case
    from scenarios.families import generate

    m = get_method("g2cbs")
    m.setup()
    cases = [load_case(c) for c in case_names()]
    single = generate("single", n, seed)
    multi = generate("multi", n, seed)
    out = {"paper_cases": {}}
    for s, row in zip(cases, _time_plans(m, cases, repeats, clock), strict=True):
        out["paper_cases"][s.name] = {"median_us": row[0] * 1e6, "status": row[1]}
    rows = _time_plans(m, single, repeats, clock)
    out["single_all"] = _summary(rows)
    out["single_detour"] = _summary([r for r in rows if r[2]])
    out["single_no_detour"] = _summary([r for r in rows if not r[2] and r[1] == "ok"])
    out["single_infeasible"] = _summary([r for r in rows if r[1] != "ok"])
    out["multi_all"] = _summary(_time_plans(m, multi, max(3, repeats // 2), clock))
    return out


def bench_max_fit(n: int, seed: int) -> dict:
    from methods import get_method
    from scenarios.families import generate

    a, b = get_method("g2cbs"), get_method("g2cbs", d_policy="max-fit")
    L, K, dK, kept = [], [], [], 0
    for s in generate("single", n, seed):
        ra, rb = a.plan(s), b.plan(s)
        if not (ra.success and rb.success):
            continue
        L.append(rb.path.length / ra.path.length)
        K.append(rb.path.max_curvature() / ra.path.max_curvature())
        dK.append(rb.path.max_curvature_rate() / ra.path.max_curvature_rate())
        kept += rb.info.get("d_policy_applied") == "max-fit"
    def q(x):
        x = np.array(x)
        return {"median": float(np.median(x)), "p10": float(np.percentile(x, 10)),
                "p90": float(np.percentile(x, 90)), "min": float(x.min()), "max": float(x.max())}
    return {"n": len(L), "max_fit_kept": kept, "length_ratio": q(L), "peak_kappa_ratio": q(K),
            "peak_dkappa_ds_ratio": q(dK)}


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=200, help="scenarios per random family")
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--clock", choices=sorted(CLOCK), default="wall")
    ap.add_argument("--no-max-fit", action="store_true", help="skip the max-fit comparison")
    ap.add_argument("--json", default=None, help="also write the figures to this file")
    args = ap.parse_args(argv)
    from benchmark.harness.timing import pin_threads

    pin_threads()
    load0 = os.getloadavg()
    speed = bench_speed(args.n, args.repeats, args.seed, CLOCK[args.clock])
    load1 = os.getloadavg()
    out = {"speed": speed, "clock": args.clock, "repeats": args.repeats, "seed": args.seed,
           "python": platform.python_version(), "numpy": np.__version__,
           "machine": platform.processor() or platform.machine(), "cpus": os.cpu_count(),
           "loadavg_before": load0, "loadavg_after": load1}
    if not args.no_max_fit:
        out["max_fit"] = bench_max_fit(args.n, args.seed)
    print(json.dumps(out, indent=1))
    if args.json:
        os.makedirs(os.path.dirname(args.json) or ".", exist_ok=True)
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1)
    return out


if __name__ == "__main__":
    main()
