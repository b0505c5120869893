"""ROS 1 bags, ROS 2 bags and bare MCAP / sqlite3 files to a :class:`JointLog`.

``sensor_msgs/JointState`` is read by joint **name**, never by position in the
message: messages from several publishers that each carry a subset of the
joints are merged, each joint's value carried from its own last stamp. Times
come from ``header.stamp`` (``time="header"``), falling back to the log time
for messages whose stamp is zero (said once, by a :class:`LogWarning`), or from
the log time (``time="log"``). The end effector can come from
``tf2_msgs/TFMessage`` on ``/tf`` and ``/tf_static``.

Serialised JointStates are decoded by the vectorised decoder of
:mod:`._cdr`; any message it does not handle goes through ``rosbags``'
``deserialize``. An MCAP file (bare, or the one file of a ROS 2 bag folder) is
read chunk by chunk as NumPy blocks (:mod:`._mcap_scan`), the other storages
and any MCAP file that scanner declines through ``rosbags``' readers. Memory:
the table itself (about 3 x 8 bytes a joint a message, plus the stamps) and one
chunk or batch of raw messages, never the raw messages of the whole log.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from ._bagfile import BagFile
from ._cdr import CorruptMessage, DecodedGroup, decode_batch, decode_block
from ._log import JointLog, as_names, assemble
from ._mcap_scan import Unsupported, channels_by_topic, scan
from ._tf import TFTree

__all__ = ["LogWarning", "bag_summary", "read_bag"]

JOINT_STATE = "sensor_msgs/msg/JointState"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"
_BATCH = 1 << 16  # messages decoded at once: bounds the raw bytes held in memory


class LogWarning(UserWarning):
    """Something about a log was repaired (zero stamps, ...): the values are still right."""


def _topics_text(bag: BagFile) -> str:
    return ", ".join(f"{c.topic} ({c.msgtype})" for c in bag.connections) or "none"


def _joint_connections(bag: BagFile, topic) -> list:
    js = [c for c in bag.connections if c.msgtype == JOINT_STATE]
    if topic is None:
        topics = sorted({c.topic for c in js})
        if not topics:
            raise ValueError(
                f"{bag.path} has no {JOINT_STATE} topic; its topics are: {_topics_text(bag)}"
            )
        if len(topics) > 1:
            raise ValueError(
                f"{bag.path} has several {JOINT_STATE} topics ({', '.join(topics)}): "
                "choose with topic= (--topic), a comma-separated list merges them"
            )
        return js
    wanted = [t.strip() for t in topic.split(",")] if isinstance(topic, str) else list(topic)
    found = []
    for name in wanted:
        conns = [c for c in bag.connections if c.topic == name]
        if not conns:
            raise ValueError(
                f"topic {name!r} is not in {bag.path}; its topics are: {_topics_text(bag)}"
            )
        bad = [c.msgtype for c in conns if c.msgtype != JOINT_STATE]
        if bad:
            raise ValueError(f"topic {name!r} holds {bad[0]}, expected {JOINT_STATE}")
        found += conns
    return found


class _Columns:
    """Growable per-message columns of the joints (by name), filled batch by batch."""

    def __init__(self, capacity: int, joints) -> None:
        self.wanted = None if joints is None else list(joints)
        self.names: list[str] = list(self.wanted or [])
        self.found: dict[str, None] = {}
        self.n = 0
        cap = max(int(capacity), 16)
        self.log_ns = np.empty(cap, np.int64)
        self.stamp_ns = np.empty(cap, np.int64)
        width = max(len(self.names), 1)
        self.present = np.zeros((cap, width), bool)
        self.values = [np.full((cap, width), np.nan) for _ in range(3)]

    def _grow(self, rows: int, cols: int) -> None:
        cap, width = self.present.shape
        if rows <= cap and cols <= width:
            return
        new_cap = max(cap, rows if rows <= cap else max(rows, 2 * cap))
        new_w = max(width, cols)

        def grown(a, fill):
            out = np.full((new_cap,) + ((new_w,) if a.ndim == 2 else ()), fill, a.dtype)
            out[tuple(slice(0, s) for s in a.shape)] = a
            return out

        self.log_ns, self.stamp_ns = grown(self.log_ns, 0), grown(self.stamp_ns, 0)
        self.present = grown(self.present, False)
        self.values = [grown(v, np.nan) for v in self.values]

    def add(self, groups: list[DecodedGroup], log_ns: np.ndarray) -> None:
        start, count = self.n, len(log_ns)
        self._grow(start + count, len(self.names))
        self.log_ns[start : start + count] = log_ns
        for g in groups:
            rows = start + g.index
            for name in g.names:
                self.found.setdefault(name, None)
            if self.wanted is None:
                for name in g.names:
                    if name not in self.names:
                        self.names.append(name)
                self._grow(start + count, len(self.names))
            src = [i for i, name in enumerate(g.names) if name in self.names]
            if len(set(g.names)) != len(g.names):
                raise ValueError(f"a JointState names one joint twice: {', '.join(g.names)}")
            cols = np.array([self.names.index(g.names[i]) for i in src], dtype=np.intp)
            self.stamp_ns[rows] = g.sec * 1_000_000_000 + g.nanosec
            if not len(cols):
                continue
            self.present[rows[:, None], cols] = True
            for target, arr in zip(self.values, (g.position, g.velocity, g.effort), strict=True):
                if arr is not None:
                    target[rows[:, None], cols] = arr[:, src]
                else:
                    target[rows[:, None], cols] = np.nan
        self.n += count


def _fallback_group(msg, i: int) -> DecodedGroup:
    """A one-message group from a message ``rosbags`` decoded."""
    k = len(msg.name)

    def arr(values, what):
        values = np.asarray(values, dtype=np.float64)
        if len(values) not in ((k,) if what == "position" else (0, k)):
            raise CorruptMessage(f"JointState with {k} names has {len(values)} {what} values")
        return values[None, :] if len(values) else None

    stamp = msg.header.stamp
    return DecodedGroup(
        index=np.array([i]),
        names=tuple(msg.name),
        sec=np.array([stamp.sec], np.int64),
        nanosec=np.array([getattr(stamp, "nanosec", getattr(stamp, "nsec", 0))], np.int64),
        position=arr(msg.position, "position"),
        velocity=arr(msg.velocity, "velocity"),
        effort=arr(msg.effort, "effort"),
    )


def _decode(bag: BagFile, raws: list, conns: list) -> list[DecodedGroup]:
    try:
        groups, left = decode_batch(raws, ros1=bag.ros1)
        for i in left:
            groups.append(_fallback_group(bag.deserialize(raws[i], conns[i].msgtype), i))
    except CorruptMessage as err:
        raise ValueError(f"{bag.path}: a JointState message is corrupt: {err}") from None
    return groups


def _add_tf(tree: TFTree, bag: BagFile, raw: bytes, conn, log_ns: int, time: str) -> None:
    msg = bag.deserialize(raw, conn.msgtype)
    tree.seen(conn.topic, log_ns)
    static = conn.topic.rstrip("/").endswith("tf_static")
    for tr in msg.transforms:
        stamp = tr.header.stamp
        ns = stamp.sec * 1_000_000_000 + getattr(stamp, "nanosec", getattr(stamp, "nsec", 0))
        t = ns if time == "header" and ns else log_ns
        v, q = tr.transform.translation, tr.transform.rotation
        tree.add(
            tr.header.frame_id,
            tr.child_frame_id,
            t,
            (v.x, v.y, v.z),
            (q.x, q.y, q.z, q.w),
            static=static,
        )


def read_bag(
    path,
    *,
    topic=None,
    joints=None,
    time: str = "header",
    ee: tuple[str, str] | None = None,
) -> JointLog:
    """Read the joint states of a ROS recording.

    Parameters
    ----------
    path : str or path-like
        A ROS 1 ``.bag``, a ROS 2 bag folder (``metadata.yaml`` plus ``.db3`` or
        ``.mcap``), or a bare ``.mcap`` / ``.db3`` file.
    topic : str or list of str, optional
        JointState topic(s); by default the only one (an error if there are several).
    joints : sequence of str, optional
        Joints to keep, in this order; by default every joint named, in order of appearance.
    time : {'header', 'log'}, default='header'
        ``header.stamp`` (the log time where a stamp is zero) or the recorder's log time.
    ee : (base, tip), optional
        TF frames: the pose of `tip` in `base` becomes the log's ``pose``; rows
        outside the span of the transforms are dropped (never extrapolated).

    Returns
    -------
    JointLog

    Raises
    ------
    ValueError
        On a missing topic (the message lists the topics), unknown joints (lists
        the names found), or a truncated or corrupt recording.
    """
    if time not in ("header", "log"):
        raise ValueError(f"time={time!r}: expected 'header' or 'log'")
    joints = as_names(joints)
    path = Path(path)
    with BagFile(path) as bag:
        conns = _joint_connections(bag, topic)
        tf_conns = [c for c in bag.connections if c.msgtype == TF_MESSAGE] if ee else []
        if ee and not tf_conns:
            raise ValueError(
                f"{path} has no {TF_MESSAGE} topic (/tf, /tf_static) for the end effector; "
                f"its topics are: {_topics_text(bag)}"
            )
        cols = _Columns(sum(int(c.msgcount or 0) for c in conns) or _BATCH, joints)
        tree = TFTree()
        cols, tree = _read_any(bag, conns, tf_conns, cols, tree, time)
        fmt = bag.format
    return _finish(path, fmt, conns, cols, time, tree if ee else None, ee, joints)


def _seconds(ns: np.ndarray) -> np.ndarray:
    """Nanoseconds to float seconds with one rounding (to the ~0.24 us float64 holds today)."""
    ns = np.asarray(ns, dtype=np.int64)
    return (ns // 1_000_000_000).astype(np.float64) + (ns % 1_000_000_000).astype(np.float64) * 1e-9


def _read_any(bag: BagFile, conns, tf_conns, cols: _Columns, tree: TFTree, time: str):
    """Fill `cols` and `tree`: the MCAP chunk scan where it applies, else rosbags' readers.

    Returns the filled ``(cols, tree)`` (fresh ones if the scan gave up part-way).
    """
    mcap = _single_mcap(bag)
    if mcap is not None and conns:
        try:
            _read_mcap(bag, mcap, conns, tf_conns, cols, tree, time)
            return cols, tree
        except Unsupported:
            cols, tree = _Columns(len(cols.log_ns), cols.wanted), TFTree()
    _read_rosbags(bag, conns, tf_conns, cols, tree, time)
    return cols, tree


def _read_rosbags(bag: BagFile, conns, tf_conns, cols: _Columns, tree: TFTree, time: str) -> None:
    """Every message through rosbags' reader, JointStates decoded a batch at a time."""
    tf_ids = {c.id for c in tf_conns}
    raws, logs, which = [], [], []
    for conn, log_ns, raw in bag.messages(conns + tf_conns):
        if tf_ids and conn.id in tf_ids:
            _add_tf(tree, bag, raw, conn, log_ns, time)
            continue
        raws.append(raw)
        logs.append(log_ns)
        which.append(conn)
        if len(raws) == _BATCH:
            cols.add(_decode(bag, raws, which), np.array(logs, np.int64))
            raws, logs, which = [], [], []
    if raws:
        cols.add(_decode(bag, raws, which), np.array(logs, np.int64))


