"""The LPA variants (b) and (c) of the baselines study, built on the library's LPA.

* :class:`ShrunkLocalProcrustes` — variant (c): the `shrinkage` option of
  :class:`~local_procrustes.LocalProcrustes` with the pseudo-count chosen by
  cross-validation; a wrapper around a public ``LocalProcrustes``.
* :class:`SharedSpaceLocalProcrustes` — variant (b): LPA that clusters in
  another space than the latent PCA pair (the joints, or the standardised
  source rows). It lost (BENCHMARKS.md), so the library has no such option;
  the variant composes the library's own stages instead — Algorithm 2 and
  ``initEM`` (``local._split``), the mixture (``local._mixture``) and the local
  maps (``local._maps``) — so that it differs from LPA in the clustering space
  only.

Both are measured in ``bench/bench_baselines.py``.
"""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin, clone
from sklearn.decomposition import PCA
from sklearn.preprocessing import StandardScaler
from sklearn.utils import check_random_state
from sklearn.utils.validation import check_is_fitted

from ..._projection import project
from ..._threads import limit_threads
from ..._validation import (
    as_2d_float,
    check_choice,
    check_int,
    check_n_features,
    check_paired,
    check_real,
    check_target_present,
)
from ...local import LocalProcrustes
from ...local._maps import fit_local_maps, groups, keep_top, mix
from ...local._mixture import (
    blocks,
    density_of,
    drop_small_components,
    fit_mixture,
    log_weighted_densities,
)
from ...local._params import check_mixture_params
from ...local._split import cluster_error, initial_mixture
from ...procrustes import fit_procrustes

CV_SHRINKAGES = (0.0, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0)
"""Candidate pseudo-counts of ``ShrunkLocalProcrustes(shrinkage='cv')``."""

CV_FOLDS = 5


def _shrink_weights(counts: np.ndarray, tau: float) -> np.ndarray:
    return counts / (counts + tau) if tau > 0 else np.ones_like(counts)


