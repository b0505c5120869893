"""ROS bags in all three storages, with every pitfall planted, against the truth written."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from local_procrustes.logs import LogWarning, bag_summary, read_bag, read_log
from local_procrustes.logs._bagfile import BagFile
from local_procrustes.logs.ros import JOINT_STATE

ARM = [f"arm_joint_{i}" for i in range(1, 7)]
FINGERS = ["finger_left", "finger_right"]
T0 = 1_700_000_000 * 10**9
FORMATS = ["mcap", "db3", "bag"]


def _truth(rng):
    """Arm at 100 Hz (6 joints, shuffled order each message), gripper at 30 Hz, 0.6 s."""
    t_arm = T0 + np.arange(60) * 10_000_000
    t_grip = T0 + 3_000_000 + np.arange(18) * 33_333_333
    q_arm = rng.normal(size=(len(t_arm), 6))
    v_arm = rng.normal(size=(len(t_arm), 6))
    q_grip = rng.uniform(0, 0.04, size=(len(t_grip), 2))
    return t_arm, q_arm, v_arm, t_grip, q_grip


def _records(bags, t_arm, q_arm, v_arm, t_grip, q_grip, rng, *, zero_grip_stamps=True):
    """Two publishers on /joint_states: the driver (header stamps, log time 2 ms later, joint
    order shuffled, no effort) and the gripper (no velocity nor effort, stamps of zero)."""
    recs = []
    for i, ns in enumerate(t_arm):
        perm = rng.permutation(6)
        names = [ARM[j] for j in perm]
        q, v = q_arm[i, perm], v_arm[i, perm]

        def build(store, ns=ns, names=names, q=q, v=v):
            return bags.joint_state(store, ns, names, q, v, [])

        recs.append(("/joint_states", JOINT_STATE, ns + 2_000_000, build, "/driver"))
    for i, ns in enumerate(t_grip):
        stamp = 0 if zero_grip_stamps else ns

        def build(store, stamp=stamp, q=q_grip[i]):
            return bags.joint_state(store, stamp, FINGERS, q)

        recs.append(("/joint_states", JOINT_STATE, ns, build, "/gripper"))
    recs.append(
        (
            "/camera/info",
            "std_msgs/msg/String",
            T0,
            lambda s: s.types["std_msgs/msg/String"](data="x"),
            "/cam",
        )
    )
    recs.sort(key=lambda r: r[2])
    return recs


# Float64 seconds at today's epoch are spaced 2**-22 s (238 ns): one rounding to seconds and
# one back to nanoseconds.
_TIME_TOL_NS = 2 * np.spacing(1.8e9) * 1e9


def assert_times(seconds, ns):
    back = np.round(np.asarray(seconds) * 1e9).astype(np.int64)
    assert np.abs(back - np.asarray(ns, np.int64)).max() <= _TIME_TOL_NS


def _expected(times_ns, t_arm, q_arm, t_grip_log, q_grip):
    """Each joint's value at each row: from its own last stamp at or before the row."""
    ia = np.searchsorted(t_arm, times_ns, side="right") - 1
    ig = np.searchsorted(t_grip_log, times_ns, side="right") - 1
    assert (ia >= 0).all() and (ig >= 0).all()
    return np.hstack([q_arm[ia], q_grip[ig]])


