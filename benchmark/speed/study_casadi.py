"""Study for ``casadi-bspline``: control points x collocation density against success, plan time and length.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python -m benchmark.speed.study_casadi --n 100 --seed 1

On a sample of the ``single`` family (``scenarios.families.generate("single", n, seed)``), for every
(n_ctrl, colloc_per_ctrl) of the grid: one instance, ``setup()`` timed apart, one untimed warm-up plan, then
every scenario planned once (``time.perf_counter`` around ``plan``), single-threaded BLAS. Each ok path is
re-verified here, independently of the method's own check, with the geometry home's exact functions:
max curvature <= kappa_max (1 + 1e-3) and clearance >= -1e-3 m. Success is also reported on the subset where
the corrected G2CBS (``g2cbs``) succeeds, when that method is available. Writes
``results/casadi-study.csv`` (one row per configuration x scenario) and ``results/casadi-study.md``.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path as FsPath

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from methods import get_method  # noqa: E402
from scenarios.families import generate  # noqa: E402

RESULTS = FsPath(__file__).resolve().parents[2] / "results"
GRID_CTRL = (10, 13, 16, 20, 26)
GRID_COLLOC = (5, 8, 12)


def verify(scenario, path) -> tuple[float, float]:
    """(max curvature excess ratio - 1, min clearance in m) of a path, exact."""
    k = path.max_curvature() / scenario.kappa_max - 1.0
    c = path.clearance(scenario.obstacles)
    return float(k), float(c)


def g2cbs_ok(scenarios) -> list[bool] | None:
    try:
        g = get_method("g2cbs")
    except Exception:  # noqa: BLE001 - the corrected G2CBS may not exist yet
        return None
    out = []
    for sc in scenarios:
        try:
            out.append(g.plan(sc).status == "ok")
        except Exception:  # noqa: BLE001
            out.append(False)
    return out


def run(n: int, seed: int, grid_ctrl=GRID_CTRL, grid_colloc=GRID_COLLOC, extra: dict | None = None,
        scenarios=None, ref=None, family: str = "single") -> pd.DataFrame:
    scenarios = generate(family, n, seed) if scenarios is None else scenarios
    ref = g2cbs_ok(scenarios) if ref is None else ref
    rows = []
    for n_ctrl in grid_ctrl:
        for cpc in grid_colloc:
            m = get_method("casadi-bspline", n_ctrl=n_ctrl, colloc_per_ctrl=cpc, **(extra or {}))
            t0 = time.perf_counter()
            m.setup()
            m._ready = True
            setup = time.perf_counter() - t0
            m.plan(scenarios[0])  # warm-up
            for i, sc in enumerate(scenarios):
                t0, c0 = time.perf_counter(), time.process_time()
                r = m.plan(sc)
                dt, dc = time.perf_counter() - t0, time.process_time() - c0
                k_ex, clr = verify(sc, r.path) if r.status == "ok" else (np.nan, np.nan)
                rows.append({"family": family, "n_ctrl": n_ctrl, "colloc_per_ctrl": cpc,
                             "curvature_weight": m.params["curvature_weight"], "scenario": sc.name, "status": r.status,
                             "plan_ms": dt * 1e3, "cpu_ms": dc * 1e3, "setup_s": setup,
                             "length": r.path.length if r.path else np.nan,
                             "iterations": r.info.get("iterations", 0), "solves": len(r.info.get("attempts", [])),
                             "kappa_excess": k_ex, "clearance": clr,
                             "verified": bool(r.status == "ok" and k_ex <= 1e-3 and clr >= -1e-3),
                             "g2cbs_ok": (ref[i] if ref is not None else np.nan), "message": r.message[:160]})
            d = pd.DataFrame([r for r in rows if r["n_ctrl"] == n_ctrl and r["colloc_per_ctrl"] == cpc])
            print(f"  w={m.params['curvature_weight']}", end=" ")
            print(f"n_ctrl={n_ctrl:3d} colloc/ctrl={cpc:2d}: ok {np.mean(d.status == 'ok'):.3f} "
                  f"median {d.plan_ms.median():6.1f} ms p95 {d.plan_ms.quantile(0.95):7.1f} ms", flush=True)
    return pd.DataFrame(rows)


def markdown(df: pd.DataFrame) -> str:
    """A GitHub table of a small frame (numbers to 4 significant digits)."""
    def cell(v):
        if isinstance(v, (float, np.floating)):
            return "" if np.isnan(v) else f"{v:.4g}"
        return str(v)
    head = "| " + " | ".join(df.columns) + " |"
    sep = "|" + "|".join("---:" for _ in df.columns) + "|"
    body = ["| " + " | ".join(cell(v) for v in row) + " |" for row in df.itertuples(index=False)]
    return "\n".join([head, sep, *body])


def summarise(df: pd.DataFrame, keys=("n_ctrl", "colloc_per_ctrl")) -> pd.DataFrame:
    has_ref = df["g2cbs_ok"].notna().any()
    # length relative to the shortest verified length per scenario over all configurations
    best = df[df.verified].groupby("scenario")["length"].min()
    df = df.assign(rel_length=df["length"] / df["scenario"].map(best))
    out = []
    for key, d in df.groupby(list(keys)):
        row = dict(zip(keys, key, strict=True))
        row.update({"n": len(d), "ok": float(np.mean(d.status == "ok")),
               "verified": float(np.mean(d.verified)),
               "plan_median_ms": d.plan_ms.median(), "plan_p95_ms": d.plan_ms.quantile(0.95),
               "plan_max_ms": d.plan_ms.max(), "cpu_median_ms": d.cpu_ms.median(),
               "cpu_p95_ms": d.cpu_ms.quantile(0.95), "iter_median": d.iterations.median(),
               "rel_length_median": d.rel_length.median(), "rel_length_max": d.rel_length.max(),
               "setup_s": d.setup_s.iloc[0]})
        if has_ref:
            sub = d[d.g2cbs_ok.astype(bool)]
            row["n_g2cbs_ok"] = len(sub)
            row["ok_where_g2cbs_ok"] = float(np.mean(sub.verified)) if len(sub) else np.nan
            row["median_ms_where_g2cbs_ok"] = sub.plan_ms.median()
            row["p95_ms_where_g2cbs_ok"] = sub.plan_ms.quantile(0.95)
        out.append(row)
    return pd.DataFrame(out)


def write(df: pd.DataFrame, summary: pd.DataFrame, n: int, seed: int, note: str = "",
          weights: pd.DataFrame | None = None, multi: pd.DataFrame | None = None) -> None:
    RESULTS.mkdir(exist_ok=True)
    df.to_csv(RESULTS / "casadi-study.csv", index=False)
    lines = ["# casadi-bspline: control points x collocation density", "",
             f"Sample: `generate(\"single\", {n}, seed={seed})`. Machine: {platform.machine()}, "
             f"{os.cpu_count()} cores shared with other agents while this ran (timings are noisy upward), "
             f"Python {platform.python_version()}, OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}. "
             "Setup (NLP builds) timed apart; one warm-up plan; then one timed `plan` per scenario "
             "(the method is deterministic and keeps no solution across plans).", "",
             "`ok`: share returned ok; `verified`: share ok and re-checked here exactly (max curvature <= "
             "kappa_max (1 + 1e-3), clearance >= -1e-3 m); `rel_length_median`: median of length / the shortest "
             "verified length of that scenario over all configurations; `ok_where_g2cbs_ok`: verified share "
             "on the scenarios where the corrected G2CBS succeeds.", "",
             markdown(summary), ""]
    if weights is not None:
        lines += ["## Curvature weight (at the default n_ctrl and collocation)", "",
                  "Same sample; `rel_length` here is relative to the shortest verified length of the scenario "
                  "over these weights.", "", markdown(weights), ""]
    if multi is not None:
        lines += ["## Several obstacles (defaults, `multi` family, same seed)", "", markdown(multi), ""]
    if note:
        lines += [note, ""]
    (RESULTS / "casadi-study.md").write_text("\n".join(lines))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--ctrl", type=int, nargs="*", default=list(GRID_CTRL))
    ap.add_argument("--colloc", type=int, nargs="*", default=list(GRID_COLLOC))
    ap.add_argument("--weights", type=float, nargs="*", default=[0.1, 1.0, 3.0])
    ap.add_argument("--multi", type=int, default=40, help="multi-family scenarios at the defaults (0: none)")
    ap.add_argument("--no-write", action="store_true")
    a = ap.parse_args(argv)
    scenarios = generate("single", a.n, a.seed)
    ref = g2cbs_ok(scenarios)
    df = run(a.n, a.seed, a.ctrl, a.colloc, scenarios=scenarios, ref=ref)
    summary = summarise(df)
    print(summary.to_string(index=False))
    wsum = None
    if a.weights:
        from methods.spline.casadi import CasadiBSpline

        nc, cpc = CasadiBSpline.parameters["n_ctrl"].default, CasadiBSpline.parameters["colloc_per_ctrl"].default
        dw = pd.concat([run(a.n, a.seed, [nc], [cpc], {"curvature_weight": w}, scenarios=scenarios, ref=ref)
                        for w in a.weights])
        wsum = summarise(dw, keys=("curvature_weight",))
        print(wsum.to_string(index=False))
        df = pd.concat([df, dw])
    msum = None
    if a.multi:
        from methods.spline.casadi import CasadiBSpline

        nc, cpc = CasadiBSpline.parameters["n_ctrl"].default, CasadiBSpline.parameters["colloc_per_ctrl"].default
        dm = run(a.multi, a.seed, [nc], [cpc], family="multi")
        msum = summarise(dm, keys=("family",))
        print(msum.to_string(index=False))
        df = pd.concat([df, dm])
    if not a.no_write:
        write(df, summary, a.n, a.seed, weights=wsum, multi=msum)


if __name__ == "__main__":
    main()
