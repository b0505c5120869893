"""The safe model file format shared by every estimator of the package.

A model file is one NumPy ``.npz`` archive (members stored, not compressed),
read without pickle:

* ``__metadata__``: a uint8 array holding UTF-8 JSON with the keys
  ``format`` (always ``"local-procrustes-model"``), ``format_version``,
  ``package_version``, ``class`` (the estimator's class name), ``params``
  (the constructor parameters, JSON values only), ``state`` (scalar fitted
  attributes, JSON values only) and, from format version 2,
  ``arrays`` (``{name: {"dtype", "shape", "sha256"}}``, the SHA-256 of each
  array's C-ordered bytes) and ``digest`` (the SHA-256 of the canonical JSON
  of all the other keys);
* every other member: one numeric fitted array, named by the estimator.

At load every member's header is checked against the recorded dtype and
shape before its data is read (a damaged header cannot make the reader
allocate more than the file holds), then every digest is verified: a file
with flipped bytes, a truncated file, or a member rewritten with a valid zip
checksum is refused with a ``ValueError`` saying that the file is damaged.
Version 1 files (no digests) still load, with the structural checks only.

Nothing in a file is ever executed or unpickled: the class is looked up by
name in a fixed table of the package's own estimators, object arrays are
refused, and the file is written to a temporary name and renamed, so an
interrupted save never leaves a half-written model behind.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

FORMAT_NAME = "local-procrustes-model"
FORMAT_VERSION = 2
READABLE_VERSIONS = (1, 2)
_METADATA_KEY = "__metadata__"


def _package_version() -> str:
    # From the installed metadata: importing the package's __init__ here would be an
    # upward import (this module is a leaf).
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("local-procrustes")
    except PackageNotFoundError:
        return "unknown"


def _umask() -> int:
    """The process's umask (read without changing it where Linux allows)."""
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)  # elsewhere: the only portable way is to set it and restore it
    os.umask(mask)
    return mask


def atomic_write_bytes(path: str | os.PathLike, writer) -> None:
    """Call ``writer(file_object)`` on a temporary file, then rename it to `path`.

    The file gets the mode any tool's new file gets (``0o666`` less the
    umask); ``mkstemp``'s private ``0o600`` would otherwise survive the rename.

    Raises
    ------
    IsADirectoryError
        If `path` is an existing directory (the message names `path`).
    """
    path = Path(path)
    if path.is_dir():
        raise IsADirectoryError(f"{path} is a directory: give the name of a file to write")
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(fd, 0o666 & ~_umask())
        with os.fdopen(fd, "wb") as handle:
            writer(handle)
            handle.flush()
            os.fsync(handle.fileno())
        try:
            os.replace(tmp, path)
        except IsADirectoryError:  # made a directory while we wrote
            raise IsADirectoryError(
                f"{path} is a directory: give the name of a file to write"
            ) from None
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def array_digest(arr: np.ndarray) -> str:
    """SHA-256 of an array's bytes in C order (the dtype and shape are recorded beside it)."""
    return hashlib.sha256(np.ascontiguousarray(arr).data).hexdigest()


