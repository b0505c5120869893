"""Safe model files and tabular data files.

Models: :func:`load` reads any model saved with ``est.save(path)`` (the
format is documented in :mod:`local_procrustes._serialization`): the class is
chosen by name from the fixed table below, never imported from the file.

Data: :func:`read_table` and :func:`write_table` read and write numeric
tables, as CSV (comma-separated, one header line of column names) or NumPy
``.npy`` (a 2-D numeric array, read without pickle; its columns are named
``c0, c1, …``). A CSV whose first line is all numbers is read as headerless,
with the same generated names. Writes are atomic: a failed write leaves no
file behind and an existing file untouched.

Large tables stream: :func:`open_table` reads a table in chunks of rows in
bounded memory (CSV with pyarrow's streaming reader, ``.npy`` memory-mapped)
and :class:`TableWriter` writes one chunk at a time, atomically. Errors name
the file, the line (counted as an editor does: the header is line 1), the
column and the value.
"""

from __future__ import annotations

import csv
import io as _io
import math
import os
import sys
import tempfile
from collections.abc import Iterator, Sequence
from importlib import import_module
from pathlib import Path

import numpy as np

from ._serialization import (
    _umask,
    atomic_write_bytes,
    read_model,
    serializable_class,
    serializable_classes,
)

# The modules whose classes a model file may name: importing them registers every saveable
# class of the package (``_serialization.serializable_class``, the one table of classes).
_MODEL_MODULES = (
    "local_procrustes.procrustes",
    "local_procrustes.local",
    "local_procrustes.models",
    "local_procrustes.mappings",
)


def model_classes() -> dict[str, type]:
    """Name -> class of every model class :func:`load` can rebuild."""
    for module in _MODEL_MODULES:
        import_module(module)
    return serializable_classes()


def load(path: str | os.PathLike):
    """Load a model saved by ``save`` of any estimator of this package.

    Parameters
    ----------
    path : str or path-like
        A ``.npz`` model file.

    Returns
    -------
    estimator
        The fitted estimator; it predicts bit-for-bit what the saved one did.

    Raises
    ------
    FileNotFoundError
        If there is no file at `path`.
    ValueError
        If the file is damaged (corrupt, truncated, or a content digest does
        not match), of an unknown format version, holds pickled data or an
        unknown class.
    """
    class_name, params, state, arrays = read_model(path)
    model_classes()
    try:
        cls = serializable_class(class_name)
    except ValueError as err:
        raise ValueError(f"{path} holds a model of {err}") from None
    return cls._from_saved(params, state, arrays, path)


# ---------------------------------------------------------------------------
# Tables
# ---------------------------------------------------------------------------
BLOCK_BYTES = 1 << 22
"""Bytes of CSV text per chunk (pyarrow's block size): about 80 000 rows of 4 columns."""

NPY_CHUNK_ROWS = 1 << 17
"""Rows per chunk of a memory-mapped ``.npy`` table."""

_DELIMITERS = {";": "semicolon", "\t": "tab", "|": "vertical bar"}


def _generated_names(width: int) -> list[str]:
    return [f"c{j}" for j in range(width)]


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _delimiter_hint(text: str) -> str:
    """A hint when `text` (one field) looks like a whole row split by another delimiter."""
    for char, name in _DELIMITERS.items():
        if char in text and len(text.split(char)) > 1:
            return (
                f" (the file seems to be {name}-separated; tables are read as comma-separated "
                "values: convert it to commas)"
            )
    return ""


def _is_blank(row: list[str]) -> bool:
    return not any(field.strip() for field in row)


