"""Deterministic outcomes (issue 13 item 5): the same scenario gives the same status and the same path (within
1e-9 m) whatever the machine's load, the job order or the worker. The optimisers stop on iteration counts,
not on the clock, and ``convex-bspline`` starts every plan from a fresh solve state."""

from __future__ import annotations

import subprocess
import sys
import threading
from contextlib import contextmanager

import numpy as np
import pandas as pd
import pytest

from benchmark.cli import main
from methods import get_method
from scenarios import make_scenario

SEED = 20261212
#: the order- and clock-sensitive methods before this fix, and the analytic one that feeds them
METHODS = ("convex-bspline", "casadi-bspline", "g2cbs")


@contextmanager
def cpu_burners(processes: int = 2, thread: bool = False):
    """Busy processes (and optionally a busy thread in this process, which takes the GIL) beside a block."""
    procs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(processes)]
    stop = threading.Event()
    t = None
    if thread:
        def spin():
            x = 0
            while not stop.is_set():
                x += 1
        t = threading.Thread(target=spin, daemon=True)
        t.start()
    try:
        yield
    finally:
        stop.set()
        for p in procs:
            p.kill()
            p.wait()
        if t is not None:
            t.join()


def _signature(result) -> tuple[str, np.ndarray | None]:
    if result.path is None:
        return result.status, None
    L = result.path.length
    return result.status, result.path.point_at(np.linspace(0.0, L, 201))


def _scenarios():
    return [make_scenario(f, SEED, i) for f, n in (("single", 3), ("lawnmower", 1), ("multi", 1)) for i in range(n)]


@pytest.mark.parametrize("name", METHODS)
def test_two_orders_and_a_loaded_machine_give_the_same_paths(name):
    scs = _scenarios()
    first = [_signature(get_method(name).plan(s)) for s in scs]
    other = get_method(name)
    with cpu_burners(processes=1, thread=True):
        rev = [_signature(other.plan(s)) for s in reversed(scs)][::-1]
    again = [_signature(other.plan(s)) for s in scs]  # the same instance, after every other plan
    n_ok = 0
    for s, (sa, pa), (sb, pb), (sc, pc) in zip(scs, first, rev, again, strict=True):
        assert sa == sb == sc, (s.name, sa, sb, sc)
        if pa is not None:
            n_ok += 1
            assert np.max(np.abs(pa - pb)) <= 1e-9 and np.max(np.abs(pa - pc)) <= 1e-9, s.name
    assert n_ok >= len(scs) - 1  # the comparison is about real paths


def test_convex_fresh_solve_state_per_plan():
    """A plan after other plans equals the first plan of a new instance, to the bit (the persistent Clarabel
    solvers are rebuilt at every plan: their equilibration would otherwise come from an earlier plan)."""
    scs = _scenarios()[:3]
    warm = get_method("convex-bspline")
    for s in scs[1:]:
        warm.plan(s)
    a, b = _signature(warm.plan(scs[0])), _signature(get_method("convex-bspline").plan(scs[0]))
    assert a[0] == b[0] == "ok" and np.array_equal(a[1], b[1])


def test_casadi_wall_time_is_only_a_hang_guard():
    m = get_method("casadi-bspline")
    assert m.params["max_wall_time"] >= 30.0
    assert get_method("convex-bspline").params  # (convex-bspline has no time-based stop at all)


_CONFIG = """
seed = 20261212
methods = ["casadi-bspline", "g2cbs"]
backend = "{backend}"
jobs = {jobs}
track = false
[[variants]]
method = "convex-bspline"
params = {{ setup_shapes_max = 0 }}
[timing]
warmup = 1
repeats = 2
min_repeats = 1
budget = 0.0
[families.single]
n = 2
[families.lawnmower]
n = 1
"""

#: columns that describe the path and its verdict (not timings, hosts, pids)
_COMPARED = ("status", "message", "length", "n_pieces", "max_kappa", "clearance_safety", "end_pos_error",
             "max_route_deviation", "total_turning", "max_heading_jump")


def _run(tmp_path, name: str, jobs: int, backend: str) -> pd.DataFrame:
    cfg = tmp_path / f"{name}.toml"
    cfg.write_text(_CONFIG.format(jobs=jobs, backend=backend), encoding="utf-8")
    out = tmp_path / name
    assert main(["run", "--config", str(cfg), "--out", str(out), "--no-progress"]) == 0
    return pd.read_parquet(out / "runs.parquet").set_index("job_id").sort_index()


def test_harness_runs_with_one_and_two_workers_under_load_agree_row_by_row(tmp_path):
    a = _run(tmp_path, "j1", 1, "serial")
    with cpu_burners(processes=2):
        b = _run(tmp_path, "j2", 2, "loky")
    assert list(a.index) == list(b.index) and len(a) == 9
    assert (a["status"] == "ok").sum() >= 7
    for col in _COMPARED:
        x, y = a[col], b[col]
        if x.dtype.kind == "f":
            assert np.allclose(x.to_numpy(), y.to_numpy(), rtol=0.0, atol=1e-9, equal_nan=True), col
        else:
            assert list(x) == list(y), col
    for x, y in zip(a["path_x"], b["path_x"], strict=True):
        if x is not None and y is not None:
            assert np.max(np.abs(np.asarray(x) - np.asarray(y))) <= 1e-9
