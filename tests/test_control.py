"""The tracking controller: exact with the true model up to the integrator's first-order error."""

import numpy as np
import pinocchio  # noqa: F401  # extra 'oracle', always installed by make: fail, never skip
import pytest

from local_procrustes.control import default_gains, simulate_tracking
from local_procrustes.excitation import fourier_excitation
from local_procrustes.models.dynamics import RigidBodyModel
from local_procrustes.robots.dynamics import ArmDynamics, typical_effects


@pytest.fixture(scope="module")
def arm():
    return ArmDynamics("ur5", typical_effects("ur5", random_state=0))


def _true(arm):
    return lambda X: arm.inverse_dynamics(X[:, :6], X[:, 6:12], X[:, 12:])


def _reference(arm, rate):
    return fourier_excitation(arm, duration=2.0, rate=rate, base_frequency=0.5, random_state=1)


@pytest.mark.parametrize("mode", ["feedforward", "computed_torque"])
def test_true_model_tracks_to_the_integration_error(arm, mode):
    """With the exact model the only error is the discretisation: O(h) per unit time.

    Torques held over a period dt and semi-implicit Euler steps h = dt / substeps
    leave an acceleration error of at most ~dt * max|d qdd / dt| (the torque's
    change over a period); integrated twice over the run of length T it bounds
    the position error by dt * max|jerk| * T^2 / 2, and the PD loop only shrinks it.
    """
    errors = []
    for rate in (200.0, 400.0):
        ref = _reference(arm, rate)
        res = simulate_tracking(arm, ref, _true(arm), mode=mode)
        dt, T = 1 / rate, ref.t[-1]
        jerk = np.abs(np.gradient(ref.qdd, dt, axis=0)).max()
        assert res.joint_max <= dt * jerk * T**2 / 2
        errors.append(res.joint_rmse)
    # First order: halving the step halves the error (ratio 2, within rounding of the order).
    assert 1.6 <= errors[0] / errors[1] <= 2.5


def test_the_nominal_model_tracks_worse(arm):
    ref = _reference(arm, 200.0)
    exact = simulate_tracking(arm, ref, _true(arm))
    nominal = simulate_tracking(arm, ref, RigidBodyModel(arm))
    assert nominal.joint_rmse > 10 * exact.joint_rmse
    assert nominal.task_rmse > exact.task_rmse
    assert exact.q.shape == ref.q.shape and exact.tau.shape == ref.q.shape


def test_gains_and_errors(arm):
    kp, kd = default_gains(arm)
    assert kp.shape == kd.shape == (6,) and np.all(kp > 0) and np.all(kd > 0)
    ref = _reference(arm, 100.0)
    with pytest.raises(ValueError, match="mode"):
        simulate_tracking(arm, ref, _true(arm), mode="bang-bang")
    with pytest.raises(ValueError, match="predicts 5 torques"):
        simulate_tracking(arm, ref, lambda X: np.zeros((len(X), 5)))


def test_an_unstable_model_is_a_result_not_an_error(arm):
    # A learner far outside its data can command torques the integrator cannot follow: the
    # run reports where the state stopped being finite and infinite errors, and raises nothing.
    ref = _reference(arm, 100.0)
    wild = simulate_tracking(arm, ref, lambda X: np.full((len(X), 6), 1e300))
    assert 0 < wild.diverged_at < len(ref.t)
    assert wild.joint_rmse == wild.task_rmse == wild.joint_max == np.inf
    assert np.isnan(wild.q[wild.diverged_at :]).all() and np.isfinite(wild.q[0]).all()
    nan = simulate_tracking(arm, ref, lambda X: np.full((len(X), 6), np.nan), mode="feedforward")
    assert nan.diverged_at == 0 and nan.joint_rmse == np.inf
    assert simulate_tracking(arm, ref, _true(arm)).diverged_at == -1
