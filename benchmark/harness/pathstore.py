"""The run's exact paths: every ok path's pieces by their defining floats, in ``RUN_DIR/paths.parquet``.

One row per piece: ``job_id`` (the row of ``runs.parquet`` it belongs to), ``role`` (``method``: the path the
method returned; ``reference``: the physical reference's witness path of the job's scenario), ``piece`` (its
index in the path), ``kind`` and ``params`` (float64 list). The floats are the ones the piece holds, so a
loaded path is the same object bit for bit (``load_paths``), and anyone can re-verify a path or add a metric
later without re-planning. Kinds (frame and units of ``methods.geometry``: m, rad):

* ``line``: x0, y0, x1, y1, ux, uy, length (end points, unit direction, length as the piece holds them);
* ``arc``: cx, cy, radius, start_angle, sweep;
* ``bezier`` / ``cubic`` (a ``CubicBezier``): ox, oy, angle, then the control points in the piece's local
  frame (world = origin + R(angle) local), x and y alternating;
* ``clothoid``: x0, y0, heading, curvature, rate, length (``Clothoid.params``).

Another piece type is stored once its codec is registered (``register_piece_codec``); a path with a piece of
no known kind is not stored (its row says so: ``exact_path`` False).

Written shard by shard beside the rows (``shards/paths-<name>.parquet`` next to ``shards/shard-<name>.parquet``,
the paths file first), so an interrupted run keeps the paths of the rows it kept; ``assemble_paths`` keeps,
per job, the records written with the job's last row.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path as FsPath

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from methods.geometry import Arc, Bezier, CubicBezier, Line, Path, Piece
from methods.geometry.clothoid import Clothoid

__all__ = ["PathStoreError", "PieceCodec", "ROLES", "register_piece_codec", "encode_path", "decode_path",
           "records", "write_paths_shard", "assemble_paths", "write_paths_file", "load_paths", "PATHS_FILE"]

PATHS_FILE = "paths.parquet"
#: what a stored path is: the method's, or the reference witness of the job's scenario
ROLES = ("method", "reference")
_SCHEMA = pa.schema([("job_id", pa.string()), ("role", pa.string()), ("piece", pa.int32()), ("kind", pa.string()),
                     ("params", pa.list_(pa.float64()))])


class PathStoreError(ValueError):
    """A path that cannot be stored or read back (a piece of no registered kind, malformed records)."""


@dataclass(frozen=True)
class PieceCodec:
    """How one piece type is stored: ``kind`` (its label in the file), ``encode(piece) -> list[float]`` and
    ``decode(floats) -> piece`` (the same piece, bit for bit)."""

    kind: str
    cls: type
    encode: Callable[[Piece], list[float]]
    decode: Callable[[list[float]], Piece]


def _line_floats(p: Line) -> list[float]:
    x0, y0, x1, y1, ux, uy = p._f
    return [x0, y0, x1, y1, ux, uy, p.length]


def _line(f: list[float]) -> Line:
    # the Line's one state layout (``Line._assign``) set from the stored floats: the constructor would recompute
    # the direction or the end point, and a segment built along a known direction keeps both as given
    x0, y0, x1, y1, ux, uy, length = (float(v) for v in f)
    p = Line.__new__(Line)
    p._assign(x0, y0, x1, y1, ux, uy, length)
    return p


def _arc_floats(p: Arc) -> list[float]:
    c = p.center
    return [float(c[0]), float(c[1]), p.radius, p.start_angle, p.sweep]


def _arc(f: list[float]) -> Arc:
    cx, cy, r, a, sw = (float(v) for v in f)
    return Arc((cx, cy), r, a, sw)


def _bezier_floats(p: Bezier) -> list[float]:
    return [float(p.origin[0]), float(p.origin[1]), p.angle, *np.asarray(p._rel, dtype=float).ravel().tolist()]


def _bezier_of(cls: type) -> Callable[[list[float]], Bezier]:
    def decode(f: list[float]) -> Bezier:
        if len(f) < 7 or (len(f) - 3) % 2:
            raise PathStoreError(f"a Bézier record holds origin, angle and >= 2 control points, got {len(f)} floats")
        local = np.array(f[3:], dtype=float).reshape(-1, 2)
        return cls(local, origin=np.array(f[:2], dtype=float), angle=float(f[2]))
    return decode


def _clothoid(f: list[float]) -> Clothoid:
    x0, y0, heading, k0, dk, length = (float(v) for v in f)
    return Clothoid((x0, y0), heading, k0, dk, length)


_CODECS: list[PieceCodec] = [
    PieceCodec("line", Line, _line_floats, _line),
    PieceCodec("arc", Arc, _arc_floats, _arc),
    PieceCodec("cubic", CubicBezier, _bezier_floats, _bezier_of(CubicBezier)),
    PieceCodec("bezier", Bezier, _bezier_floats, _bezier_of(Bezier)),
    PieceCodec("clothoid", Clothoid, lambda p: list(p.params), _clothoid),
]


def register_piece_codec(codec: PieceCodec) -> None:
    """Store pieces of ``codec.cls`` (exactly that type) as ``codec.kind`` from now on."""
    if not isinstance(codec, PieceCodec):
        raise PathStoreError(f"register_piece_codec takes a PieceCodec, got {type(codec).__name__}")
    if any(c.kind == codec.kind or c.cls is codec.cls for c in _CODECS):
        raise PathStoreError(f"a codec for kind {codec.kind!r} or type {codec.cls.__name__} is already registered")
    _CODECS.insert(0, codec)


def _codec_of(piece: Piece) -> PieceCodec:
    for c in _CODECS:
        if type(piece) is c.cls:
            return c
    raise PathStoreError(f"no stored form for a {type(piece).__name__} piece; known: "
                         f"{[c.cls.__name__ for c in _CODECS]} (register_piece_codec adds one)")


def encode_path(path: Path) -> list[tuple[str, list[float]]]:
    """(kind, floats) of every piece of ``path``, in order (PathStoreError for a piece of no known kind)."""
    out = []
    for p in path.pieces:
        c = _codec_of(p)
        out.append((c.kind, [float(v) for v in c.encode(p)]))
    return out


def decode_path(pieces: Iterable[tuple[str, Iterable[float]]]) -> Path:
    """The ``Path`` of stored (kind, floats) records (PathStoreError for an unknown kind or bad floats)."""
    by_kind = {c.kind: c for c in _CODECS}
    out = []
    for kind, floats in pieces:
        if kind not in by_kind:
            raise PathStoreError(f"unknown piece kind {kind!r} in the path store; known: {sorted(by_kind)}")
        try:
            out.append(by_kind[kind].decode([float(v) for v in floats]))
        except PathStoreError:
            raise
        except (ValueError, TypeError) as e:
            raise PathStoreError(f"a stored {kind!r} piece does not rebuild: {e}") from None
    return Path(out)


def records(job_id: str, role: str, encoded: list[tuple[str, list[float]]]) -> list[dict]:
    """The file rows of one encoded path."""
    if role not in ROLES:
        raise PathStoreError(f"role must be one of {ROLES}, got {role!r}")
    return [{"job_id": job_id, "role": role, "piece": i, "kind": k, "params": f} for i, (k, f) in enumerate(encoded)]


def write_paths_shard(path: FsPath, recs: list[dict]) -> None:
    """Write records to ``path`` atomically (a temporary name, then a rename)."""
    table = pa.Table.from_pylist(recs, schema=_SCHEMA)
    tmp = path.with_name(f".{path.name}.tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, path)


def _read(files: list[FsPath]) -> pd.DataFrame:
    frames = []
    for f in files:
        try:
            t = pq.read_table(f).to_pandas()
        except Exception:  # noqa: BLE001 - a shard cut short by a crash: its rows are not kept either
            continue
        frames.append(t.assign(_shard=f.name.split("-", 1)[1]))
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=[*_SCHEMA.names, "_shard"])


def assemble_paths(shard_dir: str | os.PathLike, job_ids: set[str] | None = None) -> pd.DataFrame:
    """The path records of each job as written with its last row (the shard its row in ``runs.parquet``
    comes from), restricted to ``job_ids`` when given; sorted by job, role, piece."""
    d = FsPath(shard_dir)
    last: dict[str, str] = {}
    for f in sorted(d.glob("shard-*.parquet")):
        try:
            ids = pq.read_table(f, columns=["job_id"]).column("job_id").to_pylist()
        except Exception:  # noqa: BLE001 - as in shards.read_shards
            continue
        for j in ids:
            last[j] = f.name.split("-", 1)[1]
    recs = _read(sorted(d.glob("paths-*.parquet")))
    if recs.empty:
        return recs.drop(columns="_shard")
    keep = recs["_shard"] == recs["job_id"].map(last)
    if job_ids is not None:
        keep &= recs["job_id"].isin(job_ids)
    out = recs[keep].drop(columns="_shard")
    return out.sort_values(["job_id", "role", "piece"], kind="stable").reset_index(drop=True)


def write_paths_file(run_dir: str | os.PathLike, job_ids: set[str] | None = None) -> int:
    """Assemble the run's path shards into ``RUN_DIR/paths.parquet`` (atomically); returns the records
    written."""
    run = FsPath(run_dir)
    df = assemble_paths(run / "shards", job_ids)
    table = pa.Table.from_pandas(df[list(_SCHEMA.names)], schema=_SCHEMA, preserve_index=False)
    tmp = run / f".{PATHS_FILE}.tmp"
    pq.write_table(table, tmp)
    os.replace(tmp, run / PATHS_FILE)
    return table.num_rows


def load_paths(run_dir: str | os.PathLike, role: str = "method") -> dict[str, Path]:
    """Every stored path of a run, job id -> ``Path`` (``role`` "method": the methods' paths; "reference":
    the reference witness of each job's scenario). Reads ``paths.parquet``, or the shards of a run that
    did not finish."""
    if role not in ROLES:
        raise PathStoreError(f"role must be one of {ROLES}, got {role!r}")
    run = FsPath(run_dir)
    f = run / PATHS_FILE
    if f.exists():
        df = pq.read_table(f).to_pandas()
    elif (run / "shards").is_dir():
        df = assemble_paths(run / "shards")
    else:
        raise FileNotFoundError(f"{run} holds neither {PATHS_FILE} nor shards/: not a run directory")
    df = df[df["role"] == role]
    out: dict[str, Path] = {}
    for jid, g in df.groupby("job_id", sort=True):
        g = g.sort_values("piece")
        if list(g["piece"]) != list(range(len(g))):
            raise PathStoreError(f"job {jid}: stored pieces {list(g['piece'])} are not 0..{len(g) - 1}")
        out[str(jid)] = decode_path(zip(g["kind"], g["params"], strict=True))
    return out
