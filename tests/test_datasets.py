"""Paired datasets: joint-space pairs, paths, workspace trajectories and workspace pairs."""

import warnings
from math import pi

import numpy as np
import pytest

from local_procrustes.datasets import (
    circle_path,
    line_path,
    paired_samples,
    split_joints,
    workspace_pairs,
    workspace_samples,
)
from local_procrustes.robots import KinematicChain, arm_3dof, panda, planar_2link, ur5, ur10

IVC = ((-pi / 2, pi / 2), (0, pi / 2), (-pi / 2, 0))


def test_paired_samples_layout_and_correspondence():
    src, tgt = planar_2link(0.3, 0.25), planar_2link(0.6, 0.2)
    Zs, Zt = paired_samples(src, tgt, 500, random_state=0)
    assert Zs.shape == Zt.shape == (500, 4)
    np.testing.assert_array_equal(Zs[:, :2], Zt[:, :2])
    theta, x = split_joints(Zs, 2)
    np.testing.assert_allclose(x, src.fk(theta), atol=1e-15)
    np.testing.assert_allclose(Zt[:, 2:], tgt.fk(theta), atol=1e-15)
    Zs2, _ = paired_samples(src, tgt, 500, random_state=0)
    np.testing.assert_array_equal(Zs, Zs2)


def test_paired_samples_use_the_common_joint_limits():
    src = arm_3dof(0.3, 0.25)
    tgt = arm_3dof(0.3, 0.6, IVC)
    Zs, _ = paired_samples(src, tgt, 200, random_state=1)
    assert Zs.shape == (200, 6)
    # theta3 in [0, pi/2] and [-pi/2, 0] overlap only at 0.
    np.testing.assert_allclose(Zs[:, 2], 0.0, atol=1e-15)


def test_paired_samples_errors():
    with pytest.raises(ValueError, match="same number of joints"):
        paired_samples(planar_2link(0.3, 0.25), arm_3dof(0.3, 0.25), 10)
    with pytest.raises(ValueError, match="do not overlap"):
        paired_samples(
            planar_2link(0.3, 0.25, ((0, 0.5), (0, 1))),
            planar_2link(0.3, 0.25, ((0.6, 1.0), (0, 1))),
            10,
        )
    with pytest.raises(TypeError, match="KinematicChain"):
        paired_samples("arm", planar_2link(0.3, 0.25), 10)
    with pytest.raises(ValueError):
        paired_samples(planar_2link(0.3, 0.25), planar_2link(0.3, 0.25), 0)


def test_split_joints_errors():
    with pytest.raises(ValueError, match="n_joints must be below"):
        split_joints(np.zeros((3, 4)), 4)
    with pytest.raises(ValueError):
        split_joints(np.zeros(4), 2)


def test_paths():
    c = circle_path([0.1, 0.2, 0.3], 0.05, 100, normal=[1.0, 1.0, 0.0])
    assert c.shape == (100, 3)
    np.testing.assert_allclose(np.linalg.norm(c - [0.1, 0.2, 0.3], axis=1), 0.05)
    np.testing.assert_allclose((c - [0.1, 0.2, 0.3]) @ [1.0, 1.0, 0.0], 0.0, atol=1e-15)
    c2 = circle_path([0.0, 0.0], 1.0, 4)
    np.testing.assert_allclose(c2, [[1, 0], [0, 1], [-1, 0], [0, -1]], atol=1e-15)
    ln = line_path([0, 0, 0], [1, 2, 3], 11)
    np.testing.assert_allclose(ln[5], [0.5, 1.0, 1.5])
    with pytest.raises(ValueError):
        circle_path([0, 0, 0, 0], 1.0)
    with pytest.raises(ValueError):
        circle_path([0, 0], -1.0)
    with pytest.raises(ValueError):
        line_path([0, 0], [1, 1, 1])


def test_workspace_samples_circle_of_section_iv_c():
    src, tgt = arm_3dof(0.4, 0.4, IVC), arm_3dof(0.3, 0.6, IVC)
    traj = workspace_samples(src, tgt, 200, "circle", random_state=0)
    assert traj.x_path.shape == (200, 3)
    assert traj.q_source.shape == traj.q_target.shape == (200, 3)
    assert traj.success_source.all() and traj.success_target.all()
    np.testing.assert_allclose(src.fk(traj.q_source), traj.x_path, atol=1e-8)
    np.testing.assert_allclose(tgt.fk(traj.q_target), traj.x_path, atol=1e-8)
    again = workspace_samples(src, tgt, 200, "circle", random_state=0)
    np.testing.assert_array_equal(traj.q_target, again.q_target)


def test_workspace_samples_line_between_planar_arms():
    traj = workspace_samples(planar_2link(0.3, 0.25), planar_2link(0.6, 0.2), 50, "line", 1)
    assert traj.x_path.shape == (50, 2)
    assert traj.success_source.all() and traj.success_target.all()


def test_workspace_samples_given_geometry_flags_unreachable_points():
    src, tgt = planar_2link(0.3, 0.25), planar_2link(0.6, 0.2)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        # A circle around the base of radius 0.5 m: the source reaches it only where the
        # joint limits allow (first quadrant), so most points must be flagged, not dropped.
        traj = workspace_samples(src, tgt, 40, "circle", 0, center=[0.0, 0.0], radius=0.5)
    assert traj.x_path.shape == (40, 2)
    assert not traj.success_source.all()
    assert any(issubclass(w.category, RuntimeWarning) for w in caught)


