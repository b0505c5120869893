"""The source mixture of LPA (eqs. 6–7, 9): densities and a vectorised Gaussian mixture.

The log-densities of all K components are one quadratic form: a single
matrix product of the rows' quadratic features with a (q, K) coefficient
matrix (``q = d(d+1)/2 + d + 1``), in EM and at prediction alike.
:class:`VectorisedGaussianMixture` keeps scikit-learn's `GaussianMixture` EM
loop, initialisation, convergence test and fitted attributes, and replaces
its E and M steps by such products, because the stock steps loop over the
components in Python, which dominates the fit at K ~ 350 (about 20 s on the
3-DoF arm). Within EM the E step runs over row blocks (:func:`e_step`): each
block's product is normalised and reduced to the sums of the M step while it
is in cache, and ``_e_step`` hands those sums, not the (n, K)
log-responsibilities, to ``_m_step``: the numbers of the dense steps for the
same log-densities (:func:`._kernels.responsibility_moments`), up to the
rounding of a block's product against the whole one's (BLAS may sum a
block's q terms in another order; bit-identical on the bench set-ups).

This module is the only code of the package that touches scikit-learn's
private `GaussianMixture` methods (``_estimate_weighted_log_prob``,
``_estimate_log_prob``, ``_estimate_log_prob_resp``, ``_e_step``, ``_m_step``). Their
signatures are not part of scikit-learn's public API and change between
minor releases (1.6 added the ``xp`` argument), so ``pyproject.toml`` bounds
scikit-learn to the minor versions on which ``tests/local/test_mixture.py``
has checked that this mixture fits exactly what the stock one fits. Widen the
bound only after that test passes on the new version.
"""

from __future__ import annotations

import copy
import math
from typing import NamedTuple

import numpy as np
from scipy import sparse
from sklearn.mixture import GaussianMixture

from ._kernels import (
    log_normaliser,
    normalise_log_rows,
    responsibility_moments,
    sparse_exp,
)
from ._kernels import quadratic_features as _quadratic_features

# Working memory of one prediction block (bytes): the block's rows times the
# per-row scratch of all K components. A million queries with K ~ 350 thus
# run in blocks of ~1000 rows and never hold more than this plus the output.
BLOCK_BYTES = 32 * 2**20

# Bytes of one E-step block's (rows, K) log-densities: small enough to stay in
# the L2 cache (2 MB a core here) between the product that writes them and the
# kernel that reads them (560 rows at K = 351). Measured on the 3-DoF fit
# (N = 10 000, same process): 0.93 s with 512-row blocks, 1.05 s with the whole
# (n, K) product at once.
E_STEP_BLOCK_BYTES = 3 * 2**19

SUPPORT_GRID = np.linspace(0.0, 1.0, 101)
"""Levels at which the training points' own log-likelihoods are kept (``support_quantiles_``)."""

GMM_ARRAYS = ("weights_", "means_", "covariances_", "precisions_", "precisions_cholesky_")
"""The fitted arrays of a mixture (what a model file stores)."""

_LOG_2PI = math.log(2.0 * math.pi)


class Mixture(NamedTuple):
    """Gaussian mixture parameters in scikit-learn's conventions (full covariances)."""

    weights: np.ndarray  # (K,)
    means: np.ndarray  # (K, d)
    covariances: np.ndarray  # (K, d, d)
    precisions_cholesky: np.ndarray  # (K, d, d), upper triangular, Σ⁻¹ = U Uᵀ


