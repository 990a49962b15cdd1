"""Scenario model: a route of waypoints, circular obstacles and the vehicle's curvature limit.

Frame: right-handed planar frame, metres; headings CCW from +x in radians; curvature in 1/m.
Both classes are frozen, validated value objects: arrays are stored read-only, equality and hashing are
by value, and bad input raises ``ScenarioError`` saying what was wrong and what is allowed.

Numbers are ints or floats (Python or numpy); booleans and strings are refused, not converted. Supported
coordinates: within +-``COORD_LIMIT`` = 1e9 m of the origin (there a float's spacing is 1.2e-7 m, still below
the benchmark's 1e-6 m tolerances; translate a scenario given in a larger frame to a local one). A leg must
be longer than ``LEG_RESOLUTION`` = 1e-9 x the coordinates' scale (max |coordinate|, at least 1 m): below
that its direction is round-off.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

__all__ = ["COORD_LIMIT", "LEG_RESOLUTION", "Obstacle", "Scenario", "ScenarioError"]

#: largest |coordinate| (m) a scenario may have
COORD_LIMIT = 1e9
#: shortest leg, relative to the coordinates' scale (max |coordinate|, at least 1 m)
LEG_RESOLUTION = 1e-9


class ScenarioError(ValueError):
    """A scenario or obstacle was built from invalid data."""


def _is_number(x: Any) -> bool:
    """An int or float (Python or numpy), not a bool."""
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, (bool, np.bool_))


def _short(value: Any) -> str:
    r = repr(value)
    return r if len(r) <= 80 else r[:77] + "..."


def _finite_number(value: Any, what: str) -> float:
    if not _is_number(value):
        raise ScenarioError(f"{what} must be a real number (int or float), got {_short(value)} "
                            f"({type(value).__name__})")
    try:
        x = float(value)
    except OverflowError:
        raise ScenarioError(f"{what} is too large for a float, got {_short(value)}") from None
    if not math.isfinite(x):
        raise ScenarioError(f"{what} must be finite, got {_short(value)}")
    return x


def _non_number(value: Any) -> Any:
    """The first leaf of a nested sequence that is not a real number (None when all are)."""
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "iuf":
            return None
        value = value.tolist()
    if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple)):
        return None if _is_number(value) else value
    for v in value:
        bad = _non_number(v)
        if bad is not None:
            return bad
    return None


def _frozen_array(value: Any, shape_desc: str, what: str) -> np.ndarray:
    bad = _non_number(value)
    if bad is not None:
        raise ScenarioError(f"{what} must be {shape_desc} of real numbers, got {_short(bad)} "
                            f"({type(bad).__name__}) in {_short(value)}")
    try:
        a = np.array(value, dtype=float)
    except OverflowError:
        raise ScenarioError(f"{what} hold a number too large for a float: {_short(value)}") from None
    except (TypeError, ValueError):
        raise ScenarioError(f"{what} must be {shape_desc} of real numbers, got {_short(value)}") from None
    a.flags.writeable = False
    return a


def _check_range(a: np.ndarray, what: str) -> None:
    if not np.all(np.isfinite(a)):
        raise ScenarioError(f"{what} must be finite, got {_short(a.tolist())}")
    big = float(np.max(np.abs(a))) if a.size else 0.0
    if big > COORD_LIMIT:
        raise ScenarioError(f"{what} must lie within +-{COORD_LIMIT:g} m of the origin (float spacing beyond "
                            f"it exceeds the 1e-6 m tolerances); got |coordinate| = {big:.6g} m: translate the "
                            "scenario to a local frame")


class Obstacle:
    """A circular obstacle: ``center`` (x, y) in metres, physical ``radius`` > 0 m and a safety ``margin``
    >= 0 m. The vehicle must keep outside the safety circle of radius ``safety_radius = radius + margin``."""

    __slots__ = ("center", "radius", "margin")

    def __init__(self, center, radius: float, margin: float = 0.0):
        c = _frozen_array(center, "a point (x, y)", "obstacle centre")
        if c.shape != (2,):
            raise ScenarioError(f"obstacle centre must be a point (x, y) in metres, got shape {c.shape}")
        _check_range(c, "obstacle centre")
        r = _finite_number(radius, "obstacle radius")
        if r <= 0.0:
            raise ScenarioError(f"obstacle radius must be > 0 m, got {r}")
        m = _finite_number(margin, "obstacle margin")
        if m < 0.0:
            raise ScenarioError(f"obstacle margin must be >= 0 m, got {m}")
        if r + m > COORD_LIMIT:
            raise ScenarioError(f"obstacle safety radius (radius + margin) must be <= {COORD_LIMIT:g} m, got "
                                f"{r + m:.6g} m")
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
        _check_range(w, "waypoints")
        legs = np.hypot(*np.diff(w, axis=0).T)
        floor = LEG_RESOLUTION * max(float(np.max(np.abs(w))), 1.0)
        if np.any(legs <= floor):
            k = int(np.argmax(legs <= floor))
            what = "coincide" if legs[k] == 0.0 else f"are {legs[k]:.3g} m apart"
            raise ScenarioError(f"waypoints {k} and {k + 1} {what}: every leg must be longer than {floor:.3g} m "
                                f"({LEG_RESOLUTION:g} x the coordinates' scale)")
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
            raise ScenarioError(f"name must be a string, got {_short(name)}")
        if meta is not None and not isinstance(meta, Mapping):
            raise ScenarioError(f"meta must be a mapping of labels (or None), got {_short(meta)} "
                                f"({type(meta).__name__})")
        if meta and not all(isinstance(key, str) for key in meta):
            raise ScenarioError(f"meta keys must be strings, got {sorted(map(repr, meta))}")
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
    def from_dict(cls, d: Mapping[str, Any], source: str = "scenario description",
                  extra: Iterable[str] = ()) -> Scenario:
        """A scenario from a mapping with ``waypoints``, ``kappa_max`` and optional ``obstacles`` (each
        ``{center, radius, margin}``), ``name``, ``speed``, ``meta``; ``extra`` names further keys the
        caller reads itself (a case file's text fields). Every problem raises ``ScenarioError`` naming
        ``source`` and the field."""
        if not isinstance(d, Mapping):
            raise ScenarioError(f"{source} must be a mapping, got {type(d).__name__}")
        allowed = {"waypoints", "kappa_max", "obstacles", "name", "speed", "meta", *extra}
        unknown = sorted(set(d) - allowed)
        if unknown:
            raise ScenarioError(f"{source}: unknown field(s) {unknown}; allowed: {sorted(allowed)}")
        missing = [k for k in ("waypoints", "kappa_max") if k not in d]
        if missing:
            raise ScenarioError(f"{source} lacks the field(s) {missing}")
        raw = d.get("obstacles", [])
        if not isinstance(raw, (list, tuple)):
            raise ScenarioError(f"{source}: obstacles must be a list of {{center, radius, margin}}, got "
                                f"{_short(raw)}")
        obs = []
        for i, o in enumerate(raw):
            where = f"{source}: obstacle {i}"
            if not isinstance(o, Mapping):
                raise ScenarioError(f"{where} must be a mapping with center, radius and optional margin, got "
                                    f"{_short(o)}")
            bad = sorted(set(o) - {"center", "radius", "margin"})
            if bad or "center" not in o or "radius" not in o:
                raise ScenarioError(f"{where} needs center and radius (and optional margin), got fields "
                                    f"{sorted(o)}")
            try:
                obs.append(Obstacle(o["center"], o["radius"], o.get("margin", 0.0)))
            except ScenarioError as e:
                raise ScenarioError(f"{where}: {e}") from None
        try:
            return cls(d["waypoints"], obs, d["kappa_max"], d.get("name", ""), d.get("speed", 1.67), d.get("meta"))
        except ScenarioError as e:
            raise ScenarioError(f"{source}: {e}") from None


def _rebuild_scenario(w, obs, k, name, speed, meta):
    return Scenario(w, obs, k, name, speed, meta)