def _single_mcap(bag: BagFile) -> Path | None:
    if bag.format == "mcap":
        return bag.path
    if bag.format == "ros2-mcap":
        files = sorted(bag.path.glob("*.mcap"))
        return files[0] if len(files) == 1 else None
    return None


def _read_mcap(bag: BagFile, mcap: Path, conns, tf_conns, cols, tree, time: str) -> None:
    """The MCAP file's chunks scanned as NumPy blocks (see :mod:`._mcap_scan`)."""
    topics = channels_by_topic(mcap)
    js_ids = {cid for t in {c.topic for c in conns} for cid, sch in topics.get(t, [])}
    tf_conn = {}
    for conn in tf_conns:
        for cid, _ in topics.get(conn.topic, []):
            tf_conn[cid] = conn
    js_conn = {c.topic: c for c in conns}
    if not js_ids:
        raise Unsupported("no channel of the topics")
    ros1 = False
    for run in scan(mcap, js_ids | set(tf_conn)):
        is_tf = np.isin(run.channel, list(tf_conn)) if tf_conn else np.zeros(len(run.channel), bool)
        for i in np.flatnonzero(is_tf):
            raw = bytes(run.data[i]) if run.data is not None else run.raws[i]
            _add_tf(tree, bag, raw, tf_conn[int(run.channel[i])], int(run.log_ns[i]), time)
        js = ~is_tf
        if not js.any():
            continue
        log_ns = run.log_ns[js]
        if run.data is not None:
            block = run.data if js.all() else run.data[js]
            try:
                groups, left = decode_block(block, ros1=ros1)
                raws = [bytes(block[i]) for i in left]
            except CorruptMessage as err:
                raise ValueError(f"{bag.path}: a JointState message is corrupt: {err}") from None
            index = list(left)
        else:
            raws = [r for r, j in zip(run.raws, js, strict=True) if j]
            groups, index = [], list(range(len(raws)))
        if raws:
            conn = next(iter(js_conn.values()))
            for g in _decode(bag, raws, [conn] * len(raws)):
                g.index = np.asarray(index, np.intp)[g.index]
                groups.append(g)
        cols.add(groups, log_ns)


