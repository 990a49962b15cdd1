"""Closed-loop tracking check: a REMUS-100-class vehicle follows a planned path under LOS guidance.

The paper's argument is that a path without continuous curvature makes the vehicle deviate; this module
measures it. Vehicle model in ``benchmark.sim.vehicle``, guidance and autopilot in ``benchmark.sim.guidance``.

Simulation (deterministic; a numpy engine vectorised over many tracks, ``benchmark.sim.vector_engine``, and
a plain-float engine for one track at a time, ``benchmark.sim.scalar_engine``, which the tests check agree;
their shared inputs and accumulators in ``benchmark.sim.batch``)
    The autopilot is a digital controller sampled every ``dt`` s (default 0.05 s): at each sample it projects
    the vehicle on the path, computes the LOS course and the rudder command, and holds that command while
    the plant (kinematics, Nomoto yaw, rudder lag) is integrated over the step by classical RK4. The
    vehicle starts at the path's start on its heading, trimmed for the path's initial curvature (yaw rate
    U kappa(0), within the rudder limit). A track ends when the vehicle passes the plane through the path's
    end normal to its end heading while its closest point is on the path's last segment (finish time
    interpolated within the step), or at its declared time limit
        t_limit = time_limit_factor * L / U + time_limit_extra    (defaults 3 and 60 s),
    never later: the last step taken ends at or before t_limit.

Defaults: the identified REMUS-100 set, LOS lookahead 10 m, no integral term, curvature feed-forward ON.
    Without feed-forward every turn of curvature kappa leaves a steady offset of about
    Delta U kappa 2 zeta / omega_n (1.2 m at kappa = 0.053 1/m; derivation in ``benchmark.sim.guidance``) that
    is the same for any path shape and would hide the effect of curvature continuity, which is what this
    check is for; pass ``{"feedforward": False}`` for the textbook LOS loop (the report shows both).

Metrics (per track, over the simulated time up to finish or the limit)
    max_cte (m), rms_cte (m), iae_cte (m s): max, RMS and integral of the distance from the vehicle to the
    closest point of the path (rectangle rule at the control samples; equal to |y_e| except where the
    closest point is a corner or cusp of the path);
    rudder_saturation: share of control samples whose command exceeds the rudder limit;
    min_clearance (m): least distance from the track (the vehicle's reference point, each RK4 step taken as a
    straight chord) to any safety circle, minus its radius (+inf without obstacles; < 0 inside);
    min_clearance_obstacle (m): the same to the physical circles; collision: 1.0 if that is < 0;
    time_to_finish (s, NaN if not finished); finished: 1.0 / 0.0.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from methods.geometry import Path
from scenarios import Obstacle, Scenario

from .batch import TrackAccumulators, TrackBatch, prepare_batch
from .guidance import GuidanceError, GuidanceParams, HeadingGains
from .scalar_engine import run_one
from .vector_engine import run_vector
from .vehicle import VehicleParams, get_vehicle

__all__ = ["TrackConfig", "TrackResult", "METRIC_KEYS", "simulate_many", "simulate", "track_metrics",
           "track_metrics_many"]

METRIC_KEYS = ("max_cte", "rms_cte", "iae_cte", "rudder_saturation", "min_clearance", "min_clearance_obstacle",
               "collision", "time_to_finish", "finished")

_VEHICLE_KEYS = ("U", "K", "T", "delta_max", "rudder_tau", "rudder_rate")
_GUIDANCE_KEYS = ("lookahead", "ilos_gain", "feedforward", "omega_n", "zeta", "sample_step", "window_back",
                  "window_ahead")
_SIM_KEYS = ("dt", "current", "time_limit_factor", "time_limit_extra", "vehicle")
#: the "auto" engine runs fewer tracks than this one by one in plain floats (the crossover measured in
#: results/tracking-speed.md)
SCALAR_BELOW = 48


@dataclass(frozen=True)
class TrackConfig:
    """Everything a tracking run needs apart from the path: vehicle, guidance, step ``dt`` (s), constant
    current (vx, vy) (m/s, planning frame), time-limit rule, and whether the scenario's speed overrides the
    vehicle's U (``use_scenario_speed``; False when U is given explicitly)."""

    vehicle: VehicleParams = field(default_factory=get_vehicle)
    guidance: GuidanceParams = field(default_factory=GuidanceParams)
    dt: float = 0.05
    current: tuple[float, float] = (0.0, 0.0)
    time_limit_factor: float = 3.0
    time_limit_extra: float = 60.0
    use_scenario_speed: bool = True

    def __post_init__(self):
        for f in ("dt", "time_limit_factor", "time_limit_extra"):
            v = getattr(self, f)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0 or \
                    (f != "time_limit_extra" and v == 0):
                raise GuidanceError(f"tracking parameter {f!r} must be a finite number > 0"
                                    f"{' (>= 0 for time_limit_extra)' if f == 'time_limit_extra' else ''}, "
                                    f"got {v!r}")
        try:
            c = tuple(float(x) for x in self.current)
        except TypeError:
            raise GuidanceError(f"current must be a pair (vx, vy) in m/s, got {self.current!r}") from None
        if len(c) != 2 or not all(math.isfinite(x) for x in c):
            raise GuidanceError(f"current must be a finite pair (vx, vy) in m/s, got {self.current!r}")
        object.__setattr__(self, "current", c)
        tau = self.vehicle.rudder_tau
        if tau > 0 and self.dt > 2.5 * tau:
            raise GuidanceError(f"dt = {self.dt} s is too large for the rudder time constant {tau} s "
                                f"(RK4 needs dt <= 2.5 tau); lower dt or set rudder_tau = 0 (ideal rudder)")

    @property
    def gains(self) -> HeadingGains:
        return HeadingGains.from_nomoto(self.vehicle, self.guidance.omega_n, self.guidance.zeta)

    @classmethod
    def from_params(cls, params: Mapping | None = None) -> TrackConfig:
        """Build from a flat dict: ``vehicle`` ("remus100" | "fossen" | VehicleParams), vehicle overrides
        (U, K, T, delta_max [rad], rudder_tau, rudder_rate), guidance keys (lookahead, ilos_gain,
        feedforward, omega_n, zeta, sample_step, window_back, window_ahead), and dt, current,
        time_limit_factor, time_limit_extra. Unknown keys are an error."""
        given = dict(params or {})
        params = dict(given)
        allowed = set(_VEHICLE_KEYS) | set(_GUIDANCE_KEYS) | set(_SIM_KEYS)
        unknown = set(params) - allowed
        if unknown:
            raise GuidanceError(f"unknown tracking parameter(s) {sorted(unknown)}; allowed: {sorted(allowed)}")
        vehicle = get_vehicle(params.pop("vehicle", "remus100"),
                              **{k: params.pop(k) for k in _VEHICLE_KEYS if k in params})
        use_speed = "U" not in given  # an explicit U overrides the scenario's speed
        guidance = GuidanceParams(**{k: params.pop(k) for k in _GUIDANCE_KEYS if k in params})
        return cls(vehicle=vehicle, guidance=guidance, use_scenario_speed=use_speed, **params)