@pytest.mark.parametrize("fmt", FORMATS)
def test_publishers_subsets_order_zero_stamps_recovered(tmp_path, bags, fmt):
    rng = np.random.default_rng(1)
    t_arm, q_arm, v_arm, t_grip, q_grip = _truth(rng)
    path = tmp_path / ("log.bag" if fmt == "bag" else "log")
    bags.write_bag(path, fmt, _records(bags, t_arm, q_arm, v_arm, t_grip, q_grip, rng))

    with pytest.warns(LogWarning, match=r"18 of 78 JointState messages have a zero header.stamp"):
        log = read_bag(path, joints=ARM + FINGERS)
    assert log.stats["zero_stamps"] == 18
    assert log.source["time"].startswith("header")
    # Rows before the gripper's first message lack its joints: dropped and counted.
    first = t_grip[0]
    assert log.stats["dropped_before_all_joints"] == int(np.count_nonzero(t_arm < first))
    truth_ns = np.sort(np.concatenate([t_arm[t_arm >= first], t_grip]))
    assert_times(log.times, truth_ns)
    want = _expected(truth_ns, t_arm, q_arm, t_grip, q_grip)
    np.testing.assert_array_equal(log.positions, want)  # exact: values are carried, not mixed
    # Velocity only from the driver; the gripper has none: NaN, not zero.
    ia = np.searchsorted(t_arm, truth_ns, side="right") - 1
    np.testing.assert_array_equal(log.velocities[:, :6], v_arm[ia])
    assert np.isnan(log.velocities[:, 6:]).all() and np.isnan(log.efforts).all()

    (js,) = [t for t in bag_summary(path)["topics"] if t["topic"] == "/joint_states"]
    assert js["count"] == 78 and sorted(js["joints"]) == sorted(ARM + FINGERS)
    # The gripper mixed in is left out by naming the arm's joints, in any order.
    arm = read_log(path, joints=ARM[::-1], time="log")
    assert arm.joint_names == tuple(ARM[::-1])
    # The gripper's messages make no rows of the arm's log (no stale copies at its times).
    assert arm.stats["messages_without_these_joints"] == 18
    assert_times(arm.times, t_arm + 2_000_000)
    np.testing.assert_array_equal(arm.positions, q_arm[:, ::-1])


@pytest.mark.parametrize("fmt", FORMATS)
def test_duplicated_and_out_of_order_stamps(tmp_path, bags, fmt):
    names = ["a", "b"]
    stamps = T0 + np.array([0, 10, 30, 20, 20, 40, 50]) * 10**6  # one swap, one duplicate
    values = np.array([[0, 0], [1, 1], [3, 3], [2, 2], [2, 2], [4, 4], [5, 5]], float)
    recs = [
        (
            "/js",
            JOINT_STATE,
            T0 + i * 10**7,
            (lambda s, i=i: bags.joint_state(s, stamps[i], names, values[i])),
            "/d",
        )
        for i in range(len(stamps))
    ]
    path = tmp_path / ("d.bag" if fmt == "bag" else "d")
    bags.write_bag(path, fmt, recs)
    log = read_bag(path)
    assert log.stats["out_of_order"] == 1
    assert log.stats["duplicate_stamps"] == 1
    assert log.stats["conflicting_duplicates"] == 0
    np.testing.assert_array_equal(log.positions[:, 0], [0, 1, 2, 3, 4, 5])
    assert (np.diff(log.times) > 0).all()


def test_gaps_become_segments_and_rates_differ(tmp_path, bags):
    t = np.concatenate([np.arange(50), 200 + np.arange(50)]) * 10**7 + T0  # 1.5 s gap
    recs = [
        ("/js", JOINT_STATE, ns, (lambda s, ns=ns, i=i: bags.joint_state(s, ns, ["a"], [i])), "")
        for i, ns in enumerate(t)
    ]
    path = bags.write_bag(tmp_path / "g", "mcap", recs)
    log = read_log(path)
    assert log.n_segments == 2 and log.stats["gaps"] == 1
    assert (log.segments[:50] == 0).all() and (log.segments[50:] == 1).all()
    resampled = read_log(path, rate=50.0)
    # Never bridged: no resampled time inside the gap.
    inside_gap = (resampled.times > (T0 + 49 * 10**7) * 1e-9) & (
        resampled.times < (T0 + 200 * 10**7) * 1e-9
    )
    assert not inside_gap.any()
    # Linear data is resampled exactly, up to the slope (100 / s) times the spacing of float
    # seconds at today's epoch (two roundings of 2**-22 s).
    expected = (resampled.times - T0 * 1e-9) * 100 - np.where(resampled.segments == 1, 150, 0)
    np.testing.assert_allclose(
        resampled.positions[:, 0], expected, rtol=0, atol=_TIME_TOL_NS * 1e-7
    )


