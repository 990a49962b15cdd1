"""Run configuration: a TOML file whose keys mirror ``uuvbench run``'s flags, validated whole before any job.

Every key, its type, range, default and meaning: ``benchmark.harness.schema`` (``docs/config.md`` is generated
from it). A config file overrides any default, the command line overrides the file. ``normalise`` checks, in
order: the keys are known; every plain key's type and range; the ``python_path`` directories and the
``imports`` (imported here, so that the methods, metric groups and families they register are known to the
checks that follow); the keys that constrain each other (``jobs`` and the cores, ``min_repeats`` and
``repeats``, ``scheduler`` and ``backend``); the method names and variants against the method registry; the
families against the Family registry (each one's ``params`` by drawing its first scenario); ``[metrics]``
against the metric registry; ``[encounter]`` (``encounter_jobs.encounter_settings``); the run's size
(``schema.MAX_JOBS``; an encounter family's scenarios count once per sonar range). Each failure is a one-line
``ConfigError`` naming the key, its value and what is allowed.
"""

from __future__ import annotations

import copy
import dataclasses
import os
import re
import tomllib
from pathlib import Path as FsPath
from typing import Any

import methods
from benchmark.metrics import metric_settings
from benchmark.plugins import import_modules
from methods.base import ParameterError
from scenarios import ScenarioError
from scenarios.families import family_names, get_family

from .schema import (
    DEFAULT_CONFIG,
    MAX_FORCED_WORKERS,
    MAX_JOBS,
    SCHEMA,
    ConfigError,
    available_cores,
    check_like,
    key,
)

__all__ = ["DEFAULT_CONFIG", "ConfigError", "load_config", "read_config", "merge", "normalise", "import_plugins",
           "n_scenarios", "metric_settings_of"]

_TOP = {k.name.split(".")[0] for k in SCHEMA}
_SUB = {s: {k.name.split(".", 1)[1] for k in SCHEMA if k.name.startswith(s + ".")}
        for s in {k.name.split(".")[0] for k in SCHEMA if "." in k.name}}
_MODULE_NAME = re.compile(r"[A-Za-z_]\w*(\.[A-Za-z_]\w*)*")


def merge(base: dict, over: dict) -> dict:
    """Recursive merge: dicts merged key by key, everything else replaced (``families`` as a whole)."""
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict) and k != "families":
            out[k] = merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def _known_keys(cfg: Any) -> None:
    if not isinstance(cfg, dict):
        raise ConfigError(f"a config is a table of keys, got {type(cfg).__name__}")
    unknown = set(cfg) - _TOP
    if unknown:
        raise ConfigError(f"unknown config key(s) {sorted(unknown)}; allowed: {sorted(_TOP)}")
    for sec, keys in _SUB.items():
        if sec not in cfg:
            continue
        if not isinstance(cfg[sec], dict):
            raise ConfigError(f"{sec} = {cfg[sec]!r}: must be a table ([{sec}]) of the keys {sorted(keys)}")
        bad = set(cfg[sec]) - keys
        if bad:
            raise ConfigError(f"unknown key(s) {sorted(bad)} in [{sec}]; allowed: {sorted(keys)}")


def _get(cfg: dict, name: str) -> Any:
    d: Any = cfg
    for part in name.split("."):
        d = d[part]
    return d


def _set(cfg: dict, name: str, value: Any) -> None:
    *sections, last = name.split(".")
    d = cfg
    for part in sections:
        d = d[part]
    d[last] = value


def import_plugins(imports: Any, python_path: Any) -> None:
    """Check the ``python_path`` directories and the ``imports`` names, then import them (ConfigError)."""
    imports, python_path = key("imports").check(imports), key("python_path").check(python_path)
    for i, p in enumerate(python_path):
        if not os.path.isdir(p):
            raise ConfigError(f"python_path[{i}] = {p!r}: must be an existing directory")
    for i, m in enumerate(imports):
        if not _MODULE_NAME.fullmatch(m):
            raise ConfigError(f"imports[{i}] (--import) = {m!r}: must be a module name such as pkg.module")
    try:
        import_modules(imports, python_path)
    except ImportError as e:
        raise ConfigError(f"imports (--import): {type(e).__name__}: {e}") from None


def _cross(cfg: dict) -> None:
    """The keys that constrain each other."""
    cores = available_cores()
    if cfg["jobs"] > cores and not cfg["force_jobs"]:
        raise key("jobs").fail(cfg["jobs"], f"at most {cores} (the cores available to this run) unless force_jobs "
                                            f"= true (--force-jobs), which allows up to {MAX_FORCED_WORKERS}")
    if cfg["jobs"] > MAX_FORCED_WORKERS:
        raise key("jobs").fail(cfg["jobs"], f"at most {MAX_FORCED_WORKERS}, even with force_jobs")
    t = cfg["timing"]
    if t["min_repeats"] > t["repeats"]:
        raise key("timing.min_repeats").fail(t["min_repeats"], f"must be <= timing.repeats ({t['repeats']})")
    if cfg["scheduler"] and cfg["backend"] != "dask":
        raise key("scheduler").fail(cfg["scheduler"], f"is read by backend = 'dask' only, but backend is "
                                                      f"{cfg['backend']!r}")


