"""Kinematic calibration: the PoE model, its Jacobian, fits that recover planted errors, URDFs."""

import numpy as np
import pytest

from local_procrustes.experiments._perturbed import perturbed_arm
from local_procrustes.mappings import chain_joint_names, export_urdf
from local_procrustes.robots import (
    KinematicChain,
    ProductOfExponentials,
    calibrate_chain,
    home_posture,
    load_description,
    planar_2link,
)
from local_procrustes.robots.calibration import _flip
from local_procrustes.robots.urdf_export import urdf_text

# The model is exact to round-off; a fit to noise-free poses converges to it.
EXACT = 1e-9


def _box(chain: KinematicChain, half: float = np.pi / 2) -> np.ndarray:
    lo = np.maximum(chain.limits[:, 0], -half)
    hi = np.minimum(chain.limits[:, 1], half)
    return np.column_stack([lo, hi])


def _sample(chain: KinematicChain, n: int, seed: int) -> np.ndarray:
    box = _box(chain)
    return np.random.default_rng(seed).uniform(box[:, 0], box[:, 1], (n, chain.n_joints))


@pytest.fixture(scope="module")
def ur5():
    return load_description("ur5")


@pytest.fixture(scope="module")
def panda():
    return load_description("panda")


def _rpr_chain() -> KinematicChain:
    """A 3-joint chain with a prismatic joint, off-axis tool: every parameter kind."""
    return KinematicChain(
        [[0.1, np.pi / 2, 0.2, 0.0], [0.0, -np.pi / 2, 0.05, 0.3], [0.2, 0.0, 0.0, 0.0]],
        joint_types="RPR",
        limits=[(-2, 2), (0.0, 0.3), (-2, 2)],
        tool=[0.05, 0.02, 0.1],
    )


def test_poe_model_is_the_chain(ur5):
    for chain in (ur5, _rpr_chain()):
        model = ProductOfExponentials.from_chain(chain)
        q = chain.sample(40, random_state=0)
        np.testing.assert_allclose(model.fk(q), chain.fk(q), atol=1e-14)
        np.testing.assert_allclose(model.fk_pose(q), chain.fk_pose(q), atol=1e-14)
        np.testing.assert_allclose(model.to_chain().fk_pose(q), chain.fk_pose(q), atol=1e-14)


@pytest.mark.parametrize("orientation", [False, True])
def test_parameter_jacobian_matches_central_differences(orientation):
    model = ProductOfExponentials.from_chain(_rpr_chain())
    q = _rpr_chain().sample(15, random_state=1)
    theta = np.random.default_rng(2).normal(scale=0.1, size=model.n_parameters(orientation))
    out = model.parameter_jacobian(q, orientation, theta)
    eps = 1e-6
    for k in range(theta.size):
        step = np.zeros_like(theta)
        step[k] = eps
        up, down = model.moved(theta + step, orientation), model.moved(theta - step, orientation)
        # Central differences: truncation ~eps² and round-off ~1e-16/eps, so 1e-8 is generous.
        np.testing.assert_allclose(out[1][:, :, k], (up.fk(q) - down.fk(q)) / (2 * eps), atol=1e-8)
        if orientation:
            dR = (up.fk_pose(q)[:, :3, :3] - down.fk_pose(q)[:, :3, :3]) / (2 * eps)
            W = dR @ np.swapaxes(out[2], 1, 2)  # [Ω]×
            omega = np.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], axis=1)
            np.testing.assert_allclose(out[3][:, :, k], omega, atol=1e-8)


