"""Physical consistency of inertial parameters: the pseudo-inertia, the log-Cholesky chart."""

import numpy as np
import pinocchio as pin

from local_procrustes.models._inertia import (
    is_consistent,
    params_of_theta,
    project,
    pseudo_inertia,
    theta_of_pseudo,
)
from local_procrustes.robots.dynamics import ArmDynamics

EPS = np.finfo(np.float64).eps


def test_pseudo_inertia_is_pinocchios():
    arm = ArmDynamics("panda")
    for j in range(1, arm.model_nominal.njoints):
        p = arm.model_nominal.inertias[j].toDynamicParameters()
        expected = pin.PseudoInertia.FromDynamicParameters(p).toMatrix()
        np.testing.assert_allclose(pseudo_inertia(p)[0], expected, rtol=0, atol=4 * EPS * p[0])


def test_log_cholesky_round_trip_and_jacobian():
    arm = ArmDynamics("ur5")
    params = np.concatenate(
        [arm.model_nominal.inertias[j].toDynamicParameters() for j in range(1, 7)]
    )
    theta = theta_of_pseudo(pseudo_inertia(params))
    back, jac = params_of_theta(theta.reshape(-1))
    np.testing.assert_allclose(back.reshape(-1), params, rtol=1e-12, atol=1e-14)
    # Central differences: error O(h²) with h = 1e-6 -> ~1e-12 relative to |dp/dtheta|.
    h = 1e-6
    for k in range(10):
        step = np.zeros_like(theta)
        step[:, k] = h
        plus = params_of_theta((theta + step).reshape(-1))[0]
        minus = params_of_theta((theta - step).reshape(-1))[0]
        np.testing.assert_allclose((plus - minus) / (2 * h), jac[:, :, k], atol=1e-7)


def test_projection_makes_any_parameters_consistent():
    rng = np.random.default_rng(0)
    bad = rng.normal(size=60)
    assert not np.all(is_consistent(bad))
    assert np.all(is_consistent(project(bad)))
    good = np.concatenate(
        [ArmDynamics("ur5").model_nominal.inertias[j].toDynamicParameters() for j in range(1, 7)]
    )
    # A consistent body is a fixed point (its eigenvalues are above the floor).
    np.testing.assert_allclose(project(good), good, rtol=1e-10, atol=1e-14)
