"""The Clothoid piece against closed forms (Fresnel integrals, arcs, lines), dense sampling and its own
invariants (curvature linear in s, unit speed, exact maxima and excess length)."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad
from scipy.special import fresnel

from benchmark.metrics import kappa_excess_length
from methods.geometry import Arc, Clothoid, GeometryError, Line, Path
from methods.geometry.clothoid import SERIES_TAIL, SERIES_TERMS


def fresnel_point(x0, y0, t0, k0, dk, s):
    """z(s) from the Fresnel integrals C, S (dk != 0): theta = phi + sign(dk) (pi/2) u^2 with
    u = sqrt(|dk|/pi) (t + k0/dk), phi = t0 - k0^2 / (2 dk). An independent closed form."""
    a = math.sqrt(abs(dk) / math.pi)
    sg = 1.0 if dk > 0 else -1.0
    phi = t0 - k0 * k0 / (2.0 * dk)
    s1, c1 = fresnel(a * (s + k0 / dk))
    s0, c0 = fresnel(a * (k0 / dk))
    dc, ds = c1 - c0, s1 - s0
    return np.array([x0 + (math.cos(phi) * dc - sg * math.sin(phi) * ds) / a,
                     y0 + (math.sin(phi) * dc + sg * math.cos(phi) * ds) / a])


params = st.tuples(
    st.floats(-50, 50), st.floats(-50, 50), st.floats(-math.pi, math.pi),
    st.floats(-1.0, 1.0), st.floats(-0.2, 0.2), st.floats(0.5, 25.0))


def test_series_bound():
    assert SERIES_TAIL < 2.0 ** -60 and 10 < SERIES_TERMS < 60


@settings(max_examples=60, deadline=None)
@given(params)
def test_points_match_fresnel(pr):
    x0, y0, t0, k0, dk, L = pr
    if abs(dk) < 0.02 or abs(k0 / dk) > 30:  # keep the Fresnel form well conditioned (it is the reference)
        dk = 0.05 if dk >= 0 else -0.05
        k0 = max(min(k0, 1.0), -1.0)
    c = Clothoid((x0, y0), t0, k0, dk, L)
    for s in np.linspace(0.0, L, 9):
        np.testing.assert_allclose(c.point_at(s)[0], fresnel_point(x0, y0, t0, k0, dk, s), rtol=0, atol=1e-9)


def test_arc_and_line_limits():
    arc = Arc.from_pose((1.0, 2.0), 0.4, -0.5, 12.0)
    c = Clothoid((1.0, 2.0), 0.4, -0.5, 0.0, 12.0)
    s = np.linspace(0.0, 12.0, 41)
    np.testing.assert_allclose(c.point_at(s), arc.point_at(s), rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.cos(c.heading_at(s) - arc.heading_at(s)), 1.0, atol=1e-14)
    line = Line((0.0, 0.0), (30.0 * math.cos(2.0), 30.0 * math.sin(2.0)))
    c = Clothoid((0.0, 0.0), 2.0, 0.0, 0.0, 30.0)
    np.testing.assert_allclose(c.point_at(s * 2.5), line.point_at(s * 2.5), rtol=0, atol=1e-12)


def test_tiny_rate_is_the_arc_plus_its_first_order_term():
    # dk = 1e-9: the Fresnel form cancels (its argument is k0 / sqrt(dk) ~ 1e4); the series does not. To first
    # order in dk the clothoid is the arc plus dz(s) = integral_0^s i (dk t^2 / 2) e^{i k0 t} dt (by quadrature),
    # with a remainder of order (dk s^3)^2 ~ 1e-12 m here
    L, k0, dk = 20.0, 0.5, 1e-9
    c = Clothoid((0.0, 0.0), 0.0, k0, dk, L)
    arc = Arc.from_pose((0.0, 0.0), 0.0, k0, L)
    for s in (3.0, 11.0, 20.0):
        re = quad(lambda t: -0.5 * dk * t * t * math.sin(k0 * t), 0, s, epsabs=1e-16, limit=200)[0]
        im = quad(lambda t: 0.5 * dk * t * t * math.cos(k0 * t), 0, s, epsabs=1e-16, limit=200)[0]
        dev = c.point_at(s)[0] - arc.point_at(s)[0]
        assert np.hypot(*dev) > 1e-9  # the rate is seen (dk s^3 / 6 is 4.5e-9 m at s = 3 m)
        np.testing.assert_allclose(dev, [re, im], rtol=0, atol=1e-11)


@settings(max_examples=40, deadline=None)
@given(params)
def test_curvature_heading_and_speed(pr):
    x0, y0, t0, k0, dk, L = pr
    c = Clothoid((x0, y0), t0, k0, dk, L)
    s = np.linspace(0.0, L, 201)
    np.testing.assert_allclose(c.curvature_at(s), k0 + dk * s, rtol=0, atol=1e-12)
    # heading = theta0 + k0 s + dk s^2/2, and the finite-difference tangent of the points agrees
    th = t0 + k0 * s + 0.5 * dk * s * s
    np.testing.assert_allclose(np.cos(c.heading_at(s) - th), 1.0, atol=1e-12)
    h = 1e-5
    sm = np.clip(s, h, L - h)
    d = (c.point_at(sm + h) - c.point_at(sm - h)) / (2 * h)
    np.testing.assert_allclose(np.hypot(*d.T), 1.0, atol=1e-6)  # unit speed: s is arc length
    np.testing.assert_allclose(np.cos(np.arctan2(d[:, 1], d[:, 0]) - c.heading_at(sm)), 1.0, atol=1e-10)
    # length: the polyline through dense points approaches L from below, short by about step^2/24 times the
    # integral of kappa^2 (a chord of length step on a curve of curvature kappa misses step^3 kappa^2 / 24)
    pts = c.point_at(np.linspace(0, L, 4001))
    chord = float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))
    step = L / 4000
    deficit = step * step / 24 * (k0 * k0 * L + k0 * dk * L * L + dk * dk * L ** 3 / 3)
    assert L - 1.05 * deficit - 1e-9 * L <= chord <= L + 1e-9
    assert c.max_abs_curvature() == pytest.approx(max(abs(k0), abs(k0 + dk * L)), abs=1e-15)
    assert c.max_abs_curvature_rate() == abs(dk)
    assert c.max_abs_curvature() >= np.abs(c.curvature_at(s)).max() - 1e-15


def test_endpoints_against_pyclothoids():
    pyclothoids = pytest.importorskip("pyclothoids")
    rng = np.random.default_rng(3)
    for _ in range(50):
        x0, y0 = rng.normal(size=2) * 20
        t0, k0, dk, L = rng.uniform(-3, 3), rng.uniform(-1, 1), rng.uniform(-0.3, 0.3), rng.uniform(0.5, 30)
        ref = pyclothoids.Clothoid.StandardParams(x0, y0, t0, k0, dk, L)
        c = Clothoid((x0, y0), t0, k0, dk, L)
        np.testing.assert_allclose(c.end, [ref.XEnd, ref.YEnd], rtol=0, atol=1e-8)
        assert c.end_curvature == pytest.approx(ref.KappaEnd, abs=1e-12)


@settings(max_examples=40, deadline=None)
@given(params, st.floats(-60, 60), st.floats(-60, 60))
def test_distance_against_dense_sampling(pr, px, py):
    x0, y0, t0, k0, dk, L = pr
    c = Clothoid((x0, y0), t0, k0, dk, L)
    p = np.array([x0 + px * 0.3, y0 + py * 0.3])
    s_best, d = c.project(p)
    n = 20001
    ss = np.linspace(0.0, L, n)
    dd = np.hypot(*(c.point_at(ss) - p).T)
    # the exact minimum is below every sample, and above the best sample minus the grid's reach
    assert d <= dd.min() + 1e-12
    assert d >= dd.min() - 0.5 * L / (n - 1) - 1e-12
    assert abs(np.hypot(*(c.point_at(s_best)[0] - p)) - d) <= 1e-12
    # a window gives the minimum over its part only
    lo, hi = 0.25 * L, 0.6 * L
    s_w, d_w = c.project_window(p, lo, hi)
    sw = np.linspace(lo, hi, n)
    dw = np.hypot(*(c.point_at(sw) - p).T)
    assert lo <= s_w <= hi and d_w <= dw.min() + 1e-12 and d_w >= dw.min() - 0.5 * (hi - lo) / (n - 1) - 1e-12


def test_distance_from_the_centre_of_an_arc_is_the_radius():
    c = Clothoid((2.0, 0.0), math.pi / 2, 0.5, 0.0, 3.0)  # arc of radius 2 about the origin
    s, d = c.project((0.0, 0.0))
    assert d == pytest.approx(2.0, abs=1e-12) and 0.0 <= s <= 3.0


def test_excess_length_closed_form():
    c = Clothoid((0.0, 0.0), 0.0, -1.0, 0.2, 10.0)  # kappa from -1 to +1
    # |kappa| > 0.5 on s < 2.5 and s > 7.5
    assert c.curvature_excess_length(0.5) == pytest.approx(5.0, abs=1e-12)
    assert c.curvature_excess_length(1.5) == 0.0
    assert c.curvature_excess_length(0.0) == pytest.approx(10.0, abs=1e-12)
    assert Clothoid((0, 0), 0, 0.3, 0.0, 4.0).curvature_excess_length(0.2) == 4.0
    # the harness's measure uses it, and agrees with a dense count
    path = Path([c])
    s = np.linspace(0, 10, 200001)
    dense = 10.0 * np.mean(np.abs(c.curvature_at(s)) > 0.5 * (1 + 1e-6))
    assert kappa_excess_length(path, 0.5) == pytest.approx(dense, abs=1e-3)
    with pytest.raises(GeometryError, match=">= 0"):
        c.curvature_excess_length(-1.0)


def test_in_a_path_with_exact_joints_and_maxima():
    c = Clothoid((0.0, 0.0), 0.0, 0.0, 0.1, 5.0)
    end, th, k = c.end, c.end_heading, c.end_curvature
    arc = Arc.from_pose(end, th, k, 3.0)
    path = Path([Line((-5.0, 0.0), (0.0, 0.0)), c, arc])
    j = path.joints()
    assert max(abs(x.position_gap) for x in j) < 1e-12
    assert max(abs(x.heading_jump) for x in j) < 1e-12 and max(abs(x.curvature_jump) for x in j) < 1e-12
    assert path.max_curvature() == pytest.approx(0.5, abs=1e-15)
    assert path.max_curvature_rate() == pytest.approx(0.1, abs=1e-15)
    assert path.length == pytest.approx(13.0, abs=1e-12)


def test_bad_input_and_pickling():
    for bad in [dict(length=0.0), dict(length=-1.0), dict(rate=math.nan), dict(curvature=math.inf),
                dict(start=(0.0, math.nan)), dict(start=(1.0, 2.0, 3.0)), dict(heading=True)]:
        kw = dict(start=(0.0, 0.0), heading=0.0, curvature=0.1, rate=0.01, length=5.0) | bad
        with pytest.raises(GeometryError):
            Clothoid(**kw)
    c = Clothoid((1.0, 2.0), 0.3, 0.1, -0.02, 7.0)
    c2 = pickle.loads(pickle.dumps(c))
    assert c2.params == c.params
    np.testing.assert_array_equal(c2.point_at([0.0, 3.0, 7.0]), c.point_at([0.0, 3.0, 7.0]))
