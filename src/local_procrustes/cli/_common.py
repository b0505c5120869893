"""What every ``lpa`` command shares: argument types, input errors, progress bars, models.

Argument types raise :class:`argparse.ArgumentTypeError`: argparse then prints "argument
--n-min: expected a positive integer, got 'abc'" instead of naming the function ("invalid
positive_int value"). Bad input in a command's ``run`` (a missing file, a bad table, a model
of the wrong kind) ends in :func:`fail`: one line on stderr and exit code 2. Outputs are
written atomically by the library (:class:`local_procrustes.io.TableWriter`,
:func:`~local_procrustes.io.write_table`, the estimators' ``save``): a failed command leaves
no half-written file. Nothing heavy is imported at module level (``lpa --help`` stays fast).
"""

from __future__ import annotations

import argparse
import math
import sys

COLUMNS_HELP = "comma-separated column names or 0-based indices"
"""The help text of every option that chooses columns of a table."""

INPUT_ERRORS = (OSError, ValueError, TypeError)
"""What the library raises on bad input: :func:`fail` turns it into exit code 2."""


def fail(command: str, err: Exception | str) -> int:
    """Print ``lpa COMMAND: message`` on stderr and return the exit code of bad input, 2."""
    print(f"lpa {command}: {err}", file=sys.stderr)
    return 2


def warn(command: str, message: str) -> None:
    """Print ``lpa COMMAND: warning: message`` on stderr (the command goes on)."""
    print(f"lpa {command}: warning: {message}", file=sys.stderr)


def number(text: str) -> float:
    """Argument type: any float."""
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None


def finite_number(text: str) -> float:
    """Argument type: a finite float (NaN or infinity as a threshold would gate silently)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def unit_float(text: str) -> float:
    """Argument type: a float in [0, 1] (a quantile)."""
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"expected a quantile in [0, 1], got {text!r}")
    return value


def _integer(text: str, low: int, what: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = low - 1
    if value < low:
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
    return value


def positive_int(text: str) -> int:
    """Argument type: an integer >= 1."""
    return _integer(text, 1, "a positive integer")


def non_negative_int(text: str) -> int:
    """Argument type: an integer >= 0."""
    return _integer(text, 0, "a non-negative integer")


def columns_arg(text: str | None) -> list[str] | None:
    """``'a,b,3'`` -> ``['a', 'b', '3']`` (names, or 0-based indices); None stays None."""
    if text is None:
        return None
    items = [item.strip() for item in text.split(",")]
    if not all(items):
        raise ValueError(f"empty column in {text!r}: give names or indices separated by commas")
    return items


def progress(table, label: str):
    """A bar in bytes of the input `table`, on a terminal only (a log file gets no bar)."""
    from tqdm import tqdm

    return tqdm(
        total=table.size,
        unit="B",
        unit_scale=True,
        unit_divisor=1024,
        desc=label,
        file=sys.stderr,
        disable=not sys.stderr.isatty(),
        leave=False,
    )


def load_mapping(path: str):
    """The mapping saved at `path`; ValueError when the file holds another kind of model."""
    from ..io import load
    from ..mappings import MappingEstimator

    est = load(path)
    if not isinstance(est, MappingEstimator):
        raise ValueError(f"{path} holds a {type(est).__name__}, not a mapping (PA, LPA, GP, auto)")
    return est


def source_table(est, path: str, columns: str | None):
    """`path` opened in the model's source columns: `columns`, else by name, else all."""
    from ..io import open_table

    spec = columns_arg(columns)
    names = getattr(est, "source_columns_", None)
    if spec is None and names is not None:
        header = open_table(path).names  # the header only: nothing else is read
        if all(name in header for name in names):
            spec = names
    table = open_table(path, spec)
    if len(table.names) != est.n_features_in_:
        expected = f" ({', '.join(names)})" if names else ""
        raise ValueError(
            f"{path} gives {len(table.names)} columns ({', '.join(table.names)}), but the model "
            f"maps {est.n_features_in_} source columns{expected}; choose them with --columns"
        )
    return table


def read_source_rows(est, path: str, columns: str | None):
    """All rows of `path` in the model's source columns (see :func:`source_table`)."""
    import numpy as np

    return np.concatenate(list(source_table(est, path, columns)), axis=0)
