"""Cost of the harness's exact metrics (issue 18, item 1): every registered metric group on the paths of the
default run, per path, in one process; and the check that two versions of the code give the same columns.

    # 1. plan the default run's jobs once and keep their paths (pickled, before any metric touches them)
    .venv/bin/python -m benchmark.speed.bench_metrics collect PATHS.pkl [--limit N] [--methods a,b]
    # 2. time path_metrics on every stored path (a fresh copy of the path per repeat) and store the columns;
    #    to measure another version of the code on the same paths, copy this script into its checkout and
    #    run it there (``python -m`` puts the current directory first on sys.path)
    .venv/bin/python -m benchmark.speed.bench_metrics time PATHS.pkl OUT.parquet [--repeats 3]
    # the physical reference (per scenario, cached by the harness: reported apart), every N-th scenario
    .venv/bin/python -m benchmark.speed.bench_metrics reference OUT.parquet [--every 5] [--repeats 3]
    # 3. compare two outputs: largest difference per column, and timings per method (medians)
    .venv/bin/python -m benchmark.speed.bench_metrics compare BEFORE.parquet AFTER.parquet

A path's time is the wall time of every group's ``compute`` on a fresh ``MetricContext`` (the path unpickled
just before, so no cached arc length or root carries over between repeats); the median over the repeats is
stored, with the per-group medians. The load average is printed before and after each step, since the
machine may be shared: interleave before/after runs and compare medians.
"""

from __future__ import annotations

import argparse
import math
import os
import pickle
import time

FAMILIES = (("paper", 5), ("degenerate", 29), ("single", 500), ("lawnmower", 100), ("multi", 50))
METHODS = ("g2cbs-paper", "g2cbs", "dubins", "dubins-fillet", "casadi-bspline", "convex-bspline", "clothoid-g2")
SEED = 20261212


def _load() -> str:
    a, b, c = os.getloadavg()
    return f"load {a:.2f} {b:.2f} {c:.2f}"


def collect(out: str, limit: int | None, names: tuple[str, ...]) -> None:
    """Plan every job and pickle (method, family, index, scenario, path) of the ok ones to ``out``."""
    import methods
    from scenarios import make_scenario

    print(_load(), flush=True)
    rows = []
    t0 = time.time()
    for name in names:
        m = methods.get_method(name)
        m.setup()
        for fam, n in FAMILIES:
            for i in range(n if limit is None else min(n, limit)):
                sc = make_scenario(fam, SEED, i)
                if m.skip(sc) is not None:
                    continue
                try:
                    r = m.plan(sc)
                except Exception:  # noqa: BLE001 - a raising plan has no path to measure
                    continue
                if r.path is not None:
                    rows.append((name, fam, i, pickle.dumps((sc, r.path))))
        print(f"{name}: {sum(1 for r in rows if r[0] == name)} paths, {time.time() - t0:.0f} s", flush=True)
    with open(out, "wb") as f:
        pickle.dump(rows, f)
    print(_load(), flush=True)


def _time_one(blob: bytes, groups) -> tuple[dict, dict[str, float]]:
    from benchmark.metrics import MetricContext, metric_settings

    sc, path = pickle.loads(blob)
    ctx = MetricContext(path, sc, metric_settings())
    vals, times = {}, {}
    for g in groups:
        t = time.perf_counter()
        vals.update(g.compute(ctx))
        times[g.name] = time.perf_counter() - t
    return vals, times


def time_all(paths: str, out: str, repeats: int, names: tuple[str, ...] | None = None,
             limit: int | None = None, every: int = 1) -> None:
    """Every stored path's metric columns and time (median of ``repeats`` fresh copies) to ``out``; only the
    methods ``names``, every ``every``-th path of each and the first ``limit`` of those, when given."""
    import statistics

    import pandas as pd

    from benchmark.metrics.registry import groups

    with open(paths, "rb") as f:
        rows = pickle.load(f)
    if names:
        rows = [r for r in rows if r[0] in names]
    if every > 1:
        rank: dict[str, int] = {}
        rows = [r for r in rows if (rank.__setitem__(r[0], rank.get(r[0], -1) + 1) or rank[r[0]]) % every == 0]
    if limit is not None:
        seen: dict[str, int] = {}
        rows = [r for r in rows if (seen.__setitem__(r[0], seen.get(r[0], 0) + 1) or seen[r[0]]) <= limit]
    gs = groups()
    print(_load(), f"{len(rows)} paths, {repeats} repeats", flush=True)
    out_rows = []
    t0 = time.time()
    for name, fam, i, blob in rows:
        runs = [_time_one(blob, gs) for _ in range(repeats)]
        vals = runs[0][0]
        row = {"method": name, "family": fam, "index": i, **{k: v for k, v in vals.items()}}
        for g in gs:
            row[f"t_{g.name}"] = statistics.median(r[1][g.name] for r in runs)
        row["t_total"] = statistics.median(sum(r[1].values()) for r in runs)
        out_rows.append(row)
    print(f"{time.time() - t0:.0f} s;", _load(), flush=True)
    pd.DataFrame(out_rows).to_parquet(out)