def test_workspace_samples_errors():
    with pytest.raises(ValueError, match="same space"):
        workspace_samples(planar_2link(0.3, 0.25), arm_3dof(0.3, 0.25))
    with pytest.raises(ValueError, match="shape"):
        workspace_samples(planar_2link(0.3, 0.25), planar_2link(0.3, 0.25), shape="square")


# -- workspace_pairs: correspondence by end-effector position -----------------------------------


def _check_pairs(pairs, source, target, n):
    Zs, Zt = pairs.Z_source, pairs.Z_target
    m = source.n_outputs
    assert Zs.shape == (n, source.n_joints + m) and Zt.shape == (n, target.n_joints + m)
    # Nothing is dropped silently: every candidate is either returned or counted unreachable.
    assert pairs.n_candidates == n + pairs.n_unreachable
    assert pairs.path_index.shape == (n,)
    ts, xs = split_joints(Zs, source.n_joints)
    tt, xt = split_joints(Zt, target.n_joints)
    np.testing.assert_allclose(xs, source.fk(ts), atol=1e-15)
    np.testing.assert_allclose(xt, target.fk(tt), atol=1e-15)
    # The pairs correspond by position: the two end effectors agree to the IK tolerance.
    np.testing.assert_allclose(xs, xt, rtol=0, atol=1e-9)
    assert source.contains(ts).all() and target.contains(tt).all()


@pytest.mark.parametrize("method", ["paths", "ik"])
def test_workspace_pairs_3dof_arms_with_different_links(method):
    src, tgt = arm_3dof(0.4, 0.4), arm_3dof(0.3, 0.6)
    pairs = workspace_pairs(src, tgt, 80, random_state=0, method=method)
    _check_pairs(pairs, src, tgt, 80)
    assert pairs.n_unreachable > 0  # these workspaces differ: some candidates must fail
    again = workspace_pairs(src, tgt, 80, random_state=0, method=method)
    np.testing.assert_array_equal(pairs.Z_target, again.Z_target)
    assert again.n_candidates == pairs.n_candidates


def test_workspace_pairs_planar_arms_with_different_joint_counts():
    src = KinematicChain(
        [[0.3, 0, 0, 0], [0.25, 0, 0, 0], [0.1, 0, 0, 0]],
        limits=[(0, pi / 2), (0, pi / 2), (0, pi / 2)],
        planar=True,
    )
    tgt = planar_2link(0.6, 0.2)
    pairs = workspace_pairs(src, tgt, 50, random_state=1)
    _check_pairs(pairs, src, tgt, 50)


def test_workspace_pairs_paths_keep_postures_continuous():
    src, tgt = arm_3dof(0.4, 0.4), arm_3dof(0.3, 0.6)
    pairs = workspace_pairs(src, tgt, 100, random_state=2, method="paths", points_per_path=25)
    same_path = np.diff(pairs.path_index) == 0
    for Z, nj in ((pairs.Z_source, 3), (pairs.Z_target, 3)):
        steps = np.abs(np.diff(Z[:, :nj], axis=0)).max(axis=1)[same_path]
        # Segments of path_length 0.25 of each joint range over 25 points: the driving arm
        # steps <= 0.25 * pi / 24 ~ 0.033 rad. The tracking arm may need larger steps near
        # its limits, but 0.3 rad (9 such steps) is far below a jump to another IK branch
        # (~1 rad and more); allow 5 % of the steps above it.
        assert np.mean(steps < 0.3) > 0.95


def test_workspace_pairs_ur10_to_ur5_and_panda_to_ur5():
    for src, tgt in ((ur10(), ur5()), (panda(), ur5())):
        pairs = workspace_pairs(src, tgt, 20, random_state=3, method="paths", points_per_path=10)
        _check_pairs(pairs, src, tgt, 20)


def test_workspace_pairs_reports_shortfall():
    src, tgt = arm_3dof(0.4, 0.4), arm_3dof(0.3, 0.6)
    with pytest.warns(RuntimeWarning, match="only"):
        pairs = workspace_pairs(src, tgt, 200, random_state=0, max_candidates=50, driver="source")
    n = pairs.Z_source.shape[0]
    assert n < 200
    assert pairs.n_candidates == 50 == n + pairs.n_unreachable


def test_workspace_pairs_errors():
    with pytest.raises(ValueError, match="same space"):
        workspace_pairs(planar_2link(0.3, 0.25), arm_3dof(0.3, 0.25), 10)
    src, tgt = arm_3dof(0.4, 0.4), arm_3dof(0.3, 0.6)
    with pytest.raises(ValueError, match="method"):
        workspace_pairs(src, tgt, 10, method="nearest")
    with pytest.raises(ValueError, match="driver"):
        workspace_pairs(src, tgt, 10, driver="both")
    with pytest.raises(ValueError, match="q_prior_target"):
        workspace_pairs(src, tgt, 10, q_prior_target=[0.0, 0.1])
    with pytest.raises(ValueError):
        workspace_pairs(src, tgt, 0)
