"""A forward-looking sonar for the encounter simulation: sector geometry, detection, noisy estimates.

Frame and units: the planning frame (metres, headings in rad CCW from +x). The sonar is fixed to the
vehicle: its field of view is the circular sector with apex at the vehicle's reference point (x, y), axis
along the vehicle's heading psi, half-angle ``half_angle`` theta (rad) and radius ``range`` D (m):

    S = { p : |p - (x, y)| <= D  and  |wrap(atan2(p - (x, y)) - psi)| <= theta }.

Detection: an obstacle is *visible* at a ping when part of its physical disc (centre c, radius r) lies in
S, i.e. when the distance from c to S is <= r. Exact test (``disc_in_sector``): c inside S, or the disc
reaches the boundary of S, which is the two edge segments and the arc; the distance to the arc is
| |c - apex| - D | when the bearing of c is inside the sector (else the arc's nearest point is an end of an
edge segment, already counted). No occlusion, no false alarms, no missed detections: every visible
obstacle is measured at every ping.

Measurements and estimates (``ObstacleTracker``): at each ping each visible obstacle j gives a measurement
(c + sigma n_c, r + sigma n_r) with independent standard normal n (sigma in m; 0 = exact). The k-th
measurement of obstacle j uses the k-th triple of normals of a stream seeded with
``np.random.SeedSequence([seed, j])``, so a run is reproducible and does not depend on when the pings
happen. The estimate of j is the running mean of its measurements (radius floored at ``MIN_RADIUS``), and
the obstacle the planner is told about is that estimate inflated by the true obstacle's margin (the
scenario's declared safety margin): ``Obstacle(c_est, r_est, margin)``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from scenarios import Obstacle

__all__ = ["SonarError", "SonarParams", "ObstacleTracker", "disc_in_sector", "sector_distance", "MIN_RADIUS"]

#: smallest radius (m) an estimate may have (a noisy radius measurement can be <= 0)
MIN_RADIUS = 0.01

_TWO_PI = 2.0 * math.pi


class SonarError(ValueError):
    """Invalid sonar parameters."""


@dataclass(frozen=True)
class SonarParams:
    """Sonar settings: ``range`` D (m) > 0, ``half_angle`` theta (rad) in (0, pi), ``ping_period`` (s) > 0,
    measurement noise ``sigma`` (m, standard deviation of each centre coordinate and of the radius) >= 0
    and the noise stream's ``seed`` (int)."""

    range: float = 60.0
    half_angle: float = math.radians(65.0)
    ping_period: float = 0.25
    sigma: float = 0.0
    seed: int = 0

    def __post_init__(self):
        for f, lo_ok in (("range", False), ("ping_period", False), ("sigma", True)):
            v = getattr(self, f)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or \
                    (v < 0 if lo_ok else v <= 0):
                raise SonarError(f"sonar parameter {f!r} must be a finite number {'>= 0' if lo_ok else '> 0'}"
                                 f" ({'m' if f != 'ping_period' else 's'}), got {v!r}")
            object.__setattr__(self, f, float(v))
        a = self.half_angle
        if isinstance(a, bool) or not isinstance(a, (int, float)) or not (0.0 < a < math.pi):
            raise SonarError(f"sonar half_angle must be in (0, pi) rad, got {a!r}")
        object.__setattr__(self, "half_angle", float(a))
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise SonarError(f"sonar seed must be an integer >= 0, got {self.seed!r}")
        object.__setattr__(self, "seed", int(self.seed))


