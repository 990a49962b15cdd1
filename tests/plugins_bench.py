"""Test-only plugins of the benchmark, in an importable module so that fresh worker processes find them
(a run config names this module in ``imports``): a toy metric group that decides validity.

Importing the module registers the plugins; ``register_all()`` / ``unregister_all()`` are idempotent.
"""

from __future__ import annotations

from benchmark.metrics import registry
from benchmark.metrics.registry import Check, Column, MetricGroup

__all__ = ["TOY_METRIC", "register_all", "unregister_all"]


def _joints(ctx) -> dict:
    n = len(ctx.joints)
    return {"toy_n_joints": n, "toy_few_joints": n <= ctx.settings["toy_max_joints"]}


#: how many joints a path has, and a validity check that it has at most ``toy_max_joints`` of them
TOY_METRIC = MetricGroup(
    name="toy-joints", doc="number of joints (test plugin)",
    columns=(Column("toy_n_joints", "-", "int", "joints between consecutive pieces"),
             Column("toy_few_joints", "-", "bool", "toy_n_joints <= toy_max_joints")),
    compute=_joints, settings={"toy_max_joints": 1000}, invalid_reason="toy", check=Check(true=("toy_few_joints",)))


def register_all() -> None:
    if TOY_METRIC.name not in [g.name for g in registry.groups()]:
        registry.register(TOY_METRIC)


def unregister_all() -> None:
    if TOY_METRIC.name in [g.name for g in registry.groups()]:
        registry.unregister(TOY_METRIC.name)


register_all()