@dataclass
class TrackResult:
    """One simulated track: ``metrics`` (see ``METRIC_KEYS``), the declared ``time_limit`` and the
    ``simulated_time`` (s), and with ``record=True`` a ``history`` of arrays over the control samples:
    t, x, y, psi, r, delta (rad), delta_c (unsaturated command, rad), s (m), ye (m: the LOS cross-track
    error in the path frame at s*) and cte (m: the distance to the closest point, signed like ye)."""

    metrics: dict[str, float]
    time_limit: float
    simulated_time: float
    history: dict[str, np.ndarray] | None = None


def _results(b: TrackBatch, acc: TrackAccumulators) -> list[TrackResult]:
    """The metrics (``METRIC_KEYS``) of every track from the engines' accumulators."""
    out = []
    for i in range(b.n):
        steps = max(int(acc.n_steps[i]), 1)
        dur = steps * b.dt
        if acc.clear.shape[1]:
            cs = float(np.min(acc.clear[i] - b.ors[i])) if b.obstacles[i] else math.inf
            cp = float(np.min(acc.clear[i] - b.orp[i])) if b.obstacles[i] else math.inf
        else:
            cs = cp = math.inf
        fin = bool(np.isfinite(acc.t_finish[i]))
        m = {
            "max_cte": float(acc.max_ye[i]),
            "rms_cte": float(math.sqrt(acc.int_ye2[i] / dur)),
            "iae_cte": float(acc.int_abs[i]),
            "rudder_saturation": float(acc.n_sat[i] / steps),
            "min_clearance": cs,
            "min_clearance_obstacle": cp,
            "collision": 1.0 if cp < 0.0 else 0.0,
            "time_to_finish": float(acc.t_finish[i]) if fin else math.nan,
            "finished": 1.0 if fin else 0.0,
        }
        h = None
        if acc.hist is not None:
            rows = int(acc.n_steps[i])
            h = {key: arr[:rows, i].copy() for key, arr in acc.hist.items()}
        out.append(TrackResult(m, float(b.limit[i]), float(acc.t_end[i]), h))
    return out


