"""Run a config: build the jobs, dispatch them (loky, dask or in-process: ``benchmark.harness.dispatch``),
write rows as shards as they finish, resume an interrupted run, and assemble ``runs.parquet`` +
``manifest.json``.

Time limits: each plan call is limited in the worker (``benchmark.timing``). With loky, a call stuck in
C code is ended by the worker's watchdog, which writes the job's ``timeout`` row and exits; the runner
then restarts the pool and resubmits the jobs that were in flight (their rows were never written).
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path as FsPath

import numpy as np
import pandas as pd

from . import manifest as mf
from . import rundir
from .config import ConfigError, metric_settings_of, normalise
from .dispatch import DISPATCH, chunked, collect_orphans
from .jobs import Job, MethodSpec, build_jobs, resolve_methods
from .pathstore import write_paths_file
from .progress import Progress
from .rundir import RunLock
from .shards import ShardWriter, assemble, finished_ids
from .timing import TimingSettings
from .worker import WorkerSettings, error_row

__all__ = ["RunSummary", "run", "chunked", "NOT_OK"]

#: statuses that make the exit code 2
NOT_OK = ("error", "timeout")


@dataclass
class RunSummary:
    out_dir: str
    n_jobs: int
    n_run: int
    counts: dict[str, int] = field(default_factory=dict)
    wall_time: float = 0.0
    exit_code: int = 0


def _settings(cfg: dict, orphan_dir: str, backend: str) -> WorkerSettings:
    t = cfg["timing"]
    timing = TimingSettings(warmup=int(t["warmup"]), repeats=int(t["repeats"]), min_repeats=int(t["min_repeats"]),
                            budget=float(t["budget"]), time_limit=cfg["time_limit"], grace=float(t["grace"]))
    return WorkerSettings(timing=timing, metrics=metric_settings_of(cfg),
                          max_path_points=int(cfg["paths"]["max_points"]),
                          orphan_dir=orphan_dir, hard_kill=backend == "loky",
                          python_path=tuple(os.path.abspath(p) for p in cfg["python_path"]),
                          imports=tuple(cfg["imports"]), backend=backend)


def _balanced(jobs: list[Job], seed: int) -> list[Job]:
    """A seeded shuffle, so that slow methods and families spread over the workers and the run."""
    order = np.random.default_rng(seed).permutation(len(jobs))
    return [jobs[i] for i in order]


def _fix_lists(df: pd.DataFrame) -> pd.DataFrame:
    for c in [c for c in df.columns if c.startswith("path_")]:
        df[c] = [v if isinstance(v, (list, np.ndarray)) else None for v in df[c]]
    return df


#: config keys that change what a row contains; a resumed run must agree with the first on all of them
_ROW_KEYS = ("seed", "replicates", "track", "timing", "metrics", "route", "tracking", "paths", "time_limit")


def _check_resumable(manifest_path, cfg) -> None:
    """Refuse to resume into a run made with a different row-shaping config (rows would mix silently)."""
    if not manifest_path.exists():
        return
    old = json.loads(manifest_path.read_text(encoding="utf-8")).get("config", {})
    diff = [k for k in _ROW_KEYS if k in old and json.dumps(old.get(k), sort_keys=True, default=str)
            != json.dumps(cfg.get(k), sort_keys=True, default=str)]
    if diff:
        raise ConfigError(f"--resume: the config differs from the run being resumed in {diff}; rows would "
                          "mix; resume with the same config or write to a new --out directory")


def _specs_and_jobs(cfg: dict) -> tuple[list[MethodSpec], list[Job]]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        specs = resolve_methods(cfg)
    for w in caught:
        print(f"uuvbench: warning: {w.message}", file=sys.stderr)
    jobs = build_jobs(cfg, specs)
    if len({j.job_id for j in jobs}) != len(jobs):
        raise RuntimeError("duplicate job ids: two jobs have the same identity")
    return specs, jobs


def _manifest(cfg: dict, out: FsPath, resume: bool, argv, specs: list[MethodSpec], n_jobs: int,
              n_done: int) -> dict:
    return {"status": "running", "started": mf.now(), "command": argv if argv is not None else sys.argv,
            "out_dir": str(out), "resume": resume, "seed": cfg["seed"], "config": cfg,
            "methods": [{"name": s.name, "label": s.label, "params": s.params, "module": s.module,
                         "capabilities": s.capabilities, "error": s.error} for s in specs],
            "n_jobs": n_jobs, "n_already_done": n_done, "backend": cfg["backend"], "workers": cfg["jobs"],
            "scheduler": cfg["scheduler"], "provenance": mf.provenance()}


def _dispatch(cfg: dict, todo: list[Job], settings: WorkerSettings, writer: ShardWriter, progress: bool) -> bool:
    """Run ``todo`` on the config's backend, writing rows as they come; returns whether it was interrupted."""
    n_workers = int(cfg["jobs"])
    chunk = int(cfg["chunk"]) or max(1, min(25, math.ceil(len(todo) / (n_workers * 8)) if todo else 1))
    bar = Progress(len(todo), "uuvbench run", enabled=progress)

    def on_rows(rows):
        writer.add(rows)
        bar.update(len(rows))

    try:
        if todo:
            DISPATCH[cfg["backend"]](chunked(todo, chunk), settings, on_rows, n_workers=n_workers, chunk_size=chunk,
                                     scheduler=cfg["scheduler"])
    except KeyboardInterrupt:
        return True
    finally:
        writer.close()
        bar.close()
    return False


