"""KinematicChain: closed-form FK of the paper's arms, poses, Jacobians, sampling, bad input."""

from math import pi

import numpy as np
import pytest

from local_procrustes.robots import KinematicChain, arm_3dof, panda, planar_2link


@pytest.mark.parametrize("l1,l2", [(0.3, 0.25), (0.6, 0.2), (1.5, 0.1)])
def test_planar_2link_matches_closed_form(l1, l2, two_link_fk):
    arm = planar_2link(l1, l2)
    q = arm.sample(2000, random_state=0)
    np.testing.assert_allclose(arm.fk(q), two_link_fk(q, l1, l2), rtol=0, atol=1e-12)
    assert arm.n_joints == 2 and arm.n_outputs == 2
    np.testing.assert_array_equal(arm.limits, [[0, pi / 2], [0, pi]])


@pytest.mark.parametrize(
    "l1,l2,limits",
    [
        (0.3, 0.25, ((-pi / 2, pi / 2), (0, pi / 2), (0, pi / 2))),
        (0.4, 0.4, ((-pi / 2, pi / 2), (0, pi / 2), (-pi / 2, 0))),
        (0.3, 0.6, ((-pi, pi), (-pi, pi), (-pi, pi))),
    ],
)
def test_arm_3dof_matches_closed_form(l1, l2, limits, three_dof_fk):
    arm = arm_3dof(l1, l2, limits)
    q = arm.sample(2000, random_state=1)
    np.testing.assert_allclose(arm.fk(q), three_dof_fk(q, l1, l2), rtol=0, atol=1e-12)
    assert arm.n_outputs == 3


def test_fk_pose_consistent_with_fk(arm):
    q = arm.sample(300, random_state=2)
    T = arm.fk_pose(q)
    assert T.shape == (300, 4, 4)
    np.testing.assert_allclose(T[:, : arm.n_outputs, 3], arm.fk(q), rtol=0, atol=1e-14)
    R = T[:, :3, :3]
    np.testing.assert_allclose(
        R @ np.swapaxes(R, 1, 2), np.broadcast_to(np.eye(3), R.shape), atol=1e-12
    )
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
    np.testing.assert_array_equal(T[:, 3], np.broadcast_to([0, 0, 0, 1.0], (300, 4)))


def test_jacobian_matches_central_differences(arm):
    # Stay h away from the limits so that the finite differences stay inside them.
    h = 1e-6
    low, high = arm.limits[:, 0] + 2 * h, arm.limits[:, 1] - 2 * h
    q = np.random.default_rng(3).uniform(low, high, size=(50, arm.n_joints))
    J = arm.jacobian(q)
    assert J.shape == (50, arm.n_outputs, arm.n_joints)
    eye = np.eye(arm.n_joints)
    J_fd = np.stack(
        [(arm.fk(q + h * eye[j]) - arm.fk(q - h * eye[j])) / (2 * h) for j in range(arm.n_joints)],
        axis=-1,
    )
    # Central differences: truncation O(h^2 |x'''|) ~ 1e-12, round-off O(eps |x| / h) ~ 1e-10.
    np.testing.assert_allclose(J, J_fd, rtol=0, atol=1e-8)


def test_one_dimensional_configuration_gives_one_dimensional_output():
    arm = arm_3dof(0.3, 0.25)
    q = np.array([0.1, 0.2, 0.3])
    np.testing.assert_allclose(arm.fk(q), arm.fk(q[None])[0])
    assert arm.fk_pose(q).shape == (4, 4)
    assert arm.jacobian(q).shape == (3, 3)


