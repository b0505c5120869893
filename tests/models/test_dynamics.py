"""Inverse-dynamics learners: the subset GP, the nominal model, the semiparametric model."""

import warnings

import numpy as np
import pytest
from sklearn.exceptions import NotFittedError
from sklearn.gaussian_process.kernels import RBF, ConstantKernel
from sklearn.utils.estimator_checks import parametrize_with_checks

from local_procrustes._gp import GPConvergenceWarning
from local_procrustes.models.dynamics import (
    _PREDICT_ROWS,
    RigidBodyModel,
    SemiparametricID,
    SubsetGP,
    _ard_kernel,
)
from local_procrustes.robots.dynamics import ArmDynamics

EPS = np.finfo(np.float64).eps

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


def test_ard_kernel_equals_scikit_learns_constant_times_rbf():
    rng = np.random.default_rng(7)
    d = 5
    A, B = rng.normal(size=(40, d)), rng.normal(size=(30, d))
    theta = np.r_[np.log(1.7), np.log(rng.uniform(0.5, 3.0, d))]
    reference = (ConstantKernel() * RBF(np.ones(d))).clone_with_theta(theta)
    # The product form's distance carries an absolute error of a few eps * (|u|^2 + |v|^2)
    # (cancellation), which is a relative error of the same size in a * exp(-d^2 / 2).
    U, V = A / np.exp(theta[1:]), B / np.exp(theta[1:])
    scale = (U**2).sum(1).max() + (V**2).sum(1).max()
    rtol = 8 * EPS * scale  # ~1e-13 here; any wrong factor or scaling is an O(1) error
    np.testing.assert_allclose(_ard_kernel(theta, A, B), reference(A, B), rtol=rtol, atol=0)
    gram = _ard_kernel(theta, A)
    np.testing.assert_allclose(gram, reference(A), rtol=rtol, atol=0)
    np.testing.assert_array_equal(np.diag(gram), np.full(len(A), 1.7))
    # A duplicated row is at distance 0 up to that rounding; no value exceeds a (clipped).
    assert _ard_kernel(theta, A[:1], A[:1]).item() == pytest.approx(1.7, rel=rtol)
    assert np.all(_ard_kernel(theta, A, A[:3]) <= 1.7)


def test_subset_gp_predicts_with_scikit_learns_kernel():
    X, Y = _smooth(150, 8)
    Y = Y + np.random.default_rng(10).normal(0, 0.05, Y.shape)  # a noise level keeps K well posed
    Xt, _ = _smooth(_PREDICT_ROWS + 44, 9)  # more rows than one prediction block
    w = np.r_[np.ones(50), np.full(100, 0.5)]
    gp = SubsetGP(n_optimise=60, n_active=80, random_state=0).fit(X, Y, sample_weight=w)
    Xs, Zs = (Xt - gp.x_mean_) / gp.x_scale_, gp.X_active_
    active = [np.flatnonzero((row == (X - gp.x_mean_) / gp.x_scale_).all(1))[0] for row in Zs]
    w_active, Y_active = w[active], Y[active]
    reference, bound = np.empty_like(gp.predict(Xt)), 0.0
    for j, kernel in enumerate(gp.kernels_):
        # kernels_ stores exp(theta); its theta is log(exp(theta)), a round trip of ~1 ulp.
        np.testing.assert_allclose(kernel.theta, gp.kernel_theta_[j], rtol=4 * EPS, atol=4 * EPS)
        K = kernel(Zs) + np.diag(gp.noise_[j] / w_active + 1e-10)
        alpha = np.linalg.solve(K, (Y_active[:, j] - gp.y_mean_[j]) / gp.y_scale_[j])
        reference[:, j] = (kernel(Xs, Zs) @ alpha) * gp.y_scale_[j] + gp.y_mean_[j]
        # Entries differ by a few eps * |u|^2 (|u|^2 = O(1) here), so |dK| <~ n eps |K|, which
        # the solve amplifies by at most cond(K) (Higham, Accuracy and Stability, Thm 7.2).
        bound = max(bound, np.linalg.cond(K) * len(K) * EPS)
    scale = np.abs(reference).max(axis=0)
    assert 0 < bound < 1e-6  # a wrong kernel is an O(1) error, far above the bound
    np.testing.assert_array_less(np.abs(gp.predict(Xt) - reference).max(axis=0), bound * scale)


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


