"""``lpa learn``: the target's model from its own rows plus transferred ones, with a verdict."""

from __future__ import annotations

import argparse

from ._common import COLUMNS_HELP, INPUT_ERRORS, columns_arg, fail, non_negative_int, positive_int


def add_parser(sub) -> argparse.ArgumentParser:
    """Add ``learn`` to the sub-commands `sub`."""
    learn = sub.add_parser(
        "learn",
        help="learn the target's model (e.g. q -> x) with transfer, and say if it paid",
        description="Learn the target robot's model INPUTS -> OUTPUTS from the rows of "
        "TARGET_PAIRS plus the rows of SOURCE_LOG transferred by a mapping fitted on the pairs "
        "(SOURCE_PAIRS row-paired with TARGET_PAIRS, as for lpa fit). Both the model with "
        "transfer and the model of the target's own rows are scored by k-fold on those rows; "
        "one line says which is better and by how much, and the better one is saved.",
    )
    learn.add_argument("source_pairs", help="source rows of the pairs (CSV with header, or .npy)")
    learn.add_argument("target_pairs", help="target rows, row-paired with SOURCE_PAIRS")
    learn.add_argument(
        "--source-data",
        required=True,
        metavar="SOURCE_LOG",
        help="the source's data to transfer, with the columns of SOURCE_PAIRS",
    )
    learn.add_argument(
        "--inputs", required=True, metavar="COLS", help=f"target columns read ({COLUMNS_HELP})"
    )
    learn.add_argument(
        "--outputs",
        required=True,
        metavar="COLS",
        help=f"target columns predicted ({COLUMNS_HELP})",
    )
    learn.add_argument(
        "--mapping",
        metavar="MODEL",
        help="a saved mapping (lpa fit) to transfer with; default: fit the default mapping",
    )
    learn.add_argument(
        "--learner",
        choices=["gp", "lwpr"],
        default="gp",
        help="gp (default): the library's local GP experts, the best measured; lwpr: the paper's",
    )
    learn.add_argument(
        "--transfer",
        choices=["auto", "always", "never"],
        default="auto",
        help="auto (default): save the model with the lower k-fold error; always: the model "
        "with transfer; never: the model of the target's own rows",
    )
    learn.add_argument("--folds", type=positive_int, default=3, help="k of the k-fold (>= 2)")
    learn.add_argument("--seed", type=non_negative_int, default=0, help="random_state")
    learn.add_argument("-o", "--output", required=True, help="model file to write (.npz)")
    return learn


def _read_log(path: str, names: list[str], width: int, pairs_path: str):
    """The source log in the source pairs' columns: by name, else all its columns by position."""
    from ..io import open_table, read_table

    header = open_table(path).names  # the header only
    if all(name in header for name in names):
        return read_table(path, names)[0]
    X = read_table(path)[0]
    if X.shape[1] != width:
        missing = [n for n in names if n not in header]
        raise ValueError(
            f"{path} has no column {missing[0]!r} of {pairs_path} and {X.shape[1]} columns, "
            f"not {width}: the source data needs the source pairs' columns"
        )
    return X


def run(args: argparse.Namespace) -> int:
    """Learn, score and save the target's model; print the verdict line."""
    from ..io import read_table
    from ..transfer import learn_target_model

    try:
        if args.folds < 2:
            raise ValueError(f"--folds must be at least 2; got {args.folds}")
        Zs, source_names = read_table(args.source_pairs)
        Zt, target_names = read_table(args.target_pairs)
        if Zs.shape[0] != Zt.shape[0]:
            raise ValueError(
                f"the pair tables must be row-paired: {args.source_pairs} has {Zs.shape[0]} rows "
                f"and {args.target_pairs} has {Zt.shape[0]}"
            )
        log = _read_log(args.source_data, source_names, Zs.shape[1], args.source_pairs)
        mapping = "auto"
        if args.mapping is not None:
            from ._common import load_mapping

            mapping = load_mapping(args.mapping)
            if mapping.n_features_in_ != Zs.shape[1] or mapping.n_targets_ != Zt.shape[1]:
                raise ValueError(
                    f"{args.mapping} maps {mapping.n_features_in_} -> {mapping.n_targets_} "
                    f"columns; the pairs have {Zs.shape[1]} -> {Zt.shape[1]}"
                )
        model, verdict = learn_target_model(
            log,
            Zs,
            Zt,
            inputs=columns_arg(args.inputs),
            outputs=columns_arg(args.outputs),
            columns=target_names,
            mapping=mapping,
            learner=args.learner,
            transfer=args.transfer,
            n_splits=args.folds,
            random_state=args.seed,
        )
        model.save(args.output)
    except INPUT_ERRORS as err:
        return fail("learn", err)
    inputs, outputs = ", ".join(model.input_names), ", ".join(model.output_names)
    print(f"{verdict.message}; [{inputs}] -> [{outputs}] saved to {args.output}")
    return 0
