"""What the tracking engines share: the prepared inputs of one ``simulate_many`` call (``TrackBatch``) and the
per-track accumulators they fill (``TrackAccumulators``). Units and frames as in ``benchmark.sim.tracking``:
m, s, rad, planning frame (x, y), headings CCW from +x."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from methods.geometry import Path
from scenarios import Obstacle

from .guidance import GuidanceError, GuidanceParams, HeadingGains, SampledPaths
from .vehicle import N_STATES, VehicleParams

__all__ = ["TrackBatch", "TrackAccumulators", "HISTORY_KEYS", "prepare_batch"]

#: the per-sample history a recorded track keeps (see ``TrackResult.history``)
HISTORY_KEYS = ("t", "x", "y", "psi", "r", "delta", "delta_c", "s", "ye", "cte")
_FAR = 1e12  # padding centre for tracks with fewer obstacles than the batch's widest


@dataclass(frozen=True)
class TrackBatch:
    """The inputs of ``n`` tracks, validated: sampled paths ``sp``, vehicle, autopilot gains, guidance, step
    ``dt`` (s), constant current (vx, vy) (m/s), surge speed ``U`` (n,) (m/s), time limit ``limit`` (n,) (s),
    initial states ``X0`` (N_STATES, n), per track its obstacles, and the obstacle arrays (n, m) padded with far
    centres: centres ``ocx``, ``ocy``, safety radii ``ors``, physical radii ``orp`` (m); ``record``: keep the
    per-sample history."""

    sp: SampledPaths
    vehicle: VehicleParams
    gains: HeadingGains
    guidance: GuidanceParams
    dt: float
    current: tuple[float, float]
    U: np.ndarray
    limit: np.ndarray
    X0: np.ndarray
    obstacles: Sequence[Sequence[Obstacle]]
    ocx: np.ndarray
    ocy: np.ndarray
    ors: np.ndarray
    orp: np.ndarray
    record: bool

    @property
    def n(self) -> int:
        return len(self.U)


@dataclass
class TrackAccumulators:
    """Per track (n,): max, integral of the square and integral of the closest-point distance (m, m^2 s, m s),
    control samples with a saturated command, control samples taken, finish time (s, NaN: not finished), end
    of the simulated time (s), min chord distance to each obstacle centre (n, m) (m), and the history arrays
    (samples, n) when recording."""

    max_ye: np.ndarray
    int_ye2: np.ndarray
    int_abs: np.ndarray
    n_sat: np.ndarray
    n_steps: np.ndarray
    t_finish: np.ndarray
    t_end: np.ndarray
    clear: np.ndarray
    hist: dict[str, np.ndarray] | None = field(default=None)

    @classmethod
    def empty(cls, batch: TrackBatch) -> TrackAccumulators:
        n = batch.n
        hist = None
        if batch.record:
            rows = int(math.floor(batch.limit.max() / batch.dt + 1e-9)) + 2
            hist = {k: np.full((rows, n), np.nan) for k in HISTORY_KEYS}
        return cls(np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n, dtype=np.int64),
                   np.full(n, np.nan), np.zeros(n), np.full((n, batch.ocx.shape[1]), np.inf), hist)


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


def prepare_batch(paths: Sequence[Path], config, speeds: Sequence[float] | None,
                  obstacles: Sequence[Sequence[Obstacle]] | None, starts: np.ndarray | None,
                  record: bool) -> TrackBatch:
    """Validate the inputs of ``simulate_many`` and build its batch (``config``: a ``TrackConfig``). The
    vehicle starts at the path's start (or ``starts``, (n, 3) poses x, y, psi) trimmed for the path's initial
    curvature: yaw rate U kappa(0), within the rudder limit."""
    v, gd = config.vehicle, config.guidance
    n = len(paths)
    sp = SampledPaths(paths, step=gd.sample_step, back=gd.window_back, ahead=gd.window_ahead)
    U = np.full(n, v.U) if speeds is None else np.asarray(speeds, dtype=float).reshape(n)
    if not np.all(np.isfinite(U) & (U > 0)):
        raise GuidanceError(f"speeds must be finite and > 0 m/s, got {U.tolist()}")
    obstacles = obstacles if obstacles is not None else [()] * n
    if len(obstacles) != n:
        raise GuidanceError(f"got {len(obstacles)} obstacle lists for {n} paths")
    ocx, ocy, ors, orp = _obstacle_arrays(obstacles, n)
    limit = config.time_limit_factor * sp.length / U + config.time_limit_extra
    X = np.zeros((N_STATES, n))
    if starts is None:
        X[0], X[1], X[2] = sp.x[sp.base], sp.y[sp.base], sp.heading[sp.base]
    else:
        st = np.asarray(starts, dtype=float)
        if st.shape != (n, 3) or not np.all(np.isfinite(st)):
            raise GuidanceError(f"starts must be a finite (n, 3) array of (x, y, psi), got shape {st.shape}")
        X[0], X[1], X[2] = st[:, 0], st[:, 1], st[:, 2]
    r0 = np.clip(U * sp.kappa[sp.base], -v.K * v.delta_max, v.K * v.delta_max)
    X[3], X[4] = r0, r0 / v.K
    return TrackBatch(sp, v, config.gains, gd, config.dt, config.current, U, limit, X, obstacles, ocx, ocy, ors,
                      orp, record)
