"""The physical reference (benchmark.reference) against closed forms, symmetry, a brute-force search, random
feasible paths and the paths of the project's methods; and the leg / leg-hard families."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from benchmark.fidelity import fidelity_metrics, route_criterion, waypoint_distances
from benchmark.metrics import path_metrics
from benchmark.reference import (
    CLEARANCE_TOL,
    KAPPA_RTOL,
    REFERENCE_COLUMNS,
    WITNESS_CLEARANCE,
    Reference,
    ReferenceError,
    reference,
    reference_columns,
)
from benchmark.reference.single import candidates, free_candidates
from benchmark.reference.taut import taut_one, tour_bound
from benchmark.reference.witness import contact_search
from methods import get_method
from scenarios import Obstacle, Scenario, load_case
from scenarios.families import degenerate_names, family_names, generate, make_scenario


def _leg(L=200.0, along=0.5, offset=0.0, kappa=1.0, heading=0.0, radius=5.0, margin=1.0) -> Scenario:
    u = np.array([math.cos(heading), math.sin(heading)])
    n = np.array([-u[1], u[0]])
    c = along * L * u + offset * n
    return Scenario([[0.0, 0.0], (L * u).tolist()], [Obstacle(c, radius, margin)], kappa)


def _relaxed(kappa: float, R: float) -> tuple[float, float]:
    """The turning radius and safety radius of the reference's loosened constraint set."""
    return 1.0 / (kappa * (1.0 + KAPPA_RTOL)), R - CLEARANCE_TOL


# -- closed forms ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("L, kappa", [(200.0, 2.0), (120.0, 1.0), (160.0, 0.5)])
def test_centred_circle_is_tangent_arc_tangent_with_two_dubins_transitions(L, kappa):
    """Circle centred on the leg, R >> 1/kappa. By symmetry the path turns left on A's turning circle
    (centre m1 = (0, rho)) by beta, runs along the inner tangent to the safety circle (centre m2 = (L/2, 0)),
    follows the circle by 2 beta over its top and mirrors down to B. With the line's left normal
    n = (-sin beta, cos beta), m1 lies rho to its left and m2 R to its right: n.(m2 - m1) = -(R + rho), i.e.
    (L/2) sin(beta) + rho cos(beta) = R + rho, so beta = asin((R + rho)/D) - atan2(rho, L/2) with
    D = |(L/2, rho)|, and the tangent is lambda = sqrt(D^2 - (R + rho)^2) long:
    length = 2 lambda + 2 beta (R + rho)."""
    sc = _leg(L, 0.5, 0.0, kappa)
    rho, R = _relaxed(kappa, 6.0)
    D = math.hypot(L / 2, rho)
    beta = math.asin((R + rho) / D) - math.atan2(rho, L / 2)
    lam = math.sqrt(D * D - (R + rho) ** 2)
    expected = 2 * lam + 2 * beta * (R + rho)
    ref = reference(sc)
    assert ref.kind == "exact"
    assert ref.length_ref == pytest.approx(expected, abs=1e-9)
    # the taut string (rho -> 0) is shorter, by less than the two transitions' turning cost
    taut = 2 * math.sqrt((L / 2) ** 2 - R * R) + R * (math.pi - 2 * math.acos(R / (L / 2)))
    assert ref.length_taut == pytest.approx(taut, abs=1e-9)
    assert 0.0 < ref.length_ref - ref.length_taut < 2 * rho * beta


@settings(max_examples=25, deadline=None)
@given(st.floats(80.0, 200.0), st.floats(0.15, 0.85), st.sampled_from([0.2, 0.5, 1.0, 2.0]),
       st.floats(-math.pi, math.pi), st.booleans())
def test_a_circle_tangent_to_the_route_costs_nothing(L, along, kappa, heading, left):
    """A safety circle tangent to the leg: the straight leg itself is the shortest path."""
    sc = _leg(L, along, 6.0 if left else -6.0, kappa, heading)
    ref = reference(sc)
    assert ref.kind == "exact" and ref.length_ref == pytest.approx(L, rel=1e-12)
    assert ref.length_taut == pytest.approx(L, rel=1e-12)


