"""The built-in real arms against independent references.

Three references, from the most to the least independent of this code:
1. vendor-published positions at known configurations (zero poses, from the DH tables by hand);
2. roboticstoolbox-python's FK, stored in tests/data/rtb_reference.json (regenerate with
   tests/robots/make_rtb_reference.py), so the check runs also where the toolbox is absent;
3. the live toolbox (extra ``oracle``), on the built-in models and on random DH tables in
   both conventions; skipped with a reason when it is not installed.
"""

import importlib.util
import json
from math import pi
from pathlib import Path

import numpy as np
import pytest

from local_procrustes.robots import KinematicChain, home_posture, panda, puma560, ur5, ur10

REFERENCE = Path(__file__).resolve().parents[1] / "data" / "rtb_reference.json"
ARMS = {"puma560": puma560, "ur5": ur5, "ur10": ur10, "panda": panda}


@pytest.mark.parametrize(
    "make,q,expected",
    [
        # UR5/UR10 at q = 0: (a2 + a3, -(d4 + d6), d1 - d5) with Universal Robots' DH values.
        (ur5, np.zeros(6), (-0.425 - 0.39225, -(0.10915 + 0.0823), 0.089159 - 0.09465)),
        (ur10, np.zeros(6), (-0.612 - 0.5723, -(0.163941 + 0.0922), 0.1273 - 0.1157)),
        # Puma 560 at q = 0 (Corke): (a2 + a3, -d3, d1 + d4).
        (puma560, np.zeros(6), (0.4318 + 0.0203, -0.15005, 26.45 * 0.0254 + 0.4318)),
    ],
)
def test_vendor_known_positions(make, q, expected):
    np.testing.assert_allclose(make().fk(q), expected, rtol=0, atol=1e-12)


def test_panda_zero_pose_flange():
    # q = 0 is outside the limits of joint 4: check the same table with wider limits.
    arm = panda()
    free = KinematicChain(
        arm.dh, limits=np.tile([-4.0, 4.0], (7, 1)), tool=[0, 0, 0.107], convention="modified"
    )
    # Franka: at q = 0 the flange is 0.088 m forward, at height 0.333 + 0.316 + 0.384 - 0.107 m.
    np.testing.assert_allclose(free.fk(np.zeros(7)), [0.088, 0.0, 0.926], atol=1e-12)
    np.testing.assert_allclose(free.fk_pose(np.zeros(7))[:3, 2], [0, 0, -1], atol=1e-12)


def test_limits_are_the_published_ones():
    # Puma: Corke's Robotics Toolbox table; UR: the vendor's +-360 deg; Panda: Franka Control
    # Interface docs, "Robot and interface specifications" (tables in robots/arms.py).
    deg = pi / 180
    np.testing.assert_allclose(puma560().limits[1], [-45 * deg, 225 * deg])
    np.testing.assert_allclose(ur5().limits, np.tile([-2 * pi, 2 * pi], (6, 1)))
    np.testing.assert_allclose(panda().limits[3], [-3.0718, -0.0698])
    np.testing.assert_allclose(panda().limits[5], [-0.0175, 3.7525])
    assert [make().n_joints for make in ARMS.values()] == [6, 6, 6, 7]


@pytest.mark.parametrize("name", sorted(ARMS))
def test_matches_stored_robotics_toolbox_values(name):
    ref = json.loads(REFERENCE.read_text())["arms"][name]
    arm = ARMS[name]()
    q = np.asarray(ref["q"])
    np.testing.assert_allclose(arm.fk(q), np.asarray(ref["x"]), rtol=0, atol=1e-12)
    np.testing.assert_allclose(arm.limits, np.asarray(ref["qlim"]), atol=1e-12)


def test_tool_offset():
    q = panda().sample(50, random_state=0)
    flange = panda().fk_pose(q)
    hand = panda(tool=[0.0, 0.0, 0.1034]).fk(q)  # the Franka Hand's TCP offset (Franka docs)
    np.testing.assert_allclose(hand, flange[:, :3, 3] + 0.1034 * flange[:, :3, 2], atol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(hand - flange[:, :3, 3], axis=1), 0.1034)


