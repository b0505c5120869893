"""Write joint trajectories as ``sensor_msgs/JointState`` recordings, atomically.

Formats: ``"mcap"`` and ``"db3"`` are ROS 2 bag folders (``metadata.yaml`` plus
the storage file; ``ros2 bag play OUT`` replays them), ``"bag"`` a ROS 1 bag
file. Everything is written with ``rosbags``' writers under a temporary name
beside the destination and renamed into place at the end: an interrupted or
failed write leaves nothing half-written, and an existing destination
untouched until the new one is complete.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["FORMATS", "write_joint_states", "write_transferred"]

FORMATS = ("mcap", "db3", "bag")
JOINT_STATE = "sensor_msgs/msg/JointState"


def _check(times, names, positions, velocities, efforts):
    t = np.asarray(times, dtype=np.float64)
    names = [str(n) for n in names]
    p = np.asarray(positions, dtype=np.float64)
    if t.ndim != 1:
        raise ValueError(f"times must be 1-D, got shape {t.shape}")
    if p.ndim != 2 or p.shape != (len(t), len(names)):
        raise ValueError(
            f"positions of shape {p.shape}: expected ({len(t)}, {len(names)}), "
            "one row a time and one column a joint name"
        )
    if len(set(names)) != len(names) or not all(names):
        raise ValueError(f"joint names must be distinct and non-empty: {names}")
    if not np.isfinite(t).all() or (len(t) > 1 and (np.diff(t) < 0).any()) or (t < 0).any():
        raise ValueError("times must be finite, non-negative seconds in increasing order")
    extra = []
    for what, arr in (("velocities", velocities), ("efforts", efforts)):
        if arr is None:
            extra.append(None)
            continue
        arr = np.asarray(arr, dtype=np.float64)
        if arr.shape != p.shape:
            raise ValueError(f"{what} of shape {arr.shape}: expected {p.shape} like positions")
        extra.append(arr)
    return t, names, p, *extra


def _stamp_ns(seconds: np.ndarray) -> np.ndarray:
    # Round to whole nanoseconds (float seconds hold ~0.2 us at today's epoch anyway).
    return np.round(seconds * 1e9).astype(np.int64)


def write_joint_states(
    path,
    times,
    names,
    positions,
    velocities=None,
    efforts=None,
    *,
    format: str = "mcap",
    topic: str = "/joint_states",
    frame_id: str = "",
    log_times=None,
    overwrite: bool = False,
) -> Path:
    """Write one JointState message a row.

    Parameters
    ----------
    path : str or path-like
        The bag folder (``mcap``, ``db3``) or the ``.bag`` file to create.
    times : array-like of shape (N,)
        Seconds since the epoch, increasing: each message's ``header.stamp``.
    names : sequence of str
        Joint names, one a column.
    positions : array-like of shape (N, J)
    velocities, efforts : array-like of shape (N, J), optional
        Left empty in the messages when not given (or a row that is all NaN).
    format : {'mcap', 'db3', 'bag'}, default='mcap'
    topic : str, default='/joint_states'
    frame_id : str, default=''
    log_times : array-like of shape (N,), optional
        The recorder's times in seconds (default: the stamps).
    overwrite : bool, default=False
        Replace an existing destination (only once the new one is complete).

    Returns
    -------
    Path
        The written path.
    """
    if format not in FORMATS:
        raise ValueError(f"format={format!r}: expected one of {', '.join(FORMATS)}")
    t, names, p, v, e = _check(times, names, positions, velocities, efforts)
    stamps = _stamp_ns(t)
    logs = stamps if log_times is None else _stamp_ns(np.asarray(log_times, dtype=np.float64))
    if logs.shape != stamps.shape:
        raise ValueError(f"log_times of shape {logs.shape}: expected {stamps.shape}")
    path = Path(path)
    if path.exists() and not overwrite:
        raise FileExistsError(f"{path} exists: choose another name, or overwrite it")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmpdir = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent))
    try:
        tmp = tmpdir / path.name
        rows = zip(
            stamps,
            logs,
            p,
            v if v is not None else [None] * len(t),
            e if e is not None else [None] * len(t),
            strict=True,
        )
        _write(tmp, format, topic, frame_id, names, rows)
        if format == "bag":
            os.replace(tmp, path)
        else:
            _replace_dir(tmp, path)
    finally:
        shutil.rmtree(tmpdir, ignore_errors=True)
    return path


_NOT_JOINTS = ("time", "segment", "support", "x", "y", "z", "qx", "qy", "qz", "qw")


def write_transferred(
    path, times, columns, rows, *, format: str = "mcap", target_joints=None, topic="/joint_states"
) -> list[str]:
    """Write transferred rows (``lpa transfer --format bag|mcap|db3``) as JointStates.

    Parameters
    ----------
    path : path-like
        The bag folder (``mcap``, ``db3``) or ``.bag`` file; replaced once complete.
    times : array-like of shape (N,)
        Seconds of each row (the source log's ``time`` column).
    columns : sequence of str
        The names of the columns of `rows` (the model's target columns).
    rows : array-like of shape (N, len(columns))
    target_joints : sequence of str, optional
        Joint names to write, in this order (default: every column that is not
        ``time``, ``segment``, ``support`` or an end-effector column ``x .. qw``).

    Returns
    -------
    list of str
        The joint names written.
    """
    columns = [str(c) for c in columns]
    values = np.asarray(rows, dtype=np.float64)
    if values.ndim != 2 or values.shape[1] != len(columns):
        raise ValueError(f"rows of shape {values.shape} for {len(columns)} columns")
    if target_joints is None:
        names = [c for c in columns if c not in _NOT_JOINTS]
    else:
        names = [target_joints] if isinstance(target_joints, str) else list(target_joints)
        missing = [n for n in names if n not in columns]
        if missing:
            raise ValueError(
                f"target joint(s) {', '.join(missing)} are not among the transferred "
                f"columns: {', '.join(columns)}"
            )
    if not names:
        raise ValueError(f"no joint column among {', '.join(columns)}: name them (--target-joints)")
    cols = [columns.index(n) for n in names]
    write_joint_states(
        path, times, names, values[:, cols], format=format, topic=topic, overwrite=True
    )
    return names


def _replace_dir(new: Path, path: Path) -> None:
    if path.exists():
        if not path.is_dir():
            path.unlink()
        else:
            old = path.with_name(f".{path.name}.old")
            shutil.rmtree(old, ignore_errors=True)
            os.replace(path, old)
            os.replace(new, path)
            shutil.rmtree(old, ignore_errors=True)
            return
    os.replace(new, path)


def _write(tmp: Path, format: str, topic: str, frame_id: str, names, rows) -> None:
    from rosbags.typesys import Stores, get_typestore

    empty = np.empty(0, dtype=np.float64)

    def vec(a):
        return empty if a is None or np.isnan(a).all() else np.ascontiguousarray(a)

    if format == "bag":
        from rosbags.rosbag1 import Writer

        store = get_typestore(Stores.ROS1_NOETIC)
        writer, serialize = Writer(tmp), store.serialize_ros1
    else:
        from rosbags.rosbag2 import StoragePlugin, Writer

        store = get_typestore(Stores.ROS2_HUMBLE)
        plugin = StoragePlugin.MCAP if format == "mcap" else StoragePlugin.SQLITE3
        writer, serialize = Writer(tmp, version=9, storage_plugin=plugin), store.serialize_cdr
    JointState = store.types[JOINT_STATE]
    Header = store.types["std_msgs/msg/Header"]
    Time = store.types["builtin_interfaces/msg/Time"]
    with writer:
        conn = writer.add_connection(topic, JOINT_STATE, typestore=store)
        for seq, (ns, log_ns, pos, vel, eff) in enumerate(rows):
            stamp = Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))
            header = (
                Header(seq=seq, stamp=stamp, frame_id=frame_id)
                if format == "bag"
                else Header(stamp=stamp, frame_id=frame_id)
            )
            msg = JointState(
                header=header,
                name=list(names),
                position=np.ascontiguousarray(pos),
                velocity=vec(vel),
                effort=vec(eff),
            )
            writer.write(conn, int(log_ns), serialize(msg, JOINT_STATE))
