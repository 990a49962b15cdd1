"""Run configuration: a TOML file whose keys mirror ``uuvbench run``'s flags.

Every key, its meaning and its default: ``benchmark/configs/base.toml`` (``DEFAULT_CONFIG`` is read from it);
a config file overrides any of them, the command line overrides the file. Families are checked against the
scenario Family registry, ``[metrics]`` against the metric registry, after the config's ``imports`` (plugin
modules that may register methods, metric groups or families) are imported.
"""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path as FsPath
from typing import Any

from benchmark.metrics import metric_settings
from benchmark.plugins import import_modules
from scenarios import ScenarioError
from scenarios.families import family_names, get_family

__all__ = ["DEFAULT_CONFIG", "ConfigError", "load_config", "merge", "normalise", "metric_settings_of"]


class ConfigError(ValueError):
    """A run configuration has an unknown key or a bad value."""


#: the defaults of every config (``benchmark/configs/base.toml``)
DEFAULT_CONFIG: dict[str, Any] = tomllib.loads((FsPath(__file__).resolve().parents[1] / "configs" / "base.toml")
                                               .read_text(encoding="utf-8"))

_TOP = set(DEFAULT_CONFIG)
_SUB = {k: set(v) for k, v in DEFAULT_CONFIG.items() if isinstance(v, dict) and k not in ("families", "metrics")}


def _imports(cfg: dict) -> None:
    """Import the config's plugin modules, so that what they register is known to the checks below."""
    for key in ("imports", "python_path"):
        v = cfg[key]
        if not (isinstance(v, list) and all(isinstance(x, str) for x in v)):
            raise ConfigError(f"{key} must be a list of strings, got {v!r}")
    try:
        import_modules(cfg["imports"], cfg["python_path"])
    except ImportError as e:
        raise ConfigError(f"imports: {type(e).__name__}: {e}") from None


def _metrics(cfg: dict) -> None:
    given = cfg["metrics"]
    if not isinstance(given, dict):
        raise ConfigError(f"[metrics] must be a table, got {given!r}")
    if given.get("corridor") is not None:  # (a normalised config holds the setting's default, None)
        raise ConfigError("the route corridor is set as [route] corridor, not in [metrics]")
    try:
        cfg["metrics"] = metric_settings(**given)
    except ValueError as e:
        raise ConfigError(f"[metrics]: {e}") from None


def _families(cfg: dict) -> None:
    """The families to run and the family lists of [tracking] and [paths], against the Family registry."""
    fams = cfg["families"]
    if not isinstance(fams, dict) or not fams:
        raise ConfigError("families must be a table of at least one family")
    for name, spec in fams.items():
        try:
            fam = get_family(name)
        except ScenarioError as e:
            raise ConfigError(str(e)) from None
        if not isinstance(spec, dict):
            raise ConfigError(f"[families.{name}] must be a table (n, params), got {spec!r}")
        bad = set(spec) - {"n", "params"}
        if bad:
            raise ConfigError(f"unknown key(s) {sorted(bad)} in [families.{name}]; allowed: n, params")
        if fam.random and not (isinstance(spec.get("n"), int) and spec["n"] >= 0):
            raise ConfigError(f"family {name!r} needs n = an integer >= 0, got {spec.get('n')!r}")
    known = family_names()
    for sec, key in (("tracking", "families"), ("tracking", "all_of"), ("paths", "all_of")):
        v = cfg[sec][key]
        if not (isinstance(v, list) and all(isinstance(x, str) for x in v)):
            raise ConfigError(f"{sec}.{key} must be a list of family names, got {v!r}")
        unknown = [x for x in v if x not in known]
        if unknown:
            raise ConfigError(f"{sec}.{key}: unknown scenario family(s) {unknown}; allowed: {known}")


def merge(base: dict, over: dict) -> dict:
    """Recursive merge: dicts merged key by key, everything else replaced (``families`` as a whole)."""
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
    _imports(cfg)
    _metrics(cfg)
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
    _families(cfg)
    for v in cfg["variants"]:
        if not isinstance(v, dict) or "method" not in v or set(v) - {"method", "params"}:
            raise ConfigError(f"a variant is {{method = NAME, params = {{...}}}}, got {v!r}")
    w = cfg["route"]["corridor"]
    if w != "auto" and (isinstance(w, bool) or not isinstance(w, (int, float)) or not (0.0 <= w < float("inf"))):
        raise ConfigError(f"route.corridor must be \"auto\" or a finite number >= 0 (m), got {w!r}")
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


def metric_settings_of(cfg: dict) -> dict:
    """The metric settings a worker grades with: ``[metrics]``, and the corridor of ``[route]`` (None for
    "auto")."""
    w = cfg["route"]["corridor"]
    return dict(cfg["metrics"], corridor=None if w == "auto" else float(w))