# -- live oracle ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def rtb():
    # Extra 'oracle', which make always installs: a broken install fails, never skips.
    import roboticstoolbox

    return roboticstoolbox


def test_live_toolbox_models(rtb):
    # The generator script sits beside this file (pytest runs with --import-mode=importlib,
    # which does not put test folders on sys.path).
    spec = importlib.util.spec_from_file_location(
        "make_rtb_reference", Path(__file__).with_name("make_rtb_reference.py")
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    rtb_models = module.rtb_models

    rng = np.random.default_rng(7)
    for name, robot in rtb_models().items():
        arm = ARMS[name]()
        q = arm.sample(30, random_state=rng)
        expected = np.array([robot.fkine(qi).t for qi in q])
        np.testing.assert_allclose(arm.fk(q), expected, rtol=0, atol=1e-12, err_msg=name)


@pytest.mark.parametrize("convention", ["standard", "modified"])
def test_live_toolbox_random_dh_tables(rtb, convention):
    rng = np.random.default_rng(11 if convention == "standard" else 12)
    link = rtb.RevoluteDH if convention == "standard" else rtb.RevoluteMDH
    plink = rtb.PrismaticDH if convention == "standard" else rtb.PrismaticMDH
    for trial in range(5):
        n = int(rng.integers(2, 8))
        dh = np.column_stack(
            [
                rng.uniform(-0.5, 0.5, n),
                rng.uniform(-pi, pi, n),
                rng.uniform(-0.5, 0.5, n),
                rng.uniform(-pi, pi, n),
            ]
        )
        types = ["P" if trial % 2 and j == 1 else "R" for j in range(n)]
        links = []
        for (a, alpha, d, off), t in zip(dh, types, strict=True):
            if t == "R":
                links.append(link(a=a, alpha=alpha, d=d, offset=off))
            else:
                links.append(plink(a=a, alpha=alpha, theta=off, offset=d))
        robot = rtb.DHRobot(links)
        limits = [(0.0, 0.5) if t == "P" else (-pi, pi) for t in types]
        tool = rng.uniform(-0.1, 0.1, 3)
        robot.tool = np.r_[np.c_[np.eye(3), tool], [[0, 0, 0, 1]]]
        arm = KinematicChain(dh, joint_types=types, limits=limits, convention=convention, tool=tool)
        q = arm.sample(20, random_state=rng)
        expected = np.array([robot.fkine(qi).A for qi in q])
        np.testing.assert_allclose(arm.fk_pose(q), expected, rtol=0, atol=1e-12)
        J = np.array([robot.jacob0(qi)[:3] for qi in q])
        np.testing.assert_allclose(arm.jacobian(q), J, rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    ("name", "factory"), [("puma560", puma560), ("ur5", ur5), ("ur10", ur10), ("panda", panda)]
)
def test_home_postures_fit_their_arms(name, factory):
    arm = factory()
    q = home_posture(name)
    assert q.shape == (arm.n_joints,) and arm.contains(q).all()
    q[0] = 99.0  # a fresh array each call: the table cannot be edited through it
    assert home_posture(name)[0] == 0.0


def test_home_posture_values_and_bad_names():
    # Puma 560: robotics-toolbox-python's Puma560.qr; Panda: libfranka's example start pose.
    np.testing.assert_array_equal(home_posture("puma560"), [0, pi / 2, -pi / 2, 0, 0, 0])
    np.testing.assert_array_equal(
        home_posture("panda"), [0, -pi / 4, 0, -3 * pi / 4, 0, pi / 2, pi / 4]
    )
    np.testing.assert_array_equal(home_posture("ur5"), home_posture("ur10"))
    # At the UR home the flange points straight down (-z), from the DH model's pose.
    R = ur5().fk_pose(home_posture("ur5"))[:3, :3]
    np.testing.assert_allclose(R[:, 2], [0, 0, -1], atol=1e-12)
    with pytest.raises(ValueError, match="known arms"):
        home_posture("kuka")
