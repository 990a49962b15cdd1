"""Cost of the encounter rows of a run (issue 16, phase B): what the encounter families add to ``make bench``.

    .venv/bin/python -m benchmark.speed.bench_encounter_harness RUN_DIR [--out results/encounter-harness.md]

Reads ``RUN_DIR/runs.parquet`` (a finished ``uuvbench run``; by default the default run) and its manifest:
per family and method the process CPU time of each encounter row (``encounter_cpu_time``: the whole encounter,
its plans included, in the worker), median / mean / max and the total; and the run's wall time and load average.
Then it times the report's encounter section (``benchmark.report.encounter.encounter_section``) on the same
rows, figures included (re-flying every method on each paper case), once, in this process.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time
from pathlib import Path as FsPath

import pandas as pd

from benchmark.report.encounter import encounter_section, split_rows


def _load(v) -> str:
    return " / ".join(f"{x:.2f}" for x in v) if isinstance(v, (list, tuple)) else "?"


def cost_table(enc: pd.DataFrame) -> list[str]:
    """Markdown rows: per family and method, n rows and the CPU per row (median / mean / max, s) and total (s)."""
    out = ["| family | method | rows | CPU per row median (s) | mean (s) | max (s) | total (s) |",
           "|---|---|---|---|---|---|---|"]
    for (fam, m), g in enc.groupby(["family", "method_label"], sort=True):
        c = g["encounter_cpu_time"]
        out.append(f"| {fam} | {m} | {len(g)} | {c.median():.3f} | {c.mean():.3f} | {c.max():.2f} | {c.sum():.1f} |")
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dir", nargs="?", default="results/default")
    ap.add_argument("--out", default="results/encounter-harness.md")
    args = ap.parse_args(argv)
    run = FsPath(args.run_dir)
    df = pd.read_parquet(run / "runs.parquet")
    man = json.loads((run / "manifest.json").read_text())
    plan, enc = split_rows(df)
    if enc.empty:
        raise SystemExit(f"{run} has no encounter rows")
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        c0, w0 = time.process_time(), time.perf_counter()
        encounter_section(enc, tmp, man, figures=True)
        sec_cpu, sec_wall = time.process_time() - c0, time.perf_counter() - w0
    load1 = os.getloadavg()
    ranges = ", ".join(f"{D:g}" for D in sorted(enc["sonar_range"].unique()))
    per_fam = enc.groupby("family")["encounter_cpu_time"].sum()
    by_method = enc.groupby("method_label")["encounter_cpu_time"].sum().sort_values(ascending=False)
    lines = [
        "# Encounter rows in a run: their cost (benchmark/speed/bench_encounter_harness.py)", "",
        f"Generated on {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} from `{run}` (`"
        f"{' '.join(map(str, man.get('command', [])))}`, git {str(man.get('provenance', {}).get('git_sha', '?'))[:10]}"
        f"): {len(df)} rows, of which {len(enc)} encounter rows (sonar ranges {ranges} m) and {len(plan)} plan rows; "
        f"run wall time {man.get('wall_time', float('nan')):.0f} s with {man.get('workers', '?')} workers "
        f"({man.get('backend', '?')}); load average at the run's start "
        f"{_load(man.get('provenance', {}).get('load_average'))} (1/5/15 min) on a 2-core machine shared with other "
        "agents' jobs.", "",
        "Each encounter row's cost is the process CPU time of the whole encounter in the worker (its initial route "
        "plan, every replan, the flight, the sonar, the row): CPU time is less sensitive than the wall clock to the "
        "other jobs on the machine, but contention still inflates it.", "",
        *cost_table(enc), "",
        f"Total CPU of the encounter rows: {enc['encounter_cpu_time'].sum():.1f} s ("
        + ", ".join(f"{f} {v:.1f} s" for f, v in per_fam.items()) + "); by method: "
        + ", ".join(f"{m} {v:.1f} s" for m, v in by_method.items()) + ". With 2 workers on an idle machine that is "
        f"about {enc['encounter_cpu_time'].sum() / 2:.0f} s of the run's wall time.", "",
        f"The report's encounter section with its figures (re-flying every method on each paper case at one range): "
        f"{sec_cpu:.1f} s CPU, {sec_wall:.1f} s wall in one process (load average {load0[0]:.2f} before, "
        f"{load1[0]:.2f} after).", "",
        f"Python {platform.python_version()}, pandas {pd.__version__}.", ""]
    FsPath(args.out).write_text("\n".join(lines), encoding="utf-8")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
