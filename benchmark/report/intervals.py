"""Intervals the report and ``uuvbench compare`` put on their numbers.

* ``wilson(k, n)``: the Wilson score interval of a share k/n (Wilson 1927);
* ``paired_share_diff(a, b)``: the difference of two shares measured on the same units (scenario x method
  in both runs) with Newcombe's hybrid score interval for paired data (Newcombe 1998, Stat. Med. 17:2635,
  method 10), built from the two Wilson intervals and the phi correlation of the pairs;
* ``bootstrap_median(x)``: the median and its percentile bootstrap interval (seeded, so a report is the same
  every time it is written).

Every interval is two-sided at confidence ``1 - alpha`` (default 95 %).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.stats import norm

__all__ = ["Interval", "wilson", "paired_share_diff", "bootstrap_median", "StatsError"]


class StatsError(ValueError):
    """Bad input to an interval: counts out of range, an alpha outside (0, 1), unequal pair lengths."""


@dataclass(frozen=True)
class Interval:
    """An estimate with its interval [low, high]; ``n`` is the number of units it is computed from. All NaN
    when n == 0."""

    estimate: float
    low: float
    high: float
    n: int

    @property
    def empty(self) -> bool:
        return self.n == 0

    def excludes(self, value: float) -> bool:
        """Whether ``value`` lies outside the closed interval (False when empty)."""
        return not self.empty and (value < self.low or value > self.high)


def _z(alpha: float) -> float:
    if not (isinstance(alpha, float | int) and 0.0 < alpha < 1.0):
        raise StatsError(f"alpha must be in (0, 1), got {alpha!r}")
    return float(norm.ppf(1.0 - alpha / 2.0))


def wilson(k: int, n: int, alpha: float = 0.05) -> Interval:
    """Share ``k / n`` with its Wilson score interval (both in [0, 1])."""
    if not (0 <= int(k) <= int(n)) or int(k) != k or int(n) != n:
        raise StatsError(f"need integers 0 <= k <= n, got k={k!r}, n={n!r}")
    k, n = int(k), int(n)
    if n == 0:
        return Interval(math.nan, math.nan, math.nan, 0)
    z = _z(alpha)
    p = k / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    low = 0.0 if k == 0 else max(0.0, min(p, centre - half))  # exact ends at 0 and n (no rounding past p)
    high = 1.0 if k == n else min(1.0, max(p, centre + half))
    return Interval(p, low, high, n)


def paired_share_diff(a: Sequence[bool], b: Sequence[bool], alpha: float = 0.05) -> Interval:
    """``share(b) - share(a)`` over pairs (a_i, b_i) of the same units, with Newcombe's paired hybrid score
    interval (his method 10): the Wilson intervals (l1, u1) of share(a) = p1 and (l2, u2) of share(b) = p2,
    and phi, the correlation of the 2x2 table (0 when a margin is empty), give
    low = d - sqrt((p2-l2)^2 - 2 phi (p2-l2)(u1-p1) + (u1-p1)^2),
    high = d + sqrt((u2-p2)^2 - 2 phi (u2-p2)(p1-l1) + (p1-l1)^2), with d = p2 - p1."""
    a = np.asarray(a, dtype=bool)
    b = np.asarray(b, dtype=bool)
    if a.shape != b.shape or a.ndim != 1:
        raise StatsError(f"need two 1-D sequences of equal length, got shapes {a.shape} and {b.shape}")
    n = int(a.size)
    if n == 0:
        return Interval(math.nan, math.nan, math.nan, 0)
    both, only_a, only_b = int(np.sum(a & b)), int(np.sum(a & ~b)), int(np.sum(~a & b))
    neither = n - both - only_a - only_b
    w1, w2 = wilson(both + only_a, n, alpha), wilson(both + only_b, n, alpha)
    p1, p2 = w1.estimate, w2.estimate
    margins = (both + only_a) * (only_b + neither) * (both + only_b) * (only_a + neither)
    phi = (both * neither - only_a * only_b) / math.sqrt(margins) if margins > 0 else 0.0
    d = p2 - p1
    lo_term = (p2 - w2.low) ** 2 - 2 * phi * (p2 - w2.low) * (w1.high - p1) + (w1.high - p1) ** 2
    hi_term = (w2.high - p2) ** 2 - 2 * phi * (w2.high - p2) * (p1 - w1.low) + (p1 - w1.low) ** 2
    return Interval(d, max(-1.0, d - math.sqrt(max(lo_term, 0.0))), min(1.0, d + math.sqrt(max(hi_term, 0.0))), n)


def bootstrap_median(x: Sequence[float], alpha: float = 0.05, resamples: int = 2000, seed: int = 0) -> Interval:
    """The median of ``x`` (NaNs dropped) with the percentile bootstrap interval of ``resamples`` resamples
    drawn with ``numpy.random.default_rng(seed)``. One value: the interval is that value."""
    if int(resamples) != resamples or resamples < 1:
        raise StatsError(f"resamples must be a positive integer, got {resamples!r}")
    _z(alpha)
    v = np.asarray(x, dtype=float)
    v = v[~np.isnan(v)]
    n = int(v.size)
    if n == 0:
        return Interval(math.nan, math.nan, math.nan, 0)
    med = float(np.median(v))
    if n == 1:
        return Interval(med, med, med, 1)
    rng = np.random.default_rng(seed)
    meds = np.empty(int(resamples))
    block = max(1, 2_000_000 // n)  # bound the index array to ~16 MB
    for start in range(0, int(resamples), block):
        stop = min(int(resamples), start + block)
        meds[start:stop] = np.median(v[rng.integers(0, n, size=(stop - start, n))], axis=1)
    lo, hi = np.quantile(meds, [alpha / 2.0, 1.0 - alpha / 2.0])
    return Interval(med, float(lo), float(hi), n)
