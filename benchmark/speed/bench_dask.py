"""Scale-out of the dask backend: the same jobs on a local cluster of 1 and of 2 workers, interleaved.

    .venv/bin/python -m benchmark.speed.bench_dask [--n 150] [--repeats 2] [--methods g2cbs ...]

Each run is ``uuvbench run --backend dask -j K`` of ``--n`` `single` scenarios through the methods, one timed
plan per job, into a fresh directory; the figure is the run's own wall time (its summary line: the jobs
only, not the interpreter's start-up or the cluster's), and jobs/s. Runs alternate 1, 2, 1, 2, ... so that a
drift in the machine's load hits both alike; the medians and their ratio are printed with the load average.
The rows of the two runs are compared too: same statuses and lengths (the outcome does not depend on the
number of workers).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path as FsPath

import pandas as pd

DEFAULT_METHODS = ("g2cbs", "dubins-fillet", "convex-bspline", "clothoid-g2")


def _config(n: int, methods: list[str]) -> str:
    names = ", ".join(f'"{m}"' for m in methods)
    return (f"seed = 20261212\nmethods = [{names}]\nbackend = \"dask\"\ntime_limit = 120.0\ntrack = false\n"
            "[timing]\nwarmup = 0\nrepeats = 1\nbudget = 0.0\n[paths]\nfirst = 0\nall_of = []\n"
            f"[families.single]\nn = {n}\n")


def _run(cfg: FsPath, out: FsPath, workers: int) -> float:
    cmd = [sys.executable, "-m", "benchmark.cli", "run", "--config", str(cfg), "--out", str(out), "-j",
           str(workers), "--no-progress", "--force"]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    total = time.perf_counter() - t0
    import json

    man = json.loads((out / "manifest.json").read_text())
    return float(man.get("wall_time", total))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=150)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--methods", nargs="+", default=list(DEFAULT_METHODS))
    args = ap.parse_args(argv)
    tmp = FsPath(tempfile.mkdtemp(prefix="uuvbench-dask-"))
    cfg = tmp / "scale.toml"
    cfg.write_text(_config(args.n, args.methods))
    times: dict[int, list[float]] = {1: [], 2: []}
    load0 = os.getloadavg()
    for r in range(args.repeats):
        for k in (1, 2):
            times[k].append(_run(cfg, tmp / f"run{k}-{r}", k))
            print(f"run {r} workers {k}: {times[k][-1]:.1f} s", flush=True)
    load1 = os.getloadavg()
    n_jobs = args.n * len(args.methods)
    a = pd.read_parquet(tmp / "run1-0" / "runs.parquet").set_index("job_id").sort_index()
    b = pd.read_parquet(tmp / "run2-0" / "runs.parquet").set_index("job_id").sort_index()
    same_status = bool((a["status"] == b["status"]).all())
    dl = (a["length"] - b["length"]).abs().max()
    m1, m2 = statistics.median(times[1]), statistics.median(times[2])
    print(f"jobs {n_jobs} ({args.n} single x {', '.join(args.methods)}); load average {load0[0]:.2f} before, "
          f"{load1[0]:.2f} after")
    print(f"1 worker: median {m1:.1f} s ({n_jobs / m1:.1f} jobs/s), runs {[round(t, 1) for t in times[1]]}")
    print(f"2 workers: median {m2:.1f} s ({n_jobs / m2:.1f} jobs/s), runs {[round(t, 1) for t in times[2]]}")
    print(f"speed-up 2 / 1 workers: {m1 / m2:.2f}x; statuses identical: {same_status}; largest length "
          f"difference {dl:.3g} m")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