@pytest.mark.parametrize("fmt", ["mcap", "bag"])
def test_tf_end_effector_composed_and_interpolated(tmp_path, bags, fmt):
    """world -(static)-> base -(dynamic, 50 Hz)-> tool; joints at 100 Hz. The dynamic edge
    turns about z at a constant rate and translates linearly, so slerp and linear
    interpolation are exact between its stamps."""
    t = T0 + np.arange(41) * 10**7
    t_tf = T0 + np.arange(21) * 2 * 10**7
    omega, speed = 0.5, np.array([0.1, -0.2, 0.05])

    def pose(ns):
        s = (ns - T0) * 1e-9
        th = omega * s
        return speed * s + [0.3, 0, 0.2], [0, 0, np.sin(th / 2), np.cos(th / 2)]

    recs = [
        ("/js", JOINT_STATE, ns, (lambda s, ns=ns: bags.joint_state(s, ns, ["a"], [1])), "")
        for ns in t
    ]
    recs.append(
        (
            "/tf_static",
            "tf2_msgs/msg/TFMessage",
            T0,
            lambda s: bags.tf_message(s, [(T0, "world", "base", [0, 0, 1.0], [0, 0, 0, 1])]),
            "",
        )
    )
    for ns in t_tf:
        p, q = pose(ns)
        recs.append(
            (
                "/tf",
                "tf2_msgs/msg/TFMessage",
                ns,
                (lambda s, ns=ns, p=p, q=q: bags.tf_message(s, [(ns, "base", "tool", p, q)])),
                "",
            )
        )
    recs.sort(key=lambda r: r[2])
    path = tmp_path / ("tf.bag" if fmt == "bag" else "tf")
    bags.write_bag(path, fmt, recs)
    log = read_bag(path, ee=("world", "tool"))
    assert len(log) == 41
    for row, ns in enumerate(t):
        p, q = pose(ns)
        np.testing.assert_allclose(log.pose[row, :3], np.add(p, [0, 0, 1.0]), atol=1e-12)
        np.testing.assert_allclose(log.pose[row, 3:], q, atol=1e-12)
    with pytest.raises(ValueError, match=r"frames are: base, tool, world"):
        read_bag(path, ee=("world", "flange"))
    info = bag_summary(path)
    assert info["tf_frames"] == ["base", "tool", "world"]
    topics = {t["topic"]: t for t in info["topics"]}
    assert topics["/tf"]["count"] == 21 and topics["/tf_static"]["count"] == 1
    assert topics["/tf"]["rate_hz"] == pytest.approx(50.0, rel=1e-9)
    assert topics["/js"]["count"] == 41 and topics["/js"]["joints"] == ["a"]
    assert topics["/js"]["rate_hz"] == pytest.approx(100.0, rel=1e-9)


def test_mcap_from_a_second_writer(tmp_path, bags):
    rng = np.random.default_rng(7)
    q = rng.normal(size=(40, 3))
    recs = []
    for i in range(40):
        ns = T0 + i * 8_000_000
        recs.append(
            (
                ns + 1000,
                {
                    "header": {
                        "stamp": {"sec": ns // 10**9, "nanosec": ns % 10**9},
                        "frame_id": "",
                    },
                    "name": ["x1", "x2", "x3"][:: 1 if i % 2 else -1],
                    "position": list(q[i, :: 1 if i % 2 else -1]),
                    "velocity": [],
                    "effort": [],
                },
            )
        )
    path = bags.write_mcap_ros2(tmp_path / "other.mcap", recs)
    log = read_bag(path)
    assert log.joint_names == ("x3", "x2", "x1")  # order of first appearance
    np.testing.assert_array_equal(log.select(["x1", "x2", "x3"]).positions, q)
    assert_times(log.times, T0 + np.arange(40) * 8_000_000)
    assert log.source["format"] == "mcap"


def test_bare_db3_and_mcap_inside_folders(tmp_path, bags):
    recs = [
        (
            "/js",
            JOINT_STATE,
            T0 + i * 10**6,
            (lambda s, i=i: bags.joint_state(s, T0 + i * 10**6, ["a"], [i])),
            "",
        )
        for i in range(5)
    ]
    for fmt in ("db3", "mcap"):
        folder = bags.write_bag(tmp_path / fmt, fmt, recs)
        (bare,) = folder.glob(f"*.{fmt}")
        np.testing.assert_array_equal(read_bag(bare).positions[:, 0], np.arange(5))


def test_errors_are_clear(tmp_path, bags):
    recs = [
        ("/joint_states", JOINT_STATE, T0, lambda s: bags.joint_state(s, T0, ["a"], [1]), ""),
        (
            "/other",
            "std_msgs/msg/String",
            T0,
            lambda s: s.types["std_msgs/msg/String"](data=""),
            "",
        ),
    ]
    path = bags.write_bag(tmp_path / "e", "mcap", recs)
    with pytest.raises(ValueError, match=r"topic '/nope' is not in .*: /joint_states \(sensor"):
        read_bag(path, topic="/nope")
    with pytest.raises(ValueError, match=r"holds std_msgs/msg/String, expected"):
        read_bag(path, topic="/other")
    with pytest.raises(ValueError, match=r"unknown joint name.*elbow.*name: a"):
        read_bag(path, joints=["elbow"])
    with pytest.raises(ValueError, match=r"time='stamp'"):
        read_bag(path, time="stamp")
    (mcap,) = path.glob("*.mcap")
    data = mcap.read_bytes()
    broken = tmp_path / "broken.mcap"
    broken.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match=r"cannot read the recording") as err:
        read_bag(broken)
    assert "\n" not in str(err.value)
    garbage = tmp_path / "garbage.bag"
    garbage.write_bytes(b"#ROSBAG V2.0\n" + b"\x01" * 100)
    with pytest.raises(ValueError, match=r"cannot read the recording"):
        read_bag(garbage)
    with pytest.raises(FileNotFoundError):
        BagFile(tmp_path / "missing.mcap")


