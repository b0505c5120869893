"""The arm simulator against Pinocchio's own identities, and its unmodelled effects."""

import numpy as np
import pinocchio as pin
import pytest

from local_procrustes.robots.dynamics import (
    ARMS,
    ArmDynamics,
    UnmodelledEffects,
    typical_effects,
)

# Double-precision recursions over ~7 bodies: rounding stays ~1e-12 of the torque scale
# (hundreds of N m); 1e-9 leaves three orders of margin.
RTOL = 1e-9


def _states(arm, n, seed):
    rng = np.random.default_rng(seed)
    q = arm.home + rng.uniform(-0.8, 0.8, (n, arm.n_joints))
    return q, rng.uniform(-2, 2, (n, arm.n_joints)), rng.uniform(-4, 4, (n, arm.n_joints))


@pytest.fixture(scope="module", params=sorted(ARMS))
def real_arm(request):
    return ArmDynamics(request.param, typical_effects(request.param, random_state=0))


def test_inverse_dynamics_is_the_lagrangian(real_arm):
    """tau - friction = M qdd + dM/dt qd - ½ d(qdᵀ M qd)/dq + dV/dq (Euler-Lagrange).

    Independent of RNEA: M from CRBA and V from the potential energy, their derivatives by
    central differences (h = 1e-5 rad). Truncation is ~h²/6 times M's third derivative
    (~1e-11) and rounding ~eps/h (~2e-11), relative to the torques; 1e-7 leaves three
    orders of margin, while a missing payload or armature term is a 1e-2 relative error.
    """
    q, qd, qdd = _states(real_arm, 3, 1)
    tau = real_arm.inverse_dynamics(q, qd, qdd) - real_arm.friction(qd)
    model = real_arm.model_true
    data = model.createData()
    h = 1e-5

    def energy(qi):
        return pin.computePotentialEnergy(model, data, qi)

    mass = real_arm.mass_matrix
    n = real_arm.n_joints
    for i in range(len(q)):
        M_dot = (mass(q[i] + h * qd[i]) - mass(q[i] - h * qd[i])) / (2 * h)
        grad_kinetic, grad_potential = np.empty(n), np.empty(n)
        for k in range(n):
            e = np.zeros(n)
            e[k] = h
            grad_kinetic[k] = 0.5 * qd[i] @ (mass(q[i] + e) - mass(q[i] - e)) @ qd[i] / (2 * h)
            grad_potential[k] = (energy(q[i] + e) - energy(q[i] - e)) / (2 * h)
        expected = mass(q[i]) @ qdd[i] + M_dot @ qd[i] - grad_kinetic + grad_potential
        np.testing.assert_allclose(tau[i], expected, rtol=0, atol=1e-7 * np.abs(expected).max())


def test_forward_dynamics_inverts_inverse_dynamics(real_arm):
    q, qd, qdd = _states(real_arm, 50, 2)
    tau = real_arm.inverse_dynamics(q, qd, qdd)
    back = real_arm.forward_dynamics(q, qd, tau)
    # ABA solves M qdd = b; the error is cond(M) times rounding (cond < 1e4 here).
    np.testing.assert_allclose(back, qdd, atol=1e-8)
    one = real_arm.step_acceleration(q[0], qd[0], tau[0])
    np.testing.assert_allclose(one, qdd[0], atol=1e-8)


def test_effects_zero_when_disabled(real_arm):
    q, qd, qdd = _states(real_arm, 20, 3)
    plain = ArmDynamics(real_arm.name)
    np.testing.assert_array_equal(plain.inverse_dynamics(q, qd, qdd), plain.rigid_body(q, qd, qdd))
    off = real_arm.effects.without("friction", "armature", "payload", "noise")
    quiet = ArmDynamics(real_arm.name, off)
    np.testing.assert_allclose(
        quiet.inverse_dynamics(q, qd, qdd, noise=True, random_state=0),
        real_arm.rigid_body(q, qd, qdd),
        rtol=0,
        atol=1e-12,
    )
    # ...and with every effect on, the torques are the description's plus each effect's own
    # (the dynamics are linear in the inertias and the armature: superposition is exact up
    # to rounding), each of them a visible share of the torques.
    rigid = real_arm.rigid_body(q, qd, qdd)
    parts = [real_arm.friction(qd)]
    for name in ("armature", "payload"):
        others = [e for e in ("friction", "armature", "payload", "noise") if e != name]
        alone = ArmDynamics(real_arm.name, real_arm.effects.without(*others))
        parts.append(alone.inverse_dynamics(q, qd, qdd) - rigid)
    scale = np.abs(rigid).max()
    np.testing.assert_allclose(
        real_arm.inverse_dynamics(q, qd, qdd), rigid + sum(parts), rtol=0, atol=1e-9 * scale
    )
    for part in parts:
        assert np.abs(part).max() > 1e-3 * scale


