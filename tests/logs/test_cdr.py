"""The vectorised JointState decoder equals rosbags' deserialize on every message."""

from __future__ import annotations

import numpy as np
import pytest

from local_procrustes.logs._cdr import CorruptMessage, _parse, decode_batch

JS = "sensor_msgs/msg/JointState"


def _messages(bags, fmt, rng, n=300):
    store = bags.store(fmt)
    pool = ["j1", "shoulder_pan_joint", "é_joint", "a", "gripper_finger_joint_left", "x" * 13]
    msgs = []
    for i in range(n):
        k = int(rng.integers(0, len(pool) + 1))
        names = list(rng.permutation(pool)[:k])
        pos = rng.normal(size=k)
        vel = rng.normal(size=k) if rng.random() < 0.5 else []
        eff = rng.normal(size=k) if rng.random() < 0.5 else []
        frame = ["", "base", "odom_frame"][i % 3]
        stamp = int(rng.integers(0, 2**31 - 1)) * 10**9 + int(rng.integers(0, 10**9))
        msgs.append(bags.joint_state(store, stamp, names, pos, vel, eff, frame_id=frame, seq=i))
    ser = store.serialize_ros1 if fmt == "bag" else store.serialize_cdr
    return store, [bytes(ser(m, JS)) for m in msgs]


@pytest.mark.parametrize("fmt", ["mcap", "bag"])
def test_equal_to_rosbags_on_every_message(bags, fmt):
    rng = np.random.default_rng(3)
    store, raws = _messages(bags, fmt, rng)
    deser = store.deserialize_ros1 if fmt == "bag" else store.deserialize_cdr
    groups, left = decode_batch(raws, ros1=fmt == "bag")
    assert left == []
    seen = np.zeros(len(raws), dtype=int)
    for g in groups:
        for row, i in enumerate(g.index):
            seen[i] += 1
            ref = deser(raws[i], JS)
            assert list(g.names) == list(ref.name)
            assert g.sec[row] == ref.header.stamp.sec
            assert g.nanosec[row] == ref.header.stamp.nanosec
            # Bit-for-bit: the same float64 bytes.
            np.testing.assert_array_equal(g.position[row], ref.position)
            for mine, theirs in ((g.velocity, ref.velocity), (g.effort, ref.effort)):
                if len(theirs):
                    np.testing.assert_array_equal(mine[row], theirs)
                else:
                    assert mine is None
    assert (seen == 1).all()


def test_one_layout_is_one_group(bags):
    store = bags.store("mcap")
    names = [f"panda_joint{i}" for i in range(1, 8)]
    raws = [
        bytes(store.serialize_cdr(bags.joint_state(store, 10**9 + i, names, np.full(7, i)), JS))
        for i in range(100)
    ]
    groups, left = decode_batch(raws)
    assert len(groups) == 1 and not left
    np.testing.assert_array_equal(groups[0].position[:, 0], np.arange(100))


def test_foreign_and_corrupt_messages_are_left_to_rosbags(bags):
    store = bags.store("mcap")
    good = bytes(store.serialize_cdr(bags.joint_state(store, 5, ["a", "b"], [1.0, 2.0]), JS))
    big_endian = b"\x00\x00" + good[2:]
    truncated = good[:-5]
    groups, left = decode_batch([good, big_endian, truncated])
    assert sorted(left) == [1, 2]
    assert [list(g.index) for g in groups] == [[0]]
    with pytest.raises(CorruptMessage, match=r"runs past the end|ends at byte"):
        _parse(truncated, False)


def test_names_and_values_disagree_is_refused(bags):
    store = bags.store("mcap")
    bad = bytes(store.serialize_cdr(bags.joint_state(store, 5, ["a", "b"], [1.0]), JS))
    with pytest.raises(CorruptMessage, match=r"2 names has 1 position"):
        decode_batch([bad])