def _finish(path, fmt, conns, cols: _Columns, time, tree, ee, joints) -> JointLog:
    n = cols.n
    topics = sorted({c.topic for c in conns})
    if n == 0:
        raise ValueError(f"{path}: topic {', '.join(topics)} holds no message")
    if joints is not None:
        missing = [j for j in joints if j not in cols.found]
        if missing:
            raise ValueError(
                f"unknown joint name(s) {', '.join(missing)} in {path}; the JointStates name: "
                f"{', '.join(cols.found)}"
            )
    w = len(cols.names)
    stamp, log_ns = cols.stamp_ns[:n], cols.log_ns[:n]
    stats = {"zero_stamps": 0}
    if time == "header":
        zero = stamp == 0
        stats["zero_stamps"] = int(np.count_nonzero(zero))
        if zero.any():
            warnings.warn(
                f"{path}: {stats['zero_stamps']} of {n} JointState messages have a zero "
                "header.stamp; their log time is used instead",
                LogWarning,
                stacklevel=3,
            )
            ns = np.where(zero, log_ns, stamp)
        else:
            ns = stamp
        source_time = "header" + (" (log time where zero)" if zero.any() else "")
    else:
        ns, source_time = log_ns, "log"
    source = {"file": str(path), "format": fmt, "topic": ",".join(topics), "time": source_time}
    log, kept_ns = assemble(
        ns,
        tuple(cols.names),
        cols.present[:n, :w],
        *(v[:n, :w] for v in cols.values),
        source=source,
        stats=stats,
        to_seconds=_seconds,
        return_times=True,
    )
    if tree is not None:
        pose = tree.lookup(ee[0], ee[1], kept_ns)
        inside = ~np.isnan(pose).any(axis=1)
        log.stats["dropped_outside_tf"] = int(np.count_nonzero(~inside))
        log = type(log)(**{**log.__dict__, "pose": pose}).take(inside)
        log.source["ee"] = f"tf:{ee[0]}:{ee[1]}"
    return log


