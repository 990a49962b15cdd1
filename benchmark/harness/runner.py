"""Run a config: build the jobs, dispatch them (the harness's process pool, dask or in-process:
``benchmark.harness.dispatch``), write rows as shards as they finish, resume an interrupted run, and assemble
``runs.parquet`` + ``manifest.json``.

Time limits: each plan call is limited in the worker (``benchmark.harness.timing``); on the ``process``
backend a call held in native code past its limit plus ``grace`` has its worker killed and replaced by the
pool, which writes the job's ``timeout`` row (``benchmark.harness.pool``).

Interruption: SIGINT or SIGTERM during the dispatch sets ``timing.INTERRUPT`` and stops the run; the rows
already received are written, ``runs.parquet`` is not, the manifest says ``interrupted``, and the summary
counts the rows written and the rows missing and gives the command that resumes the run.
"""

from __future__ import annotations

import json
import math
import os
import shlex
import signal
import sys
import threading
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path as FsPath

import numpy as np
import pandas as pd

from . import manifest as mf
from . import rundir
from .config import ConfigError, metric_settings_of, normalise
from .dispatch import DISPATCH, chunked
from .jobs import Job, MethodSpec, build_jobs, resolve_methods
from .pathstore import write_paths_file
from .progress import Progress
from .rundir import RunDirError, RunLock
from .shards import ShardWriter, assemble, finished_ids
from .timing import INTERRUPT, TimingSettings
from .worker import WorkerSettings, error_row

__all__ = ["RunSummary", "RunDirError", "run", "chunked", "NOT_OK", "EXIT_INTERRUPTED"]

#: statuses that make the exit code 2
NOT_OK = ("error", "timeout", "crashed")
#: the exit code of an interrupted run (128 + SIGINT, as a shell reports it)
EXIT_INTERRUPTED = 130


@dataclass
class RunSummary:
    """What a run did. n_jobs: jobs of the config; n_run: jobs dispatched by this call; n_rows: rows in the run
    directory (one per job at most); n_missing: jobs without a row; resume_command: the command line that
    continues the run (set when it was interrupted or rows are missing, and the command line is known)."""

    out_dir: str
    n_jobs: int
    n_run: int
    counts: dict[str, int] = field(default_factory=dict)
    wall_time: float = 0.0
    exit_code: int = 0
    n_rows: int = 0
    n_missing: int = 0
    interrupted: bool = False
    resume_command: str = ""


def _settings(cfg: dict, backend: str) -> WorkerSettings:
    t = cfg["timing"]
    timing = TimingSettings(warmup=int(t["warmup"]), repeats=int(t["repeats"]), min_repeats=int(t["min_repeats"]),
                            budget=float(t["budget"]), time_limit=cfg["time_limit"], grace=float(t["grace"]))
    return WorkerSettings(timing=timing, metrics=metric_settings_of(cfg),
                          max_path_points=int(cfg["paths"]["max_points"]),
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
_ROW_KEYS = ("seed", "replicates", "track", "timing", "metrics", "route", "tracking", "paths", "time_limit",
             "encounter")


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


class _Interrupts:
    """SIGINT and SIGTERM, while the jobs run, become the run's interrupt: ``timing.INTERRUPT`` is set (so that
    the worker tells it from a KeyboardInterrupt a method raises) and KeyboardInterrupt is raised here. Only
    on the main thread (elsewhere signals cannot be handled); the previous handlers come back afterwards."""

    def __enter__(self) -> _Interrupts:
        INTERRUPT.clear()
        self._old: dict[int, object] = {}
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._handle)
        return self

    @staticmethod
    def _handle(signum, frame) -> None:
        if INTERRUPT.is_set():  # a second signal while the run is being closed: let the closing finish
            return
        INTERRUPT.set()
        raise KeyboardInterrupt(f"signal {signal.Signals(signum).name}")

    def __exit__(self, *exc) -> None:
        for sig, h in self._old.items():
            signal.signal(sig, h)
        INTERRUPT.clear()


def _chunk_size(cfg: dict, n_todo: int) -> int:
    n_workers = int(cfg["jobs"])
    return int(cfg["chunk"]) or max(1, min(25, math.ceil(n_todo / (n_workers * 8)) if n_todo else 1))


