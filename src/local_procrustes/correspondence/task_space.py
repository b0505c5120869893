"""Pairs by task space: rows whose end-effector positions agree, one to one, unambiguous.

Both logs carry a position in one shared frame (e.g. the end effector
measured by the same motion-capture system). A source row and a target row
pair when each is the other's nearest neighbour (mutual nearest neighbours,
so every row pairs at most once), they lie within ``tol`` of each other, and
neither has a second candidate nearly as close (Lowe's ratio test): a match
whose runner-up is within ``1 / ratio`` of the distance is ambiguous and
rejected. Nearest neighbours come from SciPy's ``cKDTree``: O(n log n).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from .._validation import as_2d_float, check_real
from ._result import Correspondences

__all__ = ["pair_by_task_space"]


def _two_nearest(tree: cKDTree, X: np.ndarray, n_tree: int) -> tuple[np.ndarray, np.ndarray]:
    """Distances (n, 2) and indices (n,) of the nearest tree point (runner-up inf if none)."""
    if n_tree == 1:
        d, idx = tree.query(X, k=1)
        return np.column_stack([d, np.full_like(d, np.inf)]), idx
    d, idx = tree.query(X, k=2)
    return d, idx[:, 0]


def pair_by_task_space(
    source_positions,
    target_positions,
    tol: float,
    *,
    ratio: float = 0.8,
) -> Correspondences:
    """Pair rows of two logs whose positions agree within `tol`, one to one.

    Parameters
    ----------
    source_positions : array-like of shape (n_source, m)
        Positions (or any shared task-space signal) of the source log's rows.
    target_positions : array-like of shape (n_target, m)
        The same quantity for the target log, in the same frame and units.
    tol : float
        Largest distance of a pair (same units). With measurement noise of
        standard deviation σ a coordinate in each log, the distance of a true
        pair in m dimensions is about σ √(2 m); a few times that is a fair `tol`.
    ratio : float, default=0.8
        Ratio test: a pair is rejected when, on either side, the second
        nearest row of the other log is closer than ``distance / ratio``.
        1 disables the test.

    Returns
    -------
    Correspondences
        ``method='task'``, at most one pair a row. ``confidence`` is the
        margin by which a pair passed the tests:
        ``1 - max(d / tol, d / (ratio d₂_source), d / (ratio d₂_target))``
        with ``d₂`` the runner-up distances: 1 for a pair that coincides with
        no rival near it, 0 at the rejection boundary. ``info``:
        ``n_mutual`` (mutual nearest neighbours before the tolerance and ratio
        tests), ``n_too_far``, ``n_ambiguous``.

    Notes
    -----
    Rows that the other robot never visited are left unpaired, which is the
    point (see ``fraction_source`` / ``fraction_target``); but a row within
    `tol` of a rival visited by chance is paired or rejected by the ratio
    test, not by knowledge of the task. Where both logs are denser than the
    noise (rows closer together than a few σ) no test can tell neighbours
    apart, and most pairs are rejected as ambiguous.
    """
    S = as_2d_float(source_positions, "source_positions")
    T = as_2d_float(target_positions, "target_positions")
    if S.shape[1] != T.shape[1]:
        raise ValueError(
            f"the positions must have the same columns to be compared; got {S.shape[1]} source "
            f"and {T.shape[1]} target columns"
        )
    check_real(tol, "tol", low=0.0, low_inclusive=False)
    check_real(ratio, "ratio", low=0.0, low_inclusive=False, high=1.0)
    tree_t, tree_s = cKDTree(T), cKDTree(S)
    d_st, nn_st = _two_nearest(tree_t, S, T.shape[0])  # source row -> nearest target rows
    d_ts, nn_ts = _two_nearest(tree_s, T, S.shape[0])  # target row -> nearest source rows
    i = np.arange(S.shape[0])
    mutual = nn_ts[nn_st] == i
    i = i[mutual]
    j = nn_st[mutual]
    d = d_st[mutual, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        score = np.maximum.reduce(
            [d / tol, d / (ratio * d_st[mutual, 1]), d / (ratio * d_ts[j, 1])]
        )
    # 0 / 0: a pair at distance 0 with a rival at 0 as well (duplicated rows): ambiguous.
    score = np.where(np.isnan(score), np.inf, score)
    too_far = d > tol
    ambiguous = ~too_far & (score > 1.0)
    keep = ~too_far & ~ambiguous
    return Correspondences(
        i[keep],
        j[keep],
        np.clip(1.0 - score[keep], 0.0, 1.0),
        S.shape[0],
        T.shape[0],
        "task",
        {
            "n_mutual": int(mutual.sum()),
            "n_too_far": int(too_far.sum()),
            "n_ambiguous": int(ambiguous.sum()),
        },
    )
