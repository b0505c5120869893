"""Table -> bag -> table is the identity, in the three formats; writes are atomic."""

from __future__ import annotations

import numpy as np
import pytest

from local_procrustes.logs import read_bag, read_log, with_fk_pose
from local_procrustes.logs import write_joint_states as write
from local_procrustes.logs._demo import DEMO_JOINTS

NAMES = ["elbow", "wrist", "shoulder"]


@pytest.mark.parametrize("fmt", ["mcap", "db3", "bag"])
def test_round_trip_identical(tmp_path, fmt):
    rng = np.random.default_rng(0)
    ns = 1_767_225_600 * 10**9 + np.arange(50) * 8_000_000
    t = (ns // 10**9) + (ns % 10**9) * 1e-9
    q, v, e = (rng.normal(size=(50, 3)) for _ in range(3))
    out = write(tmp_path / ("t.bag" if fmt == "bag" else "t"), t, NAMES, q, v, e, format=fmt)
    log = read_bag(out)
    assert log.joint_names == tuple(NAMES)
    np.testing.assert_array_equal(log.times, t)
    for got, want in ((log.positions, q), (log.velocities, v), (log.efforts, e)):
        np.testing.assert_array_equal(got, want)
    names, table = log.table()
    again = write(
        tmp_path / ("u.bag" if fmt == "bag" else "u"),
        table[:, 0],
        names[1:],
        table[:, 1:],
        format=fmt,
    )
    np.testing.assert_array_equal(read_bag(again).table()[1], table)


def test_atomic_and_checked(tmp_path):
    t = 1.0 + np.arange(5) * 0.1
    q = np.zeros((5, 3))
    dest = write(tmp_path / "a", t, NAMES, q)
    with pytest.raises(FileExistsError, match="exists"):
        write(dest, t, NAMES, q)
    with pytest.raises(ValueError, match=r"positions of shape \(5, 2\): expected \(5, 3\)"):
        write(tmp_path / "b", t, NAMES, q[:, :2])
    with pytest.raises(ValueError, match="format='ros3'"):
        write(tmp_path / "b", t, NAMES, q, format="ros3")
    with pytest.raises(ValueError, match="increasing"):
        write(tmp_path / "b", t[::-1], NAMES, q)
    # A failure in the middle of writing leaves nothing, and the old bag untouched.
    bad = np.zeros((5, 3), dtype=object)
    bad[3, 0] = "x"
    with pytest.raises(ValueError):
        write(dest, t, NAMES, bad, overwrite=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a"]
    np.testing.assert_array_equal(read_bag(dest).positions, q)
    write(dest, t, NAMES, q + 1, overwrite=True)
    np.testing.assert_array_equal(read_bag(dest).positions, q + 1)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a"]


def test_demo_bags_and_forward_kinematics(demo_bags):
    from local_procrustes.robots import load_description

    paths = demo_bags
    ur5 = read_log(paths["ur5"], robot="ur5")
    ur10 = read_log(paths["ur10"], joints=list(DEMO_JOINTS))
    assert len(ur5) == 1001 and len(ur10) == 1626
    assert np.median(np.diff(ur10.times)) == pytest.approx(1 / 125, abs=1e-6)
    chain = load_description("ur5")
    np.testing.assert_allclose(ur5.pose[:, :3], chain.fk(ur5.positions), atol=1e-12)
    names, _ = ur5.table(orientation=True)
    assert names[-7:] == ["x", "y", "z", "qx", "qy", "qz", "qw"]
    with pytest.raises(ValueError, match="has no joint shoulder_pan_joint"):
        with_fk_pose(ur10.select(["elbow_joint"]), robot="ur10")


def test_table_with_a_time_column_is_a_log(tmp_path, demo_bags):
    from local_procrustes.logs import is_log, write_log_table

    paths = demo_bags
    ur5 = read_log(paths["ur5"], robot="ur5")
    for suffix in (".csv", ".parquet"):
        out = tmp_path / f"ur5{suffix}"
        names = write_log_table(out, ur5, orientation=True)
        assert is_log(out)
        back = read_log(out)
        assert ["time", *back.joint_names, "x", "y", "z", "qx", "qy", "qz", "qw"] == names
        np.testing.assert_array_equal(
            back.table(orientation=True)[1], ur5.table(orientation=True)[1]
        )
    # One log on the clock of another (the UR10's stamps, moved into the UR5's span).
    clock = read_log(paths["ur10"]).times - 60.0
    on = read_log(paths["ur5"], clock=clock, max_gap=1.0)
    assert on.stats["resampled_from"] == len(ur5)
    inside = clock[(clock >= ur5.times[0]) & (clock <= ur5.times[-1])]
    np.testing.assert_array_equal(on.times, inside)
    for j in range(len(on.joint_names)):
        want = np.interp(inside, ur5.times, ur5.positions[:, j])
        np.testing.assert_allclose(on.positions[:, j], want, rtol=0, atol=1e-12)


def test_write_transferred_keeps_the_joint_columns(tmp_path):
    from local_procrustes.logs import write_transferred

    cols = ["elbow", "x", "y", "z", "wrist", "support"]
    rows = np.arange(30.0).reshape(5, 6)
    t = 10.0 + np.arange(5) * 0.5
    assert write_transferred(tmp_path / "o", t, cols, rows) == ["elbow", "wrist"]
    log = read_bag(tmp_path / "o")
    np.testing.assert_array_equal(log.positions, rows[:, [0, 4]])
    np.testing.assert_array_equal(log.times, t)
    assert write_transferred(tmp_path / "o", t, cols, rows, target_joints=["wrist"]) == ["wrist"]
    assert read_bag(tmp_path / "o").joint_names == ("wrist",)
    with pytest.raises(ValueError, match=r"target joint\(s\) knee are not among"):
        write_transferred(tmp_path / "p", t, cols, rows, target_joints=["knee"])
    assert not (tmp_path / "p").exists()


def test_end_effector_from_a_urdf_by_joint_name(tmp_path):
    from pathlib import Path

    from local_procrustes.robots import from_urdf

    urdf = Path(__file__).resolve().parents[1] / "data" / "arm_3dof.urdf"
    rng = np.random.default_rng(4)
    chain = from_urdf(str(urdf), "base_link", "tool0")
    lo, hi = np.asarray(chain.limits).T
    q = lo + (hi - lo) * rng.uniform(0.05, 0.95, size=(20, 3))
    t = 5.0 + np.arange(20) * 0.01
    # Joints recorded in another order than the chain's, and a gripper joint besides.
    path = write(
        tmp_path / "u",
        t,
        ["elbow", "gripper", "yaw", "shoulder"],
        np.column_stack([q[:, 2], np.zeros(20), q[:, 0], q[:, 1]]),
    )
    log = read_log(path, urdf=urdf, tip="tool0")
    np.testing.assert_allclose(log.pose[:, :3], chain.fk(q), atol=1e-12)
    with pytest.raises(ValueError, match="urdf= needs tip_link"):
        read_log(path, urdf=urdf)
    # Degrees where radians belong: refused, naming the joint.
    deg = write(tmp_path / "d", t, ["yaw", "shoulder", "elbow"], np.rad2deg(q))
    with pytest.raises(ValueError, match=r"joint .* outside its limits .*wrong units"):
        read_log(deg, urdf=urdf, tip="tool0")
