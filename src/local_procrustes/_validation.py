"""Input checks shared by the estimators.

Every public entry point funnels its arrays through these helpers so that bad
input fails early with a message that says what was wrong and what is expected.
"""

from __future__ import annotations

import numbers

import numpy as np
from sklearn.utils.validation import check_array


def as_2d_float(X, name: str, *, min_rows: int = 1) -> np.ndarray:
    """Return `X` as a finite float64 array of shape (n_rows, n_cols).

    Raises
    ------
    TypeError
        If `X` holds non-numeric values.
    ValueError
        If `X` is not 2-D, is empty, has fewer than `min_rows` rows, or holds
        NaN or infinity.
    """
    try:
        out = check_array(
            X,
            dtype=np.float64,
            ensure_2d=True,
            ensure_min_samples=min_rows,
            ensure_all_finite=True,
            input_name=name,
        )
    except ValueError as err:
        msg = str(err)
        if "convert" in msg or ("dtype=" in msg and "infinity" not in msg):
            raise TypeError(f"{name} must hold numbers: {msg}") from err
        if "Expected 2D array" in msg or "Found array with dim" in msg:
            shape = np.shape(X)
            raise ValueError(
                f"{name} must be a 2-D array of shape (n_samples, n_features); got shape "
                f"{shape}. Reshape your data with array.reshape(-1, 1) for a single feature "
                "or array.reshape(1, -1) for a single sample."
            ) from err
        if "Complex data" in msg:
            # A value problem like NaN (and scikit-learn's convention): ValueError.
            raise ValueError(f"Complex data not supported: {name} must hold real numbers.") from err
        raise ValueError(f"{name}: {msg}") from err
    return out


def as_rows(values, name: str) -> tuple[np.ndarray, bool]:
    """`values` as a finite float (N, k) array, a 1-D input read as one row; and whether it was 1-D.

    The caller checks the width k (e.g. joints or end-effector coordinates).
    """
    was_1d = np.ndim(values) == 1
    return as_2d_float(np.reshape(values, (1, -1)) if was_1d else values, name), was_1d


def as_generator(random_state) -> np.random.Generator:
    """A NumPy Generator from None, an int, a RandomState or a Generator.

    A RandomState (scikit-learn's convention) seeds a new Generator from its
    stream, so passing the same RandomState twice gives different draws, as usual.
    """
    if isinstance(random_state, np.random.Generator):
        return random_state
    if isinstance(random_state, np.random.RandomState):
        return np.random.default_rng(random_state.randint(0, 2**32 - 1, dtype=np.uint64))
    if random_state is None or (
        isinstance(random_state, numbers.Integral) and not isinstance(random_state, bool)
    ):
        return np.random.default_rng(random_state)
    raise TypeError(
        "random_state must be None, an int, a numpy RandomState or Generator; got "
        f"{random_state!r}."
    )


def check_paired(X_source, X_target, *, min_rows: int = 1) -> tuple[np.ndarray, np.ndarray, bool]:
    """Validate row-paired source and target arrays.

    A 1-D `X_target` is accepted as a single target column (the scikit-learn
    convention for single-output regression); the returned flag says so, so
    that `predict` can return 1-D output again.

    Returns
    -------
    X_source, X_target : ndarray of shape (n_samples, n_source), (n_samples, n_target)
    target_was_1d : bool
    """
    if X_target is None:
        raise ValueError(
            "X_target is required: pass the target rows paired with X_source, "
            "shape (n_samples, n_target_features)."
        )
    # np.ndim/np.reshape would dispatch __array_function__; array-likes need __array__ only.
    target = np.asarray(X_target)
    target_was_1d = target.ndim == 1
    Xs = as_2d_float(X_source, "X_source", min_rows=min_rows)
    Xt = as_2d_float(
        target.reshape(-1, 1) if target_was_1d else X_target,
        "X_target",
        min_rows=min_rows,
    )
    if Xs.shape[0] != Xt.shape[0]:
        raise ValueError(
            f"X_source and X_target must be row-paired (same number of rows); got "
            f"{Xs.shape[0]} source rows and {Xt.shape[0]} target rows."
        )
    return Xs, Xt, target_was_1d


def check_width(X: np.ndarray, expected: int, name: str = "X_source") -> None:
    """Raise if `X` does not have the width seen at fit time."""
    if X.shape[1] != expected:
        raise ValueError(
            f"{name} has {X.shape[1]} columns, but the model was fitted on {expected}; "
            "pass rows with the same columns as at fit time."
        )


def check_int(value, name: str, *, low: int | None = None, allow_none: bool = False) -> None:
    """Raise TypeError/ValueError unless `value` is an integer >= `low`."""
    if value is None and allow_none:
        return
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an integer; got {value!r} ({type(value).__name__}).")
    if low is not None and value < low:
        raise ValueError(f"{name} must be >= {low}; got {value}.")


def check_real(
    value,
    name: str,
    *,
    low: float | None = None,
    low_inclusive: bool = True,
    high: float | None = None,
    allow_inf: bool = False,
) -> None:
    """Raise TypeError/ValueError unless `value` is a real number in range."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a real number; got {value!r} ({type(value).__name__}).")
    if np.isnan(value) or (np.isinf(value) and not allow_inf):
        raise ValueError(f"{name} must be finite; got {value!r}.")
    if low is not None and (value < low or (value == low and not low_inclusive)):
        op = ">=" if low_inclusive else ">"
        raise ValueError(f"{name} must be {op} {low}; got {value!r}.")
    if high is not None and value > high:
        raise ValueError(f"{name} must be <= {high}; got {value!r}.")


def check_choice(value, name: str, choices: tuple) -> None:
    """Raise ValueError unless `value` is one of `choices`."""
    if value not in choices:
        raise ValueError(f"{name} must be one of {choices}; got {value!r}.")


def check_target_present(X_target, estimator: str) -> None:
    """Raise ValueError when the paired target rows are missing (``fit(X, None)``)."""
    if X_target is None:
        raise ValueError(
            f"{estimator} requires y to be passed, but the target y is None: pass X_target, "
            "the target rows paired with X_source, shape (n_samples, n_target_features)."
        )


def check_n_features(X: np.ndarray, expected: int, estimator: str, name: str = "X_source") -> None:
    """Raise ValueError if `X` does not have the width seen at fit time.

    The wording follows scikit-learn's own message so that its estimator
    checks recognise it.
    """
    if X.shape[1] != expected:
        raise ValueError(
            f"X has {X.shape[1]} features, but {estimator} is expecting {expected} features "
            f"as input: pass {name} rows with the same columns as at fit time."
        )
