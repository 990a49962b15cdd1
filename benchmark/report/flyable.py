"""A study beside the report: the seed paper's five cases scaled up to a curvature the vehicle can fly,
re-planned by every method and tracked (curvature feed-forward on and off).

    python -m benchmark.report.flyable [--out results/flyable] [--methods M ...]

writes ``flyable.md`` and ``tracking-<case>-flyable.png`` into ``--out``. It plans (these scaled scenarios are
not in a run), so it is a script of its own: ``uuvbench report`` reads a run and never plans.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path as FsPath

from benchmark.sim.tracking import TrackConfig, simulate
from scenarios import Scenario

from .tracking import FLYABLE_SHARE, flyable_factor, scaled_scenario, track_figure

__all__ = ["replan", "flyable_rows", "flyable_md", "main"]


def _fmt(x, digits: int = 2) -> str:
    if x is None or x != x:
        return "–"
    if x in (float("inf"), float("-inf")):
        return "∞" if x > 0 else "−∞"
    return f"{x:.{digits}f}"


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


def flyable_rows(methods: list[tuple[str, str, dict]], out_dir: FsPath, cfg: TrackConfig | None = None) -> list:
    """Per paper case (case, scale f, kappa_max, [(label, status, metrics | None)]) for ``methods`` given as
    (label, registry name, parameters); writes ``tracking-<case>-flyable.png`` into ``out_dir``."""
    from scenarios import case_names, load_case

    cfg = cfg or TrackConfig()
    alt = dataclasses.replace(cfg, guidance=dataclasses.replace(cfg.guidance, feedforward=not cfg.guidance.feedforward))
    out = []
    for case in case_names():
        sc = load_case(case)
        f = flyable_factor(sc, cfg)
        scs = scaled_scenario(sc, f)
        runs, _, rows = _case_runs(scs, methods, cfg, alt)
        if runs:
            track_figure(scs, runs, out_dir / f"tracking-{case}-flyable.png",
                    f"{case} scaled ×{f:.2f} (κmax = {scs.kappa_max:.4f} 1/m)")
        out.append((case, f, scs.kappa_max, rows))
    return out


def flyable_md(flyable_rows, cfg: TrackConfig) -> list[str]:
    v = cfg.vehicle
    ff_now = "on" if cfg.guidance.feedforward else "off"
    ff_alt = "feed-forward off" if cfg.guidance.feedforward else "feed-forward on"
    lines = ["### The same cases at a curvature the vehicle can fly", "",
             f"Each paper case scaled up (every length × f) until κmax = {FLYABLE_SHARE:g} × K δmax / U = "
             f"{FLYABLE_SHARE * v.max_curvature:.4f} 1/m, re-planned by every method and tracked "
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


def main(argv=None) -> int:
    from methods import available

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="results/flyable")
    ap.add_argument("--methods", nargs="+", help="registry names (default: every available method)")
    ap.add_argument("--params", default="{}", help="JSON parameters for every method (default: none)")
    args = ap.parse_args(argv)
    out = FsPath(args.out)
    out.mkdir(parents=True, exist_ok=True)
    params = json.loads(args.params)
    methods = [(m, m, params) for m in (args.methods or available())]
    cfg = TrackConfig()
    text = "\n".join(flyable_md(flyable_rows(methods, out, cfg), cfg))
    (out / "flyable.md").write_text("# Paper cases at a curvature the vehicle can fly\n\nGenerated by "
                                    "`python -m benchmark.report.flyable`.\n\n" + text + "\n", encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
