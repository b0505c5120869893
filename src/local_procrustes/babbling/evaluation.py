"""Test points of a workspace and the reaching rate of an inverse model on them.

The reaching rate (Makondo & Rosman 2019) is the share of evenly spaced, reachable test
points of the workspace that the learned inverse model reaches within a tolerance (1 cm).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from .._validation import as_generator, check_int, check_real
from .robot import Robot

__all__ = ["reaching_scores", "workspace_grid"]


def workspace_grid(
    robot: Robot, spacing: float, *, n_dense: int = 50_000, random_state=0
) -> np.ndarray:
    """Evenly spaced reachable points: one exactly reachable point per grid cell.

    ``n_dense`` configurations uniform within the joint limits are mapped to the task
    space; on a Cartesian grid of `spacing`, each node with a reached point within
    ``spacing / 4`` keeps the nearest such point (reached exactly by its configuration).

    Returns
    -------
    ndarray of shape (n_points, n_outputs)
    """
    check_real(spacing, "spacing", low=0.0, low_inclusive=False)
    check_int(n_dense, "n_dense", low=1)
    rng = as_generator(random_state)
    X = robot.forward_batch(robot.sample(n_dense, rng))
    low, high = X.min(axis=0), X.max(axis=0)
    axes = [np.arange(lo, hi + spacing, spacing) for lo, hi in zip(low, high, strict=True)]
    nodes = np.stack([m.ravel() for m in np.meshgrid(*axes, indexing="ij")], axis=1)
    dist, idx = cKDTree(X).query(nodes)
    keep = dist <= spacing / 4
    return X[np.unique(idx[keep])]


def reaching_scores(
    robot: Robot, inverse, X_test: np.ndarray, tol: float = 0.01
) -> tuple[float, float]:
    """``(reaching_rate, mean_error)`` of `inverse` (``predict(X) -> q``) on the test points.

    The commands are clipped onto the limits and executed with
    :meth:`Robot.forward_batch` (not counted as samples).
    """
    Q = inverse.predict(X_test)
    err = np.linalg.norm(robot.forward_batch(Q) - X_test, axis=1)
    return float(np.mean(err <= tol)), float(np.mean(err))