def test_sample_uniform_within_limits_and_deterministic():
    arm = arm_3dof(0.3, 0.25)
    q = arm.sample(20_000, random_state=5)
    assert q.shape == (20_000, 3)
    assert np.all(q >= arm.limits[:, 0]) and np.all(q <= arm.limits[:, 1])
    # Uniform: the mean of each column is the middle of its range to within 4 standard errors.
    span = arm.limits[:, 1] - arm.limits[:, 0]
    se = span / np.sqrt(12 * q.shape[0])
    assert np.all(np.abs(q.mean(axis=0) - arm.limits.mean(axis=1)) < 4 * se)
    np.testing.assert_array_equal(q, arm.sample(20_000, random_state=5))
    # A Generator is used as given: its stream advances (two calls differ) and the draws are
    # exactly rng.uniform(low, high) of an identically seeded Generator.
    rng = np.random.default_rng(1)
    first, second = arm.sample(10, random_state=rng), arm.sample(10, random_state=rng)
    assert not np.array_equal(first, second)
    expected = np.random.default_rng(1).uniform(arm.limits[:, 0], arm.limits[:, 1], (20, 3))
    np.testing.assert_array_equal(np.vstack([first, second]), expected)


def test_grid_covers_limits():
    arm = planar_2link(0.3, 0.25)
    g = arm.grid(5)
    assert g.shape == (25, 2)
    np.testing.assert_allclose(g.min(axis=0), arm.limits[:, 0])
    np.testing.assert_allclose(g.max(axis=0), arm.limits[:, 1])
    assert len(np.unique(g, axis=0)) == 25
    assert arm_3dof(0.3, 0.25).grid(4).shape == (64, 3)
    with pytest.raises(ValueError, match="would hold"):
        panda().grid(100)


def test_tool_and_base_offsets():
    arm = arm_3dof(0.3, 0.25)
    q = arm.sample(100, random_state=0)
    T = arm.fk_pose(q)
    tool = np.array([0.01, -0.02, 0.05])
    with_tool = KinematicChain(arm.dh, limits=arm.limits, tool=tool)
    np.testing.assert_allclose(with_tool.fk(q), T[:, :3, 3] + T[:, :3, :3] @ tool, atol=1e-14)
    base = np.eye(4)
    base[:3, 3] = [1.0, 2.0, 3.0]
    moved = KinematicChain(arm.dh, limits=arm.limits, base=base)
    np.testing.assert_allclose(moved.fk(q), arm.fk(q) + np.array([1.0, 2.0, 3.0]), atol=1e-14)


def test_prismatic_joint():
    # A yaw joint then a prismatic joint along the horizontal x axis of the yawed frame:
    # standard DH row (a=0, alpha=-pi/2) turns z onto the horizontal direction.
    arm = KinematicChain(
        [[0.0, -pi / 2, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]],
        joint_types="RP",
        limits=[(-pi, pi), (0.0, 1.0)],
    )
    q = arm.sample(100, random_state=0)
    # The prismatic joint slides along z_1 = Rz(t) Rx(-pi/2) e_z = (-sin t, cos t, 0).
    z_axis = np.column_stack([-np.sin(q[:, 0]), np.cos(q[:, 0]), np.zeros(100)])
    np.testing.assert_allclose(arm.fk(q), z_axis * q[:, 1:2], atol=1e-14)
    J = arm.jacobian(q)
    np.testing.assert_allclose(J[:, :, 1], z_axis, atol=1e-14)
    with pytest.raises(ValueError, match="prismatic joints need explicit limits"):
        KinematicChain([[0, 0, 0, 0]], joint_types=["prismatic"])


def test_modified_convention_equals_standard_for_a_planar_chain():
    # For alpha = 0 everywhere, modified DH with rows shifted by one equals standard DH.
    std = KinematicChain([[0.3, 0, 0, 0], [0.25, 0, 0, 0]], planar=True)
    mod = KinematicChain(
        [[0, 0, 0, 0], [0.3, 0, 0, 0]], planar=True, convention="modified", tool=[0.25, 0, 0]
    )
    q = std.sample(100, random_state=0)
    np.testing.assert_allclose(mod.fk(q), std.fk(q), atol=1e-14)


# -- bad input -----------------------------------------------------------------------------------


def test_non_positive_links_raise():
    for bad in (0.0, -0.1):
        with pytest.raises(ValueError, match="must be positive"):
            planar_2link(bad, 0.3)
        with pytest.raises(ValueError, match="must be positive"):
            arm_3dof(0.3, bad)
    with pytest.raises(ValueError, match="finite"):
        arm_3dof(np.nan, 0.3)
    with pytest.raises(TypeError):
        planar_2link("0.3", 0.3)