def _dispatch(cfg: dict, todo: list[Job], settings: WorkerSettings, writer: ShardWriter, progress: bool) -> bool:
    """Run ``todo`` on the config's backend, writing rows as they come; returns whether it was interrupted."""
    chunk = _chunk_size(cfg, len(todo))
    bar = Progress(len(todo), "uuvbench run", enabled=progress)

    def on_rows(rows):
        writer.add(rows)
        bar.update(len(rows))

    try:
        with _Interrupts():
            try:
                if todo:
                    DISPATCH[cfg["backend"]](chunked(todo, chunk), settings, on_rows, n_workers=int(cfg["jobs"]),
                                             chunk_size=chunk, scheduler=cfg["scheduler"],
                                             worker_memory=cfg["worker_memory"])
            except KeyboardInterrupt:
                return True
            finally:
                writer.close()
    finally:
        bar.close()
    return False


def resume_command(argv: list[str] | None) -> str:
    """The command line that continues the run of ``argv`` (``uuvbench run ... --resume``); "" when ``argv``
    is not a ``uuvbench run`` command line."""
    if not argv or "run" not in argv[1:]:
        return ""
    args = [a for a in argv[1:] if a != "--force"]  # --force would delete what is to be continued
    if "--resume" not in args:
        args.append("--resume")
    return shlex.join(["uuvbench", *args])


def run(cfg: dict, out_dir: str | os.PathLike, resume: bool = False, retry: tuple[str, ...] = (),
        progress: bool = True, argv: list[str] | None = None, force: bool = False) -> RunSummary:
    """Run ``cfg`` into ``out_dir``. The config is validated whole first (ConfigError). A directory holding an
    earlier run needs ``resume`` (jobs that already have a row are skipped; ``retry`` statuses are run again)
    or ``force`` (the earlier run and its report are deleted first), else ``RunDirError``; a directory another
    live run is writing into, or one that cannot be written, is refused too (``benchmark.harness.rundir``).
    Returns a summary whose ``exit_code`` is 0 (all rows fine), 2 (some rows error, timeout or crashed), 1
    (rows missing) or ``EXIT_INTERRUPTED`` (130: SIGINT/SIGTERM; ``runs.parquet`` is not written)."""
    t_start = time.perf_counter()
    cfg = normalise(cfg)
    out = FsPath(out_dir)
    with RunLock(out):
        rundir.prepare(out, resume=resume, force=force)
        return _run_in(cfg, out, resume, retry, progress, argv, t_start)


def _run_in(cfg: dict, out: FsPath, resume: bool, retry: tuple[str, ...], progress: bool, argv, t_start: float
            ) -> RunSummary:
    shard_dir = out / "shards"
    specs, jobs = _specs_and_jobs(cfg)
    all_ids = {j.job_id for j in jobs}
    if resume:
        _check_resumable(out / "manifest.json", cfg)
    done = finished_ids(shard_dir, retry) if resume else set()
    writer = ShardWriter(shard_dir)
    settings = _settings(cfg, cfg["backend"])
    todo = [j for j in jobs if j.job_id not in done]
    broken = {s.label: s.error for s in specs if s.error}
    pre = [error_row(j, "error", "method unavailable: " + broken[j.label], settings)
           for j in todo if j.label in broken]
    todo = _balanced([j for j in todo if j.label not in broken], cfg["seed"])
    man = _manifest(cfg, out, resume, argv, specs, len(jobs), len(done & all_ids))
    mf.write_manifest(out / "manifest.json", man)
    writer.add(pre)
    try:
        interrupted = _dispatch(cfg, todo, settings, writer, progress)
    except BaseException as e:
        man.update(status="failed", finished=mf.now(), error=f"{type(e).__name__}: {e}")
        mf.write_manifest(out / "manifest.json", man)
        raise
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
    if interrupted:
        code = EXIT_INTERRUPTED
    else:
        code = 1 if missing else (2 if any(counts.get(s, 0) for s in NOT_OK) else 0)
    return RunSummary(str(out), len(jobs), len(todo) + len(pre), counts, wall, code, n_rows=len(df),
                      n_missing=missing, interrupted=interrupted,
                      resume_command=resume_command(argv) if (missing or interrupted) else "")
