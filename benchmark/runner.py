"""Run a config: build the jobs, dispatch them (loky, dask or in-process), write rows as shards as they
finish, resume an interrupted run, and assemble ``runs.parquet`` + ``manifest.json``.

Time limits: each plan call is limited in the worker (``benchmark.timing``). With loky, a call stuck in
C code is ended by the worker's watchdog, which writes the job's ``timeout`` row and exits; the runner
then restarts the pool and resubmits the jobs that were in flight (their rows were never written).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import sys
import time
import warnings
from concurrent.futures import FIRST_COMPLETED, wait
from dataclasses import dataclass, field
from pathlib import Path as FsPath

import numpy as np
import pandas as pd

from . import manifest as mf
from .config import ConfigError, normalise
from .jobs import Job, build_jobs, import_modules, resolve_methods
from .shards import ShardWriter, assemble, finished_ids
from .timing import THREAD_ENV, TimingSettings
from .worker import WorkerSettings, error_row, run_batch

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


def chunked(jobs: list[Job], size: int) -> list[list[Job]]:
    return [jobs[i:i + size] for i in range(0, len(jobs), size)]


def _settings(cfg: dict, orphan_dir: str, backend: str) -> WorkerSettings:
    t = cfg["timing"]
    timing = TimingSettings(warmup=int(t["warmup"]), repeats=int(t["repeats"]), min_repeats=int(t["min_repeats"]),
                            budget=float(t["budget"]), time_limit=cfg["time_limit"], grace=float(t["grace"]))
    return WorkerSettings(timing=timing, metrics=dict(cfg["metrics"]), max_path_points=int(cfg["paths"]["max_points"]),
                          orphan_dir=orphan_dir, hard_kill=backend == "loky",
                          python_path=tuple(os.path.abspath(p) for p in cfg["python_path"]),
                          imports=tuple(cfg["imports"]), backend=backend)


# -- dispatchers: each calls on_rows(rows) as chunks finish ----------------------------------------------------
def _serial(chunks, settings, on_rows, **_):
    for c in chunks:
        on_rows(run_batch(c, settings))


def _collect_orphans(orphan_dir: FsPath) -> list[dict]:
    rows = []
    for f in sorted(orphan_dir.glob("*.json")):
        try:
            rows.append(json.loads(f.read_text()))
        except (OSError, ValueError):
            continue
        f.unlink(missing_ok=True)
    return rows


def _loky(chunks, settings, on_rows, n_workers: int, chunk_size: int, **_):
    from joblib.externals.loky import get_reusable_executor
    from joblib.externals.loky.process_executor import BrokenProcessPool, TerminatedWorkerError

    orphan_dir = FsPath(settings.orphan_dir)
    pending = [c for c in chunks]
    received: set[str] = set()
    stalls = 0
    while pending:
        ex = get_reusable_executor(max_workers=n_workers, timeout=60, reuse=True, env=THREAD_ENV)
        futs = {ex.submit(run_batch, c, settings): c for c in pending}
        pending = []
        broken = False
        progressed = False
        not_done = set(futs)
        while not_done and not broken:
            done, not_done = wait(not_done, return_when=FIRST_COMPLETED)
            for f in done:
                try:
                    rows = f.result()
                except (TerminatedWorkerError, BrokenProcessPool):
                    broken = True
                    continue
                except Exception as e:  # noqa: BLE001 - e.g. a job that does not pickle
                    rows = [error_row(j, "error", f"harness: dispatch failed: {type(e).__name__}: {e}", settings)
                            for j in futs[f]]
                received.update(r["job_id"] for r in rows)
                progressed = progressed or bool(rows)
                on_rows(rows)
        if broken:
            orphans = _collect_orphans(orphan_dir)
            received.update(r["job_id"] for r in orphans)
            if orphans:
                on_rows(orphans)
                progressed = True
            ex.shutdown(wait=True, kill_workers=True)
            left = [j for c in futs.values() for j in c if j.job_id not in received]
            stalls = 0 if progressed else stalls + 1
            if stalls >= 3:
                # a worker dies on these jobs without a watchdog record (a crash, not a hang)
                rows = [error_row(j, "error", "harness: the worker process died on this job or beside it",
                                  settings) for j in left]
                on_rows(rows)
                return
            pending = chunked(left, max(1, chunk_size // 2 if stalls else chunk_size))


def _dask(chunks, settings, on_rows, n_workers: int, scheduler: str, **_):
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=40, env=THREAD_ENV)
        client = Client(cluster)
    try:
        futs = client.map(run_batch, chunks, settings=settings, pure=False)
        index = {f.key: c for f, c in zip(futs, chunks, strict=True)}
        for f in as_completed(futs):
            try:
                rows = f.result()
            except Exception as e:  # noqa: BLE001 - a task lost with its worker
                rows = [error_row(j, "error", f"harness: dask task failed: {type(e).__name__}: {e}", settings)
                        for j in index[f.key]]
            on_rows(rows)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


_DISPATCH = {"serial": _serial, "loky": _loky, "dask": _dask}


def _balanced(jobs: list[Job], seed: int) -> list[Job]:
    """A seeded shuffle, so that slow methods and families spread over the workers and the run."""
    order = np.random.default_rng(seed).permutation(len(jobs))
    return [jobs[i] for i in order]


def _fix_lists(df: pd.DataFrame) -> pd.DataFrame:
    for c in [c for c in df.columns if c.startswith("path_")]:
        df[c] = [v if isinstance(v, (list, np.ndarray)) else None for v in df[c]]
    return df


#: config keys that change what a row contains; a resumed run must agree with the first on all of them
_ROW_KEYS = ("seed", "replicates", "track", "timing", "metrics", "tracking", "paths", "time_limit")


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


def run(cfg: dict, out_dir: str | os.PathLike, resume: bool = False, retry: tuple[str, ...] = (),
        progress: bool = True, argv: list[str] | None = None) -> RunSummary:
    """Run ``cfg`` into ``out_dir``. Without ``resume`` an earlier run there is removed first; with it,
    jobs that already have a row are skipped (``retry`` statuses are run again). Returns a summary whose
    ``exit_code`` is 0 (all rows fine) or 2 (some rows error/timeout)."""
    t_start = time.perf_counter()
    cfg = normalise(cfg)
    out = FsPath(out_dir)
    shard_dir, orphan_dir = out / "shards", out / "orphans"
    if not resume:
        for p in (shard_dir, orphan_dir):
            shutil.rmtree(p, ignore_errors=True)
        for f in ("runs.parquet", "manifest.json"):
            (out / f).unlink(missing_ok=True)
    out.mkdir(parents=True, exist_ok=True)
    import_modules(list(cfg["imports"]), [os.path.abspath(p) for p in cfg["python_path"]])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        specs = resolve_methods(cfg)
    for w in caught:
        print(f"uuvbench: warning: {w.message}", file=sys.stderr)
    jobs = build_jobs(cfg, specs)
    all_ids = {j.job_id for j in jobs}
    if len(all_ids) != len(jobs):
        raise RuntimeError("duplicate job ids: two jobs have the same identity")
    if resume:
        _check_resumable(out / "manifest.json", cfg)
    done = finished_ids(shard_dir, retry) if resume else set()
    # rows from a watchdog that fired after the last shard was written
    writer = ShardWriter(shard_dir)
    orphans = _collect_orphans(orphan_dir) if orphan_dir.exists() else []
    writer.add(orphans)
    done |= {r["job_id"] for r in orphans}
    backend = cfg["backend"]
    settings = _settings(cfg, str(orphan_dir), backend)
    todo = [j for j in jobs if j.job_id not in done]
    broken = {s.label: s.error for s in specs if s.error}
    pre = [error_row(j, "error", "method unavailable: " + broken[j.label], settings)
           for j in todo if j.label in broken]
    todo = _balanced([j for j in todo if j.label not in broken], cfg["seed"])
    man = {"status": "running", "started": mf.now(), "command": argv if argv is not None else sys.argv,
           "out_dir": str(out), "resume": resume, "seed": cfg["seed"], "config": cfg,
           "methods": [{"name": s.name, "label": s.label, "params": s.params, "module": s.module,
                        "capabilities": s.capabilities, "error": s.error}
                       for s in specs],
           "n_jobs": len(jobs), "n_already_done": len(done & all_ids),
           "backend": backend, "workers": cfg["jobs"], "scheduler": cfg["scheduler"],
           "provenance": mf.provenance()}
    mf.write_manifest(out / "manifest.json", man)
    writer.add(pre)
    n_workers = int(cfg["jobs"])
    chunk = int(cfg["chunk"]) or max(1, min(25, math.ceil(len(todo) / (n_workers * 8)) if todo else 1))
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=len(todo), unit="job", desc="uuvbench run", file=sys.stderr, mininterval=0.5,
                   disable=None)

    def on_rows(rows):
        writer.add(rows)
        if bar is not None:
            bar.update(len(rows))

    interrupted = False
    try:
        if todo:
            _DISPATCH[backend](chunked(todo, chunk), settings, on_rows, n_workers=n_workers, chunk_size=chunk,
                               scheduler=cfg["scheduler"])
    except KeyboardInterrupt:
        interrupted = True
    finally:
        writer.close()
        if bar is not None:
            bar.close()
    df = _fix_lists(assemble(shard_dir, all_ids))
    counts = {str(k): int(v) for k, v in df["status"].value_counts().items()} if len(df) else {}
    if not interrupted:
        df.to_parquet(out / "runs.parquet", index=False)
    wall = time.perf_counter() - t_start
    missing = len(all_ids) - len(df)
    man.update(status="interrupted" if interrupted else ("complete" if missing == 0 else "incomplete"),
               finished=mf.now(), wall_time=wall, counts=counts, n_rows=len(df), n_missing=missing,
               n_run=len(todo) + len(pre))
    mf.write_manifest(out / "manifest.json", man)
    code = 1 if (interrupted or missing) else (2 if any(counts.get(s, 0) for s in NOT_OK) else 0)
    return RunSummary(str(out), len(jobs), len(todo) + len(pre), counts, wall, code)
