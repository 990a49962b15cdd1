"""A test-only method that holds its run in progress: each plan waits until the file named by the
environment variable ``UUVBENCH_TEST_RELEASE`` exists (at most 120 s), then returns the straight lines.
Used by tests that need a run to be alive while they do something else (``--import plugins_wait``)."""

from __future__ import annotations

import os
import time

import methods
from methods import Capabilities, Method, PlanResult
from methods.geometry import Path

__all__ = ["WAIT"]

WAIT = "test-wait-file"


@methods.register
class WaitFile(Method):
    """Straight lines, once the release file exists."""

    name = WAIT
    capabilities = Capabilities(multiple_obstacles=True, continuity="G0")

    def _plan(self, scenario):
        release = os.environ.get("UUVBENCH_TEST_RELEASE", "")
        deadline = time.monotonic() + 120.0
        while release and not os.path.exists(release) and time.monotonic() < deadline:
            time.sleep(0.01)
        return PlanResult("ok", Path.from_polyline(scenario.waypoints), "released")
