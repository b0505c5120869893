"""``lpa pair``: find pairs of rows of two robots' logs (by time, by task space, unpaired)."""

from __future__ import annotations

import argparse

from ._common import (
    COLUMNS_HELP,
    INPUT_ERRORS,
    columns_arg,
    fail,
    non_negative_int,
    positive_int,
    unit_float,
    warn,
)
from ._logs import add_log_arguments, read_rows


def add_parser(sub) -> argparse.ArgumentParser:
    """Add ``pair`` to the sub-commands `sub`."""
    pair = sub.add_parser(
        "pair",
        help="find pairs of rows of two robots' logs (by time, by task space, or unpaired)",
        description="Pair the rows of a source robot's log with those of a target robot's log, "
        "recorded separately, and write source_row,target_row,confidence (0-based data rows, "
        "one line a pair; --by time adds source_position,target_position, the fractional "
        "rows of the sub-sample alignment) for lpa fit --pairs.",
    )
    pair.add_argument("source", help="source log (CSV with header, or .npy)")
    pair.add_argument("target", help="target log (CSV with header, or .npy)")
    pair.add_argument(
        "--by",
        choices=["time", "task", "unpaired"],
        required=True,
        help="time: the same task at other speeds (DTW); task: positions in a shared frame; "
        "unpaired: no shared signal (Gromov-Wasserstein, then mapping refinement)",
    )
    pair.add_argument("-o", "--output", required=True, help="pairs CSV to write")
    pair.add_argument("--source-columns", metavar="COLS", help=f"source columns ({COLUMNS_HELP})")
    pair.add_argument("--target-columns", metavar="COLS", help=f"target columns ({COLUMNS_HELP})")
    pair.add_argument(
        "--match",
        metavar="S_COLS:T_COLS",
        help="source columns compared with target columns (time, task); default: the "
        "columns whose names appear in both tables",
    )
    pair.add_argument("--tol", type=float, help="task: largest distance of a pair (required)")
    pair.add_argument(
        "--ratio", type=unit_float, default=0.8, help="task: ratio test (1 disables it)"
    )
    pair.add_argument(
        "--max-offset",
        type=unit_float,
        default=0.25,
        help="time: share of each log at either end that may lie outside the other",
    )
    pair.add_argument(
        "--no-interpolate",
        action="store_true",
        help="time: whole rows only (default: also write source_position,target_position, "
        "the fractional rows of the sub-sample alignment, which lpa fit --pairs reads)",
    )
    pair.add_argument(
        "--smooth",
        default="auto",
        help="time: smoothing of the compared columns to find the alignment (the rows stay "
        "raw): auto (from each log's noise; noise-free logs untouched), none, or an odd "
        "window of at least 5 rows",
    )
    pair.add_argument("--soft", action="store_true", help="unpaired: 5 weighted pairs a row")
    pair.add_argument("--seed", type=non_negative_int, default=0, help="unpaired: random_state")
    pair.add_argument(
        "--alignment",
        type=non_negative_int,
        default=0,
        help="unpaired: which refined alignment to continue, in order of residual (0: the "
        "best; when another fits as well, a warning names its K)",
    )
    pair.add_argument(
        "--jobs",
        type=positive_int,
        default=1,
        help="unpaired: threads of the nearest-neighbour queries (the pairs do not depend on it)",
    )
    add_log_arguments(pair)
    return pair


def _match_arg(text: str | None):
    """``'a,b:c,d'`` -> (['a', 'b'], ['c', 'd'])."""
    if text is None:
        return None
    if text.count(":") != 1:
        raise ValueError(f"--match must be S_COLS:T_COLS (one ':'); got {text!r}")
    left, right = text.split(":")
    return columns_arg(left), columns_arg(right)


def _smooth_arg(text: str):
    """``--smooth``: 'auto', 'none' or a window (pair_by_time checks the window)."""
    if text in ("auto", "none"):
        return None if text == "none" else text
    try:
        return int(text)
    except ValueError:
        raise ValueError(f"--smooth must be auto, none or an odd window; got {text!r}") from None


def _find(args: argparse.Namespace, Xs, s_names, Xt, t_names):
    """The :class:`~local_procrustes.correspondence.Correspondences` that --by asks for."""
    from ..correspondence import pair_by_task_space, pair_by_time, pair_unpaired
    from ..io import column_indices

    if args.by == "unpaired":
        if args.match is not None:
            raise ValueError(
                "--match is for --by time and --by task; unpaired logs share "
                "no columns (choose them with --source/--target-columns)"
            )
        return pair_unpaired(
            Xs, Xt, soft=args.soft, alignment=args.alignment, n_jobs=args.jobs,
            random_state=args.seed,
        )  # fmt: skip
    match = _match_arg(args.match)
    if match is None:
        common = [n for n in s_names if n in t_names]
        if not common:
            raise ValueError(
                f"{args.source} and {args.target} have no column names in common; "
                "name the compared columns with --match S_COLS:T_COLS"
            )
        match = (common, common)
    if len(match[0]) != len(match[1]):
        raise ValueError(
            f"--match compares {len(match[0])} source with {len(match[1])} target "
            "columns; give as many on each side"
        )
    S = Xs[:, column_indices(match[0], s_names, args.source)]
    T = Xt[:, column_indices(match[1], t_names, args.target)]
    if args.by == "time":
        return pair_by_time(
            S, T, max_offset=args.max_offset, interpolate=not args.no_interpolate,
            smooth=_smooth_arg(args.smooth),
        )  # fmt: skip
    if args.tol is None:
        raise ValueError("--by task needs --tol, the largest distance of a pair")
    return pair_by_task_space(S, T, args.tol, ratio=args.ratio)


def run(args: argparse.Namespace) -> int:
    """Find the pairs, write source_row,target_row,confidence (and positions) to the output."""
    from ..io import write_table

    try:
        Xs, s_names = read_rows(args, args.source, args.source_columns)
        Xt, t_names = read_rows(args, args.target, args.target_columns)
        found = _find(args, Xs, s_names, Xt, t_names)
        write_table(args.output, found.as_table(), found.table_columns)
    except (*INPUT_ERRORS, ImportError) as err:  # ImportError: an optional extra is missing
        return fail("pair", err)
    others = found.info.get("ambiguous") or []
    if others:
        warn(
            "pair",
            "the two clouds fit another alignment as well, which pairs the rows differently "
            "(a symmetry of the workspace?); these pairs may be its mirror image: "
            f"--alignment {others[0]} writes it",
        )
    print(
        f"{len(found)} pairs ({args.by}): {found.fraction_source:.1%} of the {found.n_source} "
        f"source rows and {found.fraction_target:.1%} of the {found.n_target} target rows "
        f"matched; wrote {args.output}"
    )
    return 0
