"""The ARD squared-exponential marginal likelihood shared by the package's GPs."""

import numpy as np
import pytest
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

from local_procrustes._gp import ard_negative_log_likelihood
from local_procrustes.models.dynamics import _objective


def _data(n=60, d=3, m=None, seed=4):
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(n, d))
    y = np.sin(X[:, 0]) + 0.5 * X[:, 1] * X[:, 2] + 0.05 * rng.normal(size=n)
    return X, (y if m is None else np.column_stack([y, np.cos(X[:, 0])]))


def test_value_and_gradient_are_scikit_learns():
    # The dynamics GPs' objective must be scikit-learn's -log marginal likelihood of
    # c * RBF(l) + white (its alpha = 1e-10 jitter, its 2π constant) and gradient, to
    # rounding: with noise >= 1e-2 on 60 rows the kernel's condition number is below ~1e4,
    # so 1e-9 relative leaves a margin of 1e3 over cond x eps.
    X, y = _data()
    kernel = ConstantKernel(1.0, (1e-3, 1e3)) * RBF(np.ones(3), (1e-2, 1e3)) + WhiteKernel(
        1e-2, (1e-8, 1.0)
    )
    gpr = GaussianProcessRegressor(kernel=kernel, optimizer=None).fit(X, y)
    for theta in (gpr.kernel_.theta, np.log([2.0, 0.5, 3.0, 0.8, 0.05])):
        lml, grad = gpr.log_marginal_likelihood(theta, eval_gradient=True)
        value, ours = _objective(theta, X, y)
        np.testing.assert_allclose(value, -lml, rtol=1e-9)
        np.testing.assert_allclose(ours, -grad, rtol=1e-9, atol=1e-9 * np.abs(grad).max())


@pytest.mark.parametrize("jitter, relative", [(0.0, 0.0), (1e-3, 0.0), (0.0, 1e-2)])
def test_gradient_matches_finite_differences(jitter, relative):
    # Two target columns share the kernel; the jitters are large enough to matter. Central
    # differences of step h have error ~h² f''' + eps f / h: 1e-5 relative is well above both.
    X, Y = _data(n=40, m=2, seed=7)
    theta = np.log([1.5, 0.7, 2.0, 1.2, 0.03])

    def f(t):
        return ard_negative_log_likelihood(t, X, Y, jitter=jitter, relative_jitter=relative)[0]

    _, grad = ard_negative_log_likelihood(theta, X, Y, jitter=jitter, relative_jitter=relative)
    h = 1e-6
    numeric = np.array(
        [(f(theta + h * e) - f(theta - h * e)) / (2 * h) for e in np.eye(theta.size)]
    )
    np.testing.assert_allclose(grad, numeric, rtol=1e-5, atol=1e-6 * np.abs(numeric).max())


def test_constant_and_failure():
    X, y = _data(n=30)
    theta = np.log([1.0, 1.0, 1.0, 1.0, 1e-2])
    with_constant = ard_negative_log_likelihood(theta, X, y, constant=True)[0]
    without = ard_negative_log_likelihood(theta, X, y)[0]
    assert with_constant - without == pytest.approx(0.5 * 30 * np.log(2 * np.pi), rel=1e-12)
    # A negative jitter larger than a + σ² makes the first pivot negative: Cholesky fails
    # and the objective is a finite wall with no gradient.
    value, grad = ard_negative_log_likelihood(theta, X, y, jitter=-2.0)
    assert value == 1e300 and not grad.any()
