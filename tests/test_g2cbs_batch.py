"""corner_spirals_batch against the per-corner reference corner_spirals, and its errors."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from methods.g2cbs import SmoothingError, UTurnError, corner_spirals, corner_spirals_batch, peak_curvature
from methods.g2cbs.batch import BLOCK
from methods.geometry import CubicBezier


def random_corners(n: int, seed: int, scale: float = 100.0):
    rng = np.random.default_rng(seed)
    W2 = rng.uniform(-scale, scale, (n, 2))
    a = rng.uniform(-math.pi, math.pi, n)
    g = rng.uniform(0.01, 3.0, n) * rng.choice([-1.0, 1.0], n)
    W1 = W2 - rng.uniform(1.0, 50.0, (n, 1)) * np.column_stack([np.cos(a), np.sin(a)])
    W3 = W2 + rng.uniform(1.0, 50.0, (n, 1)) * np.column_stack([np.cos(a + g), np.sin(a + g)])
    return W1, W2, W3


def ulps(X: np.ndarray, Y: np.ndarray) -> float:
    """Largest |X - Y| in units of the float spacing of the corner's largest coordinate."""
    return float(np.max(np.abs(X - Y)) / np.spacing(max(np.max(np.abs(X)), 1e-300)))


@pytest.mark.parametrize("c2", ["exact", "paper"])
def test_batch_equals_reference_per_corner(c2):
    W1, W2, W3 = random_corners(400, 3)
    B, E = corner_spirals_batch(W1, W2, W3, 0.7, c2)
    assert B.shape == E.shape == (400, 4, 2)
    same = 0
    for i in range(len(W1)):
        b, e = corner_spirals(W1[i], W2[i], W3[i], 0.7, c2)
        assert ulps(b, B[i]) <= 4 and ulps(e, E[i]) <= 4
        same += bool(np.array_equal(b, B[i]) and np.array_equal(e, E[i]))
    assert same >= 0.9 * len(W1)  # the last-bit differences come from the vectorised libm only


@settings(max_examples=60, deadline=None)
@given(st.floats(0.02, 3.1), st.floats(-math.pi, math.pi), st.floats(0.05, 5.0), st.floats(-1e4, 1e4))
def test_batch_joint_and_peak_curvature(gamma, heading, kappa, x0):
    """Independent facts: B0 on the incoming leg at d from W2, B3 = E3, and the Bézier peaks at kappa_max."""
    W2 = np.array([[x0, -0.5 * x0]])
    u = np.array([math.cos(heading), math.sin(heading)])
    v = np.array([math.cos(heading + gamma), math.sin(heading + gamma)])
    L = 10.0 / kappa
    B, E = corner_spirals_batch(W2 - L * u, W2, W2 + L * v, kappa)
    d = float(np.hypot(*(B[0, 0] - W2[0])))
    assert np.allclose((B[0, 0] - W2[0]) / d, -u, atol=1e-9)
    assert np.allclose(B[0, 3], E[0, 3], atol=1e-9 * max(1.0, abs(x0)))
    k = CubicBezier(B[0] - W2[0], W2[0]).curvature_t(np.linspace(0, 1, 201))
    assert np.max(np.abs(k)) == pytest.approx(peak_curvature(gamma, d), rel=1e-6)
    assert peak_curvature(gamma, d) == pytest.approx(kappa, rel=1e-9)


def test_batch_errors():
    W1, W2, W3 = random_corners(5, 1)
    with pytest.raises(SmoothingError, match="shape"):
        corner_spirals_batch(W1[:, 0], W2, W3, 1.0)
    with pytest.raises(SmoothingError, match="same shape"):
        corner_spirals_batch(W1[:4], W2, W3, 1.0)
    bad = W2.copy()
    bad[2, 1] = np.nan
    with pytest.raises(SmoothingError, match="row 2"):
        corner_spirals_batch(W1, bad, W3, 1.0)
    with pytest.raises(SmoothingError, match="kappa"):
        corner_spirals_batch(W1, W2, W3, 0.0)
    straight = W3.copy()
    straight[3] = 2 * W2[3] - W1[3]
    with pytest.raises(SmoothingError, match="corner 3 is straight"):
        corner_spirals_batch(W1, W2, straight, 1.0)
    back = W3.copy()
    back[1] = W1[1]
    with pytest.raises(UTurnError, match="corner 1 is a U-turn"):
        corner_spirals_batch(W1, W2, back, 1.0)
    with pytest.raises(SmoothingError, match="length > 0"):
        corner_spirals_batch(W2, W2, W3, 1.0)
    B, E = corner_spirals_batch(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2)), 1.0)
    assert B.shape == E.shape == (0, 4, 2)


def test_batch_blocks_join_seamlessly():
    """More corners than one block: rows on both sides of the block boundary equal the reference, and an error
    in the second block names its row in the whole input."""
    n = BLOCK + 5
    W1, W2, W3 = random_corners(n, 11)
    B, E = corner_spirals_batch(W1, W2, W3, 1.3)
    for i in (0, BLOCK - 1, BLOCK, n - 1):
        b, e = corner_spirals(W1[i], W2[i], W3[i], 1.3)
        assert ulps(b, B[i]) <= 4 and ulps(e, E[i]) <= 4
    bad = W3.copy()
    bad[BLOCK + 2] = W1[BLOCK + 2]
    with pytest.raises(UTurnError, match=f"corner {BLOCK + 2} is a U-turn"):
        corner_spirals_batch(W1, W2, bad, 1.3)
