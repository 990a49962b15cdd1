"""The clothoid-g2 peer (methods.peers.clothoid): exact G2 paths, route following, the fit's geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest

import methods
from methods.g2cbs import smooth
from methods.geometry import Clothoid, Line
from methods.peers import clothoid as peers_clothoid
from methods.peers.route import checked
from scenarios import Obstacle, Scenario, make_scenario

pyclothoids = pytest.importorskip("pyclothoids")


def _assert_g2_exact_safe(path, sc):
    joints = path.joints()
    assert max((j.position_gap for j in joints), default=0.0) <= 1e-9
    assert max((abs(j.heading_jump) for j in joints), default=0.0) <= 1e-9
    assert max((abs(j.curvature_jump) for j in joints), default=0.0) <= 1e-6 * sc.kappa_max
    assert path.max_curvature() <= sc.kappa_max * (1 + 1e-6)
    if sc.obstacles:
        exact = path.clearance(sc.obstacles)
        assert exact >= -1e-9
        pts = path.sample(0.05)
        dense = min(float(np.min(np.hypot(*(pts - o.center).T))) - o.safety_radius for o in sc.obstacles)
        assert exact <= dense + 1e-12  # the exact minimum is below every sample
    np.testing.assert_allclose(path.start, sc.waypoints[0], atol=1e-9)
    np.testing.assert_allclose(path.end, sc.waypoints[-1], atol=1e-7)
    W = sc.waypoints
    w = max((o.safety_radius for o in sc.obstacles), default=1.0 / sc.kappa_max)
    for i in range(1, len(W) - 1):
        if checked(W[i], sc):
            cut = smooth(W[i - 1:i + 2], sc.kappa_max).min_distance(W[i])
            assert path.min_distance(W[i]) <= cut + w + 1e-6


def test_straight_route_gives_the_straight_path():
    r = methods.get_method("clothoid-g2").plan(Scenario([[0.0, 0.0], [80.0, 0.0]], [], kappa_max=0.5))
    assert r.status == "ok"
    assert len(r.path.pieces) == 1 and isinstance(r.path.pieces[0], Line)
    assert r.path.length == pytest.approx(80.0, abs=1e-12)


def test_paths_are_g2_exact_safe_and_follow_the_route():
    m = methods.get_method("clothoid-g2")
    scs = [make_scenario("single", seed=20261212, index=i) for i in range(12)]
    scs += [make_scenario("multi", seed=20261212, index=i) for i in range(2)]
    n_ok = 0
    for sc in scs:
        r = m.plan(sc)
        assert r.status in ("ok", "failed"), r.message
        if r.status != "ok":
            assert "designs" in r.message
            continue
        n_ok += 1
        _assert_g2_exact_safe(r.path, sc)
        assert any(isinstance(p, Clothoid) for p in r.path.pieces)
    assert n_ok >= 12


def test_fit_matches_pyclothoids_and_is_g2():
    a, b = (0.0, 0.0, 0.0, 0.0), (20.0, 3.0, 0.2, 0.1)
    fit = peers_clothoid.fit_g2(pyclothoids, a, b)
    ref = pyclothoids.SolveG2(*a, *b)
    assert len(fit) == 3
    for mine, theirs in zip(fit, ref, strict=True):
        np.testing.assert_allclose(mine.end, [theirs.XEnd, theirs.YEnd], atol=1e-9)
        assert mine.end_curvature == pytest.approx(theirs.KappaEnd, abs=1e-12)
    for p, q in zip(fit[:-1], fit[1:], strict=True):
        assert np.hypot(*(p.end - q.start)) < 1e-9
        assert abs(math.remainder(p.end_heading - q.start_heading, 2 * math.pi)) < 1e-12
        assert abs(p.end_curvature - q.start_curvature) < 1e-12
    assert fit[0].start_curvature == 0.0 and fit[-1].end_curvature == pytest.approx(0.1, abs=1e-12)
    # a pose on top of the start with the opposite heading has no finite fit
    assert peers_clothoid.fit_g2(pyclothoids, a, (0.0, 0.0, math.pi, 0.0)) is None


def test_unsolvable_reports_why():
    # a 1 km turning radius: no detour within kappa_max clears the circle on a 100 m route
    sc = Scenario([[0.0, 0.0], [100.0, 0.0]], [Obstacle((50.0, 0.0), 5.0, 1.0)], kappa_max=1e-3)
    r = methods.get_method("clothoid-g2").plan(sc)
    assert r.status == "failed" and "exceeded kappa_max" in r.message


def test_missing_pyclothoids_reports_error_with_install_hint(monkeypatch):
    import builtins

    real = builtins.__import__

    def fake(name, *args, **kw):
        if name == "pyclothoids":
            raise ImportError("No module named 'pyclothoids'")
        return real(name, *args, **kw)

    monkeypatch.setattr(builtins, "__import__", fake)
    r = methods.get_method("clothoid-g2").plan(make_scenario("single", seed=20261212, index=0))
    assert r.status == "error" and "pip install pyclothoids" in r.message