def run(cfg: dict, out_dir: str | os.PathLike, resume: bool = False, retry: tuple[str, ...] = (),
        progress: bool = True, argv: list[str] | None = None, force: bool = False) -> RunSummary:
    """Run ``cfg`` into ``out_dir``. A directory holding an earlier run needs ``resume`` (jobs that already
    have a row are skipped; ``retry`` statuses are run again) or ``force`` (the earlier run and its report
    are deleted first), else ``RunDirError``; a directory another live run is writing into is refused
    (``benchmark.harness.rundir``). Returns a summary whose ``exit_code`` is 0 (all rows fine), 2 (some rows
    error/timeout) or 1 (interrupted, rows missing)."""
    t_start = time.perf_counter()
    cfg = normalise(cfg)
    out = FsPath(out_dir)
    with RunLock(out):
        rundir.prepare(out, resume=resume, force=force)
        return _run_in(cfg, out, resume, retry, progress, argv, t_start)


def _run_in(cfg: dict, out: FsPath, resume: bool, retry: tuple[str, ...], progress: bool, argv, t_start: float
            ) -> RunSummary:
    shard_dir, orphan_dir = out / "shards", out / "orphans"
    specs, jobs = _specs_and_jobs(cfg)
    all_ids = {j.job_id for j in jobs}
    if resume:
        _check_resumable(out / "manifest.json", cfg)
    done = finished_ids(shard_dir, retry) if resume else set()
    # rows from a watchdog that fired after the last shard was written
    writer = ShardWriter(shard_dir)
    orphans = collect_orphans(orphan_dir) if orphan_dir.exists() else []
    writer.add(orphans)
    done |= {r["job_id"] for r in orphans}
    settings = _settings(cfg, str(orphan_dir), cfg["backend"])
    todo = [j for j in jobs if j.job_id not in done]
    broken = {s.label: s.error for s in specs if s.error}
    pre = [error_row(j, "error", "method unavailable: " + broken[j.label], settings)
           for j in todo if j.label in broken]
    todo = _balanced([j for j in todo if j.label not in broken], cfg["seed"])
    man = _manifest(cfg, out, resume, argv, specs, len(jobs), len(done & all_ids))
    mf.write_manifest(out / "manifest.json", man)
    writer.add(pre)
    interrupted = _dispatch(cfg, todo, settings, writer, progress)
    df = _fix_lists(assemble(shard_dir, all_ids))
    counts = {str(k): int(v) for k, v in df["status"].value_counts().items()} if len(df) else {}
    if not interrupted:
        write_paths_file(out, all_ids)
        df.to_parquet(out / "runs.parquet", index=False)
    wall = time.perf_counter() - t_start
    missing = len(all_ids) - len(df)
    man.update(status="interrupted" if interrupted else ("complete" if missing == 0 else "incomplete"),
               finished=mf.now(), wall_time=wall, counts=counts, n_rows=len(df), n_missing=missing,
               n_run=len(todo) + len(pre))
    mf.write_manifest(out / "manifest.json", man)
    code = 1 if (interrupted or missing) else (2 if any(counts.get(s, 0) for s in NOT_OK) else 0)
    return RunSummary(str(out), len(jobs), len(todo) + len(pre), counts, wall, code)
