"""A :class:`JointLog` written as a table (CSV or parquet), atomically."""

from __future__ import annotations

import csv
import io
from pathlib import Path

from .._serialization import atomic_write_bytes
from ._log import JointLog

__all__ = ["write_log_table"]


def write_log_table(path, log: JointLog, *, orientation: bool = False) -> list[str]:
    """Write ``time, <joints>, [x, y, z, [qx, qy, qz, qw]], [segment]`` to CSV or parquet.

    The format follows the suffix (``.parquet``, else CSV). CSV values are
    written in the shortest form that reads back exactly. The file appears
    only once complete (an existing one is replaced then).

    Returns
    -------
    list of str
        The column names written.
    """
    import pyarrow as pa
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    names, values = log.table(orientation=orientation)
    table = pa.table({name: values[:, i] for i, name in enumerate(names)})
    parquet = Path(path).suffix.lower() == ".parquet"

    def write(handle) -> None:
        if parquet:
            pq.write_table(table, handle)
            return
        text = io.StringIO()
        csv.writer(text, lineterminator="\n").writerow(names)  # quoted only where needed
        handle.write(text.getvalue().encode("utf-8"))
        options = pacsv.WriteOptions(include_header=False, quoting_style="none")
        pacsv.write_csv(table, handle, options)

    atomic_write_bytes(path, write)
    return names
