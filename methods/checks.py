"""The conformance kit: what every registered method must do, as checks anyone can run (like scikit-learn's
``check_estimator``).

    from methods.checks import check_method, method_checks
    check_method("g2cbs")                        # runs every check; ConformanceError listing the failures
    for check_id, check in method_checks("g2cbs"):
        check()                                  # one check: AssertionError saying what is wrong

The checks plan a few small scenarios (a straight route, one obstacle to avoid, a route no method can leave
at a 1 km turning radius, two obstacles) and check the method's contract: known statuses with a reason, the
scenario left untouched, the path's ends on the route's ends and headings, determinism, pickling, typed
errors for bad input, infeasibility reported and not raised, and the declared capabilities (``skip`` per
scenario, the continuity class at every joint). The method's class is imported when a check runs, so a
method whose module does not import fails its checks instead of breaking their listing.

Units: metres, radians, 1/m.
"""

from __future__ import annotations

import math
import pickle
from collections.abc import Callable

import numpy as np

from scenarios import Obstacle, Scenario, ScenarioError

from .base import STATUSES, Capabilities, PlanResult
from .registry import get_method, get_method_class

__all__ = ["CHECK_IDS", "ConformanceError", "check_method", "method_checks"]

#: the checks, in the order ``method_checks`` gives them
CHECK_IDS: tuple[str, ...] = ("known_status", "no_mutation", "endpoints", "deterministic", "pickles",
                              "invalid_raises", "infeasible_returns", "capabilities")

STRAIGHT = Scenario([[0.0, 0.0], [60.0, 0.0]], [], kappa_max=0.5, name="conf-straight")
AVOID = Scenario([[0.0, 0.0], [60.0, 0.0], [60.0, 60.0]], [Obstacle((25.0, 1.0), 5.0, 1.0)], kappa_max=0.5,
                 name="conf-avoid")
#: a 1 km turning radius cannot leave a 100 m route by the 6 m the safety circle needs
INFEASIBLE = Scenario([[0.0, 0.0], [100.0, 0.0]], [Obstacle((50.0, 0.0), 5.0, 1.0)], kappa_max=1e-3,
                      name="conf-infeasible")
TWO = Scenario([[0.0, 0.0], [120.0, 0.0]], [Obstacle((40.0, 1.0), 5.0, 1.0), Obstacle((80.0, -1.0), 5.0, 1.0)],
               kappa_max=0.5, name="conf-two")
#: joint tolerances of the continuity check: gap (m), heading jump (rad), curvature jump (in kappa_max)
JOINT_TOL = 1e-6


class ConformanceError(AssertionError):
    """A method failed one or more conformance checks; ``failures`` maps each check id to its message."""

    def __init__(self, name: str, failures: dict[str, str]):
        self.name, self.failures = name, failures
        lines = "\n".join(f"  {k}: {v}" for k, v in failures.items())
        super().__init__(f"method {name!r} fails {len(failures)} conformance check(s):\n{lines}")


def _require(condition: bool, message: str) -> None:
    if not condition:
        raise AssertionError(message)


def _samples(path) -> np.ndarray:
    return path.point_at(np.linspace(0.0, path.length, 101))


