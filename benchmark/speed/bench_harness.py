"""Speed of the harness itself (issue 3): overhead per job beyond ``plan``, -j 2 against -j 1, and 10x the
scenarios against 10x the time. Writes ``results/harness-speed.md``.

    .venv/bin/python -m benchmark.speed.bench_harness [--quick] [--out results/harness-speed.md]

Methods used (defined here, so that fresh worker processes import them through the job's ``module``):
``bench-null`` returns straight lines through the waypoints at once (plan ~ 20 us), so a job's wall time
is the harness; ``bench-spin`` spins the CPU for ``spin`` s and then does the same (a CPU-bound plan of
known length, for the parallel scaling). Every figure is a median over repeats; the machine's load
average is recorded before and after, since the machine may be shared.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path as FsPath

import pandas as pd

import methods
from benchmark.harness.runner import run
from methods import Method, Param, PlanResult
from methods.geometry import Path


@methods.register
class BenchNull(Method):
    name = "bench-null"

    def _plan(self, scenario):
        return PlanResult("ok", Path.from_polyline(scenario.waypoints))


@methods.register
class BenchSpin(Method):
    name = "bench-spin"
    parameters = {"spin": Param(0.004, "CPU time to burn per plan (s)", low=0.0, high=1.0)}

    def _plan(self, scenario):
        end = time.perf_counter() + self.params["spin"]
        while time.perf_counter() < end:
            pass
        return PlanResult("ok", Path.from_polyline(scenario.waypoints))


def _cfg(method: str, n: int, jobs: int, backend: str, params: dict | None = None) -> dict:
    cfg = {"methods": [], "variants": [{"method": method, "params": params or {}}], "jobs": jobs,
           "backend": backend, "families": {"single": {"n": n}}, "time_limit": 30.0, "seed": 1,
           "timing": {"warmup": 0, "repeats": 1, "min_repeats": 1, "budget": 0.0},
           "paths": {"first": 0, "max_points": 400}, "track": False}
    return cfg


def _one(cfg: dict) -> tuple[float, pd.DataFrame]:
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        s = run(cfg, d, progress=False, argv=["bench_harness"])
        wall = time.perf_counter() - t0
        if s.exit_code != 0:
            raise RuntimeError(f"benchmark run failed: {s}")
        df = pd.read_parquet(FsPath(d) / "runs.parquet")
    return wall, df


def overhead(n: int, reps: int, backend: str, jobs: int = 1) -> dict:
    """Per job (ms): ``all_in`` = (wall x workers - plan time of all calls) / jobs for a run of 3n jobs
    (fixed costs of a run included: worker start, manifest, final table); ``marginal`` = the growth of
    that from n to 3n jobs, per added job (the fixed costs cancel). Also the metrics' median (ms)."""
    def net(k):
        wall, df = _one(_cfg("bench-null", k, jobs, backend))
        calls = (df["n_warmup"] + df["n_timed"]).to_numpy()
        plan_total = float((df["plan_time"].to_numpy() * calls).sum())
        return wall * jobs - plan_total, df

    small, large, met, plan = [], [], [], []
    for _ in range(reps):
        small.append(net(n)[0])
        w, df = net(3 * n)
        large.append(w)
        met.append(float(df["metrics_time"].median()) * 1e3)
        plan.append(float(df["plan_time"].median()) * 1e3)
    marginal = (statistics.median(large) - statistics.median(small)) / (2 * n) * 1e3
    return {"marginal_ms": marginal, "all_in_ms": statistics.median(large) / (3 * n) * 1e3,
            "all_in_all": [x / (3 * n) * 1e3 for x in large], "metrics_ms": statistics.median(met),
            "plan_ms": statistics.median(plan), "n": n}


def _count(n: int) -> int:
    s = 0
    for i in range(n):
        s += i
    return s


def machine_speedup(n: int = 5_000_000) -> float:
    """Control: the speed-up two plain processes get on this machine right now (pure-Python loop), to
    read the harness's -j 2 figure against what the shared machine allows."""
    from concurrent.futures import ProcessPoolExecutor

    t0 = time.perf_counter()
    _count(n)
    _count(n)
    serial = time.perf_counter() - t0
    with ProcessPoolExecutor(2) as ex:
        list(ex.map(_count, [10, 10]))
        t0 = time.perf_counter()
        list(ex.map(_count, [n, n]))
        par = time.perf_counter() - t0
    return serial / par


