"""The log flags shared by every command that reads a table (``lpa table``, ``fit``, ``pair``,
``transfer``, ``suggest``), and reading a table that may be a robot's log.

A ROS bag (``.bag``, a ROS 2 bag folder, ``.mcap``, ``.db3``) or a LeRobot dataset is read
with these flags into the columns ``time, <joints>, [x, y, z, ...]``
(:meth:`local_procrustes.logs.JointLog.table`); any other file is a plain table.
"""

from __future__ import annotations

import argparse

from ._common import columns_arg, number


def _positive(text: str) -> float:
    value = number(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def add_log_arguments(parser: argparse.ArgumentParser) -> None:
    """The selection flags of a log, shared by every command that reads one."""
    g = parser.add_argument_group("logs (ROS 1/2 bags, MCAP, sqlite3, LeRobot datasets)")
    g.add_argument("--topic", help="JointState topic(s), comma-separated (default: the only one)")
    g.add_argument("--joints", metavar="A,B,C", help="joints to keep, in this order (by name)")
    g.add_argument(
        "--time",
        choices=["header", "log"],
        default="header",
        help="header.stamp (the log time where a stamp is zero) or the log time",
    )
    g.add_argument("--rate", type=_positive, metavar="HZ", help="resample at HZ")
    g.add_argument("--clock", metavar="OTHER", help="resample at the times of another log")
    g.add_argument(
        "--max-gap",
        type=_positive,
        metavar="S",
        help="seconds; longer gaps split the log into segments (default: 4 periods)",
    )
    g.add_argument("--start", type=number, metavar="T", help="first time kept (seconds)")
    g.add_argument("--end", type=number, metavar="T", help="last time kept (seconds)")
    ee = g.add_mutually_exclusive_group()
    ee.add_argument("--ee", metavar="BASE:TIP", help="end effector from TF: pose of TIP in BASE")
    ee.add_argument("--robot", metavar="NAME", help="end effector by forward kinematics")
    ee.add_argument("--urdf", metavar="FILE", help="end effector from a URDF (with --tip)")
    g.add_argument("--tip", metavar="LINK", help="the URDF's end-effector link")
    g.add_argument("--orientation", action="store_true", help="add qx, qy, qz, qw")
    g.add_argument("--key", default="observation.state", help="LeRobot feature")
    g.add_argument(
        "--units",
        choices=["rad", "deg", "normalized"],
        help="LeRobot: what the values are (required for LeRobot; degrees become radians)",
    )
    g.add_argument("--episodes", metavar="0,3-5", help="LeRobot episodes (default: all)")


def read_log_args(args: argparse.Namespace, path: str):
    """The log at `path`, read with the selection flags of :func:`add_log_arguments`."""
    from ..logs import read_log

    if args.urdf and not args.tip:
        raise ValueError("--urdf needs --tip LINK (the end-effector link)")
    options = dict(
        topic=args.topic,
        joints=columns_arg(args.joints),
        time=args.time,
        ee=args.ee,
        robot=args.robot,
        urdf=args.urdf,
        tip=args.tip,
        key=args.key,
        units=args.units,
        episodes=args.episodes,
        rate=args.rate,
        max_gap=args.max_gap,
        start=args.start,
        end=args.end,
    )
    if args.clock:
        clock = read_log(
            args.clock,
            topic=args.topic,
            time=args.time,
            key=args.key,
            units=args.units,
            episodes=args.episodes,
        )
        options["clock"] = clock
    return read_log(path, **options)


def is_recording(path: str) -> bool:
    """A bag or a LeRobot dataset (a CSV/parquet table with a time column reads as a table)."""
    from pathlib import Path

    from ..logs import is_log

    suffix = Path(path).suffix.lower()
    return is_log(path) and suffix not in (".csv", ".npy", ".parquet")


def read_rows(args: argparse.Namespace, path: str, columns: str | None):
    """``(rows, names)`` of `path` in `columns`: a recording read with the log flags of `args`
    (when the command has them), or a plain table (:func:`local_procrustes.io.read_table`)."""
    from ..io import column_indices, read_table

    spec = columns_arg(columns)
    if not (hasattr(args, "key") and is_recording(path)):
        return read_table(path, spec)
    names, values = read_log_args(args, path).table(orientation=args.orientation)
    if spec is None:
        return values, names
    idx = column_indices(spec, names, path)
    return values[:, idx], [names[j] for j in idx]


class InMemoryTable:
    """A recording's rows as the one chunk of a table (the interface of ``io.open_table``)."""

    def __init__(self, rows, names: list[str]):
        self.rows, self.names, self.size = rows, names, int(rows.nbytes)

    def position(self) -> int:
        return self.size

    def __iter__(self):
        yield self.rows


def source_rows_table(args: argparse.Namespace, est, path: str, columns: str | None):
    """A recording in the model's source columns (by name), as an :class:`InMemoryTable`."""
    names = getattr(est, "source_columns_", None)
    spec = columns if columns is not None else (",".join(names) if names else None)
    rows, chosen = read_rows(args, path, spec)
    if rows.shape[1] != est.n_features_in_:
        raise ValueError(
            f"{path} gives {rows.shape[1]} columns ({', '.join(chosen)}), but the model maps "
            f"{est.n_features_in_} source columns; choose them with --columns"
        )
    return InMemoryTable(rows, chosen)
