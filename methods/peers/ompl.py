"""OMPL's sampling-based optimal planners in a Dubins state space: methods ``ompl-rrtstar`` and ``ompl-bitstar``.

Each planned section of each avoidance window (``methods.peers.route``: the stretches between the window's
ends and the G2CBS corners of the checked waypoints inside it) is one OMPL query in ``DubinsStateSpace(1 /
kappa_max)``: poses (x, y, heading), motions the shortest Dubins path between two poses,
``PathLengthOptimizationObjective``, and the planner chosen by the ``planner`` parameter (``RRTstar``,
``BITstar``, ``InformedRRTstar``, ``FMT``). The rest of the route is smoothed by G2CBS (eq. 19 minimum d), so
the path follows the route as the route-fidelity criterion asks.

Exactness. States are valid outside every safety circle. Motions are checked by an exact motion validator
(``ExactDubinsValidator``): the Dubins path between the two poses is rebuilt with ``methods.dubins``
(closed form) and its distance to every obstacle centre minimised over the continuous arcs and lines
(``methods.dubins.connection_clearance``); no resolution is involved. The returned states are joined by those
same Dubins paths, so the path is exactly what was validated: its ``Arc``/``Line`` pieces (one per Dubins
segment) are the motions the validator accepted. The length of each rebuilt motion is compared with OMPL's
own Dubins distance (``info["ompl_length_mismatch"]``, relative). The assembled path is verified again on
its exact geometry (curvature, clearance to every obstacle) and ``failed`` when it does not hold.

Reproducibility. OMPL's seed generator is re-seeded before every query (``ompl.util.RNG.setSeed``) with a seed
from the scenario's seed, the ``seed`` parameter and the section index (``methods.peers.route.job_seed``);
every object that draws random numbers is built after it. The planners stop on a count, not on the clock: a
``PlannerTerminationCondition`` built from a Python callable that reads the number of collision checks made
so far (state checks and motion checks, counted by the two validators) and fires once it passes ``budget``
(RRT* and Informed RRT* evaluate it once per iteration, BIT* once per step of its edge queue; FMT* draws
``budget x fmt_sample_share`` samples and runs to completion unless the budget ends it first); and
``simplifySolution`` runs to convergence. Wall time enters only as a hang guard (``hang_guard`` seconds),
which ends the query ``failed`` and says so.

Not offered: PRM* (its ``solve`` checks for solutions in a second thread that calls back into Python while
the first holds the GIL: it deadlocks with Python validity checkers, and its roadmap growth is timed).

Units: metres, radians (CCW from +x), curvature 1/m.
"""

from __future__ import annotations

import math
import time
from typing import Any, ClassVar

import numpy as np

from methods import Capabilities, Method, Param, PlanResult
from methods.dubins import connection_clearance, shortest_path
from methods.spline.window import WindowError, choose_windows
from scenarios import Scenario

from .route import Section, install_hint, job_seed, plan_windows, smoothed_route

__all__ = ["OMPLPlanner", "OMPLRRTstar", "OMPLBITstar", "PLANNERS", "load_ompl"]

#: the OMPL geometric planners the ``planner`` parameter accepts
PLANNERS: tuple[str, ...] = ("RRTstar", "BITstar", "InformedRRTstar", "FMT")

_OMPL: dict[str, Any] = {}


def load_ompl() -> dict[str, Any]:
    """OMPL's ``base``, ``geometric`` and ``util`` modules and the exact motion validator class (imported on
    first use; raises ``ImportError`` when ompl is not installed)."""
    if not _OMPL:
        from ompl import base as ob
        from ompl import geometric as og
        from ompl import util as ou

        _OMPL.update(ob=ob, og=og, ou=ou, validator=_validator_class(ob))
    return _OMPL


def _validator_class(ob):
    class ExactDubinsValidator(ob.MotionValidator):
        """Accepts a motion when the shortest Dubins path between its poses (``methods.dubins``) keeps
        outside every safety circle on its exact geometry. Holds no reference to the SpaceInformation (a
        reference cycle through C++ that Python's collector cannot see)."""

        def __init__(self, si, scenario: Scenario, radius: float, counter: _Counter):
            super().__init__(si)
            self.scenario = scenario
            self.radius = radius
            self.counter = counter
            self.circles = [(float(o.center[0]), float(o.center[1]), float(o.safety_radius), o.center)
                            for o in scenario.obstacles]
            self.calls = 0

        def checkMotion(self, s1, s2, *last_valid):  # noqa: N802 - OMPL's name
            if last_valid:  # the three-argument form (last valid state) is not used by the offered planners
                raise NotImplementedError("checkMotion(s1, s2, lastValid) is not supported")
            self.calls += 1
            self.counter.checks += 1
            dp = shortest_path((s1.getX(), s1.getY(), s1.getYaw()), (s2.getX(), s2.getY(), s2.getYaw()),
                               self.radius)
            return connection_clearance(dp, self.scenario, self.circles)[0] > 0.0

    return ExactDubinsValidator


