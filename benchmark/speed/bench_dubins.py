"""Speed of the Dubins primitive and of the ``dubins`` / ``dubins-fillet`` plans.

    .venv/bin/python -m benchmark.speed.bench_dubins [--pairs 20000] [--batch 10000 100000] [--repeats 7]
                                               [--scenarios 40] [--json results/bench_dubins.json]

Measured (single thread: BLAS/OpenMP pinned to one thread; ``time.perf_counter``):

``--clock cpu`` times with ``time.process_time`` (this process's CPU time) instead of wall-clock time.

* scalar solve: ``shortest_path`` over ``--pairs`` random pose pairs (positions uniform in a 40 m square,
  headings uniform, radius 3 m), one untimed warm-up pass, then ``--repeats`` timed passes; the median pass
  divided by the number of pairs. The ``Path`` is built lazily, so this is the solve (validation,
  normalisation, the six words, tie rule, result object). Path construction is timed apart: the same loop
  with ``.path`` accessed (solve + Arc/Line pieces + Path).
* batch: ``shortest_paths`` on n random pairs for each n in ``--batch``; median of the repeats, per pair.
* plans: ``plan()`` per scenario (paper cases I-V and ``--scenarios`` scenarios of the ``single`` family when
  the generators exist), one warm-up call then ``--repeats`` timed calls, the median per scenario, then the
  median over scenarios. Reported twice: the whole ``plan()`` (which includes the shared avoidance
  waypoints of ``methods.g2cbs_corrected``, another method's code) and the method's own part
  (``DubinsMethod.connect`` / ``DubinsFillet.fillet`` on the precomputed waypoints).

The load average is printed: the machine is shared with other agents, so these are upper bounds of what an
idle machine gives.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import time

import numpy as np

#: clock used by _median_pass: "wall" (time.perf_counter) or "cpu" (time.process_time: this process's CPU
#: time, less sensitive to other processes taking the cores, though not to shared caches)
CLOCK = {"wall": time.perf_counter, "cpu": time.process_time}
_clock = time.perf_counter


def _median_pass(fn, repeats: int) -> float:
    fn()  # warm-up
    ts = []
    for _ in range(repeats):
        t0 = _clock()
        fn()
        ts.append(_clock() - t0)
    return statistics.median(ts)


def bench_primitive(pairs: int, batch_sizes: list[int], repeats: int, seed: int) -> dict:
    from methods.dubins import shortest_path, shortest_paths

    rng = np.random.default_rng(seed)
    r = 3.0

    def draw(n):
        A = np.column_stack([rng.uniform(-20, 20, (n, 2)), rng.uniform(-math.pi, math.pi, n)])
        B = np.column_stack([rng.uniform(-20, 20, (n, 2)), rng.uniform(-math.pi, math.pi, n)])
        return A, B

    A, B = draw(pairs)
    # plain Python tuples of floats: the scalar primitive's intended input
    P = [(tuple(map(float, a)), tuple(map(float, b))) for a, b in zip(A, B, strict=True)]

    def solve():
        for a, b in P:
            shortest_path(a, b, r)

    def solve_and_path():
        for a, b in P:
            _ = shortest_path(a, b, r).path

    out = {"scalar_solve_us": _median_pass(solve, repeats) / pairs * 1e6,
           "scalar_solve_plus_path_us": _median_pass(solve_and_path, max(3, repeats // 2)) / pairs * 1e6,
           "pairs": pairs, "batch": {}}
    for n in batch_sizes:
        A, B = draw(n)
        out["batch"][n] = _median_pass(lambda A=A, B=B: shortest_paths(A, B, r), repeats) / n * 1e6
    return out


def _scenarios(n_random: int, seed: int) -> list:
    from scenarios.cases import case_names, load_case

    out = [load_case(c) for c in case_names()]
    if n_random:
        try:
            from scenarios.families import generate
        except ImportError:  # generators not written: paper cases only
            return out
        out += generate("single", n_random, seed=seed)
    return out


def bench_plans(n_random: int, repeats: int, seed: int) -> dict:
    from methods import get_method
    from methods.dubins import WaypointsInfeasible, avoidance_polyline

    scen = _scenarios(n_random, seed)
    res: dict = {"n_scenarios": len(scen)}
    for name, part in (("dubins", "connect"), ("dubins-fillet", "fillet")):
        m = get_method(name)
        full, own, status = [], [], {}
        for sc in scen:
            r = m.plan(sc)
            status[r.status] = status.get(r.status, 0) + 1
            full.append(_median_pass(lambda sc=sc, m=m: m.plan(sc), repeats))
            try:
                poly, winfo = avoidance_polyline(sc)
            except WaypointsInfeasible:
                continue
            fn = getattr(m, part)
            own.append(_median_pass(lambda sc=sc, p=poly, w=winfo, fn=fn: fn(sc, p, w), repeats))
        res[name] = {"plan_median_us": statistics.median(full) * 1e6,
                     "plan_q75_us": float(np.percentile(full, 75)) * 1e6,
                     "own_part_median_us": statistics.median(own) * 1e6 if own else math.nan,
                     "own_part_q75_us": float(np.percentile(own, 75)) * 1e6 if own else math.nan,
                     "n_own": len(own), "status": status}
    wp = [_median_pass(lambda sc=sc: _try_waypoints(sc), repeats) for sc in scen]
    res["avoidance_waypoints_median_us"] = statistics.median(wp) * 1e6
    return res


def _try_waypoints(sc):
    from methods.dubins import WaypointsInfeasible, avoidance_polyline

    try:
        avoidance_polyline(sc)
    except WaypointsInfeasible:
        pass


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--pairs", type=int, default=20000)
    ap.add_argument("--batch", type=int, nargs="+", default=[10000, 100000])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--scenarios", type=int, default=40, help="random 'single' scenarios besides cases I-V")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--clock", choices=sorted(CLOCK), default="wall")
    ap.add_argument("--json", default=None, help="also write the figures to this file")
    args = ap.parse_args(argv)
    global _clock
    _clock = CLOCK[args.clock]
    try:
        from benchmark.harness.timing import pin_threads

        pin_threads()
    except ImportError:
        pass
    load0 = os.getloadavg()
    prim = bench_primitive(args.pairs, args.batch, args.repeats, args.seed)
    plans = bench_plans(args.scenarios, args.repeats, args.seed)
    load1 = os.getloadavg()
    out = {"primitive": prim, "plans": plans, "python": platform.python_version(),
           "numpy": np.__version__, "machine": platform.processor() or platform.machine(),
           "cpus": os.cpu_count(), "clock": args.clock, "load_before": load0, "load_after": load1,
           "repeats": args.repeats}
    print(f"machine: {out['machine']}, {out['cpus']} CPUs, Python {out['python']}, numpy {out['numpy']}; "
          f"load average {load0[0]:.2f} before, {load1[0]:.2f} after (shared with other agents); clock: "
          f"{args.clock}")
    print(f"scalar shortest_path, solve only (path lazy): {prim['scalar_solve_us']:.2f} us/pair "
          f"(median of {args.repeats} passes over {args.pairs} pairs; target <= 5)")
    print(f"scalar shortest_path + Path construction:     {prim['scalar_solve_plus_path_us']:.2f} us/pair")
    for n, t in prim["batch"].items():
        print(f"batch shortest_paths, n = {n}: {t:.3f} us/pair (target <= 2)")
    print(f"plans over {plans['n_scenarios']} scenarios (paper I-V + random 'single'), median per scenario of "
          f"{args.repeats} calls:")
    print(f"  avoidance_waypoints alone (g2cbs_corrected, shared): {plans['avoidance_waypoints_median_us']:.0f} us")
    for name in ("dubins", "dubins-fillet"):
        p = plans[name]
        print(f"  {name}: plan() {p['plan_median_us']:.0f} us (q75 {p['plan_q75_us']:.0f}); own part "
              f"{p['own_part_median_us']:.0f} us (q75 {p['own_part_q75_us']:.0f}, {p['n_own']} scenarios with "
              f"waypoints); statuses {p['status']}")
    if args.json:
        os.makedirs(os.path.dirname(args.json) or ".", exist_ok=True)
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1, default=str)
    return out


if __name__ == "__main__":
    main()