def test_invalid_limits_raise():
    with pytest.raises(ValueError, match="low <= high"):
        planar_2link(0.3, 0.25, limits=((1.0, 0.0), (0, pi)))
    with pytest.raises(ValueError, match=r"shape \(n_joints, 2\)"):
        arm_3dof(0.3, 0.25, limits=((0, 1), (0, 1)))
    with pytest.raises(ValueError, match="finite"):
        planar_2link(0.3, 0.25, limits=((0, np.nan), (0, pi)))


def test_bad_dh_and_options_raise():
    with pytest.raises(ValueError, match="shape"):
        KinematicChain([[0.3, 0, 0]])
    with pytest.raises(ValueError, match="shape"):
        KinematicChain(np.zeros((0, 4)))
    with pytest.raises(ValueError, match="finite"):
        KinematicChain([[np.inf, 0, 0, 0]])
    with pytest.raises(ValueError, match="convention"):
        KinematicChain([[0.3, 0, 0, 0]], convention="craig")
    with pytest.raises(ValueError, match="out_of_limits"):
        KinematicChain([[0.3, 0, 0, 0]], out_of_limits="wrap")
    with pytest.raises(ValueError, match="joint type"):
        KinematicChain([[0.3, 0, 0, 0]], joint_types=["spherical"])
    with pytest.raises(ValueError, match="planar"):
        KinematicChain([[0.0, pi / 2, 0, 0], [0.3, 0, 0, 0]], planar=True)
    with pytest.raises(ValueError, match="tool"):
        KinematicChain([[0.3, 0, 0, 0]], tool=[1.0, 2.0])


@pytest.mark.parametrize("method", ["fk", "fk_pose", "jacobian"])
def test_bad_configurations_raise(method):
    arm = arm_3dof(0.3, 0.25)
    f = getattr(arm, method)
    with pytest.raises(ValueError, match="3 columns"):
        f(np.zeros((4, 2)))
    with pytest.raises(ValueError, match=r"NaN|infinity"):
        f(np.array([[0.1, np.nan, 0.2]]))
    with pytest.raises(ValueError):
        f(np.zeros((0, 3)))
    with pytest.raises(ValueError, match="outside the joint limits"):
        f(np.array([[0.0, 0.1, 2.0]]))
    with pytest.raises(TypeError):
        f(np.array([["a", "b", "c"]]))


def test_clip_policy_clips_onto_limits():
    raise_arm = arm_3dof(0.3, 0.25)
    clip_arm = arm_3dof(0.3, 0.25, out_of_limits="clip")
    q = np.array([[0.0, -0.5, 2.0], [3.0, 0.2, 0.3]])
    clipped = np.clip(q, raise_arm.limits[:, 0], raise_arm.limits[:, 1])
    np.testing.assert_allclose(clip_arm.fk(q), raise_arm.fk(clipped))
    assert not raise_arm.contains(q).any()
    assert raise_arm.contains(clipped).all()


def test_bad_sample_and_grid_arguments():
    arm = planar_2link(0.3, 0.25)
    with pytest.raises(ValueError):
        arm.sample(0)
    with pytest.raises(TypeError):
        arm.sample(2.5)
    with pytest.raises(TypeError, match="random_state"):
        arm.sample(3, random_state="seed")
    with pytest.raises(ValueError):
        arm.grid(1)


