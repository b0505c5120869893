"""Linear algebra shared by the mappings: whitening, moments, PCA from moments, Procrustes.

* :func:`whitening_from_cov` and :func:`whiten` — centring and whitening
  (eqs. 1–2 of Makondo et al. 2015), from a covariance or from rows;
* :func:`fit_procrustes` and :func:`procrustes_from_moments` — the one
  Procrustes solver (eqs. 3–5, with eq. 5's factor order corrected), entered
  from row-paired data or from the means and covariances of joint rows
  ``[s, t]``; both end in :func:`_solve`;
* :func:`group_moments` and :func:`merge_moments` — masses, means and scatters
  of weighted groups of rows, and Chan et al.'s pairwise merge of them;
* :func:`pca_from_moments` — scikit-learn's full-SVD PCA computed from the
  mean and scatter of the rows.

Every function accepts stacks (leading axes) where it says so.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy import linalg

# Whitened directions whose variance falls below this share of the largest
# one carry only rounding noise (they are floored directions of rank-deficient
# data); the least-squares solve ignores them instead of amplifying noise.
PINV_RTOL = 1e-6


class WhiteningResult(NamedTuple):
    """Mean, whitening matrix B (eqs. 1–2) and its inverse for one side (stackable)."""

    mean: np.ndarray
    whitening: np.ndarray
    dewhitening: np.ndarray


class ProcrustesResult(NamedTuple):
    """All parameters of one fitted Procrustes map (or of a stack of them)."""

    source: WhiteningResult
    target: WhiteningResult
    A: np.ndarray
    coef: np.ndarray
    intercept: np.ndarray


# ---------------------------------------------------------------------------
# Whitening and the Procrustes solver
# ---------------------------------------------------------------------------
def _eigh(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigendecomposition of a symmetric matrix (SciPy) or of a stack of them (NumPy).

    The two LAPACK drivers (``syevr``, ``syevd``) differ in rounding and in
    the signs of eigenvectors. Rows have always been whitened with SciPy and
    moments (stacked) with NumPy; keeping each keeps every fitted number
    bit-identical to earlier versions. That matters: ``partial_fit`` compares
    cluster errors computed from moments, which carry ~1e-11 relative rounding,
    with each other (see ``local._incremental``), so another driver changes
    which clusters a stream ends with.
    """
    return linalg.eigh(a) if a.ndim == 2 else np.linalg.eigh(a)


def pinvh(a: np.ndarray, rtol: float = PINV_RTOL) -> np.ndarray:
    """``scipy.linalg.pinvh(a, rtol=rtol)`` of a symmetric matrix or of a stack of them."""
    if a.ndim == 2:
        return linalg.pinvh(a, rtol=rtol)
    a = 0.5 * (a + np.swapaxes(a, -1, -2))
    eigvals, eigvecs = _eigh(a)
    cut = rtol * np.abs(eigvals).max(axis=-1, keepdims=True)
    keep = np.abs(eigvals) > cut
    inv = np.where(keep, 1.0 / np.where(keep, eigvals, 1.0), 0.0)
    return (eigvecs * inv[..., None, :]) @ np.swapaxes(eigvecs, -1, -2)


def whitening_from_cov(cov: np.ndarray, reg: float) -> tuple[np.ndarray, np.ndarray]:
    """``B = Λ^{-1/2} Uᵀ`` and ``B⁻¹ = U Λ^{1/2}`` from ``Σ = U Λ Uᵀ`` (stacked over leading axes).

    Eigenvalues are floored at ``reg`` times the largest one (and at ``reg``
    itself when the data are constant), so that rank-deficient data (a
    constant joint, collinear points, a cluster of few points) still give a
    finite, invertible B.
    """
    eigvals, eigvecs = _eigh(cov)
    top = eigvals.max(axis=-1, keepdims=True)
    floor = np.where(top > 0, reg * top, reg)
    root = np.sqrt(np.maximum(eigvals, floor))
    return np.swapaxes(eigvecs, -1, -2) / root[..., :, None], eigvecs * root[..., None, :]


def whiten(X: np.ndarray, reg: float) -> WhiteningResult:
    """Centre and whiten the rows `X` (eqs. 1–2) from the eigendecomposition of their covariance."""
    mean = X.mean(axis=0)
    centred = X - mean
    B, B_inv = whitening_from_cov(centred.T @ centred / X.shape[0], reg)
    return WhiteningResult(mean, B, B_inv)


def _solve(
    src: WhiteningResult, tgt: WhiteningResult, sigma_ss: np.ndarray, sigma_ts: np.ndarray
) -> ProcrustesResult:
    """The map between whitened sides and its composition (eqs. 3–5), stacked or not.

    ``A = Σts Σss⁻¹`` is the least-squares solution of ``t = A s`` (eq. 5
    prints the factors in the other order, the same matrix only when
    ``Σss = I``; at full rank it is, up to rounding). The composed map is
    ``predict(z) = coef @ z + intercept = B_t⁻¹ A B_s (z − ω_s) + ω_t``.
    """
    A = sigma_ts @ pinvh(sigma_ss)
    coef = tgt.dewhitening @ A @ src.whitening
    if coef.ndim == 2:
        intercept = tgt.mean - coef @ src.mean
    else:
        intercept = tgt.mean - np.einsum("...ij,...j->...i", coef, src.mean)
    return ProcrustesResult(src, tgt, A, coef, intercept)


