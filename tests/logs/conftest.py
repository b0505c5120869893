"""Real recordings for the log tests, written by rosbags (three storages) and mcap-ros2-support."""

from __future__ import annotations

import io
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

JS = "sensor_msgs/msg/JointState"
TF = "tf2_msgs/msg/TFMessage"

_JS_MSGDEF = """std_msgs/Header header
string[] name
float64[] position
float64[] velocity
float64[] effort
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
"""


def _store(fmt: str):
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    if fmt != "bag":
        return get_typestore(Stores.ROS2_HUMBLE)
    store = get_typestore(Stores.ROS1_NOETIC)  # noetic's store lacks tf2_msgs: add it
    store.register(
        get_types_from_msg("geometry_msgs/TransformStamped[] transforms", "tf2_msgs/msg/TFMessage")
    )
    return store


def joint_state(store, stamp_ns: int, names, pos, vel=(), eff=(), frame_id="", seq=0):
    """A rosbags JointState message object."""
    T = store.types["builtin_interfaces/msg/Time"]
    H = store.types["std_msgs/msg/Header"]
    stamp = T(sec=int(stamp_ns // 10**9), nanosec=int(stamp_ns % 10**9))
    header = (
        H(seq=seq, stamp=stamp, frame_id=frame_id)
        if "seq" in H.__dataclass_fields__
        else H(stamp=stamp, frame_id=frame_id)
    )
    f = np.float64
    return store.types[JS](
        header=header,
        name=list(names),
        position=np.asarray(pos, f),
        velocity=np.asarray(vel, f),
        effort=np.asarray(eff, f),
    )


def tf_message(store, transforms):
    """TFMessage of (stamp_ns, parent, child, xyz, xyzw) tuples."""
    T = store.types["builtin_interfaces/msg/Time"]
    H = store.types["std_msgs/msg/Header"]
    V = store.types["geometry_msgs/msg/Vector3"]
    Q = store.types["geometry_msgs/msg/Quaternion"]
    TS = store.types["geometry_msgs/msg/TransformStamped"]
    Tr = store.types["geometry_msgs/msg/Transform"]
    out = []
    for ns, parent, child, p, q in transforms:
        stamp = T(sec=int(ns // 10**9), nanosec=int(ns % 10**9))
        header = (
            H(seq=0, stamp=stamp, frame_id=parent)
            if "seq" in H.__dataclass_fields__
            else H(stamp=stamp, frame_id=parent)
        )
        out.append(
            TS(
                header=header,
                child_frame_id=child,
                transform=Tr(translation=V(x=p[0], y=p[1], z=p[2]), rotation=Q(*q)),
            )
        )
    return store.types[TF](transforms=out)


def write_bag(path: Path, fmt: str, records) -> Path:
    """Write `records` = [(topic, msgtype, log_ns, build(store) -> msg, callerid)] with rosbags.

    `fmt` is 'mcap' or 'db3' (ROS 2 bag folders) or 'bag' (ROS 1). One connection is
    made a (topic, callerid): ROS 1 bags keep several publishers of one topic apart.
    """
    store = _store(fmt)
    if fmt == "bag":
        from rosbags.rosbag1 import Writer

        writer, ser = Writer(path), store.serialize_ros1
    else:
        from rosbags.rosbag2 import StoragePlugin, Writer

        plugin = StoragePlugin.MCAP if fmt == "mcap" else StoragePlugin.SQLITE3
        writer, ser = Writer(path, version=9, storage_plugin=plugin), store.serialize_cdr
    conns = {}
    with writer:
        for topic, msgtype, log_ns, build, caller in records:
            key = (topic, caller if fmt == "bag" else None)
            if key not in conns:
                extra = {"callerid": caller} if fmt == "bag" and caller else {}
                conns[key] = writer.add_connection(topic, msgtype, typestore=store, **extra)
            writer.write(conns[key], int(log_ns), ser(build(store), msgtype))
    return path


def write_mcap_ros2(path: Path, records, compression: str = "zstd") -> Path:
    """A bare .mcap of JointStates with mcap-ros2-support: records = [(log_ns, dict)]."""
    from mcap.writer import CompressionType
    from mcap_ros2.writer import Writer

    kind = {"zstd": CompressionType.ZSTD, "none": CompressionType.NONE}[compression]
    with open(path, "wb") as handle:
        writer = Writer(handle, compression=kind)
        schema = writer.register_msgdef(JS, _JS_MSGDEF)
        for log_ns, msg in records:
            writer.write_message("/joint_states", schema, msg, log_time=log_ns, publish_time=log_ns)
        writer.finish()
    return path


@pytest.fixture
def bags():
    """The writers above, for the tests."""
    return SimpleNamespace(
        joint_state=joint_state,
        tf_message=tf_message,
        write_bag=write_bag,
        write_mcap_ros2=write_mcap_ros2,
        store=_store,
        io=io,
    )


@pytest.fixture(scope="session")
def demo_bags(tmp_path_factory):
    """The README's two demo bags (UR5 at 100 Hz, UR10 at 125 Hz), written once; read only."""
    from local_procrustes.logs import write_demo_bags

    return write_demo_bags(tmp_path_factory.mktemp("demo"))
