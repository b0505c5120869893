"""Inverse kinematics: round trips, trajectory tracking, unreachable targets, bad input."""

from math import pi

import numpy as np
import pytest

from local_procrustes.datasets import circle_path
from local_procrustes.robots import IKResult, arm_3dof, planar_2link, puma560, solve_ik


def test_batch_round_trip_from_perturbed_seeds(arm):
    rng = np.random.default_rng(0)
    q_true = arm.sample(100, random_state=rng)
    X = arm.fk(q_true)
    seeds = np.clip(q_true + rng.normal(scale=0.2, size=q_true.shape), *arm.limits.T)
    q, success, residual, _ = solve_ik(arm, X, seeds)
    assert q.shape == q_true.shape and success.shape == residual.shape == (100,)
    assert success.all()
    assert arm.contains(q).all()
    np.testing.assert_allclose(arm.fk(q), X, rtol=0, atol=1e-8)
    np.testing.assert_allclose(residual, np.linalg.norm(arm.fk(q) - X, axis=1), atol=1e-15)
    assert residual.max() <= 1e-10  # the default tol


def test_batch_mode_is_deterministic():
    arm = puma560()
    X = arm.fk(arm.sample(30, random_state=0))
    seeds = arm.sample(30, random_state=1)
    a = solve_ik(arm, X, seeds)
    b = solve_ik(arm, X, seeds)
    for u, v in zip(a, b, strict=True):
        np.testing.assert_array_equal(u, v)


def test_single_target():
    arm = arm_3dof(0.3, 0.25)
    x = arm.fk(np.array([0.2, 0.4, 0.6]))
    q, ok, res, _ = solve_ik(arm, x, np.array([[0.0, 0.5, 0.5]]))
    assert q.shape == (3,) and bool(ok) and res < 1e-10


def test_trajectory_tracks_a_200_point_circle_continuously():
    arm = arm_3dof(0.4, 0.4, ((-pi / 2, pi / 2), (0, pi / 2), (-pi / 2, 0)))
    q_mid = np.array([0.3, 0.6, -0.8])
    center = arm.fk(q_mid)
    path = circle_path(center, 0.05, 200)
    q, success, residual, _ = solve_ik(arm, path, q_mid)
    assert success.all(), residual.max()
    np.testing.assert_allclose(arm.fk(q), path, rtol=0, atol=1e-8)
    # Consecutive points are 2 pi 0.05 / 200 = 1.6 mm apart, a few mrad of joint motion on
    # 0.4 m links: 0.05 rad allows ten times that, far below a jump to another IK branch.
    assert np.abs(np.diff(q, axis=0)).max() < 0.05


def test_trajectory_of_a_planar_circle():
    arm = planar_2link(0.6, 0.2)
    path = circle_path([0.35, 0.45], 0.1, 200)
    q, success, _, _ = solve_ik(arm, path, np.array([0.5, 1.0]))
    assert success.all()
    np.testing.assert_allclose(arm.fk(q), path, atol=1e-8)


@pytest.mark.parametrize("mode", ["batch", "trajectory"])
def test_unreachable_target_reports_failure(mode):
    arm = planar_2link(0.3, 0.25)
    # Beyond the reach l1 + l2 = 0.55 m: the closest point is the stretched arm, 0.45 m away.
    X = np.array([[1.0, 0.0], [0.3, 0.25]])
    q0 = np.tile([0.3, 0.5], (2, 1)) if mode == "batch" else np.array([0.3, 0.5])
    q, success, residual, _ = solve_ik(arm, X, q0)
    assert not success[0] and success[1]
    assert residual[0] == pytest.approx(0.45, abs=1e-6)
    assert arm.contains(q).all()


def test_target_outside_joint_limits_fails():
    # Reachable by the link lengths but only with theta1 < 0, outside [0, pi/2]. Within the
    # limits the closest point is the stretched arm on the x axis, q = (0, 0): the squared
    # distance on the theta1 = 0 arc is 0.1125 - 0.05 cos q2 + 0.1 sin q2, least at q2 = 0,
    # where it is 0.0625, a residual of 0.25 m.
    arm = planar_2link(0.3, 0.25)
    q, success, residual, _ = solve_ik(arm, np.array([[0.4, -0.2]]), np.array([[0.5, 0.5]]))
    assert not success[0] and residual[0] == pytest.approx(0.25, abs=1e-6)
    np.testing.assert_allclose(q[0], [0.0, 0.0], atol=1e-6)
    assert arm.contains(q).all()


def test_ik_bad_input():
    arm = arm_3dof(0.3, 0.25)
    X = np.array([[0.3, 0.1, 0.2]])
    with pytest.raises(ValueError, match="3 columns"):
        solve_ik(arm, np.zeros((2, 2)), np.zeros(3))
    with pytest.raises(ValueError, match=r"NaN|infinity"):
        solve_ik(arm, np.array([[np.nan, 0, 0]]), np.zeros(3))
    with pytest.raises(ValueError):
        solve_ik(arm, np.zeros((0, 3)), np.zeros(3))
    with pytest.raises(ValueError, match="q0 must have shape"):
        solve_ik(arm, X, np.zeros(2))
    with pytest.raises(ValueError, match="one seed per target"):
        solve_ik(arm, X, np.zeros((2, 3)))
    with pytest.raises(ValueError, match="finite"):
        solve_ik(arm, X, np.array([np.nan, 0, 0]))
    with pytest.raises(ValueError):
        solve_ik(arm, X, np.zeros(3), tol=0.0)
    with pytest.raises(ValueError):
        solve_ik(arm, X, np.zeros(3), max_iter=0)


def test_result_reports_iterations():
    arm = arm_3dof(0.3, 0.25)
    q_true = arm.sample(20, random_state=3)
    X = arm.fk(q_true)
    # Seeded on the solution: the residual is already below tol, so no iteration is spent.
    exact = solve_ik(arm, X, q_true)
    assert isinstance(exact, IKResult) and exact.success.all()
    assert exact.iterations.dtype.kind == "i" and exact.iterations.shape == (20,)
    np.testing.assert_array_equal(exact.iterations, 0)
    # From a perturbed seed every target takes at least one step and at most max_iter
    # (all succeed without a restart, as in the round-trip test above).
    near = solve_ik(arm, X, np.clip(q_true + 0.05, *arm.limits.T), max_iter=60)
    assert near.success.all() and (near.iterations >= 1).all() and (near.iterations <= 60).all()
    # An unreachable target (0.8 m beyond the 0.55 m reach) spends its attempts: restarts=2
    # gives 3 attempts, each of at most max_iter=4 iterations, and the first runs them all
    # (the distance keeps falling towards the stretched arm).
    far = solve_ik(
        arm, np.array([[0.8, 0.0, 0.0]]), np.array([[0.0, 0.3, 0.3]]), max_iter=4, restarts=2
    )
    assert not far.success[0] and 4 < far.iterations[0] <= 12
    single = solve_ik(arm, X[0], q_true[0])
    assert single.q.shape == (3,) and single.success is True and single.iterations == 0
