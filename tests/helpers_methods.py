"""Test-only methods, in an importable module so that fresh worker processes (process pool, dask) find them: a job
carries this module's name and the worker imports it, which registers the methods.

``register_all()`` / ``unregister_all()`` are idempotent; importing the module registers them.
"""

from __future__ import annotations

import signal
import time

import methods
from methods import Capabilities, Method, Param, PlanResult
from methods.geometry import Path

__all__ = ["POLYLINE", "RAISES", "HANGS", "STUCK", "SLOW", "STUCK_SETUP", "FIRST_SLOW", "LANE_SKIPPER", "NAMES",
           "register_all", "unregister_all"]

POLYLINE, RAISES, HANGS, STUCK, SLOW = "test-polyline", "test-raises", "test-hangs", "test-stuck", "test-slow"
STUCK_SETUP = "test-stuck-setup"
FIRST_SLOW = "test-first-slow"
LANE_SKIPPER = "test-lane-skipper"


class Polyline(Method):
    """Straight lines through the waypoints (ignores obstacles and kappa_max)."""

    name = POLYLINE
    parameters = {"scale": Param(1.0, "unused number, to test parameter columns", low=0.0, high=10.0)}
    capabilities = Capabilities(multiple_obstacles=False, continuity="G0")

    def _plan(self, scenario):
        return PlanResult("ok", Path.from_polyline(scenario.waypoints), "straight lines")


class Raises(Method):
    """Raises on every scenario with an obstacle, plans straight lines otherwise."""

    name = RAISES

    def _plan(self, scenario):
        if scenario.obstacles:
            raise RuntimeError("boom: test-only failure")
        return PlanResult("ok", Path.from_polyline(scenario.waypoints))


class Hangs(Method):
    """Sleeps (interruptibly) for a very long time on every scenario with an obstacle."""

    name = HANGS

    def _plan(self, scenario):
        if scenario.obstacles:
            time.sleep(1e6)
        return PlanResult("ok", Path.from_polyline(scenario.waypoints))


class Stuck(Method):
    """Like a call stuck in C code: blocks SIGALRM (so the alarm cannot interrupt it), then sleeps."""

    name = STUCK

    def _plan(self, scenario):
        if scenario.obstacles:
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGALRM})
            time.sleep(1e6)
        return PlanResult("ok", Path.from_polyline(scenario.waypoints))


class Slow(Polyline):
    """Straight lines after sleeping ``delay`` s (a method with a known plan time)."""

    name = SLOW
    parameters = {"delay": Param(0.02, "sleep before planning (s)", low=0.0, high=10.0)}
    capabilities = Capabilities(multiple_obstacles=True, continuity="G0")

    def _plan(self, scenario):
        time.sleep(self.params["delay"])
        return PlanResult("ok", Path.from_polyline(scenario.waypoints))


class StuckSetup(Polyline):
    """A setup() stuck like C code (SIGALRM blocked)."""

    name = STUCK_SETUP
    parameters = {}
    capabilities = Capabilities(multiple_obstacles=True, continuity="G0")

    def setup(self):
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGALRM})
        time.sleep(1e6)


class FirstSlow(Polyline):
    """Straight lines; sleeps ``delay`` s the first time it plans a scenario (a cache that later plans hit)."""

    name = FIRST_SLOW
    parameters = {"delay": Param(0.05, "sleep on a scenario not planned before (s)", low=0.0, high=10.0)}
    capabilities = Capabilities(multiple_obstacles=True, continuity="G0")

    def setup(self):
        self._seen = set()

    def _plan(self, scenario):
        key = scenario.waypoints.tobytes()
        if key not in self._seen:
            self._seen.add(key)
            time.sleep(self.params["delay"])
        return PlanResult("ok", Path.from_polyline(scenario.waypoints))


class LaneSkipper(Method):
    """g2cbs on the route cut to its first two and last two waypoints: a smooth path with both end poses that,
    on a lawnmower, skips the survey's lanes between (what the route check must reject)."""

    name = LANE_SKIPPER
    capabilities = Capabilities(multiple_obstacles=True, continuity="G2")

    def _plan(self, scenario):
        W = scenario.waypoints
        short = W if len(W) <= 4 else W[[0, 1, -2, -1]]
        return methods.get_method("g2cbs").plan(scenario.with_(waypoints=short))


NAMES = (POLYLINE, RAISES, HANGS, STUCK, SLOW, STUCK_SETUP, FIRST_SLOW, LANE_SKIPPER)
_CLASSES = (Polyline, Raises, Hangs, Stuck, Slow, StuckSetup, FirstSlow, LaneSkipper)


def register_all() -> None:
    for c in _CLASSES:
        methods.register(c)


def unregister_all() -> None:
    for n in NAMES:
        methods.unregister(n)


register_all()
