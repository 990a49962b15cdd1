"""A page per scenario: the route, the obstacles with their margins, every method's path (one colour per
method, ``benchmark.report.palette``), the reference path when ``benchmark.reference`` is installed, the
curvature along arc length with +-kappa_max, and the rows' metrics side by side.

Pages live in ``RUN_DIR/scenarios/<name>.html`` and read ``RUN_DIR/plotly.min.js``. ``uuvbench show RUN
SCENARIO`` writes one on demand; ``uuvbench report`` writes those of the declared sample (``sample``):

* every paper case of the run (scenario names in ``scenarios.case_names()``);
* for every method and family, its *worst* row: an ok path the harness found invalid, if any (the method's
  own verdict is wrong there; the one whose length is farthest from the scenario's shortest valid path),
  else a row that is not ok (failed, infeasible, error, timeout; the lowest index), else the valid path with
  the largest length excess over the shortest valid path of the same scenario; remaining ties go to the
  lower scenario index.

Where a path comes from, said on the page for each method: ``exact`` (the run's path store, read by
``benchmark.load_paths`` when the run has one), ``sampled`` (the row's ``path_*`` columns, kept for a subset
of rows), ``re-planned`` (planned again at page time with the row's method and parameters because the run
kept no path; only when ``replan`` is on), or none (the row has no path, or it was not kept).
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path as FsPath
from typing import Any

import numpy as np
import pandas as pd

from benchmark.metrics import registry
from benchmark.metrics.validity import invalid_reasons, valid_mask

from . import palette
from .htmlkit import Col, esc, figure_div, page, table_spec, write_plotly

__all__ = ["PAGE_DIR", "SampledPath", "ShowError", "sample", "page_slugs", "page_url", "scenario_rows",
           "scenario_page", "write_scenario_page", "find_scenario", "length_excess", "row_valid", "worst_rows",
           "stored_paths"]

PAGE_DIR = "scenarios"
#: most points drawn per path (the sampling step is the path length over this, at least 1 cm)
MAX_POINTS = 800


class ShowError(ValueError):
    """A scenario that the run does not have, or a replicate it did not run."""


@dataclass(frozen=True)
class SampledPath:
    """A path as drawn: points (m, world frame), arc length s (m) and signed curvature (1/m) at them, and
    where it came from (``exact``, ``sampled``, ``re-planned``)."""

    x: np.ndarray
    y: np.ndarray
    s: np.ndarray
    kappa: np.ndarray
    source: str


def row_valid(df: pd.DataFrame) -> pd.Series:
    """Per row: the harness's verdict, its ``valid`` column when the run has one (ok rows only), else
    recomputed from the metric columns by the registry's checks."""
    if "valid" in df.columns:
        return df["valid"].astype("boolean").fillna(False).astype(bool) & (df["status"] == "ok")
    return valid_mask(df)


def _best_valid(df: pd.DataFrame) -> pd.Series:
    lengths = pd.to_numeric(df["length"], errors="coerce").where(row_valid(df))
    return lengths.groupby([df["family"], df["index"], df["replicate"]]).transform("min")


def length_excess(df: pd.DataFrame) -> pd.Series:
    """Per valid row: its length minus the shortest valid length among the rows of the same scenario
    (family, index, replicate), in m; NaN for a row that is not valid."""
    return (pd.to_numeric(df["length"], errors="coerce") - _best_valid(df)).where(row_valid(df))


def page_slugs(df: pd.DataFrame) -> dict[tuple[str, int], str]:
    """(family, index) -> the page's file stem: the scenario name made filesystem-safe, prefixed by the
    family where two families share a name."""
    keys = df[["family", "index", "scenario"]].drop_duplicates(["family", "index"])
    names = [re.sub(r"[^A-Za-z0-9._-]", "_", str(n)) or "scenario" for n in keys["scenario"]]
    counts = pd.Series(names).value_counts()
    return {(f, int(i)): (n if counts[n] == 1 else f"{f}-{n}")
            for f, i, n in zip(keys["family"], keys["index"], names, strict=True)}


def page_url(slug: str, from_subdir: bool = False) -> str:
    """Relative URL of a scenario page from the run directory (or from another scenario page)."""
    return f"{slug}.html" if from_subdir else f"{PAGE_DIR}/{slug}.html"