def _methods(cfg: dict) -> None:
    names = cfg["methods"]
    if not names and not cfg["variants"]:
        raise key("methods").fail(names, 'must name at least one method (or "*" for all), unless variants do')
    known = methods.available()
    unknown = [m for m in names if m != "*" and m not in known]
    if unknown:
        raise key("methods").fail(unknown, f'unknown method name(s); available: {known} (or "*" for all)')
    variants = cfg["variants"]
    if not isinstance(variants, list):
        raise key("variants").fail(variants, "must be a list of [[variants]] tables")
    for i, v in enumerate(variants):
        where = f"variants[{i}]"
        if not isinstance(v, dict) or "method" not in v or set(v) - {"method", "params"}:
            raise ConfigError(f"{where} = {v!r}: a variant is {{method = NAME, params = {{...}}}}")
        name, params = v["method"], v.get("params", {})
        if name not in known:
            raise ConfigError(f"{where}.method = {name!r}: unknown method name; available: {known}")
        if not isinstance(params, dict):
            raise ConfigError(f"{where}.params = {params!r}: must be a table of the method's parameters")
        try:
            cls = methods.get_method_class(name)
        except Exception:  # noqa: BLE001 - its module does not import: its jobs become error rows (resolve_methods)
            continue
        try:
            cls(**params)
        except (ParameterError, TypeError, ValueError) as e:
            raise ConfigError(f"{where}.params = {params!r}: {e}") from None


def _subsets(cfg: dict) -> None:
    """``[[subsets]]``: each table names known methods (registry names or variant labels) and optionally the
    families (of this run) they are limited to and a first-N cap; a method may be in one subset at most."""
    subsets = cfg["subsets"]
    known = set(methods.available())
    seen: dict[str, int] = {}
    for i, sub in enumerate(subsets):
        where = f"subsets[{i}]"
        if not isinstance(sub, dict) or "methods" not in sub or set(sub) - {"methods", "families", "first"}:
            raise ConfigError(f"{where} = {sub!r}: a subset is {{methods = [...], families = [...], first = N}} "
                              "(families and first optional)")
        names = sub["methods"]
        if not (isinstance(names, list) and names and all(isinstance(n, str) for n in names)):
            raise ConfigError(f"{where}.methods = {names!r}: must be a non-empty list of method names or labels")
        for n in names:
            if n.split("[", 1)[0] not in known:
                raise ConfigError(f"{where}.methods: {n!r} is not a registered method; available: {sorted(known)}")
            if n in seen:
                raise ConfigError(f"{where}.methods: {n!r} is already in subsets[{seen[n]}]")
            seen[n] = i
        fams = sub.get("families")
        if fams is not None:
            if not (isinstance(fams, list) and all(isinstance(f, str) for f in fams)):
                raise ConfigError(f"{where}.families = {fams!r}: must be a list of family names")
            unknown = [f for f in fams if f not in cfg["families"]]
            if unknown:
                raise ConfigError(f"{where}.families: {unknown} are not families of this run; its families: "
                                  f"{list(cfg['families'])}")
        first = sub.get("first")
        if first is not None and (isinstance(first, bool) or not isinstance(first, int) or first < 0):
            raise ConfigError(f"{where}.first = {first!r}: must be an integer >= 0")


def subset_of(cfg: dict, name: str, label: str) -> dict | None:
    """The ``[[subsets]]`` table that limits the method ``name`` (label ``label``), None when none does."""
    for sub in cfg.get("subsets", []):
        if label in sub["methods"] or name in sub["methods"]:
            return sub
    return None


def _family(name: str, spec: Any, seed: int) -> dict:
    """The checked ``[families.NAME]`` table, ``n`` filled in for a random family."""
    try:
        fam = get_family(name)
    except ScenarioError as e:
        raise ConfigError(f"families.{name}: {e}") from None
    if not isinstance(spec, dict):
        raise ConfigError(f"families.{name} = {spec!r}: must be a table with the keys n, params")
    bad = set(spec) - {"n", "params"}
    if bad:
        raise ConfigError(f"unknown key(s) {sorted(bad)} in [families.{name}]; allowed: n, params")
    nkey = dataclasses.replace(key("families.NAME.n"), name=f"families.{name}.n")
    out: dict[str, Any] = {}
    if fam.random:
        out["n"] = fam.default_n if spec.get("n") is None else nkey.check(spec["n"])
    elif spec.get("n") is not None:
        out["n"] = dataclasses.replace(nkey, high=fam.size).check(spec["n"])
    if "params" in spec:
        params = spec["params"]
        if not isinstance(params, dict):
            raise ConfigError(f"families.{name}.params = {params!r}: must be a table of generator overrides")
        try:
            fam.params(params)
        except ScenarioError as e:
            raise ConfigError(f"families.{name}.params: {e}") from None
        if params and out.get("n", 1) > 0:
            try:
                fam.make(seed, 0, **params)
            except Exception as e:  # noqa: BLE001 - any failure of the generator with these values
                raise ConfigError(f"families.{name}.params = {params!r}: the family cannot draw its first scenario "
                                  f"with them ({type(e).__name__}: {e})") from None
        out["params"] = params
    return out


