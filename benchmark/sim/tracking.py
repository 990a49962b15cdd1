"""Closed-loop tracking check: a REMUS-100-class vehicle follows a planned path under LOS guidance.

The paper's argument is that a path without continuous curvature makes the vehicle deviate; this module
measures it. Vehicle model in ``benchmark.vehicle``, guidance and autopilot in ``benchmark.guidance``.

Simulation (deterministic; a numpy engine vectorised over many tracks and a plain-float engine for one
track at a time, ``benchmark.tracking_scalar``, which the tests check agree)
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
    Delta U kappa 2 zeta / omega_n (1.2 m at kappa = 0.053 1/m; derivation in ``benchmark.guidance``) that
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

from .guidance import GuidanceError, GuidanceParams, HeadingGains, SampledPaths, ilos_rate, los_course, rudder_command
from .scalar_engine import run_one
from .vehicle import N_STATES, VehicleParams, get_vehicle, rk4_step

__all__ = ["TrackConfig", "TrackResult", "METRIC_KEYS", "simulate_many", "simulate", "track_metrics",
           "track_metrics_many"]

METRIC_KEYS = ("max_cte", "rms_cte", "iae_cte", "rudder_saturation", "min_clearance", "min_clearance_obstacle",
               "collision", "time_to_finish", "finished")

_VEHICLE_KEYS = ("U", "K", "T", "delta_max", "rudder_tau", "rudder_rate")
_GUIDANCE_KEYS = ("lookahead", "ilos_gain", "feedforward", "omega_n", "zeta", "sample_step", "window_back",
                  "window_ahead")
_SIM_KEYS = ("dt", "current", "time_limit_factor", "time_limit_extra", "vehicle")
_SCALAR_BELOW = 48  # "auto" engine: fewer tracks than this run one by one in plain floats (measured crossover)
_FAR = 1e12  # padding centre for tracks with fewer obstacles than the batch's widest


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


def _obstacle_arrays(obstacles: Sequence[Sequence[Obstacle]], n: int):
    m = max((len(o) for o in obstacles), default=0)
    cx = np.full((n, m), _FAR)
    cy = np.full((n, m), _FAR)
    rs = np.zeros((n, m))
    rp = np.zeros((n, m))
    for i, obs in enumerate(obstacles):
        for j, o in enumerate(obs):
            cx[i, j], cy[i, j] = o.center
            rs[i, j] = o.safety_radius
            rp[i, j] = o.radius
    return cx, cy, rs, rp


def _chord_distance(ax, ay, bx, by, cx, cy):
    """Distance (n, m) from centres (cx, cy) (n, m) to the chords a -> b (n,)."""
    dx = (bx - ax)[:, None]
    dy = (by - ay)[:, None]
    qx = cx - ax[:, None]
    qy = cy - ay[:, None]
    L2 = dx * dx + dy * dy
    t = np.clip((qx * dx + qy * dy) / np.where(L2 > 0, L2, 1.0), 0.0, 1.0)
    ex = qx - t * dx
    ey = qy - t * dy
    return np.sqrt(ex * ex + ey * ey)


def simulate_many(paths: Sequence[Path], config: TrackConfig | None = None, *, speeds: Sequence[float] | None = None,
                  obstacles: Sequence[Sequence[Obstacle]] | None = None, starts: np.ndarray | None = None,
                  record: bool = False, engine: str = "auto") -> list[TrackResult]:
    """Simulate one vehicle per path.

    speeds: surge speed U (m/s) per path (default: the vehicle's U). obstacles: per path, the circles the
    clearance is measured to. starts: optional (n, 3) initial poses (x, y, psi) in m, m, rad (default: the
    path's start and start heading); the vehicle then starts trimmed (yaw rate U kappa(0), within the rudder
    limit). record: keep the per-sample history (memory ~ 9 floats per sample per track).
    engine: "vector" (one numpy loop over all tracks at once), "scalar" (``benchmark.tracking_scalar``, one
    track at a time in plain floats, ~20 ms CPU per 300 m track) or "auto" (scalar for fewer than 48
    tracks, the measured crossover; the vectorised loop reaches ~15 ms per track at 64). Both run the same
    algorithm and agree to rounding (tested).
    """
    if engine not in ("auto", "vector", "scalar"):
        raise GuidanceError(f"engine must be 'auto', 'vector' or 'scalar', got {engine!r}")
    cfg = config or TrackConfig()
    v, gd, dt = cfg.vehicle, cfg.guidance, cfg.dt
    gains = cfg.gains
    n = len(paths)
    if n == 0:
        return []
    sp = SampledPaths(paths, step=gd.sample_step, back=gd.window_back, ahead=gd.window_ahead)
    U_all = np.full(n, v.U) if speeds is None else np.asarray(speeds, dtype=float).reshape(n)
    if not np.all(np.isfinite(U_all) & (U_all > 0)):
        raise GuidanceError(f"speeds must be finite and > 0 m/s, got {U_all.tolist()}")
    obstacles = obstacles if obstacles is not None else [()] * n
    if len(obstacles) != n:
        raise GuidanceError(f"got {len(obstacles)} obstacle lists for {n} paths")
    ocx, ocy, ors, orp = _obstacle_arrays(obstacles, n)
    have_obs = ocx.shape[1] > 0
    vx, vy = cfg.current
    limit = cfg.time_limit_factor * sp.length / U_all + cfg.time_limit_extra

    # initial state
    X = np.zeros((N_STATES, n))
    if starts is None:
        X[0], X[1], X[2] = sp.x[sp.base], sp.y[sp.base], sp.heading[sp.base]
    else:
        st = np.asarray(starts, dtype=float)
        if st.shape != (n, 3) or not np.all(np.isfinite(st)):
            raise GuidanceError(f"starts must be a finite (n, 3) array of (x, y, psi), got shape {st.shape}")
        X[0], X[1], X[2] = st[:, 0], st[:, 1], st[:, 2]
    r0 = np.clip(U_all * sp.kappa[sp.base], -v.K * v.delta_max, v.K * v.delta_max)
    X[3], X[4] = r0, r0 / v.K

    # per-track accumulators (full size) and the active subset's working arrays
    max_ye = np.zeros(n)
    int_ye2 = np.zeros(n)
    int_abs = np.zeros(n)
    n_sat = np.zeros(n)
    n_steps = np.zeros(n, dtype=np.int64)
    t_finish = np.full(n, np.nan)
    t_end = np.zeros(n)
    clear_s = np.full((n, ocx.shape[1]), np.inf)
    ids = np.arange(n)
    idx = np.zeros(n, dtype=np.int64)
    idx_far = np.zeros(n, dtype=np.int64)  # furthest sample reached: s* never goes back more than window_back
    yint = np.zeros(n)
    prev_beyond = np.full(n, -np.inf)  # beyond_end at the previous sample
    U, lim = U_all.copy(), limit.copy()
    cx, cy = ocx, ocy
    hist = None
    if record:
        kmax = int(math.floor(limit.max() / dt + 1e-9)) + 2
        hist = {k: np.full((kmax, n), np.nan) for k in ("t", "x", "y", "psi", "r", "delta", "delta_c", "s", "ye",
                                                         "cte")}

    if engine == "scalar" or (engine == "auto" and n < _SCALAR_BELOW):
        for i in range(n):
            res = run_one(sp, i, v, gains, lookahead=gd.lookahead, sigma=gd.ilos_gain, feedforward=gd.feedforward,
                          dt=dt, U=float(U_all[i]), current=(vx, vy), start=tuple(float(q) for q in X[:, i]),
                          limit=float(limit[i]), obstacles=[tuple(o.center.tolist()) for o in obstacles[i]],
                          record=record)
            max_ye[i], int_ye2[i], int_abs[i] = res["max_ye"], res["int_ye2"], res["int_abs"]
            n_sat[i], n_steps[i], t_finish[i], t_end[i] = res["n_sat"], res["n_steps"], res["t_finish"], res["t_end"]
            if obstacles[i]:
                clear_s[i, :len(obstacles[i])] = res["clear"]
            if record:
                for key, val in res["hist"].items():
                    hist[key][:len(val), i] = val
        ids = ids[:0]

    k = 0
    while ids.size:
        t = k * dt
        pr = sp.project(X[0], X[1], idx, ids, idx_far)
        # finished: passed the end plane this step (the first sample cannot finish)
        done = (pr.on_last & (pr.beyond_end >= 0.0)) if k > 0 else np.zeros(ids.size, dtype=bool)
        if done.any():
            pb = prev_beyond[done]
            bn = pr.beyond_end[done]
            # crossing time within the last step, linear in the plane distance (pb < 0 <= bn)
            frac = np.where(pb < 0.0, -pb / np.where(bn - pb > 0, bn - pb, 1.0), 1.0)
            t_finish[ids[done]] = t - dt + dt * np.clip(frac, 0.0, 1.0)
        timeout = (k + 1) * dt > lim + 1e-9
        stop = done | timeout
        if stop.any():
            t_end[ids[stop]] = t
            keep = ~stop
            ids, X, idx, yint, U, lim = ids[keep], X[:, keep], pr.index[keep], yint[keep], U[keep], lim[keep]
            idx_far = np.maximum(idx_far[keep], idx)
            prev_beyond = pr.beyond_end[keep]
            if have_obs:
                cx, cy = cx[keep], cy[keep]
            if not ids.size:
                break
            pr_s, ye, dist = pr.s[keep], pr.ye[keep], pr.dist[keep]
            hd, kap = pr.heading[keep], pr.kappa[keep]
        else:
            idx, prev_beyond = pr.index, pr.beyond_end
            idx_far = np.maximum(idx_far, idx)
            pr_s, ye, dist, hd, kap = pr.s, pr.ye, pr.dist, pr.heading, pr.kappa

        chi_d = los_course(hd, ye, yint, gd.lookahead, gd.ilos_gain)
        dc = rudder_command(chi_d, X[2], X[3], kap, U, gains, v.K, gd.feedforward)
        max_ye[ids] = np.maximum(max_ye[ids], dist)
        int_ye2[ids] += dist * dist * dt
        int_abs[ids] += dist * dt
        n_sat[ids] += np.abs(dc) > v.delta_max
        n_steps[ids] += 1
        if hist is not None:
            for key, val in (("t", t), ("x", X[0]), ("y", X[1]), ("psi", X[2]), ("r", X[3]), ("delta", X[4]),
                             ("delta_c", dc), ("s", pr_s), ("ye", ye), ("cte", np.copysign(dist, ye))):
                hist[key][k, ids] = val
        if gd.ilos_gain > 0.0:
            yint = yint + dt * ilos_rate(ye, yint, gd.lookahead, gd.ilos_gain)
        Xn = rk4_step(X, dc, dt, v, U=U, vx=vx, vy=vy)
        if have_obs:
            d = _chord_distance(X[0], X[1], Xn[0], Xn[1], cx, cy)
            clear_s[ids] = np.minimum(clear_s[ids], d)
        X = Xn
        k += 1

    out = []
    for i in range(n):
        steps = max(int(n_steps[i]), 1)
        dur = steps * dt
        if clear_s.shape[1]:
            cs = float(np.min(clear_s[i] - ors[i])) if obstacles[i] else math.inf
            cp = float(np.min(clear_s[i] - orp[i])) if obstacles[i] else math.inf
        else:
            cs = cp = math.inf
        fin = bool(np.isfinite(t_finish[i]))
        m = {
            "max_cte": float(max_ye[i]),
            "rms_cte": float(math.sqrt(int_ye2[i] / dur)),
            "iae_cte": float(int_abs[i]),
            "rudder_saturation": float(n_sat[i] / steps),
            "min_clearance": cs,
            "min_clearance_obstacle": cp,
            "collision": 1.0 if cp < 0.0 else 0.0,
            "time_to_finish": float(t_finish[i]) if fin else math.nan,
            "finished": 1.0 if fin else 0.0,
        }
        h = None
        if hist is not None:
            rows = int(n_steps[i])
            h = {key: arr[:rows, i].copy() for key, arr in hist.items()}
        out.append(TrackResult(m, float(limit[i]), float(t_end[i]), h))
    return out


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

