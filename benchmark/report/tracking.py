"""The tracking section of the benchmark report: what the vehicle can fly first, then the rest; a figure per
paper case.

``report_section(df, out_dir, paths)`` reads the harness's ``track_*`` columns of the valid rows for the
tables, and draws each paper case from the run's stored exact paths (``paths``: job id -> Path), re-simulated
with the history recorded (the simulation is deterministic; nothing is re-planned). A tracked row whose
kappa_max is within the vehicle's steady-turn curvature K delta_max / U is one the vehicle can fly; the
paper's kappa_max = 0.5 1/m (R = 2 m) is far beyond a REMUS-100-class vehicle (R_min = 15.2 m), so the errors
on the paper's own cases measure that mismatch more than the paths' curvature continuity. The same cases
scaled up to a flyable curvature are a study of their own (``python -m benchmark.report.flyable``: it plans).
"""

from __future__ import annotations

import math
from pathlib import Path as FsPath

from benchmark.sim.tracking import METRIC_KEYS, TrackConfig, simulate
from scenarios import Obstacle, Scenario

from . import palette
from .stats import valid_of

__all__ = ["report_section", "scaled_scenario", "flyable_factor", "track_figure", "FLYABLE_SHARE"]

#: a scaled case's kappa_max is this share of the vehicle's steady-turn curvature K delta_max / U
FLYABLE_SHARE = 0.8


def scaled_scenario(scenario: Scenario, factor: float) -> Scenario:
    """The scenario with every length multiplied by ``factor`` (> 0): waypoints, obstacle centres, radii and
    margins; kappa_max divided by it. Geometrically similar, so a scale-invariant planner returns the same
    path scaled."""
    if not (math.isfinite(factor) and factor > 0):
        raise ValueError(f"scale factor must be a finite number > 0, got {factor!r}")
    obs = [Obstacle(o.center * factor, o.radius * factor, o.margin * factor) for o in scenario.obstacles]
    meta = dict(scenario.meta, scaled_by=factor)
    return Scenario(scenario.waypoints * factor, obs, scenario.kappa_max / factor,
                    name=f"{scenario.name}-x{factor:.3g}", speed=scenario.speed, meta=meta)


def flyable_factor(scenario: Scenario, config: TrackConfig) -> float:
    """Scale factor (>= 1) bringing the scenario's kappa_max down to FLYABLE_SHARE of the vehicle's."""
    return max(1.0, scenario.kappa_max / (FLYABLE_SHARE * config.vehicle.max_curvature))


def _label_column(df) -> str:
    """The column naming a method variant: ``method_label`` (name[k=v,...]) when present, else ``method``."""
    return "method_label" if "method_label" in df.columns else "method"


def _fmt(x, digits: int = 2) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "–"
    if isinstance(x, float) and math.isinf(x):
        return "∞" if x > 0 else "−∞"
    return f"{x:.{digits}f}"


def _settings(cfg: TrackConfig) -> str:
    v, g, gn = cfg.vehicle, cfg.guidance, cfg.gains
    return (
        f"Vehicle `{v.name}`: U = {v.U:g} m/s (the scenario's speed), Nomoto K = {v.K:g} 1/s, T = {v.T:g} s, "
        f"rudder limit {math.degrees(v.delta_max):g}°, rudder time constant {v.rudder_tau:g} s; tightest steady "
        f"turn R_min = U/(K δmax) = {v.min_turn_radius:.1f} m (κ = {v.max_curvature:.4f} 1/m). "
        f"LOS lookahead Δ = {g.lookahead:g} m, ILOS gain σ = {g.ilos_gain:g}, curvature feed-forward "
        f"{'on' if g.feedforward else 'off'}; PD autopilot K_p = {gn.kp:.3g}, K_d = {gn.kd:.3g} s "
        f"(poles at ω_n = {g.omega_n:g} rad/s, ζ = {g.zeta:g} on the Nomoto model); RK4 with the autopilot "
        f"sampled and held every {cfg.dt:g} s; time limit {cfg.time_limit_factor:g} × L/U + "
        f"{cfg.time_limit_extra:g} s. Clearances are of the vehicle's reference point (REMUS 100: 0.19 m "
        f"diameter, not subtracted).")


_TABLE_HEAD = ("| method | valid paths tracked | finished | track collisions | max \\|y_e\\| median / worst (m) | "
               "RMS y_e median (m) | IAE median (m·s) | rudder saturated (mean share) | min clearance to safety "
               "circle (m) | min clearance to obstacle (m) | time to finish median (s) |\n"
               "|---|---|---|---|---|---|---|---|---|---|---|")