def test_fit_to_its_own_fk_recovers_the_chain(ur5):
    q = _sample(ur5, 30, 0)
    cal = calibrate_chain(ur5, q, ur5.fk(q))
    assert cal.rmse < EXACT
    np.testing.assert_allclose(cal.theta, 0.0, atol=1e-9)
    q_test = _sample(ur5, 200, 1)
    np.testing.assert_allclose(cal.chain.fk(q_test), ur5.fk(q_test), atol=EXACT)
    # The UR's tool flange lies on the last axis: positions cannot tell that axis's direction.
    assert (cal.rank, cal.n_parameters) == (25, 27)
    assert set(cal.unidentifiable) == {"joint 6 tilt x", "joint 6 tilt y"}


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_planted_joint_offsets_and_link_errors_are_recovered(name):
    arm = perturbed_arm(name, stiffness=None, random_state=3)
    assert np.abs(arm.joint_offsets).max() > 0.005 and np.abs(arm.link_errors).max() > 0.005
    q = _sample(arm.nominal, 40, 4)
    cal = calibrate_chain(arm.nominal, q, arm.chain.fk(q))
    q_test = _sample(arm.nominal, 300, 5)
    np.testing.assert_allclose(cal.chain.fk(q_test), arm.chain.fk(q_test), atol=EXACT)
    # The identifiable geometry is the real arm's: every axis but the last (tip on it).
    truth = ProductOfExponentials.from_chain(arm.chain)
    np.testing.assert_allclose(cal.model.axes[:-1], truth.axes[:-1], atol=1e-8)
    d = cal.model.points - truth.points
    across = d - np.sum(d * truth.axes, axis=1, keepdims=True) * truth.axes
    np.testing.assert_allclose(across[:-1], 0.0, atol=1e-8)


def test_orientation_makes_every_parameter_identifiable(ur5):
    arm = perturbed_arm("ur5", stiffness=None, random_state=6)
    q = _sample(ur5, 25, 7)
    T = arm.chain.fk_pose(q)
    cal = calibrate_chain(ur5, q, T[:, :3, 3], T[:, :3, :3])
    assert cal.rank == cal.n_parameters == 30
    q_test = _sample(ur5, 100, 8)
    np.testing.assert_allclose(cal.chain.fk_pose(q_test), arm.chain.fk_pose(q_test), atol=EXACT)
    assert cal.orientation_rmse < EXACT


def test_a_joint_turning_the_other_way_is_found(ur5):
    truth = _flip(ProductOfExponentials.from_chain(ur5), 2).to_chain()
    q = _sample(ur5, 30, 9)
    cal = calibrate_chain(ur5, q, truth.fk(q))
    assert cal.flipped == (2,)
    q_test = _sample(ur5, 100, 10)
    np.testing.assert_allclose(cal.chain.fk(q_test), truth.fk(q_test), atol=EXACT)


@pytest.mark.parametrize("seed", [0, 2])
def test_two_joints_turning_the_other_way_are_found_together(panda, seed):
    """The xArm7's chain as the start of a Panda's, joints within +-0.6 rad of the Panda's
    ready posture: its joints 5 and 6 turn the other way, and on these draws no single flip
    halves the screening fit's cost (the search used to stop there, 22-24 mm left); the pair
    does, and the fit is exact."""
    home = np.array(home_posture("panda"))
    lim = np.array(panda.limits)
    box = np.column_stack([np.maximum(lim[:, 0], home - 0.6), np.minimum(lim[:, 1], home + 0.6)])
    target, source = panda.with_limits(box), load_description("xarm7").with_limits(box)
    rng = np.random.default_rng(seed)
    q = rng.uniform(box[:, 0], box[:, 1], (60, 7))
    cal = calibrate_chain(source, q, target.fk(q))
    assert set(cal.flipped) >= {4, 5}
    q_test = rng.uniform(box[:, 0], box[:, 1], (200, 7))
    np.testing.assert_allclose(cal.chain.fk(q_test), target.fk(q_test), atol=EXACT)


def test_robust_loss_resists_an_outlier(ur5):
    arm = perturbed_arm("ur5", stiffness=None, random_state=11)
    q = _sample(ur5, 40, 12)
    x = arm.chain.fk(q)
    x[0] += [0.05, -0.03, 0.04]  # one measurement 7 cm off
    q_test = _sample(ur5, 200, 13)

    def error(loss):
        cal = calibrate_chain(ur5, q, x, loss=loss, f_scale=1e-3)
        return np.abs(cal.chain.fk(q_test) - arm.chain.fk(q_test)).max()

    # Soft L1 bounds the outlier's pull (it still has one); Cauchy's fades with distance.
    plain, soft, cauchy = error("linear"), error("soft_l1"), error("cauchy")
    assert plain > 5e-3 and soft < plain / 10 and cauchy < 1e-4