def sample(df: pd.DataFrame) -> list[tuple[str, int, list[str]]]:
    """The declared sample (module docstring): [(family, index, [why...])] in first-pick order."""
    from scenarios import case_names

    picks: dict[tuple[str, int], list[str]] = {}
    cases = set(case_names())
    d = df[df["replicate"] == df["replicate"].min()] if len(df) else df
    for (f, i), _ in d[d["scenario"].isin(cases)].groupby(["family", "index"], sort=True):
        picks.setdefault((f, int(i)), []).append("paper case")
    for (label, fam), key in worst_rows(d).items():
        picks.setdefault(key, []).append(f"worst of {label} on {fam}")
    return [(f, i, why) for (f, i), why in picks.items()]


def worst_rows(df: pd.DataFrame) -> dict[tuple[str, str], tuple[str, int]]:
    """(method label, family) -> (family, index) of its worst row: an ok path the harness found invalid (the
    one whose length is farthest from the scenario's shortest valid path; without one, the first), else a
    row that is not ok (the first), else the valid path with the largest length excess."""
    d = df[df["status"] != "skipped"]
    if d.empty:
        return {}
    valid = row_valid(d)
    ok = d["status"] == "ok"
    cls = np.where(ok & ~valid, 0, np.where(~ok, 1, 2))
    gap = (pd.to_numeric(d["length"], errors="coerce") - _best_valid(d)).abs()
    d = d.assign(_cls=cls, _gap=gap.fillna(-math.inf))
    d = d.sort_values(["_cls", "_gap", "index"], ascending=[True, False, True], kind="stable")
    first = d.groupby(["method_label", "family"], sort=True).head(1)
    return {(r.method_label, r.family): (r.family, int(r.index)) for r in first.itertuples()}


def find_scenario(df: pd.DataFrame, name: str) -> tuple[str, int]:
    """(family, index) of the scenario called ``name`` (or given as ``family:index``)."""
    hit = df[df["scenario"] == name]
    if hit.empty and ":" in name:
        fam, _, idx = name.rpartition(":")
        if idx.isdigit():
            hit = df[(df["family"] == fam) & (df["index"] == int(idx))]
    if hit.empty:
        close = sorted(n for n in df["scenario"].unique() if name.lower() in str(n).lower())[:10]
        hint = f"; names containing it: {', '.join(close)}" if close else ""
        raise ShowError(f"the run has no scenario {name!r} (give a scenario name, e.g. "
                        f"{df['scenario'].iloc[0]!r}, or family:index){hint}")
    keys = hit[["family", "index"]].drop_duplicates()
    if len(keys) > 1:
        raise ShowError(f"{name!r} names scenarios of several families ({', '.join(keys['family'])}): give "
                        "family:index")
    return str(keys["family"].iloc[0]), int(keys["index"].iloc[0])


def scenario_rows(df: pd.DataFrame, family: str, index: int, replicate: int | None = None) -> pd.DataFrame:
    """The rows of one scenario (one per method label), of ``replicate`` (default: the lowest)."""
    d = df[(df["family"] == family) & (df["index"] == index)]
    if d.empty:
        raise ShowError(f"the run has no scenario {family}:{index}")
    rep = int(d["replicate"].min()) if replicate is None else int(replicate)
    d = d[d["replicate"] == rep]
    if d.empty:
        raise ShowError(f"scenario {family}:{index} has no replicate {rep}; it has "
                        f"{sorted(df.loc[(df['family'] == family) & (df['index'] == index), 'replicate'])}")
    return d.sort_values("method_label")


def _rebuild(row: pd.Series):
    from scenarios.families import make_scenario

    return make_scenario(row["family"], int(row["seed"]), int(row["index"]), **json.loads(row["overrides"] or "{}"))


def _sample_path(path, source: str) -> SampledPath:
    """Stations every length/MAX_POINTS (>= 1 cm), plus both sides of every joint, so that a curvature jump
    is drawn as the step it is."""
    length = float(path.length)
    s = path.stations(max(length / MAX_POINTS, 0.01))
    joints = np.asarray(path.offsets, float)[1:-1]
    eps = max(1e-9 * length, 1e-12)
    s = np.unique(np.clip(np.concatenate([s, joints - eps, joints + eps]), 0.0, length))
    pts = path.point_at(s)
    return SampledPath(pts[:, 0], pts[:, 1], s, np.asarray(path.curvature_at(s), float), source)


def _from_row(row: pd.Series) -> SampledPath | None:
    cols = ("path_x", "path_y", "path_s", "path_kappa")
    if not all(c in row.index for c in cols):
        return None
    vals = [row[c] for c in cols]
    if any(v is None or isinstance(v, float) for v in vals):
        return None
    x, y, s, k = (np.asarray(v, float) for v in vals)
    return SampledPath(x, y, s, k, "sampled") if len(x) else None