def _so2(h: float) -> float:
    """A heading (rad) in OMPL's SO(2) range [-pi, pi): heading pi exactly is outside it (and a planner given
    such a start state discards it as out of bounds)."""
    return (h + math.pi) % (2.0 * math.pi) - math.pi


class _Counter:
    """A termination condition's callable: true once more than ``budget`` collision checks (``checks``,
    counted by the state and motion validators) have been made, or, as a hang guard, once ``deadline``
    (perf_counter s) has passed. ``calls`` counts its own evaluations."""

    def __init__(self, budget: float, deadline: float):
        self.budget, self.deadline = budget, deadline
        self.calls = self.checks = 0
        self.guard_fired = False

    def __call__(self) -> bool:
        self.calls += 1
        if self.checks > self.budget:
            return True
        if time.perf_counter() > self.deadline:
            self.guard_fired = True
            return True
        return False


def _state_checker(circles: list[tuple[float, float, float]], counter: _Counter):
    """OMPL's state validity callback: outside every safety circle (centre x, y, squared radius)."""

    def valid(s) -> bool:
        counter.checks += 1
        x, y = s.getX(), s.getY()
        return all((x - cx) ** 2 + (y - cy) ** 2 > r2 for cx, cy, r2 in circles)

    return valid


def _bounds(ob, section: Section, obstacles, margin: float):
    pts = [section.route, np.array([section.start[:2], section.goal[:2]])]
    for o in obstacles:
        pts.append(np.array([o.center - o.safety_radius, o.center + o.safety_radius]))
    allp = np.vstack(pts)
    lo, hi = allp.min(axis=0) - margin, allp.max(axis=0) + margin
    b = ob.RealVectorBounds(2)
    for i in range(2):
        b.setLow(i, float(lo[i]))
        b.setHigh(i, float(hi[i]))
    return b


