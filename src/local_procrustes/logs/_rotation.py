"""Quaternions (``x, y, z, w``, scalar last, as ROS) and interpolation on a time axis."""

from __future__ import annotations

import numpy as np

__all__ = ["interp_linear", "quat_from_matrix", "quat_mul", "quat_rotate", "slerp"]


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` of (..., 4) arrays."""
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        axis=-1,
    )


def quat_conj(q: np.ndarray) -> np.ndarray:
    """Conjugate (the inverse of a unit quaternion)."""
    return q * np.array([-1.0, -1.0, -1.0, 1.0])


def quat_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors (..., 3) by unit quaternions (..., 4)."""
    u = q[..., :3]
    w = q[..., 3:4]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def quat_from_matrix(R: np.ndarray) -> np.ndarray:
    """Unit quaternions (N, 4) of rotation matrices (N, 3, 3), ``w >= 0``."""
    R = np.asarray(R, dtype=np.float64)
    n = R.shape[0]
    q = np.empty((n, 4))
    tr = np.trace(R, axis1=1, axis2=2)
    # Shepperd's method: divide by the largest of the four candidate components.
    cands = np.stack([tr, R[:, 0, 0], R[:, 1, 1], R[:, 2, 2]], axis=1)
    k = np.argmax(cands, axis=1)
    for case in range(4):
        s = k == case
        if not s.any():
            continue
        r = R[s]
        if case == 0:
            d = 2.0 * np.sqrt(1.0 + tr[s])
            q[s] = np.stack(
                [
                    (r[:, 2, 1] - r[:, 1, 2]) / d,
                    (r[:, 0, 2] - r[:, 2, 0]) / d,
                    (r[:, 1, 0] - r[:, 0, 1]) / d,
                    d / 4.0,
                ],
                axis=1,
            )
        else:
            i = case - 1
            j, m = (i + 1) % 3, (i + 2) % 3
            d = 2.0 * np.sqrt(1.0 + r[:, i, i] - r[:, j, j] - r[:, m, m])
            out = np.empty((int(s.sum()), 4))
            out[:, i] = d / 4.0
            out[:, j] = (r[:, j, i] + r[:, i, j]) / d
            out[:, m] = (r[:, m, i] + r[:, i, m]) / d
            out[:, 3] = (r[:, m, j] - r[:, j, m]) / d
            q[s] = out
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q[q[:, 3] < 0] *= -1.0
    return q


def _bracket(t_known: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Left index, fraction and an inside mask for each query time (no extrapolation)."""
    n = len(t_known)
    inside = (t >= t_known[0]) & (t <= t_known[-1]) if n else np.zeros(len(t), dtype=bool)
    i = np.clip(np.searchsorted(t_known, t, side="right") - 1, 0, max(n - 2, 0))
    if n < 2:
        return i, np.zeros(len(t)), inside
    dt = t_known[i + 1] - t_known[i]
    f = np.clip((t - t_known[i]) / np.where(dt > 0, dt, 1.0), 0.0, 1.0)
    return i, f, inside


def interp_linear(t_known: np.ndarray, values: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Linear interpolation of (n, k) values at times `t`; NaN outside ``t_known``'s span."""
    i, f, inside = _bracket(t_known, t)
    if len(t_known) < 2:
        out = (
            np.repeat(values[:1], len(t), axis=0)
            if len(t_known)
            else np.full((len(t), *values.shape[1:]), np.nan)
        )
    else:
        f = f[:, None]
        out = values[i] * (1.0 - f) + values[i + 1] * f
        # Exact at the known stamps (no rounding of a*(1-0) + b*0).
        out = np.where(f == 1.0, values[i + 1], out)
    out[~inside] = np.nan
    return out


def slerp(t_known: np.ndarray, quats: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Spherical linear interpolation of unit quaternions (n, 4); NaN outside the span."""
    i, f, inside = _bracket(t_known, t)
    if len(t_known) < 2:
        out = np.repeat(quats[:1], len(t), axis=0) if len(t_known) else np.full((len(t), 4), np.nan)
        out[~inside] = np.nan
        return out
    a = quats[i]
    b = quats[i + 1].copy()
    dot = np.einsum("ij,ij->i", a, b)
    b[dot < 0] *= -1.0  # the shorter way round
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    small = theta < 1e-8
    sin = np.where(small, 1.0, np.sin(theta))
    wa = np.where(small, 1.0 - f, np.sin((1.0 - f) * theta) / sin)
    wb = np.where(small, f, np.sin(f * theta) / sin)
    out = wa[:, None] * a + wb[:, None] * b
    out /= np.linalg.norm(out, axis=1, keepdims=True)
    out = np.where((f == 1.0)[:, None], quats[i + 1], out)
    out = np.where((f == 0.0)[:, None], a, out)
    out[~inside] = np.nan
    return out
