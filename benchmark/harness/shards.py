"""Rows on disk as they finish: parquet shards in ``RUN_DIR/shards/``, assembled into ``runs.parquet``.

Each shard is written to a temporary name and renamed, so a killed run leaves only whole shards. Shard
names sort in writing order; when a job has rows in several shards (a resumed run that retried it), the
last one wins, so the assembled table has exactly one row per job.

A row may carry its exact paths under the key ``PATHS_KEY`` (a list of (role, encoded path), see
``benchmark.harness.pathstore``): they are written to ``paths-<name>.parquet`` beside ``shard-<name>.parquet``,
before it, and never into the rows table.
"""

from __future__ import annotations

import os
import time
from pathlib import Path as FsPath

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from .pathstore import records, write_paths_shard

__all__ = ["ShardWriter", "read_shards", "finished_ids", "assemble", "PATHS_KEY"]

#: the row key under which a worker hands its job's exact paths to the writer
PATHS_KEY = "_paths"


class ShardWriter:
    """Buffer rows; write a shard every ``max_rows`` rows or ``max_seconds`` seconds (and on ``close``)."""

    def __init__(self, directory: str | os.PathLike, max_rows: int = 500, max_seconds: float = 2.0):
        self.dir = FsPath(directory)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.max_rows, self.max_seconds = max_rows, max_seconds
        self._rows: list[dict] = []
        self._last = time.monotonic()
        self.written = 0

    def add(self, rows: list[dict]) -> None:
        self._rows.extend(rows)
        if len(self._rows) >= self.max_rows or time.monotonic() - self._last >= self.max_seconds:
            self.flush()

    def flush(self) -> None:
        self._last = time.monotonic()
        if not self._rows:
            return
        recs = []
        for r in self._rows:
            for role, encoded in r.pop(PATHS_KEY, None) or ():
                recs += records(r["job_id"], role, encoded)
        table = pa.Table.from_pandas(pd.DataFrame(self._rows), preserve_index=False)
        stem = f"{time.time_ns():020d}-{os.getpid()}"
        name = f"shard-{stem}"
        if recs:  # the paths first: a crash between the two files leaves paths without rows, which are ignored
            write_paths_shard(self.dir / f"paths-{stem}.parquet", recs)
        tmp = self.dir / f".{name}.tmp"
        pq.write_table(table, tmp)
        os.replace(tmp, self.dir / f"{name}.parquet")
        self.written += len(self._rows)
        self._rows = []

    def close(self) -> None:
        self.flush()


def read_shards(directory: str | os.PathLike, columns: list[str] | None = None) -> pd.DataFrame:
    """Every row of every shard, in writing order (empty frame when there is none)."""
    files = sorted(FsPath(directory).glob("shard-*.parquet"))
    if not files:
        return pd.DataFrame(columns=columns or ["job_id", "status"])
    frames = []
    for f in files:
        try:
            frames.append(pq.read_table(f, columns=columns).to_pandas())
        except Exception:  # noqa: BLE001 - a shard cut short by a crash of the file system: skip it
            continue
    frames = [f for f in frames if len(f)]
    if not frames:
        return pd.DataFrame(columns=columns or ["job_id", "status"])
    return pd.concat(frames, ignore_index=True)


def finished_ids(directory: str | os.PathLike, retry: tuple[str, ...] = ()) -> set[str]:
    """Job ids with a row, minus those whose last row has a status in ``retry``."""
    df = read_shards(directory, ["job_id", "status"])
    if df.empty:
        return set()
    last = df.drop_duplicates("job_id", keep="last")
    return set(last.loc[~last["status"].isin(retry), "job_id"])


def assemble(directory: str | os.PathLike, job_ids: set[str] | None = None) -> pd.DataFrame:
    """One row per job (the last written), restricted to ``job_ids`` when given."""
    df = read_shards(directory)
    if df.empty:
        return df
    df = df.drop_duplicates("job_id", keep="last")
    if job_ids is not None:
        df = df[df["job_id"].isin(job_ids)]
    return df.reset_index(drop=True)
