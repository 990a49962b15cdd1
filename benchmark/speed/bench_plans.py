"""Plan speed of ``g2cbs``, ``casadi-bspline`` and ``convex-bspline`` (issue 18), and of ``corner_spirals_batch``.

    .venv/bin/python -m benchmark.speed.bench_plans [--parts g2cbs casadi corridor convex batch] [--n 100]
                                                    [--repeats 7] [--seed 0] [--clock wall|cpu]
                                                    [--json results/bench_plans.json]
                                                    [--repo DIR]

Single thread (BLAS/OpenMP pinned to one thread), one process; plan calls timed by the wall clock
(``time.perf_counter``, the default) or ``--clock cpu`` (``time.process_time``: this process's CPU time, less
sensitive to other processes taking the cores); setup and the batch by the wall clock:

* ``g2cbs``: ``--n`` scenarios of ``single`` (2-5 waypoints) and ``--n`` of ``single`` with 3-6 waypoints;
  per scenario one untimed warm-up ``plan()`` then ``--repeats`` timed calls, their median; then the median
  and 90th percentile over the scenarios. ``setup()`` runs first and is timed apart.
* ``casadi``: ``--n // 5`` ``single`` scenarios, one warm-up then 3 timed plans each (median per scenario).
* ``corridor``: ``casadi-bspline`` on a straight 2-waypoint route with 1, 2, 4, 8 obstacles (safety radius 3 m,
  40 m apart, alternately 1 m left and right of the route), kappa_max 0.5 1/m; one warm-up, 3 timed plans.
* ``convex``: a *new* scenario each time: one instance, ``setup()`` (timed apart), then each of ``--n // 2``
  ``single`` scenarios planned once (the first plan of that scenario); median over scenarios.
* ``batch``: ``corner_spirals_batch`` on 1e5 random corners (when the code has it), best and median of 5,
  corners/s.
* ``import``: ``import methods.g2cbs.detour`` in a fresh process, with the compiled design (cache warm) and
  with ``UUVBENCH_NO_KERNEL=1``: what the kernel adds to a worker's start.

``--repo DIR`` puts DIR first on ``sys.path`` (to time another checkout with the same script: interleave
before/after runs). The load average before and after is recorded: the machine is shared.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time

import numpy as np

CLOCK = {"wall": time.perf_counter, "cpu": time.process_time}
_clock = time.perf_counter


def _med_plans(m, scenarios, repeats: int) -> list[float]:
    out = []
    for s in scenarios:
        m.plan(s)
        ts = []
        for _ in range(repeats):
            t0 = _clock()
            m.plan(s)
            ts.append(_clock() - t0)
        out.append(statistics.median(ts))
    return out


def _summ(ts: list[float], scale: float = 1e6) -> dict:
    t = np.array(ts) * scale
    return {"n": len(ts), "median": float(np.median(t)), "p90": float(np.percentile(t, 90)),
            "min": float(t.min())}


def _setup_time(m) -> float:
    t0 = time.perf_counter()
    m.setup()
    return time.perf_counter() - t0


def bench_g2cbs(n: int, repeats: int, seed: int) -> dict:
    from methods import get_method
    from scenarios.families import generate

    m = get_method("g2cbs")
    setup_s = _setup_time(m)
    single = generate("single", n, seed)
    routes = generate("single", n, seed, n_waypoints=(3, 6))
    return {"setup_s": setup_s, "single_us": _summ(_med_plans(m, single, repeats)),
            "routes_3_6_us": _summ(_med_plans(m, routes, repeats))}


def corridor(k: int):
    from scenarios import Obstacle, Scenario

    obs = [Obstacle((40.0 * (j + 1), 1.0 if j % 2 else -1.0), 3.0) for j in range(k)]
    return Scenario([(0.0, 0.0), (40.0 * (k + 1), 0.0)], obs, kappa_max=0.5, name=f"corridor-{k}")


def bench_casadi(n: int, seed: int, parts: list[str]) -> dict:
    from methods import get_method
    from scenarios.families import generate

    m = get_method("casadi-bspline")
    out = {"setup_s": _setup_time(m)}
    if "casadi" in parts:
        out["single_ms"] = _summ(_med_plans(m, generate("single", max(n // 5, 1), seed), 3), 1e3)
    if "corridor" in parts:
        out["corridor_ms"] = {}
        for k in (1, 2, 4, 8):
            s = corridor(k)
            st = m.plan(s).status
            out["corridor_ms"][str(k)] = {"median": _med_plans(m, [s], 3)[0] * 1e3, "status": st}
    return out


def bench_convex(n: int, seed: int) -> dict:
    from methods import get_method
    from scenarios.families import generate

    m = get_method("convex-bspline")
    setup_s = _setup_time(m)
    ts, st = [], []
    for s in generate("single", max(n // 2, 1), seed + 1):
        t0 = _clock()
        r = m.plan(s)
        ts.append(_clock() - t0)
        st.append(r.status)
    return {"setup_s": setup_s, "first_plan_ms": _summ(ts, 1e3), "ok": st.count("ok")}


def bench_batch() -> dict:
    try:
        from methods.g2cbs import corner_spirals_batch
    except ImportError:
        return {"available": False}
    rng = np.random.default_rng(0)
    n = 100_000
    W2 = rng.uniform(-100, 100, (n, 2))
    a1 = rng.uniform(-np.pi, np.pi, n)
    g = rng.uniform(0.05, 2.8, n) * rng.choice([-1.0, 1.0], n)
    W1 = W2 - rng.uniform(5, 50, (n, 1)) * np.column_stack([np.cos(a1), np.sin(a1)])
    W3 = W2 + rng.uniform(5, 50, (n, 1)) * np.column_stack([np.cos(a1 + g), np.sin(a1 + g)])
    corner_spirals_batch(W1[:10], W2[:10], W3[:10], 0.5)
    ts = [_timed(lambda: corner_spirals_batch(W1, W2, W3, 0.5)) for _ in range(5)]
    return {"available": True, "n": n, "best_s": min(ts), "corners_per_s": n / min(ts),
            "median_corners_per_s": n / statistics.median(ts)}


def bench_import(repo: str | None) -> dict:
    """Wall time (s) of ``import methods.g2cbs.detour`` in a fresh process (median of 3), with the design's
    kernel (its numba cache warm: one untimed import first) and with ``UUVBENCH_NO_KERNEL=1``."""
    import subprocess

    env = dict(os.environ, PYTHONPATH=os.path.abspath(repo) if repo else os.getcwd())
    code = "import time; t = time.perf_counter(); import methods.g2cbs.detour; print(time.perf_counter() - t)"
    out = {}
    for name, extra in (("kernel_s", {}), ("no_kernel_s", {"UUVBENCH_NO_KERNEL": "1"})):
        run = [sys.executable, "-c", code]
        subprocess.run(run, env={**env, **extra}, check=True, capture_output=True)
        out[name] = statistics.median(float(subprocess.run(run, env={**env, **extra}, check=True,
                                                            capture_output=True, text=True).stdout)
                                      for _ in range(3))
    return out


def _timed(f) -> float:
    t0 = time.perf_counter()
    f()
    return time.perf_counter() - t0


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--parts", nargs="+", default=["g2cbs", "casadi", "corridor", "convex", "batch", "import"])
    ap.add_argument("--n", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--clock", choices=sorted(CLOCK), default="wall",
                    help="plan timings by wall clock or by this process's CPU time (less sensitive to load)")
    ap.add_argument("--json", default=None)
    ap.add_argument("--repo", default=None, help="checkout to time (put first on sys.path)")
    args = ap.parse_args(argv)
    if args.repo:
        sys.path.insert(0, os.path.abspath(args.repo))
    from benchmark.harness.timing import pin_threads

    pin_threads()
    global _clock
    _clock = CLOCK[args.clock]
    out: dict = {"repo": args.repo or os.getcwd(), "clock": args.clock, "loadavg_before": os.getloadavg(),
                 "python": platform.python_version(), "numpy": np.__version__, "cpus": os.cpu_count(),
                 "n": args.n, "repeats": args.repeats, "seed": args.seed}
    if "g2cbs" in args.parts:
        out["g2cbs"] = bench_g2cbs(args.n, args.repeats, args.seed)
    if "casadi" in args.parts or "corridor" in args.parts:
        out["casadi"] = bench_casadi(args.n, args.seed, args.parts)
    if "convex" in args.parts:
        out["convex"] = bench_convex(args.n, args.seed)
    if "batch" in args.parts:
        out["batch"] = bench_batch()
    if "import" in args.parts:
        out["import"] = bench_import(args.repo)
    out["loadavg_after"] = os.getloadavg()
    print(json.dumps(out, indent=1))
    if args.json:
        os.makedirs(os.path.dirname(args.json) or ".", exist_ok=True)
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1)
    return out


if __name__ == "__main__":
    main()