class _Head:
    """The first non-blank line of a CSV: the header, or the first data row."""

    def __init__(self, path: Path):
        try:
            with open(path, encoding="utf-8-sig", newline="") as handle:
                reader = csv.reader(handle)
                for row in reader:
                    if not _is_blank(row):
                        break
                else:
                    raise ValueError(f"{path} is empty: expected a header line and rows of numbers")
                line = reader.line_num
        except UnicodeDecodeError as err:
            raise ValueError(f"{path} is not a UTF-8 text CSV file ({err.reason})") from err
        except csv.Error as err:
            raise ValueError(f"{path}, line 1: not a CSV file: {err}") from err
        first = [field.strip() for field in row]
        self.has_header = not all(_is_number(f) for f in first)
        self.line = line  # physical line the first row ends on
        if not self.has_header:
            self.names = _generated_names(len(first))
            return
        if len(first) == 1:
            hint = _delimiter_hint(first[0])
            if hint:
                raise ValueError(
                    f"{path}, line {line}: the header {first[0]!r} is one column{hint}"
                )
        for j, name in enumerate(first):
            if not name:
                raise ValueError(
                    f"{path}, line {line}: the header has an empty column name (column {j + 1} "
                    f"of {len(first)}: {','.join(first)!r}); every column needs a name"
                )
        if len(set(first)) != len(first):
            dup = sorted({n for n in first if first.count(n) > 1})
            raise ValueError(f"{path}: the header repeats column names {dup}")
        self.names = first


class _PythonRows:
    """The exact reader: Python's csv module and float(), line numbers for every error.

    Slow (about 10^5 rows/s); used from the row where pyarrow's fast reader stops,
    either to report the first defect precisely or, for the rare file whose numbers
    only Python accepts (``1_000``), to read the rest.
    """

    def __init__(self, path: Path, head: _Head, idx: list[int], names: list[str], skip: int):
        self.path, self.head, self.idx, self.names, self.skip = path, head, idx, names, skip
        self.width = len(head.names)
        self.raw = None

    def position(self) -> int:
        if self.raw is None:
            return 0
        return self.raw.tell() if not self.raw.closed else os.path.getsize(self.path)

    def chunks(self, rows: int) -> Iterator[np.ndarray]:
        path = self.path
        self.raw = open(path, "rb")  # closed below; its tell() feeds the progress bar
        try:
            text = _io.TextIOWrapper(self.raw, encoding="utf-8-sig", newline="")
            reader = csv.reader(text)
            skip, block = self.skip, []
            try:
                for row in reader:
                    if reader.line_num < self.head.line or _is_blank(row):
                        continue
                    if reader.line_num == self.head.line and self.head.has_header:
                        continue
                    if skip:
                        skip -= 1
                        continue
                    block.append(self._values(row, reader.line_num))
                    if len(block) == rows:
                        yield np.array(block, dtype=np.float64).reshape(-1, len(self.idx))
                        block = []
            except UnicodeDecodeError as err:
                raise ValueError(
                    f"{path}, after line {reader.line_num}: not UTF-8 text ({err.reason})"
                ) from err
            except csv.Error as err:
                raise ValueError(f"{path}, line {reader.line_num}: {err}") from err
            if block:
                yield np.array(block, dtype=np.float64).reshape(-1, len(self.idx))
        finally:
            self.raw.close()

    def _values(self, row: list[str], line: int) -> list[float]:
        if len(row) != self.width:
            raise ValueError(
                f"{self.path}, line {line}: {len(row)} fields, but the table has {self.width} "
                f"columns ({', '.join(self.head.names)})"
            )
        out = []
        for j, name in zip(self.idx, self.names, strict=True):
            field = row[j]
            try:
                value = float(field)
            except ValueError:
                raise ValueError(
                    f"{self.path}, line {line}, column {name!r}: {field.strip()!r} is not a "
                    f"number{_delimiter_hint(field)}"
                ) from None
            if not math.isfinite(value):
                raise ValueError(
                    f"{self.path}, line {line}, column {name!r} is {value} ({field.strip()!r}); "
                    "every value must be a finite number"
                )
            out.append(value)
        return out