def _method_table(t) -> list[str]:
    """One line per method over the tracked rows ``t``."""
    lines = [_TABLE_HEAD]
    for method, g in t.groupby(_label_column(t), sort=True):
        n = len(g)
        fin = g["track_finished"].astype(float)
        lines.append(
            f"| {method} | {n} | {int(fin.sum())}/{n} | {int(g['track_collision'].astype(float).sum())}/{n} | "
            f"{_fmt(float(g['track_max_cte'].median()))} / {_fmt(float(g['track_max_cte'].max()))} | "
            f"{_fmt(float(g['track_rms_cte'].median()))} | {_fmt(float(g['track_iae_cte'].median()), 1)} | "
            f"{_fmt(float(g['track_rudder_saturation'].mean()))} | "
            f"{_fmt(float(g['track_min_clearance'].min()))} | {_fmt(float(g['track_min_clearance_obstacle'].min()))} | "
            f"{_fmt(float(g['track_time_to_finish'].median()), 1)} |")
    return lines


def _tracked(df):
    return df[df["track_max_cte"].notna()] if "track_max_cte" in df.columns else df.iloc[:0]


def _paired_table(df) -> list[str]:
    """Medians over the scenarios that every method variant tracked (a paired comparison)."""
    t = _tracked(df)
    if not len(t) or "scenario" not in t.columns:
        return []
    lab = _label_column(t)
    key = ["family", "scenario"] if "family" in t.columns else ["scenario"]
    labels = sorted(t[lab].unique().tolist())
    if len(labels) < 2:
        return []
    counts = t.drop_duplicates([*key, lab]).groupby(key)[lab].nunique()
    common = counts[counts == len(labels)].index
    sub = t.set_index(key).loc[common].reset_index() if len(common) else t.iloc[:0]
    out = [f"Paired: the {len(common)} scenarios tracked for all {len(labels)} method variants."]
    if not len(common):
        return [*out, ""]
    out += ["", "| method | max \\|y_e\\| median (m) | RMS y_e median (m) | rudder saturated (mean share) | "
            "track collisions |", "|---|---|---|---|---|"]
    for label, g in sub.groupby(lab, sort=True):
        out.append(f"| {label} | {_fmt(float(g['track_max_cte'].median()))} | "
                   f"{_fmt(float(g['track_rms_cte'].median()))} | {_fmt(float(g['track_rudder_saturation'].mean()))} "
                   f"| {int(g['track_collision'].sum())}/{len(g)} |")
    return [*out, ""]


def track_figure(scenario: Scenario, runs: list[tuple[str, object, object]], path_out: FsPath, title: str) -> None:
    """Planned (dashed) and tracked (solid) paths in the plane, and y_e along the planned path."""
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle

    fig = Figure(figsize=(12, 5), layout="constrained")
    ax, ax2 = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.1, 1.0]})
    for o in scenario.obstacles:
        ax.add_patch(Circle(tuple(o.center), o.radius, color="0.6", alpha=0.6, lw=0))
        if o.margin > 0:
            ax.add_patch(Circle(tuple(o.center), o.safety_radius, fill=False, ls="--", color="0.4", lw=0.8))
    w = scenario.waypoints
    ax.plot(w[:, 0], w[:, 1], ":", color="0.5", lw=0.8, marker="o", ms=3, label="route")
    for label, path, res in runs:
        c = palette.colour(label)
        pts = path.sample(max(path.length / 3000, 0.02))
        ax.plot(pts[:, 0], pts[:, 1], "--", color=c, lw=1.0)
        h = res.history
        fin = "" if res.metrics["finished"] else ", not finished"
        ax.plot(h["x"], h["y"], "-", color=c, lw=1.4,
                label=f"{label} (max |y_e| {res.metrics['max_cte']:.2f} m{fin})")
        ax2.plot(h["s"], h["cte"], "-", color=c, lw=1.2, label=label)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{title}: planned (dashed) and tracked (solid)")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(0.0, -0.12), ncol=2, frameon=False)
    ax2.axhline(0.0, color="0.5", lw=0.6)
    ax2.set_xlabel("arc length of the closest point on the planned path, s* (m)")
    ax2.set_ylabel("cross-track error y_e (m, + left)")
    ax2.set_title("cross-track error along the route")
    ax2.grid(True, lw=0.3)
    fig.savefig(path_out, dpi=110)


