"""One entry point for every log: :func:`read_log`, :func:`summary`, :func:`format_summary`.

A path is a ROS recording (``.bag``, a ROS 2 bag folder, ``.mcap``, ``.db3``),
a LeRobot dataset folder (``meta/info.json``), or a CSV / parquet table with a
``time`` column (seconds; every other numeric column a joint, except ``x, y,
z, qx, qy, qz, qw`` which are the end effector's pose and ``segment``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ._bagfile import is_bag
from ._log import POSE_COLUMNS, JointLog, as_names
from .clock import resample, split_segments, trim
from .effector import with_fk_pose
from .lerobot import is_lerobot, lerobot_summary, read_lerobot
from .ros import bag_summary, read_bag

__all__ = ["format_summary", "is_log", "read_log", "summary"]

_TABLE_SUFFIXES = (".csv", ".parquet")


def _table_columns(path: Path) -> list[str]:
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    if path.suffix.lower() == ".parquet":
        return list(pq.read_schema(path).names)
    with open(path, "rb") as handle:
        first = handle.readline().decode("utf-8", "replace")
    return (
        [c.strip() for c in first.strip().split(",")]
        if first
        else list(pacsv.read_csv(path).column_names)
    )


def is_log(path) -> bool:
    """Whether `path` is a recording this package reads as a log (not a plain table)."""
    path = Path(path)
    if is_lerobot(path) or (path.exists() and is_bag(path)):
        return True
    if path.is_file() and path.suffix.lower() in _TABLE_SUFFIXES:
        try:
            return "time" in _table_columns(path)
        except (OSError, ValueError):
            return False
    return False


def _read_table(path: Path, joints) -> JointLog:
    import pyarrow as pa
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    try:
        if path.suffix.lower() == ".parquet":
            table = pq.read_table(path)
        else:
            table = pacsv.read_csv(path)
    except (pa.ArrowInvalid, OSError) as err:
        raise ValueError(f"{path}: cannot read the table (truncated or corrupt?): {err}") from None
    names = table.column_names
    if "time" not in names:
        raise ValueError(f"{path} has no 'time' column: not a log (its columns: {names})")
    data = {
        n: np.asarray(table.column(n).to_numpy(zero_copy_only=False), np.float64) for n in names
    }
    pose_cols = [c for c in POSE_COLUMNS if c in data]
    joint_cols = [n for n in names if n not in ("time", "segment", *POSE_COLUMNS)]
    t = data["time"]
    if len(t) > 1 and (np.diff(t) < 0).any() and "segment" not in data:
        raise ValueError(f"{path}: the 'time' column is not increasing")
    pose = None
    if pose_cols:
        pose = np.full((len(t), 7), np.nan)
        pose[:, 6] = 1.0 if len(pose_cols) == 3 else np.nan
        for c in pose_cols:
            pose[:, POSE_COLUMNS.index(c)] = data[c]
    pos = np.column_stack([data[c] for c in joint_cols]) if joint_cols else np.empty((len(t), 0))
    nan = np.full_like(pos, np.nan)
    log = JointLog(
        times=t,
        joint_names=tuple(joint_cols),
        positions=pos,
        velocities=nan,
        efforts=nan.copy(),
        segments=data["segment"].astype(np.int64) if "segment" in data else np.zeros(len(t), int),
        pose=pose,
        source={"file": str(path), "format": "table", "time": "time column"},
        stats={"messages": len(t)},
    )
    return log if joints is None else log.select(joints)


def read_log(
    path,
    *,
    topic=None,
    joints=None,
    time: str = "header",
    ee: str | tuple[str, str] | None = None,
    robot: str | None = None,
    urdf=None,
    tip: str | None = None,
    key: str = "observation.state",
    units: str | None = None,
    episodes=None,
    rate: float | None = None,
    clock=None,
    max_gap: float | None = None,
    start: float | None = None,
    end: float | None = None,
) -> JointLog:
    """Read any log, select joints, add the end effector and put it on one clock.

    Parameters
    ----------
    path : str or path-like
        A ROS bag, bag folder, ``.mcap``, ``.db3``, LeRobot folder, or a CSV /
        parquet table with a ``time`` column.
    topic, time, ee
        ROS recordings only (see :func:`~local_procrustes.logs.read_bag`); `ee`
        is ``"BASE:TIP"`` or a pair of TF frames.
    joints : sequence of str, optional
        Joints to keep, in this order.
    robot, urdf, tip
        End effector by forward kinematics (see :func:`with_fk_pose`).
    key, units, episodes
        LeRobot datasets only (see :func:`~local_procrustes.logs.read_lerobot`).
    rate, clock, max_gap
        Resample at `rate` Hz or on `clock` (times, or another log), never
        across a gap longer than `max_gap` seconds (see :func:`resample`).
        Without either, the log keeps its own stamps, split into segments at gaps.
    start, end : float, optional
        Trim to this time span (seconds, on the log's clock), before resampling.

    Returns
    -------
    JointLog
    """
    path = Path(path)
    joints = as_names(joints)
    if isinstance(ee, str):
        parts = ee.split(":")
        if len(parts) != 2 or not all(parts):
            raise ValueError(f"ee={ee!r}: expected BASE:TIP, two TF frame names")
        ee = (parts[0], parts[1])
    if ee is not None and (robot is not None or urdf is not None):
        raise ValueError("give one source of the end effector: ee (TF) or robot / urdf")
    if is_lerobot(path):
        log = read_lerobot(path, key=key, units=units, episodes=episodes, joints=None)
        if ee is not None:
            raise ValueError(
                "a LeRobot dataset has no TF: use robot= or urdf= for the end effector"
            )
    elif path.exists() and is_bag(path):
        fk = robot is not None or urdf is not None  # forward kinematics needs the chain's joints
        log = read_bag(path, topic=topic, joints=None if fk else joints, time=time, ee=ee)
    elif path.suffix.lower() in _TABLE_SUFFIXES and path.is_file():
        log = _read_table(path, None)
    elif not path.exists():
        raise FileNotFoundError(f"{path}: no such file or folder")
    else:
        raise ValueError(
            f"{path}: not a log (expected a .bag, .mcap, .db3, a ROS 2 bag folder, a LeRobot "
            "folder with meta/info.json, or a CSV / parquet table with a 'time' column)"
        )
    if robot is not None or urdf is not None:
        log = with_fk_pose(log, robot=robot, urdf=urdf, tip_link=tip)
    if joints is not None:
        log = log.select(joints)
    if start is not None or end is not None:
        log = trim(log, start, end)
    if rate is not None or clock is not None:
        return resample(log, rate=rate, clock=clock, max_gap=max_gap)
    return split_segments(log, max_gap)


def summary(path) -> dict:
    """What a log holds, without reading it as a table (see :func:`format_summary`)."""
    path = Path(path)
    if is_lerobot(path):
        return lerobot_summary(path)
    if path.exists() and is_bag(path):
        return bag_summary(path)
    if path.is_file() and path.suffix.lower() in _TABLE_SUFFIXES:
        log = _read_table(path, None)
        return {
            "file": str(path),
            "format": "table",
            "rows": len(log),
            "joints": list(log.joint_names),
            "start": float(log.times[0]) if len(log) else None,
            "end": float(log.times[-1]) if len(log) else None,
        }
    raise ValueError(f"{path}: not a log (a ROS bag, an MCAP or db3 file, a LeRobot folder)")


def format_summary(info: dict) -> str:
    """The text ``lpa inspect`` prints for a log's :func:`summary`."""
    lines = [f"{info['file']}: {info['format']}"]
    if info["format"].startswith("lerobot"):
        lines.append(f"  robot type: {info.get('robot_type')}, fps: {info.get('fps')}")
        lines.append(
            f"  episodes: {info['episodes']} ({info['episode_indices']})"
            + (f", frames: {info['frames']}" if info.get("frames") else "")
        )
        lines.append("  features:")
        for name, feat in info["features"].items():
            names = feat.get("names")
            lines.append(
                f"    {name}: {feat.get('dtype')} {feat.get('shape')}"
                + (f" [{', '.join(names)}]" if names else "")
            )
        return "\n".join(lines)
    if info["format"] == "table":
        lines.append(f"  rows: {info['rows']}, time {info['start']} .. {info['end']}")
        lines.append(f"  joints: {', '.join(info['joints'])}")
        return "\n".join(lines)
    starts = [t["start"] for t in info["topics"] if "start" in t]
    ends = [t["end"] for t in info["topics"] if "end" in t]
    if starts:
        lines.append(
            f"  time span: {min(starts):.9f} .. {max(ends):.9f} s ({max(ends) - min(starts):.3f} s)"
        )
    lines.append("  topics:")
    for t in info["topics"]:
        rate = f", {t['rate_hz']:.4g} Hz" if "rate_hz" in t else ""
        lines.append(f"    {t['topic']}  {t['type']}  {t['count']} messages{rate}")
        if t.get("joints"):
            lines.append(f"      joints: {', '.join(t['joints'])}")
    if info.get("tf_frames"):
        lines.append(f"  TF frames: {', '.join(info['tf_frames'])}")
    return "\n".join(lines)
