"""A REMUS-100-class vehicle for the closed-loop tracking check: planar kinematics, Nomoto yaw, rudder.

Frame: the planning frame (metres, heading psi in rad CCW from +x). State per vehicle, in this order:

    x, y   position (m)
    psi    heading (rad, not wrapped: it is integrated continuously)
    r      yaw rate (rad/s), positive turning left
    delta  rudder angle (rad), signed so that delta > 0 turns left (r -> K delta in steady state)

Equations (constant surge speed U, optional constant current (vx, vy) in the planning frame):

    x'     = U cos(psi) + vx
    y'     = U sin(psi) + vy
    psi'   = r
    r'     = (K delta - r) / T                                  first-order Nomoto model, T r' + r = K delta
    delta' = clip((sat(delta_c) - delta) / tau, -rate, rate)    rudder lag tau (s), optional rate limit

with the command saturated at +-delta_max: sat(delta_c) = clip(delta_c, -delta_max, delta_max). ``tau = 0``
means an ideal actuator (delta = sat(delta_c) at once). The steady turn at full rudder has yaw rate
K delta_max, so the tightest circle the vehicle can fly has radius ``R_min = U / (K delta_max)`` (m).

The two declared parameter sets (both overridable with ``VehicleParams.with_`` or ``get_vehicle(name, **kw)``):

* ``REMUS100``: Nomoto model identified from Fossen's REMUS 100 model at U = 1.67 m/s: K = 0.42 1/s,
  T = 0.35 s, rudder limit 15 deg, rudder time constant 0.1 s. R_min = 1.67 / (0.42 * 0.2618) = 15.2 m
  (the shared anchors quote "about 20 m at 15 deg" for the full model; this first-order model turns
  tighter, and the benchmark uses the model's own value).
* ``FOSSEN``: Fossen's design values K = 0.25 1/s, T = 1 s (same U, rudder): a slower vehicle,
  R_min = 25.5 m.

Everything here is vectorised: states are arrays of shape (5, n) for n vehicles, parameters scalars or
arrays of shape (n,).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

__all__ = ["VehicleError", "VehicleParams", "REMUS100", "FOSSEN", "PARAMETER_SETS", "get_vehicle",
           "derivatives", "rk4_step", "N_STATES"]

N_STATES = 5  # x, y, psi, r, delta


class VehicleError(ValueError):
    """Invalid vehicle parameters."""


@dataclass(frozen=True)
class VehicleParams:
    """A vehicle: surge speed ``U`` (m/s), Nomoto gain ``K`` (1/s) and time constant ``T`` (s), rudder limit
    ``delta_max`` (rad), rudder time constant ``rudder_tau`` (s, 0 = ideal) and rudder rate limit
    ``rudder_rate`` (rad/s, inf = none)."""

    name: str = "custom"
    U: float = 1.67
    K: float = 0.42
    T: float = 0.35
    delta_max: float = math.radians(15.0)
    rudder_tau: float = 0.1
    rudder_rate: float = math.inf

    def __post_init__(self):
        def positive(field: str, allow_zero: bool = False, allow_inf: bool = False):
            v = getattr(self, field)
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise VehicleError(f"vehicle parameter {field!r} must be a number, got {v!r}")
            ok = (v >= 0.0 if allow_zero else v > 0.0) and (math.isfinite(v) or (allow_inf and v == math.inf))
            if not ok:
                rng = ">= 0" if allow_zero else "> 0"
                fin = " (inf allowed)" if allow_inf else " and finite"
                raise VehicleError(f"vehicle parameter {field!r} must be {rng}{fin}, got {v!r}")
            object.__setattr__(self, field, float(v))

        for f in ("U", "K", "T"):
            positive(f)
        positive("delta_max")
        if self.delta_max >= math.pi / 2:
            raise VehicleError(f"rudder limit delta_max must be below pi/2 rad, got {self.delta_max!r}")
        positive("rudder_tau", allow_zero=True)
        positive("rudder_rate", allow_inf=True)

    @property
    def min_turn_radius(self) -> float:
        """Radius (m) of the steady turn at full rudder: U / (K delta_max)."""
        return self.U / (self.K * self.delta_max)

    @property
    def max_curvature(self) -> float:
        """Largest steady-turn curvature (1/m) the vehicle can fly: K delta_max / U."""
        return self.K * self.delta_max / self.U

    def with_(self, **changes) -> VehicleParams:
        """A copy with some parameters changed (validated)."""
        unknown = set(changes) - {f.name for f in dataclasses.fields(self)}
        if unknown:
            raise VehicleError(f"unknown vehicle parameter(s) {sorted(unknown)}; allowed: "
                               f"{[f.name for f in dataclasses.fields(self)]}")
        return dataclasses.replace(self, **changes)


REMUS100 = VehicleParams(name="remus100", U=1.67, K=0.42, T=0.35, delta_max=math.radians(15.0),
                         rudder_tau=0.1)
FOSSEN = VehicleParams(name="fossen", U=1.67, K=0.25, T=1.0, delta_max=math.radians(15.0), rudder_tau=0.1)
PARAMETER_SETS: dict[str, VehicleParams] = {"remus100": REMUS100, "fossen": FOSSEN}


def get_vehicle(vehicle: str | VehicleParams = "remus100", **overrides) -> VehicleParams:
    """A declared parameter set by name (``remus100``, ``fossen``) or a given one, with ``overrides``."""
    if isinstance(vehicle, VehicleParams):
        base = vehicle
    elif isinstance(vehicle, str) and vehicle in PARAMETER_SETS:
        base = PARAMETER_SETS[vehicle]
    else:
        raise VehicleError(f"vehicle must be one of {sorted(PARAMETER_SETS)} or a VehicleParams, got {vehicle!r}")
    return base.with_(**overrides) if overrides else base


def derivatives(X: np.ndarray, delta_c: np.ndarray, U, K, T, tau, rate, vx=0.0, vy=0.0) -> np.ndarray:
    """Time derivative of the state ``X`` (5, n) under the held, already saturated rudder command
    ``delta_c`` (n,) in rad. ``tau`` must be > 0 here (an ideal rudder is handled by ``rk4_step``)."""
    psi, r, delta = X[2], X[3], X[4]
    out = np.empty_like(X)
    out[0] = U * np.cos(psi) + vx
    out[1] = U * np.sin(psi) + vy
    out[2] = r
    out[3] = (K * delta - r) / T
    d = (delta_c - delta) / tau
    out[4] = np.minimum(np.maximum(d, -rate), rate) if rate != math.inf else d
    return out


def rk4_step(X: np.ndarray, delta_c: np.ndarray, dt: float, v: VehicleParams, U=None, vx=0.0, vy=0.0
             ) -> np.ndarray:
    """One classical Runge-Kutta step of ``dt`` s with the rudder command held (zero-order hold).

    ``U`` (m/s, scalar or (n,)) overrides ``v.U`` (the scenario's speed). Returns the new state (5, n).
    """
    U = v.U if U is None else U
    delta_c = np.minimum(np.maximum(delta_c, -v.delta_max), v.delta_max)  # saturation, held over the step
    if v.rudder_tau == 0.0:  # ideal actuator: the rudder is the saturated command over the whole step
        X = X.copy()
        X[4] = delta_c
        tau, rate = 1.0, 0.0  # with rate 0 the rudder derivative is exactly 0
    else:
        tau, rate = v.rudder_tau, v.rudder_rate
    args = (delta_c, U, v.K, v.T, tau, rate, vx, vy)
    k1 = derivatives(X, *args)
    k2 = derivatives(X + (0.5 * dt) * k1, *args)
    k3 = derivatives(X + (0.5 * dt) * k2, *args)
    k4 = derivatives(X + dt * k3, *args)
    return X + (dt / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
