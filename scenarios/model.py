"""Scenario model: a route of waypoints, circular obstacles and the vehicle's curvature limit.

Frame: right-handed planar frame, metres; headings CCW from +x in radians; curvature in 1/m.
Both classes are frozen, validated value objects: arrays are stored read-only, equality and hashing are
by value, and bad input raises ``ScenarioError`` saying what was wrong and what is allowed.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

__all__ = ["Obstacle", "Scenario", "ScenarioError"]


class ScenarioError(ValueError):
    """A scenario or obstacle was built from invalid data."""


def _finite_number(value: Any, what: str) -> float:
    if isinstance(value, bool):
        raise ScenarioError(f"{what} must be a real number, got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ScenarioError(f"{what} must be a real number, got {value!r}") from None
    if not math.isfinite(x):
        raise ScenarioError(f"{what} must be finite, got {value!r}")
    return x


def _frozen_array(value: Any, shape_desc: str, what: str) -> np.ndarray:
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ScenarioError(f"{what} must be {shape_desc} of numbers, got {value!r}") from None
    a.flags.writeable = False
    return a


class Obstacle:
    """A circular obstacle: ``center`` (x, y) in metres, physical ``radius`` > 0 m and a safety ``margin``
    >= 0 m. The vehicle must keep outside the safety circle of radius ``safety_radius = radius + margin``."""

    __slots__ = ("center", "radius", "margin")

    def __init__(self, center, radius: float, margin: float = 0.0):
        c = _frozen_array(center, "a point (x, y)", "obstacle centre")
        if c.shape != (2,):
            raise ScenarioError(f"obstacle centre must be a point (x, y) in metres, got shape {c.shape}")
        if not np.all(np.isfinite(c)):
            raise ScenarioError(f"obstacle centre must be finite, got {c.tolist()}")
        r = _finite_number(radius, "obstacle radius")
        if r <= 0.0:
            raise ScenarioError(f"obstacle radius must be > 0 m, got {r}")
        m = _finite_number(margin, "obstacle margin")
        if m < 0.0:
            raise ScenarioError(f"obstacle margin must be >= 0 m, got {m}")
        object.__setattr__(self, "center", c)
        object.__setattr__(self, "radius", r)
        object.__setattr__(self, "margin", m)

    def __setattr__(self, name, value):
        raise AttributeError("Obstacle is immutable")

    @property
    def safety_radius(self) -> float:
        """radius + margin (m): the circle the path must stay outside."""
        return self.radius + self.margin

    def __eq__(self, other) -> bool:
        if not isinstance(other, Obstacle):
            return NotImplemented
        return (self.radius == other.radius and self.margin == other.margin
                and bool(np.array_equal(self.center, other.center)))

    def __hash__(self) -> int:
        return hash((tuple(self.center.tolist()), self.radius, self.margin))

    def __repr__(self) -> str:
        return f"Obstacle(center={self.center.tolist()}, radius={self.radius}, margin={self.margin})"

    def __reduce__(self):
        return (Obstacle, (self.center.tolist(), self.radius, self.margin))

    def to_dict(self) -> dict:
        return {"center": self.center.tolist(), "radius": self.radius, "margin": self.margin}


class Scenario:
    """A planning problem.

    waypoints: (N, 2) route in metres, N >= 2, consecutive waypoints distinct.
    obstacles: circular obstacles (possibly none).
    kappa_max: the vehicle's maximum curvature (1/m) > 0.
    name: a label. speed: the vehicle's constant speed (m/s) > 0, used by tracking.
    meta: free labels (family, seed, strata) carried with the scenario; not part of its identity.
    """

    __slots__ = ("waypoints", "obstacles", "kappa_max", "name", "speed", "_meta")

    def __init__(self, waypoints, obstacles: Iterable[Obstacle] = (), kappa_max: float = 0.5,
                 name: str = "", speed: float = 1.67, meta: Mapping[str, Any] | None = None):
        w = _frozen_array(waypoints, "an (N, 2) array", "waypoints")
        if w.ndim != 2 or w.shape[1] != 2:
            raise ScenarioError(f"waypoints must be an (N, 2) array of (x, y) in metres, got shape {w.shape}")
        if w.shape[0] < 2:
            raise ScenarioError(f"a route needs at least 2 waypoints, got {w.shape[0]}")
        if not np.all(np.isfinite(w)):
            bad = np.argwhere(~np.isfinite(w))[0]
            raise ScenarioError(f"waypoints must be finite; waypoint {bad[0]} is {w[bad[0]].tolist()}")
        legs = np.hypot(*np.diff(w, axis=0).T)
        if np.any(legs <= 0.0):
            k = int(np.argmax(legs <= 0.0))
            raise ScenarioError(f"waypoints {k} and {k + 1} coincide: every leg must have length > 0 m")
        try:
            obs = tuple(obstacles)
        except TypeError:
            raise ScenarioError(f"obstacles must be an iterable of Obstacle, got {obstacles!r}") from None
        for o in obs:
            if not isinstance(o, Obstacle):
                raise ScenarioError(f"obstacles must be Obstacle objects, got {type(o).__name__}")
        k = _finite_number(kappa_max, "kappa_max")
        if k <= 0.0:
            raise ScenarioError(f"kappa_max must be > 0 (1/m), got {k}")
        v = _finite_number(speed, "speed")
        if v <= 0.0:
            raise ScenarioError(f"speed must be > 0 m/s, got {v}")
        if not isinstance(name, str):
            raise ScenarioError(f"name must be a string, got {name!r}")
        object.__setattr__(self, "waypoints", w)
        object.__setattr__(self, "obstacles", obs)
        object.__setattr__(self, "kappa_max", k)
        object.__setattr__(self, "name", name)
        object.__setattr__(self, "speed", v)
        object.__setattr__(self, "_meta", tuple(sorted((meta or {}).items())))

    def __setattr__(self, name, value):
        raise AttributeError("Scenario is immutable")

    @property
    def meta(self) -> dict[str, Any]:
        return dict(self._meta)

    def validate(self) -> None:
        """Check that the invariants established at construction still hold (raises ``ScenarioError``);
        used by methods before planning. Cheap when the object is intact (read-only arrays, sane scalars);
        anything tampered with is re-validated in full."""
        w = self.waypoints
        intact = (isinstance(w, np.ndarray) and not w.flags.writeable and w.ndim == 2 and w.shape[1] == 2
                  and isinstance(self.kappa_max, float) and math.isfinite(self.kappa_max) and self.kappa_max > 0
                  and isinstance(self.speed, float) and math.isfinite(self.speed) and self.speed > 0
                  and isinstance(self.obstacles, tuple)
                  and all(isinstance(o, Obstacle) and not o.center.flags.writeable for o in self.obstacles))
        if not intact:
            Scenario(self.waypoints, self.obstacles, self.kappa_max, self.name, self.speed)
            raise ScenarioError("scenario was modified after construction; scenarios are immutable")

    # -- derived facts -----------------------------------------------------------------------------------
    @property
    def leg_lengths(self) -> np.ndarray:
        return np.hypot(*np.diff(self.waypoints, axis=0).T)

    @property
    def route_length(self) -> float:
        """Length (m) of the polyline through the waypoints."""
        return float(self.leg_lengths.sum())

    @property
    def start_heading(self) -> float:
        """Heading (rad, CCW from +x) of the first leg."""
        (x0, y0), (x1, y1) = self.waypoints[:2].tolist()  # plain floats: planners read this per plan
        return math.atan2(y1 - y0, x1 - x0)

    @property
    def end_heading(self) -> float:
        """Heading (rad, CCW from +x) of the last leg."""
        (x0, y0), (x1, y1) = self.waypoints[-2:].tolist()
        return math.atan2(y1 - y0, x1 - x0)

    def with_(self, **changes) -> Scenario:
        """A copy with some fields replaced (validated again)."""
        fields = {"waypoints": self.waypoints, "obstacles": self.obstacles, "kappa_max": self.kappa_max,
                  "name": self.name, "speed": self.speed, "meta": self.meta}
        fields.update(changes)
        return Scenario(**fields)

    def __eq__(self, other) -> bool:
        if not isinstance(other, Scenario):
            return NotImplemented
        return (bool(np.array_equal(self.waypoints, other.waypoints)) and self.obstacles == other.obstacles
                and self.kappa_max == other.kappa_max and self.name == other.name
                and self.speed == other.speed)

    def __hash__(self) -> int:
        return hash((self.waypoints.tobytes(), self.obstacles, self.kappa_max, self.name, self.speed))

    def __repr__(self) -> str:
        return (f"Scenario(name={self.name!r}, waypoints={self.waypoints.tolist()}, "
                f"obstacles={list(self.obstacles)}, kappa_max={self.kappa_max}, speed={self.speed})")

    def __reduce__(self):
        return (_rebuild_scenario, (self.waypoints.tolist(), self.obstacles, self.kappa_max, self.name,
                                    self.speed, self.meta))

    def to_dict(self) -> dict:
        return {"name": self.name, "waypoints": self.waypoints.tolist(),
                "obstacles": [o.to_dict() for o in self.obstacles], "kappa_max": self.kappa_max,
                "speed": self.speed, "meta": self.meta}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Scenario:
        if not isinstance(d, Mapping):
            raise ScenarioError(f"a scenario description must be a mapping, got {type(d).__name__}")
        try:
            obs = [Obstacle(o["center"], o["radius"], o.get("margin", 0.0)) for o in d.get("obstacles", [])]
            return cls(d["waypoints"], obs, d["kappa_max"], d.get("name", ""), d.get("speed", 1.67),
                       d.get("meta"))
        except KeyError as e:
            raise ScenarioError(f"scenario description lacks the field {e.args[0]!r}") from None
        except (TypeError, AttributeError):
            raise ScenarioError("each obstacle must be a mapping with 'center', 'radius' and optional "
                                "'margin'") from None


def _rebuild_scenario(w, obs, k, name, speed, meta):
    return Scenario(w, obs, k, name, speed, meta)
