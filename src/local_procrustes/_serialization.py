"""The safe model file format shared by every estimator of the package.

A model file is one NumPy ``.npz`` archive, read with ``allow_pickle=False``:

* ``__metadata__``: a uint8 array holding UTF-8 JSON with the keys
  ``format`` (always ``"local-procrustes-model"``), ``format_version``,
  ``package_version``, ``class`` (the estimator's class name), ``params``
  (the constructor parameters, JSON values only) and ``state`` (scalar fitted
  attributes, JSON values only);
* every other member: one numeric fitted array, named by the estimator.

Nothing in a file is ever executed or unpickled: the class is looked up by
name in a fixed table of the package's own estimators, object arrays are
refused, and the file is written to a temporary name and renamed, so an
interrupted save never leaves a half-written model behind.
"""

from __future__ import annotations

import json
import os
import tempfile
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

FORMAT_NAME = "local-procrustes-model"
FORMAT_VERSION = 1
_METADATA_KEY = "__metadata__"


def _package_version() -> str:
    # From the installed metadata: importing the package's __init__ here would be an
    # upward import (this module is a leaf).
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("local-procrustes")
    except PackageNotFoundError:
        return "unknown"


def atomic_write_bytes(path: str | os.PathLike, writer) -> None:
    """Call ``writer(file_object)`` on a temporary file, then rename it to `path`."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            writer(handle)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_model(
    path: str | os.PathLike,
    class_name: str,
    params: dict[str, Any],
    state: dict[str, Any],
    arrays: dict[str, np.ndarray],
) -> None:
    """Write a model file atomically (see the module docstring for the layout)."""
    metadata = {
        "format": FORMAT_NAME,
        "format_version": FORMAT_VERSION,
        "package_version": _package_version(),
        "class": class_name,
        "params": params,
        "state": state,
    }
    try:
        blob = json.dumps(metadata, allow_nan=False).encode("utf-8")
    except (TypeError, ValueError) as err:
        raise ValueError(
            f"cannot save {class_name}: its parameters are not JSON values ({err})"
        ) from err
    payload = {_METADATA_KEY: np.frombuffer(blob, dtype=np.uint8)}
    for key, value in arrays.items():
        arr = np.asarray(value)
        if arr.dtype.kind not in "biuf":
            raise ValueError(f"cannot save array {key!r} of dtype {arr.dtype}: only numbers")
        if key == _METADATA_KEY:
            raise ValueError(f"array name {key!r} is reserved")
        payload[key] = arr
    atomic_write_bytes(path, lambda handle: np.savez(handle, **payload))


def read_model(
    path: str | os.PathLike, expected_class: str | None = None
) -> tuple[str, dict[str, Any], dict[str, Any], dict[str, np.ndarray]]:
    """Read and check a model file; return ``(class_name, params, state, arrays)``.

    Raises
    ------
    FileNotFoundError
        If `path` does not exist.
    ValueError
        If the file is not a model file of this package, is corrupt or
        truncated, has another format version, holds pickled objects, or
        holds another class than `expected_class`.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no model file at {path}")
    if not zipfile.is_zipfile(path):
        raise ValueError(f"{path} is not a local-procrustes model file (not an .npz archive)")
    arrays: dict[str, np.ndarray] = {}
    try:
        with np.load(path, allow_pickle=False) as archive:
            for key in archive.files:
                arrays[key] = archive[key]
    except ValueError as err:
        if "pickle" in str(err).lower():
            raise ValueError(
                f"{path} holds pickled objects; model files never do, so it was not loaded"
            ) from err
        raise ValueError(f"{path} is corrupt or truncated: {err}") from err
    except (OSError, EOFError, zipfile.BadZipFile, KeyError) as err:
        raise ValueError(f"{path} is corrupt or truncated: {err}") from err
    blob = arrays.pop(_METADATA_KEY, None)
    if blob is None or blob.dtype != np.uint8 or blob.ndim != 1:
        raise ValueError(f"{path} has no metadata: not a local-procrustes model file")
    try:
        metadata = json.loads(blob.tobytes().decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ValueError(f"{path} has unreadable metadata: {err}") from err
    if not isinstance(metadata, dict) or metadata.get("format") != FORMAT_NAME:
        raise ValueError(f"{path} is not a local-procrustes model file")
    version = metadata.get("format_version")
    if version != FORMAT_VERSION:
        raise ValueError(
            f"{path} has model format version {version!r}; this version of local-procrustes "
            f"reads version {FORMAT_VERSION} only"
        )
    class_name = metadata.get("class")
    params = metadata.get("params")
    state = metadata.get("state")
    if (
        not isinstance(class_name, str)
        or not isinstance(params, dict)
        or not isinstance(state, dict)
    ):
        raise ValueError(f"{path} has incomplete metadata (class, params and state are required)")
    if expected_class is not None and class_name != expected_class:
        raise ValueError(f"{path} holds a {class_name} model, not a {expected_class}")
    for key, arr in arrays.items():
        if arr.dtype.kind not in "biuf":
            raise ValueError(f"{path}: array {key!r} has non-numeric dtype {arr.dtype}")
    return class_name, params, state, arrays


def jsonable(value: Any) -> Any:
    """Convert NumPy scalars and tuples into plain JSON values (recursively)."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value


class SerializableMixin:
    """`save`/`load` for estimators that implement the two state hooks.

    Subclasses implement ``_get_state() -> (state_dict, arrays_dict)`` and
    ``_set_state(state_dict, arrays_dict)``; parameters come from
    ``get_params()``. Parameters must be JSON values (numbers, strings, None,
    lists); `random_state` is saved only when it is an integer or None.
    """

    def save(self, path: str | os.PathLike) -> None:
        """Save the fitted model to `path` in the safe ``.npz`` format.

        Parameters
        ----------
        path : str or path-like
            Destination file; written atomically.
        """
        from sklearn.utils.validation import check_is_fitted

        check_is_fitted(self)
        params = self.get_params(deep=False)
        rs = params.get("random_state")
        if rs is not None and not isinstance(rs, (int, np.integer)):
            params["random_state"] = None
        state, arrays = self._get_state()
        write_model(path, type(self).__name__, jsonable(params), jsonable(state), arrays)

    def _columns_state(self, state: dict[str, Any]) -> None:
        """Store the column names (set by ``lpa fit``) in the JSON `state`, when there are any."""
        if getattr(self, "source_columns_", None) is not None:
            state["columns"] = {
                "source": list(self.source_columns_),
                "target": list(self.target_columns_),
            }

    def _restore_columns(self, state: dict[str, Any]) -> None:
        """Restore the column names saved by :meth:`_columns_state`, checked against the widths."""
        columns = state.get("columns")
        if columns is None:
            return
        self.source_columns_ = [str(c) for c in columns["source"]]
        self.target_columns_ = [str(c) for c in columns["target"]]
        if (
            len(self.source_columns_) != self.n_features_in_
            or len(self.target_columns_) != self.n_targets_
        ):
            raise ValueError("the stored column names do not match the widths")

    @classmethod
    def load(cls, path: str | os.PathLike):
        """Load a model of this class saved by :meth:`save`.

        Raises
        ------
        ValueError
            If the file is malformed or holds another class (see
            :func:`local_procrustes.load` for any class).
        """
        _, params, state, arrays = read_model(path, expected_class=cls.__name__)
        return cls._from_saved(params, state, arrays, path)

    @classmethod
    def _from_saved(cls, params, state, arrays, path):
        try:
            est = cls(**params)
            est._set_state(state, arrays)
        except (KeyError, TypeError, ValueError, IndexError) as err:
            raise ValueError(f"{path} holds an inconsistent {cls.__name__} model: {err}") from err
        return est
