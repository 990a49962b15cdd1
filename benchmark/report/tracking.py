"""The tracking section of the benchmark report: a table by method and a figure per paper case.

``report_section(df, out_dir)`` reads the harness's ``track_*`` columns for the table; the figures need the
paths themselves, so it re-plans each paper case with each method that solved it (``methods.get_method``
with the row's ``params`` JSON, defaults otherwise) and re-simulates with the history recorded. It also
re-plans every paper case scaled up until its curvature bound is one the vehicle can fly, and tracks that:
the paper's kappa_max = 0.5 1/m (R = 2 m) is far beyond a REMUS-100-class vehicle (R_min = 15.2 m), so the
errors on the paper's own cases measure that mismatch more than the paths' curvature continuity.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path as FsPath

from benchmark.sim.tracking import METRIC_KEYS, TrackConfig, simulate
from scenarios import Obstacle, Scenario

__all__ = ["report_section", "scaled_scenario", "flyable_factor", "replan"]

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


def _params_of(row) -> dict:
    value = None
    for col in ("method_params", "params"):
        if col in row and isinstance(row[col], (str, dict)):
            value = row[col]
            break
    if isinstance(value, dict):
        return value
    if isinstance(value, str) and value.strip():
        try:
            out = json.loads(value)
        except json.JSONDecodeError:
            return {}
        return out if isinstance(out, dict) else {}
    return {}


def replan(method: str, params: dict, scenario: Scenario):
    """``(status, path, message)`` of ``method`` (registry name; a ``name[k=v]`` label is cut at '[', the
    parameters come from ``params``) on ``scenario``; exceptions become status "error"."""
    from methods import get_method

    name = method.split("[", 1)[0]
    try:
        res = get_method(name, **params).plan(scenario)
    except Exception as exc:  # noqa: BLE001 - a report must not die on one method
        return "error", None, f"{type(exc).__name__}: {exc}"
    return res.status, res.path, res.message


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


def _method_table(df) -> list[str]:
    cols = [f"track_{k}" for k in METRIC_KEYS]
    if not all(c in df.columns for c in cols):
        return ["_No `track_*` columns in the results: tracking was off for this run._"]
    lines = ["| method | rows with a path | tracked | finished | track collisions | max \\|y_e\\| median / worst (m) "
             "| RMS y_e median (m) | IAE median (m·s) | rudder saturated (mean share) | min clearance to safety "
             "circle (m) | min clearance to obstacle (m) | time to finish median (s) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for method, g in df.groupby(_label_column(df), sort=True):
        with_path = g[g["status"] == "ok"] if "status" in g.columns else g
        t = with_path[with_path["track_max_cte"].notna()]
        n = len(t)
        if n == 0:
            lines.append(f"| {method} | {len(with_path)} | 0 | – | – | – | – | – | – | – | – | – |")
            continue
        fin = t["track_finished"].astype(float)
        lines.append(
            f"| {method} | {len(with_path)} | {n} | {int(fin.sum())}/{n} | {int(t['track_collision'].sum())}/{n} | "
            f"{_fmt(float(t['track_max_cte'].median()))} / {_fmt(float(t['track_max_cte'].max()))} | "
            f"{_fmt(float(t['track_rms_cte'].median()))} | {_fmt(float(t['track_iae_cte'].median()), 1)} | "
            f"{_fmt(float(t['track_rudder_saturation'].mean()))} | "
            f"{_fmt(float(t['track_min_clearance'].min()))} | {_fmt(float(t['track_min_clearance_obstacle'].min()))} | "
            f"{_fmt(float(t['track_time_to_finish'].median()), 1)} |")
    return lines


def _tracked(df):
    return df[df["track_max_cte"].notna()] if "track_max_cte" in df.columns else df.iloc[:0]


def _flyability_note(df, cfg: TrackConfig) -> list[str]:
    t = _tracked(df)
    if not len(t) or "kappa_max" not in t.columns:
        return []
    kv = cfg.vehicle.max_curvature
    above = int((t["kappa_max"] > kv).sum())
    return [f"{above} of the {len(t)} tracked rows have a curvature bound κmax above the {kv:.4f} 1/m this vehicle "
            f"can fly (steady turn at full rudder): on those, any path that uses its curvature budget makes the "
            f"rudder saturate and the track cut the turn, so these numbers rank how far beyond the vehicle each "
            f"method's paths are more than how well curvature continuity helps; see the scaled cases below for the "
            f"latter.", ""]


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


def _figure(scenario: Scenario, runs: list[tuple[str, object, object]], path_out: FsPath, title: str) -> None:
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
    colours = [f"C{i}" for i in range(10)]
    for i, (label, path, res) in enumerate(runs):
        c = colours[i % 10]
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
    ax.legend(fontsize=7, loc="best")
    ax2.axhline(0.0, color="0.5", lw=0.6)
    ax2.set_xlabel("arc length of the closest point on the planned path, s* (m)")
    ax2.set_ylabel("cross-track error y_e (m, + left)")
    ax2.set_title("cross-track error along the route")
    ax2.grid(True, lw=0.3)
    fig.savefig(path_out, dpi=110)


def _case_runs(scenario: Scenario, methods: list[tuple[str, str, dict]], cfg: TrackConfig,
               alt_cfg: TrackConfig | None = None):
    """Re-plan and track ``scenario`` with each method; with ``alt_cfg`` also track without recording under
    that second configuration (its max |y_e| goes in the row as ``alt_max_cte``)."""
    runs, notes, rows = [], [], []
    for label, name, params in methods:
        status, path, message = replan(name, params, scenario)
        if status != "ok" or path is None:
            notes.append(f"{label}: {status}" + (f" ({message[:100]})" if message else ""))
            rows.append((label, status, None))
            continue
        res = simulate(path, cfg, speed=scenario.speed, obstacles=scenario.obstacles, record=True)
        runs.append((label, path, res))
        planned = path.clearance(scenario.obstacles)
        extra = {"planned_clearance": planned,
                 "kappa_jump": max((abs(j.curvature_jump) for j in path.joints()), default=0.0),
                 "kappa_rate": path.max_curvature_rate()}
        if alt_cfg is not None:
            alt = simulate(path, alt_cfg, speed=scenario.speed, obstacles=scenario.obstacles)
            extra["alt_max_cte"] = alt.metrics["max_cte"]
        rows.append((label, status, dict(res.metrics, **extra)))
    return runs, notes, rows


def _case_methods(rows) -> tuple[list[tuple[str, str, dict]], list[tuple[str, str, dict]]]:
    """(every method variant of the rows, those that solved the case), each as (label, name, params)."""
    lab = _label_column(rows)
    methods = [(str(row[lab]), str(row["method"]), _params_of(row))
               for _, row in rows.drop_duplicates(lab).sort_values(lab).iterrows()]
    solved = [m for m in methods if "status" not in rows.columns or (rows[rows[lab] == m[0]]["status"] == "ok").any()]
    return methods, solved


def _paper_case(case: str, rows, cfg: TrackConfig, out_dir: FsPath, flyable: bool):
    """The figure lines of one paper case and, with ``flyable``, its scaled case's (case, f, kappa, rows)."""
    from scenarios import load_case

    methods, solved = _case_methods(rows)
    try:
        sc = load_case(case)
    except Exception as exc:  # noqa: BLE001
        return [f"- {case}: cannot load the case ({exc})"], None
    lines = []
    runs, notes, _ = _case_runs(sc, solved, cfg)
    if runs:
        fname = f"tracking-{case}.png"
        _figure(sc, runs, out_dir / fname, f"{case} (κmax = {sc.kappa_max:g} 1/m)")
        lines += [f"![{case}: planned and tracked paths, cross-track error]({fname})", ""]
    if notes:
        lines += [f"{case}, not drawn: " + "; ".join(notes), ""]
    if not flyable:
        return lines, None
    f = flyable_factor(sc, cfg)
    scs = scaled_scenario(sc, f)
    alt = dataclasses.replace(cfg, guidance=dataclasses.replace(cfg.guidance, feedforward=not cfg.guidance.feedforward))
    fruns, _, frows = _case_runs(scs, methods, cfg, alt)
    if fruns:
        _figure(scs, fruns, out_dir / f"tracking-{case}-flyable.png",
                f"{case} scaled ×{f:.2f} (κmax = {scs.kappa_max:.4f} 1/m)")
    return lines, (case, f, scs.kappa_max, frows)


