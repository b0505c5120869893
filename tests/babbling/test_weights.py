"""The direction and efficiency weights match their formulas (Rolf et al. 2010)."""

from __future__ import annotations

import numpy as np
import pytest

from local_procrustes.babbling import _kernels, direction_weight, efficiency_weight


def test_direction_weight_formula():
    # 0.5 (1 + cos angle): along 1, orthogonal 0.5, opposite 0, 60 degrees 0.75.
    dx_star = np.array([[1.0, 0.0]] * 4)
    dx = np.array([[2.0, 0.0], [0.0, 3.0], [-1.0, 0.0], [0.5, np.sqrt(3) / 2]])
    np.testing.assert_allclose(direction_weight(dx, dx_star), [1.0, 0.5, 0.0, 0.75], atol=1e-15)
    assert direction_weight([0.0, 0.0], [1.0, 0.0]) == 0.0


def test_efficiency_weight_formula():
    dx = np.array([[0.3, 0.4], [0.0, 0.0], [1.0, 0.0]])
    dq = np.array([[1.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.0, 0.0]])
    np.testing.assert_allclose(efficiency_weight(dx, dq), [0.5, 0.0, 0.0], atol=1e-15)
    assert efficiency_weight([0.0, 1.0], [2.0, 0.0]) == 0.5


def test_the_babbling_step_uses_their_product():
    rng = np.random.default_rng(0)
    for _ in range(20):
        x, xp, xs, xsp = rng.normal(size=(4, 3))
        q, qp = rng.normal(size=(2, 5))
        expected = direction_weight(x - xp, xs - xsp) * efficiency_weight(x - xp, q - qp)
        assert _kernels.step_weight(x, xp, xs, xsp, q, qp) == pytest.approx(expected, rel=1e-12)


def test_bad_shapes_are_named():
    with pytest.raises(ValueError, match="same shape"):
        direction_weight(np.ones((2, 2)), np.ones((3, 2)))
    with pytest.raises(ValueError, match="rows"):
        efficiency_weight(np.ones((2, 2)), np.ones((3, 4)))