def blocks(n_rows: int, floats_per_row: int):
    """Row ranges whose scratch of `floats_per_row` float64 a row fits the block budget."""
    size = max(1, BLOCK_BYTES // (8 * max(1, floats_per_row)))
    for start in range(0, n_rows, size):
        yield start, min(start + size, n_rows)


# ---------------------------------------------------------------------------
# Moments of the components and their precisions
# ---------------------------------------------------------------------------
def gaussian_parameters(
    Z: np.ndarray, resp, reg_covar: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Soft counts, means and regularised covariances of all components at once.

    The same quantities as scikit-learn's M step for full covariances, with
    the K per-component loops replaced by two products ``respᵀ Y`` and
    ``respᵀ (y yᵀ)`` on rows taken relative to their mean.

    Returns
    -------
    nk : ndarray of shape (K,)
    means : ndarray of shape (K, d)
    covariances : ndarray of shape (K, d, d)
    """
    center = Z.mean(axis=0)
    Y = Z - center
    iu, ju = np.triu_indices(Z.shape[1])
    nk = np.asarray(resp.sum(axis=0)).ravel()
    return parameters_from_sums(center, nk, resp.T @ Y, resp.T @ (Y[:, iu] * Y[:, ju]), reg_covar)


def parameters_from_sums(
    center: np.ndarray, nk: np.ndarray, first: np.ndarray, second: np.ndarray, reg_covar: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`gaussian_parameters` from the sums ``Σ r``, ``Σ r y`` and ``Σ r y_iu y_ju``.

    `first` (K, d) and `second` (K, d(d+1)/2) are taken over the rows
    ``y = z − center``, the pairs in ``np.triu_indices(d)`` order.
    """
    d = center.size
    iu, ju = np.triu_indices(d)
    nk = nk + 10 * np.finfo(np.float64).eps
    means = first / nk[:, None]
    second = second / nk[:, None]
    covariances = np.empty((nk.size, d, d))
    covariances[:, iu, ju] = second
    covariances[:, ju, iu] = second
    covariances -= means[:, :, None] * means[:, None, :]
    covariances[:, np.arange(d), np.arange(d)] += reg_covar
    return nk, means + center, covariances


def precisions_cholesky(covariances: np.ndarray) -> np.ndarray:
    """Upper-triangular ``U_k`` with ``Σ_k⁻¹ = U_k U_kᵀ`` (as scikit-learn stores them)."""
    try:
        chol = np.linalg.cholesky(covariances)
    except np.linalg.LinAlgError as err:
        raise ValueError(
            "a mixture component has a singular covariance; increase reg_covar (too "
            "small for the scale of the data) or n_min"
        ) from err
    eye = np.broadcast_to(np.eye(covariances.shape[-1]), chol.shape)
    return np.swapaxes(np.linalg.solve(chol, eye), -1, -2)


def mixture_from_labels(Z: np.ndarray, labels: np.ndarray, K: int, reg_covar: float) -> Mixture:
    """Weights, means and (regularised) covariances of the hard clusters of `Z`."""
    n = Z.shape[0]
    resp = sparse.csr_array((np.ones(n), labels, np.arange(n + 1)), shape=(n, K))
    nk, means, covariances = gaussian_parameters(Z, resp, reg_covar)
    return Mixture(nk / nk.sum(), means, covariances, precisions_cholesky(covariances))


# ---------------------------------------------------------------------------
# Log-densities as one quadratic form
# ---------------------------------------------------------------------------
class Density(NamedTuple):
    """``log π_k + log N(z | μ_k, Σ_k)`` as a quadratic form: ``features(z − center) @ Q``."""

    center: np.ndarray  # (d,)
    Q: np.ndarray  # (d(d+1)/2 + d + 1, K)


def density(weights: np.ndarray, means: np.ndarray, prec_chol: np.ndarray) -> Density:
    """Coefficients of the weighted log-densities of all components (terms of eqs. 6–7).

    With ``y = z − c``, ``m = μ_k − c`` and ``Λ = U Uᵀ``:
    ``−½ (y − m)ᵀ Λ (y − m) = −½ yᵀΛy + (Λm)ᵀy − ½ mᵀΛm``. Taking ``c`` at the
    mixture's mean keeps the cancellation of the expanded form at rounding
    level (its error is ``~eps · (extent of the data / width of a component)²``).
    """
    K, d = means.shape
    center = weights @ means
    precisions = prec_chol @ np.swapaxes(prec_chol, 1, 2)
    m = means - center
    lam_m = np.einsum("kij,kj->ki", precisions, m)
    iu, ju = np.triu_indices(d)
    log_det = np.log(np.diagonal(prec_chol, axis1=1, axis2=2)).sum(axis=1)
    Q = np.empty((iu.size + d + 1, K))
    Q[: iu.size] = (np.where(iu == ju, -0.5, -1.0) * precisions[:, iu, ju]).T
    Q[iu.size : -1] = lam_m.T
    Q[-1] = np.log(weights) + log_det - 0.5 * d * _LOG_2PI - 0.5 * np.einsum("ki,ki->k", m, lam_m)
    return Density(center, Q)


def density_of(gmm: GaussianMixture) -> Density:
    """:func:`density` of a fitted mixture."""
    return density(gmm.weights_, gmm.means_, gmm.precisions_cholesky_)


def quadratic_features(Z: np.ndarray, center: np.ndarray) -> np.ndarray:
    """Rows ``[y_iu y_ju, y, 1]`` of ``y = z − center`` (the pairs ``np.triu_indices(d)``)."""
    iu, ju = np.triu_indices(Z.shape[1])
    Z = np.ascontiguousarray(Z, dtype=np.float64)
    return _quadratic_features(Z, np.asarray(center, dtype=np.float64), iu, ju)


def log_weighted_densities(Z: np.ndarray, dens: Density) -> np.ndarray:
    """``log π_k N(z | μ_k, Σ_k)`` for all rows and components, shape (n, K).

    One product of the rows' quadratic features with the coefficients of all
    K components: about ``K d²`` flops a row and no (n, K, d) scratch.
    """
    return quadratic_features(Z, dens.center) @ dens.Q


class EStep(NamedTuple):
    """What one E step hands to the M step: the row terms of eq. 6 and the sums of the M step.

    Stands in for the (n, K) log-responsibilities that scikit-learn's EM loop
    passes from ``_e_step`` to ``_m_step``; ``argmax`` is what its
    ``fit_predict`` takes of them.
    """

    log_norm: np.ndarray  # (n,) log-likelihood of every row (eq. 6)
    labels: np.ndarray  # (n,) argmax of every row's log-responsibilities
    center: np.ndarray  # (d,) the rows' mean, origin of the sums below
    nk: np.ndarray  # (K,) Σ_n r_nk
    first: np.ndarray  # (K, d) Σ_n r_nk y_n
    second: np.ndarray  # (K, d(d+1)/2) Σ_n r_nk y_n,iu y_n,ju

    def argmax(self, axis=None, out=None, keepdims=False):
        # np.argmax(step, axis=1) lands here (NumPy defers to an ``argmax`` method).
        if axis not in (1, -1) or out is not None or keepdims:
            raise ValueError("an EStep has only its rows' argmax (axis=1)")
        return self.labels


def e_step(Z: np.ndarray, dens: Density, block_rows: int | None = None) -> EStep:
    """The E step on `Z` and the sums of the M step, row block by row block.

    Each block's log-densities (:func:`log_weighted_densities`) are normalised
    and turned into the M step's sums while they are in cache
    (:func:`._kernels.responsibility_moments`); no (n, K) array is formed.
    """
    n, d = Z.shape
    K = dens.Q.shape[1]
    if block_rows is None:
        block_rows = max(1, E_STEP_BLOCK_BYTES // (8 * K))
    F = quadratic_features(Z, dens.center)
    center = Z.mean(axis=0)
    Y = Z - center
    iu, ju = np.triu_indices(d)
    log_norm = np.empty(n)
    labels = np.empty(n, dtype=np.intp)
    nk = np.zeros(K)
    first = np.zeros((K, d))
    second = np.zeros((K, iu.size))
    scratch = np.empty((min(n, block_rows), K))
    for start in range(0, n, block_rows):
        stop = min(start + block_rows, n)
        log_p = np.matmul(F[start:stop], dens.Q, out=scratch[: stop - start])
        responsibility_moments(
            log_p,
            Y[start:stop],
            iu,
            ju,
            log_norm[start:stop],
            labels[start:stop],
            nk,
            first,
            second,
        )
    return EStep(log_norm, labels, center, nk, first, second)


def mean_log_likelihood(Z: np.ndarray, mixture: Mixture) -> float:
    """Average log-likelihood of `Z` under `mixture` (eq. 6), evaluated in blocks."""
    dens = density(mixture.weights, mixture.means, mixture.precisions_cholesky)
    total = 0.0
    for start, stop in blocks(Z.shape[0], mixture.means.shape[0] * 2):
        total += float(log_normaliser(log_weighted_densities(Z[start:stop], dens)).sum())
    return total / Z.shape[0]


def hard_labels(gmm: GaussianMixture, Z: np.ndarray) -> np.ndarray:
    """Most responsible component of every row of `Z` (the clustering of Sec. III-A)."""
    dens = density_of(gmm)
    labels = np.empty(Z.shape[0], dtype=np.intp)
    for start, stop in blocks(Z.shape[0], 2 * gmm.weights_.size):
        labels[start:stop] = log_weighted_densities(Z[start:stop], dens).argmax(axis=1)
    return labels


def support_quantiles(gmm: GaussianMixture, Z: np.ndarray) -> np.ndarray:
    """Quantiles at :data:`SUPPORT_GRID` of the log-likelihoods (eq. 6) of the rows `Z`."""
    if Z.shape[0] == 0:
        return np.full(SUPPORT_GRID.size, -np.inf)
    return np.quantile(log_normaliser(log_weighted_densities(Z, density_of(gmm))), SUPPORT_GRID)


# ---------------------------------------------------------------------------
# The mixture estimator
# ---------------------------------------------------------------------------
class VectorisedGaussianMixture(GaussianMixture):
    """scikit-learn's `GaussianMixture` (full covariances) with vectorised E and M steps.

    The E step is :func:`log_weighted_densities`, the M step
    :func:`gaussian_parameters`; within EM both run fused, block by block
    (:func:`e_step`, :func:`parameters_from_sums`). Everything else (the
    loop, initialisation, convergence test, fitted attributes) is
    scikit-learn's.
    """

    def _estimate_weighted_log_prob(self, X, xp=None):
        return log_weighted_densities(X, density_of(self))

    def _estimate_log_prob(self, X, xp=None):
        return self._estimate_weighted_log_prob(X) - np.log(self.weights_)

    def _estimate_log_prob_resp(self, X, xp=None):
        log_p = self._estimate_weighted_log_prob(X)
        # log_p -= log_normaliser(log_p)[:, None], in one pass over the rows.
        log_norm = normalise_log_rows(log_p)
        return log_norm, log_p

    def _e_step(self, X, xp=None):
        # scikit-learn's loop passes this step's second value only to _m_step and
        # takes its argmax once at the end; the EStep carries the M step's sums
        # instead of the (n, K) log-responsibilities.
        step = e_step(X, density_of(self))
        return np.mean(step.log_norm), step

    def _m_step(self, X, log_resp, xp=None):
        if isinstance(log_resp, EStep):
            step = log_resp
            sums = (step.center, step.nk, step.first, step.second)
            nk, self.means_, self.covariances_ = parameters_from_sums(*sums, self.reg_covar)
        else:  # dense log-responsibilities (scikit-learn's own calls)
            resp = sparse.csr_array(sparse_exp(log_resp), shape=log_resp.shape)
            nk, self.means_, self.covariances_ = gaussian_parameters(X, resp, self.reg_covar)
        self.weights_ = nk / nk.sum()
        self.precisions_cholesky_ = precisions_cholesky(self.covariances_)


def _unfitted(K: int, tol: float, reg_covar: float, max_iter: int, **init):
    return VectorisedGaussianMixture(
        n_components=K,
        covariance_type="full",
        tol=tol,
        reg_covar=reg_covar,
        max_iter=max_iter,
        init_params="random_from_data",  # overridden by the *_init values when given
        **init,
    )


def fit_mixture(
    Z: np.ndarray, start: Mixture, *, tol: float, reg_covar: float, max_iter: int, random_state: int
) -> VectorisedGaussianMixture:
    """EM from the initial mixture `start` (``fitGMM``, Algorithm 1 step 4)."""
    prec = start.precisions_cholesky
    return _unfitted(
        start.weights.shape[0],
        tol,
        reg_covar,
        max_iter,
        weights_init=start.weights,
        means_init=start.means,
        precisions_init=prec @ np.swapaxes(prec, 1, 2),
        random_state=random_state,
    ).fit(Z)


def drop_small_components(
    gmm: VectorisedGaussianMixture, Z: np.ndarray, n_min: int
) -> tuple[VectorisedGaussianMixture, np.ndarray, int]:
    """Remove the components that hold fewer than `n_min` rows of `Z` (hard assignment).

    Returns the mixture (a copy with the weights renormalised when some went,
    `gmm` itself otherwise), the labels of `Z` under it and the number dropped.
    """
    labels = hard_labels(gmm, Z)
    K = gmm.weights_.size
    keep = np.flatnonzero(np.bincount(labels, minlength=K) >= n_min)
    if keep.size == K:
        return gmm, labels, 0
    out = copy.copy(gmm)
    weights = gmm.weights_[keep]
    out.weights_ = weights / weights.sum()
    for name in ("means_", "covariances_", "precisions_", "precisions_cholesky_"):
        setattr(out, name, getattr(gmm, name)[keep])
    out.n_components = int(keep.size)
    out.weights_init = out.weights_
    out.means_init = out.means_
    out.precisions_init = out.precisions_
    return out, hard_labels(out, Z), int(K - keep.size)


def with_components(
    gmm: VectorisedGaussianMixture, weights: np.ndarray, means: np.ndarray, covariances: np.ndarray
) -> VectorisedGaussianMixture:
    """A copy of `gmm` with other components (the EM bookkeeping, ``n_iter_`` etc., kept)."""
    out = copy.copy(gmm)
    out.weights_ = weights
    out.means_ = means
    out.covariances_ = covariances
    out.precisions_cholesky_ = precisions_cholesky(covariances)
    out.precisions_ = out.precisions_cholesky_ @ np.swapaxes(out.precisions_cholesky_, 1, 2)
    out.n_components = int(weights.size)
    out.weights_init = out.means_init = out.precisions_init = None
    return out


def mixture_state(gmm: GaussianMixture) -> tuple[dict, dict[str, np.ndarray]]:
    """JSON state and arrays of a fitted mixture (for a model file)."""
    state = {
        "converged_": bool(gmm.converged_),
        "n_iter_": int(gmm.n_iter_),
        "lower_bound_": float(gmm.lower_bound_),
    }
    return state, {f"gmm.{name}": getattr(gmm, name) for name in GMM_ARRAYS}


def mixture_from_state(
    state: dict, arrays, K: int, *, tol: float, reg_covar: float, max_iter: int
) -> VectorisedGaussianMixture:
    """Inverse of :func:`mixture_state`; checks the shapes against `K`.

    Raises
    ------
    ValueError
        If the arrays do not describe K components of one width.
    """
    gmm = _unfitted(K, tol, reg_covar, max_iter)
    for name in GMM_ARRAYS:
        setattr(gmm, name, np.asarray(arrays[f"gmm.{name}"], dtype=np.float64))
    d = gmm.means_.shape[1] if gmm.means_.ndim == 2 else -1
    if (
        gmm.weights_.shape != (K,)
        or gmm.means_.shape[0] != K
        or gmm.precisions_cholesky_.shape != (K, d, d)
    ):
        raise ValueError("the mixture arrays do not match K")
    gmm.converged_ = bool(state["converged_"])
    gmm.n_iter_ = int(state["n_iter_"])
    gmm.lower_bound_ = float(state["lower_bound_"])
    gmm.n_features_in_ = d
    return gmm
