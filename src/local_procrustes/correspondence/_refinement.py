"""The refinement of unpaired pairing: fit a mapping, re-match, refit (an ICP alternation).

:func:`~local_procrustes.correspondence.pair_unpaired` starts it from its shape
alignments; this module holds the clouds (standardised rows and a k-d tree), the
matching in the mapped space (nearest neighbours or a one-to-one assignment) and the
alternation itself.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.distance import cdist

__all__ = [
    "MAX_ASSIGNMENT_CELLS",
    "Alternation",
    "Cloud",
    "Matcher",
    "RefineOptions",
    "Refined",
    "inliers",
    "predict_rows",
    "refine",
    "subsample",
]

# linear_sum_assignment on a dense cost matrix: O(n^3) time, n * m floats. Above this many
# cells (5000 x 5000 rows: 200 MB, tens of seconds) the one-to-one matching is refused.
MAX_ASSIGNMENT_CELLS = 25_000_000


class Cloud:
    """A log's rows, their per-column standardisation and a k-d tree of the standardised rows."""

    def __init__(self, X: np.ndarray) -> None:
        self.X = X
        self.mean = X.mean(axis=0)
        # Floored at a tenth of the largest spread: a column that barely moves (a fixed
        # joint, a flat workspace) must not turn its rounding or noise into shape.
        scale = X.std(axis=0)
        top = float(scale.max())
        self.scale = np.maximum(scale, 0.1 * top) if top > 0 else np.ones_like(scale)
        self.Z = self.standardise(X)
        self.tree = cKDTree(self.Z)

    def standardise(self, X: np.ndarray) -> np.ndarray:
        return (X - self.mean) / self.scale


def subsample(cloud: Cloud, rng, rows: int) -> Cloud:
    """At most `rows` rows of `cloud`, drawn without replacement (all if it has fewer)."""
    n = cloud.X.shape[0]
    if n <= rows:
        return cloud
    return Cloud(cloud.X[np.sort(rng.choice(n, size=rows, replace=False))])


