"""Curvature against the limit: max |kappa| (exact), its ratio to kappa_max, the arc length above the limit
(root-bracketed on each Bézier's parameter) and max |dkappa/ds| inside the pieces.

Units: 1/m, 1/m^2, m.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.optimize import brentq

from methods.geometry import Arc, Bezier, Clothoid, Line, Path

from .context import MetricContext
from .registry import Check, Column, MetricGroup

__all__ = ["GROUP", "kappa_excess_length"]


def _bezier_excess(b: Bezier, kmax: float, samples: int = 128) -> float:
    t = np.linspace(0.0, 1.0, samples + 1)
    f = np.abs(b.curvature_t(t)) - kmax
    if not np.all(np.isfinite(f)):
        return b.length  # a cusp: count the whole piece
    if np.all(f <= 0.0):
        # a peak between samples may still poke above: refine the sampled maxima
        if b.max_abs_curvature() <= kmax:
            return 0.0
        # the geometry's own dense grid (clustered at near-cusps) joined to a finer uniform one; an excess
        # narrower than both is below this measure's resolution and counts as 0
        t = np.unique(np.concatenate([np.linspace(0.0, 1.0, 8 * samples + 1), b._samples_abs("curvature_t")[0]]))
        f = np.abs(b.curvature_t(t)) - kmax

    def g(x: float) -> float:
        return float(abs(b.curvature_t(np.array([x]))[0]) - kmax)

    # boundaries of the above-limit intervals: sign changes of f, refined by Brent's method
    cuts = [0.0]
    above = [bool(f[0] > 0)]
    for i in np.nonzero(np.sign(f[1:]) != np.sign(f[:-1]))[0]:
        if f[i] == 0.0 or f[i + 1] == 0.0:
            r = t[i] if f[i] == 0.0 else t[i + 1]
        else:
            r = brentq(g, t[i], t[i + 1], xtol=1e-14)
        cuts.append(float(r))
        above.append(bool(f[i + 1] > 0))
    cuts.append(1.0)
    s = b.arclength_t(np.array(cuts))
    return float(sum(s[k + 1] - s[k] for k in range(len(above)) if above[k]))


def kappa_excess_length(path: Path, kappa_max: float, rtol: float = 1e-6) -> float:
    """Arc length (m) over which |kappa| > kappa_max * (1 + rtol)."""
    k = kappa_max * (1.0 + rtol)
    total = 0.0
    for p in path.pieces:
        if isinstance(p, Line):
            continue
        if isinstance(p, Arc):
            total += p.length if 1.0 / p.radius > k else 0.0
        elif isinstance(p, Bezier):
            total += _bezier_excess(p, k)
        elif isinstance(p, Clothoid):  # curvature linear in s: closed form
            total += p.curvature_excess_length(k)
        else:  # another piece type: sampled
            s = np.linspace(0.0, p.length, 1025)
            total += p.length * float(np.mean(np.abs(p.curvature_at(s)) > k))
    return total


def _compute(ctx: MetricContext) -> dict[str, Any]:
    kmax = ctx.scenario.kappa_max
    rtol = ctx.settings["kappa_rtol"]
    mk = ctx.path.max_curvature()
    violation = not bool(mk <= kmax * (1.0 + rtol))  # a NaN maximum is a violation
    return {"max_kappa": mk, "kappa_ratio": mk / kmax, "kappa_violation": violation,
            "kappa_excess_length": kappa_excess_length(ctx.path, kmax, rtol) if violation else 0.0,
            "max_kappa_rate": ctx.path.max_curvature_rate()}


GROUP = MetricGroup(
    name="curvature", doc="curvature against kappa_max",
    columns=(Column("max_kappa", "1/m", "float", "max |kappa| over the continuous path (exact)"),
             Column("kappa_ratio", "-", "float", "max_kappa / kappa_max"),
             Column("kappa_violation", "-", "bool", "max_kappa > kappa_max (1 + kappa_rtol); NaN counts",
                    flag="kappa>max"),
             Column("kappa_excess_length", "m", "float", "arc length where |kappa| > kappa_max (1 + kappa_rtol)"),
             Column("max_kappa_rate", "1/m^2", "float", "max |dkappa/ds| inside the pieces (joints excluded)")),
    compute=_compute, settings={"kappa_rtol": 1e-6},
    invalid_reason="kappa", check=Check(false=("kappa_violation",)))
