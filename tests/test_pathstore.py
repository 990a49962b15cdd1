"""The run's exact path store: every piece type round-trips bit for bit, shards keep the paths of the rows
they keep, and a run's stored paths give back every metric of its rows without re-planning (issue 13)."""

from __future__ import annotations

import json
import math

import helpers_methods as hm
import numpy as np
import pandas as pd
import pytest

from benchmark import load_paths
from benchmark.harness.pathstore import (
    PATHS_FILE,
    PathStoreError,
    PieceCodec,
    assemble_paths,
    decode_path,
    encode_path,
    register_piece_codec,
)
from benchmark.harness.runner import run
from benchmark.harness.shards import PATHS_KEY, ShardWriter
from benchmark.metrics import METRIC_COLUMNS, path_metrics
from methods.geometry import Arc, Bezier, CubicBezier, Line, Path, Piece
from methods.geometry import unchecked as uc
from methods.geometry.clothoid import Clothoid
from scenarios.families import make_scenario

TESTS = str(__import__("pathlib").Path(__file__).resolve().parent)


@pytest.fixture(autouse=True)
def _registered():
    hm.register_all()
    yield
    hm.unregister_all()


def _every_piece_type() -> list[Piece]:
    rng = np.random.default_rng(7)
    a = 1e5 + rng.normal(size=2)  # far from the origin: every float matters
    return [
        Line(a, a + [3.0, 4.0]),
        Line(a, a + [3.0, 4.0001], direction=[0.6, 0.8]),          # the end point is recomputed along u
        uc.line(float(a[0]), float(a[1]), 7.25, math.cos(0.3), math.sin(0.3)),
        Arc(a, 12.5, 0.4, -2.1),
        Arc.from_pose(a, 1.1, -0.07, 9.0),
        Bezier([[0.0, 0.0], [1.0, 2.0], [3.0, -1.0]]),
        Bezier(rng.normal(size=(6, 2)), origin=a, angle=0.7),
        CubicBezier([[1.0, 1.0], [2.0, 3.0], [4.0, 3.0], [5.0, 1.0]]),
        uc.bezier(rng.normal(size=(4, 2)), np.array(a), -1.3),
        Clothoid(a, 0.3, -0.05, 0.0123, 17.5),
    ]


def test_every_piece_type_round_trips_bit_for_bit():
    pieces = _every_piece_type()
    enc = encode_path(Path(pieces))
    back = decode_path(enc)
    assert [type(p) for p in back.pieces] == [type(p) for p in pieces]
    assert encode_path(back) == enc  # the very same floats (== on floats is bitwise here: no NaN)
    s = np.linspace(0.0, 1.0, 37)
    for p, q in zip(pieces, back.pieces, strict=True):
        assert q.length == p.length
        for f in ("point_at", "heading_at", "curvature_at"):
            assert np.array_equal(getattr(p, f)(s * p.length), getattr(q, f)(s * q.length))
        assert p.max_abs_curvature() == q.max_abs_curvature()
    # and through a parquet file
    recs = [{"job_id": "j", "role": "method", "piece": i, "kind": k, "params": f} for i, (k, f) in enumerate(enc)]
    import pyarrow as pa
    import pyarrow.parquet as pq

    from benchmark.harness import pathstore
    tmp = pa.Table.from_pylist(recs, schema=pathstore._SCHEMA)
    buf = pa.BufferOutputStream()
    pq.write_table(tmp, buf)
    df = pq.read_table(pa.BufferReader(buf.getvalue())).to_pandas()
    assert encode_path(decode_path(zip(df["kind"], df["params"], strict=True))) == enc