def _run_scalar(b: TrackBatch, acc: TrackAccumulators) -> None:
    """Every track of ``b`` one after the other with the plain-float engine, into ``acc``."""
    for i in range(b.n):
        res = run_one(b, i)
        acc.max_ye[i], acc.int_ye2[i], acc.int_abs[i] = res["max_ye"], res["int_ye2"], res["int_abs"]
        acc.n_sat[i], acc.n_steps[i], acc.t_finish[i], acc.t_end[i] = (res["n_sat"], res["n_steps"],
                                                                       res["t_finish"], res["t_end"])
        if b.obstacles[i]:
            acc.clear[i, :len(b.obstacles[i])] = res["clear"]
        if acc.hist is not None:
            for key, val in res["hist"].items():
                acc.hist[key][:len(val), i] = val


def simulate_many(paths: Sequence[Path], config: TrackConfig | None = None, *, speeds: Sequence[float] | None = None,
                  obstacles: Sequence[Sequence[Obstacle]] | None = None, starts: np.ndarray | None = None,
                  record: bool = False, engine: str = "auto") -> list[TrackResult]:
    """Simulate one vehicle per path.

    speeds: surge speed U (m/s) per path (default: the vehicle's U). obstacles: per path, the circles the
    clearance is measured to. starts: optional (n, 3) initial poses (x, y, psi) in m, m, rad (default: the
    path's start and start heading); the vehicle then starts trimmed (yaw rate U kappa(0), within the rudder
    limit). record: keep the per-sample history (memory ~ 9 floats per sample per track).
    engine: "vector" (``benchmark.sim.vector_engine``: one numpy loop over all tracks at once), "scalar"
    (``benchmark.sim.scalar_engine``: one track at a time in plain floats) or "auto" (scalar for fewer than
    ``SCALAR_BELOW`` tracks, the crossover measured in ``results/tracking-speed.md``). Both run the same
    algorithm and agree to rounding (tested).
    """
    if engine not in ("auto", "vector", "scalar"):
        raise GuidanceError(f"engine must be 'auto', 'vector' or 'scalar', got {engine!r}")
    cfg = config or TrackConfig()
    if len(paths) == 0:
        return []
    b = prepare_batch(paths, cfg, speeds, obstacles, starts, record)
    acc = TrackAccumulators.empty(b)
    if engine == "scalar" or (engine == "auto" and b.n < SCALAR_BELOW):
        _run_scalar(b, acc)
    else:
        run_vector(b, acc)
    return _results(b, acc)


def simulate(path: Path, config: TrackConfig | None = None, *, speed: float | None = None,
             obstacles: Sequence[Obstacle] = (), start=None, record: bool = False,
             engine: str = "auto") -> TrackResult:
    """One track (see ``simulate_many``); ``start`` an optional pose (x, y, psi)."""
    starts = None if start is None else np.asarray(start, dtype=float).reshape(1, 3)
    return simulate_many([path], config, speeds=None if speed is None else [speed], obstacles=[obstacles],
                         starts=starts, record=record, engine=engine)[0]


def _check_path(path, scenario) -> None:
    if not isinstance(path, Path):
        raise GuidanceError(f"track_metrics needs a methods.geometry.Path, got {type(path).__name__}")
    if not isinstance(scenario, Scenario):
        raise GuidanceError(f"track_metrics needs a scenarios.Scenario, got {type(scenario).__name__}")


def track_metrics(path: Path, scenario: Scenario, params: dict | None = None) -> dict[str, float]:
    """Tracking metrics (``METRIC_KEYS``) of the vehicle following ``path`` in ``scenario``.

    The vehicle flies at ``scenario.speed`` unless ``params`` gives ``U``; clearance is to
    ``scenario.obstacles``. ``params``: see ``TrackConfig.from_params``. Deterministic.
    """
    return track_metrics_many([(path, scenario)], params)[0]


def track_metrics_many(items: Sequence[tuple[Path, Scenario]], params: dict | None = None,
                       batch: int = 64) -> list[dict[str, float]]:
    """``track_metrics`` for many (path, scenario) pairs, simulated ``batch`` at a time in one vectorised
    loop (much faster per track than one call each). Results are in the order of ``items``."""
    cfg = TrackConfig.from_params(params)
    for p, s in items:
        _check_path(p, s)
    out: list[dict[str, float]] = []
    for i in range(0, len(items), batch):
        chunk = items[i:i + batch]
        speeds = [s.speed if cfg.use_scenario_speed else cfg.vehicle.U for _, s in chunk]
        res = simulate_many([p for p, _ in chunk], cfg, speeds=speeds, obstacles=[s.obstacles for _, s in chunk])
        out.extend(r.metrics for r in res)
    return out