def test_each_effect_has_its_closed_form():
    arm = ArmDynamics("ur10")
    n = arm.n_joints
    q, qd, qdd = _states(arm, 10, 4)
    visc, coul, v0, armature = 3.0, 2.0, 0.1, 0.4
    fr = ArmDynamics("ur10", UnmodelledEffects(viscous=visc, coulomb=coul, coulomb_velocity=v0))
    np.testing.assert_allclose(
        fr.inverse_dynamics(q, qd, qdd) - arm.rigid_body(q, qd, qdd),
        visc * qd + coul * np.tanh(qd / v0),
        atol=1e-9,
    )
    ar = ArmDynamics("ur10", UnmodelledEffects(armature=armature))
    np.testing.assert_allclose(
        ar.inverse_dynamics(q, qd, qdd) - arm.rigid_body(q, qd, qdd), armature * qdd, atol=1e-9
    )
    # A static payload of mass m at point p: tau = -J_p(q)^T m g (J_p its position Jacobian).
    m, offset = 2.0, np.array([0.0, 0.0, 0.05])
    pl = ArmDynamics("ur10", UnmodelledEffects(payload_mass=m, payload_offset=tuple(offset)))
    zero = np.zeros(n)
    _, R = arm.tip_pose(q[0])
    model, data = arm.model_nominal, arm.model_nominal.createData()
    J = pin.computeFrameJacobian(model, data, q[0], arm.tip_frame, pin.LOCAL_WORLD_ALIGNED)
    r = R @ offset
    skew = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
    J_p = J[:3] - skew @ J[3:]
    expected = -J_p.T @ (m * model.gravity.linear)
    got = pl.inverse_dynamics(q[0], zero, zero) - arm.rigid_body(q[0], zero, zero)
    np.testing.assert_allclose(got, expected, atol=1e-9)


def test_noise_is_seeded_and_has_its_std():
    arm = ArmDynamics("ur5", UnmodelledEffects(noise_std=0.5))
    a, b = arm.noise(20_000, 7), arm.noise(20_000, 7)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, arm.noise(20_000, 8))
    # The sample std of N normal draws has relative standard error 1/sqrt(2N) = 0.5 %.
    np.testing.assert_allclose(a.std(axis=0), 0.5, rtol=4 * 0.005)


def test_typical_effects_deterministic_and_named():
    e1, e2 = typical_effects("ur10", random_state=3), typical_effects("ur10", random_state=3)
    assert e1 == e2
    assert e1 != typical_effects("ur10", random_state=4)
    assert e1.payload_mass == 2.0
    none = typical_effects("ur10", payload_mass=0, friction=False, armature=False, noise=False)
    assert none.coulomb == 0.0 and none.armature == 0.0 and none.noise_std == 0.0
    with pytest.raises(ValueError, match="unknown effect"):
        e1.without("gravity")


def test_bad_input():
    with pytest.raises(ValueError, match="unknown arm"):
        ArmDynamics("r2d2")
    with pytest.raises(TypeError, match="UnmodelledEffects"):
        ArmDynamics("ur5", effects={"viscous": 1})
    with pytest.raises(ValueError, match="one value per joint"):
        ArmDynamics("ur5", UnmodelledEffects(viscous=(1.0, 2.0)))
    arm = ArmDynamics("ur5")
    with pytest.raises(ValueError, match="6 columns"):
        arm.inverse_dynamics(np.zeros((2, 5)), np.zeros((2, 5)), np.zeros((2, 5)))
    with pytest.raises(ValueError, match="same shape"):
        arm.inverse_dynamics(np.zeros((2, 6)), np.zeros((3, 6)), np.zeros((2, 6)))
    with pytest.raises(ValueError, match=r"finite|NaN|infinity"):
        arm.rigid_body(np.full(6, np.nan), np.zeros(6), np.zeros(6))
