"""Conformance of every registered method: the public kit ``methods.checks`` over ``methods.available()``,
ids ``method-check`` (``g2cbs-endpoints``, ...).

A method registered later is covered with no new test code. A method whose module does not import shows
as failing tests (the class is loaded inside each check, never at collection). Names starting with
``test-`` are the harness's own test doubles (tests/helpers_methods.py) and are left out.
"""

from __future__ import annotations

import pytest

import methods
from methods import Capabilities, Method, Param, PlanResult, register, unregister
from methods.checks import CHECK_IDS, ConformanceError, check_method, method_checks
from methods.geometry import Path

NAMES = [n for n in methods.available() if not n.startswith("test-")]
CASES = [(n, c) for n in NAMES for c in CHECK_IDS]
_KITS: dict[str, dict] = {}  # one kit per method: its checks share the plans of the conformance scenarios


@pytest.mark.parametrize(("name", "check"), CASES, ids=[f"{n}-{c}" for n, c in CASES])
def test_conformance(name, check):
    if name not in _KITS:
        _KITS[name] = dict(method_checks(name))
    _KITS[name][check]()


class _Kinked(Method):
    """A test double that declares G2 and returns a straight line with a kink: the kit must catch it."""

    name = "test-conf-kinked"
    parameters: dict[str, Param] = {}
    capabilities = Capabilities(continuity="G2")

    def _plan(self, scenario):
        W = scenario.waypoints
        mid = 0.5 * (W[0] + W[-1]) + [0.0, 1.0]
        return PlanResult("ok", Path.from_polyline([W[0], mid, W[-1]]))


def test_the_kit_catches_a_broken_method():
    register(_Kinked)
    try:
        with pytest.raises(ConformanceError) as err:
            check_method("test-conf-kinked")
        failed = err.value.failures
        # its ends leave the route's headings, it breaks its G2 promise, it "solves" the infeasible scenario
        assert {"endpoints", "capabilities", "infeasible_returns"} <= set(failed)
        assert "known_status" not in failed and "pickles" not in failed
        assert "heading jump" in failed["capabilities"]
    finally:
        unregister("test-conf-kinked")


def test_method_checks_lists_every_check_in_order():
    assert [cid for cid, _ in method_checks("g2cbs")] == list(CHECK_IDS)
    with pytest.raises(TypeError):
        method_checks(None)
