"""Physical consistency of a rigid body's ten inertial parameters, and its log-Cholesky chart.

A body's parameters (Pinocchio's order ``[m, m c_x, m c_y, m c_z, I_xx, I_xy,
I_yy, I_xz, I_yz, I_zz]``, the inertia about the frame's origin) are physically
consistent when its pseudo-inertia (Wensing, Kim & Slotine 2017)

    J = [[½ tr(I) 1 - I, h], [hᵀ, m]]      (h = m c)

is positive definite: positive mass, positive-definite inertia, the triangle
inequalities. Every ``J = U Uᵀ`` with ``U`` upper triangular of positive
diagonal is, and the log-Cholesky parameters ``theta`` of ``U`` (Rucker &
Wensing 2022) chart the whole consistent set without constraints: the
identification (:mod:`local_procrustes.models.identified`) refines in them.
No maintained Python package offers this chart on Pinocchio's parameter order
(Pinocchio has the pseudo-inertia, not the chart or its derivative), so it is
written here.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "N_BODY",
    "is_consistent",
    "params_of_theta",
    "project",
    "pseudo_inertia",
    "theta_of_pseudo",
]

N_BODY = 10
"""Inertial parameters of one body."""
_EIG_FLOOR = 1e-6
"""Smallest eigenvalue of a projected pseudo-inertia, relative to its largest."""


def pseudo_inertia(params: np.ndarray) -> np.ndarray:
    """The 4x4 pseudo-inertias ``[[Σ, h], [hᵀ, m]]`` of bodies' parameters, shape (n, 4, 4).

    ``Σ = ½ tr(I) 1 - I`` (the second moment of the mass distribution) for
    ``I`` the rotational inertia about the frame's origin.
    """
    P = np.asarray(params, dtype=np.float64).reshape(-1, N_BODY)
    m, h = P[:, 0], P[:, 1:4]
    ixx, ixy, iyy, ixz, iyz, izz = P[:, 4:].T
    inertia = np.stack(
        [
            np.stack([ixx, ixy, ixz], -1),
            np.stack([ixy, iyy, iyz], -1),
            np.stack([ixz, iyz, izz], -1),
        ],
        -2,
    )
    trace = ixx + iyy + izz
    J = np.zeros((len(P), 4, 4))
    J[:, :3, :3] = 0.5 * trace[:, None, None] * np.eye(3) - inertia
    J[:, :3, 3] = J[:, 3, :3] = h
    J[:, 3, 3] = m
    return J


def _params_of_pseudo(J: np.ndarray) -> np.ndarray:
    """Inverse of :func:`pseudo_inertia` (the map is linear): shape (n, 10)."""
    sigma = J[..., :3, :3]
    inertia = np.trace(sigma, axis1=-2, axis2=-1)[..., None, None] * np.eye(3) - sigma
    return np.stack(
        [
            J[..., 3, 3],
            J[..., 0, 3],
            J[..., 1, 3],
            J[..., 2, 3],
            inertia[..., 0, 0],
            inertia[..., 0, 1],
            inertia[..., 1, 1],
            inertia[..., 0, 2],
            inertia[..., 1, 2],
            inertia[..., 2, 2],
        ],
        -1,
    )


def is_consistent(params: np.ndarray, *, rtol: float = 0.0) -> np.ndarray:
    """Per body: whether its pseudo-inertia is positive definite (eigenvalues > rtol · largest)."""
    eig = np.linalg.eigvalsh(pseudo_inertia(params))
    return eig[:, 0] > rtol * np.abs(eig).max(axis=1)


# -- log-Cholesky parametrisation (Rucker & Wensing 2022) -------------------------------------
# theta = [alpha, d1, d2, d3, s12, s23, s13, t1, t2, t3];
# U = e^alpha [[e^d1, s12, s13, t1], [0, e^d2, s23, t2], [0, 0, e^d3, t3], [0, 0, 0, 1]].
_OFF = ((0, 1), (1, 2), (0, 2), (0, 3), (1, 3), (2, 3))


def _u_of_theta(theta: np.ndarray) -> np.ndarray:
    T = theta.reshape(-1, N_BODY)
    U = np.zeros((len(T), 4, 4))
    # Clipped exponents: e^±40 is far outside any arm's masses and lengths, and a trial step
    # of the optimiser must not overflow.
    for i in range(3):
        U[:, i, i] = np.exp(np.clip(T[:, 1 + i], -40.0, 40.0))
    U[:, 3, 3] = 1.0
    for k, (i, j) in enumerate(_OFF):
        U[:, i, j] = T[:, 4 + k]
    return U * np.exp(np.clip(T[:, :1], -40.0, 40.0))[:, :, None]


def theta_of_pseudo(J: np.ndarray) -> np.ndarray:
    """``theta`` with ``U(theta) U(theta)ᵀ = J`` for positive-definite `J`, shape (n, 10)."""
    flip = np.eye(4)[::-1]
    out = np.empty((len(J), N_BODY))
    for b, Jb in enumerate(J):
        # An upper Cholesky factor (J = U Uᵀ) is the flipped lower factor of the flipped J.
        U = flip @ np.linalg.cholesky(flip @ Jb @ flip) @ flip
        scale = U[3, 3]
        V = U / scale
        out[b, 0] = math.log(scale)
        out[b, 1:4] = np.log(np.diag(V)[:3])
        out[b, 4:] = [V[i, j] for i, j in _OFF]
    return out


def params_of_theta(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bodies' parameters (n, 10) and their Jacobian in theta (n, 10, 10)."""
    U = _u_of_theta(theta)
    T = theta.reshape(-1, N_BODY)
    n = len(T)
    dU = np.zeros((n, N_BODY, 4, 4))
    dU[:, 0] = U
    scale = np.exp(np.clip(T[:, 0], -40.0, 40.0))
    for i in range(3):
        dU[:, 1 + i, i, i] = U[:, i, i]
    for k, (i, j) in enumerate(_OFF):
        dU[:, 4 + k, i, j] = scale
    J = U @ np.swapaxes(U, -1, -2)
    Ut = np.swapaxes(U, -1, -2)[:, None]
    dJ = dU @ Ut + np.swapaxes(dU @ Ut, -1, -2)
    return _params_of_pseudo(J), np.swapaxes(_params_of_pseudo(dJ), -1, -2)


def project(params: np.ndarray) -> np.ndarray:
    """The nearest consistent parameters body by body: pseudo-inertia eigenvalues floored."""
    J = pseudo_inertia(params)
    w, V = np.linalg.eigh(J)
    floor = _EIG_FLOOR * np.maximum(np.abs(w).max(axis=1, keepdims=True), 1e-12)
    w = np.maximum(w, floor)
    return _params_of_pseudo((V * w[:, None, :]) @ np.swapaxes(V, -1, -2)).reshape(-1)