class ShrunkLocalProcrustes(RegressorMixin, BaseEstimator):
    """LPA with the `shrinkage` pseudo-count chosen by cross-validation (variant (c)).

    The blend itself is :class:`~local_procrustes.LocalProcrustes`'s
    `shrinkage` option (each local map pulled towards the global PA with
    weight ``w_k = N_k / (N_k + shrinkage)`` on the local map); this wrapper
    adds ``shrinkage='cv'``, the choice measured in BENCHMARKS.md.

    Parameters
    ----------
    estimator : LocalProcrustes or None, default=None
        The LPA to fit (its own `shrinkage` is replaced); None is
        ``LocalProcrustes()``.
    shrinkage : float or 'cv', default='cv'
        Pseudo-count of the global PA; 0 is plain LPA. ``'cv'`` picks it
        among :data:`CV_SHRINKAGES` by 5-fold cross-validation of the maps on
        the training pairs (clustering fixed). A number is the same as
        ``LocalProcrustes(shrinkage=...)``.

    Attributes
    ----------
    estimator_ : LocalProcrustes
        The fitted LPA, with ``shrinkage=shrinkage_``.
    shrinkage_ : float
        The pseudo-count used.
    shrink_weights_ : ndarray of shape (n_clusters_,)
        ``w_k`` of every cluster (ones for ``shrinkage_ = 0``).
    n_clusters_ : int
        Number of local maps of `estimator_`.
    """

    def __init__(self, estimator: LocalProcrustes | None = None, shrinkage: float | str = "cv"):
        self.estimator = estimator
        self.shrinkage = shrinkage

    def fit(self, X_source, X_target) -> ShrunkLocalProcrustes:
        """Fit the LPA, choose the pseudo-count, and blend the maps.

        Returns
        -------
        self : ShrunkLocalProcrustes
        """
        base = LocalProcrustes() if self.estimator is None else clone(self.estimator)
        if not isinstance(base, LocalProcrustes):
            raise TypeError(
                f"estimator must be a LocalProcrustes; got {type(self.estimator).__name__}"
            )
        cv = isinstance(self.shrinkage, str)
        if cv:
            check_choice(self.shrinkage, "shrinkage", ("cv",))
        else:
            check_real(self.shrinkage, "shrinkage", low=0.0)
        plain = clone(base).set_params(shrinkage=0.0).fit(X_source, X_target)
        if cv:
            Xs, Xt, _ = check_paired(X_source, X_target, min_rows=2)
            # The folds continue the random stream of the fit (which drew
            # n_init + 1 seeds from it), as they always have.
            rng = check_random_state(base.random_state)
            rng.randint(np.iinfo(np.int32).max, size=base.n_init + 1)
            tau = self._cv_shrinkage(plain, Xs, Xt, rng)
        else:
            tau = float(self.shrinkage)
        self.shrinkage_ = tau
        if tau > 0:
            self.estimator_ = clone(base).set_params(shrinkage=tau).fit(X_source, X_target)
        else:
            self.estimator_ = plain
        counts = np.bincount(self.estimator_.labels_, minlength=self.estimator_.n_clusters_)
        self.shrink_weights_ = _shrink_weights(counts.astype(float), tau)
        self.n_clusters_ = self.estimator_.n_clusters_
        self.n_features_in_ = self.estimator_.n_features_in_
        return self

    @staticmethod
    def _cv_shrinkage(lpa: LocalProcrustes, Xs, Xt, rng) -> float:
        """The candidate pseudo-count with the lowest 5-fold CV error of the blended maps.

        The clustering (mixture and labels) is the one fitted on all pairs; only
        the local and global maps are refitted on each training fold, which
        costs a few small least-squares solves.
        """
        K, reg = lpa.n_clusters_, lpa.reg
        gamma = lpa.responsibilities(Xs)
        folds = np.array_split(rng.permutation(Xs.shape[0]), CV_FOLDS)
        sq_err = np.zeros(len(CV_SHRINKAGES))
        for held in folds:
            train = np.setdiff1d(np.arange(Xs.shape[0]), held)
            glob = fit_procrustes(Xs[train], Xt[train], reg)
            pred_glob = Xs[held] @ glob.coef.T + glob.intercept
            local = np.empty((K, held.size, Xt.shape[1]))
            counts = np.zeros(K)
            for k in range(K):
                idx = train[lpa.labels_[train] == k]
                counts[k] = idx.size
                if idx.size < 2:
                    local[k] = pred_glob
                    continue
                fit = fit_procrustes(Xs[idx], Xt[idx], reg)
                local[k] = Xs[held] @ fit.coef.T + fit.intercept
            for j, tau in enumerate(CV_SHRINKAGES):
                w = _shrink_weights(counts, tau)
                blended = w[:, None, None] * local + (1 - w)[:, None, None] * pred_glob[None]
                pred = np.einsum("nk,knt->nt", gamma[held], blended)
                sq_err[j] += float(np.sum((pred - Xt[held]) ** 2))
        return float(CV_SHRINKAGES[int(np.argmin(sq_err))])

    def predict(self, X_source) -> np.ndarray:
        """Map source rows with the fitted, blended LPA."""
        check_is_fitted(self)
        return self.estimator_.predict(X_source)