def test_exact_value_tends_to_the_taut_string_as_kappa_grows():
    A, B, c = (0.0, 0.0, 0.0), (150.0, 0.0, 0.0), (60.0, 2.5, 6.0)
    taut = taut_one(A[:2], B[:2], c)
    gaps = []
    for kappa in (1.0, 10.0, 1e2, 1e4, 1e7):
        best = min(k.length for k in candidates(A, B, 1.0 / kappa, c) if k.clearance >= -1e-9)
        gaps.append(best - taut)
    assert all(g >= -1e-9 for g in gaps)
    assert all(a > b for a, b in zip(gaps, gaps[1:], strict=False))  # shrinks with the turning radius
    assert abs(gaps[-1]) < 1e-6


# -- symmetry ----------------------------------------------------------------------------------------------
def _mirror(sc: Scenario) -> Scenario:
    flip = np.array([1.0, -1.0])
    return Scenario(sc.waypoints * flip, [Obstacle(o.center * flip, o.radius, o.margin) for o in sc.obstacles],
                    sc.kappa_max)


def _reverse(sc: Scenario) -> Scenario:
    return Scenario(sc.waypoints[::-1], sc.obstacles, sc.kappa_max)


@settings(max_examples=20, deadline=None)
@given(st.floats(80.0, 200.0), st.floats(0.15, 0.85), st.floats(0.1, 0.95), st.sampled_from([0.2, 0.5, 1.0, 2.0]),
       st.floats(-math.pi, math.pi))
def test_mirrored_and_reversed_scenarios_give_mirrored_references(L, along, off, kappa, heading):
    sc = _leg(L, along, off * 6.0, kappa, heading)
    ref, mir, rev = reference(sc), reference(_mirror(sc)), reference(_reverse(sc))
    assert mir.length_ref == pytest.approx(ref.length_ref, rel=1e-12, abs=1e-9)
    assert rev.length_ref == pytest.approx(ref.length_ref, rel=1e-12, abs=1e-9)
    assert mir.kind == ref.kind == rev.kind
    assert mir.length_taut == pytest.approx(ref.length_taut, rel=1e-12)
    if ref.feasible:
        # the witness of the mirrored scenario is the mirrored witness (the offset breaks the side tie)
        p, q = ref.path.sample(0.5), mir.path.sample(0.5)
        assert p.shape == q.shape
        assert np.max(np.abs(p * [1.0, -1.0] - q)) < 1e-7


# -- a second method: brute force over contact poses, and random feasible paths ------------------------------
def test_exact_values_are_never_beaten_by_a_dense_contact_search():
    """Dubins paths (every word) to and from 360 poses tangent to the circle, joined along it: an
    independent construction of the paths the classes describe, so it can only be longer, and its grid
    makes it at most slightly longer."""
    n = 0
    for sc in generate("leg", 10, seed=3) + generate("leg-hard", 10, seed=3):
        ref = reference(sc)
        if ref.kind != "exact" or "circle0" not in ref.info["winner"]:
            continue
        o = sc.obstacles[0]
        rho, R = _relaxed(sc.kappa_max, o.safety_radius)
        c = (float(o.center[0]), float(o.center[1]), R)
        A = (0.0, 0.0, sc.start_heading)
        B = (*sc.waypoints[-1].tolist(), sc.end_heading)
        brute = contact_search(A, B, rho, c, [c], samples=360)
        free = [k.length for k in free_candidates(A, B, rho, [c]) if k.clearance >= -1e-9]
        best = min([brute[0]] if brute else [] + free)
        assert best >= ref.length_ref - 1e-9
        assert best - ref.length_ref < 1e-4
        n += 1
    assert n >= 12


@settings(max_examples=40, deadline=None)
@given(st.floats(0.0, 1.0), st.floats(-1.0, 1.0), st.floats(-1.2, 1.2), st.integers(0, 29))
def test_random_feasible_paths_are_never_shorter(fx, fy, h, index):
    """A path through a random intermediate pose (the shortest clear Dubins paths to it and from it) is a
    feasible path: the reference is a lower bound on it."""
    sc = make_scenario("leg", 11, index)
    ref = reference(sc)
    o = sc.obstacles[0]
    rho, R = 1.0 / sc.kappa_max, o.safety_radius
    c = (float(o.center[0]), float(o.center[1]), R)
    A, B = (0.0, 0.0, sc.start_heading), (*sc.waypoints[-1].tolist(), sc.end_heading)
    u = (B[0] / math.hypot(B[0], B[1]), B[1] / math.hypot(B[0], B[1]))
    L = math.hypot(B[0], B[1])
    P = (fx * L * u[0] - fy * 3 * R * u[1], fx * L * u[1] + fy * 3 * R * u[0], sc.start_heading + h)
    if math.hypot(P[0] - c[0], P[1] - c[1]) <= R:
        return
    first = [k for k in free_candidates(A, P, rho, [c]) if k.clearance >= 0.0]
    last = [k for k in free_candidates(P, B, rho, [c]) if k.clearance >= 0.0]
    if first and last:
        assert first[0].length + last[0].length >= ref.length_ref - 1e-9


