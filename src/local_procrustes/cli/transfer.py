"""``lpa transfer``: map source rows with a saved model, optionally gated by support."""

from __future__ import annotations

import argparse

from ._common import (
    COLUMNS_HELP,
    INPUT_ERRORS,
    fail,
    finite_number,
    load_mapping,
    progress,
    source_table,
    unit_float,
)
from ._logs import add_log_arguments, is_recording, read_rows, source_rows_table


def add_parser(sub) -> argparse.ArgumentParser:
    """Add ``transfer`` to the sub-commands `sub`."""
    tr = sub.add_parser(
        "transfer",
        help="map source rows with a saved model",
        description="Map the source rows of DATA into the target space and write them, with "
        "a header in the target's column order.",
    )
    tr.add_argument("model")
    tr.add_argument("data", help="source rows (CSV with header, or .npy)")
    tr.add_argument("-o", "--output", required=True, help="CSV (or .npy) to write")
    tr.add_argument("--columns", metavar="COLS", help=f"source columns of DATA ({COLUMNS_HELP})")
    tr.add_argument(
        "--min-support",
        type=unit_float,
        metavar="Q",
        help="drop rows whose support is below the Q quantile (0..1) of the training pairs'",
    )
    tr.add_argument(
        "--min-log-likelihood",
        type=finite_number,
        metavar="V",
        help="drop rows whose support (log-likelihood) is below V",
    )
    tr.add_argument(
        "--support", action="store_true", help="add a last column 'support' (log-likelihood)"
    )
    tr.add_argument(
        "--format",
        choices=["csv", "mcap", "db3", "bag"],
        default="csv",
        help="csv (or .npy by the name): a table; mcap, db3 (ROS 2 bag folders) or bag (ROS 1): "
        "sensor_msgs/JointState of the target joints at the times of DATA's 'time' column, "
        "to replay on the target (ros2 bag play)",
    )
    tr.add_argument(
        "--target-joints",
        metavar="A,B",
        help="with --format mcap|db3|bag: the target's columns that are joints (default: the "
        "model's target columns named like the source's joints)",
    )
    add_log_arguments(tr)
    return tr


def _write_bag(args, names: list[str], rows) -> None:
    """The transferred rows as JointState messages at the times of the source log."""
    from ..logs import write_transferred
    from ._common import columns_arg

    times = read_rows(args, args.data, "time")[0][:, 0]
    if times.shape[0] != rows.shape[0]:
        raise ValueError("--format mcap|db3|bag cannot drop rows: give no support gate")
    write_transferred(
        args.output,
        times,
        names,
        rows,
        format=args.format,
        target_joints=columns_arg(args.target_joints),
    )


class _Collect:
    """A writer that keeps the chunks (for a bag, written once whole)."""

    def __init__(self, chunks: list):
        self.chunks, self.n_rows = chunks, 0

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        return None

    def write(self, rows) -> None:
        self.chunks.append(rows)
        self.n_rows += rows.shape[0]


def run(args: argparse.Namespace) -> int:
    """Map the rows chunk by chunk and write them; the output appears only when complete.

    The rows stream through in chunks (:func:`local_procrustes.io.open_table`), so a log of
    any length runs in bounded memory.
    """
    import numpy as np

    from ..io import TableWriter
    from ..transfer import support_gate

    n_rows = n_kept = 0
    threshold = None
    try:
        if args.min_support is not None and args.min_log_likelihood is not None:
            raise ValueError("give at most one of --min-support and --min-log-likelihood")
        est = load_mapping(args.model)
        if is_recording(args.data):  # a bag or a LeRobot dataset: read whole, by the log flags
            table = source_rows_table(args, est, args.data, args.columns)
        else:
            table = source_table(est, args.data, args.columns)
        gated = args.min_support is not None or args.min_log_likelihood is not None
        if (gated or args.support) and not getattr(est, "has_support", False):
            raise ValueError(
                f"{args.model} holds a {type(est).__name__}, which has no support; "
                "--support, --min-support and --min-log-likelihood need a model with a "
                "support score (LPA, GP, or auto when it picked one of them)"
            )
        names = getattr(est, "target_columns_", None) or [f"t{j}" for j in range(est.n_targets_)]
        if args.support:
            names = [*names, "support"]
        as_bag = args.format != "csv"
        if as_bag and (gated or args.support):
            raise ValueError("--format mcap|db3|bag writes every row as a JointState: no gate")
        chunks = []
        writer = _Collect(chunks) if as_bag else TableWriter(args.output, names)
        with writer, progress(table, "lpa transfer") as bar:
            for X in table:
                out = est.predict(X).reshape(X.shape[0], est.n_targets_)
                keep = slice(None)
                if gated:  # the library's gate (transfer.support_gate), chunk by chunk
                    keep, scores, threshold = support_gate(
                        est, X, args.min_support, log_likelihood=args.min_log_likelihood
                    )
                elif args.support:
                    scores = est.support(X).log_likelihood
                if args.support:
                    out = np.column_stack([out, scores])
                writer.write(out[keep])
                n_rows += X.shape[0]
                bar.update(table.position() - bar.n)
        n_kept = writer.n_rows
        if as_bag:
            _write_bag(args, names, np.vstack(chunks))
    except INPUT_ERRORS as err:
        return fail("transfer", err)
    message = f"transferred {n_kept} of {n_rows} rows to {args.output}"
    if threshold is not None:
        rule = (
            "given"
            if args.min_support is None
            else f"the {args.min_support:g} quantile of the training pairs' support"
        )
        message += (
            f" (kept {n_kept / max(n_rows, 1):.1%}: log-likelihood >= {threshold:.6g}, {rule})"
        )
    print(message)
    return 0