class SharedSpaceLocalProcrustes(RegressorMixin, BaseEstimator):
    """LPA that clusters in a better-conditioned space (variant (b)).

    The paper projects each side with its own PCA and splits while the PA
    error between the two latent sides exceeds ``c_min``; when principal
    variances are close the two PCAs keep different directions and the test
    is noisy. Here clusters (2-means and the mixture) are found in one space
    computed from the source rows only, and the split test is the error of the
    local PA actually used for prediction (original source rows -> original
    target rows). Everything else is LPA's.

    Parameters
    ----------
    space : {'joints', 'standardized'}, default='joints'
        ``'joints'``: the first `n_joints` source columns (the joint space both
        arms share); ``'standardized'``: the source rows standardised column by
        column, then PCA to `latent_dim` (all columns when None).
    n_joints : int or None
        Number of leading joint columns; required for ``space='joints'``.
    latent_dim, c_min, n_min, n_init, cluster_error, n_components_predict, reg, \
reg_covar, max_iter, tol, random_state
        As :class:`~local_procrustes.LocalProcrustes` (`c_min` is in the units of
        the original target rows; `latent_dim` bounds the clustering space only).

    Attributes
    ----------
    projection_mean_, projection_components_ : ndarray
        The clustering space ``C = (X − mean) @ componentsᵀ``.
    gmm_, labels_, n_clusters_, coef_, intercept_, cluster_errors_
        As :class:`~local_procrustes.LocalProcrustes`, with the mixture in the
        clustering space.
    """

    def __init__(
        self,
        space: str = "joints",
        n_joints: int | None = None,
        latent_dim: int | None = None,
        c_min: float = 1e-3,
        n_min: int | None = None,
        n_init: int = 3,
        cluster_error: str = "rmse",
        n_components_predict: int | None = None,
        reg: float = 1e-12,
        reg_covar: float = 1e-6,
        max_iter: int = 100,
        tol: float = 1e-3,
        random_state=None,
    ):
        self.space = space
        self.n_joints = n_joints
        self.latent_dim = latent_dim
        self.c_min = c_min
        self.n_min = n_min
        self.n_init = n_init
        self.cluster_error = cluster_error
        self.n_components_predict = n_components_predict
        self.reg = reg
        self.reg_covar = reg_covar
        self.max_iter = max_iter
        self.tol = tol
        self.random_state = random_state

    def _check_params(self, n_rows: int, n_source: int) -> int:
        check_mixture_params(self)
        n_min = n_source if self.n_min is None else self.n_min
        if n_min < n_source:
            raise ValueError(
                f"n_min must be at least the width of the source rows ({n_source}); "
                f"got n_min={n_min}."
            )
        if n_rows < n_min:
            raise ValueError(f"needs at least n_min = {n_min} row pairs; got {n_rows}.")
        return n_min

    def _projection(self, Xs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(mean, components)`` of the clustering space."""
        check_choice(self.space, "space", ("joints", "standardized"))
        if self.space == "joints":
            check_int(self.n_joints, "n_joints", low=1)
            if self.n_joints > Xs.shape[1]:
                raise ValueError(
                    f"n_joints={self.n_joints} exceeds the width of the source rows "
                    f"({Xs.shape[1]})."
                )
            return Xs.mean(axis=0), np.eye(Xs.shape[1])[: self.n_joints]
        scaler = StandardScaler().fit(Xs)
        pca = PCA(n_components=self.latent_dim, svd_solver="full").fit(scaler.transform(Xs))
        return scaler.mean_, pca.components_ / scaler.scale_[None, :]

    def fit(self, X_source, X_target) -> SharedSpaceLocalProcrustes:
        """Fit the mixture of local maps with clusters found in the clustering space.

        Returns
        -------
        self : SharedSpaceLocalProcrustes
        """
        check_target_present(X_target, type(self).__name__)
        Xs, Xt, self._target_1d = check_paired(X_source, X_target, min_rows=2)
        n_min = self._check_params(*Xs.shape)
        rng = check_random_state(self.random_state)
        with limit_threads(1):
            self.projection_mean_, self.projection_components_ = self._projection(Xs)
            C = project(Xs, self.projection_mean_, self.projection_components_)
            # 2-means and the mixture on C; the split test and c_k on the original rows.
            start, em_seed = initial_mixture(
                C,
                Xs,
                Xt,
                n_init=self.n_init,
                c_min=self.c_min,
                n_min=n_min,
                cluster_error_kind=self.cluster_error,
                reg_covar=self.reg_covar,
                rng=rng,
            )
            gmm = fit_mixture(
                C,
                start,
                tol=self.tol,
                reg_covar=self.reg_covar,
                max_iter=self.max_iter,
                random_state=em_seed,
            )
            self.gmm_, self.labels_, _ = drop_small_components(gmm, C, n_min)
            self.n_clusters_ = int(self.gmm_.weights_.size)
            clusters = groups(self.labels_, self.n_clusters_)
            maps = fit_local_maps(Xs, Xt, clusters, self.reg)
        self.coef_, self.intercept_ = maps.coef, maps.intercept
        self.cluster_errors_ = np.array(
            [cluster_error(Xs[idx], Xt[idx], self.cluster_error) for idx in clusters]
        )
        self.n_features_in_ = Xs.shape[1]
        self.n_targets_ = Xt.shape[1]
        return self

    def predict(self, X_source) -> np.ndarray:
        """Map source rows by the responsibility-weighted local maps (eqs. 9–10)."""
        check_is_fitted(self)
        X = as_2d_float(X_source, "X_source")
        check_n_features(X, self.n_features_in_, type(self).__name__)
        dens = density_of(self.gmm_)
        K, d = self.gmm_.means_.shape
        out = np.empty((X.shape[0], self.n_targets_))
        with limit_threads(1):
            for start, stop in blocks(X.shape[0], 2 * K + d * (d + 3) // 2 + 1):
                C = project(X[start:stop], self.projection_mean_, self.projection_components_)
                log_p = keep_top(log_weighted_densities(C, dens), self.n_components_predict)
                mix(X[start:stop], log_p, self.coef_, self.intercept_, out[start:stop])
        return out[:, 0] if self._target_1d else out

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        tags.target_tags.required = True
        return tags