def time_reference(out: str, every: int, repeats: int) -> None:
    """``benchmark.reference.reference`` of every ``every``-th scenario of the default families: its
    columns and its time (median of ``repeats`` calls) to ``out`` (method "reference")."""
    import statistics

    import pandas as pd

    from benchmark.reference import reference
    from scenarios import make_scenario

    print(_load(), flush=True)
    rows = []
    for fam, n in FAMILIES:
        for i in range(0, n, every):
            sc = make_scenario(fam, SEED, i)
            ts, ref = [], None
            for _ in range(repeats):
                t = time.perf_counter()
                ref = reference(sc)
                ts.append(time.perf_counter() - t)
            rows.append({"method": "reference", "family": fam, "index": i, "length_ref": ref.length_ref,
                         "kind": ref.kind, "length_taut": ref.length_taut, "feasible": ref.feasible,
                         "t_total": statistics.median(ts)})
    print(_load(), flush=True)
    pd.DataFrame(rows).to_parquet(out)


def _diff(a, b) -> float:
    """|a - b| for numbers (0 when both NaN or equal infinities, inf when only one is NaN); 0/inf for others."""
    if isinstance(a, (bool, str)) or isinstance(b, (bool, str)) or a is None or b is None:
        return 0.0 if a == b else math.inf
    a, b = float(a), float(b)
    if math.isnan(a) or math.isnan(b):
        return 0.0 if math.isnan(a) and math.isnan(b) else math.inf
    if a == b:
        return 0.0
    return abs(a - b)


RELATIVE = ("max_kappa", "kappa_ratio", "max_kappa_rate", "max_kappa_jump")


def compare(before: str, after: str) -> None:
    import pandas as pd

    A, B = pd.read_parquet(before), pd.read_parquet(after)
    key = ["method", "family", "index"]
    M = A.merge(B, on=key, suffixes=("_a", "_b"))
    print(f"{len(A)} / {len(B)} rows, {len(M)} matched")
    cols = [c for c in A.columns if c not in key and not c.startswith("t_")]
    for c in cols:
        d = [_diff(x, y) for x, y in zip(M[f"{c}_a"], M[f"{c}_b"], strict=True)]
        if c in RELATIVE:
            d = [di / max(abs(float(x)), 1e-300) if math.isfinite(di) and di > 0 and x is not None else di
                 for di, x in zip(d, M[f"{c}_a"], strict=True)]
        worst = max(d) if d else 0.0
        n = sum(1 for x in d if x != 0.0)
        print(f"  {c:24s} max {'rel ' if c in RELATIVE else ''}diff {worst:.3g}  ({n} rows differ)")
    tcols = [c for c in A.columns if c.startswith("t_")]
    for label, df in (("before", A), ("after", B)):
        g = df.groupby("method")[tcols].median() * 1e3
        print(f"\n{label}: median ms per path\n" + g.round(3).to_string())
        q = df.groupby("method")["t_total"].quantile(0.95) * 1e3
        print("p95 t_total ms:", q.round(2).to_dict())


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("collect")
    c.add_argument("paths")
    c.add_argument("--limit", type=int)
    c.add_argument("--methods", default=",".join(METHODS))
    t = sub.add_parser("time")
    t.add_argument("paths")
    t.add_argument("out")
    t.add_argument("--repeats", type=int, default=3)
    t.add_argument("--methods")
    t.add_argument("--limit", type=int)
    t.add_argument("--every", type=int, default=1)
    r = sub.add_parser("reference")
    r.add_argument("out")
    r.add_argument("--every", type=int, default=5)
    r.add_argument("--repeats", type=int, default=3)
    k = sub.add_parser("compare")
    k.add_argument("before")
    k.add_argument("after")
    a = ap.parse_args(argv)
    if a.cmd == "collect":
        collect(a.paths, a.limit, tuple(a.methods.split(",")))
    elif a.cmd == "time":
        time_all(a.paths, a.out, a.repeats, tuple(a.methods.split(",")) if a.methods else None, a.limit, a.every)
    elif a.cmd == "reference":
        time_reference(a.out, a.every, a.repeats)
    else:
        compare(a.before, a.after)


if __name__ == "__main__":
    main()