def _replan(row: pd.Series, scenario):
    import methods

    params = json.loads(row["method_params"] or "{}")
    res = methods.get_method(row["method"], **params).plan(scenario)
    return res.path if res.status == "ok" else None


def stored_paths(run_dir: str | FsPath, role: str = "method") -> Mapping[str, Any]:
    """job_id -> exact ``Path`` from the run's path store (``benchmark.load_paths``; ``role`` "reference":
    the reference witness of each job's scenario), or {} when this version of the benchmark or this run has
    none."""
    try:
        from benchmark import load_paths  # the exact path store of issue 13, when installed
    except ImportError:
        return {}
    try:
        paths = load_paths(run_dir) if role == "method" else load_paths(run_dir, role=role)
    except (FileNotFoundError, OSError, TypeError, ValueError):
        return {}
    return dict(paths.items())


def _path_for(row: pd.Series, store: Mapping[str, Any], scenario, replan: bool) -> SampledPath | None:
    if row["status"] != "ok":
        return None
    if row["job_id"] in store:
        return _sample_path(store[row["job_id"]], "exact")
    got = _from_row(row)
    if got is not None:
        return got
    if replan:
        p = _replan(row, scenario)
        return _sample_path(p, "re-planned") if p is not None else None
    return None


def _reference(scenario, rows: pd.DataFrame, refs: Mapping[str, Any]) -> tuple[SampledPath | None, str]:
    """The reference path of the scenario: the run's stored witness (``refs``, by job id) when it has one,
    else ``benchmark.reference.reference`` when that module is installed."""
    for jid in rows["job_id"]:
        if jid in refs:
            kind = rows.get("reference_kind", pd.Series([""])).iloc[0] if "reference_kind" in rows else ""
            return _sample_path(refs[jid], f"reference {kind}".strip()), \
                f"reference path from the run's path store ({kind or 'kind not recorded'})"
    try:
        from benchmark.reference import reference  # the physical reference of issue 14, when installed
    except ImportError:
        return None, ""
    try:
        ref = reference(scenario)
    except Exception as e:  # noqa: BLE001 - the page still shows the methods
        return None, f"reference path: {type(e).__name__}: {e}"
    p = getattr(ref, "path", None)
    kind = getattr(ref, "kind", "")
    length = getattr(ref, "length_ref", math.nan)
    note = f"reference ({kind}): length {length:.4f} m" if isinstance(length, float) else ""
    return (_sample_path(p, f"reference {kind}") if p is not None else None), note


def _r(a: np.ndarray, digits: int = 4) -> list:
    return np.round(np.asarray(a, float), digits).tolist()


def _circle(cx: float, cy: float, r: float, n: int = 97) -> tuple[list, list]:
    t = np.linspace(0, 2 * np.pi, n)
    return _r(cx + r * np.cos(t)), _r(cy + r * np.sin(t))


def _scene_traces(scenario, paths: dict[str, SampledPath | None], ref: SampledPath | None) -> list[dict]:
    W = scenario.waypoints
    traces = [{"type": "scatter", "mode": "lines+markers", "name": "route", "x": _r(W[:, 0]), "y": _r(W[:, 1]),
               "line": {"color": palette.ROUTE, "dash": "dash", "width": 1}, "marker": {"symbol": "square", "size": 6},
               "text": [f"W{i}" for i in range(len(W))],
               "hovertemplate": "route %{text}<br>x %{x:.3f} m<br>y %{y:.3f} m<extra></extra>"}]
    for j, o in enumerate(scenario.obstacles):
        cx, cy = float(o.center[0]), float(o.center[1])
        for r, name, style in ((o.radius, f"obstacle {j}", {"fill": "toself", "fillcolor": "rgba(158,158,158,0.55)",
                                                            "line": {"color": palette.OBSTACLE, "width": 0.5}}),
                               (o.safety_radius, f"safety circle {j}", {"line": {"color": palette.SAFETY, "dash": "dot",
                                                                                  "width": 1}})):
            x, y = _circle(cx, cy, r)
            traces.append({"type": "scatter", "mode": "lines", "name": name, "x": x, "y": y, "legendgroup": "obstacles",
                           "showlegend": j == 0, "hoverinfo": "text", **style,
                           "text": f"{name}: centre ({cx:.3f}, {cy:.3f}) m, radius {o.radius:.3f} m, margin "
                                   f"{o.safety_radius - o.radius:.3f} m, safety radius {o.safety_radius:.3f} m"})
    for label, sp in paths.items():
        if sp is None:
            continue
        traces.append({"type": "scatter", "mode": "lines", "name": label, "x": _r(sp.x, 3), "y": _r(sp.y, 3),
                       "line": {"color": palette.colour(label), "width": 2},
                       "hovertemplate": f"{esc(label)}<br>x %{{x:.3f}}, y %{{y:.3f}} m<extra></extra>"})
    if ref is not None:
        traces.append({"type": "scatter", "mode": "lines", "name": "reference", "x": _r(ref.x, 3), "y": _r(ref.y, 3),
                       "line": {"color": palette.REFERENCE, "dash": "dash", "width": 1.5},
                       "hovertemplate": "reference<br>x %{x:.3f}, y %{y:.3f} m<extra></extra>"})
    return traces


