"""The common method interface: ``Method``, its declared ``Param``s, and the one result type ``PlanResult``.

A method only solves. It never grades itself: the benchmark computes every metric from the returned
``Path``. ``__init__`` only stores (validated) parameters; expensive, scenario-independent preparation
(building an NLP, caches) goes in ``setup()``, which the harness times apart from ``plan``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal

from scenarios import Scenario, ScenarioError

from .geometry import Path

__all__ = ["Capabilities", "Method", "Param", "PlanResult", "ParameterError", "STATUSES", "CONTINUITY_CLASSES"]

Status = Literal["ok", "infeasible", "failed", "error"]
STATUSES: tuple[str, ...] = ("ok", "infeasible", "failed", "error")


#: geometric continuity classes, weakest first: G0 position, G1 + heading, G2 + curvature
CONTINUITY_CLASSES: tuple[str, ...] = ("G0", "G1", "G2")


@dataclass(frozen=True)
class Capabilities:
    """What a method declares about itself (the harness checks every claim on the returned path).

    multiple_obstacles: it plans around more than one obstacle (if False, ``Method.skip`` declines
    scenarios with several); continuity: the class of path it promises ("G0", "G1" or "G2"); needs_setup:
    ``setup()`` does real, scenario-independent work (an NLP build, a compile) that the harness times apart.
    """

    multiple_obstacles: bool = True
    continuity: str = "G1"
    needs_setup: bool = False

    def __post_init__(self):
        if self.continuity not in CONTINUITY_CLASSES:
            raise ValueError(f"Capabilities.continuity must be one of {CONTINUITY_CLASSES}, got {self.continuity!r}")


class ParameterError(ValueError):
    """A method was given an unknown parameter or a value outside the allowed set or range."""


@dataclass(frozen=True)
class Param:
    """A declared method parameter: default, description (with units), and allowed values or range."""

    default: Any
    doc: str = ""
    choices: tuple | None = None
    low: float | None = None
    high: float | None = None

    def check(self, name: str, value: Any) -> Any:
        if self.choices is not None:
            if value not in self.choices:
                raise ParameterError(f"parameter {name!r} must be one of {list(self.choices)}, got {value!r}")
            return value
        if self.low is not None or self.high is not None:
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ParameterError(f"parameter {name!r} must be a finite number, got {value!r}")
            if self.low is not None and value < self.low:
                raise ParameterError(f"parameter {name!r} must be >= {self.low}, got {value!r}")
            if self.high is not None and value > self.high:
                raise ParameterError(f"parameter {name!r} must be <= {self.high}, got {value!r}")
            if isinstance(self.default, int) and not isinstance(self.default, bool):
                if int(value) != value:
                    raise ParameterError(f"parameter {name!r} must be an integer, got {value!r}")
                return int(value)
        return value


@dataclass
class PlanResult:
    """What every method returns.

    status: "ok" (path found), "infeasible" (the method's construction proves or finds no path, with the
    reason in ``message``), "failed" (the method gave up: solver failure, time limit, unsupported input),
    "error" (set by the harness when a method raised).
    path: the planned ``Path`` for "ok", else None (a failed method may attach a partial path in info).
    info: method-specific facts (intermediate waypoints, solver iterations, ...), never graded.
    """

    status: Status
    path: Path | None = None
    message: str = ""
    info: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self):
        if self.status not in STATUSES:
            raise ValueError(f"PlanResult.status must be one of {STATUSES}, got {self.status!r}")
        if self.status == "ok" and not isinstance(self.path, Path):
            raise ValueError("an ok PlanResult needs a Path")

    @property
    def success(self) -> bool:
        return self.status == "ok"


class Method:
    """Base class of every planner.

    Subclasses declare ``name`` (the registry name), ``parameters`` (a dict of ``Param``), and
    ``capabilities`` (``Capabilities``); they implement ``_plan(scenario) -> PlanResult``, and may override
    ``setup()`` for scenario-independent preparation and ``skip(scenario)`` to decline scenarios outside
    their scope. ``plan`` validates the scenario, then plans.
    """

    name: ClassVar[str] = ""
    parameters: ClassVar[dict[str, Param]] = {}
    capabilities: ClassVar[Capabilities] = Capabilities()
    #: tolerances the conformance suite uses for the path's start/end position (m) and heading (rad)
    endpoint_tolerance: ClassVar[tuple[float, float]] = (1e-6, 1e-6)

    def __init__(self, **params: Any):
        unknown = set(params) - set(self.parameters)
        if unknown:
            raise ParameterError(f"{self.name or type(self).__name__} has no parameter(s) {sorted(unknown)}; "
                                 f"allowed: {sorted(self.parameters)}")
        self.params: dict[str, Any] = {k: p.default for k, p in self.parameters.items()}
        for k, v in params.items():
            self.params[k] = self.parameters[k].check(k, v)
        self._ready = False

    # -- lifecycle -------------------------------------------------------------------------------------
    def setup(self) -> None:
        """Scenario-independent preparation (caches, NLP construction). Timed apart by the harness."""

    def _ensure_setup(self) -> None:
        if not self._ready:
            self.setup()
            self._ready = True

    def skip(self, scenario: Scenario) -> str | None:
        """Why this method does not attempt ``scenario`` (None: it plans it). The harness asks before each
        job and records a declined job as status ``skipped`` with this reason, never as a failure. Default:
        a scenario with more than one obstacle when ``capabilities.multiple_obstacles`` is False."""
        if not self.capabilities.multiple_obstacles and len(scenario.obstacles) > 1:
            return (f"{self.name or type(self).__name__} plans around one obstacle only; the scenario has "
                    f"{len(scenario.obstacles)}")
        return None

    def plan(self, scenario: Scenario) -> PlanResult:
        """Plan a path for ``scenario``. Raises ``ScenarioError`` for an invalid scenario; otherwise
        returns a ``PlanResult`` (never raises for a scenario it cannot solve)."""
        if not isinstance(scenario, Scenario):
            raise ScenarioError(f"plan() takes a Scenario, got {type(scenario).__name__}")
        scenario.validate()
        self._ensure_setup()
        return self._plan(scenario)

    def _plan(self, scenario: Scenario) -> PlanResult:  # pragma: no cover - abstract
        raise NotImplementedError

    # -- identity and pickling -------------------------------------------------------------------------
    @property
    def label(self) -> str:
        """``name[k=v,...]`` listing the parameters that differ from their defaults."""
        changed = {k: v for k, v in self.params.items() if v != self.parameters[k].default}
        if not changed:
            return self.name
        return f"{self.name}[{','.join(f'{k}={v}' for k, v in sorted(changed.items()))}]"

    def __repr__(self) -> str:
        return f"{type(self).__name__}({', '.join(f'{k}={v!r}' for k, v in self.params.items())})"

    def __getstate__(self) -> dict:
        # Only parameters travel; caches (NLPs, compiled problems) are rebuilt by setup() on arrival.
        return {"params": dict(self.params)}

    def __setstate__(self, state: dict) -> None:
        self.__init__(**state["params"])
