"""Inverse-dynamics learners: the subset GP, the nominal model, the semiparametric model."""

import numpy as np
import pytest
from sklearn.exceptions import NotFittedError
from sklearn.utils.estimator_checks import parametrize_with_checks

from local_procrustes.models.dynamics import RigidBodyModel, SemiparametricID, SubsetGP

# A row's weight sets its noise variance and its place in the subsets; it is not a
# repetition count, so weights of 2 and a duplicated row differ (by design).
EXPECTED_FAILED = {
    "check_sample_weight_equivalence_on_dense_data": "weights scale noise, not counts",
}


def _smooth(n, seed):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, (n, 2))
    return X, np.column_stack([np.sin(2 * X[:, 0]) + X[:, 1] ** 2, np.cos(X[:, 0] * X[:, 1])])


def test_subset_gp_learns_a_smooth_function():
    X, Y = _smooth(150, 0)
    Xt, Yt = _smooth(200, 1)
    gp = SubsetGP(n_optimise=100, n_active=150, noise=1e-4, random_state=0).fit(X, Y)
    # Noise-free, 150 points in 2-D, length scales ~1: the posterior mean is accurate to
    # well below 1 % of the outputs' spread (GPML Sec. 2.2; 1e-2 leaves a wide margin).
    assert np.sqrt(np.mean((gp.predict(Xt) - Yt) ** 2)) < 1e-2 * Yt.std()
    assert gp.predict(Xt).shape == (200, 2)
    gp1 = SubsetGP(n_optimise=50, n_active=100, random_state=0).fit(X, Y[:, 0])
    assert gp1.predict(Xt).shape == (200,)


def test_subset_gp_uses_heavy_rows_first_and_is_seeded():
    X, Y = _smooth(120, 2)
    w = np.r_[np.ones(40), np.full(80, 0.1)]
    gp = SubsetGP(n_optimise=30, n_active=40, random_state=0).fit(X, Y, sample_weight=w)
    expected = (X[:40] - gp.x_mean_) / gp.x_scale_
    np.testing.assert_array_equal(gp.X_active_, expected)
    again = SubsetGP(n_optimise=30, n_active=40, random_state=0).fit(X, Y, sample_weight=w)
    np.testing.assert_array_equal(gp.predict(X), again.predict(X))


def test_subset_gp_errors():
    X, Y = _smooth(20, 3)
    with pytest.raises(NotFittedError):
        SubsetGP().predict(X)
    with pytest.raises(ValueError, match="sample_weight"):
        SubsetGP(n_optimise=10, n_active=10).fit(X, Y, sample_weight=np.zeros(20))
    with pytest.raises(ValueError, match="n_active"):
        SubsetGP(n_active=1).fit(X, Y)
    gp = SubsetGP(n_optimise=10, n_active=10).fit(X, Y)
    with pytest.raises(ValueError, match=r"columns|features"):
        gp.predict(np.zeros((3, 5)))


def test_semiparametric_adds_the_nominal_model():
    X, Y = _smooth(60, 4)

    def nominal(Z):
        return Y.mean(0) + 0 * Z[:, :2] + np.column_stack([np.sin(2 * Z[:, 0]), np.zeros(len(Z))])

    model = SemiparametricID(nominal, SubsetGP(n_optimise=40, n_active=60, random_state=0)).fit(
        X, Y
    )
    residual = Y - nominal(X)
    np.testing.assert_allclose(model.predict(X) - nominal(X), model.learner_.predict(X))
    # With the exact model as nominal, the residual learner has nothing left to learn.
    exact = SemiparametricID(lambda Z: _smooth_fn(Z), SubsetGP(n_optimise=20, n_active=60)).fit(
        X, Y
    )
    np.testing.assert_allclose(exact.predict(X), Y, atol=1e-6 * np.abs(Y).max())
    assert residual.shape == Y.shape


def _smooth_fn(X):
    return np.column_stack([np.sin(2 * X[:, 0]) + X[:, 1] ** 2, np.cos(X[:, 0] * X[:, 1])])


def test_source_model_is_a_feature():
    X, Y = _smooth(50, 5)
    model = SemiparametricID(None, SubsetGP(n_optimise=20, n_active=50), source_model=_smooth_fn)
    model.fit(X, Y)
    assert model.learner_.n_features_in_ == 4
    with pytest.raises(NotFittedError):
        SemiparametricID().predict(X)


def test_rigid_body_model_is_the_description():
    pytest.importorskip("pinocchio")
    from local_procrustes.robots.dynamics import ArmDynamics

    arm = ArmDynamics("ur5")
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (5, 18))
    np.testing.assert_array_equal(
        RigidBodyModel(arm)(X), arm.rigid_body(X[:, :6], X[:, 6:12], X[:, 12:])
    )
    with pytest.raises(ValueError, match=r"columns|features"):
        RigidBodyModel(arm)(np.zeros((2, 17)))


@parametrize_with_checks(
    [
        SubsetGP(n_optimise=40, n_active=100, max_iter=20, random_state=0),
        SemiparametricID(
            learner=SubsetGP(n_optimise=40, n_active=100, max_iter=20, random_state=0)
        ),
    ],
    expected_failed_checks=lambda est: EXPECTED_FAILED,
)
def test_sklearn_contract(estimator, check):
    check(estimator)
