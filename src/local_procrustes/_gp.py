"""The marginal likelihood of a Gaussian process with an ARD squared-exponential kernel.

One function, used by every GP of the package whose hyperparameters are
fitted here (the GP correction of :mod:`local_procrustes.mappings.gp` and the
inverse-dynamics GPs of :mod:`local_procrustes.models.dynamics`): the kernel

    k(x, x') = a · exp(-½ Σ_d (x_d - x'_d)² / l_d²) + (σ² + j_abs + j_rel · a) δ(x, x')

with ``θ = log [a, l_1..l_d, σ²]`` (scikit-learn's order for ``ConstantKernel *
RBF + WhiteKernel``). Written by hand rather than through scikit-learn's
``GaussianProcessRegressor.log_marginal_likelihood`` because its gradient builds
an (n, n, d) tensor and clones the kernel on every call: at the few hundred
rows and 6-24 inputs used here that made it 5-10x slower (80 % of a dynamics
run). The gradient of the length scales is two matrix products for all d at once.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import lapack

__all__ = ["ard_negative_log_likelihood"]

_LOG_2PI = math.log(2.0 * math.pi)
_FAILED = 1e300
"""Objective where the Cholesky factorisation fails: finite (unlike scikit-learn's -inf
likelihood), so that L-BFGS-B's interpolating line search stays finite and backs off."""


def ard_negative_log_likelihood(
    theta: np.ndarray,
    X: np.ndarray,
    Y: np.ndarray,
    *,
    jitter: float = 0.0,
    relative_jitter: float = 0.0,
    constant: bool = False,
) -> tuple[float, np.ndarray]:
    """``-log p(Y | X, θ)`` and its gradient in ``θ`` (GPML eqs. 2.30 and 5.9).

    Parameters
    ----------
    theta : ndarray of shape (d + 2,)
        ``log [a, l_1..l_d, σ²]``.
    X : ndarray of shape (n, d)
    Y : ndarray of shape (n,) or (n, m)
        The m columns share the kernel; their log-likelihoods add.
    jitter, relative_jitter : float
        Added to the diagonal: ``jitter + relative_jitter · a`` (scikit-learn's
        ``alpha`` is an absolute jitter).
    constant : bool
        Include ``½ n m log 2π``. It moves no optimum, but L-BFGS-B's stopping
        test is relative to the objective's size, so callers that reproduce
        another optimiser's path must match its convention.

    Returns
    -------
    value : float
    gradient : ndarray of shape (d + 2,)
    """
    n, d = X.shape
    m = 1 if Y.ndim == 1 else Y.shape[1]
    amplitude, inv_sq = math.exp(theta[0]), np.exp(-2.0 * theta[1 : 1 + d])
    noise = math.exp(theta[-1])
    Z = X * np.sqrt(inv_sq)
    norms = np.einsum("ij,ij->i", Z, Z)
    sq_dist = norms[:, None] + norms[None, :] - 2.0 * (Z @ Z.T)
    np.maximum(sq_dist, 0.0, out=sq_dist)
    sq_dist[np.diag_indices(n)] = 0.0
    signal = amplitude * np.exp(-0.5 * sq_dist)
    K = signal.copy()
    K[np.diag_indices(n)] += noise + jitter + relative_jitter * amplitude
    L, info = lapack.dpotrf(K, lower=1)
    if info != 0:
        return _FAILED, np.zeros_like(theta)
    alpha = lapack.dpotrs(L, Y, lower=1)[0]
    value = 0.5 * float(np.sum(Y * alpha)) + m * float(np.log(np.diag(L)).sum())
    if constant:
        value += 0.5 * n * m * _LOG_2PI
    inv = lapack.dpotri(L, lower=1)[0]
    inv = np.tril(inv) + np.tril(inv, -1).T
    a2 = alpha.reshape(n, -1)
    W = m * inv - a2 @ a2.T  # the value's gradient is ½ tr(W ∂K/∂θ)
    M = W * signal
    trace = float(np.trace(W))
    grad = np.empty(d + 2)
    grad[0] = 0.5 * float(M.sum()) + 0.5 * relative_jitter * amplitude * trace
    # ½ Σ_ij M_ij (x_id - x_jd)² / l_d² = (x_dᵀ diag(M 1) x_d - x_dᵀ M x_d) / l_d² (M symmetric)
    grad[1 : 1 + d] = np.einsum("id,id->d", X, X * M.sum(axis=1)[:, None] - M @ X) * inv_sq
    grad[-1] = 0.5 * noise * trace
    return value, grad