def test_semiparametric_learns_the_residual_of_the_nominal_model():
    X, Y = _smooth(60, 4)

    def nominal(Z):
        return Y.mean(0) + 0 * Z[:, :2] + np.column_stack([np.sin(2 * Z[:, 0]), np.zeros(len(Z))])

    gp = SubsetGP(n_optimise=40, n_active=60, random_state=0)
    model = SemiparametricID(nominal, gp).fit(X, Y)
    # The learner is the same GP fitted on tau - nominal(x) alone: same seed, same numbers.
    direct = SubsetGP(n_optimise=40, n_active=60, random_state=0).fit(X, Y - nominal(X))
    Xt, _ = _smooth(30, 11)
    np.testing.assert_array_equal(model.predict(Xt), nominal(Xt) + direct.predict(Xt))
    # With the exact model as nominal, the residual learner has nothing left to learn.
    exact = SemiparametricID(lambda Z: _smooth_fn(Z), SubsetGP(n_optimise=20, n_active=60)).fit(
        X, Y
    )
    np.testing.assert_allclose(exact.predict(X), Y, atol=1e-6 * np.abs(Y).max())


def _smooth_fn(X):
    return np.column_stack([np.sin(2 * X[:, 0]) + X[:, 1] ** 2, np.cos(X[:, 0] * X[:, 1])])


def test_source_model_is_a_feature():
    X, Y = _smooth(50, 5)
    model = SemiparametricID(
        None, SubsetGP(n_optimise=20, n_active=50, random_state=0), source_model=_smooth_fn
    )
    model.fit(X, Y)
    # The learner sees [x, source(x)]: the same GP fitted on those columns gives its numbers.
    widened = np.hstack([X, _smooth_fn(X)])
    direct = SubsetGP(n_optimise=20, n_active=50, random_state=0).fit(widened, Y)
    Xt, _ = _smooth(30, 12)
    np.testing.assert_array_equal(
        model.predict(Xt), direct.predict(np.hstack([Xt, _smooth_fn(Xt)]))
    )
    with pytest.raises(NotFittedError):
        SemiparametricID().predict(X)


def test_subset_gp_converges_on_its_tolerance():
    X, Y = _smooth(150, 13)
    with warnings.catch_warnings():
        warnings.simplefilter("error", GPConvergenceWarning)
        gp = SubsetGP(n_optimise=100, n_active=150, random_state=0).fit(X, Y)
    assert gp.n_iter_ < gp.max_iter
    with pytest.warns(GPConvergenceWarning, match="max_iter=2"):
        SubsetGP(n_optimise=100, n_active=150, max_iter=2, random_state=0).fit(X, Y)


def test_rigid_body_model_is_the_description():

    arm = ArmDynamics("ur5")
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (5, 18))
    np.testing.assert_array_equal(
        RigidBodyModel(arm)(X), arm.rigid_body(X[:, :6], X[:, 6:12], X[:, 12:])
    )
    with pytest.raises(ValueError, match=r"columns|features"):
        RigidBodyModel(arm)(np.zeros((2, 17)))


# 100 optimisation rows: the checks' data have 10 inputs, and on 40 rows the likelihood's
# optimum interpolates them (noise at its floor), which scores below the checks' 0.5.
@parametrize_with_checks(
    [
        SubsetGP(n_optimise=100, n_active=100, random_state=0),
        SemiparametricID(learner=SubsetGP(n_optimise=100, n_active=100, random_state=0)),
    ],
    expected_failed_checks=lambda est: EXPECTED_FAILED,
)
def test_sklearn_contract(estimator, check):
    check(estimator)
