"""Algorithm 2 of Makondo et al. (2015): hierarchical 2-means splits, and the cluster error.

* :func:`cluster_error` and :func:`cluster_errors_from_moments` — the latent
  PA error ``c_k`` of a cluster (eq. 8), from its rows or from its moments;
* :func:`split_clusters` — Algorithm 2: split with 2-means until every
  cluster's error is at most ``c_min`` or a split would leave fewer than
  ``n_min`` points on a side;
* :func:`two_means` — the labels of scikit-learn's 2-means (``KMeans``,
  k-means++ init, one run), compiled;
* :func:`initial_mixture` — ``initEM`` (Algorithm 1, step 3): ``n_init``
  restarts of Algorithm 2, the one whose mixture has the highest
  log-likelihood wins.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import linalg
from sklearn.cluster import KMeans

from .._linalg import procrustes_from_moments
from ._kernels import lloyd_two_means, lstsq_residual_sum_sq
from ._mixture import Mixture, mean_log_likelihood, mixture_from_labels

CLUSTER_ERRORS = ("rmse", "paper")


def cluster_error(Zs: np.ndarray, Zt: np.ndarray, kind: str) -> float:
    """Latent PA error ``c_k`` of one cluster (eq. 8).

    ``'rmse'`` is ``sqrt(Σ_n ||ẑ_n − z_n||² / N_k)``; ``'paper'`` is eq. 8 as
    printed, ``sqrt(Σ_n ||ẑ_n − z_n||²) / N_k``, i.e. the RMSE over ``sqrt(N_k)``.
    The residual ``ẑ_n − z_n`` of a Procrustes map is that of affine least
    squares (see :class:`~local_procrustes.Procrustes`): a compiled
    Householder QR (:func:`._kernels.lstsq_residual_sum_sq`; LAPACK's
    ``lstsq`` for clusters of at most ``2 d`` rows), equal to ``lstsq``'s to
    rounding and ~4x cheaper a call (Algorithm 2 makes thousands).
    """
    if Zs.shape[0] > 2 * Zs.shape[1]:
        sum_sq = float(lstsq_residual_sum_sq(Zs, Zt))
    else:  # too few rows for a well-posed QR: LAPACK's rank-revealing lstsq
        S = Zs - Zs.mean(axis=0)
        T = Zt - Zt.mean(axis=0)
        coef = np.linalg.lstsq(S, T, rcond=None)[0]
        residual = T - S @ coef
        sum_sq = float(np.einsum("ij,ij->", residual, residual))
    n = Zs.shape[0]
    if kind == "paper":
        return math.sqrt(sum_sq) / n
    return math.sqrt(sum_sq / n)


def cluster_errors_from_moments(
    counts: np.ndarray,
    covs: np.ndarray,
    proj_s: np.ndarray,
    proj_t: np.ndarray,
    reg: float,
    kind: str,
) -> np.ndarray:
    """``c_k`` (eq. 8) of clusters from their covariances (K, D, D), in the latent spaces.

    The latent rows are ``P_s (z_s − m_s)`` and ``P_t (z_t − m_t)``, so their
    covariance is the projected one; the PA residual of eq. 8 is then
    ``tr(C_tt − 2 W C_st + W C_ss Wᵀ)`` a point, with ``W`` the latent map.
    """
    P = linalg.block_diag(proj_s, proj_t)
    lat = P @ covs @ P.T
    d = proj_s.shape[0]
    W = procrustes_from_moments(np.zeros(lat.shape[:-1]), lat, d, reg).coef
    c_ss, c_ts, c_tt = lat[:, :d, :d], lat[:, d:, :d], lat[:, d:, d:]
    mse = np.einsum("kii->k", c_tt - 2.0 * W @ np.swapaxes(c_ts, 1, 2))
    mse = mse + np.einsum("kij,kjl,kil->k", W, c_ss, W)
    mse = np.maximum(mse, 0.0)
    if kind == "paper":
        return np.sqrt(mse * counts) / counts
    return np.sqrt(mse)


def _kmeans_plusplus_two(X: np.ndarray, x_sq: np.ndarray, rs: np.random.RandomState) -> np.ndarray:
    """The two k-means++ centres scikit-learn's ``KMeans`` picks (``_kmeans_plusplus``).

    The same NumPy operations in the same order, and the same draws from
    `rs`, without the input checks: two local trials for the second centre
    (``2 + int(log 2)``), unit sample weights. It follows scikit-learn 1.9
    (the bound in ``pyproject.toml``); ``tests/local/test_split.py`` checks the
    labels against ``KMeans`` itself.
    """
    n = X.shape[0]
    weights = np.ones(n)
    first = X[rs.choice(n, p=weights / weights.sum())]
    closest = -2 * (first[None, :] @ X.T)
    closest += np.einsum("ij,ij->i", first[None, :], first[None, :])[:, None]
    closest += x_sq[None, :]
    np.maximum(closest, 0, out=closest)
    potential = closest @ weights
    trials = rs.uniform(size=2) * potential
    candidates = np.searchsorted(np.cumsum(weights * closest), trials)
    np.clip(candidates, None, closest.size - 1, out=candidates)
    Xc = X[candidates]
    to_candidates = -2 * (Xc @ X.T)
    to_candidates += np.einsum("ij,ij->i", Xc, Xc)[:, None]
    to_candidates += x_sq[None, :]
    np.maximum(to_candidates, 0, out=to_candidates)
    np.minimum(closest, to_candidates, out=to_candidates)
    best = candidates[np.argmin(to_candidates @ weights[:, None])]
    return np.stack([first, X[best]])


def two_means(C: np.ndarray, seed: int, rs: np.random.RandomState | None = None) -> np.ndarray:
    """Labels of ``KMeans(n_clusters=2, n_init=1, random_state=seed).fit_predict(C)``, compiled.

    scikit-learn's own steps (centre the rows, k-means++ from
    ``RandomState(seed)``, Lloyd to its convergence test) at a fraction of
    its fixed cost per call (~1 ms, mostly input validation and creating the
    RandomState; Algorithm 2 makes ~350 such calls a restart on the 3-DoF
    set-up). `rs`, if given, is reseeded with `seed` instead of creating a
    RandomState (the same stream). Should a cluster run empty, scikit-learn
    itself is called (it relocates a centre).
    """
    if rs is None:
        rs = np.random.RandomState(seed)
    else:
        rs.seed(seed)
    X = C - C.mean(axis=0)
    x_sq = np.einsum("ij,ij->i", X, X)
    centers = _kmeans_plusplus_two(X, x_sq, rs)
    tol = float(np.mean(np.var(C, axis=0))) * 1e-4  # KMeans' tol=1e-4, as _tolerance scales it
    labels = np.empty(C.shape[0], dtype=np.intp)
    if lloyd_two_means(X, centers, tol, 300, labels) < 0:
        return KMeans(n_clusters=2, n_init=1, random_state=seed).fit_predict(C)
    return labels


def split_clusters(
    Zs: np.ndarray,
    Zt: np.ndarray,
    *,
    c_min: float,
    n_min: int,
    cluster_error_kind: str,
    random_state: np.random.RandomState,
    cluster_space: np.ndarray | None = None,
) -> tuple[np.ndarray, int]:
    """Algorithm 2: split the latent pairs with 2-means until every cluster is final.

    A cluster is final once its error ``c_k`` (of the pairs `Zs` -> `Zt`) is
    ``<= c_min`` or its 2-means split would leave a side with fewer than
    ``n_min`` points (a cluster of fewer than ``2 * n_min`` points cannot
    split, so no k-means is run for it). Clusters are processed breadth-first,
    as in the paper's ``while`` loop. 2-means runs on `cluster_space` (rows
    paired with `Zs`; `Zs` itself by default, as in the paper).

    Returns
    -------
    labels : ndarray of shape (n_samples,)
        Cluster index of every pair, ``0 .. K-1``.
    n_clusters : int
    """
    C = Zs if cluster_space is None else cluster_space
    active = [np.arange(Zs.shape[0])]
    final = []
    rs = np.random.RandomState(0)  # reseeded by every 2-means (creating one costs ~0.3 ms)
    while active:
        next_active = []
        for idx in active:
            if idx.size < 2 * n_min or (
                cluster_error(Zs[idx], Zt[idx], cluster_error_kind) <= c_min
            ):
                final.append(idx)
                continue
            seed = int(random_state.randint(np.iinfo(np.int32).max))
            halves = two_means(C[idx], seed, rs)
            size_1 = int(np.count_nonzero(halves))
            if min(size_1, idx.size - size_1) < n_min:
                final.append(idx)
            else:
                next_active.extend((idx[halves == 0], idx[halves == 1]))
        active = next_active
    labels = np.empty(Zs.shape[0], dtype=np.intp)
    for k, idx in enumerate(final):
        labels[idx] = k
    return labels, len(final)


def initial_mixture(
    C: np.ndarray,
    Es: np.ndarray,
    Et: np.ndarray,
    *,
    n_init: int,
    c_min: float,
    n_min: int,
    cluster_error_kind: str,
    reg_covar: float,
    rng: np.random.RandomState,
) -> tuple[Mixture, int]:
    """``initEM``: the best of `n_init` restarts of Algorithm 2, and the seed of the EM.

    The mixture is fitted on the rows `C` (the latent source points); the
    pairs `Es` -> `Et` drive the splits (the latent pairs). Each restart is
    scored by the mean log-likelihood of `C` under the mixture of its hard
    clusters; the first best wins ties.

    Returns
    -------
    start : Mixture
    em_seed : int
        Seed for the EM (drawn with the restarts' seeds from `rng`).
    """
    seeds = rng.randint(np.iinfo(np.int32).max, size=n_init + 1)
    best = None
    for seed in seeds[:-1]:
        labels, K = split_clusters(
            Es,
            Et,
            c_min=c_min,
            n_min=n_min,
            cluster_error_kind=cluster_error_kind,
            random_state=np.random.RandomState(seed),
            cluster_space=C,
        )
        start = mixture_from_labels(C, labels, K, reg_covar)
        score = mean_log_likelihood(C, start)
        if best is None or score > best[0]:
            best = (score, start)
    return best[1], int(seeds[-1])
