"""LocalLinearInverse: exact recovery of a linear inverse, limits, partial_fit, saving."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.exceptions import NotFittedError

from local_procrustes.babbling import LocalLinearInverse

W_TRUE = np.array([[1.0, 2.0, -0.5], [0.5, -1.0, 0.25]])  # (d=2, m=3)
B_TRUE = np.array([0.1, -0.2, 0.3])


def _data(n=500, seed=0):
    X = np.random.default_rng(seed).uniform(-1, 1, (n, 2))
    return X, X @ W_TRUE + B_TRUE


def test_recovers_a_linear_inverse_exactly():
    # One map (radius 10 >> data), no forgetting. Its solution is
    # T = (A0 + Ad)^-1 (A0 T0 + Ad T*), so T - T* = (A0 + Ad)^-1 A0 (T0 - T*): with
    # A0 = 1e-10 diag(sigma^2, sigma^2, 1) (sigma = 5) and Ad ~ n E[z z^T] >= 500 / 3 * 0.9,
    # the bias is below 25e-10 / 150 * |T0 - T*| ~ 1e-10; rounding adds ~1e-13.
    X, Q = _data()
    model = LocalLinearInverse(radius=10.0, forgetting=1.0, prior_strength=1e-10).fit(X, Q)
    assert model.n_models_ == 1
    Xt, Qt = _data(100, seed=1)
    np.testing.assert_allclose(model.predict(Xt), Qt, atol=1e-9)
    np.testing.assert_allclose(model.coefs_[0, :2], W_TRUE, atol=1e-9)


def test_many_local_maps_blend_to_the_same_linear_inverse():
    # Every map that sees samples spanning its neighbourhood converges to the same T*,
    # and a normalised blend of equal linear maps is that map.
    X, Q = _data(4000)
    model = LocalLinearInverse(radius=0.3, forgetting=1.0, prior_strength=1e-10).fit(X, Q)
    assert model.n_models_ > 10
    Xt, _ = _data(100, seed=1)
    np.testing.assert_allclose(model.predict(Xt * 0.8), (Xt * 0.8) @ W_TRUE + B_TRUE, atol=1e-6)


def test_partial_fit_in_chunks_equals_fit():
    X, Q = _data(300)
    a = LocalLinearInverse(radius=0.4).fit(X, Q)
    b = LocalLinearInverse(radius=0.4)
    for i in range(0, 300, 70):
        b.partial_fit(X[i : i + 70], Q[i : i + 70])
    np.testing.assert_array_equal(a.predict(X), b.predict(X))


def test_zero_weight_samples_do_not_train():
    X, Q = _data(200)
    w = np.ones(200)
    w[100:] = 0.0
    a = LocalLinearInverse(radius=10.0).fit(X, Q, sample_weight=w)
    b = LocalLinearInverse(radius=10.0).fit(X[:100], Q[:100])
    np.testing.assert_array_equal(a.predict(X), b.predict(X))


def test_predictions_within_joint_limits():
    X, Q = _data(200)
    limits = [[-0.5, 0.5], [-1.0, 1.0], [0.0, 0.2]]
    model = LocalLinearInverse(radius=0.5, joint_limits=limits).fit(X, Q)
    P = model.predict(np.random.default_rng(3).uniform(-3, 3, (300, 2)))
    lim = np.array(limits)
    assert np.all(P >= lim[:, 0]) and np.all(P <= lim[:, 1])


def test_save_load_predicts_bit_for_bit_and_keeps_learning(tmp_path):
    X, Q = _data(300)
    model = LocalLinearInverse(radius=0.4, joint_limits=[[-5, 5]] * 3).fit(X[:200], Q[:200])
    model.save(tmp_path / "inv.npz")
    loaded = LocalLinearInverse.load(tmp_path / "inv.npz")
    np.testing.assert_array_equal(loaded.predict(X), model.predict(X))
    assert loaded.source_columns_ == ["x", "y"] and loaded.target_columns_ == ["q0", "q1", "q2"]
    model.partial_fit(X[200:], Q[200:])
    loaded.partial_fit(X[200:], Q[200:])
    np.testing.assert_array_equal(loaded.predict(X), model.predict(X))


@pytest.mark.parametrize(
    "params, match",
    [
        ({"radius": 0.0}, "radius"),
        ({"forgetting": 1.5}, "forgetting"),
        ({"prior_strength": 0.0}, "prior_strength"),
        ({"joint_limits": [[0, 1]]}, "joint_limits"),
    ],
)
def test_bad_parameters_are_named(params, match):
    X, Q = _data(20)
    with pytest.raises(ValueError, match=match):
        LocalLinearInverse(**params).fit(X, Q)


def test_bad_input_is_named():
    X, Q = _data(20)
    with pytest.raises(NotFittedError):
        LocalLinearInverse().predict(X)
    with pytest.raises(ValueError, match="same number of rows"):
        LocalLinearInverse().fit(X, Q[:5])
    with pytest.raises(ValueError, match="sample_weight"):
        LocalLinearInverse().fit(X, Q, sample_weight=-np.ones(20))
    model = LocalLinearInverse().fit(X, Q)
    with pytest.raises(ValueError, match="feature"):
        model.predict(np.ones((3, 3)))
    with pytest.raises(ValueError, match=r"NaN|infinity"):
        model.predict([[np.nan, 0.0]])
