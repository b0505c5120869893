"""``lpa suggest``: which candidate rows to measure on the target next."""

from __future__ import annotations

import argparse

from ._common import COLUMNS_HELP, INPUT_ERRORS, fail, load_mapping, positive_int, read_source_rows
from ._logs import add_log_arguments, is_recording, read_rows, source_rows_table


def add_parser(sub) -> argparse.ArgumentParser:
    """Add ``suggest`` to the sub-commands `sub`."""
    sg = sub.add_parser(
        "suggest",
        help="which candidate rows to measure on the target next",
        description="Print the 0-based indices of the N rows of CANDIDATES (source rows that "
        "could be paired) most worth measuring on the target next.",
    )
    sg.add_argument("model")
    sg.add_argument("candidates", help="candidate source rows (CSV with header, or .npy)")
    sg.add_argument("-n", type=positive_int, required=True, help="number of rows to suggest")
    sg.add_argument(
        "--columns", metavar="COLS", help=f"source columns of CANDIDATES ({COLUMNS_HELP})"
    )
    sg.add_argument("-o", "--output", help="write index and rows to this CSV instead")
    add_log_arguments(sg)
    return sg


def _model(path: str):
    """A saved mapping (a chain too), or a target model of ``lpa learn`` (its GP's variance)."""
    from ..io import load
    from ..models import TargetModel

    est = load(path)
    return est if isinstance(est, TargetModel) else load_mapping(path)


def run(args: argparse.Namespace) -> int:
    """Print (or write with their rows) the indices of the rows to pair next."""
    import numpy as np

    from ..io import write_table

    try:
        from ..mappings.selection import suggest

        est = _model(args.model)
        if hasattr(est, "input_names"):  # a model of lpa learn: candidates by its input names
            names = args.columns or (",".join(est.input_names) if est.input_names else None)
            X = read_rows(args, args.candidates, names)[0]
        elif is_recording(args.candidates):
            X = source_rows_table(args, est, args.candidates, args.columns).rows
        else:
            X = read_source_rows(est, args.candidates, args.columns)
        # Every mapping: the GP's variance (LocalGPMapping, AutoMapping's GP), the calibrated
        # chain's I-optimal design (ChainMapping, AutoMapping's chain), PA's D-optimal design,
        # LPA's own rule; TypeError (exit 2) for a model without one.
        idx = suggest(est, X, args.n)
        if args.output is not None:
            names = getattr(est, "source_columns_", None) or getattr(est, "input_names", None)
            names = names or [f"c{j}" for j in range(X.shape[1])]
            write_table(args.output, np.column_stack([idx, X[idx]]), ["index", *names])
    except INPUT_ERRORS as err:
        return fail("suggest", err)
    if args.output is None:
        print("\n".join(str(int(i)) for i in idx))
    else:
        print(f"{len(idx)} suggested rows (0-based indices of {args.candidates}) in {args.output}")
    return 0
