"""Test-only plugins of the benchmark, in an importable module so that fresh worker processes find them
(a run config names this module in ``imports``): a toy metric group that decides validity, and a toy random
scenario family.

Importing the module registers the plugins; ``register_all()`` / ``unregister_all()`` are idempotent.
"""

from __future__ import annotations

import math

from benchmark.metrics import registry
from benchmark.metrics.registry import Check, Column, MetricGroup
from scenarios import Obstacle, Scenario
from scenarios.families import Family, family_names, register_family, unregister_family

__all__ = ["TOY_METRIC", "TOY_FAMILY", "register_all", "unregister_all"]


def _joints(ctx) -> dict:
    n = len(ctx.joints)
    return {"toy_n_joints": n, "toy_few_joints": n <= ctx.settings["toy_max_joints"]}


#: how many joints a path has, and a validity check that it has at most ``toy_max_joints`` of them
TOY_METRIC = MetricGroup(
    name="toy-joints", doc="number of joints (test plugin)",
    columns=(Column("toy_n_joints", "-", "int", "joints between consecutive pieces"),
             Column("toy_few_joints", "-", "bool", "toy_n_joints <= toy_max_joints")),
    compute=_joints, settings={"toy_max_joints": 1000}, invalid_reason="toy", check=Check(true=("toy_few_joints",)))


def _toy_draw(rng, p: dict, name: str, meta: dict) -> Scenario:
    """A straight leg of ``length`` m along a random heading, an obstacle of radius ``radius`` on it."""
    h = rng.uniform(-math.pi, math.pi)
    L = p["length"]
    c, s = math.cos(h), math.sin(h)
    t, off = rng.uniform(0.3, 0.7) * L, rng.uniform(-2.0, 2.0)
    ob = Obstacle((t * c - off * s, t * s + off * c), p["radius"], 1.0)
    return Scenario([[0.0, 0.0], [L * c, L * s]], [ob], 0.5, name=name, meta={**meta, "toy_offset": off})


#: one straight leg blocked by one obstacle (family_id 900: a stream no shipped family uses)
TOY_FAMILY = Family("toy-line", 900, "one straight leg blocked by one obstacle (test plugin)", draw=_toy_draw,
                    defaults={"length": 60.0, "radius": 4.0}, default_n=4)


def register_all() -> None:
    if TOY_METRIC.name not in [g.name for g in registry.groups()]:
        registry.register(TOY_METRIC)
    if TOY_FAMILY.name not in family_names():
        register_family(TOY_FAMILY)


def unregister_all() -> None:
    if TOY_METRIC.name in [g.name for g in registry.groups()]:
        registry.unregister(TOY_METRIC.name)
    unregister_family(TOY_FAMILY.name)


register_all()