def test_unknown_pieces_are_refused_and_a_codec_registers_them():
    class Stub(Piece):  # a straight piece of another type
        def __init__(self, x):
            self.x = float(x)
        length = property(lambda self: self.x)
        point_at = lambda self, s: np.stack([np.atleast_1d(s), 0 * np.atleast_1d(s)], axis=1)  # noqa: E731
        heading_at = lambda self, s: 0 * np.atleast_1d(s)  # noqa: E731
        curvature_at = heading_at
        max_abs_curvature = lambda self: 0.0  # noqa: E731
        max_abs_curvature_rate = max_abs_curvature
        project = lambda self, p: (min(max(p[0], 0), self.x), 0.0)  # noqa: E731

    with pytest.raises(PathStoreError, match="no stored form for a Stub piece"):
        encode_path(Path([Stub(2.0)]))
    with pytest.raises(PathStoreError, match="unknown piece kind 'stub'"):
        decode_path([("stub", [2.0])])
    from benchmark.harness import pathstore
    register_piece_codec(PieceCodec("stub", Stub, lambda p: [p.x], lambda f: Stub(f[0])))
    try:
        assert decode_path(encode_path(Path([Stub(2.0)]))).pieces[0].x == 2.0
        with pytest.raises(PathStoreError, match="already registered"):
            register_piece_codec(PieceCodec("stub", Stub, lambda p: [p.x], lambda f: Stub(f[0])))
    finally:
        pathstore._CODECS[:] = [c for c in pathstore._CODECS if c.kind != "stub"]
    with pytest.raises(PathStoreError, match="control points"):
        decode_path([("cubic", [0.0, 0.0, 0.0, 1.0])])


def _row(job_id, path=None):
    r = {"job_id": job_id, "status": "ok" if path is not None else "error"}
    if path is not None:
        r[PATHS_KEY] = [("method", encode_path(path))]
    return r


def test_shards_keep_the_paths_written_with_each_jobs_last_row(tmp_path):
    a = Path([Line([0.0, 0.0], [1.0, 0.0])])
    b = Path([Arc([0.0, 0.0], 2.0, 0.0, 1.0), Line([2 * math.cos(1.0), 2 * math.sin(1.0)], [0.0, 3.0])])
    w = ShardWriter(tmp_path, max_rows=1)
    w.add([_row("j1", a)])
    w.add([_row("j2", b)])
    w.add([_row("j1")])         # j1 retried (a resumed run): its last row has no path
    w.close()
    shards = sorted(tmp_path.glob("*.parquet"))
    assert len(shards) == 5     # three row shards, two path shards; no path column in the rows
    assert all(PATHS_KEY not in pd.read_parquet(f).columns for f in tmp_path.glob("shard-*.parquet"))
    recs = assemble_paths(tmp_path)
    assert set(recs["job_id"]) == {"j2"} and list(recs["piece"]) == [0, 1]
    # a path shard whose row shard never got written (a crash between the two files) is ignored
    from benchmark.harness.pathstore import records, write_paths_shard
    write_paths_shard(tmp_path / "paths-99999999999999999999-1.parquet", records("j3", "method", encode_path(a)))
    assert set(assemble_paths(tmp_path)["job_id"]) == {"j2"}
    assert set(assemble_paths(tmp_path, {"j1"})["job_id"]) == set()


def test_a_runs_stored_paths_give_back_every_metric_of_its_rows(tmp_path):
    cfg = {"methods": ["g2cbs", "dubins", hm.POLYLINE], "imports": ["helpers_methods"], "python_path": [TESTS],
           "backend": "serial", "families": {"paper": {}, "single": {"n": 3}}, "track": False,
           "timing": {"warmup": 0, "repeats": 1, "budget": 0.0}}
    run(cfg, tmp_path, progress=False)
    df = pd.read_parquet(tmp_path / "runs.parquet")
    assert (tmp_path / PATHS_FILE).exists()
    paths = load_paths(tmp_path)
    ok = df[df["status"] == "ok"]
    assert set(paths) == set(ok["job_id"]) and ok["exact_path"].all() and not df.loc[~df.index.isin(ok.index),
                                                                                      "exact_path"].any()
    for _, r in ok.iterrows():
        sc = make_scenario(r["family"], int(r["seed"]), int(r["index"]), **json.loads(r["overrides"]))
        m = path_metrics(paths[r["job_id"]], sc)
        for c in METRIC_COLUMNS:
            a, b = m[c], r[c]
            assert a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b)), (r["method"], c, a, b)
    # the reference witnesses sit beside ok paths only
    assert set(load_paths(tmp_path, role="reference")) <= set(ok["job_id"])
    with pytest.raises(PathStoreError, match="role"):
        load_paths(tmp_path, role="nope")
    # an interrupted run has no paths.parquet: the paths come from the shards
    (tmp_path / PATHS_FILE).unlink()
    again = load_paths(tmp_path)
    assert set(again) == set(paths) and all(encode_path(again[j]) == encode_path(paths[j]) for j in paths)
    with pytest.raises(FileNotFoundError, match="not a run directory"):
        load_paths(tmp_path / "nowhere")