def _curvature_traces(scenario, paths: dict[str, SampledPath | None], ref: SampledPath | None) -> list[dict]:
    traces = []
    for label, sp in [*paths.items(), ("reference", ref)]:
        if sp is None:
            continue
        colour = palette.REFERENCE if label == "reference" else palette.colour(label)
        traces.append({"type": "scatter", "mode": "lines", "name": label, "x": _r(sp.s, 3), "y": _r(sp.kappa, 6),
                       "line": {"color": colour, "width": 1.5, **({"dash": "dash"} if label == "reference" else {})},
                       "hovertemplate": f"{esc(label)}<br>s %{{x}} m<br>κ %{{y}} 1/m<extra></extra>"})
    k = float(scenario.kappa_max)
    end = max([float(sp.s[-1]) for sp in paths.values() if sp is not None and len(sp.s)] + [scenario.route_length])
    for sign in (1, -1):
        traces.append({"type": "scatter", "mode": "lines", "name": "±κmax", "x": [0, end], "y": [sign * k, sign * k],
                       "line": {"color": "#b00020", "dash": "dot", "width": 1}, "legendgroup": "kmax",
                       "showlegend": sign == 1, "hovertemplate": f"κmax {sign * k:g} 1/m<extra></extra>"})
    return traces


def _cell(v: Any, unit: str = "", digits: int = 4) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "–"
    if isinstance(v, bool | np.bool_):
        return "yes" if v else "no"
    if isinstance(v, float | np.floating):
        return f"{float(v):.{digits}g}"
    return str(v)


def _metrics_table(rows: pd.DataFrame) -> dict:
    """Metrics (records) x methods (columns): status, validity, the registry's columns, the plan times."""
    labels = list(rows["method_label"])
    valid = row_valid(rows)
    reasons = rows["invalid_reason"].fillna("") if "invalid_reason" in rows else invalid_reasons(rows)
    excess = length_excess(rows)
    lines: list[tuple[str, str, str, list[Any]]] = [
        ("status", "", "the method's own verdict", list(rows["status"])),
        ("valid", "", "ok and every validity check of the harness passed",
         ["valid" if v else "invalid" for v in valid]),
        ("invalid reason", "", "the checks an ok path failed", [r or "–" for r in reasons]),
        ("message", "", "the method's message", [str(m or "")[:160] for m in rows["message"]]),
        ("length excess", "m", "a valid path's length - the shortest valid length on this scenario",
         list(excess)),
    ]
    for c in registry.columns():
        if c.name in rows.columns:
            lines.append((c.name, c.unit, c.doc, list(rows[c.name])))
    for name, scale, doc in (("plan_time", 1e3, "median of the timed plan calls"),
                             ("plan_time_first", 1e3, "first plan after setup()"),
                             ("setup_time", 1e3, "setup() of the method in its worker")):
        if name in rows.columns:
            vals = pd.to_numeric(rows[name], errors="coerce") * scale
            lines.append((name, "ms", doc, list(vals)))
    records = []
    for name, unit, doc, vals in lines:
        rec = {"metric": name, "unit": unit, "doc": doc}
        rec.update({f"m{j}": _cell(v, unit) for j, v in enumerate(vals)})
        records.append(rec)
    cols = [Col("metric", "metric", type="str"), Col("unit", "unit", type="str")]
    cols += [Col(f"m{j}", lab, type="str", classes={"valid": "good", "invalid": "bad"}) for j, lab in enumerate(labels)]
    return table_spec("metrics", records, cols)


