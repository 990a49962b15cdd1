"""Dispatchers: run chunks of jobs in-process (``serial``), on the harness's own pool of worker processes
(``process``: isolation, hard time limits, crash attribution; ``benchmark.harness.pool``) or on a dask cluster
(``dask``), calling ``on_rows(rows)`` as rows finish. Chosen by the config's ``backend`` (``DISPATCH``)."""

from __future__ import annotations

from collections.abc import Callable

from .jobs import Job
from .pool import ProcessPool
from .timing import INTERRUPT, THREAD_ENV
from .worker import WorkerSettings, error_row, run_batch, run_job

__all__ = ["DISPATCH", "chunked"]

OnRows = Callable[[list[dict]], None]


def chunked(jobs: list[Job], size: int) -> list[list[Job]]:
    if size < 1:
        raise ValueError(f"chunk size must be >= 1, got {size}")
    return [jobs[i:i + size] for i in range(0, len(jobs), size)]


def _serial(chunks: list[list[Job]], settings: WorkerSettings, on_rows: OnRows, **_) -> None:
    """In this process, one job after the other (no hard limit: a call held in native code holds the run; a
    method that ends the process ends the run). A method that swallows the run's interrupt still stops it
    after its job."""
    for c in chunks:
        for j in c:
            on_rows([run_job(j, settings)])
            if INTERRUPT.is_set():
                raise KeyboardInterrupt


def _process(chunks: list[list[Job]], settings: WorkerSettings, on_rows: OnRows, n_workers: int, **_) -> None:
    ProcessPool(n_workers, settings, on_rows).run(chunks)


def _dask(chunks: list[list[Job]], settings: WorkerSettings, on_rows: OnRows, n_workers: int, scheduler: str,
          worker_memory: float = 4.0, **_) -> None:
    """A dask cluster at ``scheduler``, or a local one of ``n_workers`` single-threaded processes, each limited
    to ``worker_memory`` GiB. Its time limits are the in-process ones only (a call held in native code holds
    its worker; a task lost with its worker makes error rows for its whole chunk)."""
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=40, env=THREAD_ENV,
                               memory_limit=int(worker_memory * 2**30))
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
DISPATCH = {"serial": _serial, "process": _process, "dask": _dask}