class Matcher:
    """Matches mapped source rows to target rows: nearest neighbours or one-to-one assignment."""

    def __init__(self, target: Cloud, matching: str, n_source: int, workers: int = 1) -> None:
        self.target = target
        self.matching = matching
        self.workers = workers
        if matching == "assignment" and n_source * target.Z.shape[0] > MAX_ASSIGNMENT_CELLS:
            raise ValueError(
                f"matching='assignment' solves a dense {n_source} x {target.Z.shape[0]} "
                f"assignment (O(n^3)); above {MAX_ASSIGNMENT_CELLS} cells use "
                "matching='nearest'"
            )

    def forward(self, Y_std: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Target row of every mapped source row and the squared distances."""
        if self.matching == "assignment":
            from scipy.optimize import linear_sum_assignment

            cost = cdist(Y_std, self.target.Z, "sqeuclidean")
            rows, cols = linear_sum_assignment(cost)
            j = np.full(Y_std.shape[0], -1, dtype=np.intp)
            j[rows] = cols
            d2 = np.full(Y_std.shape[0], np.inf)
            d2[rows] = cost[rows, cols]
            return j, d2
        d, j = self.target.tree.query(Y_std, workers=self.workers)
        return j.astype(np.intp), d**2

    def reverse(self, Y_std: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Nearest mapped source row of every target row and the squared distances."""
        d, i = cKDTree(Y_std).query(self.target.Z, workers=self.workers)
        return i.astype(np.intp), d**2


def predict_rows(est, X: np.ndarray, width: int) -> np.ndarray:
    return np.asarray(est.predict(X), dtype=np.float64).reshape(X.shape[0], width)


@dataclass(frozen=True)
class Alternation:
    """What one run of :func:`refine` works on: the two clouds, the matching, the fitted rows.

    ``fit_rows``: the source rows whose forward matches each fit uses (the reverse matches
    of every target row are added to them).
    """

    source: Cloud
    target: Cloud
    matcher: Matcher
    fit_rows: np.ndarray


@dataclass(frozen=True)
class RefineOptions:
    """When :func:`refine` stops, and what its fits use.

    ``max_iter``: fit/re-match rounds at most; ``tol``: it also stops when a round lowers
    the residual by less than this fraction (0: only when the matches stop changing);
    ``mutual``: fit on the forward matches that are mutual nearest neighbours only.
    """

    max_iter: int
    tol: float
    mutual: bool = False


class Refined(NamedTuple):
    """The result of :func:`refine`: the fitted mapping, the last matches and how it ended.

    ``matches``: ``(j, rev_i, d2, r2)``, the forward match of every source row, the
    reverse match of every target row and their squared standardised distances.
    """

    estimator: object
    matches: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
    residual: float
    n_iter: int
    converged: bool


def refine(
    est,
    problem: Alternation,
    options: RefineOptions,
    *,
    first_pairs: tuple[np.ndarray, np.ndarray] | None = None,
    matches: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> Refined:
    """Alternate a fit of `est` with re-matching until the matches stop changing.

    Or until the residual improves by less than the fraction ``options.tol`` in a round:
    with thousands of rows a few matches flip back and forth for ever, and rounds past
    that point cost time and, measured on the paper's arms, drift slightly away from the
    truth.

    Starts from exactly one of `first_pairs` (rows, not indices: the first fit uses them)
    and `matches` (the forward and reverse matches of a previous stage and their squared
    distances). Each fit uses the forward matches of the ``problem.fit_rows`` source rows
    plus the reverse matches (each target row with its nearest mapped source row), which
    keeps the map from shrinking the source cloud onto a dense part of the target; with
    ``options.mutual``, only the forward matches that are mutual nearest neighbours (all
    matches if fewer than two are).
    """
    if (first_pairs is None) == (matches is None):
        raise ValueError("refine starts from exactly one of first_pairs and matches")
    source, target, matcher, fit_rows = (
        problem.source,
        problem.target,
        problem.matcher,
        problem.fit_rows,
    )
    max_iter, tol, mutual = options.max_iter, options.tol, options.mutual
    Xs, Xt = source.X, target.X
    width = Xt.shape[1]
    j, rev_i, d2, r2 = (None, None, None, None) if matches is None else matches
    n_iter, converged, previous = 0, False, np.inf
    for it in range(max_iter):
        if it == 0 and first_pairs is not None:
            est.fit(*first_pairs)
        else:
            # Trimmed fit: matches more than 3x the median distance away are left out, so
            # that a few wrong matches cannot hold the map where it keeps them wrong.
            keep_f = inliers(d2[fit_rows])
            if mutual:
                # Mutual nearest neighbours only: a source row whose match matches it
                # back (the highest-confidence matches; a flexible map fitted on every
                # match bends to keep the wrong ones).
                jf = j[fit_rows]
                rows = fit_rows[keep_f & (jf >= 0) & (rev_i[np.maximum(jf, 0)] == fit_rows)]
            if mutual and rows.size >= 2:
                S, T = Xs[rows], Xt[j[rows]]
            else:
                keep_r = inliers(r2)
                S = np.vstack([Xs[fit_rows[keep_f]], Xs[rev_i[keep_r]]])
                T = np.vstack([Xt[j[fit_rows[keep_f]]], Xt[keep_r]])
            est.fit(S, T)
        Y = target.standardise(predict_rows(est, Xs, width))
        j_new, d2 = matcher.forward(Y)
        rev_i, r2 = matcher.reverse(Y)
        n_iter = it + 1
        residual = float(np.mean(d2[np.isfinite(d2)]) + np.mean(r2))
        if j is not None and np.array_equal(j_new, j):
            converged = True
            j = j_new
            break
        j = j_new
        if tol > 0 and residual > (1.0 - tol) * previous:
            converged = True
            break
        previous = residual
    return Refined(est, (j, rev_i, d2, r2), residual, n_iter, converged)


def inliers(d2: np.ndarray) -> np.ndarray:
    """Matches within 3x the median distance (9x in squared distance)."""
    finite = np.isfinite(d2)
    return finite & (d2 <= 9.0 * np.median(d2[finite]))