@pytest.mark.parametrize("convention", ["standard", "modified"])
@pytest.mark.parametrize("seed", range(4))
def test_random_tables_jacobian_and_pose(convention, seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 8))
    dh = np.column_stack(
        [
            rng.uniform(-0.5, 0.5, n),
            rng.uniform(-pi, pi, n),
            rng.uniform(-0.5, 0.5, n),
            rng.uniform(-pi, pi, n),
        ]
    )
    types = ["P" if rng.uniform() < 0.3 else "R" for _ in range(n)]
    limits = [(-0.5, 0.5) if t == "P" else (-pi, pi) for t in types]
    tool = rng.uniform(-0.1, 0.1, 3)
    arm = KinematicChain(dh, joint_types=types, limits=limits, convention=convention, tool=tool)
    h = 1e-6
    q = rng.uniform(arm.limits[:, 0] + 2 * h, arm.limits[:, 1] - 2 * h, size=(20, n))
    eye = np.eye(n)
    J_fd = np.stack(
        [(arm.fk(q + h * eye[j]) - arm.fk(q - h * eye[j])) / (2 * h) for j in range(n)], axis=-1
    )
    np.testing.assert_allclose(arm.jacobian(q), J_fd, rtol=0, atol=1e-8)
    # The pose is the product of the per-row DH matrices, built here from the definitions.
    for qk, T in zip(q[:3], arm.fk_pose(q[:3]), strict=True):
        M = np.eye(4)
        for (a, alpha, d, off), t, qi in zip(dh, types, qk, strict=True):
            theta, dd = (off + qi, d) if t == "R" else (off, d + qi)
            ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
            if convention == "standard":
                A = [
                    [ct, -st * ca, st * sa, a * ct],
                    [st, ct * ca, -ct * sa, a * st],
                    [0, sa, ca, dd],
                    [0, 0, 0, 1],
                ]
            else:
                A = [
                    [ct, -st, 0, a],
                    [st * ca, ct * ca, -sa, -sa * dd],
                    [st * sa, ct * sa, ca, ca * dd],
                    [0, 0, 0, 1],
                ]
            M = M @ np.array(A)
        np.testing.assert_allclose(T[:3, :3], M[:3, :3], atol=1e-12)
        np.testing.assert_allclose(T[:3, 3], M[:3, 3] + M[:3, :3] @ tool, atol=1e-12)


def test_with_limits_keeps_geometry_and_leaves_original_alone():
    from local_procrustes.robots import arm_3dof

    arm = arm_3dof(0.6, 0.2)
    narrow = arm.with_limits([[0, 0.5], [0, 0.5], [0, 0.5]], out_of_limits="clip")
    q = np.array([[0.2, 0.3, 0.4]])
    np.testing.assert_array_equal(narrow.fk(q), arm.fk(q))
    assert narrow.out_of_limits == "clip" and arm.out_of_limits == "raise"
    np.testing.assert_array_equal(arm.limits[0], [-np.pi / 2, np.pi / 2])
    np.testing.assert_array_equal(narrow.fk([[1.0, 0.3, 0.4]]), arm.fk([[0.5, 0.3, 0.4]]))


def test_public_interface_of_the_normal_form():
    # What solve_ik reads: F_0..F_n and the revolute mask, read-only so no consumer can bend
    # the chain. For the planar 2-link arm F_1 = Tx(l1) and F_2 = Tx(l2) (standard DH, alpha 0).
    arm = planar_2link(0.3, 0.25)
    assert arm.transforms.shape == (3, 4, 4) and arm.transforms.flags.c_contiguous
    np.testing.assert_array_equal(arm.transforms[0], np.eye(4))
    np.testing.assert_array_equal(arm.transforms[1][:3, 3], [0.3, 0.0, 0.0])
    np.testing.assert_array_equal(arm.transforms[2][:3, 3], [0.25, 0.0, 0.0])
    np.testing.assert_array_equal(arm.revolute, [True, True])
    with pytest.raises(ValueError, match="read-only"):
        arm.transforms[0, 0, 0] = 2.0
    with pytest.raises(ValueError, match="read-only"):
        arm.revolute[0] = False
    rebuilt = KinematicChain.from_transforms(arm.transforms, limits=arm.limits, planar=True)
    q = arm.sample(50, random_state=0)
    np.testing.assert_array_equal(rebuilt.fk(q), arm.fk(q))
    prismatic = KinematicChain([[0, 0, 0, 0], [0.1, 0, 0, 0]], "RP", limits=[(0, 1), (0, 1)])
    np.testing.assert_array_equal(prismatic.revolute, [True, False])
    # The chain knows nothing of IK (robots.ik sits on top of it).
    assert not hasattr(arm, "ik")
