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
from numba import njit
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
    signal = Z @ Z.T
    K = np.empty_like(signal)
    _kernel_matrices(signal, K, amplitude, noise + jitter + relative_jitter * amplitude)
    # K's lower triangle in C order is the upper one of its Fortran-ordered transpose:
    # LAPACK then factors and inverts in place, without copying n x n arrays.
    U, info = lapack.dpotrf(K.T, lower=0, overwrite_a=1)
    if info != 0:
        return _FAILED, np.zeros_like(theta)
    alpha = lapack.dpotrs(U, Y, lower=0)[0]
    value = 0.5 * float(np.sum(Y * alpha)) + m * float(np.log(np.diag(U)).sum())
    if constant:
        value += 0.5 * n * m * _LOG_2PI
    inv = lapack.dpotri(U, lower=0, overwrite_c=1)[0].T  # K⁻¹ in the lower triangle
    a2 = alpha.reshape(n, -1)
    # The value's gradient is ½ tr(W ∂K/∂θ) with W = m K⁻¹ - ααᵀ; M = W ∘ signal.
    M, row_sums, trace = _gradient_weights(inv, a2 @ a2.T if m > 1 else a2[:, 0], signal, m)
    grad = np.empty(d + 2)
    grad[0] = 0.5 * float(row_sums.sum()) + 0.5 * relative_jitter * amplitude * trace
    # ½ Σ_ij M_ij (x_id - x_jd)² / l_d² = (x_dᵀ diag(M 1) x_d - x_dᵀ M x_d) / l_d² (M symmetric)
    grad[1 : 1 + d] = np.einsum("id,id->d", X, X * row_sums[:, None] - M @ X) * inv_sq
    grad[-1] = 0.5 * noise * trace
    return value, grad


# The two kernels below fuse what were ten full passes of NumPy over n x n arrays into two:
# at the few hundred rows these GPs optimise on, those passes took as long as the O(n³)
# LAPACK calls (n = 200: 2.8 -> 1.55 ms an evaluation, of which LAPACK is now 0.6 ms).
@njit(cache=True)
def _kernel_matrices(gram: np.ndarray, K: np.ndarray, amplitude: float, diagonal: float) -> None:
    """Overwrite the Gram matrix ``Z Zᵀ`` with the signal kernel and fill `K` for Cholesky.

    `K` gets the kernel's lower triangle with `diagonal` added on the diagonal (all that
    the factorisation reads); its upper triangle is left as it was.
    """
    n = gram.shape[0]
    norms = np.empty(n)
    for i in range(n):
        norms[i] = gram[i, i]
    for i in range(n):
        gram[i, i] = amplitude
        K[i, i] = amplitude + diagonal
        for j in range(i):
            # Clipped at 0: the expanded square can round below it for near rows.
            sq = max(norms[i] + norms[j] - 2.0 * gram[i, j], 0.0)
            v = amplitude * math.exp(-0.5 * sq)
            gram[i, j] = v
            gram[j, i] = v
            K[i, j] = v


@njit(cache=True)
def _gradient_weights(inv: np.ndarray, outer: np.ndarray, signal: np.ndarray, m: int):
    """``M = (m K⁻¹ - ααᵀ) ∘ signal`` (full, symmetric), its row sums and ``tr W``.

    `inv` holds K⁻¹ in its lower triangle (LAPACK's ``potri``) and is overwritten with M;
    `outer` is ααᵀ (n x n), or α itself (n,) for one target column.
    """
    n = inv.shape[0]
    single = outer.ndim == 1
    row_sums = np.zeros(n)
    trace = 0.0
    for i in range(n):
        for j in range(i + 1):
            a = outer[i] * outer[j] if single else outer[i, j]
            w = m * inv[i, j] - a
            if i == j:
                trace += w
                v = w * signal[i, i]
                inv[i, i] = v
                row_sums[i] += v
            else:
                v = w * signal[i, j]
                inv[i, j] = v
                inv[j, i] = v
                row_sums[i] += v
                row_sums[j] += v
    return inv, row_sums, trace