class OMPLPlanner(Method):
    """An OMPL planner on each avoidance-window section (see the module docstring). Subclasses fix the default
    planner and budget."""

    name: ClassVar[str] = ""
    capabilities: ClassVar[Capabilities] = Capabilities(multiple_obstacles=True, continuity="G1")
    default_planner: ClassVar[str] = "RRTstar"
    default_budget: ClassVar[int] = 300

    def __init_subclass__(cls, **kw):
        super().__init_subclass__(**kw)
        cls.parameters = {
            "planner": Param(cls.default_planner, "OMPL geometric planner", choices=PLANNERS),
            "budget": Param(cls.default_budget, "collision checks (states and motions, both exact) per query: "
                            "the planner stops at its first termination check past it", low=1, high=10**9),
            "fmt_sample_share": Param(0.1, "FMT only: samples = budget x this share", low=1e-4, high=1.0),
            "simplify": Param(True, "run OMPL's path simplifier (reduceVertices, collapseCloseVertices) to "
                              "convergence after solving", choices=(True, False)),
            "seed": Param(0, "combined with the scenario's seed into OMPL's seed", low=0, high=2**31),
            "hang_guard": Param(60.0, "wall-time guard per query (s): the query ends failed when it fires",
                                low=0.01, high=86400.0),
            "lead_factor": Param(3.0, "window lead before/after the obstacles, in turning radii "
                                 "(methods.spline.window)", low=0.0, high=50.0),
            "bounds_margin": Param(4.0, "sampling box: the section's route and safety circles plus this many "
                                   "turning radii on every side", low=0.5, high=100.0),
        }

    def setup(self) -> None:
        try:
            load_ompl()
            self._import_error = ""
        except ImportError as exc:
            self._import_error = install_hint("ompl", exc)

    def _plan(self, scenario: Scenario) -> PlanResult:
        if self._import_error:
            return PlanResult("error", message=self._import_error)
        try:
            wins = choose_windows(scenario, None, self.params["lead_factor"])
        except WindowError as exc:
            return PlanResult("infeasible", message=str(exc))
        if not wins:
            return smoothed_route(scenario)
        info: dict[str, Any] = {"planner": self.params["planner"], "budget": self.params["budget"],
                                "windows": [(w.entry.tolist(), w.exit.tolist()) for w in wins], "queries": [],
                                "ompl_length_mismatch": 0.0}
        return plan_windows(scenario, wins, lambda sec: self._query(scenario, sec, len(info["queries"]), info), info,
                            f"OMPL {self.params['planner']} in the avoidance window(s)")

    def _query(self, scenario: Scenario, sec: Section, q: int, info: dict) -> list | str:
        """One OMPL query: the Arc/Line pieces from ``sec.start`` to ``sec.goal``, or why there are none."""
        m = load_ompl()
        ob, og, ou = m["ob"], m["og"], m["ou"]
        prm = self.params
        radius = 1.0 / scenario.kappa_max
        level = ou.getLogLevel()
        ou.setLogLevel(ou.LOG_NONE)  # RRT*'s asymmetry warning, the re-seeding notice, planner chatter
        try:
            seed = job_seed(scenario, prm["seed"], q)
            ou.RNG.setSeed(seed)
            space = ob.DubinsStateSpace(radius)
            space.setBounds(_bounds(ob, sec, scenario.obstacles, prm["bounds_margin"] * radius))
            ss = og.SimpleSetup(space)
            circles = [(float(o.center[0]), float(o.center[1]), float(o.safety_radius) ** 2)
                       for o in scenario.obstacles]
            counter = _Counter(prm["budget"], time.perf_counter() + prm["hang_guard"])
            ss.setStateValidityChecker(_state_checker(circles, counter))
            si = ss.getSpaceInformation()
            validator = m["validator"](si, scenario, radius, counter)
            si.setMotionValidator(validator)
            start, goal = space.allocState(), space.allocState()
            for st, (x, y, h) in ((start, sec.start), (goal, sec.goal)):
                st.setXY(x, y)
                st.setYaw(_so2(h))
                if not space.satisfiesBounds(st):
                    # BIT* waits for valid start/goal states until its termination condition: never hand it one
                    return f"query {q}: the pose ({x:.6g}, {y:.6g}, {h:.6g} rad) is outside the state space's bounds"
            ss.setStartAndGoalStates(start, goal)
            ss.getProblemDefinition().setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
            planner = getattr(og, prm["planner"])(si)
            if prm["planner"] == "FMT":  # FMT* samples once, then runs to completion (or to the budget)
                planner.setNumSamples(max(int(prm["budget"] * prm["fmt_sample_share"]), 2))
            ss.setPlanner(planner)
            t0 = time.perf_counter()
            status = ss.solve(ob.PlannerTerminationCondition(counter))
            rec = {"seed": seed, "status": status.asString(), "evaluations": counter.calls,
                   "checks": counter.checks, "motion_checks": validator.calls, "time": time.perf_counter() - t0}
            info["queries"].append(rec)
            if counter.guard_fired:
                return f"query {q}: the {prm['hang_guard']:g} s hang guard fired (a time-dependent outcome)"
            if not ss.haveExactSolutionPath():
                return (f"query {q}: {prm['planner']} found no exact solution in {counter.checks} collision "
                        f"checks ({status.asString()})")
            rec["length_raw"] = ss.getSolutionPath().length()
            if prm["simplify"]:
                guard = _Counter(math.inf, time.perf_counter() + prm["hang_guard"])
                ss.simplifySolution(ob.PlannerTerminationCondition(guard))
                if guard.guard_fired:
                    return f"query {q}: the {prm['hang_guard']:g} s hang guard fired while simplifying"
            states = ss.getSolutionPath().getStates()
            poses = [(s.getX(), s.getY(), s.getYaw()) for s in states]
            ompl_lengths = [space.distance(a, b) for a, b in zip(states[:-1], states[1:], strict=True)]
            rec["states"] = len(poses)
            rec["length"] = float(sum(ompl_lengths))
        finally:
            ou.setLogLevel(level)
        return self._pieces(sec, poses, ompl_lengths, radius, q, info)

    @staticmethod
    def _pieces(sec: Section, poses: list, ompl_lengths: list, radius: float, q: int, info: dict) -> list | str:
        """The Arc/Line pieces of the Dubins paths joining consecutive states (the ends snapped to the exact
        section poses, which OMPL returns to within 1e-9 m)."""
        for end, want in ((poses[0], sec.start), (poses[-1], sec.goal)):
            if math.hypot(end[0] - want[0], end[1] - want[1]) > 1e-9 or abs(
                    math.remainder(end[2] - want[2], 2.0 * math.pi)) > 1e-9:
                return f"query {q}: OMPL's path ends at {end}, not at the section pose {want}"
        poses[0], poses[-1] = sec.start, sec.goal
        pieces: list = []
        worst = info["ompl_length_mismatch"]
        for a, b, lo in zip(poses[:-1], poses[1:], ompl_lengths, strict=True):
            dp = shortest_path(a, b, radius)
            if dp.length > 0.0:
                worst = max(worst, abs(dp.length - lo) / dp.length)
            pieces += dp.pieces()
        info["ompl_length_mismatch"] = worst
        if not pieces:
            return f"query {q}: the section has zero length"
        return pieces


class OMPLRRTstar(OMPLPlanner):
    """OMPL RRT* (default planner) on the avoidance windows; see ``methods.peers.ompl``."""

    name = "ompl-rrtstar"
    default_planner = "RRTstar"
    default_budget = 500


class OMPLBITstar(OMPLPlanner):
    """OMPL BIT* (default planner) on the avoidance windows; see ``methods.peers.ompl``."""

    name = "ompl-bitstar"
    default_planner = "BITstar"
    default_budget = 1000