def _wrapped(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


class _Kit:
    """The checks of one method, sharing the plans of the conformance scenarios."""

    def __init__(self, name: str):
        self.name = name
        self._plans: dict[str, PlanResult] = {}

    def plan(self, sc: Scenario) -> PlanResult:
        if sc.name not in self._plans:
            self._plans[sc.name] = get_method(self.name).plan(sc)
        return self._plans[sc.name]

    def known_status(self) -> None:
        for sc in (STRAIGHT, AVOID):
            r = self.plan(sc)
            _require(isinstance(r, PlanResult) and r.status in STATUSES and r.status != "error",
                     f"{self.name} returned {r!r} on {sc.name}; a PlanResult with status in {STATUSES} expected")
            if r.status != "ok":
                _require(bool(r.message), f"{self.name} returned {r.status} on {sc.name} without a reason")
            else:
                _require(bool(np.all(np.isfinite(_samples(r.path)))), f"{self.name}: non-finite path on {sc.name}")

    def no_mutation(self) -> None:
        sc = AVOID.with_()  # a private copy
        before = sc.to_dict()
        get_method(self.name).plan(sc)
        _require(sc.to_dict() == before and sc == AVOID, f"{self.name} changed the scenario it planned")
        _require(not sc.waypoints.flags.writeable and all(not o.center.flags.writeable for o in sc.obstacles),
                 f"{self.name} made the scenario's arrays writeable")

    def endpoints(self) -> None:
        tol_p, tol_h = get_method_class(self.name).endpoint_tolerance
        for sc in (STRAIGHT, AVOID):
            r = self.plan(sc)
            if r.status != "ok":
                continue
            p = r.path
            for what, got, want in (("start", p.start, sc.waypoints[0]), ("end", p.end, sc.waypoints[-1])):
                gap = float(np.hypot(*(got - want)))
                _require(gap <= tol_p, f"{self.name} on {sc.name}: path {what} {gap:.3g} m from the route's")
            for what, got, want in (("start", p.start_heading, sc.start_heading),
                                    ("end", p.end_heading, sc.end_heading)):
                dh = _wrapped(got - want)
                _require(abs(dh) <= tol_h, f"{self.name} on {sc.name}: {what} heading off by {dh:.3g} rad")
        # a straight route without an obstacle is the easiest case there is: every method must solve it
        r = self.plan(STRAIGHT)
        _require(r.status == "ok", f"{self.name} does not solve a straight route: {r.status} {r.message}")

    def deterministic(self) -> None:
        for sc in (STRAIGHT, AVOID):
            a, b = get_method(self.name).plan(sc), get_method(self.name).plan(sc)
            _require(a.status == b.status, f"{self.name} on {sc.name}: {a.status} then {b.status}")
            if a.status == "ok":
                _require(math.isclose(a.path.length, b.path.length, rel_tol=1e-12, abs_tol=1e-12),
                         f"{self.name} on {sc.name}: lengths {a.path.length!r} and {b.path.length!r}")
                diff = float(np.max(np.abs(_samples(a.path) - _samples(b.path))))
                _require(diff <= 1e-9, f"{self.name} on {sc.name}: two plans differ by {diff:.3g} m")

    def pickles(self) -> None:
        m = get_method(self.name)
        m.setup()
        m2 = pickle.loads(pickle.dumps(m))
        _require(type(m2) is type(m) and m2.params == m.params, f"{self.name} does not survive pickling")
        a, b = self.plan(AVOID), m2.plan(AVOID)
        _require(a.status == b.status, f"{self.name} unpickled: {b.status}, before: {a.status}")
        if a.status == "ok":
            _require(math.isclose(a.path.length, b.path.length, rel_tol=1e-12),
                     f"{self.name} unpickled plans a different path")

    def invalid_raises(self) -> None:
        m = get_method(self.name)
        bad = STRAIGHT.with_()
        object.__setattr__(bad, "waypoints", np.array([[0.0, 0.0], [np.nan, 0.0]]))  # behind the validator
        writable = STRAIGHT.with_()
        object.__setattr__(writable, "waypoints", np.array([[0.0, 0.0], [60.0, 0.0]]))
        for what, arg in (("a dict, not a Scenario", {"waypoints": [[0, 0], [1, 0]]}), ("NaN waypoints", bad),
                          ("writeable waypoints", writable)):
            try:
                m.plan(arg)
            except ScenarioError:
                continue
            raise AssertionError(f"{self.name} planned {what} instead of raising ScenarioError")

    def infeasible_returns(self) -> None:
        r = get_method(self.name).plan(INFEASIBLE)
        _require(isinstance(r, PlanResult) and r.status in ("infeasible", "failed") and bool(r.message),
                 f"{self.name} on {INFEASIBLE.name}: {r.status} {r.message!r}; infeasible or failed with a "
                 "reason expected")

    def capabilities(self) -> None:
        """The declared capabilities are well formed, ``skip`` answers per scenario, and the continuity class
        a method promises holds at every joint of its paths (``JOINT_TOL`` m, rad, times kappa_max)."""
        cap = get_method_class(self.name).capabilities
        _require(isinstance(cap, Capabilities), f"{self.name}.capabilities is {cap!r}, not a Capabilities")
        m = get_method(self.name)
        for sc in (STRAIGHT, AVOID):
            _require(m.skip(sc) is None, f"{self.name} declines a one-obstacle scenario: {m.skip(sc)}")
        why = m.skip(TWO)
        _require((why is None) == cap.multiple_obstacles and (why is None or (isinstance(why, str) and bool(why))),
                 f"{self.name}: skip(two obstacles) = {why!r} with multiple_obstacles = {cap.multiple_obstacles}")
        for sc in (STRAIGHT, AVOID):
            r = self.plan(sc)
            if r.status != "ok":
                continue
            for j in r.path.joints():
                _require(j.position_gap <= JOINT_TOL, f"{self.name}: gap {j.position_gap} m at joint {j.index}")
                if cap.continuity in ("G1", "G2"):
                    _require(abs(j.heading_jump) <= JOINT_TOL,
                             f"{self.name}: heading jump {j.heading_jump} at joint {j.index}")
                if cap.continuity == "G2":
                    _require(abs(j.curvature_jump) <= JOINT_TOL * sc.kappa_max,
                             f"{self.name} promises G2: curvature jump {j.curvature_jump} 1/m at joint {j.index}")


def method_checks(name: str) -> list[tuple[str, Callable[[], None]]]:
    """The conformance checks of the method registered as ``name``: (check id, callable) pairs in
    ``CHECK_IDS`` order; each callable raises ``AssertionError`` saying what is wrong. The checks of one call
    share their plans of the conformance scenarios."""
    if not isinstance(name, str) or not name:
        raise TypeError(f"method_checks takes a registered method name, got {name!r}")
    kit = _Kit(name)
    return [(cid, getattr(kit, cid)) for cid in CHECK_IDS]


def check_method(name: str) -> list[str]:
    """Run every conformance check of the method registered as ``name``; the ids of the checks (all passed),
    or ``ConformanceError`` listing each failed check with its message."""
    failures: dict[str, str] = {}
    for cid, check in method_checks(name):
        try:
            check()
        except AssertionError as e:
            failures[cid] = str(e)
    if failures:
        raise ConformanceError(name, failures)
    return list(CHECK_IDS)
