"""Scenario families: reproducible from (family, seed, index), within their declared ranges, strata right."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scenarios import Scenario, ScenarioError, case_names
from scenarios.families import (
    degenerate_names,
    family_names,
    family_size,
    generate,
    get_family,
    make_scenario,
    scenario_seed,
)

RANDOM = ("single", "lawnmower", "multi")


def _deflections(W):
    d = np.diff(W, axis=0)
    h = np.arctan2(d[:, 1], d[:, 0])
    return np.abs((np.diff(h) + math.pi) % (2 * math.pi) - math.pi)


def _leg_frame(W, leg, c):
    a, b = W[leg], W[leg + 1]
    L = float(np.hypot(*(b - a)))
    u = (b - a) / L
    t = float(np.dot(c - a, u))
    off = float(u[0] * (c - a)[1] - u[1] * (c - a)[0])
    return t, off, L


@settings(max_examples=25, deadline=None)
@given(family=st.sampled_from(RANDOM), seed=st.integers(0, 2**31), index=st.integers(0, 500))
def test_rebuilt_alone_equals_member_of_generated_list(family, seed, index):
    one = make_scenario(family, seed, index)
    again = make_scenario(family, seed, index)
    assert one == again and one.meta == again.meta
    assert one.meta["scenario_seed"] == scenario_seed(family, seed, index)
    assert one.name == f"{family}-{index:05d}"


def test_generate_matches_make_scenario_and_seeds_differ():
    sc = generate("single", 12, seed=3)
    assert [make_scenario("single", 3, i) for i in range(12)] == sc
    other = generate("single", 12, seed=4)
    assert all(a != b for a, b in zip(sc, other, strict=True))
    assert len({s.meta["scenario_seed"] for s in sc}) == 12


def test_single_within_declared_ranges_and_strata_consistent():
    for sc in generate("single", 200, seed=11):
        W = sc.waypoints
        assert 2 <= len(W) <= 5
        assert np.all((sc.leg_lengths >= 40.0) & (sc.leg_lengths <= 150.0))
        defl = np.degrees(_deflections(W))
        assert np.all((defl >= 15.0 - 1e-9) & (defl <= 120.0 + 1e-9))
        assert len(sc.obstacles) == 1
        ob = sc.obstacles[0]
        assert (ob.radius, ob.margin) == (5.0, 1.0)
        assert sc.kappa_max in (0.5, 1.0)
        m = sc.meta
        t, off, L = _leg_frame(W, m["obstacle_leg"], ob.center)
        assert 0.0 <= t <= L and abs(off) < ob.safety_radius
        assert m["offset_ratio"] == pytest.approx(abs(off) / 6.0, abs=1e-9)
        assert m["end_distance"] == pytest.approx(min(t, L - t), abs=1e-9)
        assert m["kappa_rs"] == pytest.approx(sc.kappa_max * 6.0)
        # the route never crosses itself (so a path that does is flagged as a fold for its own doing)
        P = W
        for i in range(len(P) - 1):
            for j in range(i + 2, len(P) - 1):
                A = np.array([P[i + 1] - P[i], P[j] - P[j + 1]]).T
                if abs(np.linalg.det(A)) > 1e-12:
                    s, t = np.linalg.solve(A, P[j] - P[i])
                    assert not (0 <= s <= 1 and 0 <= t <= 1)
        # no waypoint inside the safety circle (that case belongs to the degenerate family)
        assert np.min(np.hypot(*(W - ob.center).T)) >= ob.safety_radius - 1e-9


def test_kappa_drawn_from_the_whole_set():
    ks = {sc.kappa_max for sc in generate("single", 60, seed=2)}
    assert ks == {0.5, 1.0}


def test_overrides_apply_and_unknown_names_raise():
    sc = generate("single", 20, seed=5, kappa_set=[0.25], n_waypoints=3, leg_length=[70, 80], radius=2.0)
    assert {s.kappa_max for s in sc} == {0.25}
    assert all(len(s.waypoints) == 3 for s in sc)
    assert all(np.all((s.leg_lengths >= 70) & (s.leg_lengths <= 80)) for s in sc)
    assert all(s.obstacles[0].radius == 2.0 for s in sc)
    with pytest.raises(ScenarioError, match="allowed"):
        make_scenario("single", 0, 0, wobble=3)
    with pytest.raises(ScenarioError, match="unknown scenario family"):
        make_scenario("nope", 0, 0)
    with pytest.raises(ScenarioError):
        make_scenario("degenerate", 0, 0, radius=3)


def test_lawnmower_turns_are_right_angles():
    for sc in generate("lawnmower", 40, seed=9):
        W = sc.waypoints
        assert 6 <= len(W) <= 12 and len(W) % 2 == 0
        assert np.allclose(np.degrees(_deflections(W)), 90.0)
        lanes, transits = sc.leg_lengths[0::2], sc.leg_lengths[1::2]
        assert np.allclose(lanes, lanes[0]) and 60 <= lanes[0] <= 150
        assert np.all((transits >= 10) & (transits <= 40))
        assert len(sc.obstacles) == get_family("lawnmower").defaults["n_obstacles"]


def test_multi_has_two_or_three_disjoint_obstacles():
    counts = set()
    for sc in generate("multi", 60, seed=13):
        counts.add(len(sc.obstacles))
        obs = sc.obstacles
        for i in range(len(obs)):
            for j in range(i + 1, len(obs)):
                d = np.hypot(*(obs[i].center - obs[j].center))
                assert d >= obs[i].safety_radius + obs[j].safety_radius - 1e-9
    assert counts == {2, 3}


def test_degenerate_family_named_valid_and_as_described():
    names = degenerate_names()
    assert len(names) >= 20 and len(set(names)) == len(names)
    assert family_size("degenerate") == len(names)
    sc = {s.name: s for s in generate("degenerate")}
    assert set(sc) == set(names) and all(isinstance(s, Scenario) for s in sc.values())
    for s in sc.values():
        s.validate()
    # obstacle tangent: distance from centre to the route equals the safety radius
    t = sc["tangent-route"]
    assert abs(t.obstacles[0].center[1]) == t.obstacles[0].safety_radius
    assert sc["centred-on-route"].obstacles[0].center[1] == 0.0
    for name, k in (("covers-start", 0), ("covers-end", -1)):
        o = sc[name].obstacles[0]
        assert np.hypot(*(sc[name].waypoints[k] - o.center)) < o.safety_radius
    assert math.isclose(_deflections(sc["u-turn"].waypoints)[0], math.pi, rel_tol=1e-12)
    # legs too short for kappa_max: a 90-degree corner needs legs of about 1/kappa at least
    assert np.all(sc["short-legs"].leg_lengths < 1.0 / sc["short-legs"].kappa_max)
    o1, o2 = sc["overlapping-obstacles"].obstacles
    assert np.hypot(*(o1.center - o2.center)) < o1.safety_radius + o2.safety_radius
    assert sc["tiny-kappa"].kappa_max <= 1e-3 and sc["huge-kappa"].kappa_max >= 1e3


def test_fixed_families():
    assert family_size("paper") == len(case_names())
    for i, s in enumerate(generate("paper")):
        assert s.name == case_names()[i]
    assert set(family_names()) >= {"paper", "single", "lawnmower", "multi", "degenerate"}
    with pytest.raises(ScenarioError):
        generate("single")  # a random family needs n


def test_relaxed_constraints_are_labelled_not_silent():
    from scenarios.families import generate

    # ordinary draws relax nothing
    for fam in ("single", "lawnmower", "multi"):
        assert all(s.meta["relaxed"] == "" for s in generate(fam, 30, 5))
    # legs far too long to keep a 1 km end clearance: the obstacle falls back to mid-leg, and says so
    s = generate("single", 1, 5, end_clearance=1e4)[0]
    assert "mid-leg" in s.meta["relaxed"]
