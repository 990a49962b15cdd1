"""Run configuration: a TOML file whose keys mirror ``uuvbench run``'s flags.

    seed = 20261212            # base seed of every random family
    methods = ["*"]            # registry names; "*" = every name in methods.available()
    jobs = 2                   # -j: worker processes
    backend = "loky"           # "loky" | "dask" | "serial" (in-process, for debugging)
    scheduler = ""             # dask scheduler address; "" = a local cluster of `jobs` workers
    time_limit = 30.0          # s per plan call (and for the metrics of one path)
    replicates = 1             # independent repetitions of every job (column `replicate`)
    imports = []               # extra modules to import (they may register methods; test-only methods)
    python_path = []           # directories put on sys.path in the parent and in every worker
    track = false              # call benchmark.tracking.track_metrics on the tracking subset
    chunk = 0                  # jobs per dispatched task; 0 = automatic

    [timing]   warmup = 1, repeats = 5, min_repeats = 1, budget = 0.05 (s), grace = 5.0 (s)
    [metrics]  step = 0.25 (m), kappa_rtol = 1e-6, clearance_tol = 1e-6 (m)
    [families.<name>]  n = ... (random families), params = { ... } (generator overrides)
    [[variants]]  method = "g2cbs", params = { d_policy = "max-fit" }   # extra parametrisations
    [tracking] first = 5, families = [...]   # paper cases + the first K scenarios of each random family
    [paths]    first = 6, max_points = 1000   # rows that keep a sampled path (for the figures)
"""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path as FsPath
from typing import Any

from scenarios import ScenarioError
from scenarios.families import get_family

__all__ = ["DEFAULT_CONFIG", "ConfigError", "load_config", "merge", "normalise"]


class ConfigError(ValueError):
    """A run configuration has an unknown key or a bad value."""


DEFAULT_CONFIG: dict[str, Any] = {
    "seed": 20261212,
    "methods": ["*"],
    "variants": [],
    "jobs": 2,
    "backend": "loky",
    "scheduler": "",
    "time_limit": 30.0,
    "replicates": 1,
    "imports": [],
    "python_path": [],
    "track": False,
    "chunk": 0,
    "timing": {"warmup": 1, "repeats": 5, "min_repeats": 1, "budget": 0.05, "grace": 5.0},
    "metrics": {"step": 0.25, "kappa_rtol": 1e-6, "clearance_tol": 1e-6},
    "families": {"paper": {}, "degenerate": {}, "single": {"n": 20}},
    "tracking": {"first": 5, "families": ["paper", "single", "lawnmower", "multi", "degenerate"]},
    "paths": {"first": 6, "max_points": 1000},
}

_TOP = set(DEFAULT_CONFIG)
_SUB = {k: set(v) for k, v in DEFAULT_CONFIG.items() if isinstance(v, dict) and k != "families"}


def merge(base: dict, over: dict) -> dict:
    """Recursive merge: dicts merged key by key, everything else replaced."""
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict) and k != "families":
            out[k] = merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def normalise(cfg: dict) -> dict:
    """Check keys and values; returns the config with defaults filled in."""
    unknown = set(cfg) - _TOP
    if unknown:
        raise ConfigError(f"unknown config key(s) {sorted(unknown)}; allowed: {sorted(_TOP)}")
    cfg = merge(DEFAULT_CONFIG, cfg)
    for sec, keys in _SUB.items():
        bad = set(cfg[sec]) - keys
        if bad:
            raise ConfigError(f"unknown key(s) {sorted(bad)} in [{sec}]; allowed: {sorted(keys)}")
    if cfg["backend"] not in ("loky", "dask", "serial"):
        raise ConfigError(f"backend must be 'loky', 'dask' or 'serial', got {cfg['backend']!r}")
    if not isinstance(cfg["jobs"], int) or cfg["jobs"] < 1:
        raise ConfigError(f"jobs must be an integer >= 1, got {cfg['jobs']!r}")
    if not isinstance(cfg["seed"], int) or cfg["seed"] < 0:
        raise ConfigError(f"seed must be an integer >= 0, got {cfg['seed']!r}")
    if not isinstance(cfg["replicates"], int) or cfg["replicates"] < 1:
        raise ConfigError(f"replicates must be an integer >= 1, got {cfg['replicates']!r}")
    if isinstance(cfg["methods"], str):
        cfg["methods"] = [cfg["methods"]]
    fams = cfg["families"]
    if not isinstance(fams, dict) or not fams:
        raise ConfigError("families must be a table of at least one family")
    for name, spec in fams.items():
        try:
            fam = get_family(name)
        except ScenarioError as e:
            raise ConfigError(str(e)) from None
        bad = set(spec) - {"n", "params"}
        if bad:
            raise ConfigError(f"unknown key(s) {sorted(bad)} in [families.{name}]; allowed: n, params")
        if fam.random and not (isinstance(spec.get("n"), int) and spec["n"] >= 0):
            raise ConfigError(f"family {name!r} needs n = an integer >= 0, got {spec.get('n')!r}")
    for v in cfg["variants"]:
        if not isinstance(v, dict) or "method" not in v or set(v) - {"method", "params"}:
            raise ConfigError(f"a variant is {{method = NAME, params = {{...}}}}, got {v!r}")
    tl = cfg["time_limit"]
    if tl is not None and not (isinstance(tl, (int, float)) and tl > 0):
        raise ConfigError(f"time_limit must be a number > 0 (s), got {tl!r}")
    return cfg


def load_config(path: str | FsPath | None = None) -> dict:
    """The normalised config of a TOML file (defaults when ``path`` is None)."""
    if path is None:
        return normalise({})
    try:
        data = tomllib.loads(FsPath(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"config file {str(path)!r} not found") from None
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"config file {str(path)!r} is not valid TOML: {e}") from None
    return normalise(data)
