"""Residual and feature transfer (``models/adapters.py``)."""

import numpy as np
import pytest
from sklearn.linear_model import LinearRegression

from local_procrustes.models import FeatureTransferRegressor, ResidualRegressor

# The GP optimiser warns about convergence on the tiny data sets; the results are checked.
pytestmark = pytest.mark.filterwarnings("ignore::sklearn.exceptions.ConvergenceWarning")


def _affine_data(seed=0, n=80, d_in=3, d_out=2):
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(n, d_in))
    A = rng.normal(size=(d_out, d_in))
    b = rng.normal(size=d_out)
    return X, X @ A.T + b, A, b


def test_residual_regressor_adds_learned_residual_to_prior():
    X, Y, A, b = _affine_data()
    prior_coef = A + 0.3

    def prior(Z):
        return Z @ prior_coef.T

    res = ResidualRegressor(prior, LinearRegression()).fit(X, Y)
    Xq = np.random.default_rng(3).normal(size=(10, 3))
    # Residual Y - prior is affine, so prior + linear residual is exact.
    np.testing.assert_allclose(res.predict(Xq), Xq @ A.T + b, atol=1e-9)


def test_residual_regressor_with_exact_prior_and_default_gp():
    X, Y, _, _ = _affine_data(n=30)
    fitted = LinearRegression().fit(X, Y)
    res = ResidualRegressor(fitted).fit(X, Y)
    Xq = np.random.default_rng(4).normal(size=(10, 3))
    np.testing.assert_allclose(res.predict(Xq), fitted.predict(Xq), atol=1e-4)


def test_feature_transfer_appends_source_outputs():
    rng = np.random.default_rng(5)
    theta = rng.uniform(-1, 1, size=(60, 2))

    def source(t):
        return np.column_stack([np.sin(t[:, 0]), np.cos(t[:, 1])])

    # The target is affine in [theta, source(theta)]: a linear learner is exact.
    y = 2 * source(theta)[:, 0] - theta[:, 1] + 0.5
    est = FeatureTransferRegressor(source, LinearRegression()).fit(theta, y)
    tq = rng.uniform(-1, 1, size=(10, 2))
    np.testing.assert_allclose(est.predict(tq), 2 * np.sin(tq[:, 0]) - tq[:, 1] + 0.5, atol=1e-9)