def _metadata_digest(metadata: dict[str, Any]) -> str:
    body = {k: v for k, v in metadata.items() if k != "digest"}
    canonical = json.dumps(body, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(canonical.encode("utf-8")).hexdigest()


def write_model(
    path: str | os.PathLike,
    class_name: str,
    params: dict[str, Any],
    state: dict[str, Any],
    arrays: dict[str, np.ndarray],
) -> None:
    """Write a model file atomically (see the module docstring for the layout)."""
    payload = {}
    records = {}
    for key, value in arrays.items():
        arr = np.asarray(value)
        if arr.dtype.kind not in "biuf":
            raise ValueError(f"cannot save array {key!r} of dtype {arr.dtype}: only numbers")
        if key == _METADATA_KEY:
            raise ValueError(f"array name {key!r} is reserved")
        payload[key] = arr
        records[key] = {
            "dtype": arr.dtype.str,
            "shape": list(arr.shape),
            "sha256": array_digest(arr),
        }
    metadata = {
        "format": FORMAT_NAME,
        "format_version": FORMAT_VERSION,
        "package_version": _package_version(),
        "class": class_name,
        "params": params,
        "state": state,
        "arrays": records,
    }
    try:
        metadata["digest"] = _metadata_digest(metadata)
        blob = json.dumps(metadata, allow_nan=False).encode("utf-8")
    except (TypeError, ValueError) as err:
        raise ValueError(
            f"cannot save {class_name}: its parameters are not JSON values ({err})"
        ) from err
    payload = {_METADATA_KEY: np.frombuffer(blob, dtype=np.uint8), **payload}
    atomic_write_bytes(path, lambda handle: np.savez(handle, **payload))


class _Damaged(Exception):
    """A defect found by the reader itself (turned into the damaged-file ValueError)."""


class _Pickled(Exception):
    """An object member: the file would need unpickling."""


def _read_member(archive: zipfile.ZipFile, info: zipfile.ZipInfo, archive_size: int):
    """One ``.npy`` member as ``(array, dtype, shape)``, never allocating beyond the file."""
    name = info.filename
    if info.compress_type != zipfile.ZIP_STORED or info.file_size != info.compress_size:
        raise _Damaged(f"member {name!r} is not stored as written")
    if info.file_size > archive_size:
        raise _Damaged(f"member {name!r} claims {info.file_size} bytes in a smaller file")
    with archive.open(info) as handle:
        version = np.lib.format.read_magic(handle)
        if version == (1, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_1_0(handle)
        elif version == (2, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_2_0(handle)
        else:
            raise _Damaged(f"member {name!r} has .npy version {version}")
        if dtype.hasobject:
            raise _Pickled(name)
        count = 1
        for n in shape:
            count *= int(n)
        nbytes = count * dtype.itemsize
        if handle.tell() + nbytes != info.file_size:
            raise _Damaged(f"member {name!r} does not hold the {nbytes} bytes its header says")
        data = handle.read(nbytes)
        if len(data) != nbytes or handle.read(1):  # reading to the end checks the zip CRC
            raise _Damaged(f"member {name!r} is truncated")
    # A writable buffer, and the stored memory order kept: BLAS rounds by layout, and a
    # loaded model must predict bit for bit what the saved one did.
    arr = np.frombuffer(bytearray(data), dtype=dtype).reshape(shape, order="F" if fortran else "C")
    return arr, dtype, tuple(int(n) for n in shape)


def _read_archive(path: Path) -> tuple[dict[str, np.ndarray], dict[str, tuple]]:
    size = path.stat().st_size
    arrays, headers = {}, {}
    with zipfile.ZipFile(path) as archive:
        infos = archive.infolist()
        if len({info.filename for info in infos}) != len(infos):
            raise _Damaged("the archive repeats a member")
        for info in infos:
            if not info.filename.endswith(".npy"):
                raise _Damaged(f"unexpected member {info.filename!r}")
            key = info.filename[: -len(".npy")]
            arr, dtype, shape = _read_member(archive, info, size)
            arrays[key], headers[key] = arr, (dtype, shape)
    return arrays, headers


def _damaged(path: Path, detail: str) -> ValueError:
    return ValueError(
        f"{path} is a damaged model file ({detail}); it cannot be loaded: save the model again"
    )


def _verify(path: Path, metadata: dict, arrays: dict[str, np.ndarray]) -> None:
    """Check the version 2 digests of the metadata and of every array."""
    records = metadata.get("arrays")
    if not isinstance(records, dict) or not isinstance(metadata.get("digest"), str):
        raise _damaged(path, "the metadata has no digests")
    try:
        expected = _metadata_digest(metadata)
    except ValueError as err:
        raise _damaged(path, f"unreadable metadata: {err}") from err
    if metadata["digest"] != expected:
        raise _damaged(path, "the metadata does not match its digest")
    if set(records) != set(arrays):
        missing, extra = sorted(set(records) - set(arrays)), sorted(set(arrays) - set(records))
        raise _damaged(path, f"members missing {missing}, unexpected {extra}")
    for key, arr in arrays.items():
        record = records[key]
        if not isinstance(record, dict) or record.get("dtype") != arr.dtype.str:
            raise _damaged(path, f"array {key!r} does not have the recorded dtype")
        if record.get("shape") != list(arr.shape):
            raise _damaged(path, f"array {key!r} does not have the recorded shape")
        if record.get("sha256") != array_digest(arr):
            raise _damaged(path, f"array {key!r} does not match its SHA-256 digest")


def read_model(
    path: str | os.PathLike, expected_class: str | None = None
) -> tuple[str, dict[str, Any], dict[str, Any], dict[str, np.ndarray]]:
    """Read and check a model file; return ``(class_name, params, state, arrays)``.

    Raises
    ------
    FileNotFoundError
        If `path` does not exist.
    ValueError
        If the file is not a model file of this package, is damaged (corrupt,
        truncated, a digest does not match), has an unknown format version,
        holds pickled objects, or holds another class than `expected_class`.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no model file at {path}")
    with open(path, "rb") as handle:
        magic = handle.read(4)
    if not zipfile.is_zipfile(path):
        if magic == b"PK\x03\x04":  # an archive that lost its end: truncated
            raise _damaged(path, "truncated or corrupt .npz archive")
        raise ValueError(f"{path} is not a local-procrustes model file (not an .npz archive)")
    try:
        arrays, _ = _read_archive(path)
    except _Pickled as err:
        raise ValueError(
            f"{path} holds pickled objects (member {err}); model files never do, so it was "
            "not loaded"
        ) from None
    except _Damaged as err:
        raise _damaged(path, str(err)) from None
    except Exception as err:  # zipfile, zlib and .npy header parsing each
        # raise their own types (BadZipFile, zlib.error, SyntaxError, TokenError, ...)
        raise _damaged(path, f"{type(err).__name__}: {err}") from err
    blob = arrays.pop(_METADATA_KEY, None)
    if blob is None or blob.dtype != np.uint8 or blob.ndim != 1:
        raise ValueError(f"{path} has no metadata: not a local-procrustes model file")
    try:
        metadata = json.loads(blob.tobytes().decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError) as err:
        raise _damaged(path, f"unreadable metadata: {err}") from err
    if not isinstance(metadata, dict) or metadata.get("format") != FORMAT_NAME:
        raise ValueError(f"{path} is not a local-procrustes model file")
    version = metadata.get("format_version")
    if version not in READABLE_VERSIONS or isinstance(version, bool):
        raise ValueError(
            f"{path} has model format version {version!r}; this version of local-procrustes "
            f"reads versions {', '.join(map(str, READABLE_VERSIONS))}"
        )
    if version >= 2 or "digest" in metadata:
        _verify(path, metadata, arrays)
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


_SAVED_CLASSES: dict[str, type] = {}


def serializable_class(name: str) -> type:
    """The package's saveable class named `name` in a model file (never imported from the file).

    Every class of the package that derives from :class:`SerializableMixin`
    registers itself when its module is imported: this is the one table of
    the classes a file may name (:func:`local_procrustes.load` imports the
    package's model modules first).
    """
    if not isinstance(name, str) or name not in _SAVED_CLASSES:
        raise ValueError(f"unknown model class {name!r}; known classes: {sorted(_SAVED_CLASSES)}")
    return _SAVED_CLASSES[name]


def serializable_classes() -> dict[str, type]:
    """Name -> class of every saveable class registered so far."""
    return dict(_SAVED_CLASSES)


class SerializableMixin:
    """`save`/`load` for estimators that implement the two state hooks.

    Subclasses implement ``_get_state() -> (state_dict, arrays_dict)`` and
    ``_set_state(state_dict, arrays_dict)``; parameters come from
    ``get_params()``. Parameters must be JSON values (numbers, strings, None,
    lists); `random_state` is saved only when it is an integer or None.
    """

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        # Only the package's own concrete classes: a user's subclass must not shadow them.
        if (
            cls.__module__.startswith("local_procrustes.")
            and not cls.__name__.startswith("_")
            and not cls.__dict__.get("_abstract", False)
        ):
            _SAVED_CLASSES.setdefault(cls.__name__, cls)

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
        except (
            KeyError,
            TypeError,
            ValueError,
            IndexError,
            AttributeError,
            ArithmeticError,
        ) as err:
            # a version 1 file has no digests: a damaged value shows up here, if at all
            raise ValueError(f"{path} holds an inconsistent {cls.__name__} model: {err}") from err
        return est
