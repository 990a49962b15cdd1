"""The printed steps (g2cbs-paper) on the paper's five cases: outcome beside the paper's claim.

Clearances are regression figures, not passes on avoidance: the printed steps are known to cut into the
safety circle (docs/paper-cases.md).
"""

import numpy as np
import pytest

from methods import get_method
from scenarios import load_case

# case: (status, W3 removed, failed check, clearance to the safety circle (m), as measured)
FOUND = {
    "paper-I": ("ok", False, None, -0.825923),
    "paper-II": ("ok", True, None, -0.879534),
    "paper-III": ("ok", False, None, -0.825923),
    "paper-IV": ("infeasible", False, 31, None),
    "paper-V": ("ok", False, None, -3.101650),
}


@pytest.mark.parametrize("name", sorted(FOUND))
def test_printed_steps_on_paper_cases(name):
    s = load_case(name)
    r = get_method("g2cbs-paper").plan(s)
    status, removed, check, clearance = FOUND[name]
    assert r.status == status, r.message
    assert r.info["removed_w3"] is removed
    assert r.info["failed_check"] == check
    if status == "ok":
        path = r.path
        assert path.max_curvature() <= s.kappa_max * (1 + 1e-9)
        assert path.max_curvature() >= s.kappa_max * (1 - 1e-6)
        o = s.obstacles[0]
        measured = path.min_distance(o.center) - o.safety_radius
        assert measured == pytest.approx(clearance, abs=1e-6)
        assert np.allclose(path.start, s.waypoints[0]) and np.allclose(path.end, s.waypoints[-1])
        for j in path.joints():
            assert j.position_gap < 1e-9 and abs(j.heading_jump) < 1e-9 and abs(j.curvature_jump) < 1e-9
        k = len(r.info["intermediate_waypoints"])
        assert k == (3 if removed else 4)


def test_paper_claims_beside_outcomes():
    # I, III, V feasible; II with W3 removed; IV infeasible at 0.5 by its stated check
    claims = {n: load_case(n).meta["claim"] for n in FOUND}
    assert "infeasible" in claims["paper-IV"] and "W3 removed" in claims["paper-II"]
    m = get_method("g2cbs-paper")
    assert m.plan(load_case("paper-IV")).status == "infeasible"
    assert m.plan(load_case("paper-V")).status == "ok"


def test_rounded_c2_option_reproduces_printed_gap():
    from methods.g2cbs import C2_EXACT, C2_PAPER, smooth_corners

    s = load_case("paper-I")
    r = get_method("g2cbs-paper", c2="paper").plan(s)
    corners = smooth_corners(r.info["waypoints"], s.kappa_max, c2="paper")
    # each corner's two spirals are consecutive pieces; their joint carries the printed gap, in closed form
    # 2 d cos(gamma/2) (c2p - c2) / (c2p + 6) ~ 1.9e-4 d cos(gamma/2); every other joint is closed
    expected = sorted(2 * c.d * np.cos(c.gamma / 2) * (C2_PAPER - C2_EXACT) / (C2_PAPER + 6) for c in corners)
    gaps = sorted(j.position_gap for j in r.path.joints())
    spiral_gaps = gaps[-len(corners):]
    assert spiral_gaps == pytest.approx(expected, rel=1e-6)
    assert all(g < 1e-9 for g in gaps[:-len(corners)])
    assert r.path.max_curvature() <= s.kappa_max * (1 + 1e-3)


def test_case_figure_is_drawn(tmp_path):
    from benchmark.report.casefig import plot_case

    out = tmp_path / "paper-I.png"
    res = plot_case("paper-I", out, methods=["g2cbs-paper", "g2cbs"])
    assert res["g2cbs-paper"].status == "ok" and res["g2cbs"].status == "ok"
    assert out.stat().st_size > 20_000  # a real two-panel PNG, not an empty canvas