def test_all_zero_stamps_use_log_time_said_once(tmp_path, bags):
    recs = [
        (
            "/js",
            JOINT_STATE,
            T0 + i * 10**7,
            (lambda s, i=i: bags.joint_state(s, 0, ["a"], [i])),
            "",
        )
        for i in range(10)
    ]
    path = bags.write_bag(tmp_path / "z", "db3", recs)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        log = read_bag(path)
    assert sum(issubclass(w.category, LogWarning) for w in caught) == 1
    assert_times(log.times, T0 + np.arange(10) * 10**7)


def _same_logs(a, b):
    assert a.joint_names == b.joint_names and a.stats == b.stats
    np.testing.assert_array_equal(a.times, b.times)
    for x, y in ((a.positions, b.positions), (a.velocities, b.velocities), (a.efforts, b.efforts)):
        np.testing.assert_array_equal(x, y)
    if a.pose is not None:
        np.testing.assert_array_equal(a.pose, b.pose)


def test_mcap_block_scan_equals_rosbags_reader(tmp_path, bags, monkeypatch):
    """The NumPy scan of MCAP chunks gives what rosbags' reader plus deserialize gives:
    two interleaved publishers (short runs), TF, an uncompressed and a zstd file."""
    from local_procrustes.logs import ros

    rng = np.random.default_rng(5)
    t_arm, q_arm, v_arm, t_grip, q_grip = _truth(rng)
    recs = _records(bags, t_arm, q_arm, v_arm, t_grip, q_grip, rng, zero_grip_stamps=False)
    recs += [
        (
            "/tf",
            "tf2_msgs/msg/TFMessage",
            ns,
            (
                lambda s, ns=ns: bags.tf_message(
                    s, [(ns, "base", "tool", [ns * 1e-12, 0, 0], [0, 0, 0, 1])]
                )
            ),
            "",
        )
        for ns in t_arm[::3]
    ]
    recs.sort(key=lambda r: r[2])
    path = bags.write_bag(tmp_path / "m", "mcap", recs)
    zstd = bags.write_mcap_ros2(
        tmp_path / "z.mcap",
        [
            (
                T0 + i * 10**6,
                {
                    "header": {"stamp": {"sec": 1, "nanosec": i}, "frame_id": "b"},
                    "name": ["p", "q"],
                    "position": [i, -i],
                    "velocity": [],
                    "effort": [0.5, i],
                },
            )
            for i in range(500)
        ],
    )
    real = ros._read_rosbags

    def refused(*args):
        raise AssertionError("the MCAP scan fell back to rosbags")

    monkeypatch.setattr(ros, "_read_rosbags", refused)
    fast = [read_bag(path, ee=("base", "tool"), time="log"), read_bag(zstd)]
    calls = []
    monkeypatch.setattr(ros, "_single_mcap", lambda bag: None)
    monkeypatch.setattr(ros, "_read_rosbags", lambda *a: calls.append(1) or real(*a))
    slow = [read_bag(path, ee=("base", "tool"), time="log"), read_bag(zstd)]
    assert len(calls) == 2
    for a, b in zip(fast, slow, strict=True):
        _same_logs(a, b)
    np.testing.assert_array_equal(fast[1].efforts[:, 1], np.arange(500))


