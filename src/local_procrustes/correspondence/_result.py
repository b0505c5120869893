"""The result every pairing method returns: which rows pair, how sure, how much was matched."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._validation import as_2d_float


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
        ``'time'``, ``'task'`` or ``'unpaired'``.
    info : dict
        Method-specific diagnostics (iterations, convergence, costs, timings).
    """

    source_index: np.ndarray
    target_index: np.ndarray
    confidence: np.ndarray
    n_source: int
    n_target: int
    method: str
    info: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in ("source_index", "target_index"):
            object.__setattr__(self, name, np.asarray(getattr(self, name), dtype=np.intp))
        object.__setattr__(self, "confidence", np.asarray(self.confidence, dtype=np.float64))
        n = self.source_index.shape[0]
        if self.target_index.shape != (n,) or self.confidence.shape != (n,):
            raise ValueError("source_index, target_index and confidence must have one entry a pair")

    def __len__(self) -> int:
        return int(self.source_index.shape[0])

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
        )

    def take(self, X_source, X_target) -> tuple[np.ndarray, np.ndarray]:
        """The paired rows ``(X_source[source_index], X_target[target_index])``, ready to fit.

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
        return Xs[self.source_index], Xt[self.target_index]

    def as_table(self) -> np.ndarray:
        """Rows ``[source_row, target_row, confidence]`` (the layout of ``lpa pair``)."""
        return np.column_stack([self.source_index, self.target_index, self.confidence])
