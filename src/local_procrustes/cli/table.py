"""``lpa table``: a robot's log (ROS bag, MCAP, LeRobot) as a table of joints and end effector."""

from __future__ import annotations

import argparse

from ._common import INPUT_ERRORS, fail, warn
from ._logs import add_log_arguments, read_log_args


def add_parser(sub) -> argparse.ArgumentParser:
    """Add ``table`` to the sub-commands `sub`."""
    table = sub.add_parser(
        "table",
        help="a robot's log (ROS bag, MCAP, LeRobot) as a table",
        description="Write a log as the columns time, <joints in the order given>, [x, y, z, "
        "[qx, qy, qz, qw]], [segment when the log has several]. Joints are matched by name.",
    )
    table.add_argument("log", help="a .bag, a ROS 2 bag folder, .mcap, .db3, or a LeRobot folder")
    table.add_argument("-o", "--output", required=True, help="out.csv or out.parquet")
    add_log_arguments(table)
    return table


def run(args: argparse.Namespace) -> int:
    """Write the log ``args.log`` as the table ``args.output``."""
    import warnings

    from ..logs import LogWarning, write_log_table

    if not args.output.lower().endswith((".csv", ".parquet")):
        return fail("table", f"output {args.output!r}: expected a .csv or .parquet file name")
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", LogWarning)
            log = read_log_args(args, args.log)
        for w in caught:
            if issubclass(w.category, LogWarning):
                warn("table", str(w.message))
        names = write_log_table(args.output, log, orientation=args.orientation)
    except INPUT_ERRORS as err:
        return fail("table", err)
    repaired = {k: v for k, v in log.stats.items() if v and k not in ("messages",)}
    extra = f"; {', '.join(f'{k} {v}' for k, v in repaired.items())}" if repaired else ""
    print(
        f"{args.output}: {len(log)} rows x {len(names)} columns ({', '.join(names)}), "
        f"{log.n_segments} segment(s){extra}"
    )
    return 0
