"""The result every pairing method returns: which rows pair, how sure, how much was matched.

Sub-sample pairs (:func:`~local_procrustes.correspondence.pair_by_time`) carry
fractional row positions, read with :mod:`._interpolation`'s interpolant.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._validation import as_2d_float
from ._interpolation import interpolate_rows

__all__ = ["Correspondences"]


def _check_positions(value, n_pairs: int, n_rows: int, name: str):
    if value is None:
        return None
    u = np.asarray(value, dtype=np.float64).reshape(-1)
    if u.shape != (n_pairs,):
        raise ValueError(f"{name} must have one entry a pair ({n_pairs}); got {u.shape[0]}")
    if not np.all(np.isfinite(u)) or np.any((u < 0) | (u > n_rows - 1)):
        raise ValueError(f"{name} must lie within the {n_rows} rows, 0 .. {n_rows - 1}")
    return u


@dataclass(frozen=True)
class Correspondences:
    """Pairs of rows of two logs, found without supervision.

    Attributes
    ----------
    source_index, target_index : ndarray of int, shape (n_pairs,)
        0-based row indices: source row ``source_index[k]`` pairs with target
        row ``target_index[k]``.
    confidence : ndarray of float, shape (n_pairs,)
        In [0, 1]; what it measures depends on the method (see its docstring).
    fraction_source, fraction_target : float
        Share of the rows of each log that found at least one partner.
    n_source, n_target : int
        Rows of the two logs.
    method : str
        ``'time'``, ``'task'`` or ``'unpaired'`` (``'table'``: read back with
        :meth:`from_table`).
    info : dict
        Method-specific diagnostics (iterations, convergence, costs, timings).
    source_position, target_position : ndarray of float, shape (n_pairs,), or None
        Fractional 0-based row positions of the pairs (``pair_by_time`` with
        ``interpolate=True``): the sample of one log pairs with the other log
        *between* its rows, read by :func:`interpolate_rows`. The rows of
        ``source_index`` / ``target_index`` are then the logged rows nearest to
        the positions' pairing (the integer pairing). None: whole rows only.
    """

    source_index: np.ndarray
    target_index: np.ndarray
    confidence: np.ndarray
    n_source: int
    n_target: int
    method: str
    info: dict[str, Any] = field(default_factory=dict)
    source_position: np.ndarray | None = None
    target_position: np.ndarray | None = None

    def __post_init__(self) -> None:
        for name in ("source_index", "target_index"):
            object.__setattr__(self, name, np.asarray(getattr(self, name), dtype=np.intp))
        object.__setattr__(self, "confidence", np.asarray(self.confidence, dtype=np.float64))
        n = self.source_index.shape[0]
        if self.target_index.shape != (n,) or self.confidence.shape != (n,):
            raise ValueError("source_index, target_index and confidence must have one entry a pair")
        for name, rows in (("source_position", self.n_source), ("target_position", self.n_target)):
            object.__setattr__(self, name, _check_positions(getattr(self, name), n, rows, name))

    def __len__(self) -> int:
        return int(self.source_index.shape[0])

    @property
    def interpolated(self) -> bool:
        """Whether the pairs carry fractional row positions."""
        return self.source_position is not None or self.target_position is not None

    @property
    def fraction_source(self) -> float:
        """Share of the source rows that have at least one partner."""
        return float(np.unique(self.source_index).size / self.n_source) if self.n_source else 0.0

    @property
    def fraction_target(self) -> float:
        """Share of the target rows that have at least one partner."""
        return float(np.unique(self.target_index).size / self.n_target) if self.n_target else 0.0

    def select(self, min_confidence: float) -> Correspondences:
        """The pairs whose confidence is at least `min_confidence`."""
        keep = self.confidence >= min_confidence
        return Correspondences(
            self.source_index[keep],
            self.target_index[keep],
            self.confidence[keep],
            self.n_source,
            self.n_target,
            self.method,
            dict(self.info),
            None if self.source_position is None else self.source_position[keep],
            None if self.target_position is None else self.target_position[keep],
        )

    def take(
        self, X_source, X_target, *, interpolate: bool = True
    ) -> tuple[np.ndarray, np.ndarray]:
        """The paired rows of two tables, ready to fit.

        Parameters
        ----------
        X_source, X_target : array-like of shape (n_source, d_s), (n_target, d_t)
            The logs the pairs were found on (any columns, the same rows in the
            same order).
        interpolate : bool, default=True
            Where the pairs carry fractional positions, read every column there
            (:func:`interpolate_rows`); False, or pairs without positions: the
            logged rows ``X_source[source_index]``, ``X_target[target_index]``.

        Raises
        ------
        ValueError
            If the tables do not have the rows the pairs were found on.
        """
        Xs = as_2d_float(X_source, "X_source")
        Xt = as_2d_float(X_target, "X_target")
        if Xs.shape[0] != self.n_source or Xt.shape[0] != self.n_target:
            raise ValueError(
                f"the pairs were found on logs of {self.n_source} source and {self.n_target} "
                f"target rows; got tables of {Xs.shape[0]} and {Xt.shape[0]} rows"
            )
        if not isinstance(interpolate, bool | np.bool_):
            raise TypeError(f"interpolate must be True or False; got {interpolate!r}")
        rows = []
        for X, index, position in (
            (Xs, self.source_index, self.source_position),
            (Xt, self.target_index, self.target_position),
        ):
            rows.append(
                interpolate_rows(X, position) if interpolate and position is not None else X[index]
            )
        return rows[0], rows[1]

    @property
    def table_columns(self) -> list[str]:
        """Column names of :meth:`as_table` (the header ``lpa pair`` writes)."""
        names = ["source_row", "target_row", "confidence"]
        return [*names, "source_position", "target_position"] if self.interpolated else names

    @classmethod
    def from_table(
        cls,
        table,
        columns: Sequence[str] | None = None,
        *,
        n_source: int,
        n_target: int,
        label: str = "the pairs table",
        method: str = "table",
    ) -> Correspondences:
        """The pairs a table of :meth:`as_table`'s layout names (the reverse of :meth:`as_table`).

        Parameters
        ----------
        table : array-like of shape (n_pairs, n_columns)
            Rows ``[source_row, target_row, ...]``, e.g. a pairs file that
            ``lpa pair`` wrote, read back with :func:`local_procrustes.io.read_table`.
        columns : sequence of str, optional
            The table's column names. ``source_row`` and ``target_row`` are
            found by name (else the first two columns are taken);
            ``confidence`` is read when present (else 1 a pair), and
            ``source_position`` / ``target_position`` (fractional rows of
            sub-sample pairs) too.
        n_source, n_target : int
            Rows of the two logs the pairs refer to (every index and position
            must lie within them).
        label : str, default='the pairs table'
            How error messages name the table (e.g. its path).
        method : str, default='table'
            Stored as :attr:`method`.

        Returns
        -------
        Correspondences

        Raises
        ------
        ValueError
            If the table lacks the two row columns, an index is not a whole
            number, or an index or position lies outside its log's rows; the
            message names the pair (1-based) and the side.
        """
        try:
            data = np.asarray(table, dtype=np.float64)
        except (TypeError, ValueError) as err:
            raise TypeError(f"{label} must hold numbers: {err}") from err
        if data.ndim != 2:
            raise ValueError(f"{label} must be a 2-D table of pairs; got shape {data.shape}")
        names = [] if columns is None else [str(c) for c in columns]
        if columns is not None and len(names) != data.shape[1]:
            raise ValueError(
                f"{label} has {data.shape[1]} columns but {len(names)} names were given"
            )
        cols = [names.index(c) for c in ("source_row", "target_row") if c in names]
        if len(cols) != 2:
            if data.shape[1] < 2:
                raise ValueError(f"{label} must have columns source_row,target_row (from lpa pair)")
            cols = [0, 1]
        idx = data[:, cols]
        if np.any(~np.isfinite(idx) | (idx != np.round(idx))):
            raise ValueError(f"{label}: row indices must be whole numbers")
        idx = idx.astype(np.int64)
        positions = {}
        for k, (side, n) in enumerate((("source", n_source), ("target", n_target))):
            bad = np.flatnonzero((idx[:, k] < 0) | (idx[:, k] >= n))
            if bad.size:
                raise ValueError(
                    f"{label}, pair {bad[0] + 1}: {side} row {idx[bad[0], k]} is outside the "
                    f"{n} data rows of the {side} table (0-based indices)"
                )
        for side, n in (("source", n_source), ("target", n_target)):
            if f"{side}_position" not in names:
                continue
            u = data[:, names.index(f"{side}_position")]
            bad = np.flatnonzero(~np.isfinite(u) | (u < 0) | (u > n - 1))
            if bad.size:
                raise ValueError(
                    f"{label}, pair {bad[0] + 1}: {side}_position {u[bad[0]]:g} is outside the "
                    f"{n} data rows of the {side} table (0-based, 0 .. {n - 1})"
                )
            positions[side] = u
        if "confidence" in names:
            confidence = data[:, names.index("confidence")]
        else:
            confidence = np.ones(data.shape[0])
        return cls(
            idx[:, 0],
            idx[:, 1],
            confidence,
            int(n_source),
            int(n_target),
            method,
            {},
            positions.get("source"),
            positions.get("target"),
        )

    def as_table(self) -> np.ndarray:
        """Rows ``[source_row, target_row, confidence]`` (the layout of ``lpa pair``).

        Pairs with fractional positions add ``source_position, target_position``
        (a whole side's position equals its row).
        """
        cols = [self.source_index, self.target_index, self.confidence]
        if self.interpolated:
            cols += [
                self.source_index if self.source_position is None else self.source_position,
                self.target_index if self.target_position is None else self.target_position,
            ]
        return np.column_stack(cols)