def _paper_figures(df, paths: dict, cfg: TrackConfig, out_dir: FsPath) -> list[str]:
    """A figure per paper case from the stored paths of the valid rows, re-simulated with the history."""
    from scenarios import case_names, load_case

    lines = []
    paper = df[df["scenario"].isin(case_names())] if "scenario" in df.columns else df.iloc[:0]
    for case in sorted(paper["scenario"].dropna().unique().tolist()):
        rows = paper[paper["scenario"] == case]
        sc = load_case(case)
        runs, notes = [], []
        lab = _label_column(rows)
        for _, r in rows.sort_values(lab).iterrows():
            path = paths.get(r["job_id"]) if "job_id" in r else None
            if not bool(r.get("_valid")) or path is None:
                notes.append(f"{r[lab]}: {r['status']}" + ("" if r["status"] != "ok" else " but not valid"
                                                            if path is not None else " (no stored path)"))
                continue
            runs.append((str(r[lab]), path, simulate(path, cfg, speed=sc.speed, obstacles=sc.obstacles,
                                                      record=True)))
        if runs:
            fname = f"tracking-{case}.png"
            track_figure(sc, runs, out_dir / fname, f"{case} (κmax = {sc.kappa_max:g} 1/m)")
            lines += [f"![{case}: planned and tracked paths, cross-track error]({fname})", ""]
        if notes:
            lines += [f"{case}, not drawn: " + "; ".join(notes), ""]
    return lines


def report_section(df, out_dir, paths: dict | None = None, track_params: dict | None = None) -> str:
    """Markdown of the tracking results in ``df`` (harness rows with ``method``, ``family``, ``scenario``,
    ``status``, ``track_*`` columns and, when present, ``method_label`` (variants are grouped by it), ``valid``
    and ``job_id``) and one PNG per paper case in ``out_dir`` (``tracking-<case>.png``) drawn from ``paths``
    (job id -> the run's stored Path). Statistics are over valid rows; the rows whose kappa_max the vehicle can
    fly come first. ``track_params`` as for ``track_metrics`` (default: the defaults)."""
    out_dir = FsPath(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cfg = TrackConfig.from_params(track_params)
    lines = ["## Closed-loop tracking", ""]
    cols = [f"track_{k}" for k in METRIC_KEYS]
    if not all(c in df.columns for c in cols):
        return "\n".join([*lines, "_No `track_*` columns in the results: tracking was off for this run._"])
    df = df.assign(_valid=valid_of(df)) if "status" in df.columns else df.assign(_valid=True)
    tracked = _tracked(df)
    t = tracked[tracked["_valid"]]
    kv = cfg.vehicle.max_curvature
    fly = t[t["kappa_max"] <= kv] if "kappa_max" in t.columns else t.iloc[:0]
    beyond = t.drop(fly.index)
    lines += [f"Of the {len(t)} valid paths tracked ({len(tracked) - len(t)} tracked paths that are not valid are "
              f"left out), **{len(fly)} have κmax within what the vehicle can fly** (its steady turn at full rudder, "
              f"κ = {kv:.4f} 1/m, R_min = {cfg.vehicle.min_turn_radius:.1f} m).", ""]
    if len(fly):
        lines += ["### Paths the vehicle can fly", "", *_method_table(fly), ""]
    else:
        lines += ["None of the tracked scenarios is within the vehicle's turning ability; the families built "
                  "for it (e.g. encounter scenarios scaled to the vehicle) or `python -m benchmark.report.flyable` "
                  "(the paper's cases scaled up, re-planned and tracked) give numbers it can fly.", ""]
    if len(beyond):
        lines += [f"### Paths beyond the vehicle ({len(beyond)})", "",
                  "Their κmax asks for tighter turns than the vehicle can make: any path that uses its curvature "
                  "budget saturates the rudder and the track cuts the turn, so these numbers rank how far beyond "
                  "the vehicle each method's paths are, more than how well curvature continuity helps.", "",
                  *_method_table(beyond), ""]
    lines += ["Medians are over the tracked valid rows; negative clearances mean the vehicle's track entered the "
              "circle.", "", _settings(cfg), ""]
    lines += _paired_table(t)
    fig_lines = _paper_figures(df, paths or {}, cfg, out_dir)
    if fig_lines:
        lines += ["### Paper cases", "",
                  "Each paper case's valid paths from the run (stored exactly), re-simulated with the history "
                  "recorded.", "", *fig_lines]
    return "\n".join(lines)
