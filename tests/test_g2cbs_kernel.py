"""The compiled detour design (methods.g2cbs.design_kernel) against its numpy reference (detour._heights_one and
detour._ranking): the same arrays bit for bit, hence the same candidates and the same plans."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from methods import get_method
from methods.g2cbs import design_kernel, detour
from methods.g2cbs.chains import chain_table
from scenarios.families import generate

pytestmark = pytest.mark.skipif(not design_kernel.enabled(), reason="the kernel is switched off")


def both(kappa, circle, xlo, xhi, L, left, right, c2="exact"):
    tab = chain_table(c2)
    assert tab.all_pos  # the one-circle form needs it (design_candidates checks it)
    c = detour._circles([circle])
    i0 = max(int(np.searchsorted(tab.theta, math.atan2(c.top, max(L, 1e-9)))) - 1, 0)
    v = tab.at(kappa, i0)
    rows = detour._rows(v, kappa, c2, xlo, xhi, L, left, right)
    ref = detour._heights_one(v, rows, c)
    hmin, QT, P, J = design_kernel.heights_and_ranking(v, rows, c)
    return ref, detour._ranking(v, rows, ref.hmin, c.top), (hmin, QT, P, J), v


def merge(phi, length):
    return detour.Merge(phi, length, 0.3 * length, 0.2, 0.1)


@settings(max_examples=80, deadline=None)
@given(kappa=st.floats(0.05, 3.0), xc=st.floats(-5.0, 60.0), yc=st.floats(-4.0, 4.0), R=st.floats(0.2, 8.0),
       L=st.floats(5.0, 200.0), lo=st.floats(0.0, 0.4), hi=st.floats(0.6, 1.0),
       left=st.none() | st.floats(-2.5, 2.5), right=st.none() | st.floats(-2.5, 2.5))
def test_kernel_equals_reference(kappa, xc, yc, R, L, lo, hi, left, right):
    lm = None if left is None else merge(left, 0.7 * L)
    rm = None if right is None else merge(right, 0.9 * L)
    ref, rank, (hmin, QT, P, J), v = both(kappa, (xc, yc, R), lo * L, hi * L, L, lm, rm)
    assert np.array_equal(hmin, ref.hmin)
    assert J.dtype == rank.dtype == np.float32 and np.array_equal(J, rank)
    for t in range(0, len(v.d), 7):
        assert detour._one_bounds(v, QT, P)(t) == ref.x1_bounds(t)


def test_kernel_covers_the_circle_below_the_leg_and_infeasible_angles():
    """A circle reaching below the leg (the tangent case of the climb bound) and angles where the climb line
    cuts the circle (hmin = inf): both branches give the reference's values."""
    ref, rank, (hmin, _, P, J), _ = both(0.5, (20.0, -1.5, 3.0), 0.0, 40.0, 40.0, None, None)
    assert np.isinf(ref.hmin).any() and np.isfinite(ref.hmin).any()
    assert np.array_equal(hmin, ref.hmin) and np.array_equal(J, rank)
    assert np.isinf(J).any()


def test_plans_equal_with_and_without_kernel(monkeypatch):
    """Whole g2cbs plans (waypoints and info) are identical with the kernel and with the numpy reference."""
    m = get_method("g2cbs")
    scenarios = generate("single", 25, 7) + generate("lawnmower", 3, 7)
    fast = [m.plan(s) for s in scenarios]
    monkeypatch.setenv("UUVBENCH_NO_KERNEL", "1")
    assert not design_kernel.enabled()
    slow = [m.plan(s) for s in scenarios]
    for a, b in zip(fast, slow, strict=True):
        assert (a.status, a.message) == (b.status, b.message)
        if a.success:
            assert a.info["waypoints"] == b.info["waypoints"]
            assert np.array_equal(a.path.point_at(np.linspace(0, a.path.length, 50)),
                                  b.path.point_at(np.linspace(0, b.path.length, 50)))
