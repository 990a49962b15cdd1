"""Jobs: small picklable records naming a method (with parameters) and a scenario (family, seed, index).

A job's ``job_id`` is a hash of its identity, so the same job in a resumed or repeated run has the same id.
Workers rebuild the scenario from (family, seed, index, overrides) and the method from the registry,
importing ``module`` first (which lets a worker find a method registered by a module it has not seen).
"""

from __future__ import annotations

import hashlib
import json
import warnings
from dataclasses import asdict, dataclass, field
from typing import Any

import methods
from scenarios.families import get_family

__all__ = ["Job", "MethodSpec", "resolve_methods", "build_jobs", "job_id"]


def _json(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)


def job_id(method: str, params_json: str, family: str, seed: int, index: int, overrides_json: str,
           replicate: int) -> str:
    key = _json([method, params_json, family, int(seed), int(index), overrides_json, int(replicate)])
    return hashlib.sha1(key.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class Job:
    """One (method, scenario, replicate). ``params_json``: the method's full parameter dict as JSON;
    ``overrides_json``: the family's generator overrides; ``module``: imported by the worker first;
    ``track``: run the tracking metrics; ``keep_path``: store a sampled path in the row; ``encounter``: the
    encounter parameters as JSON for a job of an encounter family (``benchmark.harness.encounter_jobs``; "" for
    a plan job)."""

    job_id: str
    method: str
    label: str
    params_json: str
    family: str
    seed: int
    index: int
    replicate: int = 0
    overrides_json: str = "{}"
    module: str | None = None
    track: bool = False
    keep_path: bool = False
    encounter: str = ""


@dataclass(frozen=True)
class MethodSpec:
    """A method to run: registry name, parameters, label; ``error`` when its module does not import."""

    name: str
    params: dict
    label: str
    module: str | None
    capabilities: dict = field(default_factory=dict)
    error: str = ""


def resolve_methods(cfg: dict) -> list[MethodSpec]:
    """The methods of a config (``"*"`` = every available name, plus ``variants``), each resolved once:
    a name whose module fails to import becomes a spec with ``error`` set (its jobs become error rows)."""
    names: list[str] = []
    for m in cfg["methods"]:
        names.extend(methods.available() if m == "*" else [m])
    wanted = [(n, {}) for n in dict.fromkeys(names)] + [(v["method"], dict(v.get("params", {})))
                                                        for v in cfg["variants"]]
    specs, seen = [], set()
    for name, params in wanted:
        try:
            cls = methods.get_method_class(name)
            inst = cls(**params)
            spec = MethodSpec(name, dict(inst.params), inst.label, cls.__module__, asdict(cls.capabilities))
        except Exception as e:  # noqa: BLE001 - any import/parameter failure becomes error rows
            msg = f"{type(e).__name__}: {e}"
            warnings.warn(f"method {name!r} is unavailable ({msg}); its jobs are recorded as errors",
                          stacklevel=2)
            label = name if not params else f"{name}[{','.join(f'{k}={v}' for k, v in sorted(params.items()))}]"
            spec = MethodSpec(name, dict(params), label, None, {}, msg[:300])
        if spec.label in seen:
            continue
        seen.add(spec.label)
        specs.append(spec)
    return specs


def _family_indices(cfg: dict, family: str) -> list[int]:
    """Indices of the family's scenarios a run takes: ``n`` of a random family; all of a fixed one, or its
    first ``n`` when given."""
    spec = cfg["families"][family]
    size = get_family(family).size
    n = spec.get("n", size) if size is not None else spec["n"]
    n = size if n is None else (min(int(n), size) if size is not None else int(n))
    return list(range(n))


def build_jobs(cfg: dict, specs: list[MethodSpec]) -> list[Job]:
    """Every job of the config: each method on each scenario of each family, ``replicates`` times.

    Whether a method attempts a scenario is its own declared scope (``Method.skip``), asked by the worker
    per scenario: a declined job is a row with status ``skipped`` and the reason, never a failure. A method
    in a ``[[subsets]]`` table gets jobs only on that subset's families and first scenarios (no rows
    elsewhere: the run's budget, which the summary states). A family of
    kind ``encounter`` gives one job per detection range of ``[encounter]`` instead (``expand_encounter``)."""
    from .config import subset_of
    from .encounter_jobs import expand_encounter

    jobs: list[Job] = []
    seed = int(cfg["seed"])
    track_first, track_all = int(cfg["tracking"]["first"]), set(cfg["tracking"]["all_of"])
    track_fams = set(cfg["tracking"]["families"])
    keep_first, keep_all = int(cfg["paths"]["first"]), set(cfg["paths"]["all_of"])
    for family in cfg["families"]:
        overrides = _json(cfg["families"][family].get("params", {}))
        indices = _family_indices(cfg, family)
        encounter = get_family(family).kind == "encounter"
        for spec in specs:
            pj = _json(spec.params)
            sub = subset_of(cfg, spec.name, spec.label)
            if sub is not None and family not in sub.get("families", cfg["families"]):
                continue
            first = len(indices) if sub is None or sub.get("first") is None else int(sub["first"])
            for i in indices[:first]:
                tracked = bool(cfg["track"]) and family in track_fams and (family in track_all or i < track_first)
                keep = family in keep_all or i < keep_first
                for r in range(int(cfg["replicates"])):
                    jid = job_id(spec.name, pj, family, seed, i, overrides, r)
                    job = Job(jid, spec.name, spec.label, pj, family, seed, i, r, overrides, spec.module, tracked, keep)
                    jobs.extend(expand_encounter(job, cfg["encounter"]) if encounter else (job,))
    return jobs
