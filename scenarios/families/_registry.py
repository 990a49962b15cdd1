"""The Family registry: a scenario family is a named, seeded way of drawing (or listing) scenarios.

Every random scenario carries its own seed, derived from the base seed, the family and its index through
``np.random.SeedSequence([base_seed, family_id, index])``, so any one can be rebuilt alone:

    make_scenario("single", seed=7, index=123)           # the same scenario as generate("single", 200, 7)[123]

A family's ``family_id`` is its stream in that sequence: never renumber one (every scenario would change).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from ..model import Scenario, ScenarioError

__all__ = ["FAMILY_KINDS", "Family", "register_family", "unregister_family", "get_family", "family_names",
           "family_size", "make_scenario", "generate", "scenario_seed"]


#: what the harness does with a family's scenarios: ``plan`` (each method plans it once, the path is graded by
#: ``benchmark.metrics``) or ``encounter`` (the sonar encounter of ``benchmark.sim.encounter``: the vehicle flies
#: the route, detects the obstacles and replans on the move, one row per detection range; issue 16)
FAMILY_KINDS = ("plan", "encounter")


@dataclass(frozen=True)
class Family:
    """A scenario family.

    name: registry name (``single``); family_id: its stable stream in the seed sequence; doc: one line.
    Random families give ``draw(rng, params, name, meta) -> Scenario`` and ``defaults`` (every generator
    parameter with its default; a run's ``params`` override them by name). Fixed families give ``fixed``
    (``fixed(index) -> Scenario``) and ``count`` (``count() -> int``, the number of scenarios) and take no
    parameters. ``default_n``: how many scenarios of a random family a run takes when its config gives no n.
    ``kind``: one of ``FAMILY_KINDS`` (``plan`` unless the family is made for the encounter).
    """

    name: str
    family_id: int
    doc: str
    draw: Callable[[np.random.Generator, dict, str, dict], Scenario] | None = None
    defaults: Mapping[str, Any] = field(default_factory=dict)
    fixed: Callable[[int], Scenario] | None = None
    count: Callable[[], int] | None = None
    default_n: int = 20
    kind: str = "plan"

    def __post_init__(self):
        if not (isinstance(self.name, str) and self.name and self.name == self.name.strip()):
            raise ScenarioError(f"a family needs a non-empty name, got {self.name!r}")
        if isinstance(self.family_id, bool) or not isinstance(self.family_id, int) or self.family_id < 0:
            raise ScenarioError(f"family {self.name!r}: family_id must be an integer >= 0, got {self.family_id!r}")
        if (self.draw is None) == (self.fixed is None):
            raise ScenarioError(f"family {self.name!r} needs exactly one of draw (random) or fixed (listed)")
        if self.kind not in FAMILY_KINDS:
            raise ScenarioError(f"family {self.name!r}: kind must be one of {list(FAMILY_KINDS)}, got {self.kind!r}")
        if self.fixed is not None and self.count is None:
            raise ScenarioError(f"fixed family {self.name!r} needs count()")
        object.__setattr__(self, "defaults", MappingProxyType(dict(self.defaults)))

    @property
    def random(self) -> bool:
        """True for a seeded random family, False for a fixed list of scenarios."""
        return self.draw is not None

    @property
    def size(self) -> int | None:
        """Number of scenarios of a fixed family; None for a random one."""
        return None if self.random else int(self.count())

    def params(self, overrides: Mapping[str, Any]) -> dict[str, Any]:
        """The generator parameters: defaults with ``overrides`` applied (ScenarioError on unknown names)."""
        if not self.random:
            if overrides:
                raise ScenarioError(f"the {self.name} family takes no parameters, got {sorted(overrides)}")
            return {}
        unknown = set(overrides) - set(self.defaults)
        if unknown:
            raise ScenarioError(f"family {self.name!r} has no parameter(s) {sorted(unknown)}; "
                                f"allowed: {sorted(self.defaults)}")
        return {**self.defaults, **overrides}

    def seed_sequence(self, seed: int, index: int) -> np.random.SeedSequence:
        return np.random.SeedSequence([int(seed), self.family_id, int(index)])

    def make(self, seed: int = 0, index: int = 0, **overrides) -> Scenario:
        """Scenario ``index`` under base ``seed`` (a fixed family ignores the seed). Its ``meta`` holds
        ``family``, ``index`` and, for random families, ``base_seed`` and ``scenario_seed``."""
        index = _index(index)
        p = self.params(overrides)
        if not self.random:
            n = self.size
            if index >= n:
                raise ScenarioError(f"{self.name} index must be in [0, {n}), got {index}")
            return self.fixed(index)
        ss = self.seed_sequence(seed, index)
        meta = {"family": self.name, "base_seed": int(seed), "index": index, "scenario_seed": _seed63(ss)}
        return self.draw(np.random.default_rng(ss), p, f"{self.name}-{index:05d}", meta)


def _index(index: Any) -> int:
    if isinstance(index, bool) or not isinstance(index, (int, np.integer)) and not (
            isinstance(index, float) and index.is_integer()):
        raise ScenarioError(f"scenario index must be an integer >= 0, got {index!r}")
    index = int(index)
    if index < 0:
        raise ScenarioError(f"scenario index must be >= 0, got {index}")
    return index


def _seed63(ss: np.random.SeedSequence) -> int:
    return int(ss.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))  # 63 bits: fits an int64 column


_FAMILIES: dict[str, Family] = {}


def register_family(family: Family, replace: bool = False) -> Family:
    """Add ``family`` to the registry (ScenarioError if its name or family_id is taken, unless ``replace``
    names the same family)."""
    if not isinstance(family, Family):
        raise ScenarioError(f"register_family takes a Family, got {type(family).__name__}")
    old = _FAMILIES.get(family.name)
    if old is not None and not replace:
        raise ScenarioError(f"a family named {family.name!r} is already registered")
    for f in _FAMILIES.values():
        if f.family_id == family.family_id and f.name != family.name:
            raise ScenarioError(f"family_id {family.family_id} of {family.name!r} is taken by {f.name!r}")
    _FAMILIES[family.name] = family
    return family


def unregister_family(name: str) -> None:
    """Remove a family (no error when it is not registered)."""
    _FAMILIES.pop(name, None)


def family_names() -> list[str]:
    """Registered family names, in registration order."""
    return list(_FAMILIES)


def get_family(name: str) -> Family:
    """The family registered as ``name`` (ScenarioError listing the names when unknown)."""
    try:
        return _FAMILIES[name]
    except (KeyError, TypeError):
        raise ScenarioError(f"unknown scenario family {name!r}; allowed: {family_names()}") from None


def family_size(name: str) -> int | None:
    """Number of scenarios in a fixed family, None for a random one."""
    return get_family(name).size


def scenario_seed(family: str, seed: int, index: int) -> int:
    """The (63-bit) seed of scenario ``index`` of ``family`` under base ``seed``."""
    return _seed63(get_family(family).seed_sequence(seed, _index(index)))


def make_scenario(family: str, seed: int = 0, index: int = 0, **overrides) -> Scenario:
    """Scenario ``index`` of ``family`` under base ``seed``; ``overrides`` replace the family's defaults."""
    return get_family(family).make(seed, index, **overrides)


def generate(family: str, n: int | None = None, seed: int = 0, **overrides) -> list[Scenario]:
    """Scenarios 0..n-1 of ``family`` (all of a fixed family when ``n`` is None)."""
    fam = get_family(family)
    size = fam.size
    if n is None:
        if size is None:
            raise ScenarioError(f"family {family!r} is random: give the number of scenarios n")
        n = size
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise ScenarioError(f"n must be an integer >= 0, got {n!r}")
    if size is not None:
        n = min(int(n), size)
    return [fam.make(seed, i, **overrides) for i in range(int(n))]