class Table:
    """A numeric table read in chunks of rows; made by :func:`open_table`.

    Attributes
    ----------
    path : Path
    names : list of str
        The names of the selected columns, in order.
    size : int
        The file's size in bytes (the unit of :meth:`position`).
    """

    def __init__(self, path: Path, columns: Sequence[str | int] | None):
        self.path = path
        self.size = path.stat().st_size
        self._npy = path.suffix.lower() == ".npy"
        if self._npy:
            self._array = _open_npy(path)
            all_names = _generated_names(self._array.shape[1])
        else:
            self._head = _Head(path)
            all_names = self._head.names
        if columns is not None:
            if len(columns) == 0:
                raise ValueError("columns must name at least one column")
            self._idx = column_indices(columns, all_names, path)
        else:
            self._idx = list(range(len(all_names)))
        self.names = [all_names[j] for j in self._idx]
        self._all_names = all_names
        self._position = 0

    def position(self) -> int:
        """Bytes of the file consumed so far (for progress bars)."""
        return self._position() if callable(self._position) else self._position

    def __iter__(self) -> Iterator[np.ndarray]:
        """Chunks of finite float64 values, shape (n_rows_chunk, n_columns)."""
        return self._npy_chunks() if self._npy else self._csv_chunks()

    def _npy_chunks(self) -> Iterator[np.ndarray]:
        arr, n = self._array, self._array.shape[0]
        bytes_per_row = self.size / max(n, 1)
        for start in range(0, n, NPY_CHUNK_ROWS):
            chunk = np.asarray(arr[start : start + NPY_CHUNK_ROWS][:, self._idx], dtype=np.float64)
            bad = ~np.isfinite(chunk)
            if bad.any():
                i, j = (int(v) for v in np.argwhere(bad)[0])
                raise ValueError(
                    f"{self.path}, row {start + i + 1} (0-based index {start + i}), column "
                    f"{self.names[j]!r} is {chunk[i, j]}; every value must be a finite number"
                )
            self._position = int((start + len(chunk)) * bytes_per_row)
            yield chunk

    def _csv_chunks(self) -> Iterator[np.ndarray]:
        import pyarrow as pa
        import pyarrow.csv as pacsv

        head = self._head
        selected = [self._all_names[j] for j in self._idx]
        stream = pa.OSFile(str(self.path), "rb")
        self._position = stream.tell
        done = 0  # data rows yielded
        try:
            reader = pacsv.open_csv(
                stream,
                read_options=pacsv.ReadOptions(
                    column_names=head.names,
                    # rows pyarrow skips: blank lines before the first row, and the header
                    skip_rows=head.line if head.has_header else head.line - 1,
                    block_size=BLOCK_BYTES,
                ),
                convert_options=pacsv.ConvertOptions(
                    column_types=dict.fromkeys(selected, pa.float64()),
                    include_columns=selected,
                    null_values=[],
                    quoted_strings_can_be_null=False,
                ),
            )
            for batch in reader:
                chunk = np.column_stack(
                    [batch.column(k).to_numpy(zero_copy_only=False) for k in range(len(selected))]
                ).reshape(batch.num_rows, len(selected))
                if not np.isfinite(chunk).all():
                    break  # the exact reader below reports the line
                done += len(chunk)
                if len(chunk):
                    yield chunk
            else:
                if done == 0:
                    raise ValueError(f"{self.path} has a header but no data rows")
                return
        except pa.ArrowInvalid:
            pass  # a defect, or a number only Python reads: the exact reader takes over
        finally:
            self._position = stream.tell()  # the bytes read, kept once the file is closed
            stream.close()
        exact = _PythonRows(self.path, head, self._idx, self.names, skip=done)
        self._position = exact.position
        for chunk in exact.chunks(max(1, BLOCK_BYTES // (16 * len(head.names)))):
            done += len(chunk)
            yield chunk
        if done == 0:
            raise ValueError(f"{self.path} has a header but no data rows")


def _open_npy(path: Path) -> np.ndarray:
    try:
        arr = np.load(path, mmap_mode="r", allow_pickle=False)
    except ValueError as err:
        raise ValueError(
            f"{path} is not a numeric .npy array (pickled objects are refused): {err}"
        ) from err
    except (OSError, EOFError) as err:
        raise ValueError(f"{path} is not a readable .npy file: {err}") from err
    if not isinstance(arr, np.ndarray) or arr.dtype.kind not in "biuf":
        raise ValueError(f"{path} does not hold a numeric array")
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2 or arr.shape[0] == 0:
        raise ValueError(
            f"{path} holds an array of shape {arr.shape}; expected (n_rows, n_columns)"
        )
    return arr


def column_indices(
    spec: Sequence[str | int], names: Sequence[str], where: str | os.PathLike = "the table"
) -> list[int]:
    """0-based indices of the columns that `spec` chooses among a table's columns `names`.

    The one column selection of the package: :func:`open_table` / :func:`read_table`
    use it on a file's header, ``lpa pair --match`` on the columns already chosen.

    Parameters
    ----------
    spec : sequence of str or int
        Column names, or 0-based indices (ints or their text, e.g. ``"3"``;
        negative ones count from the end). A name wins over an index: a column
        named ``"3"`` is that column.
    names : sequence of str
        The table's column names, in order.
    where : str or path-like, default='the table'
        How error messages name the table (e.g. its path).

    Returns
    -------
    list of int
        One index a column of `spec`, in its order.

    Raises
    ------
    ValueError
        If a name is not a column, an index is out of range, or a column is
        chosen twice.
    """
    names = list(names)
    path = where
    out = []
    for item in spec:
        if isinstance(item, str) and item in names:
            out.append(names.index(item))
            continue
        text = str(item).strip()
        try:
            j = int(text)
        except ValueError:
            raise ValueError(
                f"{path} has no column {item!r}; its columns are: {', '.join(names)}"
            ) from None
        if not -len(names) <= j < len(names):
            raise ValueError(
                f"column index {j} is out of range for {path}, which has {len(names)} columns "
                f"({', '.join(names)})"
            )
        out.append(j % len(names))
    if len(set(out)) != len(out):
        raise ValueError(f"columns {list(spec)} of {path} name the same column twice")
    return out


def open_table(path: str | os.PathLike, columns: Sequence[str | int] | None = None) -> Table:
    """Open a numeric table to read in chunks of rows (bounded memory).

    Parameters
    ----------
    path, columns
        As for :func:`read_table`. Only the selected columns of a CSV are
        converted: other columns may hold text (e.g. time stamps).

    Returns
    -------
    Table
        ``table.names`` are the selected columns' names; iterating yields
        float64 chunks; the header (and the ``.npy`` shape) is checked at once,
        the rows as they are read.

    Raises
    ------
    FileNotFoundError
        If there is no file at `path`.
    ValueError
        As for :func:`read_table` (during iteration for defects in the rows).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no data file at {path}")
    return Table(path, columns)


def read_table(
    path: str | os.PathLike, columns: Sequence[str | int] | None = None
) -> tuple[np.ndarray, list[str]]:
    """Read a numeric table from a CSV (with header) or ``.npy`` file.

    Parameters
    ----------
    path : str or path-like
        ``.npy`` files are read as NumPy arrays (without pickle); anything
        else as comma-separated text.
    columns : sequence of str or int, optional
        Columns to return, in this order: names of the header, or 0-based
        indices (negative ones count from the end; a string of digits that is
        not a column name is an index). None returns every column.

    Returns
    -------
    data : ndarray of shape (n_rows, n_columns)
        Finite float64 values.
    names : list of str
        The names of the returned columns.

    Raises
    ------
    FileNotFoundError
        If there is no file at `path`.
    ValueError
        If the file cannot be parsed, the header has an empty or repeated
        name, a row has the wrong number of fields, a value is not a finite
        number, or a requested column does not exist. The message names the
        file, the line ("line L, column C" for values) and the value.
    """
    table = open_table(path, columns)
    chunks = list(table)
    return np.concatenate(chunks, axis=0), table.names


class TableWriter:
    """Write a numeric table one chunk of rows at a time, atomically.

    Use as a context manager: the file appears under its name only when the
    block ends without an exception (a failure leaves no file and an existing
    one untouched). CSV values are written in the shortest form that reads
    back exactly; ``.npy`` gets its final shape in the header at the end.

    Parameters
    ----------
    path : str or path-like
    names : sequence of str
        One name a column.
    """

    _NPY_HEADER = 128  # bytes reserved for the .npy header (its shape is known at the end)

    def __init__(self, path: str | os.PathLike, names: Sequence[str]):
        self.path = Path(path)
        self.names = [str(n) for n in names]
        self.n_rows = 0
        self._npy = self.path.suffix.lower() == ".npy"
        self._handle = None

    def __enter__(self) -> TableWriter:
        path = self.path
        if path.is_dir():
            raise IsADirectoryError(f"{path} is a directory: give the name of a file to write")
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, self._tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        try:
            os.fchmod(fd, 0o666 & ~_umask())  # as any tool's new file, not mkstemp's 0o600
            self._handle = os.fdopen(fd, "wb")
            if self._npy:
                self._handle.write(b"\0" * self._NPY_HEADER)
            else:
                text = _io.StringIO()
                csv.writer(text, lineterminator="\n").writerow(self.names)
                self._handle.write(text.getvalue().encode("utf-8"))
        except BaseException:
            if self._handle is None:
                os.close(fd)
            self.__exit__(*sys.exc_info())
            raise
        return self

    def write(self, rows) -> None:
        """Append rows: array-like of shape (n, n_columns)."""
        arr = np.asarray(rows, dtype=np.float64)
        if arr.ndim != 2 or arr.shape[1] != len(self.names):
            raise ValueError(f"rows of shape {arr.shape} for a table of {len(self.names)} columns")
        self.n_rows += arr.shape[0]
        if not len(arr):
            return
        if self._npy:
            self._handle.write(np.ascontiguousarray(arr).tobytes())
            return
        self._write_csv(arr)

    def _write_csv(self, arr: np.ndarray) -> None:
        import pyarrow as pa
        import pyarrow.csv as pacsv

        table = pa.table({str(j): arr[:, j] for j in range(arr.shape[1])})
        pacsv.write_csv(table, self._handle, pacsv.WriteOptions(include_header=False))

    def __exit__(self, kind, value, traceback) -> None:
        handle, tmp = self._handle, self._tmp
        try:
            if kind is None:
                if self._npy:
                    handle.seek(0)
                    handle.write(_npy_header((self.n_rows, len(self.names)), self._NPY_HEADER))
                handle.flush()
                os.fsync(handle.fileno())
            if handle is not None:
                handle.close()
            if kind is None:
                try:
                    os.replace(tmp, self.path)
                except IsADirectoryError:
                    raise IsADirectoryError(
                        f"{self.path} is a directory: give the name of a file to write"
                    ) from None
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)


def _npy_header(shape: tuple[int, int], length: int) -> bytes:
    """A version 1.0 ``.npy`` header of exactly `length` bytes for float64 data."""
    text = f"{{'descr': '<f8', 'fortran_order': False, 'shape': {shape}, }}"
    body = text.ljust(length - 10 - 1) + "\n"
    return b"\x93NUMPY\x01\x00" + len(body).to_bytes(2, "little") + body.encode("latin1")


def write_table(path: str | os.PathLike, data, names: Sequence[str]) -> None:
    """Write a numeric table atomically: CSV with a header line, or ``.npy`` by suffix.

    Parameters
    ----------
    path : str or path-like
        Destination; ``.npy`` writes a NumPy array (the names are not stored),
        anything else CSV with values that read back exactly.
    data : array-like of shape (n_rows, n_columns)
    names : sequence of str
        One name a column.

    Raises
    ------
    ValueError
        If `data` is not 2-D numeric or `names` does not match its width.
    IsADirectoryError
        If `path` is a directory.
    """
    arr = np.asarray(data, dtype=np.float64)
    if arr.ndim != 2:
        raise ValueError(f"a table must be 2-D; got shape {arr.shape}")
    names = [str(n) for n in names]
    if len(names) != arr.shape[1]:
        raise ValueError(f"{len(names)} column names for a table of {arr.shape[1]} columns")
    path = Path(path)
    if path.suffix.lower() == ".npy":
        atomic_write_bytes(path, lambda handle: np.save(handle, arr, allow_pickle=False))
        return
    with TableWriter(path, names) as writer:
        writer.write(arr)