def _segment_distance(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> float:
    dx, dy = bx - ax, by - ay
    qx, qy = px - ax, py - ay
    L2 = dx * dx + dy * dy
    t = (qx * dx + qy * dy) / L2 if L2 > 0.0 else 0.0
    t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
    ex, ey = qx - t * dx, qy - t * dy
    return math.sqrt(ex * ex + ey * ey)


def sector_distance(x: float, y: float, psi: float, cx: float, cy: float, D: float, theta: float) -> float:
    """Exact distance (m) from the point (cx, cy) to the sector of apex (x, y), axis psi (rad), half-angle
    theta (rad, < pi) and radius D (m); 0 inside."""
    qx, qy = cx - x, cy - y
    rho = math.hypot(qx, qy)
    if rho == 0.0:
        return 0.0
    off = (math.atan2(qy, qx) - psi + math.pi) % _TWO_PI - math.pi
    inside_angle = abs(off) <= theta
    if inside_angle and rho <= D:
        return 0.0
    best = math.inf
    if inside_angle:
        best = rho - D  # nearest point on the arc (rho > D here)
    for s in (-1.0, 1.0):  # the two edge segments from the apex
        a = psi + s * theta
        best = min(best, _segment_distance(cx, cy, x, y, x + D * math.cos(a), y + D * math.sin(a)))
    return best


def disc_in_sector(x: float, y: float, psi: float, cx: float, cy: float, r: float, D: float, theta: float) -> bool:
    """Whether part of the disc (centre (cx, cy), radius r, m) lies in the sonar sector (see the module doc)."""
    dx, dy = cx - x, cy - y
    reach = D + r
    if dx * dx + dy * dy > reach * reach:  # quick reject: out of range whatever the bearing
        return False
    return sector_distance(x, y, psi, cx, cy, D, theta) <= r


class ObstacleTracker:
    """What the vehicle knows of the true ``obstacles``: which were seen, their current estimates, and the
    ping bookkeeping. ``ping(x, y, psi)`` measures every visible obstacle and returns their indices."""

    def __init__(self, obstacles: Sequence[Obstacle], sonar: SonarParams):
        self.obstacles = tuple(obstacles)
        self.sonar = sonar
        m = len(self.obstacles)
        self._true = [(float(o.center[0]), float(o.center[1]), float(o.radius)) for o in self.obstacles]
        self._sum = [[0.0, 0.0, 0.0] for _ in range(m)]
        self.count = [0] * m  # measurements taken of each obstacle
        self.first_seen: list[float | None] = [None] * m  # time (s) of each obstacle's first detection
        self.first_range: list[float] = [math.nan] * m  # range (m) to its physical circle then
        self._rng = [np.random.default_rng(np.random.SeedSequence([sonar.seed, j])) for j in range(m)] \
            if sonar.sigma > 0 else None

    def ping(self, t: float, x: float, y: float, psi: float) -> list[int]:
        """One ping at time t (s) from pose (x, y, psi): measure the visible obstacles (indices returned)."""
        D, theta, sigma = self.sonar.range, self.sonar.half_angle, self.sonar.sigma
        seen = []
        for j, (cx, cy, r) in enumerate(self._true):
            if not disc_in_sector(x, y, psi, cx, cy, r, D, theta):
                continue
            seen.append(j)
            if self.first_seen[j] is None:
                self.first_seen[j] = t
                self.first_range[j] = max(math.hypot(cx - x, cy - y) - r, 0.0)
            acc = self._sum[j]
            if sigma > 0.0:
                n = self._rng[j].standard_normal(3)
                acc[0] += cx + sigma * float(n[0])
                acc[1] += cy + sigma * float(n[1])
                acc[2] += r + sigma * float(n[2])
            else:
                acc[0] += cx
                acc[1] += cy
                acc[2] += r
            self.count[j] += 1
        return seen

    @property
    def detected(self) -> list[int]:
        """Indices of the obstacles seen at least once, in index order."""
        return [j for j, c in enumerate(self.count) if c > 0]

    def estimate(self, j: int) -> tuple[float, float, float]:
        """Current estimate (cx, cy, r) in m of obstacle j (the mean of its measurements); j must be detected."""
        c = self.count[j]
        if c == 0:
            raise SonarError(f"obstacle {j} has not been detected")
        s = self._sum[j]
        if self.sonar.sigma == 0.0:
            return self._true[j]  # exact: no rounding from the running sum
        return s[0] / c, s[1] / c, max(s[2] / c, MIN_RADIUS)

    def known_obstacle(self, j: int) -> Obstacle:
        """The estimate of obstacle j inflated by its true margin, as the planner sees it."""
        cx, cy, r = self.estimate(j)
        return Obstacle((cx, cy), r, self.obstacles[j].margin)
