"""Goal babbling's sample weights (Rolf, Steil & Gienger, IEEE TAMD 2010, Sec. IV-C).

A babbling step moves the end effector by ``dx`` while the goal moved by ``dx*`` and the
joints by ``dq``. The direction weight favours moves towards the goal's motion, the
efficiency weight moves that achieve much in the task space for little joint motion (it
resolves redundancy towards efficient, consistent postures).
"""

from __future__ import annotations

import numpy as np

__all__ = ["direction_weight", "efficiency_weight"]


def _rows(a, name: str) -> np.ndarray:
    arr = np.asarray(a, dtype=np.float64)
    if arr.ndim not in (1, 2) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be a finite 1-D or 2-D array; got shape {arr.shape}.")
    return np.atleast_2d(arr)


def direction_weight(dx, dx_star) -> np.ndarray | float:
    """``0.5 (1 + cos angle(dx, dx*))``: 1 along the goal's motion, 0 against it.

    Parameters
    ----------
    dx : array-like of shape (n, d) or (d,)
        Observed task-space motions.
    dx_star : array-like of the same shape
        The goals' motions.

    Returns
    -------
    ndarray of shape (n,), or float for 1-D inputs
        0 where either motion is zero (no direction to compare).
    """
    a, b = _rows(dx, "dx"), _rows(dx_star, "dx_star")
    if a.shape != b.shape:
        raise ValueError(f"dx and dx_star must have the same shape; got {a.shape} and {b.shape}.")
    na, nb = np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1)
    ok = (na > 0) & (nb > 0)
    cos = np.zeros(a.shape[0])
    cos[ok] = np.einsum("ij,ij->i", a[ok], b[ok]) / (na[ok] * nb[ok])
    w = np.where(ok, 0.5 * (1.0 + np.clip(cos, -1.0, 1.0)), 0.0)
    return float(w[0]) if np.ndim(dx) == 1 else w


def efficiency_weight(dx, dq) -> np.ndarray | float:
    """``|dx| / |dq|``: task-space motion per joint motion (0 where the joints did not move).

    Parameters
    ----------
    dx : array-like of shape (n, d) or (d,)
    dq : array-like of shape (n, n_joints) or (n_joints,)

    Returns
    -------
    ndarray of shape (n,), or float for 1-D inputs
    """
    a, b = _rows(dx, "dx"), _rows(dq, "dq")
    if a.shape[0] != b.shape[0]:
        raise ValueError(f"dx and dq must have as many rows; got {a.shape[0]} and {b.shape[0]}.")
    na, nb = np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1)
    w = np.divide(na, nb, out=np.zeros_like(na), where=nb > 0)
    return float(w[0]) if np.ndim(dx) == 1 else w
