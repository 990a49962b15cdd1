"""The encounter: an unmapped obstacle seen by a forward-looking sonar, replanned on the move, flown by the
vehicle (issue 16). ``docs/encounter.md`` states the model and every fallback; in short:

1. Before anything is seen, the vehicle flies the route as the method itself smooths it: the method's plan
   of the scenario without obstacles (``initial="method"``, the default; for the B-spline methods and
   ``g2cbs(-paper)`` that is the G2CBS-smoothed route, for ``dubins`` its Dubins chain, for
   ``dubins-fillet`` its arcs). If that plan fails, or with ``initial="g2cbs"``, the route smoothed by G2CBS
   with eq. (19)'s minimum d (``methods.g2cbs.smooth``); the row says which (``initial_source``).
2. The sonar (``benchmark.sim.sonar``) pings every ``ping_period`` s; a *replanning event* is an obstacle
   detected for the first time, or one whose estimate has moved by more than ``replan_threshold`` (m,
   centre distance plus radius change) from the estimate the current path was planned with.
3. At an event the method plans from the point P the vehicle will reach on its current path after the
   planning latency (``latency`` s, fixed by default: P at s* + U latency; ``latency_mode="measured"``: P at
   that assumed latency, the switch at s* + U max(latency, measured plan time)), to the route's end, with
   every obstacle detected so far (estimates inflated by the true margins), as a new Scenario built by
   ``benchmark.sim.replan``. The vehicle switches to the new path when it reaches the switch point.
4. Declared fallback: a plan that is not ``ok`` (``infeasible``, ``failed``, ``error``, ``skipped`` when the
   method's ``skip`` declines the replanning scenario, a start pose off the current path by more than
   ``START_TOL``, or no room left before the path's end) leaves the vehicle on
   its current path ("holds its course"); it tries again at the next event, or ``retry_period`` s later
   while the event persists, at most ``max_plans`` plans per encounter. Events during a pending switch
   wait for the switch (the planner is busy).
   A scenario the method declines as a whole (``Method.skip``) gives a row with status ``skipped``.
5. The flight (``benchmark.sim.flight``: the tracking module's vehicle, LOS guidance and RK4, resumable) never
   runs past the time limit time_limit_factor L0 / U + time_limit_extra (L0 the initial path's length).

Units: m, s, rad, 1/m. Frame: the planning frame.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from methods import Method, get_method
from methods.g2cbs import SmoothingError, smooth
from methods.geometry import Path
from scenarios import Scenario, ScenarioError

from .flight import FlightState, History, PathTrack, Pending, fly
from .replan import START_TOL, start_error, straight_ahead, switch_route
from .sonar import ObstacleTracker, SonarError, SonarParams
from .tracking import TrackConfig

__all__ = ["EncounterError", "EncounterParams", "PlanRecord", "EncounterResult", "Base", "prepare",
           "simulate_encounter", "run_encounter"]

_SONAR_KEYS = {"sonar_range": "range", "sonar_half_angle_deg": None, "ping_period": "ping_period",
               "sigma": "sigma", "noise_seed": "seed"}
_OWN_KEYS = ("latency", "latency_mode", "replan_threshold", "retry_period", "max_plans", "lead_in_min",
             "lead_in_factor", "initial")


class EncounterError(ValueError):
    """Invalid encounter parameters or inputs."""


@dataclass(frozen=True)
class EncounterParams:
    """Encounter settings (see the module doc).

    sonar: range, half-angle, ping period, noise. latency (s) >= 0; latency_mode "fixed" | "measured".
    replan_threshold (m) > 0. retry_period (s) > 0 (inf: never retry). max_plans >= 1. lead_in_min (in
    turning radii 1/kappa_max) >= 0 and lead_in_factor >= 0: the lead-in waypoint (``replan``). initial:
    "method" | "g2cbs", what the vehicle flies before any detection. track: vehicle, guidance, dt, limits.
    """

    sonar: SonarParams = field(default_factory=SonarParams)
    latency: float = 0.5
    latency_mode: str = "fixed"
    replan_threshold: float = 1.0
    retry_period: float = 2.0
    max_plans: int = 20
    lead_in_min: float = 0.1
    lead_in_factor: float = 2.5
    initial: str = "method"
    track: TrackConfig = field(default_factory=TrackConfig)

    def __post_init__(self):
        def number(f: str, low: float, strict: bool, inf_ok: bool = False) -> None:
            v = getattr(self, f)
            ok = not isinstance(v, bool) and isinstance(v, (int, float)) and not math.isnan(v) and \
                (math.isfinite(v) or (inf_ok and v == math.inf)) and (v > low if strict else v >= low)
            if not ok:
                raise EncounterError(f"encounter parameter {f!r} must be a number {'>' if strict else '>='} "
                                     f"{low:g}{' (inf allowed)' if inf_ok else ''}, got {v!r}")
            object.__setattr__(self, f, float(v))

        number("latency", 0.0, False)
        number("replan_threshold", 0.0, True)
        number("retry_period", 0.0, True, inf_ok=True)
        number("lead_in_min", 0.0, False)
        number("lead_in_factor", 0.0, False)
        if self.latency_mode not in ("fixed", "measured"):
            raise EncounterError(f"latency_mode must be 'fixed' or 'measured', got {self.latency_mode!r}")
        if self.initial not in ("method", "g2cbs"):
            raise EncounterError(f"initial must be 'method' or 'g2cbs', got {self.initial!r}")
        m = self.max_plans
        if isinstance(m, bool) or not isinstance(m, (int, np.integer)) or m < 1:
            raise EncounterError(f"max_plans must be an integer >= 1, got {m!r}")
        if not isinstance(self.sonar, SonarParams) or not isinstance(self.track, TrackConfig):
            raise EncounterError("sonar must be a SonarParams and track a TrackConfig")
        steps = self.sonar.ping_period / self.track.dt
        if abs(steps - round(steps)) > 1e-9 * steps or round(steps) < 1:
            raise EncounterError(f"ping_period ({self.sonar.ping_period} s) must be a whole number of control "
                                 f"steps dt = {self.track.dt} s")

    @property
    def ping_steps(self) -> int:
        return int(round(self.sonar.ping_period / self.track.dt))

    def with_(self, **changes) -> EncounterParams:
        """A copy with fields changed; ``sonar_range`` etc. (the flat sonar keys) are accepted too."""
        sonar = {}
        for k in list(changes):
            if k in _SONAR_KEYS:
                v = changes.pop(k)
                sonar["half_angle" if k == "sonar_half_angle_deg" else _SONAR_KEYS[k]] = \
                    math.radians(v) if k == "sonar_half_angle_deg" else v
        if sonar:
            changes["sonar"] = dataclasses.replace(self.sonar, **sonar)
        return dataclasses.replace(self, **changes)

    @classmethod
    def from_params(cls, params: Mapping[str, Any] | EncounterParams | None = None) -> EncounterParams:
        """From a flat dict: sonar_range (m), sonar_half_angle_deg (deg), ping_period (s), sigma (m),
        noise_seed; latency (s), latency_mode, replan_threshold (m), retry_period (s), max_plans, lead_in_min
        (1/kappa_max), lead_in_factor, initial; every other key goes to ``TrackConfig.from_params``."""
        if isinstance(params, EncounterParams):
            return params
        p = dict(params or {})
        sonar = {}
        for k, field_name in _SONAR_KEYS.items():
            if k in p:
                v = p.pop(k)
                if k == "sonar_half_angle_deg":
                    if isinstance(v, bool) or not isinstance(v, (int, float)):
                        raise SonarError(f"sonar_half_angle_deg must be a number of degrees, got {v!r}")
                    sonar["half_angle"] = math.radians(v)
                else:
                    sonar[field_name] = v
        own = {k: p.pop(k) for k in _OWN_KEYS if k in p}
        return cls(sonar=SonarParams(**sonar), track=TrackConfig.from_params(p), **own)


@dataclass
class PlanRecord:
    """One planning attempt: at control sample ``k`` (time ``t`` s, closest point ``s_event`` m on the path
    then flown), from ``start`` (x, y, heading) at ``s_start`` (m on that path), switching at ``s_switch`` (m)
    if ``ok``; the Scenario given to the method, its status / message / path, the measured ``wall_time`` and
    the ``latency`` used (s), the obstacle indices it knew, the lead-in length (m), the route waypoints
    dropped, and the start error of the path returned (m, rad)."""

    k: int
    t: float
    s_event: float
    s_start: float
    s_switch: float
    start: tuple[float, float, float]
    status: str
    message: str
    scenario: Scenario | None = None
    path: Path | None = None
    wall_time: float = 0.0
    latency: float = 0.0
    known: tuple[int, ...] = ()
    lead_in: float = 0.0
    skipped: tuple[int, ...] = ()
    start_gap: float = math.nan
    start_heading_error: float = math.nan


@dataclass
class _PathInfo:
    """What the encounter knows of a path it flies: route indices still served and their arc lengths (m)."""

    route_index: list[int]
    route_s: list[float]
    plan: PlanRecord | None = None


@dataclass
class Base:
    """The part of an encounter that does not depend on the sonar: the method, the scenario, the initial path
    (and where it came from), the time limit, and the obstacle-blind flight with snapshots at ping samples
    (shared by every detection range of a sweep)."""

    method: Method
    scenario: Scenario
    params: EncounterParams
    initial_source: str
    initial_message: str
    track: PathTrack | None
    speed: float
    time_limit: float
    k_last: int
    blind: History | None


@dataclass
class EncounterResult:
    """One encounter: the flat ``row`` (``benchmark.sim.encounter_metrics.ROW_DOC`` gives every column), the
    ``history`` of the flight, every planning attempt, and the tracker (what was seen, when)."""

    row: dict[str, Any]
    history: History | None
    plans: list[PlanRecord]
    tracker: ObstacleTracker | None
    base: Base


def _initial_path(method: Method, scenario: Scenario, initial: str) -> tuple[Path | None, str, str]:
    free = scenario.with_(obstacles=(), name=f"{scenario.name}-route")
    msg = ""
    if initial == "method":
        try:
            res = method.plan(free)
        except Exception as exc:  # noqa: BLE001 - a method that raises falls back like one that fails
            res, msg = None, f"{type(exc).__name__}: {exc}"
        if res is not None and res.status == "ok":
            gap, dh = start_error(res.path, scenario.waypoints[0], scenario.start_heading)
            if gap <= START_TOL[0] and dh <= START_TOL[1]:
                return res.path, "method", res.message
            msg = f"route plan starts off the route (gap {gap:.3g} m, heading {dh:.3g} rad)"
        elif res is not None:
            msg = f"{res.status}: {res.message}"
    try:
        return smooth(scenario.waypoints, scenario.kappa_max), ("g2cbs" if initial == "g2cbs" else
                                                                 "g2cbs-fallback"), msg
    except SmoothingError as exc:
        return None, "none", f"{msg}; G2CBS cannot smooth the route either: {exc}".lstrip("; ")


def _k_last(limit: float, dt: float) -> int:
    """The last control sample whose step ends at or before ``limit`` s: (k + 1) dt <= limit + 1e-9."""
    k = int(math.floor((limit + 1e-9) / dt)) - 1
    while (k + 2) * dt <= limit + 1e-9:
        k += 1
    while k >= 0 and (k + 1) * dt > limit + 1e-9:
        k -= 1
    return k


def _start_state(track: PathTrack, v, U: float) -> FlightState:
    r0 = U * track.KA[0]
    rmax = v.K * v.delta_max
    r0 = rmax if r0 > rmax else (-rmax if r0 < -rmax else r0)
    return FlightState(track.X[0], track.Y[0], track.H[0], r0, r0 / v.K)


def _fly(base: Base, track: PathTrack, st: FlightState, k: int, hist: History, on_ping=None,
         snapshots: bool = False) -> History:
    cfg = base.params.track
    return fly(track, st, k, hist, v=cfg.vehicle, gains=cfg.gains, guidance=cfg.guidance, dt=cfg.dt, U=base.speed,
               current=cfg.current, k_last=base.k_last, ping_steps=base.params.ping_steps, on_ping=on_ping,
               snapshots=snapshots)


def prepare(method: str | Method, scenario: Scenario, params: Mapping | EncounterParams | None = None, *,
            blind: bool = True) -> Base:
    """Plan the initial path and, with ``blind``, fly it without sonar, keeping snapshots at the ping samples
    (what a range sweep branches from)."""
    if not isinstance(scenario, Scenario):
        raise EncounterError(f"an encounter needs a scenarios.Scenario, got {type(scenario).__name__}")
    p = EncounterParams.from_params(params)
    m = get_method(method) if isinstance(method, str) else method
    if not isinstance(m, Method):
        raise EncounterError(f"method must be a registry name or a methods.Method, got {type(method).__name__}")
    cfg = p.track
    speed = scenario.speed if cfg.use_scenario_speed else cfg.vehicle.U
    path, source, msg = _initial_path(m, scenario, p.initial)
    if path is None:
        return Base(m, scenario, p, source, msg, None, speed, math.nan, -1, None)
    W = scenario.waypoints
    track = PathTrack(path, cfg.guidance)
    track.tag = _PathInfo(list(range(1, len(W))), track.stations(W[1:]))
    limit = cfg.time_limit_factor * track.length / speed + cfg.time_limit_extra
    base = Base(m, scenario, p, source, msg, track, speed, limit, _k_last(limit, cfg.dt), None)
    if blind:
        base.blind = _fly(base, track, _start_state(track, cfg.vehicle, speed), 0, History(paths=[track]),
                          snapshots=True)
    return base


class _Encounter:
    """The sonar and replanning side of one flight: the kernel's ping callback."""

    def __init__(self, base: Base, params: EncounterParams, hist: History):
        self.base, self.p, self.hist = base, params, hist
        self.tracker = ObstacleTracker(base.scenario.obstacles, params.sonar)
        self.plans: list[PlanRecord] = []
        self.planned: dict[int, tuple[float, float, float]] = {}  # estimates the current path was planned with
        self.last_fail: float = -math.inf

    def _event(self) -> bool:
        thr = self.p.replan_threshold
        for j in self.tracker.detected:
            est = self.tracker.estimate(j)
            old = self.planned.get(j)
            if old is None or math.hypot(est[0] - old[0], est[1] - old[1]) + abs(est[2] - old[2]) > thr:
                return True
        return False

    def on_ping(self, k: int, t: float, x: float, y: float, psi: float, s_star: float, busy: bool):
        self.tracker.ping(t, x, y, psi)
        if busy or len(self.plans) >= self.p.max_plans or t < self.last_fail + self.p.retry_period - 1e-9:
            return None
        if not self._event():
            return None
        return self._replan(k, t, s_star)

    def _replan(self, k: int, t: float, s_star: float) -> Pending | None:
        sc, p, U = self.base.scenario, self.p, self.base.speed
        cur = self.hist.paths[-1]
        info: _PathInfo = cur.tag
        known = tuple(self.tracker.detected)
        estimates = {j: self.tracker.estimate(j) for j in known}
        s_start = s_star + U * p.latency
        rec = PlanRecord(k, t, s_star, s_start, s_start, (math.nan, math.nan, math.nan), "no-room", "",
                         latency=p.latency, known=known)
        self.plans.append(rec)
        if s_start > cur.length - 1.0:
            rec.message = f"the current path ends {cur.length - s_star:.3g} m ahead, within the latency"
            self.last_fail = t
            return None
        P = cur.path.point_at(s_start)[0]
        h = float(cur.path.heading_at(s_start)[0])
        rec.start = (float(P[0]), float(P[1]), h)
        remaining = [(i, sc.waypoints[i]) for i, s in zip(info.route_index, info.route_s, strict=True)
                     if s > s_start and math.hypot(*(sc.waypoints[i] - P)) > 1e-9 * max(1.0, cur.length)]
        if not remaining:
            remaining = [(len(sc.waypoints) - 1, sc.waypoints[-1])]
        route = switch_route(P, h, remaining, sc.kappa_max, p.lead_in_min / sc.kappa_max, p.lead_in_factor,
                             straight_ahead(cur.path, s_start))
        rec.lead_in, rec.skipped = route.lead_in, route.skipped
        obstacles = [self.tracker.known_obstacle(j) for j in known]
        try:
            new = Scenario(route.waypoints, obstacles, sc.kappa_max, name=f"{sc.name}@{t:.2f}s", speed=sc.speed,
                           meta={"encounter_of": sc.name, "t": t})
        except ScenarioError as exc:  # e.g. a lead-in landing on a waypoint: no plan, the course is held
            rec.status, rec.message = "failed", f"the replanning scenario is invalid: {exc}"
            self.last_fail = t
            return None
        rec.scenario = new
        t0 = time.perf_counter()
        declined = self.base.method.skip(new)
        if declined is not None:
            status, message, path = "skipped", declined, None
        else:
            try:
                res = self.base.method.plan(new)
                status, message, path = res.status, res.message, res.path
            except Exception as exc:  # noqa: BLE001 - a method that raises is a failed plan, not a dead run
                status, message, path = "error", f"{type(exc).__name__}: {exc}", None
        rec.wall_time = time.perf_counter() - t0
        if p.latency_mode == "measured":
            rec.latency = max(p.latency, rec.wall_time)
            rec.s_switch = s_star + U * rec.latency
        rec.status, rec.message = status, message
        if status == "ok":
            rec.start_gap, rec.start_heading_error = start_error(path, P, h)
            end_gap = float(np.hypot(*(path.end - sc.waypoints[-1])))
            if rec.start_gap > START_TOL[0] or rec.start_heading_error > START_TOL[1] or end_gap > START_TOL[0]:
                rec.status = "failed"
                rec.message = (f"path starts {rec.start_gap:.3g} m / {rec.start_heading_error:.3g} rad off the "
                               f"switch pose, ends {end_gap:.3g} m off the route's end (tolerance {START_TOL})")
            elif rec.s_switch > cur.length - 1.0:
                rec.status, rec.message = "no-room", "the plan took longer than the path had left"
        if rec.status != "ok":
            self.last_fail = t
            return None
        rec.path = path
        idx = [i for i in route.route_index if i >= 0]
        track = PathTrack(path, self.base.params.track.guidance)
        track.tag = _PathInfo(idx, track.stations([sc.waypoints[i] for i in idx]), rec)
        self.planned = estimates
        return Pending(rec.s_switch, track)


