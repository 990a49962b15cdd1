"""The run config's schema: every key with its type, allowed range, default and meaning, in one table.

``SCHEMA`` lists the plain keys (``timing.repeats`` is key ``repeats`` of the TOML table ``[timing]``);
``families`` and ``metrics`` are tables whose keys come from the scenario Family registry and the metric
registry (their entries are checked against ``FAMILY_KEYS`` and ``METRIC_KEYS``). ``DEFAULT_CONFIG`` is built
from the table; ``docs/config.md``'s reference is generated from it::

    python -m benchmark.harness.schema [--doc docs/config.md] [--check]

A value is refused with a one-line ``ConfigError`` naming the key (and its ``uuvbench run`` flag), the value
and what is allowed. Checks that need the registries or span several keys are in ``benchmark.harness.config``.
"""

from __future__ import annotations

import argparse
import copy
import math
import numbers
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path as FsPath
from typing import Any

__all__ = ["ConfigError", "Key", "SCHEMA", "FAMILY_KEYS", "METRIC_KEYS", "DEFAULT_CONFIG", "MAX_JOBS",
           "MAX_FORCED_WORKERS", "available_cores", "key", "check_like", "config_markdown", "main"]


class ConfigError(ValueError):
    """A run configuration has an unknown key or a bad value (the message names the key and what is allowed)."""


#: the most jobs one run may make (rows of one table); split larger studies into several runs
MAX_JOBS = 1_000_000
#: the most worker processes a run may start with ``force_jobs`` (without it: the available cores)
MAX_FORCED_WORKERS = 256
#: the most scenarios a run takes of one family
MAX_N = 1_000_000


