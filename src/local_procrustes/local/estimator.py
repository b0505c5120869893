"""The LPA estimator: Algorithm 1 of Makondo et al. (2015) as orchestration.

:class:`LocalProcrustes` validates its input and calls, in order: the latent
PCAs (step 2), ``initEM`` and Algorithm 2 (step 3, :mod:`._split`), the
vectorised Gaussian mixture (step 4, :mod:`._mixture`), the local maps (steps
5–8, :mod:`._maps`), and the sufficient statistics of incremental fitting
(:mod:`._incremental`); confidence and active sampling are :mod:`._active`,
the model file :mod:`._state`. Prediction (eqs. 9–10) runs in blocks of rows
whose scratch stays within ``_mixture.BLOCK_BYTES``, so memory is bounded
whatever the number of queries. Fit and predict run with one BLAS/OpenMP
thread (see :mod:`local_procrustes._threads`).
"""

from __future__ import annotations

import numpy as np
from sklearn.decomposition import PCA
from sklearn.utils import check_random_state
from sklearn.utils.validation import check_is_fitted

from .._linalg import fit_procrustes
from .._mapping import MappingEstimator, register_mapping
from .._projection import fit_projection, project
from .._threads import limit_threads
from .._validation import check_int, check_real, check_target_present
from . import _active, _incremental
from ._active import Support
from ._kernels import log_normaliser
from ._maps import (
    LocalMaps,
    fit_local_maps,
    fit_local_projected_maps,
    fold,
    groups,
    keep_top,
    mix,
    shrink,
)
from ._mixture import blocks, density_of, drop_small_components, fit_mixture, log_weighted_densities
from ._params import check_params, check_update, resolve_n_min
from ._split import cluster_error, initial_mixture
from ._state import model_state, restored_attributes