def bag_summary(path) -> dict:
    """Topics, types, counts, rates, time span, joint names and TF frames of a recording.

    Reads the JointState topics as :func:`read_bag` does (so at its speed) and the TF
    topics; the other topics are counted from the index.
    """
    path = Path(path)
    out: dict = {"file": str(path), "topics": []}
    with BagFile(path) as bag:
        out["format"] = bag.format
        js = [c for c in bag.connections if c.msgtype == JOINT_STATE]
        tf = [c for c in bag.connections if c.msgtype == TF_MESSAGE]
        times: dict[str, np.ndarray] = {}
        names: dict[str, list[str]] = {}
        tree = TFTree()
        # Each JointState topic read as read_bag reads it (the fast paths included); TF once.
        for k, topic in enumerate(sorted({c.topic for c in js}) or ([None] if tf else [])):
            conns = [c for c in js if c.topic == topic]
            cols = _Columns(sum(int(c.msgcount or 0) for c in conns) or _BATCH, None)
            _read_any(bag, conns, tf if k == 0 else [], cols, tree, "log")
            if topic is not None:
                times[topic] = cols.log_ns[: cols.n]
                names[topic] = list(cols.found)
        for topic, ns in tree.times_by_topic().items():
            times[topic] = np.asarray(ns, np.int64)
        by_topic: dict[str, dict] = {}
        for conn in bag.connections:
            entry = by_topic.get(conn.topic)
            if entry is None:
                entry = by_topic[conn.topic] = {
                    "topic": conn.topic,
                    "type": conn.msgtype,
                    "count": 0,
                }
                out["topics"].append(entry)
            entry["count"] += int(conn.msgcount or 0)
        for entry in out["topics"]:
            ns = np.sort(np.asarray(times.get(entry["topic"], []), np.int64))
            if len(ns):
                ts = _seconds(ns[[0, -1]])
                entry["count"] = len(ns)
                entry["start"], entry["end"] = float(ts[0]), float(ts[-1])
                if len(ns) > 1 and ns[-1] > ns[0]:
                    entry["rate_hz"] = float((len(ns) - 1) / ((ns[-1] - ns[0]) * 1e-9))
            if entry["topic"] in names:
                entry["joints"] = list(names[entry["topic"]])
        out["tf_frames"] = tree.frames
    return out