def available_cores() -> int:
    """The CPU cores this process may run on (its affinity mask where the platform has one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # pragma: no cover - platforms without affinity masks
        return max(1, os.cpu_count() or 1)


def _fmt(x: float) -> str:
    """A bound in words: integers exactly (with thousands separators), other numbers in %g."""
    return f"{int(x):,}" if float(x).is_integer() else f"{x:g}"


def _short_repr(v: Any) -> str:
    r = repr(v)
    return r if len(r) <= 80 else r[:77] + "..."


@dataclass(frozen=True)
class Key:
    """One config key. kind: ``int`` | ``number`` (int or float, finite) | ``bool`` | ``str`` | ``strings``
    (a list of strings) | ``families`` (a list of registered family names) | ``table`` | ``tables`` (a list
    of tables); [low, high] the allowed
    range of a number (``low_open``: low itself excluded); choices: the allowed strings (``aliases`` map old
    names onto them; for a number: the words it may be instead, e.g. "auto"); none_ok: None allowed (from
    Python only: TOML has no null); flag: the ``uuvbench run`` option that sets it; unit: of a number."""

    name: str
    kind: str
    default: Any
    doc: str
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    choices: tuple[str, ...] = ()
    aliases: dict[str, str] = field(default_factory=dict)
    none_ok: bool = False
    flag: str = ""
    unit: str = ""

    @property
    def label(self) -> str:
        """The key as error messages name it: ``jobs (-j/--jobs)``."""
        return f"{self.name} ({self.flag})" if self.flag else self.name

    def fail(self, value: Any, why: str) -> ConfigError:
        return ConfigError(f"{self.label} = {_short_repr(value)}: {why}")

    def allowed(self) -> str:
        """What the key accepts, in words."""
        unit = f" {self.unit}" if self.unit else ""
        if self.kind in ("int", "number"):
            what = "an integer" if self.kind == "int" else "a finite number"
            lo = "" if self.low is None else f"{'(' if self.low_open else '['}{_fmt(self.low)}"
            hi = "" if self.high is None else f"{_fmt(self.high)}]"
            rng = f" in {lo}, {hi}{unit}" if lo and hi else (f" >= {_fmt(self.low)}{unit}" if lo else "")
            words = "".join(f" or {c!r}" for c in self.choices)
            return what + rng + words + (" (or None from Python: no limit)" if self.none_ok else "")
        if self.kind == "str" and self.choices:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        return {"bool": "true or false", "str": "a string", "strings": "a list of strings",
                "families": "a list of registered scenario family names", "table": "a table",
                "tables": "a list of tables"}[self.kind]

    def check(self, value: Any) -> Any:
        """The value as the run uses it (an int, a float, ...), or ConfigError saying what is allowed."""
        if value is None and self.none_ok:
            return None
        k = self.kind
        if k in ("int", "number"):
            if isinstance(value, str) and value in self.choices:
                return value
            return self._number(value)
        if k == "bool":
            if not isinstance(value, bool):
                raise self.fail(value, f"must be {self.allowed()}")
            return value
        if k == "str":
            if not isinstance(value, str):
                raise self.fail(value, f"must be {self.allowed()}")
            value = self.aliases.get(value, value)
            if self.choices and value not in self.choices:
                raise self.fail(value, f"must be {self.allowed()}")
            return value
        if k in ("strings", "families"):
            if not (isinstance(value, list) and all(isinstance(x, str) for x in value)):
                raise self.fail(value, f"must be {self.allowed()}")
            return list(value)
        if k == "tables":
            if not (isinstance(value, list) and all(isinstance(x, dict) for x in value)):
                raise self.fail(value, f"must be {self.allowed()}")
            return list(value)
        if not isinstance(value, dict):
            raise self.fail(value, "must be a table")
        return value

    def _number(self, value: Any) -> int | float:
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise self.fail(value, f"must be {self.allowed()}")
        if self.kind == "int" and not isinstance(value, numbers.Integral):
            raise self.fail(value, f"must be {self.allowed()} (not a float)")
        v = int(value) if self.kind == "int" else float(value)
        if not math.isfinite(v):
            raise self.fail(value, f"must be {self.allowed()}")
        if self.low is not None and (v < self.low or (self.low_open and v == self.low)):
            raise self.fail(value, f"must be {self.allowed()}")
        if self.high is not None and v > self.high:
            raise self.fail(value, f"must be {self.allowed()}")
        return v


_TRACKED = ["paper", "single", "lawnmower", "multi", "degenerate"]

#: every plain key of a run config, in the order the reference lists them
SCHEMA: tuple[Key, ...] = (
    Key("seed", "int", 20261212, "base seed of every random family", low=0, high=2**63 - 1, flag="--seed"),
    Key("methods", "strings", ["*"], 'registry names (a single name is taken as a list); "*" = every registered '
        "method; an unknown name stops the run before any job", flag="--methods"),
    Key("variants", "tables", [], "extra parametrisations: `[[variants]]` tables `method = NAME`, `params = {...}`, "
        "each parameter checked against the method's declaration"),
    Key("subsets", "tables", [], "run some methods on part of the families only (a run's budget, not the method's "
        "scope): `[[subsets]]` tables `methods = [NAME or LABEL, ...]`, `families = [...]` (the only families they "
        "run on; default: all of the run's), `first = N` (at most the first N scenarios of each family; default: "
        "all). A method in no subset runs on everything; the summary says which ran on what"),
    Key("jobs", "int", 2, "worker processes; at most the cores available to the run (fewer than 2 on a smaller "
        f"machine by default) unless `force_jobs`; never more than {MAX_FORCED_WORKERS}", low=1,
        flag="-j/--jobs"),
    Key("force_jobs", "bool", False, "allow `jobs` above the available cores (e.g. for a dask cluster elsewhere)",
        flag="--force-jobs"),
    Key("backend", "str", "process", "`process`: the harness's own worker processes (crash isolation, hard time "
        "limits); `dask`: a dask cluster; `serial`: in this process, for debugging (a method that ends the process "
        "ends the run). `loky`, the former name of `process`, is accepted", choices=("process", "dask", "serial"),
        aliases={"loky": "process"}, flag="--backend"),
    Key("scheduler", "str", "", "dask scheduler address (`backend = \"dask\"` only); \"\" = a local cluster of "
        "`jobs` workers", flag="--scheduler"),
    Key("worker_memory", "number", 4.0, "memory limit of each worker of a local dask cluster (`backend = \"dask\"`, "
        "no `scheduler`): dask pauses a worker near it and restarts one beyond it (its chunk becomes error rows); a "
        "cluster given by `scheduler` keeps its own limits", low=0.25, high=4096.0, unit="GiB"),
    Key("time_limit", "number", 30.0, "s per call (setup, each plan call, the metrics of one path); on the process "
        "backend a call still running `timing.grace` s later has its worker killed", low=0.0, low_open=True,
        high=86400.0, none_ok=True, unit="s", flag="--time-limit"),
    Key("replicates", "int", 1, "independent repetitions of every job (column `replicate`)", low=1, high=1000),
    Key("imports", "strings", [], "plugin modules imported before the config is checked (they may register "
        "methods, metric groups, families) and in every worker", flag="--import"),
    Key("python_path", "strings", [], "existing directories put on sys.path before `imports`, in every worker too"),
    Key("track", "bool", False, "tracking metrics (benchmark.sim.tracking) on the tracking subset",
        flag="--track/--no-track"),
    Key("chunk", "int", 0, "jobs sent to a worker at a time; 0 = automatic (at most 25)", low=0, high=10_000),
    Key("timing.warmup", "int", 1, "untimed plan calls on a method's first job in a worker (later jobs: while its "
        "calls are faster than `budget`)", low=0, high=100),
    Key("timing.repeats", "int", 5, "at most this many timed plan calls per job", low=1, high=1000),
    Key("timing.min_repeats", "int", 1, "at least this many timed calls (at most `repeats`)", low=1, high=1000),
    Key("timing.budget", "number", 0.05, "no further timed call once the timed calls add up to this", low=0.0,
        high=3600.0, unit="s"),
    Key("timing.grace", "number", 5.0, "extra time a call held in native code gets past `time_limit` before its "
        "worker is killed (process backend)", low=0.0, low_open=True, high=3600.0, unit="s"),
    Key("tracking.first", "int", 5, "the first this many scenarios of each family of `tracking.families` are "
        "tracked ...", low=0, high=MAX_N),
    Key("tracking.all_of", "families", ["paper"], "... and every scenario of these"),
    Key("tracking.families", "families", _TRACKED, "the families tracking applies to"),
    Key("paths.first", "int", 6, "rows keeping a sampled path (figures): the first this many of each family ...",
        low=0, high=MAX_N),
    Key("paths.all_of", "families", ["paper"], "... and every scenario of these"),
    Key("paths.max_points", "int", 1000, "samples of a kept path", low=2, high=100_000),
    Key("route.corridor", "number", "auto", "the route-fidelity corridor half-width w a checked waypoint may be "
        "missed by beyond the G2CBS corner cut (docs/verdicts.md); \"auto\" = the scenario's largest safety radius "
        "(1/kappa_max without obstacles)", low=0.0, high=1e6, choices=("auto",), unit="m"),
    Key("families", "table", {"paper": {}, "degenerate": {}, "single": {"n": 20}}, "`[families.NAME]` tables: the "
        "scenario families to run (replaced as a whole by a config that gives it); keys below"),
    Key("metrics", "table", {}, "`[metrics]`: settings of the registered metric groups; keys below"),
    Key("encounter", "table", {}, "`[encounter]`: how the families of kind `encounter` are flown through the sonar "
        "encounter (issue 16): `ranges` (m), `methods`, the sonar, latency and replanning settings, `track`; every "
        "key with its default and meaning in docs/encounter.md (`benchmark.harness.encounter_jobs.ENCOUNTER_KEYS`), "
        "checked there"),
)

#: the keys of a ``[families.NAME]`` table
FAMILY_KEYS: tuple[Key, ...] = (
    Key("families.NAME.n", "int", None, "scenarios of a random family (default: the family's `default_n`); of a "
        "fixed family, its first n (default: all)", low=0, high=MAX_N, flag="-n"),
    Key("families.NAME.params", "table", {}, "generator overrides by name (a random family's parameters, see "
        "`uuvbench list`); checked by drawing the family's first scenario with them"),
)

#: ranges of the shipped metric settings (their defaults are the metric registry's); a setting registered by
#: a plugin group must have the type of its default and, if a number, be finite
METRIC_KEYS: tuple[Key, ...] = (
    Key("metrics.step", "number", 0.25, "largest arc-length spacing of the sampled metrics (route deviation, "
        "fold test)", low=0.0, low_open=True, high=10.0, unit="m"),
    Key("metrics.kappa_rtol", "number", 1e-6, "relative tolerance of the curvature check: max kappa > kappa_max "
        "(1 + kappa_rtol) is a violation", low=0.0, high=0.5),
    Key("metrics.clearance_tol", "number", 1e-6, "clearance tolerance of the collision and safety checks",
        low=0.0, high=1.0, unit="m"),
    Key("metrics.departure_step", "number", 0.05, "route sampling of the route departure length (m of route "
        "farther than the corridor from the path)", low=0.0, low_open=True, high=10.0, unit="m"),
)

_BY_NAME = {k.name: k for k in (*SCHEMA, *FAMILY_KEYS, *METRIC_KEYS)}


def key(name: str) -> Key:
    """The schema row of ``name`` (``timing.repeats``, ``metrics.step``, ``families.NAME.n``)."""
    return _BY_NAME[name]


def check_like(name: str, default: Any, value: Any) -> Any:
    """A setting without a schema row (a plugin's metric setting): the type of its default, numbers finite."""
    if isinstance(default, bool):
        kind = "bool"
    elif isinstance(default, numbers.Integral):
        kind = "int"
    elif isinstance(default, numbers.Real) or default is None:
        kind = "number"
    elif isinstance(default, str):
        kind = "str"
    else:
        return value
    return Key(name, kind, default, "", none_ok=default is None).check(value)


def _nested(keys: tuple[Key, ...]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k in keys:
        *sections, last = k.name.split(".")
        d = out
        for s in sections:
            d = d.setdefault(s, {})
        d[last] = copy.deepcopy(k.default)
    return out


#: the defaults of every config (a config file overrides any key, the command line overrides the file)
DEFAULT_CONFIG: dict[str, Any] = _nested(SCHEMA)
DEFAULT_CONFIG["jobs"] = min(DEFAULT_CONFIG["jobs"], available_cores())

# -- the reference in docs/config.md -------------------------------------------------------------------------
BEGIN = "<!-- config-keys:begin: generated by `python -m benchmark.harness.schema`; do not edit -->"
END = "<!-- config-keys:end -->"


def _toml(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_toml(x)}" for k, x in v.items()) + "}" if v else "{}"
    return "-" if v is None else f"{v:g}" if isinstance(v, float) else str(v)


def config_markdown() -> str:
    """The Markdown reference of every key (the plain ones, a family's, the shipped metric settings)."""
    lines = ["| key | flag | allowed | default | meaning |", "|---|---|---|---|---|"]
    for k in (*SCHEMA, *FAMILY_KEYS, *METRIC_KEYS):
        doc = k.doc.replace("|", "\\|")
        lines.append(f"| `{k.name}` | {k.flag.replace('/', ' ') or '-'} | {k.allowed()} | `{_toml(k.default)}` "
                     f"| {doc} |")
    lines += ["", f"Limits of a run: at most {MAX_JOBS:,} jobs (methods x scenarios x replicates) and "
              f"{MAX_N:,} scenarios per family; `jobs` at most the cores available to the run unless "
              "`force_jobs`. A metric setting registered by a plugin takes the type of its default (numbers "
              "finite)."]
    return "\n".join(lines)


def doc_section(text: str) -> str:
    """The generated part of a document's text (ValueError when the markers are missing)."""
    if BEGIN not in text or END not in text:
        raise ValueError(f"the document has no {BEGIN!r} ... {END!r} markers")
    return text.split(BEGIN, 1)[1].split(END, 1)[0].strip("\n")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="rewrite the config reference of docs/config.md from the schema")
    ap.add_argument("--doc", default="docs/config.md")
    ap.add_argument("--check", action="store_true", help="exit 1 when the document is out of date")
    args = ap.parse_args(argv)
    p = FsPath(args.doc)
    text = p.read_text(encoding="utf-8")
    new = config_markdown()
    if doc_section(text) == new:
        return 0
    if args.check:
        print(f"{p}: the config reference is out of date; run python -m benchmark.harness.schema", file=sys.stderr)
        return 1
    head, rest = text.split(BEGIN, 1)
    p.write_text(head + BEGIN + "\n" + new + "\n" + END + rest.split(END, 1)[1], encoding="utf-8")
    print(f"{p}: config reference rewritten")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
