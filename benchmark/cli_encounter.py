"""``uuvbench encounter NAME --method M --range D [--plot FILE]``: one sonar encounter (issue 16), printed and drawn.

NAME is a scenario of a registered family: a paper case (``paper-I`` ... ``paper-V``: the case scaled to the
vehicle, as the run's encounter families fly it; the scaled name ``paper-I-x9.49`` works too), or a random
family's scenario by its name (``encounter-00003``) or as ``FAMILY:INDEX``, drawn under ``--seed`` (default:
the run configs' seed, so the scenario is the one of a default run's row). The encounter settings are the run
defaults (the ``[encounter]`` section's defaults) or those of ``--config``, with the flags on top.
"""

from __future__ import annotations

import argparse
import json
import math
import re
from typing import Any

__all__ = ["add_parser", "resolve_scenario", "run_verb"]


def add_parser(sub) -> argparse.ArgumentParser:
    """Add the ``encounter`` verb to ``uuvbench``'s subparsers."""
    e = sub.add_parser("encounter", help="fly one sonar encounter: print its numbers, optionally draw it")
    e.add_argument("name", help="paper case (paper-I: scaled to the vehicle), scenario name or FAMILY:INDEX")
    e.add_argument("--method", default="g2cbs", help="registry name (default g2cbs)")
    e.add_argument("--params", default="{}", help="method parameters as JSON, e.g. '{\"d_policy\": \"max-fit\"}'")
    e.add_argument("--range", type=float, dest="sonar_range", help="sonar range D (m; default 60)")
    e.add_argument("--half-angle", type=float, dest="sonar_half_angle_deg", help="sonar half-angle (deg)")
    e.add_argument("--latency", type=float, help="planning latency (s)")
    e.add_argument("--sigma", type=float, help="measurement noise (m)")
    e.add_argument("--noise-seed", type=int, dest="noise_seed", help="seed of the measurement noise")
    e.add_argument("--seed", type=int, help="base seed of a random family (default: the config's)")
    e.add_argument("--config", help="run config whose [encounter] section and seed to use")
    e.add_argument("--plot", help="image file of the encounter (route, sonar sector, paths, track, obstacle)")
    return e


def resolve_scenario(name: str, seed: int):
    """The Scenario NAME names (see the module doc); ``ScenarioError`` saying what is allowed otherwise."""
    from scenarios import ScenarioError
    from scenarios.families import family_names, get_family, make_scenario

    for f in family_names():  # a fixed encounter family's scenario, by its case or its own name
        fam = get_family(f)
        if fam.kind == "encounter" and not fam.random:
            for i in range(fam.size):
                sc = fam.make(seed, i)
                if name in (sc.name, sc.meta.get("case")):
                    return sc
    m = re.fullmatch(r"(.+):(\d+)", name) or re.fullmatch(r"(.+)-(\d+)", name)
    if m and m.group(1) in family_names():
        return make_scenario(m.group(1), seed, int(m.group(2)))
    raise ScenarioError(f"no scenario {name!r}: give a paper case (paper-I ... paper-V), a scenario name such as "
                        f"encounter-00003, or FAMILY:INDEX with FAMILY one of {family_names()}")


def _yes(v: Any) -> str:
    return "yes" if bool(v) else "no"


def summary_lines(row: dict[str, Any]) -> list[str]:
    """The main numbers of an encounter row, in words."""
    lines = [f"uuvbench: encounter of {row['scenario']} by {row['method']}, D = {row['sonar_range']:g} m, "
             f"±{row['sonar_half_angle_deg']:g}°, latency {row['latency']:g} s: {row['status']}"
             + (f" ({row['message']})" if row["status"] != "ok" and row["message"] else "")]
    if row["status"] != "ok":
        return lines
    seen = (f"yes, at {row['detect_range']:.1f} m (t = {row['detect_time']:.1f} s)" if row["detected"] else "no")
    lines += [f"  detected: {seen}; plans {row['n_plans']} (first: {row['first_plan_status'] or '-'}), switches "
              f"{row['n_replans']}; flown before detection: {row['initial_source']}",
              f"  success: {_yes(row['success'])} (least clearance to the obstacle "
              f"{row['min_clearance_obstacle']:.2f} m); "
              f"clear of the safety circle: {_yes(row['success_safety'])} ({row['min_clearance_safety']:.2f} m); "
              f"finished: {_yes(row['finished'])}",
              f"  extra distance {row['extra_distance']:.1f} m, max cross-track {row['max_cte']:.3f} m, RMS "
              f"{row['rms_cte']:.4f} m, rudder saturated {100 * row['rudder_saturation']:.1f} % of samples, mission "
              f"time {row['mission_time']:.1f} s"]
    if row["message"]:
        lines.append(f"  first failed plan: {row['message'][:200]}")
    return lines


def run_verb(args: argparse.Namespace) -> int:
    """Fly the encounter of ``args``; prints its numbers and draws it to ``args.plot``. Exit 0 when it was
    simulated (whatever its outcome)."""
    from benchmark.harness.config import ConfigError, load_config
    from benchmark.harness.encounter_jobs import encounter_params
    from benchmark.sim.encounter import simulate_encounter
    from methods import get_method

    cfg = load_config(args.config)
    settings = dict(cfg["encounter"])
    for k in ("sonar_half_angle_deg", "latency", "sigma", "noise_seed"):
        if getattr(args, k) is not None:
            settings[k] = getattr(args, k)
    D = args.sonar_range if args.sonar_range is not None else 60.0
    if not (math.isfinite(D) and D > 0):
        raise ConfigError(f"--range must be a finite number > 0 (m), got {D!r}")
    try:
        params = json.loads(args.params)
    except json.JSONDecodeError as e:
        raise ConfigError(f"--params must be a JSON object, got {args.params!r}: {e}") from None
    if not isinstance(params, dict):
        raise ConfigError(f"--params must be a JSON object, got {args.params!r}")
    sc = resolve_scenario(args.name, cfg["seed"] if args.seed is None else args.seed)
    try:
        method = get_method(args.method, **params)
    except KeyError as e:  # the registry's "no method named ..., available: ..."
        raise ConfigError(f"--method: {e.args[0]}") from None
    res = simulate_encounter(method, sc, encounter_params(settings, D))
    for line in summary_lines(res.row):
        print(line)
    if args.plot:
        from benchmark.sim.encounter_plot import plot_encounter

        plot_encounter(res, args.plot)
        print(f"uuvbench: drawn to {args.plot}")
    return 0
