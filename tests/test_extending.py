"""docs/extending.md runs as written: its Python blocks, executed in order in one namespace, register a
method, a family and a metric group and assert what the page says they do; the registries are restored
afterwards so no other test sees them."""

from __future__ import annotations

import re
from pathlib import Path

import methods
from benchmark.metrics.registry import groups
from scenarios.families import family_names, unregister_family

PAGE = Path(__file__).resolve().parent.parent / "docs" / "extending.md"


def _blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", PAGE.read_text(encoding="utf-8"), flags=re.S)


def test_the_page_has_the_three_examples():
    text = "\n".join(_blocks())
    assert len(_blocks()) == 3
    for needle in ("methods.register(", "register_family(", "register(MetricGroup("):
        assert needle in text


def test_every_example_runs_and_its_claims_hold():
    before_groups = [g.name for g in groups()]
    ns: dict = {"__name__": "docs_extending"}
    try:
        for block in _blocks():
            exec(compile(block, str(PAGE), "exec"), ns)  # noqa: S102 - the page's own examples
        assert "padded-g2cbs" in methods.available() and "slalom" in family_names()
        # the padded plan keeps 2 m more than plain g2cbs demands, and is longer for it
        plain = methods.get_method("g2cbs").plan(ns["s"])
        assert ns["r"].path.length > plain.path.length
        assert [g.name for g in groups()] == before_groups  # the page unregisters its metric itself
    finally:
        methods.unregister("padded-g2cbs")
        unregister_family("slalom")
    assert "padded-g2cbs" not in methods.available() and "slalom" not in family_names()
