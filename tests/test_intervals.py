"""The report's intervals: Wilson, Newcombe's paired difference, the seeded bootstrap median."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import norm

from benchmark.report.intervals import StatsError, bootstrap_median, paired_share_diff, wilson

Z = norm.ppf(0.975)


def test_wilson_closed_forms():
    # k = 0: the upper end is z^2 / (n + z^2); k = n: the lower end is n / (n + z^2)
    for n in (1, 10, 137):
        assert wilson(0, n).low == 0.0 and wilson(0, n).high == pytest.approx(Z * Z / (n + Z * Z), rel=1e-12)
        assert wilson(n, n).high == 1.0 and wilson(n, n).low == pytest.approx(n / (n + Z * Z), rel=1e-12)
    # k = n/2: centred on 1/2, half width z sqrt(n/4 + z^2/4) / (n + z^2)
    w = wilson(50, 100)
    half = Z * math.sqrt(100 / 4 + Z * Z / 4) / (100 + Z * Z)
    assert w.estimate == 0.5 and w.low == pytest.approx(0.5 - half) and w.high == pytest.approx(0.5 + half)
    assert math.isnan(wilson(0, 0).estimate) and wilson(0, 0).empty


@given(st.integers(1, 400).flatmap(lambda n: st.tuples(st.integers(0, n), st.just(n))))
@settings(max_examples=200)
def test_wilson_contains_the_share_and_is_the_score_test_inversion(kn):
    k, n = kn
    w = wilson(k, n)
    assert 0 <= w.low <= w.estimate <= w.high <= 1
    # the ends are where the score statistic |p - q| / sqrt(q (1 - q) / n) equals z (a second method)
    for q in (w.low, w.high):
        if 0 < q < 1:
            assert abs(k / n - q) / math.sqrt(q * (1 - q) / n) == pytest.approx(Z, rel=1e-9)


def test_bad_counts_raise():
    with pytest.raises(StatsError, match="0 <= k <= n"):
        wilson(5, 3)
    with pytest.raises(StatsError, match="alpha"):
        wilson(1, 3, alpha=1.5)
    with pytest.raises(StatsError, match="equal length"):
        paired_share_diff([True], [True, False])
    with pytest.raises(StatsError, match="resamples"):
        bootstrap_median([1.0, 2.0], resamples=0)


def test_paired_difference_of_identical_or_shifted_runs():
    a = np.array([True] * 30 + [False] * 10)
    same = paired_share_diff(a, a)
    # phi = 1: each end is the asymmetry of the Wilson interval, |(u - p) - (p - l)|
    w = wilson(30, 40)
    asym = abs((w.high - w.estimate) - (w.estimate - w.low))
    assert same.estimate == 0.0 and same.low == pytest.approx(-asym) and same.high == pytest.approx(asym)
    # 10 units go from valid to invalid: d = -10/40, and the interval excludes 0
    b = a.copy()
    b[:10] = False
    d = paired_share_diff(a, b)
    assert d.estimate == pytest.approx(-0.25) and d.high < 0 and d.low > -1
    # swapping the runs mirrors the interval
    m = paired_share_diff(b, a)
    assert m.estimate == pytest.approx(0.25) and m.low == pytest.approx(-d.high) and m.high == pytest.approx(-d.low)


def test_paired_interval_with_no_correlation_is_the_unpaired_newcombe_square_root_rule():
    # A and B independent in the table (phi = 0): the ends are d -/+ sqrt((p2-l2)^2 + (u1-p1)^2) etc.
    a = np.array([True, True, False, False] * 25)
    b = np.array([True, False, True, False] * 25)
    d = paired_share_diff(a, b)
    w1, w2 = wilson(50, 100), wilson(50, 100)
    assert d.low == pytest.approx(-math.hypot(w2.estimate - w2.low, w1.high - w1.estimate))
    assert d.high == pytest.approx(math.hypot(w2.high - w2.estimate, w1.estimate - w1.low))


def test_paired_interval_covers_the_true_difference_about_95_percent_of_the_time():
    rng = np.random.default_rng(7)
    n, reps, hits = 80, 1500, 0
    # correlated pairs: P(a)=0.8, P(b)=0.7, both from one uniform (strong positive correlation)
    for _ in range(reps):
        u = rng.random(n)
        v = np.where(rng.random(n) < 0.3, rng.random(n), u)
        a, b = u < 0.8, v < 0.7
        iv = paired_share_diff(a, b)
        hits += iv.low <= -0.1 <= iv.high
    assert 0.925 <= hits / reps <= 0.975


def test_bootstrap_median_is_seeded_and_covers():
    x = np.arange(101, dtype=float)
    a, b = bootstrap_median(x, seed=3), bootstrap_median(x, seed=3)
    assert a == b and a.estimate == 50.0 and a.low < 50 < a.high
    assert bootstrap_median([4.0]).low == bootstrap_median([4.0]).high == 4.0
    assert bootstrap_median([math.nan, 1.0, 3.0]).estimate == 2.0
    assert bootstrap_median([]).empty
    rng = np.random.default_rng(11)
    hits = sum(bootstrap_median(rng.exponential(size=60), seed=i, resamples=400).excludes(math.log(2)) is False
               for i in range(300))
    assert 0.90 <= hits / 300 <= 0.99  # the exponential's median is ln 2
