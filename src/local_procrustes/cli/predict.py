"""``lpa predict``: a saved model's outputs for the rows of a table, written by name."""

from __future__ import annotations

import argparse

from ._common import COLUMNS_HELP, INPUT_ERRORS, columns_arg, fail, progress


def add_parser(sub) -> argparse.ArgumentParser:
    """Add ``predict`` to the sub-commands `sub`."""
    pr = sub.add_parser(
        "predict",
        help="a saved model's outputs (lpa learn, lpa fit, any model) for the rows of a table",
        description="Read the model's input columns of TABLE (by the names saved with the model, "
        "else all columns in order, or --columns) and write its outputs, one column each, "
        "named as the model names them.",
    )
    pr.add_argument("model", help="a saved model (.npz)")
    pr.add_argument("table", help="input rows (CSV with header, or .npy)")
    pr.add_argument("-o", "--output", required=True, help="CSV (or .npy) to write")
    pr.add_argument("--columns", metavar="COLS", help=f"input columns of TABLE ({COLUMNS_HELP})")
    return pr


def model_columns(est) -> tuple[list[str] | None, list[str] | None]:
    """The model's input and output column names, or None where it saved none."""
    if hasattr(est, "input_names") and hasattr(est, "output_names"):  # lpa learn's models
        return est.input_names, est.output_names
    inputs = getattr(est, "source_columns_", None)
    outputs = getattr(est, "target_columns_", None)
    return inputs, outputs


def _width_out(est) -> int | None:
    for name in ("n_targets_", "n_outputs_"):
        if hasattr(est, name):
            return int(getattr(est, name))
    return None


def _input_table(est, path: str, columns: str | None):
    from ..io import open_table

    names, _ = model_columns(est)
    spec = columns_arg(columns)
    if spec is None and names is not None:
        header = open_table(path).names  # the header only
        missing = [n for n in names if n not in header]
        if not missing:
            spec = names
        elif len(header) != est.n_features_in_:
            raise ValueError(
                f"{path} has no column {missing[0]!r}; the model reads {', '.join(names)} "
                "(choose them with --columns)"
            )
    table = open_table(path, spec)
    if len(table.names) != est.n_features_in_:
        expected = f" ({', '.join(names)})" if names else ""
        raise ValueError(
            f"{path} gives {len(table.names)} columns ({', '.join(table.names)}), but the model "
            f"reads {est.n_features_in_}{expected}; choose them with --columns"
        )
    return table


def run(args: argparse.Namespace) -> int:
    """Predict every row of the table in chunks and write the outputs atomically."""
    from .. import babbling  # noqa: F401  (registers the goal-babbling models for load)
    from ..io import TableWriter, load
    from ..models import target  # noqa: F401  (registers lpa learn's TargetModel for load)

    try:
        est = load(args.model)
        if not hasattr(est, "n_features_in_") or not hasattr(est, "predict"):
            raise ValueError(f"{args.model} holds a {type(est).__name__}, which cannot predict")
        table = _input_table(est, args.table, args.columns)
        width = _width_out(est)
        names = model_columns(est)[1]
        if names is None:
            names = [f"y{j}" for j in range(width)] if width is not None else None
        if names is None:
            raise ValueError(f"{args.model}: a {type(est).__name__} does not say its outputs")
        with TableWriter(args.output, names) as writer, progress(table, "lpa predict") as bar:
            for X in table:
                writer.write(est.predict(X).reshape(X.shape[0], len(names)))
                bar.update(table.position() - bar.n)
    except INPUT_ERRORS as err:
        return fail("predict", err)
    print(f"predicted {writer.n_rows} rows of [{', '.join(names)}] to {args.output}")
    return 0