def scenario_page(df: pd.DataFrame, family: str, index: int, run_dir: str | FsPath = ".",
                  replicate: int | None = None, replan: bool = False, why: list[str] | None = None,
                  store: Mapping[str, Any] | None = None, refs: Mapping[str, Any] | None = None) -> str:
    """The HTML of the page of scenario (family, index) of the run ``df`` (module docstring); ``store`` and
    ``refs``: the run's stored method and reference paths by job id (read from ``run_dir`` when None)."""
    rows = scenario_rows(df, family, index, replicate)
    first = rows.iloc[0]
    scenario = _rebuild(first)
    store = stored_paths(run_dir) if store is None else store
    refs = stored_paths(run_dir, "reference") if refs is None else refs
    paths = {r["method_label"]: _path_for(r, store, scenario, replan) for _, r in rows.iterrows()}
    ref, ref_note = _reference(scenario, rows, refs)
    xy_layout = {"xaxis": {"title": {"text": "x (m)"}}, "yaxis": {"title": {"text": "y (m)"}, "scaleanchor": "x"},
                 "legend": {"x": 1.02, "y": 1, "xanchor": "left"}, "margin": {"t": 30, "r": 10},
                 "hovermode": "closest"}
    k_layout = {"xaxis": {"title": {"text": "arc length s (m)"}}, "yaxis": {"title": {"text": "curvature κ (1/m)"}},
                "legend": {"x": 1.02, "y": 1, "xanchor": "left"}, "margin": {"t": 30, "r": 10}}
    figures = [{"id": "fig-scene", "data": _scene_traces(scenario, paths, ref), "layout": xy_layout},
               {"id": "fig-kappa", "data": _curvature_traces(scenario, paths, ref), "layout": k_layout}]
    sources = []
    for _, r in rows.iterrows():
        sp = paths[r["method_label"]]
        lab = r["method_label"]
        sw = f'<span class="ub-swatch" style="background:{palette.colour(lab)}"></span>'
        what = (f"{sp.source} path ({len(sp.x)} points drawn)" if sp is not None else
                f"no path drawn (status {r['status']}" + ("; the run kept no path for this row" if r["status"] == "ok"
                                                          else "") + ")")
        sources.append(f"<li>{sw}<b>{esc(lab)}</b>: {esc(what)}</li>")
    if ref_note:
        sources.append(f"<li>{esc(ref_note)}</li>")
    obstacles = ", ".join(f"({o.center[0]:.2f}, {o.center[1]:.2f}) m r {o.radius:g} m + margin "
                          f"{o.safety_radius - o.radius:g} m" for o in scenario.obstacles) or "none"
    run_cmd = f"uuvbench show {FsPath(run_dir).as_posix()} {first['scenario']}"
    body = (f'<p class="note"><a href="../summary.html">&larr; run summary</a></p>'
            f"<h1>{esc(first['scenario'])} <small>({esc(family)} #{index}, replicate "
            f"{int(first['replicate'])})</small></h1>"
            f'<p class="note">κmax {scenario.kappa_max:g} 1/m; {len(scenario.waypoints)} waypoints, route '
            f"{scenario.route_length:.2f} m; obstacles: {esc(obstacles)}. "
            + (f"In the report's sample as: {esc('; '.join(why))}. " if why else "")
            + f"This page: <code>{esc(run_cmd)}</code>.</p>"
            + (f'<p class="note">{esc(scenario.meta.get("what", ""))}</p>' if scenario.meta.get("what") else "")
            + '<h2>Route, obstacles (grey: radius; dotted: safety circle) and paths</h2>' + figure_div("fig-scene", 560)
            + "<ul class=\"note\">" + "".join(sources) + "</ul>"
            + "<h2>Curvature along arc length, with ±κmax</h2>" + figure_div("fig-kappa", 360)
            + "<h2>Metrics side by side</h2>"
              '<p class="note">Every value is computed by the harness from the returned path (exact over the '
              "continuous curve), never taken from the method.</p><div id=\"metrics\"></div>")
    data = {"tables": [_metrics_table(rows)], "figures": figures}
    return page(f"{first['scenario']}: uuvbench", body, data, plotly_src="../plotly.min.js",
                show_prefix=f"uuvbench show {FsPath(run_dir).as_posix()} ")


def write_scenario_page(run_dir: str | FsPath, df: pd.DataFrame, family: str, index: int, slug: str | None = None,
                        replicate: int | None = None, replan: bool = False, why: list[str] | None = None,
                        store: Mapping[str, Any] | None = None, refs: Mapping[str, Any] | None = None) -> FsPath:
    """Write ``RUN_DIR/scenarios/<slug>.html`` (and the plotly bundle beside the run); returns its path."""
    run_dir = FsPath(run_dir)
    slug = slug or page_slugs(df)[(family, int(index))]
    out = run_dir / PAGE_DIR / f"{slug}.html"
    out.parent.mkdir(parents=True, exist_ok=True)
    write_plotly(run_dir)
    out.write_text(scenario_page(df, family, index, run_dir, replicate, replan, why, store, refs), encoding="utf-8")
    return out