def _steady_rate(df: pd.DataFrame) -> float:
    """Jobs per second between the 10th and the 90th percentile of the rows' finishing times (start-up
    and the tail left out)."""
    t = pd.to_datetime(df["finished_at"]).sort_values().astype("int64").to_numpy() / 1e9
    lo, hi = int(0.1 * len(t)), int(0.9 * len(t))
    return (hi - lo) / (t[hi] - t[lo])


def scaling(n: int, reps: int, spin: float) -> dict:
    """Wall time (s) of n bench-spin jobs with -j 1 and -j 2, alternating, medians; steady-state rates;
    the machine's own two-process speed-up measured beside each pair."""
    t1, t2, r1, r2, ctrl = [], [], [], [], []
    for _ in range(reps):
        ctrl.append(machine_speedup())
        w, df = _one(_cfg("bench-spin", n, 1, "process", {"spin": spin}))
        t1.append(w)
        r1.append(_steady_rate(df))
        w, df = _one(_cfg("bench-spin", n, 2, "process", {"spin": spin}))
        t2.append(w)
        r2.append(_steady_rate(df))
    return {"j1": statistics.median(t1), "j2": statistics.median(t2), "j1_all": t1, "j2_all": t2,
            "speedup": statistics.median(t1) / statistics.median(t2),
            "steady": statistics.median(r2) / statistics.median(r1), "control": statistics.median(ctrl),
            "control_all": ctrl}


def growth(n: int, reps: int, spin: float) -> dict:
    """Wall time (s) of n and 10 n bench-spin jobs with -j 2, medians."""
    a, b = [], []
    for _ in range(reps):
        a.append(_one(_cfg("bench-spin", n, 2, "process", {"spin": spin}))[0])
        b.append(_one(_cfg("bench-spin", 10 * n, 2, "process", {"spin": spin}))[0])
    return {"small": statistics.median(a), "large": statistics.median(b), "small_all": a, "large_all": b,
            "ratio": statistics.median(b) / statistics.median(a)}


def metrics_cost(n: int) -> list[dict]:
    """Median time (ms) of ``path_metrics`` on the ok paths of each available method over ``n`` single
    scenarios, and the share of it spent in the geometry's exact max |kappa| and max |dkappa/ds|."""
    from benchmark.metrics import path_metrics
    from scenarios.families import generate

    out = []
    scen = generate("single", n, seed=1)
    for name in methods.available():
        if name.startswith(("bench-", "test-")):
            continue
        try:
            m = methods.get_method(name)
            res = [(m.plan(sc), sc) for sc in scen]
        except Exception as e:  # noqa: BLE001 - a method under construction
            out.append({"method": name, "error": f"{type(e).__name__}: {e}"})
            continue
        tm, tk, pieces = [], [], []
        for r, sc in res:
            if r.status != "ok":
                continue
            p = m.plan(sc).path  # a fresh path: no cached piece properties
            t0 = time.perf_counter()
            path_metrics(p, sc)
            tm.append(time.perf_counter() - t0)
            p = m.plan(sc).path
            t0 = time.perf_counter()
            p.max_curvature()
            p.max_curvature_rate()
            tk.append(time.perf_counter() - t0)
            pieces.append(len(p))
        if tm:
            out.append({"method": name, "n_ok": len(tm), "metrics_ms": 1e3 * statistics.median(tm),
                        "kappa_ms": 1e3 * statistics.median(tk), "pieces": statistics.median(pieces)})
    return out