def test_planar_chain_fits_in_the_plane():
    source, target = planar_2link(0.3, 0.25), planar_2link(0.32, 0.22)
    q = source.sample(10, random_state=14)
    cal = calibrate_chain(source, q, target.fk(q))
    assert cal.chain.planar and cal.n_parameters == 6  # two in-plane points, the tip's x, y
    q_test = source.sample(100, random_state=15)
    np.testing.assert_allclose(cal.chain.fk(q_test), target.fk(q_test), atol=EXACT)


def test_exported_urdf_matches_the_model_in_pinocchio(tmp_path, panda):
    import pinocchio as pin  # the oracle extra, which make always installs

    arm = perturbed_arm("panda", stiffness=None, random_state=16)
    q = _sample(panda, 40, 17)
    cal = calibrate_chain(panda, q, arm.chain.fk(q))
    names = chain_joint_names("panda")
    path = export_urdf(
        cal.chain,
        tmp_path / "calibrated.urdf",
        names.joints,
        link_names=names.links,
        base_link=names.base_link,
        tip_link=names.tip_link,
    )
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    assert [model.names[j] for j in range(1, model.njoints)] == list(names.joints)
    frame = model.getFrameId(names.tip_link)
    q_test = _sample(panda, 50, 18)
    predicted = cal.model.fk_pose(q_test)
    for qi, T in zip(q_test, predicted, strict=True):
        pin.framesForwardKinematics(model, data, qi)
        np.testing.assert_allclose(data.oMf[frame].translation, T[:3, 3], atol=1e-9)
        np.testing.assert_allclose(data.oMf[frame].rotation, T[:3, :3], atol=1e-9)


def test_chain_joint_names_of_a_description_and_of_a_file(tmp_path, ur5):
    names = chain_joint_names("ur5")
    assert names.joints[0] == "shoulder_pan_joint" and len(names.joints) == 6
    path = tmp_path / "ur5.urdf"
    path.write_text(urdf_text(ur5, names.joints, base_link="base", tip_link="flange"))
    assert chain_joint_names(path, "base", "flange").joints == names.joints
    with pytest.raises(ValueError, match="base_link and tip_link"):
        chain_joint_names(path)


def test_perturbed_arm_sags_under_gravity():
    arm = perturbed_arm("ur10", random_state=19)
    again = perturbed_arm("ur10", random_state=19)
    np.testing.assert_array_equal(arm.joint_offsets, again.joint_offsets)
    q = _sample(arm.nominal, 20, 20)
    sag = arm.effective_joints(q) - q
    # A UR10's shoulder carries ~100 N m: a few mrad at k = 2e4 N m / rad; the base joint none.
    assert 1e-3 < np.abs(sag[:, 1]).max() < 2e-2
    assert np.abs(sag[:, 0]).max() < 1e-9
    np.testing.assert_allclose(arm.fk(q), arm.chain.fk(q + sag))
    with pytest.raises(ValueError, match="gravity model"):
        perturbed_arm("xarm7")
    assert perturbed_arm("xarm7", stiffness=None, random_state=0).stiffness is None


def test_bad_input_is_refused(ur5):
    q = _sample(ur5, 10, 21)
    with pytest.raises(ValueError, match="positions must have shape"):
        calibrate_chain(ur5, q, ur5.fk(q)[:, :2])
    with pytest.raises(ValueError, match="6 columns"):
        calibrate_chain(ur5, q[:, :5], ur5.fk(q))
    with pytest.raises(ValueError, match="loss"):
        calibrate_chain(ur5, q, ur5.fk(q), loss="l1")
    with pytest.raises(TypeError, match="KinematicChain"):
        calibrate_chain("ur5", q, ur5.fk(q))
    with pytest.raises(ValueError, match="rotations must be"):
        calibrate_chain(ur5, q, ur5.fk(q), np.zeros((10, 3)))
    with pytest.raises(ValueError, match="joint_names"):
        urdf_text(ur5, ["a", "b"])
