"""Logs to tables: JointState bags against rosbags' own loop, LeRobot v3.0 with pyarrow.

Goals (issue 25):
* 1 000 000 ``sensor_msgs/JointState`` messages of 7 joints (a ROS 2 MCAP bag) to a table at
  >= 2x the message rate of rosbags' read + ``deserialize`` loop on the same file, with a peak
  memory <= 500 MiB, flat in the number of messages;
* a LeRobot v3.0 dataset of 1 000 000 frames to a table in <= 2 s.

Each reader runs in its own child process (same interpreter, same file), so that its peak
resident memory (``ru_maxrss``) is its own; the time is the child's wall time of the read
alone (imports excluded). Usage::

    python bench/bench_logs.py                       # 1 M messages, 1 M frames
    python bench/bench_logs.py --messages 200000 --frames 200000
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

JOINTS = [f"panda_joint{i}" for i in range(1, 8)]
T0 = 1_767_225_600 * 10**9


def write_bag(path: Path, n: int) -> None:
    """A ROS 2 MCAP bag of `n` JointStates (7 joints, position, velocity, effort) at 1 kHz.

    One message is serialised by rosbags; the others are that template with their stamp
    and values written in by NumPy (the bytes rosbags would write: checked on a sample).
    """
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    js = "sensor_msgs/msg/JointState"
    T = store.types["builtin_interfaces/msg/Time"]
    H = store.types["std_msgs/msg/Header"]
    J = store.types[js]

    def message(i, q):
        ns = T0 + i * 1_000_000
        header = H(stamp=T(sec=ns // 10**9, nanosec=ns % 10**9), frame_id="")
        return J(header=header, name=JOINTS, position=q[0], velocity=q[1], effort=q[2])

    rng = np.random.default_rng(0)
    template = np.frombuffer(bytes(store.serialize_cdr(message(0, np.zeros((3, 7))), js)), np.uint8)
    size = len(template)
    # Offsets of the three float64 arrays: the last 3 * (4 + 7 * 8) bytes hold count + values,
    # after alignment; found from the template's serialisation of a known marker.
    marker = message(0, np.full((3, 7), 1234.5))
    marked = np.frombuffer(bytes(store.serialize_cdr(marker, js)), np.uint8)
    mark = np.frombuffer(np.float64(1234.5).tobytes(), np.uint8)
    starts = [i for i in range(size - 7) if (marked[i : i + 8] == mark).all()]
    offsets = [starts[0], starts[7], starts[14]]
    path.parent.mkdir(parents=True, exist_ok=True)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection("/joint_states", js, typestore=store)
        batch = 100_000
        for b0 in range(0, n, batch):
            k = min(batch, n - b0)
            block = np.tile(template, (k, 1))
            ns = T0 + (b0 + np.arange(k, dtype=np.int64)) * 1_000_000
            block[:, 4:8] = (ns // 10**9).astype("<i4").view(np.uint8).reshape(k, 4)
            block[:, 8:12] = (ns % 10**9).astype("<u4").view(np.uint8).reshape(k, 4)
            values = rng.normal(size=(3, k, 7))
            for a, off in enumerate(offsets):
                block[:, off : off + 56] = values[a].astype("<f8").view(np.uint8).reshape(k, 56)
            if b0 == 0:  # the patched bytes are rosbags' own
                want = store.serialize_cdr(message(1, values[:, 1]), js)
                assert bytes(block[1]) == bytes(want)
            for i in range(k):
                writer.write(conn, int(ns[i]), block[i].tobytes())


def write_lerobot(root: Path, n: int, episodes: int = 50, files: int = 5) -> None:
    """A LeRobot v3.0 dataset of `n` frames of 6-joint state and action, with pyarrow."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    (root / "meta").mkdir(parents=True, exist_ok=True)
    feat = {"dtype": "float32", "shape": [6], "names": [f"motor_{i}" for i in range(6)]}
    info = {
        "codebase_version": "v3.0",
        "robot_type": "so100",
        "fps": 30,
        "total_frames": n,
        "features": {"observation.state": feat, "action": feat},
    }
    (root / "meta" / "info.json").write_text(json.dumps(info))
    rng = np.random.default_rng(0)
    per_ep = n // episodes
    ep = np.minimum(np.arange(n) // per_ep, episodes - 1)
    frame = np.arange(n) - ep * per_ep
    for f, rows in enumerate(np.array_split(np.arange(n), files)):
        state = rng.uniform(-3, 3, size=(len(rows), 6)).astype(np.float32)
        flat = pa.array(state.ravel())
        table = pa.table(
            {
                "observation.state": pa.FixedSizeListArray.from_arrays(flat, 6),
                "action": pa.FixedSizeListArray.from_arrays(flat, 6),
                "timestamp": pa.array((frame[rows] / 30.0).astype(np.float32)),
                "frame_index": pa.array(frame[rows]),
                "episode_index": pa.array(ep[rows]),
                "index": pa.array(rows),
            }
        )
        out = root / "data" / "chunk-000" / f"file-{f:03d}.parquet"
        out.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(table, out)


def child(kind: str, path: str) -> None:
    """Run one reader; print its time, message count and peak memory as JSON."""
    if kind == "rosbags":
        from rosbags.highlevel import AnyReader

        start = time.perf_counter()
        count = 0
        with AnyReader([Path(path)]) as reader:
            conns = [c for c in reader.connections if c.topic == "/joint_states"]
            for conn, _, raw in reader.messages(connections=conns):
                reader.deserialize(raw, conn.msgtype)
                count += 1
    else:
        import mcap.reader  # noqa: F401 - imports outside the timing, as for rosbags
        import rosbags.highlevel  # noqa: F401

        from local_procrustes.logs import read_bag

        import_rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        start = time.perf_counter()
        log = read_bag(path)
        count = log.stats["messages"]
    seconds = time.perf_counter() - start
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB -> MiB on Linux
    out = {"seconds": seconds, "messages": count, "peak_mib": peak}
    if kind == "ours":
        out["table_mib"] = (log.times.nbytes + 3 * log.positions.nbytes) / 2**20
        out["import_mib"] = import_rss / 1024
    print(json.dumps(out))


def run_child(kind: str, path: Path) -> dict:
    done = subprocess.run(
        [sys.executable, __file__, "--child", kind, str(path)],
        check=True,
        capture_output=True,
        text=True,
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--messages", type=int, default=1_000_000)
    parser.add_argument("--frames", type=int, default=1_000_000)
    parser.add_argument("--dir", default=os.path.join(tempfile.gettempdir(), "lpa-bench-logs"))
    parser.add_argument(
        "--storages",
        type=int,
        default=0,
        metavar="N",
        help="also N messages in a ROS 2 sqlite3 bag and a ROS 1 bag (rosbags readers)",
    )
    parser.add_argument("--child", nargs=2, metavar=("KIND", "PATH"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(*args.child)
        return
    root = Path(args.dir)
    sizes = sorted({args.messages // 4, args.messages})
    for n in sizes:
        bag = root / f"js-{n}"
        if not bag.exists():
            start = time.perf_counter()
            write_bag(bag, n)
            print(f"wrote {bag} ({n} messages) in {time.perf_counter() - start:.1f} s")
    big = root / f"js-{args.messages}"
    base = run_child("rosbags", big)
    ours = {n: run_child("ours", root / f"js-{n}") for n in sizes}
    mine = ours[args.messages]
    rate_base = base["messages"] / base["seconds"]
    rate_ours = mine["messages"] / mine["seconds"]
    print(f"\nJointState (7 joints, ROS 2 MCAP), {args.messages} messages")
    print(
        f"  rosbags read + deserialize: {base['seconds']:7.2f} s  {rate_base / 1e3:8.1f} k msg/s"
        f"  peak {base['peak_mib']:.0f} MiB"
    )
    print(
        f"  local_procrustes.logs     : {mine['seconds']:7.2f} s  {rate_ours / 1e3:8.1f} k msg/s"
        f"  peak {mine['peak_mib']:.0f} MiB (table itself {mine['table_mib']:.0f} MiB, "
        f"after imports {mine['import_mib']:.0f} MiB)"
    )
    print(f"  speed-up: {rate_ours / rate_base:.2f}x  (goal >= 2x)")
    for n in sizes:
        o = ours[n]
        print(
            f"  {n:>9} messages: peak {o['peak_mib']:.0f} MiB, of which the table "
            f"{o['table_mib']:.0f} MiB; peak - table {o['peak_mib'] - o['table_mib']:.0f} MiB"
        )
    if args.storages:
        from local_procrustes.logs import write_joint_states

        rng = np.random.default_rng(0)
        n = args.storages
        t = T0 * 1e-9 + np.arange(n) * 1e-3
        q = rng.normal(size=(n, 7))
        for fmt in ("db3", "bag"):
            path = root / (f"js-{n}.bag" if fmt == "bag" else f"js-{n}-db3")
            if not path.exists():
                write_joint_states(path, t, JOINTS, q, q, q, format=fmt)
            b, o = run_child("rosbags", path), run_child("ours", path)
            rb, ro = b["messages"] / b["seconds"], o["messages"] / o["seconds"]
            print(
                f"  {fmt:>4}, {n} messages: rosbags {b['seconds']:.2f} s ({rb / 1e3:.1f} k/s), "
                f"ours {o['seconds']:.2f} s ({ro / 1e3:.1f} k/s): {ro / rb:.2f}x"
            )
    if args.frames:
        from local_procrustes.logs import read_lerobot

        ds = root / f"lerobot-{args.frames}"
        if not ds.exists():
            write_lerobot(ds, args.frames)
        best = np.inf
        for _ in range(3):
            start = time.perf_counter()
            log = read_lerobot(ds, units="rad")
            best = min(best, time.perf_counter() - start)
        print(
            f"\nLeRobot v3.0, {len(log)} frames x {len(log.joint_names)} joints to a table: "
            f"{best:.3f} s (best of 3; goal <= 2 s)"
        )


if __name__ == "__main__":
    main()