def fit_procrustes(X_source: np.ndarray, X_target: np.ndarray, reg: float) -> ProcrustesResult:
    """Fit one Procrustes map on validated, row-paired float arrays.

    The whitened second moments come from the whitened rows themselves, as the
    paper computes them (Sec. II-A).
    """
    src = whiten(X_source, reg)
    tgt = whiten(X_target, reg)
    S = (X_source - src.mean) @ src.whitening.T
    T = (X_target - tgt.mean) @ tgt.whitening.T
    n = X_source.shape[0]
    return _solve(src, tgt, S.T @ S / n, T.T @ S / n)


def procrustes_from_moments(
    mean: np.ndarray, cov: np.ndarray, n_source: int, reg: float
) -> ProcrustesResult:
    """Procrustes maps (eqs. 1–5) from means and covariances of joint rows ``[s, t]``.

    Vectorised over leading axes (``mean`` (..., D), ``cov`` (..., D, D)). The
    same map as :func:`fit_procrustes` on the rows, up to rounding: the whitened
    covariances are ``Σss = B_s C_ss B_sᵀ`` and ``Σts = B_t C_ts B_sᵀ``.
    """
    c_ss = cov[..., :n_source, :n_source]
    c_ts = cov[..., n_source:, :n_source]
    b_s, b_s_inv = whitening_from_cov(c_ss, reg)
    b_t, b_t_inv = whitening_from_cov(cov[..., n_source:, n_source:], reg)
    src = WhiteningResult(mean[..., :n_source], b_s, b_s_inv)
    tgt = WhiteningResult(mean[..., n_source:], b_t, b_t_inv)
    b_s_T = np.swapaxes(b_s, -1, -2)
    return _solve(src, tgt, b_s @ c_ss @ b_s_T, b_t @ c_ts @ b_s_T)


# ---------------------------------------------------------------------------
# Moments
# ---------------------------------------------------------------------------
def group_moments(U: np.ndarray, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Masses, means and scatters of the rows of `U` under K weight columns.

    Parameters
    ----------
    U : ndarray of shape (n, D)
    weights : ndarray of shape (n, K)
        Hard (0/1) or soft (responsibility) memberships.

    Returns
    -------
    mass : ndarray of shape (K,)
    mean : ndarray of shape (K, D)
        Zero for an empty group.
    scatter : ndarray of shape (K, D, D)
        ``Σ_n w_nk (u_n − mean_k)(u_n − mean_k)ᵀ``.
    """
    mass = weights.sum(axis=0)
    safe = np.where(mass > 0, mass, 1.0)
    mean = (weights.T @ U) / safe[:, None]
    # Rows relative to the batch centre keep the expanded form accurate.
    c = U.mean(axis=0)
    Y = U - c
    m = mean - c
    D = U.shape[1]
    second = (weights.T @ (Y[:, :, None] * Y[:, None, :]).reshape(-1, D * D)).reshape(-1, D, D)
    scatter = second - mass[:, None, None] * m[:, :, None] * m[:, None, :]
    return mass, mean, 0.5 * (scatter + np.swapaxes(scatter, 1, 2))


def hard_weights(labels: np.ndarray, K: int) -> np.ndarray:
    """One-hot (n, K) memberships of the labels ``0 .. K-1``."""
    hard = np.zeros((labels.size, K))
    hard[np.arange(labels.size), labels] = 1.0
    return hard


def merge_moments(n_a, mean_a, scatter_a, n_b, mean_b, scatter_b):
    """Chan et al.'s pairwise merge of (mass, mean, scatter), vectorised over groups.

    Exact in any order: merging batch by batch gives the moments of all rows.
    """
    n_a = np.asarray(n_a, dtype=float)
    n_b = np.asarray(n_b, dtype=float)
    n = n_a + n_b
    safe = np.where(n > 0, n, 1.0)
    delta = mean_b - mean_a
    share = (n_b / safe)[..., None]
    mean = mean_a + delta * share
    cross = (n_a * n_b / safe)[..., None, None]
    scatter = scatter_a + scatter_b + cross * delta[..., :, None] * delta[..., None, :]
    return n, mean, scatter


# ---------------------------------------------------------------------------
# PCA from moments
# ---------------------------------------------------------------------------
class MomentPCA(NamedTuple):
    """The fitted attributes of ``sklearn.decomposition.PCA(svd_solver='full')``."""

    mean: np.ndarray
    components: np.ndarray
    explained_variance: np.ndarray
    explained_variance_ratio: np.ndarray
    singular_values: np.ndarray
    noise_variance: float
    n_samples: int


def pca_from_moments(
    mean: np.ndarray, scatter: np.ndarray, n_samples: int, n_components: int
) -> MomentPCA:
    """PCA of rows with the given mean and scatter (sum of outer products about the mean).

    The eigenvectors of the scatter are the right singular vectors of the
    centred rows, with scikit-learn's sign convention (``svd_flip``: the
    largest ``|entry|`` of each component is positive) and its variances
    (``/ (n − 1)``), so the result matches ``PCA(svd_solver='full')`` on the
    rows up to rounding.
    """
    eigvals, eigvecs = _eigh(0.5 * (scatter + scatter.T))
    order = np.argsort(eigvals)[::-1]
    eigvals = np.maximum(eigvals[order], 0.0)
    vecs = eigvecs[:, order].T
    signs = np.sign(vecs[np.arange(vecs.shape[0]), np.abs(vecs).argmax(axis=1)])
    vecs *= np.where(signs == 0, 1.0, signs)[:, None]
    d = n_components
    var = eigvals / max(n_samples - 1, 1)
    total = var.sum()
    return MomentPCA(
        mean=mean.copy(),
        components=vecs[:d],
        explained_variance=var[:d],
        explained_variance_ratio=var[:d] / total if total > 0 else np.zeros(d),
        singular_values=np.sqrt(eigvals[:d]),
        noise_variance=float(var[d:].mean()) if var.size > d else 0.0,
        n_samples=int(n_samples),
    )
