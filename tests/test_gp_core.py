"""The one GP core (_gp.py): hyperparameter fitting with its convergence check, the solve."""

import math
import warnings

import numpy as np
import pytest
from scipy import linalg, optimize

from local_procrustes._gp import (
    DYNAMICS_BOUNDS,
    MAPPING_BOUNDS,
    RELATIVE_JITTER,
    GPConvergenceWarning,
    ard_negative_log_likelihood,
    fit_ard_hyperparameters,
    solve_jittered,
)
from local_procrustes.mappings import fit_hyperparameters


def _data(n=80, d=3, seed=0):
    rng = np.random.default_rng(seed)
    S = rng.normal(size=(n, d))
    Y = np.column_stack([np.sin(S[:, 0]) + 0.3 * S[:, 1], np.cos(S[:, 2])])
    return S, (Y - Y.mean(0)) / Y.std(0)


def test_mapping_hyperparameters_are_those_of_the_code_before_the_core():
    """The mapping GP's numbers must not move (BENCHMARKS.md): the core runs the very call
    the mapping made before (same start, bounds, jitter, cap), so the results are equal."""
    S, Y = _data()
    d = S.shape[1]

    def objective(theta):
        return ard_negative_log_likelihood(theta, S, Y, relative_jitter=1e-10)

    bounds = [(math.log(1e-3), math.log(1e3))] + [(math.log(1e-2), math.log(1e5))] * d
    bounds += [(math.log(1e-12), math.log(1.0))]
    theta0 = np.concatenate([[0.0], np.zeros(d), [math.log(1e-4)]])
    res = optimize.minimize(
        objective, theta0, jac=True, method="L-BFGS-B", bounds=bounds, options={"maxiter": 200}
    )
    a, lengths, noise = fit_hyperparameters(S, Y)
    assert a == float(np.exp(res.x[0])) and noise == float(np.exp(res.x[-1]))
    np.testing.assert_array_equal(lengths, np.exp(res.x[1:-1]))
    assert MAPPING_BOUNDS.log_bounds(d) == bounds and RELATIVE_JITTER == 1e-10


def test_a_search_stopped_on_its_cap_warns_or_raises():
    S, Y = _data()
    theta0 = np.zeros(S.shape[1] + 2)
    with warnings.catch_warnings():
        warnings.simplefilter("error", GPConvergenceWarning)
        fit = fit_ard_hyperparameters(S, Y, theta0, DYNAMICS_BOUNDS, max_iter=1000)
    assert fit.converged and fit.n_iter < 1000
    with pytest.warns(GPConvergenceWarning, match=r"1 of 3 .*max_iter=2|of 3"):
        capped = fit_ard_hyperparameters(
            S, Y, theta0, DYNAMICS_BOUNDS, max_iter=2, n_restarts=2, seed=0
        )
    assert not capped.converged and capped.n_iter == 2
    with pytest.raises(RuntimeError, match="iteration cap"):
        fit_ard_hyperparameters(S, Y, theta0, DYNAMICS_BOUNDS, max_iter=2, on_cap="raise")
    quiet = fit_ard_hyperparameters(S, Y, theta0, DYNAMICS_BOUNDS, max_iter=2, on_cap="ignore")
    assert not quiet.converged
    with pytest.raises(ValueError, match="on_cap"):
        fit_ard_hyperparameters(S, Y, theta0, DYNAMICS_BOUNDS, on_cap="maybe")


def test_the_best_start_wins_and_restarts_are_seeded():
    S, Y = _data(seed=1)
    theta0 = np.zeros(S.shape[1] + 2)
    one = fit_ard_hyperparameters(S, Y, theta0, DYNAMICS_BOUNDS)
    many = fit_ard_hyperparameters(S, Y, theta0, DYNAMICS_BOUNDS, n_restarts=3, seed=4)
    again = fit_ard_hyperparameters(S, Y, theta0, DYNAMICS_BOUNDS, n_restarts=3, seed=4)
    assert many.value <= one.value
    np.testing.assert_array_equal(many.theta, again.theta)
    value, _ = ard_negative_log_likelihood(many.theta, S, Y)
    assert value == many.value


def test_solve_jittered_grows_the_jitter_until_cholesky_succeeds():
    K = np.ones((3, 3))  # three identical rows: rank one
    y = np.array([1.0, 2.0, 3.0])
    # 1e-20 is below rounding (the second pivot is exactly 0); 100x a try reaches 1e-14.
    x = solve_jittered(K, y, 0.0, 1e-20)
    for jitter in (1e-20, 1e-18, 1e-16):
        with pytest.raises(linalg.LinAlgError):
            linalg.cho_factor(K + jitter * np.eye(3))
    # The first jitter that factors, 1e-14: the same solve as an explicit Cholesky there.
    expected = linalg.cho_solve(linalg.cho_factor(K + 1e-14 * np.eye(3), lower=True), y)
    np.testing.assert_array_equal(x, expected)
    np.testing.assert_array_equal(K, np.ones((3, 3)))  # K is not modified
    with pytest.raises(linalg.LinAlgError, match="not positive definite"):
        solve_jittered(-np.eye(3), y, 0.0, 1e-10)
