"""Fixtures shared across the suite: closed-form kinematics of the paper's arms and error measures.

Each fixture returns a plain function (session-scoped, so module-scoped fixtures can use it).
The formulas are written out independently of :mod:`local_procrustes.robots`, so tests of the
chains can compare against them.
"""

from __future__ import annotations

import numpy as np
import pytest


def _two_link_fk(q, l1: float = 0.3, l2: float = 0.25) -> np.ndarray:
    """End effector ``(x, y)`` of the planar 2-link arm of Sec. IV-A, shape (N, 2).

    ``x = l1 cos q1 + l2 cos(q1 + q2)``, ``y = l1 sin q1 + l2 sin(q1 + q2)``; the defaults
    are the paper's source arm (0.3/0.25 m), its target is 0.6/0.2 m.
    """
    q = np.asarray(q, dtype=float)
    t1, t12 = q[:, 0], q[:, 0] + q[:, 1]
    return np.column_stack([l1 * np.cos(t1) + l2 * np.cos(t12), l1 * np.sin(t1) + l2 * np.sin(t12)])


def _three_dof_fk(q, l1: float = 0.3, l2: float = 0.25) -> np.ndarray:
    """End effector ``(x, y, z)`` of the 3-DoF arm of Sec. IV-B/C (a base yaw, two pitches)."""
    q = np.asarray(q, dtype=float)
    r = l1 * np.cos(q[:, 1]) + l2 * np.cos(q[:, 1] + q[:, 2])
    z = l1 * np.sin(q[:, 1]) + l2 * np.sin(q[:, 1] + q[:, 2])
    return np.column_stack([np.cos(q[:, 0]) * r, np.sin(q[:, 0]) * r, z])


def _ee_rmse(predicted, actual) -> float:
    """Root mean squared Euclidean distance between rows: ``sqrt(mean_i ||p_i - a_i||²)``.

    The paper's end-effector error (Sec. IV), in the unit of the inputs.
    """
    diff = np.asarray(predicted, dtype=float) - np.asarray(actual, dtype=float)
    return float(np.sqrt(np.mean(np.sum(diff**2, axis=1))))


@pytest.fixture(scope="session")
def two_link_fk():
    """``fk(q, l1=0.3, l2=0.25)``: closed-form (x, y) of the planar 2-link arm."""
    return _two_link_fk


@pytest.fixture(scope="session")
def three_dof_fk():
    """``fk(q, l1=0.3, l2=0.25)``: closed-form (x, y, z) of the paper's 3-DoF arm."""
    return _three_dof_fk


@pytest.fixture(scope="session")
def ee_rmse():
    """``rmse(predicted, actual)``: RMSE of the end-effector distance between paired rows."""
    return _ee_rmse
