"""Dispatchers: run chunks of jobs in-process (``serial``), on a loky process pool (``loky``, with the
watchdog's orphan rows and pool restarts) or on a dask cluster (``dask``), calling ``on_rows(rows)`` as each
chunk finishes. Chosen by the config's ``backend`` (``DISPATCH``)."""

from __future__ import annotations

import json
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, wait
from pathlib import Path as FsPath

from .jobs import Job
from .timing import THREAD_ENV
from .worker import WorkerSettings, error_row, run_batch

__all__ = ["DISPATCH", "chunked", "collect_orphans"]

OnRows = Callable[[list[dict]], None]


def chunked(jobs: list[Job], size: int) -> list[list[Job]]:
    return [jobs[i:i + size] for i in range(0, len(jobs), size)]


def _serial(chunks: list[list[Job]], settings: WorkerSettings, on_rows: OnRows, **_) -> None:
    for c in chunks:
        on_rows(run_batch(c, settings))


def collect_orphans(orphan_dir: FsPath) -> list[dict]:
    """The rows the watchdog wrote for jobs it ended the worker for (the files are removed once read)."""
    rows = []
    for f in sorted(orphan_dir.glob("*.json")):
        try:
            rows.append(json.loads(f.read_text()))
        except (OSError, ValueError):
            continue
        f.unlink(missing_ok=True)
    return rows


def _loky(chunks: list[list[Job]], settings: WorkerSettings, on_rows: OnRows, n_workers: int, chunk_size: int,
          **_) -> None:
    """A reusable loky pool; when a worker dies (the watchdog ended it, or a crash) the pool restarts and the
    jobs in flight without a row are resubmitted in smaller chunks; after three rounds without progress they
    are recorded as errors."""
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
            orphans = collect_orphans(orphan_dir)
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


def _dask(chunks: list[list[Job]], settings: WorkerSettings, on_rows: OnRows, n_workers: int, scheduler: str,
          **_) -> None:
    """A dask cluster at ``scheduler``, or a local one of ``n_workers`` single-threaded processes."""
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


#: backend name -> dispatcher(chunks, settings, on_rows, n_workers=, chunk_size=, scheduler=)
DISPATCH = {"serial": _serial, "loky": _loky, "dask": _dask}
