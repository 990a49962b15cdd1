"""``uuvbench compare RUN_A RUN_B``: what changed from run A (the baseline) to run B (the candidate), per
method and family, on the jobs both ran; writes ``compare.md`` and ``compare.html``; a gate for CI.

Pairs: rows of A and B with the same method label, family, scenario index and replicate whose scenario is
the same (name, kappa_max and, when both runs have it, ``scenario_seed``); skipped rows are left out. Per
(method, family), and per method over all families (family ``(all)``):

* **valid %** of A and of B over the pairs, each with its Wilson 95 % interval; the change B - A (percentage
  points) with Newcombe's paired interval (``benchmark.report.intervals.paired_share_diff``). Verdict
  *better* / *worse* when the interval lies above / below 0, else *same*.
* **length excess** (m) over the shortest valid path of the scenario in either run (any method), on the pairs
  valid in both: the medians of A and B, and the median of the paired change L_B - L_A with its seeded
  bootstrap interval. *better* when the interval lies below ``-length_tol``, *worse* above ``+length_tol``.
* **clearance** (m) to the safety circle, pairs valid in both: median paired change c_B - c_A; *better*
  (more room) above ``+clearance_tol``, *worse* below ``-clearance_tol``.
* **plan time**: medians of A and B, and the median paired ratio t_B / t_A over pairs ok in both, with its
  bootstrap interval; *worse* when the interval lies above ``1 + time_tol``, *better* below ``1 - time_tol``.

The gate fails (``CompareResult.failures``; exit code 3 of the command) when a cell's valid % falls by more
than its interval and more than ``valid_drop`` points (the interval's upper end below ``-valid_drop``), or
its plan time rises by more than ``time_increase`` beyond doubt (the ratio's interval above ``1 +
time_increase``). Validity: each run's own ``valid`` column when it has one, else the current metric
registry's checks on its columns; a check whose column only one run has is named in the output, since it
makes the runs' verdicts differ.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path as FsPath

import numpy as np
import pandas as pd

from benchmark.metrics import registry

from .encounter import split_rows
from .htmlkit import Col, esc, filter_bar, page, table_spec
from .intervals import Interval, bootstrap_median, paired_share_diff, wilson
from .markdown import fmt, md_table
from .scenario_page import row_valid
from .tables import load_runs

__all__ = ["Thresholds", "CompareResult", "CompareError", "pair_runs", "compare_frames", "compare_runs",
           "write_compare", "ALL"]

ALL = "(all)"
KEY = ["method_label", "family", "index", "replicate"]


class CompareError(ValueError):
    """Two runs that cannot be compared (no job in common), or a bad threshold."""


@dataclass(frozen=True)
class Thresholds:
    """Gate thresholds and the bands within which a change counts as *same* (units in the names)."""

    valid_drop: float = 0.0       # percentage points the valid % may fall beyond its interval
    time_increase: float = 0.20   # fraction the plan time may rise beyond doubt
    length_tol: float = 1e-3      # m
    clearance_tol: float = 1e-3   # m
    time_tol: float = 0.05        # fraction
    alpha: float = 0.05
    resamples: int = 2000
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("valid_drop", "time_increase", "length_tol", "clearance_tol", "time_tol"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise CompareError(f"threshold {name} must be a finite number >= 0, got {v!r}")
        if not (0 < self.alpha < 1):
            raise CompareError(f"alpha must be in (0, 1), got {self.alpha!r}")
        if int(self.resamples) != self.resamples or self.resamples < 100:
            raise CompareError(f"resamples must be an integer >= 100, got {self.resamples!r}")


@dataclass
class CompareResult:
    table: pd.DataFrame                  # one row per (method, family) cell
    failures: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    n_pairs: int = 0
    n_only_a: int = 0
    n_only_b: int = 0


def _validity_columns(df: pd.DataFrame) -> set[str]:
    cols = set()
    for g in registry.groups():
        for _, check in g.verdicts:
            cols |= {c for c in check.names if c in df.columns}
    return cols


def pair_runs(a: pd.DataFrame, b: pd.DataFrame) -> tuple[pd.DataFrame, list[str]]:
    """The pairs (one row per job both ran, A's columns suffixed ``_a``, B's ``_b``) and notes on what was
    left out."""
    notes = []
    a = a[a["status"] != "skipped"]
    b = b[b["status"] != "skipped"]
    a, b = a.assign(valid=row_valid(a)), b.assign(valid=row_valid(b))
    for name, d in (("A", a), ("B", b)):
        dup = d.duplicated(KEY).sum()
        if dup:
            raise CompareError(f"run {name} has {dup} rows with the same (method, family, index, replicate)")
    m = a.merge(b, on=KEY, suffixes=("_a", "_b"), how="inner")
    same = (m["scenario_a"] == m["scenario_b"]) & np.isclose(m["kappa_max_a"], m["kappa_max_b"], rtol=0, atol=0)
    if "scenario_seed_a" in m and "scenario_seed_b" in m:
        same &= (m["scenario_seed_a"] == m["scenario_seed_b"]) | m["scenario_seed_a"].isna()
    if (~same).any():
        notes.append(f"{int((~same).sum())} jobs with the same key but a different scenario (another seed or "
                     "family parameters) are left out")
    va, vb = _validity_columns(a), _validity_columns(b)
    if va != vb:
        notes.append("validity is checked on different columns: only A has "
                     f"{sorted(va - vb) or 'none'}, only B has {sorted(vb - va) or 'none'}")
    return m[same].reset_index(drop=True), notes


def _best_length(m: pd.DataFrame) -> pd.Series:
    """Per pair: the shortest valid length of its scenario in either run, over every method."""
    la = m["length_a"].where(m["valid_a"])
    lb = m["length_b"].where(m["valid_b"])
    per = pd.concat([la, lb], axis=1).min(axis=1)
    return per.groupby([m["family"], m["index"], m["replicate"]]).transform("min")


def _verdict(iv: Interval, tol: float, higher_is_better: bool) -> str:
    if iv.empty:
        return "–"
    if iv.low > tol:
        return "better" if higher_is_better else "worse"
    if iv.high < -tol:
        return "worse" if higher_is_better else "better"
    return "same"


def _cell(g: pd.DataFrame, th: Thresholds) -> dict:
    """The statistics of one (method, family) cell of pairs ``g`` (see the module docstring)."""
    n = len(g)
    wa, wb = wilson(int(g["valid_a"].sum()), n, th.alpha), wilson(int(g["valid_b"].sum()), n, th.alpha)
    dv = paired_share_diff(g["valid_a"].to_numpy(bool), g["valid_b"].to_numpy(bool), th.alpha)
    both = g[g["valid_a"] & g["valid_b"]]
    boot = {"alpha": th.alpha, "resamples": th.resamples, "seed": th.seed}
    dl = bootstrap_median((both["length_b"] - both["length_a"]).to_numpy(float), **boot)
    dc = bootstrap_median((both["clearance_safety_b"] - both["clearance_safety_a"]).to_numpy(float), **boot) \
        if "clearance_safety_a" in both else Interval(math.nan, math.nan, math.nan, 0)
    ok = g[(g["status_a"] == "ok") & (g["status_b"] == "ok")]
    ta, tb = pd.to_numeric(ok["plan_time_a"], errors="coerce"), pd.to_numeric(ok["plan_time_b"], errors="coerce")
    good = (ta > 0) & (tb > 0)
    rt = bootstrap_median((tb[good] / ta[good]).to_numpy(float), **boot)
    time_v = "–" if rt.empty else ("worse" if rt.low > 1 + th.time_tol else
                                   "better" if rt.high < 1 - th.time_tol else "same")
    return {
        "n": n, "valid_a": 100 * wa.estimate, "valid_a_low": 100 * wa.low, "valid_a_high": 100 * wa.high,
        "valid_b": 100 * wb.estimate, "valid_b_low": 100 * wb.low, "valid_b_high": 100 * wb.high,
        "valid_change": 100 * dv.estimate, "valid_change_low": 100 * dv.low, "valid_change_high": 100 * dv.high,
        "valid_verdict": _verdict(dv, 0.0, True),
        "n_valid_both": len(both),
        "excess_a": float(np.median(both["excess_a"])) if len(both) else math.nan,
        "excess_b": float(np.median(both["excess_b"])) if len(both) else math.nan,
        "length_change": dl.estimate, "length_change_low": dl.low, "length_change_high": dl.high,
        "length_verdict": _verdict(dl, th.length_tol, False),
        "clearance_change": dc.estimate, "clearance_change_low": dc.low, "clearance_change_high": dc.high,
        "clearance_verdict": _verdict(dc, th.clearance_tol, True),
        "n_time": int(good.sum()),
        "time_a_ms": 1e3 * float(np.median(ta[good])) if good.any() else math.nan,
        "time_b_ms": 1e3 * float(np.median(tb[good])) if good.any() else math.nan,
        "time_ratio": rt.estimate, "time_ratio_low": rt.low, "time_ratio_high": rt.high, "time_verdict": time_v,
    }


def compare_frames(a: pd.DataFrame, b: pd.DataFrame, th: Thresholds | None = None) -> CompareResult:
    """Compare the rows of run A (baseline) and run B (candidate); see the module docstring."""
    th = th or Thresholds()
    m, notes = pair_runs(a, b)
    if m.empty:
        raise CompareError("the two runs have no job in common (same method, family, scenario index, replicate "
                           "and scenario): nothing to compare")
    best = _best_length(m)
    m = m.assign(excess_a=m["length_a"] - best, excess_b=m["length_b"] - best)
    rows, failures = [], []
    for method, gm in m.groupby("method_label", sort=True):
        fams = [(f, g) for f, g in gm.groupby("family", sort=False)]
        if len(fams) > 1:
            fams.append((ALL, gm))
        for fam, g in fams:
            r = {"method": method, "family": fam, **_cell(g, th)}
            rows.append(r)
            where = f"{method} on {fam}"
            if r["n"] and r["valid_change_high"] < -th.valid_drop:
                failures.append(f"{where}: valid % down {-r['valid_change']:.1f} points (from {r['valid_a']:.1f} "
                                f"to {r['valid_b']:.1f} %, interval of the change {r['valid_change_low']:.1f} .. "
                                f"{r['valid_change_high']:.1f}; threshold {th.valid_drop:g} points, n {r['n']})")
            if r["n_time"] and r["time_ratio_low"] > 1 + th.time_increase:
                failures.append(f"{where}: plan time up x{r['time_ratio']:.3f} (paired median ratio, interval "
                                f"{r['time_ratio_low']:.3f} .. {r['time_ratio_high']:.3f}; threshold "
                                f"+{100 * th.time_increase:g} %, n {r['n_time']})")
    n_a = len(a[a["status"] != "skipped"])
    n_b = len(b[b["status"] != "skipped"])
    return CompareResult(pd.DataFrame(rows), failures, notes, len(m), n_a - len(m), n_b - len(m))


def compare_runs(run_a: str | FsPath, run_b: str | FsPath, th: Thresholds | None = None) -> CompareResult:
    """``compare_frames`` on the ``runs.parquet`` of two run directories (their plan rows: the encounter rows of
    issue 16 are not compared here)."""
    return compare_frames(split_rows(load_runs(run_a))[0], split_rows(load_runs(run_b))[0], th)


def _iv(v, lo, hi, digits=3) -> str:
    return "–" if v is None or (isinstance(v, float) and math.isnan(v)) else \
        f"{fmt(v, digits)} [{fmt(lo, digits)}, {fmt(hi, digits)}]"


def _run_line(name: str, run: str | FsPath) -> str:
    try:
        man = json.loads((FsPath(run) / "manifest.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        man = {}
    prov = man.get("provenance", {})
    return (f"- {name}: `{run}` (git {str(prov.get('git_sha', '?'))[:10]}{' dirty' if prov.get('git_dirty') else ''},"
            f" seed {man.get('seed', '?')}, {man.get('finished', man.get('started', '?'))}, {prov.get('cpu', '?')})")


def compare_md(res: CompareResult, run_a, run_b, th: Thresholds) -> str:
    lines = ["# uuvbench compare: B against the baseline A", "", _run_line("A (baseline)", run_a),
             _run_line("B (candidate)", run_b),
             f"- {res.n_pairs} jobs in both; {res.n_only_a} only in A, {res.n_only_b} only in B (left out)", ""]
    lines += [f"Note: {n}." for n in res.notes] + ([""] if res.notes else [])
    lines += [f"Intervals: {100 * (1 - th.alpha):g} % (Wilson for the shares, Newcombe's paired interval for their "
              f"change, seeded bootstrap of {th.resamples} resamples for the medians). *same* bands: length "
              f"±{th.length_tol:g} m, clearance ±{th.clearance_tol:g} m, plan time ×(1 ± {th.time_tol:g}).", ""]
    hdr = ["method", "family", "n", "valid % A", "valid % B", "change (points)", "", "n valid both",
           "length excess A (m)", "B (m)", "ΔL median (m)", "", "Δclearance median (m)", "", "plan A (ms)",
           "plan B (ms)", "ratio B/A", ""]
    rows = []
    for _, r in res.table.iterrows():
        rows.append([r["method"], r["family"], r["n"], _iv(r["valid_a"], r["valid_a_low"], r["valid_a_high"]),
                     _iv(r["valid_b"], r["valid_b_low"], r["valid_b_high"]),
                     _iv(r["valid_change"], r["valid_change_low"], r["valid_change_high"]), r["valid_verdict"],
                     r["n_valid_both"], fmt(r["excess_a"]), fmt(r["excess_b"]),
                     _iv(r["length_change"], r["length_change_low"], r["length_change_high"]), r["length_verdict"],
                     _iv(r["clearance_change"], r["clearance_change_low"], r["clearance_change_high"]),
                     r["clearance_verdict"], fmt(r["time_a_ms"]), fmt(r["time_b_ms"]),
                     _iv(r["time_ratio"], r["time_ratio_low"], r["time_ratio_high"]), r["time_verdict"]])
    lines += [md_table(hdr, rows), ""]
    gate = (f"the valid % falls by more than its interval and {th.valid_drop:g} points, or the plan time rises by more "
            f"than {100 * th.time_increase:g} % beyond its interval")
    if res.failures:
        lines += [f"**Gate: failed** ({gate}):", ""] + [f"- {f}" for f in res.failures] + [""]
    else:
        lines += [f"**Gate: passed** (it fails when {gate}).", ""]
    return "\n".join(lines)


_VERDICT_CLASSES = {"better": "verdict-better", "worse": "verdict-worse", "same": "verdict-same"}


def compare_html(res: CompareResult, run_a, run_b, th: Thresholds) -> str:
    t = res.table.copy()
    for k in ("valid_a", "valid_b", "valid_change", "length_change", "clearance_change", "time_ratio"):
        t[f"{k}_iv"] = [_iv(v, lo, hi) for v, lo, hi in zip(t[k], t[f"{k}_low"], t[f"{k}_high"], strict=True)]
    cols = [Col("method", "method", type="str"), Col("family", "family", type="str"), Col("n", "n"),
            Col("valid_a_iv", "valid % A", type="str"), Col("valid_b_iv", "valid % B", type="str"),
            Col("valid_change", "valid change", "points"), Col("valid_change_iv", "interval", type="str"),
            Col("valid_verdict", "valid", type="str", classes=_VERDICT_CLASSES),
            Col("excess_a", "length excess A", "m"), Col("excess_b", "length excess B", "m"),
            Col("length_change", "ΔL median", "m"), Col("length_change_iv", "interval", type="str"),
            Col("length_verdict", "length", type="str", classes=_VERDICT_CLASSES),
            Col("clearance_change", "Δclearance median", "m"), Col("clearance_change_iv", "interval", type="str"),
            Col("clearance_verdict", "clearance", type="str", classes=_VERDICT_CLASSES),
            Col("time_a_ms", "plan A", "ms"), Col("time_b_ms", "plan B", "ms"), Col("time_ratio", "ratio B/A"),
            Col("time_ratio_iv", "interval", type="str"),
            Col("time_verdict", "plan time", type="str", classes=_VERDICT_CLASSES)]
    spec = table_spec("t-compare", t.to_dict("records"), cols, {"family": ["family"], "method": ["method"]})
    md = compare_md(res, run_a, run_b, th)
    head, _, rest = md.partition("| method")
    gate = rest[rest.find("**Gate"):] if "**Gate" in rest else ""
    body = ("<h1>uuvbench compare: B against the baseline A</h1>"
            + "".join(f'<p class="note">{esc(line[2:] if line.startswith("- ") else line)}</p>'
                      for line in head.splitlines()[2:] if line.strip())
            + filter_bar(list(dict.fromkeys(t["family"])), [], sorted(t["method"].unique()))
            + '<div id="t-compare"></div>'
            + "".join(f"<p><b>{esc(line.strip('*- '))}</b></p>" for line in gate.splitlines() if line.strip()))
    return page("uuvbench compare", body, {"tables": [spec]}, plotly_src=None)


def write_compare(run_a: str | FsPath, run_b: str | FsPath, out: str | FsPath | None = None,
                  th: Thresholds | None = None) -> tuple[CompareResult, list[FsPath]]:
    """Compare two run directories and write ``compare.md`` and ``compare.html`` into ``out`` (default: run
    B's directory); returns the result and the files written."""
    th = th or Thresholds()
    res = compare_runs(run_a, run_b, th)
    out = FsPath(out) if out is not None else FsPath(run_b)
    out.mkdir(parents=True, exist_ok=True)
    files = [out / "compare.md", out / "compare.html"]
    files[0].write_text(compare_md(res, run_a, run_b, th), encoding="utf-8")
    files[1].write_text(compare_html(res, run_a, run_b, th), encoding="utf-8")
    return res, files