@pytest.mark.parametrize("fmt", FORMATS)
def test_every_message_equals_rosbags_deserialize(tmp_path, bags, fmt):
    """Each row of the log against rosbags' own AnyReader + deserialize of its message."""
    from rosbags.highlevel import AnyReader

    rng = np.random.default_rng(11)
    names = ["q1", "q2", "q3", "q4"]
    recs = []
    for i in range(200):
        perm = list(rng.permutation(names))
        vel = rng.normal(size=4) if i % 3 else []
        ns = T0 + i * 5_000_000

        q, e, frame = rng.normal(size=4), rng.normal(size=4), "base" * (i % 2)

        def build(s, ns=ns, perm=perm, q=q, v=vel, e=e, frame=frame):
            return bags.joint_state(s, ns, perm, q, v, e, frame_id=frame)

        recs.append(("/joint_states", JOINT_STATE, ns + 7, build, "/d"))
    path = bags.write_bag(tmp_path / ("e.bag" if fmt == "bag" else "e"), fmt, recs)
    log = read_bag(path, joints=names)
    assert len(log) == 200
    with AnyReader([path]) as reader:
        for row, (conn, _, raw) in enumerate(reader.messages(connections=reader.connections)):
            msg = reader.deserialize(raw, conn.msgtype)
            cols = [names.index(n) for n in msg.name]
            np.testing.assert_array_equal(log.positions[row, cols], msg.position)
            np.testing.assert_array_equal(log.efforts[row, cols], msg.effort)
            if len(msg.velocity):
                np.testing.assert_array_equal(log.velocities[row, cols], msg.velocity)
            else:
                assert np.isnan(log.velocities[row]).all()
            stamp = msg.header.stamp
            ns = stamp.sec * 10**9 + stamp.nanosec
            assert_times(log.times[row : row + 1], [ns])


@pytest.mark.parametrize("fmt", FORMATS)
def test_truncated_recording_is_one_clear_error(tmp_path, fmt):
    from local_procrustes.logs import write_joint_states

    t = 1.7e9 + np.arange(2000) / 100
    path = tmp_path / ("t.bag" if fmt == "bag" else "t")
    write_joint_states(path, t, ["a", "b"], np.zeros((2000, 2)), format=fmt)
    (storage,) = [path] if fmt == "bag" else path.glob(f"*.{fmt}")
    storage.write_bytes(storage.read_bytes()[: storage.stat().st_size // 2])
    with pytest.raises(ValueError, match=r"cannot read the recording \(truncated or corrupt\?\)"):
        read_bag(path)


def test_flipped_byte_in_a_checked_chunk_is_refused(tmp_path, bags):
    """mcap-ros2-support records chunk CRCs: a damaged value is an error, never a number."""
    recs = [
        (
            T0 + i * 10**6,
            {
                "header": {"stamp": {"sec": 1, "nanosec": i}, "frame_id": ""},
                "name": ["p"],
                "position": [1.25 * i],
                "velocity": [],
                "effort": [],
            },
        )
        for i in range(300)
    ]
    path = bags.write_mcap_ros2(tmp_path / "c.mcap", recs, compression="none")
    np.testing.assert_array_equal(read_bag(path).positions[:, 0], 1.25 * np.arange(300))
    data = bytearray(path.read_bytes())
    at = data.find(np.float64(1.25 * 150).tobytes())
    data[at + 7] ^= 0x10
    path.write_bytes(bytes(data))
    with pytest.raises(ValueError, match="fails its CRC check: the file is corrupt"):
        read_bag(path)