# -- the witness and the methods ---------------------------------------------------------------------------
def _sample():
    return (generate("single", 14, seed=20261212) + generate("leg", 14, seed=20261212)
            + generate("leg-hard", 12, seed=20261212))


@pytest.fixture(scope="module")
def sample_refs():
    return [(sc, reference(sc)) for sc in _sample()]


def test_witness_passes_every_check(sample_refs):
    n = 0
    for sc, ref in sample_refs:
        if not ref.feasible:
            assert ref.path is None
            continue
        n += 1
        m = path_metrics(ref.path, sc)
        assert not (m["kappa_violation"] or m["safety_violation"] or m["collision"] or m["folds"])
        assert m["clearance_safety"] >= WITNESS_CLEARANCE - 1e-9
        assert max(m["start_pos_error"], m["end_pos_error"]) < 1e-9
        assert max(m["start_heading_error"], m["end_heading_error"]) < 1e-9
        assert m["max_position_gap"] < 1e-9 and m["max_heading_jump"] < 1e-9  # G1
        assert m["max_kappa"] <= sc.kappa_max * (1 + 1e-12)
        assert fidelity_metrics(ref.path, sc)["route_following"]
        assert ref.length_ref <= ref.path.length + 1e-9
    assert n >= 30


def _valid(path, sc: Scenario) -> bool:
    """Today's harness flags (benchmark.metrics), the end tolerances and the route-fidelity criterion."""
    m = path_metrics(path, sc)
    crit = route_criterion(sc)
    following = bool(np.all(waypoint_distances(path, sc, crit) <= np.array(crit.tolerances)))
    return (not (m["kappa_violation"] or m["safety_violation"] or m["collision"] or m["folds"])
            and max(m["start_pos_error"], m["end_pos_error"]) <= 1e-3
            and max(m["start_heading_error"], m["end_heading_error"]) <= 1e-3 and following)


def test_reference_is_never_longer_than_a_valid_path_of_any_method(sample_refs):
    counted = 0
    for name in ("g2cbs", "dubins", "dubins-fillet", "convex-bspline"):
        method = get_method(name)
        method.setup()
        for sc, ref in sample_refs:
            res = method.plan(sc)
            if res.status != "ok" or res.path is None:
                continue
            if _valid(res.path, sc):
                assert ref.length_ref <= res.path.length + 1e-9, (name, sc.name)
                counted += 1
    assert counted >= 100


# -- the columns, the infeasible cases, bad input ----------------------------------------------------------
def test_reference_columns():
    sc = _leg(150.0, 0.4, 1.0, 0.5)
    ref = reference(sc)
    cols = reference_columns(sc, ref, "ok", ref.length_ref + 0.25)
    assert set(cols) == set(REFERENCE_COLUMNS)
    assert cols["length_excess"] == pytest.approx(0.25, abs=1e-12)
    assert cols["reference_kind"] == "exact" and cols["reference_feasible"] and not cols["false_infeasible"]
    assert reference_columns(sc, ref, "infeasible", None)["false_infeasible"]
    assert reference_columns(sc, ref, "failed", None)["false_infeasible"]
    assert not reference_columns(sc, ref, "skipped", None)["false_infeasible"]
    assert math.isnan(reference_columns(sc, ref, "infeasible", None)["length_excess"])
    with pytest.raises(ReferenceError, match="Reference"):
        reference_columns(sc, "not a reference", "ok", 1.0)


def test_reference_pickles():
    ref = reference(_leg(150.0, 0.4, 1.0, 0.5))
    back = pickle.loads(pickle.dumps(ref))
    assert back.length_ref == ref.length_ref and back.kind == ref.kind and dict(back.info) == dict(ref.info)
    assert back.path.length == ref.path.length