def simulate_encounter(method: str | Method, scenario: Scenario, params: Mapping | EncounterParams | None = None,
                       *, base: Base | None = None) -> EncounterResult:
    """One encounter (see the module doc). ``base`` (from ``prepare`` with the same method, scenario and
    non-sonar parameters) skips re-planning the initial path and the blind flight: the flight branches from
    the blind one at its first detection, which gives the same result as flying from the start."""
    from .encounter_metrics import encounter_row

    p = EncounterParams.from_params(params)
    if base is None:
        base = prepare(method, scenario, p, blind=False)
    else:
        _check_base(base, scenario, p)
    if base.track is None:
        return EncounterResult(encounter_row(base, p, None, [], None), None, [], None, base)
    declined = base.method.skip(scenario)
    if declined is not None:  # the method does not take this scenario: a skipped row, nothing flown
        return EncounterResult(encounter_row(base, p, None, [], None, skipped=declined), None, [], None, base)
    blind = base.blind
    if blind is None:  # one encounter: fly with the sonar on from the start
        hist = History(paths=[base.track])
        enc = _Encounter(base, p, hist)
        _fly(base, base.track, _start_state(base.track, p.track.vehicle, base.speed), 0, hist, on_ping=enc.on_ping)
        return EncounterResult(encounter_row(base, p, hist, enc.plans, enc.tracker), hist, enc.plans, enc.tracker,
                               base)
    first = _first_detection(blind, scenario.obstacles, p.sonar)
    if first is None:  # nothing is ever seen: the blind flight is the flight
        tracker = ObstacleTracker(scenario.obstacles, p.sonar)
        return EncounterResult(encounter_row(base, p, blind, [], tracker), blind, [], tracker, base)
    hist = blind.prefix(first)
    enc = _Encounter(base, p, hist)
    snap = blind.snapshots[first]
    st = FlightState(snap.x, snap.y, snap.psi, snap.r, snap.d, snap.idx, snap.idx_far, snap.prev_beyond, snap.yint)
    _fly(base, base.track, st, first, hist, on_ping=enc.on_ping)
    return EncounterResult(encounter_row(base, p, hist, enc.plans, enc.tracker), hist, enc.plans, enc.tracker, base)


