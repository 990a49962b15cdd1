"""The errors of G2CBS smoothing: what makes a polyline impossible to smooth at a curvature bound."""

from __future__ import annotations

__all__ = ["AvoidanceInfeasible", "LegTooShortError", "SmoothingError", "UTurnError"]


class SmoothingError(ValueError):
    """A polyline cannot be smoothed by G2CBS at the requested curvature (or the input is not a polyline,
    a curvature bound, a distance: the message says what was wrong and what is allowed)."""


class LegTooShortError(SmoothingError):
    """A leg cannot hold the spirals of its two corners: d_i + d_{i+1} > |W_i W_{i+1}| (m)."""

    def __init__(self, leg: int, needed: float, length: float):
        self.leg, self.needed, self.length = leg, needed, length
        super().__init__(f"leg {leg} ({length:.6g} m) cannot hold its corners' spirals ({needed:.6g} m needed)")


class UTurnError(SmoothingError):
    """A corner turns back on itself (deflection = pi): no finite d smooths it. ``index``: the waypoint,
    when known."""

    def __init__(self, message: str, index: int | None = None):
        self.index = index
        super().__init__(message)


class AvoidanceInfeasible(SmoothingError):
    """The corrected avoidance construction (method ``g2cbs``) cannot fit a certified detour; ``reason``
    says why."""

    def __init__(self, reason: str):
        self.reason = reason
        super().__init__(reason)