def test_a_route_end_inside_a_circle_has_no_valid_path():
    sc = make_scenario("degenerate", index=degenerate_names().index("covers-start"))
    ref = reference(sc)
    assert ref.length_ref == math.inf and ref.kind == "exact" and not ref.feasible and ref.path is None
    cols = reference_columns(sc, ref, "infeasible", None)
    assert not cols["false_infeasible"] and math.isnan(cols["length_excess"])


def test_a_closed_route_still_visits_its_waypoints():
    """Start pose = end pose: the free Dubins path has length 0, but the checked waypoints must be visited,
    so the reference is at least the sum of the gaps between the tolerance discs."""
    sc = Scenario([[0.0, 0.0], [50.0, 50.0], [-50.0, 0.0], [0.0, 0.0]], [], 0.5)
    ref = reference(sc)
    assert ref.kind == "bound" and ref.info["winner"] == "tour"
    t1, t2 = route_criterion(sc).tolerances
    gaps = (math.hypot(50, 50) - t1) + (math.hypot(100, 50) - t1 - t2) + (50.0 - t2)
    assert gaps < ref.length_ref <= ref.path.length and ref.feasible


def test_bad_input():
    with pytest.raises(ReferenceError, match="Scenario"):
        reference("paper-IV")
    with pytest.raises(ReferenceError, match="corridor"):
        reference(_leg(), corridor=-1.0)
    with pytest.raises(ReferenceError, match="kind"):
        Reference(1.0, "approximate", 1.0, False, None)


def test_paper_iv_has_a_feasible_path():
    """The paper calls case IV infeasible at kappa_max = 0.5; the start's left turning circle (centre (0, 2))
    passes sqrt(8^2 + 2^2) - 2 - 6 = 0.246 m outside the safety circle, so a path exists."""
    sc = load_case("paper-IV")
    ref = reference(sc)
    assert ref.feasible
    room = math.hypot(8.0, 2.0) - 2.0 - 6.0
    tighter = Scenario(sc.waypoints, [Obstacle((8.0, 0.0), 5.0, 1.0 + room - WITNESS_CLEARANCE - 1e-3)], 0.5)
    assert reference(tighter).feasible


def test_tour_bound_is_the_polygon_through_the_discs():
    # a square route with 7 m discs at its two corners: the polygon a -> disc1 -> disc2 -> b, whose points
    # slide 7/sqrt(2) m along the corners' bisectors: 100 - 7/sqrt(2) + ... computed as three segments
    s = 7.0 / math.sqrt(2.0)
    q1, q2 = (100.0 - s, s), (100.0 - s, 100.0 - s)
    poly = math.dist((0, 0), q1) + math.dist(q1, q2) + math.dist(q2, (0, 100))
    got, _ = tour_bound((0.0, 0.0), (0.0, 100.0), [(100.0, 0.0, 7.0), (100.0, 100.0, 7.0)])
    assert got <= poly + 1e-9 and got == pytest.approx(poly, abs=0.5)


# -- the families ------------------------------------------------------------------------------------------
def test_leg_families():
    assert {"leg", "leg-hard"} <= set(family_names())
    legs = generate("leg", 200, seed=4)
    for sc in legs:
        L = sc.route_length
        assert 80.0 <= L <= 200.0 and len(sc.waypoints) == 2 and len(sc.obstacles) == 1
        assert 0.15 <= sc.meta["along_ratio"] <= 0.85 and sc.meta["offset_ratio"] <= 0.95
        assert sc.kappa_max in (0.2, 0.5, 1.0, 2.0)
    assert {sc.kappa_max for sc in legs} == {0.2, 0.5, 1.0, 2.0}
    hard = generate("leg-hard", 100, seed=4)
    for sc in hard:
        o = sc.obstacles[0]
        gap = min(np.hypot(*(w - o.center)) for w in sc.waypoints) - o.safety_radius
        assert 0.2 - 1e-9 <= gap <= 6.0 + 1e-9 and gap == pytest.approx(sc.meta["end_gap"], abs=1e-9)
    assert {sc.meta["near_end"] for sc in hard} == {"start", "end"}
    assert make_scenario("leg-hard", 4, 17) == hard[17]