class LocalProcrustes(MappingEstimator):
    """Local Procrustes Analysis: a mixture of local Procrustes maps (Algorithm 1).

    The source latent points are clustered by the hierarchical 2-means
    initialisation of Algorithm 2 followed by a Gaussian mixture (EM); one
    Procrustes map (Sec. II-A) is fitted per cluster in the original space,
    and a point is mapped by the responsibility-weighted sum of the local
    maps, ``ẑ_t = Σ_k γ_k (B_{t,k}⁻¹ A_k B_{s,k} (z − ω_{s,k}) + ω_{t,k})``
    with ``γ_k`` from eq. 9 (eq. 10).

    Parameters
    ----------
    latent_dim : int or None, default=None
        Width of the PCA latent spaces (one PCA per side, Algorithm 1 step 2)
        in which clusters are split, the split error is measured and the
        mixture is fitted. None clusters in the original space. Must be in
        ``1 .. min(n_source, n_target)``.
    c_min : float, default=1e-3
        Split threshold on the cluster error ``c_k`` (eq. 8), in the units of
        the target latent space. ``inf`` keeps one cluster (plain PA).
    n_min : int or None, default=None
        No split may leave a cluster with fewer than `n_min` pairs; components
        that end up with fewer after EM are dropped. None means the width of
        the source rows, the smallest value allowed (the paper asks for at
        least ``d_s + m_s``, the width of a row ``[theta, x]``).
    n_init : int, default=3
        Restarts of the hierarchical initialisation with different k-means
        seeds; the restart whose initial mixture has the highest
        log-likelihood on the training points is refined by EM (``initEM``).
    cluster_error : {'rmse', 'paper'}, default='rmse'
        ``c_k`` of eq. 8. ``'rmse'``: root mean squared latent PA error of the
        cluster. ``'paper'``: eq. 8 as printed, ``sqrt(Σ ||e_n||²) / N_k`` =
        RMSE / sqrt(N_k); it loosens the test as clusters grow, so with much
        data LPA stops splitting (K = 1 at N >= 800 on the paper's 2-link arms).
    n_components_predict : int or None, default=None
        Use only the M most responsible components of each query point,
        renormalised (Sec. III-C). None uses all K.
    reg : float, default=1e-12
        Relative eigenvalue floor of the whitening in every local PA (see
        :class:`~local_procrustes.Procrustes`).
    reg_covar : float, default=1e-6
        Added to the diagonal of every mixture covariance (scikit-learn's
        `GaussianMixture`), in squared latent units.
    max_iter : int, default=100
        Maximum EM iterations of the mixture (0 keeps the initialisation).
    tol : float, default=1e-3
        EM convergence threshold on the change of the mean log-likelihood.
    random_state : int, RandomState instance or None, default=None
        Seeds the k-means splits of every restart.
    shared_dim : int or None, default=None
        Width J of a shared latent space for sides of different widths (the
        paper's Sec. V limitation): each side is reduced to J dimensions by
        its own PCA fitted on the pairs, clusters are split and the mixture
        fitted there, the local Procrustes maps act between J-dimensional
        coordinates, and predictions return to the target's full width through
        the target side's inverse projection. Must be in
        ``1 .. min(n_source, n_target)``; `latent_dim` (if any) is then a PCA
        of the shared space and at most J. None works in the original spaces
        (the paper's setting, unchanged).
    projection : {'global', 'local'}, default='global'
        With `shared_dim`: the local maps act between the global shared
        coordinates (``'global'``), or between per-cluster PCAs of each side
        (``'local'``: one local PCA to J dimensions per cluster and side; the
        clusters are the same). Ignored without `shared_dim`.
    shrinkage : float, default=0.0
        Pseudo-count ``τ >= 0`` that pulls small clusters' maps towards the
        global PA (variant (c) of the "Is the transfer worth it?" study in
        BENCHMARKS.md): after the fit, every local map is replaced by the blend
        ``w_k f_k + (1 − w_k) f_PA`` with ``w_k = N_k / (N_k + τ)``, ``N_k`` the
        number of training pairs labelled ``k`` and ``f_PA`` the Procrustes
        map of all pairs (in the original spaces; blending affine maps blends
        `coef_` and `intercept_`, while the whitening arrays and `A_` stay
        those of the unblended maps). 0 (the default) is plain LPA, exactly.
        Measured (BENCHMARKS.md, "Is the transfer worth it?"): it helps only
        at N <= 100 pairs and costs 4–16 % with more data, hence off by
        default. :meth:`partial_fit` refuses a model with ``τ > 0``.

    Attributes
    ----------
    n_clusters_ : int
        Number K of components (local maps) kept.
    n_dropped_components_ : int
        Components the mixture ended with that held fewer than `n_min`
        training pairs after EM; they were removed and the remaining weights
        renormalised.
    labels_ : ndarray of shape (n_samples,)
        Component (``0 .. K-1``) each training pair was assigned to (highest
        responsibility).
    cluster_errors_ : ndarray of shape (K,)
        ``c_k`` (eq. 8, in the measure of `cluster_error`) of every final
        cluster in the latent space.
    gmm_ : sklearn.mixture.GaussianMixture
        The source mixture (eqs. 6–7), in the source latent space.
    pca_, pca_target_ : sklearn.decomposition.PCA or None
        The latent projections of the source and target sides (None without
        latent space).
    means_source_, means_target_ : ndarray of shape (K, n_source), (K, n_target)
        Per-cluster means ω_{s,k}, ω_{t,k} (eqs. 1–2).
    whitening_source_ : ndarray of shape (K, n_source, n_source)
        Per-cluster source whitening matrices B_{s,k} (eq. 1).
    whitening_target_ : ndarray of shape (K, n_target, n_target)
        Per-cluster target whitening matrices B_{t,k} (eq. 2).
    dewhitening_target_ : ndarray of shape (K, n_target, n_target)
        B_{t,k}⁻¹.
    A_ : ndarray of shape (K, n_target, n_source)
        Per-cluster maps between the whitened spaces (eq. 5, corrected).
    coef_, intercept_ : ndarray of shape (K, n_target, n_source), (K, n_target)
        The composed local maps ``z ↦ coef_[k] @ z + intercept_[k]``.
    n_iter_ : int
        EM iterations of the mixture fit.
    n_features_in_ : int
        Width of the source rows.
    n_targets_ : int
        Width of the target rows.
    pair_counts_, pair_means_, pair_scatters_ : ndarray of shape (K,), (K, D), (K, D, D)
        Sufficient statistics of every cluster's joint rows ``[z_s, z_t]``
        (``D = n_source + n_target``; the shared widths with `shared_dim`):
        count, mean and scatter about the mean (see :meth:`partial_fit`).
    component_masses_, component_means_, component_scatters_ : ndarray
        Responsibility mass, mean and scatter of the source rows of every
        mixture component (shapes (K,), (K, n_source), (K, n_source, n_source)).
    n_seen_, seen_mean_, seen_scatter_ : int, ndarray of shape (D,), (D, D)
        Count, mean and scatter of all pairs seen (for the PCAs).
    buffer_, buffer_labels_ : ndarray of shape (n_kept, D), (n_kept,)
        Reservoir of at most 256 pairs per cluster, and their clusters: the
        only raw pairs the model keeps, used to split clusters and by
        :meth:`suggest`.
    support_quantiles_ : ndarray of shape (101,)
        Quantiles 0, 0.01, …, 1 of the training pairs' own log-likelihoods
        (:meth:`support_threshold`).
    source_columns_, target_columns_ : list of str
        Column names, when set (``lpa fit`` sets them); saved with the model.
    shared_projection_source_, shared_projection_target_ : Projection or None
        With `shared_dim`: each side's global PCA (``mean``, ``components`` of
        shape (J, width), ``explained_variance_ratio``). The mixture, `pca_`,
        `cluster_errors_` and the per-cluster whitening, means and ``A_``
        (shape (K, J, J)) then live in the shared coordinates; ``coef_`` and
        ``intercept_`` always map the original rows. None without.
    local_projection_source_, local_projection_target_ : Projection or None
        With ``projection='local'``: the per-cluster PCAs, ``mean`` (K, width),
        ``components`` (K, J, width); None otherwise.

    Examples
    --------
    >>> import numpy as np
    >>> from local_procrustes import LocalProcrustes
    >>> rng = np.random.default_rng(0)
    >>> Xs = rng.uniform(-1, 1, size=(400, 2))
    >>> Xt = np.column_stack([Xs[:, 0], np.abs(Xs[:, 1])])  # two affine pieces
    >>> lpa = LocalProcrustes(c_min=1e-6, n_min=20, random_state=0).fit(Xs, Xt)
    >>> lpa.n_clusters_ > 1
    True
    """

    def __init__(
        self,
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
        shared_dim: int | None = None,
        projection: str = "global",
        shrinkage: float = 0.0,
    ):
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
        self.shared_dim = shared_dim
        self.projection = projection
        self.shrinkage = shrinkage

    # -- fitting -------------------------------------------------------------
    def fit(self, X_source, X_target, **columns) -> LocalProcrustes:
        """Fit the mixture of local maps on row-paired data (Algorithm 1).

        Parameters
        ----------
        X_source : array-like of shape (n_samples, n_source)
            Source rows.
        X_target : array-like of shape (n_samples, n_target) or (n_samples,)
            Target rows, row-paired with `X_source`; a 1-D array is one column
            (`predict` then returns 1-D).
        **columns
            ``source_columns=`` and ``target_columns=``, the column names
            (see :meth:`MappingEstimator.fit`).

        Returns
        -------
        self : LocalProcrustes
        """
        return super().fit(X_source, X_target, **columns)

    def _validate_params(self) -> None:
        check_params(self)

    def _fit(self, Xs: np.ndarray, Xt: np.ndarray) -> None:
        n_min = resolve_n_min(self, *Xs.shape, Xt.shape[1])
        rng = check_random_state(self.random_state)
        with limit_threads(1):
            self._fit_mixture(Xs, Xt, n_min, rng)

    def _fit_mixture(self, Xs: np.ndarray, Xt: np.ndarray, n_min: int, rng) -> None:
        # With shared_dim, everything up to the local maps runs in the shared space.
        shared = local = None
        Ss, St = Xs, Xt
        if self.shared_dim is not None:
            shared = (fit_projection(Xs, self.shared_dim), fit_projection(Xt, self.shared_dim))
            Ss = project(Xs, shared[0].mean, shared[0].components)
            St = project(Xt, shared[1].mean, shared[1].components)
        # Step 2: the latent spaces.
        pca_s = pca_t = None
        Zs, Zt = Ss, St
        if self.latent_dim is not None:
            pca_s = PCA(n_components=self.latent_dim, svd_solver="full").fit(Ss)
            pca_t = PCA(n_components=self.latent_dim, svd_solver="full").fit(St)
            Zs, Zt = pca_s.transform(Ss), pca_t.transform(St)
        # Steps 3-4: initEM (Algorithm 2, restarted) and fitGMM; components too
        # small for a reliable local PA go.
        start, em_seed = initial_mixture(
            Zs,
            Zs,
            Zt,
            n_init=self.n_init,
            c_min=self.c_min,
            n_min=n_min,
            cluster_error_kind=self.cluster_error,
            reg_covar=self.reg_covar,
            rng=rng,
        )
        gmm = fit_mixture(
            Zs,
            start,
            tol=self.tol,
            reg_covar=self.reg_covar,
            max_iter=self.max_iter,
            random_state=em_seed,
        )
        gmm, labels, n_dropped = drop_small_components(gmm, Zs, n_min)
        K = int(gmm.weights_.size)
        # Steps 5-8: one PA a cluster, and the statistics of partial_fit.
        clusters = groups(labels, K)
        maps = fit_local_maps(Ss, St, clusters, self.reg)
        errors = np.array([cluster_error(Zs[idx], Zt[idx], self.cluster_error) for idx in clusters])
        stats = _incremental.init_stats(Ss, St, Zs, labels, gmm)
        if shared is not None and self.projection == "local":
            maps, *local = fit_local_projected_maps(Xs, Xt, clusters, self.shared_dim, self.reg)
        elif shared is not None:
            maps = fold(maps, *shared)
        if self.shrinkage > 0:
            counts = np.bincount(labels, minlength=K).astype(float)
            maps, _ = shrink(maps, counts, fit_procrustes(Xs, Xt, self.reg), float(self.shrinkage))

        self.shared_projection_source_, self.shared_projection_target_ = shared or (None, None)
        self.local_projection_source_, self.local_projection_target_ = local or (None, None)
        self.pca_, self.pca_target_ = pca_s, pca_t
        self.gmm_ = gmm
        self.n_iter_ = int(gmm.n_iter_)
        self.n_dropped_components_ = n_dropped
        self.n_clusters_ = K
        self.labels_ = labels
        self.cluster_errors_ = errors
        self._store_maps(maps)
        self._store_stats(stats)

    def _store_maps(self, maps: LocalMaps) -> None:
        for name, value in maps._asdict().items():
            setattr(self, f"{name}_", value)

    def _store_stats(self, stats: _incremental.Stats) -> None:
        for name in _incremental.STAT_FIELDS:
            setattr(self, f"{name}_", getattr(stats, name))

    # -- prediction ------------------------------------------------------------
    def _latent(self, X: np.ndarray) -> np.ndarray:
        """Source rows in the space of the mixture (shared space, then latent PCA)."""
        proj = self.shared_projection_source_
        if proj is not None:
            X = project(X, proj.mean, proj.components)
        if self.pca_ is None:
            return X
        return project(X, self.pca_.mean_, self.pca_.components_)

    def _log_p_blocks(self, X: np.ndarray, extra_floats_per_row: int = 0):
        """Yield ``(start, stop, log π_k N_k)`` for blocks of rows of `X` (latent space)."""
        dens = density_of(self.gmm_)
        K, d = self.gmm_.means_.shape
        floats_per_row = 2 * K + d * (d + 3) // 2 + 1 + extra_floats_per_row
        for start, stop in blocks(X.shape[0], floats_per_row):
            yield start, stop, log_weighted_densities(self._latent(X[start:stop]), dens)

    def predict(self, X_source, return_support: bool = False):
        """Map source rows into the target space (eqs. 9–10).

        Parameters
        ----------
        X_source : array-like of shape (n_queries, n_source)
        return_support : bool, default=False
            Also return the support of every row (see :meth:`support`).

        Returns
        -------
        X_target : ndarray of shape (n_queries, n_target)
            (or (n_queries,) when the model was fitted on a 1-D target).
        support : Support
            Only with ``return_support=True``.
        """
        X = self._check_X(X_source)
        out = np.empty((X.shape[0], self.n_targets_))
        with limit_threads(1):
            for start, stop, log_p in self._log_p_blocks(X):
                keep_top(log_p, self.n_components_predict)
                mix(X[start:stop], log_p, self.coef_, self.intercept_, out[start:stop])
        if not np.all(np.isfinite(out)):
            raise ValueError(
                "some X_source rows lie so far from every mixture component that their "
                "responsibilities are undefined (log-density overflow); check their scale"
            )
        out = out[:, 0] if self._target_1d else out
        if return_support:
            return out, _active.support(self, X)
        return out

    def responsibilities(self, X_source) -> np.ndarray:
        """Responsibilities γ_k of every component for every row (eq. 9).

        With `n_components_predict` = M, each row keeps only its M largest,
        renormalised, exactly as :meth:`predict` uses them.

        Parameters
        ----------
        X_source : array-like of shape (n_queries, n_source)

        Returns
        -------
        gamma : ndarray of shape (n_queries, n_clusters_)
            Rows sum to 1.
        """
        X = self._check_X(X_source)
        gamma = np.empty((X.shape[0], self.n_clusters_))
        for start, stop, log_p in self._log_p_blocks(X):
            keep_top(log_p, self.n_components_predict)
            log_p -= log_p.max(axis=1, keepdims=True)
            np.exp(log_p, out=log_p)
            gamma[start:stop] = log_p / log_p.sum(axis=1, keepdims=True)
        return gamma

    def score_samples(self, X_source) -> np.ndarray:
        """Log-likelihood of every row under the source mixture (eq. 6).

        Evaluated in the source latent space when there is one (the density
        of the latent projection, not of the original rows). Low values flag
        queries that no training data backs. All K components count, whatever
        `n_components_predict`.

        Parameters
        ----------
        X_source : array-like of shape (n_queries, n_source)

        Returns
        -------
        log_likelihood : ndarray of shape (n_queries,)
        """
        X = self._check_X(X_source)
        out = np.empty(X.shape[0])
        for start, stop, log_p in self._log_p_blocks(X):
            out[start:stop] = log_normaliser(log_p)
        return out

    # -- incremental fitting, confidence, active sampling (Sec. V) --------------
    def partial_fit(self, X_source, X_target) -> LocalProcrustes:
        """Update the model with new row pairs without refitting from scratch.

        The first call on an unfitted model is :meth:`fit`. Later calls update
        the sufficient statistics the model keeps (see Attributes; a Procrustes
        map, eqs. 1–5, and its error ``c_k``, eq. 8, are functions of the
        clusters' moments only): the PCAs are refitted from the merged moments,
        pairs far from every component (beyond the ``1 − 10⁻⁴`` quantile of
        χ²(d)) start new clusters by Algorithm 2, the others join their
        components (stepwise EM) and clusters, a cluster whose error now
        exceeds ``c_min`` is split on its reservoir (or re-partitioned with its
        two nearest clusters), and the maps are rebuilt from the moments. The
        rules and their costs (``O(m K D² + K D³)`` a batch of ``m`` pairs,
        whatever the number seen before) are those of
        :func:`local_procrustes.local._incremental.update`; measured against a
        batch fit in ``bench/bench_incremental.py`` (BENCHMARKS.md). After a
        call, `labels_` holds the batch's labels (as ``MiniBatchKMeans``).

        Not supported with `shared_dim` (the statistics would have to follow
        the shared projections) nor with ``shrinkage > 0`` (the maps rebuilt
        from the moments would lose the blend; refit on all pairs).

        Parameters
        ----------
        X_source : array-like of shape (n_samples, n_source)
        X_target : array-like of shape (n_samples, n_target) or (n_samples,)
            Row-paired with `X_source`, with the widths of the first fit.

        Returns
        -------
        self : LocalProcrustes
        """
        if self.shrinkage != 0:
            raise ValueError(
                f"partial_fit does not support shrinkage > 0 (got shrinkage={self.shrinkage!r}): "
                "the incremental update rebuilds the unblended local maps. Refit on all pairs "
                "with fit, or use shrinkage=0."
            )
        check_target_present(X_target, type(self).__name__)
        if not hasattr(self, "gmm_"):
            return self.fit(X_source, X_target)
        Xs, Xt = check_update(self, X_source, X_target, _incremental.STAT_FIELDS)
        check_params(self)
        n_min = resolve_n_min(self, self.n_seen_ + Xs.shape[0], Xs.shape[1], Xt.shape[1])
        stats = _incremental.Stats(**{f: getattr(self, f"{f}_") for f in _incremental.STAT_FIELDS})
        params = _incremental.UpdateParams(
            self.c_min, n_min, self.cluster_error, self.reg, self.reg_covar
        )
        with limit_threads(1):
            new = _incremental.update(
                stats,
                self.gmm_,
                self.pca_,
                self.pca_target_,
                Xs,
                Xt,
                params=params,
                random_state=self.random_state,
            )
        self._store_stats(new.stats)
        self._store_maps(new.maps)
        self.gmm_, self.pca_, self.pca_target_ = new.gmm, new.pca_source, new.pca_target
        self.cluster_errors_ = new.cluster_errors
        self.n_clusters_ = new.stats.K
        self.labels_ = new.labels
        return self

    def support(self, X_source) -> Support:
        """How well the training pairs back every query row.

        Parameters
        ----------
        X_source : array-like of shape (n_queries, n_source)

        Returns
        -------
        Support
            ``log_likelihood`` (n_queries,): ``log p(z)`` under the source
            mixture (eq. 6; as :meth:`score_samples`); ``mass`` (n_queries,):
            the summed responsibilities (eq. 9) of the components the
            prediction uses, before renormalisation (1 unless
            `n_components_predict` is set).
        """
        return _active.support(self, self._check_X(X_source))

    def support_threshold(self, quantile: float) -> float:
        """The `quantile` (in [0, 1]) of the training pairs' own log-likelihoods.

        The rule of the support gate: rows with ``support(X).log_likelihood``
        below ``support_threshold(q)`` have less support than all but a share
        `q` of the training pairs. Stored at levels ``0, 0.01, …, 1``
        (`support_quantiles_`) and interpolated.
        """
        check_is_fitted(self)
        check_real(quantile, "quantile", low=0.0, high=1.0)
        return _active.support_threshold(self, quantile)

    def suggest(self, n: int, candidates) -> np.ndarray:
        """Indices of the `n` candidate source rows to pair (measure on the target) next.

        Greedy picks that fill the gaps of the training set, weighted towards
        clusters whose errors exceed `c_min` and towards unsupported regions;
        deterministic for an integer `random_state`. The rule is that of
        :func:`local_procrustes.local._active.suggest`.

        Parameters
        ----------
        n : int
            Number of rows to pick, ``1 <= n <= n_candidates``.
        candidates : array-like of shape (n_candidates, n_source)

        Returns
        -------
        indices : ndarray of shape (n,)
            Row indices into `candidates`, best first.
        """
        X = self._check_X(candidates)
        check_int(n, "n", low=1)
        if n > X.shape[0]:
            raise ValueError(f"n = {n} exceeds the number of candidates ({X.shape[0]}).")
        return _active.suggest(self, n, X)

    def _describe(self) -> dict:
        out = {"clusters": int(self.n_clusters_)}
        if self.latent_dim is not None:
            out["latent dimension"] = int(self.latent_dim)
        return out

    # -- persistence hooks (see _mapping.MappingEstimator) ----------------------
    def _state(self):
        return model_state(self)

    def _load_state(self, state, arrays):
        for name, value in restored_attributes(self, state, arrays).items():
            setattr(self, name, value)


@register_mapping("lpa", "Local Procrustes Analysis as the paper defines it (Algorithm 1)")
def _make_lpa(width, random_state, **params) -> LocalProcrustes:
    return LocalProcrustes(**{"random_state": random_state, **params})


def _lpa_scaled_n_min(factor: int):
    def make(width, random_state, **params) -> LocalProcrustes:
        return LocalProcrustes(**{"n_min": factor * width, "random_state": random_state, **params})

    return make


for _factor in (4, 10):
    register_mapping(
        f"lpa_nmin{_factor}",
        f"LPA with n_min = {_factor} x the row width (its hyper-parameter chosen from the pairs)",
        needs_width=True,
    )(_lpa_scaled_n_min(_factor))
