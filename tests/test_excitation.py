"""Dynamics data generators: limits, sampling rate, derivatives, pairing."""

import numpy as np
import pinocchio  # noqa: F401  # extra 'oracle', always installed by make: fail, never skip
import pytest

from local_procrustes.excitation import (
    dynamics_rows,
    fourier_excitation,
    paired_rows,
    split_rows,
    task_paths,
    track_path,
    tracked_rows,
)
from local_procrustes.robots.dynamics import ArmDynamics, typical_effects


@pytest.fixture(scope="module")
def ur5():
    return ArmDynamics("ur5", typical_effects("ur5", random_state=0))


@pytest.mark.parametrize("rate", [100.0, 250.0])
def test_fourier_excitation_within_bounds_and_rate(ur5, rate):
    traj = fourier_excitation(ur5, duration=10.0, rate=rate, half_width=0.5, random_state=1)
    assert len(traj.t) == round(10.0 * rate)
    np.testing.assert_allclose(np.diff(traj.t), 1.0 / rate)
    assert traj.ok
    assert np.all(np.abs(traj.q - ur5.home) <= 0.5 + 1e-12)
    assert np.all(traj.q >= ur5.lower) and np.all(traj.q <= ur5.upper)
    assert np.all(np.abs(traj.qd) <= 1.0 + 1e-12) and np.all(np.abs(traj.qdd) <= 3.0 + 1e-12)
    # Exact derivatives: central differences agree to O(dt^2 max|q'''| / 6).
    dt = 1.0 / rate
    jerk = np.abs(np.gradient(traj.qdd, dt, axis=0)).max()
    fd = (traj.q[2:] - traj.q[:-2]) / (2 * dt)
    assert np.abs(fd - traj.qd[1:-1]).max() <= 1.5 * dt**2 * jerk / 6
    fdd = (traj.qd[2:] - traj.qd[:-2]) / (2 * dt)
    snap = np.abs(np.gradient(np.gradient(traj.qdd, dt, axis=0), dt, axis=0)).max()
    assert np.abs(fdd - traj.qdd[1:-1]).max() <= 1.5 * dt**2 * snap / 6


def test_fourier_is_seeded(ur5):
    a = fourier_excitation(ur5, duration=2.0, random_state=3)
    b = fourier_excitation(ur5, duration=2.0, random_state=3)
    np.testing.assert_array_equal(a.q, b.q)
    assert not np.array_equal(a.q, fourier_excitation(ur5, duration=2.0, random_state=4).q)


def test_task_paths_shape_and_amplitude():
    P = task_paths(
        3, duration=2.0, rate=100.0, amplitude=0.2, rotation_amplitude=0.5, random_state=0
    )
    assert P.shape == (3, 200, 6)
    np.testing.assert_array_equal(P[:, 0], 0.0)
    np.testing.assert_allclose(np.linalg.norm(P[:, :, :3], axis=2).max(axis=1), 0.2)
    np.testing.assert_allclose(np.linalg.norm(P[:, :, 3:], axis=2).max(axis=1), 0.5)


def test_tracked_path_reaches_the_poses_and_is_consistent(ur5):
    rate = 100.0
    path = task_paths(1, duration=2.0, rate=rate, amplitude=0.15, random_state=2)[0]
    traj = track_path(ur5, path, rate=rate)
    assert traj.ok
    np.testing.assert_allclose(traj.q[0], ur5.home, atol=1e-9)
    np.testing.assert_allclose(ur5.tip_position(traj.q), traj.x, atol=1e-8)
    # Tip velocity J(q) qd against the path's own derivative: both O(dt^2) estimates.
    xdot = np.gradient(traj.x, 1 / rate, axis=0, edge_order=2)
    for i in range(5, len(path) - 5, 20):
        _, J = ur5.tip_pose_error(traj.q[i], traj.x[i], np.eye(3))
        np.testing.assert_allclose(J[:3] @ traj.qd[i], xdot[i], atol=2e-3 * np.abs(xdot).max())


def test_redundant_arm_tracks_too():
    panda = ArmDynamics("panda")
    path = task_paths(1, duration=1.0, amplitude=0.1, random_state=5)[0]
    traj = track_path(panda, path)
    assert traj.ok and traj.q.shape == (100, 7)
    np.testing.assert_allclose(panda.tip_position(traj.q), traj.x, atol=1e-8)


def test_rows_and_pairs(ur5):
    ur10 = ArmDynamics("ur10", typical_effects("ur10", random_state=1))
    P = task_paths(2, duration=1.0, amplitude=0.1, random_state=3)
    Zs, Zt, idx = paired_rows(ur5, ur10, P, random_state=0)
    assert Zs.shape == Zt.shape == (200, 24)
    np.testing.assert_array_equal(idx, np.repeat([0, 1], 100))
    _, Zt2, _ = paired_rows(ur5, ur10, P, random_state=0)
    np.testing.assert_array_equal(Zt, Zt2)
    # Noise-free rows hold the true inverse dynamics of their states.
    Z, _ = tracked_rows(ur10, P[:1], noise=False)
    X, T = split_rows(Z, 6)
    np.testing.assert_allclose(T, ur10.inverse_dynamics(X[:, :6], X[:, 6:12], X[:, 12:]))
    traj = track_path(ur10, P[0])
    np.testing.assert_array_equal(dynamics_rows(ur10, traj, noise=False), Z)


def test_bad_input(ur5):
    with pytest.raises(ValueError, match="at least 3 samples"):
        fourier_excitation(ur5, duration=0.01, rate=100.0)
    with pytest.raises(ValueError, match="6 columns"):
        track_path(ur5, np.zeros((10, 4)))
    with pytest.raises(ValueError, match="shape"):
        tracked_rows(ur5, np.zeros((10, 3)))
    with pytest.raises(ValueError, match="24 wide"):
        split_rows(np.zeros((3, 20)), 6)
