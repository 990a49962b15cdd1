"""Conformance of every registered method, generated from ``methods.available()`` (ids ``method-check``).

A method registered later is covered with no new test code. A method whose module does not import shows
as failing tests (the class is loaded inside each test, never at collection). Names starting with
``test-`` are the harness's own test doubles (tests/helpers_methods.py) and are left out.
"""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest

import methods
from methods import Capabilities, PlanResult
from methods.base import STATUSES
from scenarios import Obstacle, Scenario, ScenarioError

NAMES = [n for n in methods.available() if not n.startswith("test-")]
CHECKS = ["known_status", "no_mutation", "endpoints", "deterministic", "pickles", "invalid_raises",
          "infeasible_returns", "capabilities"]

STRAIGHT = Scenario([[0.0, 0.0], [60.0, 0.0]], [], kappa_max=0.5, name="conf-straight")
AVOID = Scenario([[0.0, 0.0], [60.0, 0.0], [60.0, 60.0]], [Obstacle((25.0, 1.0), 5.0, 1.0)], kappa_max=0.5,
                 name="conf-avoid")
INFEASIBLE = Scenario([[0.0, 0.0], [100.0, 0.0]], [Obstacle((50.0, 0.0), 5.0, 1.0)], kappa_max=1e-3,
                      name="conf-infeasible")

_cache: dict[tuple[str, str], PlanResult] = {}


def _method(name):
    return methods.get_method(name)


def _plan(name, sc):
    key = (name, sc.name)
    if key not in _cache:
        _cache[key] = _method(name).plan(sc)
    return _cache[key]


def _samples(path):
    return path.point_at(np.linspace(0.0, path.length, 101))


def check_known_status(name):
    for sc in (STRAIGHT, AVOID):
        r = _plan(name, sc)
        assert isinstance(r, PlanResult) and r.status in STATUSES and r.status != "error"
        if r.status != "ok":
            assert r.message, f"{name} returned {r.status} on {sc.name} without a reason"
        else:
            assert np.all(np.isfinite(_samples(r.path)))


def check_no_mutation(name):
    sc = AVOID.with_()  # a private copy
    before = sc.to_dict()
    _method(name).plan(sc)
    assert sc.to_dict() == before and sc == AVOID
    assert not sc.waypoints.flags.writeable
    assert all(not o.center.flags.writeable for o in sc.obstacles)


def check_endpoints(name):
    cls = methods.get_method_class(name)
    tol_p, tol_h = cls.endpoint_tolerance
    n_ok = 0
    for sc in (STRAIGHT, AVOID):
        r = _plan(name, sc)
        if r.status != "ok":
            continue
        n_ok += 1
        p = r.path
        assert np.hypot(*(p.start - sc.waypoints[0])) <= tol_p
        assert np.hypot(*(p.end - sc.waypoints[-1])) <= tol_p
        dh0 = (p.start_heading - sc.start_heading + math.pi) % (2 * math.pi) - math.pi
        dh1 = (p.end_heading - sc.end_heading + math.pi) % (2 * math.pi) - math.pi
        assert abs(dh0) <= tol_h and abs(dh1) <= tol_h
    # a straight route without an obstacle is the easiest case there is: every method must solve it
    assert _plan(name, STRAIGHT).status == "ok" and n_ok >= 1


def check_deterministic(name):
    for sc in (STRAIGHT, AVOID):
        a, b = _method(name).plan(sc), _method(name).plan(sc)
        assert a.status == b.status
        if a.status == "ok":
            assert a.path.length == pytest.approx(b.path.length, rel=1e-12, abs=1e-12)
            np.testing.assert_allclose(_samples(a.path), _samples(b.path), rtol=0, atol=1e-9)


def check_pickles(name):
    m = methods.get_method(name)
    m.setup()
    m2 = pickle.loads(pickle.dumps(m))
    assert type(m2) is type(m) and m2.params == m.params
    a, b = _plan(name, AVOID), m2.plan(AVOID)
    assert a.status == b.status
    if a.status == "ok":
        assert a.path.length == pytest.approx(b.path.length, rel=1e-12)


def check_invalid_raises(name):
    m = _method(name)
    with pytest.raises(ScenarioError):
        m.plan({"waypoints": [[0, 0], [1, 0]]})  # not a Scenario
    bad = STRAIGHT.with_()
    w = np.array([[0.0, 0.0], [np.nan, 0.0]])
    object.__setattr__(bad, "waypoints", w)  # corrupted behind the validator's back
    with pytest.raises(ScenarioError):
        m.plan(bad)
    writable = STRAIGHT.with_()
    object.__setattr__(writable, "waypoints", np.array([[0.0, 0.0], [60.0, 0.0]]))
    with pytest.raises(ScenarioError):
        m.plan(writable)


def check_infeasible_returns(name):
    # a 1 km turning radius cannot leave a 100 m route by the 6 m the safety circle needs
    r = _method(name).plan(INFEASIBLE)
    assert isinstance(r, PlanResult)
    assert r.status in ("infeasible", "failed"), f"{name}: {r.status} {r.message}"
    assert r.message


TWO = Scenario([[0.0, 0.0], [120.0, 0.0]], [Obstacle((40.0, 1.0), 5.0, 1.0), Obstacle((80.0, -1.0), 5.0, 1.0)],
               kappa_max=0.5, name="conf-two")


def check_capabilities(name):
    """The declared capabilities are well formed, ``skip`` answers per scenario, and the continuity class a
    method promises holds at every joint of its paths (1e-6 m, 1e-6 rad, 1e-6 kappa_max)."""
    cls = methods.get_method_class(name)
    cap = cls.capabilities
    assert isinstance(cap, Capabilities)
    m = _method(name)
    for sc in (STRAIGHT, AVOID):
        assert m.skip(sc) is None, f"{name} declines a one-obstacle scenario: {m.skip(sc)}"
    why = m.skip(TWO)
    assert (why is None) == cap.multiple_obstacles
    assert why is None or (isinstance(why, str) and why)
    for sc in (STRAIGHT, AVOID):
        r = _plan(name, sc)
        if r.status != "ok":
            continue
        for j in r.path.joints():
            assert j.position_gap <= 1e-6, f"{name}: gap {j.position_gap} m at joint {j.index}"
            if cap.continuity in ("G1", "G2"):
                assert abs(j.heading_jump) <= 1e-6, f"{name}: heading jump {j.heading_jump} at joint {j.index}"
            if cap.continuity == "G2":
                assert abs(j.curvature_jump) <= 1e-6 * sc.kappa_max, \
                    f"{name} promises G2: curvature jump {j.curvature_jump} 1/m at joint {j.index}"


CASES = [(n, c) for n in NAMES for c in CHECKS]


@pytest.mark.parametrize(("name", "check"), CASES, ids=[f"{n}-{c}" for n, c in CASES])
def test_conformance(name, check):
    globals()[f"check_{check}"](name)
