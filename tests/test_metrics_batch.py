"""Metric groups whose per-piece loops became batched (continuity's singular points, the route's total
turning) against the per-piece forms they replace: the same values on random and near-cusp paths."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from benchmark.metrics.continuity import _bezier_singular, singular_points
from benchmark.metrics.route import total_turning
from methods.geometry import Arc, Bezier, Line, Path

coord = st.floats(-50, 50, allow_nan=False)
ctrl = st.lists(st.tuples(coord, coord), min_size=4, max_size=4)


def _pieces(polys, n_cusp: int, eps: float) -> list:
    out = []
    for k, P in enumerate(polys):
        P = np.array(P, dtype=float)
        if len(np.unique(P, axis=0)) < 2:
            continue
        if k < n_cusp:  # inner control points swapped towards each other: a near-cusp (or an exact one)
            m = 0.5 * (P[1] + P[2])
            P[1], P[2] = m + eps * (P[1] - m), m - eps * (P[1] - m)
        out.append(Bezier(P))
    return out


def _turning_piece_by_piece(path: Path, samples: int = 256) -> float:
    """The former loop: each Bézier's tangent-angle variation from its own arrays."""
    total = 0.0
    for p in path.pieces:
        if isinstance(p, Arc):
            total += abs(p.sweep)
        elif isinstance(p, Bezier):
            d = p.d1_t(np.linspace(0.0, 1.0, samples + 1))
            total += float(np.sum(np.abs(np.diff(np.unwrap(np.arctan2(d[:, 1], d[:, 0]))))))
    return total + sum(abs(j.heading_jump) for j in path.joints())


@given(st.lists(ctrl, min_size=1, max_size=8), st.integers(0, 4), st.sampled_from([0.0, 1e-12, 1e-6, 1e-2]))
@settings(max_examples=80, deadline=None)
def test_singular_points_and_turning_equal_the_per_piece_forms(polys, n_cusp, eps):
    pieces = _pieces(polys, n_cusp, eps)
    if not pieces:
        return
    pieces = [Line([-10.0, -10.0], [-5.0, -10.0]), *pieces, Arc([100.0, 0.0], 5.0, 0.0, 1.0)]
    path = Path(pieces)
    assert singular_points(path) == sum(_bezier_singular(p) for p in pieces if isinstance(p, Bezier))
    assert total_turning(path) == _turning_piece_by_piece(path)


def test_an_exact_cusp_is_singular_and_a_smooth_piece_is_not():
    cusp = Bezier([[0.0, 0.0], [2.0, 1.0], [0.0, 1.0], [2.0, 0.0]])
    smooth = Bezier([[0.0, 0.0], [1.0, 0.0], [2.0, 1.0], [3.0, 1.0]])
    assert singular_points(Path([smooth])) == 0
    assert singular_points(Path([cusp, smooth.translated([2.0, 0.0])])) == 1