def _fmt_list(xs) -> str:
    return ", ".join(f"{x:.3g}" for x in xs)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer jobs and repeats (a smoke test of the script)")
    ap.add_argument("--out", default="results/harness-speed.md")
    args = ap.parse_args(argv)
    q = args.quick
    n_over, n_scale, reps, spin = (100, 200, 1, 0.002) if q else (500, 2000, 3, 0.004)
    load0 = os.getloadavg()
    t0 = time.perf_counter()
    ov_serial = overhead(n_over, reps, "serial")
    ov_process = overhead(n_over, reps, "process", 1)
    sc = scaling(n_scale, reps, spin)
    gr = growth(n_scale // 10, reps, spin)
    mc = metrics_cost(8 if q else 40)
    load1 = os.getloadavg()
    total = time.perf_counter() - t0
    lines = [
        "# Harness speed (benchmark/bench_harness.py)", "",
        f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, shared with other "
        f"agents: load average {load0[0]:.2f} / {load0[1]:.2f} / {load0[2]:.2f} (1/5/15 min) before, "
        f"{load1[0]:.2f} / {load1[1]:.2f} / {load1[2]:.2f} after; {total:.0f} s in all. "
        f"Each figure is the median of {reps} run(s) (all runs listed). Runs use `timing.warmup = 0, "
        "repeats = 1`, so each job calls `plan` once; scenario family `single`.", "",
        "## Overhead per job beyond `plan`", "",
        f"`bench-null` (straight lines, plan median {ov_serial['plan_ms'] * 1e3:.0f} us): runs of {n_over} and "
        f"{3 * n_over} scenarios. *Marginal*: the growth of (wall time x workers - plan time of all calls) "
        f"from {n_over} to {3 * n_over} jobs, per added job: what one more job costs beyond its plan "
        "(building the scenario, method lookup, timing, the metrics of the path, the row, pickling, the "
        "shards). *All-in*: the same over the whole run of "
        f"{3 * n_over} jobs, including its fixed costs (worker start, provenance, the final table). The "
        "metrics of a polyline are cheap; a Bézier path's exact metrics cost more (section below).",
        "", "| backend | marginal per job (ms) | all-in per job (ms), runs | metrics median (ms) | target |",
        "|---|---|---|---|---|",
        *[f"| {name} | {o['marginal_ms']:.3f} | {o['all_in_ms']:.3f} ({_fmt_list(o['all_in_all'])}) | "
          f"{o['metrics_ms']:.3f} | <= 2 ms: {'met' if o['marginal_ms'] <= 2 else 'NOT met'} |"
          for name, o in (("serial (in-process)", ov_serial), ("process -j 1 (one worker process)", ov_process))],
        "",
        "## -j 2 against -j 1", "",
        f"`bench-spin` (a CPU-bound plan of {spin * 1e3:.0f} ms) on {n_scale} scenarios, process backend.", "",
        "Whole-run wall times (worker start included); the steady-state speed-up is the ratio of jobs/s "
        "between the 10th and 90th percentile of the rows' finishing times; the control is the speed-up "
        "two plain processes running a pure-Python loop got on the machine at the same time (2.0 on an "
        "idle 2-core machine; less when other agents use the cores).", "",
        "| -j 1 (s) | -j 2 (s) | speed-up | steady-state speed-up | control (machine) | target |",
        "|---|---|---|---|---|---|",
        f"| {sc['j1']:.2f} ({_fmt_list(sc['j1_all'])}) | {sc['j2']:.2f} ({_fmt_list(sc['j2_all'])}) | "
        f"{sc['speedup']:.2f}x | {sc['steady']:.2f}x | {sc['control']:.2f}x ({_fmt_list(sc['control_all'])}) | "
        f">= 1.7x: {'met' if sc['speedup'] >= 1.7 else 'NOT met'} |", "",
        "## 10x the scenarios", "",
        f"`bench-spin` ({spin * 1e3:.0f} ms), process backend -j 2: {n_scale // 10} against {n_scale} scenarios.", "",
        "| n (s) | 10 n (s) | ratio | target |", "|---|---|---|---|",
        f"| {gr['small']:.2f} ({_fmt_list(gr['small_all'])}) | {gr['large']:.2f} ({_fmt_list(gr['large_all'])}) "
        f"| {gr['ratio']:.2f}x | <= 11x: {'met' if gr['ratio'] <= 11 else 'NOT met'} |", "",
    ]
    lines += [
        "## Metrics cost on real paths", "",
        "`path_metrics` (every metric of a row) on each method's ok paths over the first "
        f"{8 if q else 40} `single` scenarios (seed 1), median per path; `max |κ| + max |dκ/ds|` is the "
        "geometry's exact `Path.max_curvature()` + `Path.max_curvature_rate()` alone, on a fresh path.", "",
        "| method | ok paths | pieces (median) | metrics (ms) | of which max abs kappa and rate (ms) |",
        "|---|---|---|---|---|",
        *[(f"| {r['method']} | {r['n_ok']} | {r['pieces']:.0f} | {r['metrics_ms']:.2f} | {r['kappa_ms']:.2f} |"
           if "error" not in r else f"| {r['method']} | unavailable: {r['error']} | | | |") for r in mc],
        "",
    ]
    text = "\n".join(lines)
    out = FsPath(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    # run as `python -m`, this file is `__main__`, which a worker process cannot import: register the
    # methods again from the importable module of the same code
    for _n in ("bench-null", "bench-spin"):
        methods.unregister(_n)
    from benchmark.speed import bench_harness as _bh

    raise SystemExit(_bh.main())