def _families(cfg: dict) -> None:
    fams = cfg["families"]
    if not isinstance(fams, dict) or not fams:
        raise key("families").fail(fams, "must be a table of at least one [families.NAME] table")
    cfg["families"] = {name: _family(name, spec, cfg["seed"]) for name, spec in fams.items()}
    known = family_names()
    for name in ("tracking.families", "tracking.all_of", "paths.all_of"):
        unknown = [x for x in _get(cfg, name) if x not in known]
        if unknown:
            raise key(name).fail(unknown, f"unknown scenario family(s); allowed: {known}")


def _metrics(cfg: dict) -> None:
    given, defaults = cfg["metrics"], metric_settings()
    if given.get("corridor") is not None:  # (a normalised config holds the setting's default, None)
        raise ConfigError("metrics.corridor: the route corridor is set as [route] corridor, not in [metrics]")
    unknown = set(given) - set(defaults)
    if unknown:
        raise ConfigError(f"unknown metric setting(s) {sorted(unknown)} in [metrics]; allowed: {sorted(defaults)}")
    out = dict(defaults)
    for name, v in given.items():
        try:
            out[name] = key(f"metrics.{name}").check(v)
        except KeyError:
            out[name] = check_like(f"metrics.{name}", defaults[name], v)
    cfg["metrics"] = out


def _encounter(cfg: dict) -> None:
    """The ``[encounter]`` section (issue 16), checked and completed by ``encounter_jobs.encounter_settings``."""
    from .encounter_jobs import encounter_settings

    try:
        cfg["encounter"] = encounter_settings(cfg["encounter"])
    except ValueError as e:
        raise ConfigError(f"[encounter]: {e}") from None


def n_scenarios(cfg: dict, family: str) -> int:
    """Scenarios a normalised config takes of ``family``: ``n`` of a random one, all of a fixed one or its first
    ``n``."""
    size, n = get_family(family).size, cfg["families"][family].get("n")
    return int(n) if size is None else (size if n is None else min(int(n), size))


def _size(cfg: dict) -> None:
    names: set[str] = set()
    for m in cfg["methods"]:
        names |= set(methods.available()) if m == "*" else {m}
    n_methods = len(names) + len(cfg["variants"])
    n_ranges = len(cfg["encounter"]["ranges"])  # an encounter family's job is flown once per range (issue 16)
    n_sc = sum(n_scenarios(cfg, f) * (n_ranges if get_family(f).kind == "encounter" else 1) for f in cfg["families"])
    total = n_methods * n_sc * cfg["replicates"]
    if total > MAX_JOBS:
        raise ConfigError(f"the config makes {total:,} jobs ({n_methods} methods x {n_sc:,} scenarios x "
                          f"{cfg['replicates']} replicates); at most {MAX_JOBS:,} per run: split it into runs")


def normalise(cfg: dict) -> dict:
    """Check every key and value (ConfigError, one line); returns the config with defaults filled in."""
    _known_keys(cfg)
    cfg = merge(DEFAULT_CONFIG, cfg)
    if isinstance(cfg["methods"], str):
        cfg["methods"] = [cfg["methods"]]
    for k in SCHEMA:
        _set(cfg, k.name, k.check(_get(cfg, k.name)))
    import_plugins(cfg["imports"], cfg["python_path"])
    _cross(cfg)
    _methods(cfg)
    _families(cfg)
    _subsets(cfg)
    _metrics(cfg)
    _encounter(cfg)
    _size(cfg)
    return cfg


def read_config(path: str | FsPath) -> dict:
    """The raw table of a TOML file (ConfigError when it is missing or not TOML)."""
    try:
        return tomllib.loads(FsPath(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"config file {str(path)!r} not found") from None
    except (OSError, UnicodeDecodeError) as e:
        raise ConfigError(f"config file {str(path)!r} cannot be read: {e}") from None
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"config file {str(path)!r} is not valid TOML: {e}") from None


def load_config(path: str | FsPath | None = None) -> dict:
    """The normalised config of a TOML file (defaults when ``path`` is None)."""
    return normalise({} if path is None else read_config(path))


def metric_settings_of(cfg: dict) -> dict:
    """The metric settings a worker grades with: ``[metrics]``, and the corridor of ``[route]`` (None for
    "auto")."""
    w = cfg["route"]["corridor"]
    return dict(cfg["metrics"], corridor=None if w == "auto" else float(w))