def _flyable_md(flyable_rows, cfg: TrackConfig) -> list[str]:
    v = cfg.vehicle
    ff_now = "on" if cfg.guidance.feedforward else "off"
    ff_alt = "feed-forward off" if cfg.guidance.feedforward else "feed-forward on"
    lines = ["### The same cases at a curvature the vehicle can fly", "",
             f"Each paper case scaled up (every length × f) until κmax = {FLYABLE_SHARE:g} × K δmax / U = "
             f"{FLYABLE_SHARE * v.max_curvature:.4f} 1/m, re-planned by every method of the run and tracked "
             f"(curvature feed-forward {ff_now}; the column “{ff_alt}” repeats the track with it "
             f"{ff_alt.split()[-1]}). The path columns give the cause: the largest curvature jump at a joint "
             f"and the largest curvature rate inside a piece (a G2 path has no jump but may ramp its "
             f"curvature faster than yaw dynamics with T = {v.T:g} s follow). "
             f"Figures: `tracking-<case>-flyable.png`.", "",
             f"| case | scale f | method | status | max κ jump (1/m) | max dκ/ds (1/m²) | max \\|y_e\\| (m) | "
             f"{ff_alt}: max \\|y_e\\| (m) | RMS y_e (m) | rudder saturated | "
             "planned path's clearance to safety circle (m) | track's clearance to safety circle (m) | "
             "track collision |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for case, f, _k, frows in flyable_rows:
        for label, status, m in frows:
            if m is None:
                lines.append(f"| {case} | {f:.2f} | {label} | {status} | – | – | – | – | – | – | – | – | – |")
            else:
                lines.append(f"| {case} | {f:.2f} | {label} | {status} | {_fmt(m['kappa_jump'], 4)} | "
                             f"{_fmt(m['kappa_rate'], 4)} | {_fmt(m['max_cte'])} | {_fmt(m['alt_max_cte'])} | "
                             f"{_fmt(m['rms_cte'])} | {_fmt(m['rudder_saturation'])} | "
                             f"{_fmt(m['planned_clearance'])} | {_fmt(m['min_clearance'])} | "
                             f"{'yes' if m['collision'] else 'no'} |")
    return [*lines, ""]


def report_section(df, out_dir, track_params: dict | None = None, flyable: bool = True) -> str:
    """Markdown of the tracking results in ``df`` (harness rows with ``method``, ``family``, ``scenario``,
    ``status``, ``track_*`` columns and, when present, ``method_label`` (variants are grouped by it) and
    ``method_params`` or ``params`` (JSON; the figures re-plan with them)) and one PNG per paper case in ``out_dir``
    (``tracking-<case>.png``; with ``flyable`` also ``tracking-<case>-flyable.png`` for the case scaled to a
    curvature the vehicle can fly). The paper cases are the rows whose scenario is a shipped case
    (``scenarios.case_names()``). ``track_params`` as for ``track_metrics`` (default: the defaults)."""
    from scenarios import case_names

    out_dir = FsPath(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cfg = TrackConfig.from_params(track_params)
    lines = ["## Closed-loop tracking", "", _settings(cfg), ""]
    lines += _method_table(df)
    lines.append("")
    lines.append("Medians are over the rows that were tracked; “tracked” counts them, and rows with a path but "
                 "no tracking numbers are the difference. Negative clearances mean the vehicle's track entered "
                 "the circle.")
    lines.append("")
    lines += _flyability_note(df, cfg)
    lines += _paired_table(df)
    if "scenario" not in df.columns:
        return "\n".join(lines)
    paper = df[df["scenario"].isin(case_names())]
    cases = sorted(paper["scenario"].dropna().unique().tolist())
    if not cases:
        return "\n".join(lines)
    v = cfg.vehicle
    lines += ["### Paper cases", "",
              f"The paper's cases bound the curvature at κmax = 0.5–1 1/m (turning radius 1–2 m); this vehicle's "
              f"tightest steady turn is {v.min_turn_radius:.1f} m. No path planned for those cases can be flown: "
              f"the rudder saturates in every avoidance manoeuvre and the track cuts the turns, so the numbers "
              f"below measure that mismatch. Figures re-plan each case with each method that solved it in the "
              f"run, and re-simulate.", ""]
    flyable_rows = []
    for case in cases:
        case_lines, fly = _paper_case(case, paper[paper["scenario"] == case], cfg, out_dir, flyable)
        lines += case_lines
        if fly is not None:
            flyable_rows.append(fly)
    if flyable_rows:
        lines += _flyable_md(flyable_rows, cfg)
    return "\n".join(lines)