def _check_base(base: Base, scenario: Scenario, p: EncounterParams) -> None:
    if base.scenario is not scenario and base.scenario != scenario:
        raise EncounterError("base was prepared for another scenario")
    bp = base.params
    if bp.track != p.track or bp.initial != p.initial or bp.ping_steps != p.ping_steps:
        raise EncounterError("base was prepared with other tracking, initial-path or ping settings; only the "
                             "sonar's range, angle and noise and the replanning settings may differ")


def _first_detection(blind: History, obstacles, sonar: SonarParams) -> int | None:
    """The first ping sample of the blind flight at which the sonar sees an obstacle (None if never)."""
    if not obstacles:
        return None
    probe = ObstacleTracker(obstacles, dataclasses.replace(sonar, sigma=0.0))
    for k in sorted(blind.snapshots):
        s = blind.snapshots[k]
        if probe.ping(0.0, s.x, s.y, s.psi):
            return k
    return None


def run_encounter(method: str | Method, scenario: Scenario, params: Mapping | EncounterParams | None = None
                  ) -> dict[str, Any]:
    """The flat result row of one encounter of ``method`` (registry name or instance) on ``scenario``;
    ``params`` as for ``EncounterParams.from_params``. Columns and units: ``encounter_metrics.ROW_DOC``."""
    return simulate_encounter(method, scenario, params).row

