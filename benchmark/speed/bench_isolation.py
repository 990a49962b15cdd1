"""Cost and precision of the process backend's isolation (issue 17). Writes ``results/harness-isolation.md``.

    .venv/bin/python -m benchmark.speed.bench_isolation [--repeats 5] [--out results/harness-isolation.md]

* Hard time limit: one job of ``iso-gil`` (spins forever in C code holding the GIL, so neither the worker's
  SIGALRM nor any of its threads can stop it) under ``time_limit`` 2 s with ``grace`` 0.5 s and 5 s: the time
  from the start of the call (the worker's monotonic clock, sent with its announcement) to the kill (the
  runner's), as the row's message gives it, and the run's wall time.
* A crash: ``iso-exit`` (``os._exit(3)``) on n scenarios with one worker: each job is a ``crashed`` row and a
  fresh worker; the wall time per job is what a crash costs (a worker start: interpreter, numpy, the method
  registry).

The machine is shared: its load average is recorded before and after; every figure is the median of
``--repeats`` runs, all runs listed.
"""

from __future__ import annotations

import argparse
import collections
import itertools
import os
import statistics
import tempfile
import time

import pandas as pd

import methods
from benchmark.harness.runner import run
from methods import Capabilities, Method


@methods.register
class IsoGil(Method):
    name = "iso-gil"
    capabilities = Capabilities(continuity="G0")

    def _plan(self, scenario):
        collections.deque(itertools.repeat(None), maxlen=0)  # C loop, GIL held, never returns


@methods.register
class IsoExit(Method):
    name = "iso-exit"
    capabilities = Capabilities(continuity="G0")

    def _plan(self, scenario):
        os._exit(3)


def _run(method: str, n: int, limit: float, grace: float) -> tuple[float, pd.DataFrame]:
    cfg = {"methods": [method], "jobs": 1, "backend": "process", "families": {"single": {"n": n}},
           "time_limit": limit, "seed": 1, "timing": {"warmup": 0, "repeats": 1, "budget": 0.0, "grace": grace},
           "paths": {"first": 0}}
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        run(cfg, d, progress=False)
        wall = time.perf_counter() - t0
        return wall, pd.read_parquet(os.path.join(d, "runs.parquet"))


def hard_limit(limit: float, grace: float, repeats: int) -> dict:
    held, walls = [], []
    for _ in range(repeats):
        wall, df = _run("iso-gil", 1, limit, grace)
        row = df.iloc[0]
        assert row["status"] == "timeout", row["message"]
        held.append(float(row["message"].split("killed after ")[1].split(" s")[0]))
        walls.append(wall)
    return {"limit": limit, "grace": grace, "held": held, "wall": walls}


def crash_cost(n: int, repeats: int) -> list[float]:
    per_job = []
    for _ in range(repeats):
        wall, df = _run("iso-exit", n, 10.0, 1.0)
        assert (df["status"] == "crashed").all() and len(df) == n
        per_job.append(wall / n)
    return per_job


def _list(xs) -> str:
    return ", ".join(f"{x:.3g}" for x in xs)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--crashes", type=int, default=10, help="scenarios of the crash run")
    ap.add_argument("--out", default="results/harness-isolation.md")
    args = ap.parse_args(argv)
    load0, t0 = os.getloadavg(), time.perf_counter()
    limits = [hard_limit(2.0, g, args.repeats) for g in (0.5, 5.0)]
    crash = crash_cost(args.crashes, args.repeats)
    load1, total = os.getloadavg(), time.perf_counter() - t0
    lines = ["# Isolation of the process backend (benchmark/speed/bench_isolation.py)", "",
             f"Machine: {os.cpu_count()} cores, shared with other agents: load average {load0[0]:.2f} / {load0[1]:.2f}"
             f" / {load0[2]:.2f} (1/5/15 min) before, {load1[0]:.2f} / {load1[1]:.2f} / {load1[2]:.2f} after; "
             f"{total:.0f} s in all. Medians of {args.repeats} runs (all runs listed).", "",
             "## Hard time limit on native code holding the GIL", "",
             "One job spinning in C with the GIL held, one worker. *Held*: from the start of the plan call (the "
             "worker's monotonic clock) to the kill (the runner's), from the row's message (target: limit + grace, "
             "plus at most 0.5 s). *Run*: the whole run's wall time (worker start, the kill, the table).", "",
             "| limit (s) | grace (s) | held (s), runs | run (s), runs | target |", "|---|---|---|---|---|"]
    for r in limits:
        h = statistics.median(r["held"])
        ok = r["limit"] + r["grace"] <= min(r["held"]) and max(r["held"]) <= r["limit"] + r["grace"] + 0.5
        lines.append(f"| {r['limit']:g} | {r['grace']:g} | {h:.2f} ({_list(r['held'])}) | "
                     f"{statistics.median(r['wall']):.2f} ({_list(r['wall'])}) | "
                     f"{'met' if ok else 'NOT met'} |")
    lines += ["", "## A crash", "",
              f"`os._exit(3)` on each of {args.crashes} scenarios, one worker: every job a `crashed` row and a fresh "
              "worker. Wall time per job (s), i.e. the cost of replacing a worker:", "",
              f"{statistics.median(crash):.2f} ({_list(crash)})", ""]
    with open(args.out, "w", encoding="utf-8") as f:
        f.write("\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    # run as `python -m`, this file is `__main__`: register the methods from the importable module instead, so
    # that the jobs name a module the workers import
    for _n in ("iso-gil", "iso-exit"):
        methods.unregister(_n)
    from benchmark.speed import bench_isolation as _bi

    raise SystemExit(_bi.main())
