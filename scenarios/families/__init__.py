"""Scenario families behind one registry: ``paper``, ``single``, ``lawnmower``, ``multi``, ``degenerate``,
``leg``, ``leg-hard``, ``encounter``, ``encounter-survey``, ``encounter-paper`` (the last three of kind
``encounter``: the harness flies them through the sonar encounter instead of grading one plan).

    from scenarios.families import get_family, family_names, make_scenario, generate
    make_scenario("single", seed=7, index=123)     # rebuilt alone, the same as generate("single", 200, 7)[123]

Adding a family: a new module here that defines ``FAMILY = Family(...)`` (see ``_registry.Family``; a module
with several lists them in ``FAMILIES``), and its name in ``_MODULES`` below. The harness, the CLI, the config
and the report read only this registry.
"""

from __future__ import annotations

import importlib

from ._common import STRATA_BINS
from ._registry import (
    FAMILY_KINDS,
    Family,
    family_names,
    family_size,
    generate,
    get_family,
    make_scenario,
    register_family,
    scenario_seed,
    unregister_family,
)
from .degenerate import degenerate_names

__all__ = ["FAMILY_KINDS", "Family", "STRATA_BINS", "degenerate_names", "family_names", "family_size", "generate",
           "get_family", "make_scenario", "register_family", "scenario_seed", "unregister_family"]

#: the registry's modules, in the order ``family_names()`` lists them (adding a family: one line here)
_MODULES = ("paper", "single", "lawnmower", "multi", "degenerate", "leg", "encounter", "encounter_survey",
            "encounter_paper")

for _m in _MODULES:
    _mod = importlib.import_module(f"{__name__}.{_m}")
    for _fam in getattr(_mod, "FAMILIES", (_mod.FAMILY,)):  # a module may define several (leg: leg, leg-hard)
        register_family(_fam)
