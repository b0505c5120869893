"""A base map plus a local Gaussian-process correction, for large sets of pairs.

:class:`LocalGPMapping` maps a source row ``s`` to ``b(s) + r(s)``: ``b`` is a
base map (the identity for rows whose columns correspond, PA, or LPA) and
``r`` a Gaussian-process regression of the residual ``t - b(s)`` on the
standardised source row. Measured on real arms (BENCHMARKS.md, "Real arms"),
the residual of the identity is what a GP learns best when both arms get the
same commands: the target's end effector is a smooth function of the source's
joints and position.

Structure first: target columns that equal a source column in every pair
(the joint angles, when both arms get the same commands) are detected at fit
and copied, so they are mapped exactly; the GP corrects the other columns only.

Scale. An exact GP costs O(N³) time and O(N²) memory. Here the kernel's
hyper-parameters (an ARD squared-exponential plus white noise, one kernel
shared by the output columns) are learned by maximum marginal likelihood
(:func:`fit_hyperparameters`) on a random subsample of ``n_hyper`` pairs; the
pairs (above ``max_exact`` of them; below, one exact GP) are then covered by
``ceil(overlap · N / expert_size)`` local experts,
each an exact GP with those hyper-parameters on the ``expert_size`` pairs
nearest to a k-means centre (in the kernel's metric, so the experts overlap);
a query is answered by the expert whose centre is nearest. Fit costs
O(N · expert_size²), a prediction O(expert_size), memory O(N · expert_size),
and as N grows the experts cover smaller regions, so the error keeps falling.

Support. :meth:`LocalGPMapping.support` gives the distance (in length-scale
units) from a row to its nearest training pair; beyond ``support_radius_``
(twice the 0.99-quantile of the training pairs' own nearest-neighbour
distances) a row is flagged ``far``: the GP correction there is close to its
prior mean and only the base map speaks.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from scipy import linalg, optimize
from scipy.spatial import cKDTree
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.cluster import KMeans
from sklearn.utils.validation import check_is_fitted

from .._gp import ard_negative_log_likelihood
from .._serialization import SerializableMixin
from .._threads import limit_threads
from .._validation import (
    as_2d_float,
    as_generator,
    check_choice,
    check_int,
    check_n_features,
    check_paired,
    check_real,
    check_target_present,
)
from ..local import LocalProcrustes
from ..procrustes import Procrustes

__all__ = ["GPSupport", "LocalGPMapping", "fit_hyperparameters", "identical_columns"]

_BASES = ("auto", "identity", "procrustes", "local_procrustes", "zero")
# Queries are scored in blocks so the (block, expert_size) kernel stays ~64 MB.
_BLOCK_ROWS = 8192
# Relative jitter on the kernel diagonal: the data are often noise-free (the
# white-noise level runs to its lower bound), and this keeps the Cholesky
# factorisation of a 1000-point kernel well-conditioned (cond <~ 1e10).
_JITTER = 1e-10
_SUPPORT_LEVELS = np.linspace(0.0, 1.0, 101)


class GPSupport(NamedTuple):
    """How well the training pairs cover each row (:meth:`LocalGPMapping.support`).

    ``distance`` is the distance to the nearest training pair in length-scale
    units; ``log_likelihood`` is ``-distance² / 2``, the log of the kernel's
    correlation with that pair (higher is better supported, as for LPA's
    mixture log-likelihood); ``far`` flags rows beyond ``support_radius_``.
    """

    log_likelihood: np.ndarray
    distance: np.ndarray
    far: np.ndarray


def identical_columns(X_source: np.ndarray, X_target: np.ndarray, rtol: float = 1e-9) -> np.ndarray:
    """For each target column, the source column equal to it in every row, or -1.

    Equal means ``|s - t| <= rtol · max(1, max|t|)`` in every row: a logged
    copy, or positions matched by inverse kinematics to 1e-10 m
    (:func:`~local_procrustes.datasets.workspace_pairs`); 1e-9 is also the
    exactness the copied columns promise. The same-index source column is
    preferred.
    """
    n_target = X_target.shape[1]
    out = np.full(n_target, -1, dtype=np.int64)
    for j in range(n_target):
        t = X_target[:, j]
        tol = rtol * max(1.0, float(np.max(np.abs(t))))
        order = [j] if j < X_source.shape[1] else []
        order += [i for i in range(X_source.shape[1]) if i != j]
        for i in order:
            if np.max(np.abs(X_source[:, i] - t)) <= tol:
                out[j] = i
                break
    return out


_LOG_BOUNDS_AMPLITUDE = (math.log(1e-3), math.log(1e3))
_LOG_BOUNDS_LENGTH = (math.log(1e-2), math.log(1e5))
_LOG_BOUNDS_NOISE = (math.log(1e-12), math.log(1.0))


def fit_hyperparameters(S: np.ndarray, Y: np.ndarray, maxiter: int = 200) -> tuple:
    """ARD squared-exponential kernel plus white noise, by maximum marginal likelihood.

    The kernel ``k(s, s') = a · exp(-Σ_d (s_d - s'_d)² / (2 l_d²)) + σ² δ`` is
    shared by the columns of `Y` (their log-likelihoods add, as in
    scikit-learn's `GaussianProcessRegressor` with a multi-column target). The
    negative log marginal likelihood and its analytic gradient in the log
    parameters (Rasmussen & Williams 2006, eq. 5.9;
    :func:`local_procrustes._gp.ard_negative_log_likelihood`) go to L-BFGS-B from
    ``a = 1, l = 1, σ² = 1e-4`` (inputs and targets standardised).

    Returns
    -------
    amplitude : float
    length_scales : ndarray of shape (d,)
    noise : float
    """
    d = S.shape[1]

    def objective(theta):
        return ard_negative_log_likelihood(theta, S, Y, relative_jitter=_JITTER)

    theta0 = np.concatenate([[0.0], np.zeros(d), [math.log(1e-4)]])
    bounds = [_LOG_BOUNDS_AMPLITUDE] + [_LOG_BOUNDS_LENGTH] * d + [_LOG_BOUNDS_NOISE]
    res = optimize.minimize(
        objective, theta0, jac=True, method="L-BFGS-B", bounds=bounds, options={"maxiter": maxiter}
    )
    theta = res.x
    return float(np.exp(theta[0])), np.exp(theta[1 : 1 + d]), float(np.exp(theta[-1]))


class LocalGPMapping(SerializableMixin, RegressorMixin, BaseEstimator):
    """Base map plus a Gaussian-process correction made of local exact GP experts.

    Parameters
    ----------
    base : {'auto', 'identity', 'procrustes', 'local_procrustes', 'zero'}, default='auto'
        The map the GP corrects. 'identity' predicts the target column from the
        same source column (the GP learns ``t - s``; needs equal widths),
        'procrustes' from PA (:class:`~local_procrustes.Procrustes`),
        'local_procrustes' from LPA (:class:`~local_procrustes.LocalProcrustes`
        with its defaults and this `random_state`), 'zero' predicts the target
        rows directly. 'auto': 'identity' when both sides have the same width,
        else 'procrustes'.
    n_hyper : int, default=600
        Pairs (a random subsample) on which the kernel hyper-parameters are
        learned by maximising the marginal likelihood.
    max_exact : int, default=1500
        Up to this many pairs, one exact GP on all of them (a prediction then
        costs O(N)); above, local experts.
    expert_size : int, default=500
        Training pairs of each local expert (above `max_exact` pairs).
    overlap : float, default=3.0
        Mean number of experts a training pair belongs to (>= 1). Measured on
        UR5 -> UR10 at N = 20 000 (BENCHMARKS.md): experts of 500 pairs with
        overlap 3 are as accurate as experts of 1000 with overlap 2 (4.2 vs
        4.6 µm) and predict twice as fast.
    copy_identical : bool, default=True
        Copy target columns that equal a source column in every pair.
    random_state : int, RandomState, Generator or None, default=None
        Seeds the hyper-parameter subsample, k-means and an LPA base.

    Attributes
    ----------
    copy_from_ : ndarray of shape (n_targets_,)
        For each target column the copied source column, or -1.
    free_columns_ : ndarray
        Target columns predicted by base map plus GP.
    base_ : str
        The resolved base map.
    base_estimator_ : Procrustes, LocalProcrustes or None
        The fitted base map ('procrustes', 'local_procrustes').
    input_columns_ : ndarray
        Source columns the GP reads (the non-constant ones).
    input_mean_, input_scale_ : ndarray
        Their standardisation.
    length_scales_ : ndarray
        ARD length scales, in standardised input units.
    amplitude_, noise_ : float
        Kernel signal variance and white-noise variance (in units of the
        standardised residual).
    residual_mean_, residual_scale_ : ndarray of shape (n_free,)
        Standardisation of the residual columns.
    train_inputs_ : ndarray of shape (n_samples, n_inputs)
        Training rows in the kernel's metric (standardised, divided by the
        length scales).
    centres_ : ndarray of shape (n_experts, n_inputs)
        The experts' centres.
    expert_index_ : ndarray of shape (n_experts, m)
        Training rows of each expert.
    expert_alpha_ : ndarray of shape (n_experts, m, n_free)
        Each expert's weights ``(K + noise·I)⁻¹ r``.
    support_radius_ : float
        Distance beyond which :meth:`support` flags a row as far.
    support_distance_quantiles_ : ndarray of shape (101,)
        Quantiles (0, 0.01, …, 1) of the training pairs' nearest-neighbour
        distances (each pair to the others).
    n_features_in_, n_targets_ : int
        Source and target widths.
    """

    def __init__(
        self,
        base: str = "auto",
        n_hyper: int = 600,
        max_exact: int = 1500,
        expert_size: int = 500,
        overlap: float = 3.0,
        copy_identical: bool = True,
        random_state=None,
    ):
        self.base = base
        self.n_hyper = n_hyper
        self.max_exact = max_exact
        self.expert_size = expert_size
        self.overlap = overlap
        self.copy_identical = copy_identical
        self.random_state = random_state

    # -- fit -----------------------------------------------------------------------------------
    def _validate_params(self) -> None:
        check_choice(self.base, "base", _BASES)
        check_int(self.n_hyper, "n_hyper", low=2)
        check_int(self.max_exact, "max_exact", low=2)
        check_int(self.expert_size, "expert_size", low=2)
        check_real(self.overlap, "overlap", low=1.0)
        if not isinstance(self.copy_identical, (bool, np.bool_)):
            raise TypeError(f"copy_identical must be a bool; got {self.copy_identical!r}.")

    def fit(self, X_source, X_target) -> LocalGPMapping:
        """Fit the base map and the GP correction on row-paired data.

        Parameters
        ----------
        X_source : array-like of shape (n_samples, n_source)
        X_target : array-like of shape (n_samples, n_target) or (n_samples,)

        Returns
        -------
        self : LocalGPMapping
        """
        self._validate_params()
        check_target_present(X_target, type(self).__name__)
        Xs, Xt, self._target_1d = check_paired(X_source, X_target, min_rows=2)
        rng = as_generator(self.random_state)
        n_source = Xs.shape[1]
        self.n_features_in_, self.n_targets_ = n_source, Xt.shape[1]
        if self.copy_identical:
            self.copy_from_ = identical_columns(Xs, Xt)
        else:
            self.copy_from_ = np.full(self.n_targets_, -1, dtype=np.int64)
        self.free_columns_ = np.flatnonzero(self.copy_from_ < 0)
        base = self.base
        if base == "auto":
            base = "identity" if n_source == self.n_targets_ else "procrustes"
        if base == "identity" and n_source != self.n_targets_:
            raise ValueError(
                f"base='identity' needs sides of the same width; got {n_source} source and "
                f"{self.n_targets_} target columns. Use base='procrustes'."
            )
        self.base_ = base
        self.base_estimator_ = None
        with limit_threads(1):
            if base == "procrustes":
                self.base_estimator_ = Procrustes().fit(Xs, Xt)
            elif base == "local_procrustes":
                seed = int(rng.integers(2**31 - 1))
                self.base_estimator_ = LocalProcrustes(random_state=seed).fit(Xs, Xt)
            self._fit_gp(Xs, Xt, rng)
        return self

    def _base_predict(self, X: np.ndarray) -> np.ndarray:
        """The base map's prediction of the free target columns."""
        cols = self.free_columns_
        if self.base_ == "identity":
            return X[:, cols]
        if self.base_ == "zero":
            return np.zeros((X.shape[0], cols.size))
        return np.asarray(self.base_estimator_.predict(X)).reshape(X.shape[0], -1)[:, cols]

    def _fit_gp(self, Xs: np.ndarray, Xt: np.ndarray, rng: np.random.Generator) -> None:
        n = Xs.shape[0]
        cols = self.free_columns_
        spread = Xs.std(axis=0)
        self.input_columns_ = np.flatnonzero(spread > 1e-12 * np.maximum(1.0, np.abs(Xs).max(0)))
        if self.input_columns_.size == 0:  # constant source rows: the GP has nothing to read
            self.input_columns_ = np.arange(Xs.shape[1])
            spread = np.ones_like(spread)
        self.input_mean_ = Xs[:, self.input_columns_].mean(axis=0)
        self.input_scale_ = spread[self.input_columns_]
        S = (Xs[:, self.input_columns_] - self.input_mean_) / self.input_scale_
        R = Xt[:, cols] - self._base_predict(Xs)
        self.residual_mean_ = R.mean(axis=0) if cols.size else np.zeros(0)
        scale = R.std(axis=0) if cols.size else np.zeros(0)
        self.residual_scale_ = np.where(scale > 0, scale, 1.0)
        Rn = (R - self.residual_mean_) / self.residual_scale_
        d = S.shape[1]
        if cols.size == 0 or np.all(scale == 0):
            # Nothing to correct: copied columns only, or an exact base map.
            self.length_scales_ = np.ones(d)
            self.amplitude_, self.noise_ = 1.0, 1.0
            Rn = np.zeros_like(Rn)
        else:
            sub = rng.choice(n, size=min(n, self.n_hyper), replace=False)
            self.amplitude_, self.length_scales_, self.noise_ = fit_hyperparameters(S[sub], Rn[sub])
        Z = S / self.length_scales_
        self.train_inputs_ = Z
        m = n if n <= self.max_exact else min(n, self.expert_size)
        if n <= self.max_exact or n <= self.expert_size:
            self.centres_ = Z.mean(axis=0, keepdims=True)
            index = np.arange(n)[None, :]
        else:
            n_experts = math.ceil(self.overlap * n / self.expert_size)
            seed = int(rng.integers(2**31 - 1))
            km = KMeans(n_clusters=n_experts, n_init=1, random_state=seed).fit(Z)
            self.centres_ = km.cluster_centers_
            dist = _sq_dist(Z, self.centres_)
            index = np.argpartition(dist, m - 1, axis=0)[:m].T
        self.expert_index_ = np.sort(index, axis=1).astype(np.int64)
        alphas = np.empty((index.shape[0], m, cols.size))
        for k, rows in enumerate(self.expert_index_):
            Kmm = self.amplitude_ * np.exp(-0.5 * _sq_dist(Z[rows], Z[rows]))
            alphas[k] = _solve_kernel(Kmm, Rn[rows], self.noise_, self.amplitude_)
        self.expert_alpha_ = alphas
        nn = self._nearest_distance(Z, exclude_self=True)
        self.support_distance_quantiles_ = np.quantile(nn, _SUPPORT_LEVELS)
        self.support_radius_ = float(2.0 * np.quantile(nn, 0.99))

    # -- predict -------------------------------------------------------------------------------
    def _inputs(self, X: np.ndarray) -> np.ndarray:
        return (
            (X[:, self.input_columns_] - self.input_mean_) / self.input_scale_ / self.length_scales_
        )

    def _check_X(self, X_source) -> np.ndarray:
        check_is_fitted(self)
        X = as_2d_float(X_source, "X_source")
        check_n_features(X, self.n_features_in_, type(self).__name__)
        return X

    def predict(self, X_source) -> np.ndarray:
        """Map source rows into the target space.

        Parameters
        ----------
        X_source : array-like of shape (n_queries, n_source)

        Returns
        -------
        X_target : ndarray of shape (n_queries, n_target)
            (or (n_queries,) when the model was fitted on a 1-D target).
        """
        X = self._check_X(X_source)
        out = np.empty((X.shape[0], self.n_targets_))
        copied = self.copy_from_ >= 0
        out[:, copied] = X[:, self.copy_from_[copied]]
        cols = self.free_columns_
        if cols.size:
            with limit_threads(1):
                out[:, cols] = (
                    self._base_predict(X)
                    + self.residual_mean_
                    + (self.residual_scale_ * self._correction(self._inputs(X)))
                )
        return out[:, 0] if self._target_1d else out

    def _correction(self, Z: np.ndarray) -> np.ndarray:
        """The experts' standardised residual at rows `Z` (kernel metric)."""
        out = np.zeros((Z.shape[0], self.expert_alpha_.shape[2]))
        if len(self.centres_) == 1:
            owner = np.zeros(Z.shape[0], dtype=np.int64)
        else:
            owner = np.empty(Z.shape[0], dtype=np.int64)
            for start in range(0, Z.shape[0], _BLOCK_ROWS):
                block = Z[start : start + _BLOCK_ROWS]
                owner[start : start + _BLOCK_ROWS] = np.argmin(_sq_dist(block, self.centres_), 1)
        Ztrain = self.train_inputs_
        half_norms = 0.5 * np.einsum("ij,ij->i", Z, Z)
        for k in np.unique(owner):
            rows = np.flatnonzero(owner == k)
            basis = Ztrain[self.expert_index_[k]]
            basis_half_norms = 0.5 * np.einsum("ij,ij->i", basis, basis)
            alpha = self.expert_alpha_[k]
            for start in range(0, rows.size, _BLOCK_ROWS):
                idx = rows[start : start + _BLOCK_ROWS]
                # -|z - b|² / 2 = z·b - |z|²/2 - |b|²/2, built in place: the kernel block
                # is the only large temporary.
                G = Z[idx] @ basis.T
                G -= half_norms[idx, None]
                G -= basis_half_norms[None, :]
                np.minimum(G, 0.0, out=G)
                np.exp(G, out=G)
                out[idx] = self.amplitude_ * (G @ alpha)
        return out

    # -- support -------------------------------------------------------------------------------
    def _tree(self) -> cKDTree:
        tree = getattr(self, "_tree_cache", None)
        if tree is None or tree.n != self.train_inputs_.shape[0]:
            tree = cKDTree(self.train_inputs_)
            self._tree_cache = tree
        return tree

    def _nearest_distance(self, Z: np.ndarray, exclude_self: bool = False) -> np.ndarray:
        tree = self._tree()
        if exclude_self:
            if tree.n < 2:
                return np.zeros(Z.shape[0])
            return tree.query(Z, k=2)[0][:, 1]
        return tree.query(Z, k=1)[0]

    def support(self, X_source) -> GPSupport:
        """How close each row is to the training pairs (see :class:`GPSupport`).

        Parameters
        ----------
        X_source : array-like of shape (n_queries, n_source)

        Returns
        -------
        GPSupport
        """
        X = self._check_X(X_source)
        d = self._nearest_distance(self._inputs(X))
        return GPSupport(-0.5 * d**2, d, d > self.support_radius_)

    def support_threshold(self, quantile: float) -> float:
        """The `quantile` of the training pairs' own support (``log_likelihood``).

        Rows with support below it are as poorly covered as the worst share
        `quantile` of the training pairs (each measured against the others).
        """
        check_is_fitted(self)
        check_real(quantile, "quantile", low=0.0, high=1.0)
        d = float(np.interp(1.0 - quantile, _SUPPORT_LEVELS, self.support_distance_quantiles_))
        return -0.5 * d**2

    # -- persistence hooks (see _serialization.SerializableMixin) ------------------------------
    _ARRAYS = (
        "copy_from_",
        "free_columns_",
        "input_columns_",
        "input_mean_",
        "input_scale_",
        "length_scales_",
        "residual_mean_",
        "residual_scale_",
        "train_inputs_",
        "centres_",
        "expert_index_",
        "expert_alpha_",
        "support_distance_quantiles_",
    )
    _INT_ARRAYS = ("copy_from_", "free_columns_", "input_columns_", "expert_index_")

    def _get_state(self):
        state = {
            "n_features_in_": self.n_features_in_,
            "n_targets_": self.n_targets_,
            "target_1d": self._target_1d,
            "base_": self.base_,
            "amplitude_": self.amplitude_,
            "noise_": self.noise_,
            "support_radius_": self.support_radius_,
        }
        arrays = {name: getattr(self, name) for name in self._ARRAYS}
        if self.base_estimator_ is not None:
            base_state, base_arrays = self.base_estimator_._get_state()
            state["base_estimator"] = {
                "class": type(self.base_estimator_).__name__,
                "params": self.base_estimator_.get_params(deep=False),
                "state": base_state,
            }
            arrays.update({f"base__{k}": v for k, v in base_arrays.items()})
        self._columns_state(state)
        return state, arrays

    def _set_state(self, state, arrays):
        for name in self._ARRAYS:
            dtype = np.int64 if name in self._INT_ARRAYS else np.float64
            setattr(self, name, np.asarray(arrays[name], dtype=dtype))
        self.n_features_in_ = int(state["n_features_in_"])
        self.n_targets_ = int(state["n_targets_"])
        self._target_1d = bool(state["target_1d"])
        self.base_ = str(state["base_"])
        check_choice(self.base_, "base_", _BASES[1:])
        self.amplitude_ = float(state["amplitude_"])
        self.noise_ = float(state["noise_"])
        self.support_radius_ = float(state["support_radius_"])
        self.base_estimator_ = None
        if self.base_ in ("procrustes", "local_procrustes"):
            saved = state["base_estimator"]
            classes = {"Procrustes": Procrustes, "LocalProcrustes": LocalProcrustes}
            if saved["class"] not in classes:
                raise ValueError(f"unknown base estimator class {saved['class']!r}")
            est = classes[saved["class"]](**saved["params"])
            prefix = "base__"
            est._set_state(
                saved["state"],
                {k[len(prefix) :]: v for k, v in arrays.items() if k.startswith(prefix)},
            )
            self.base_estimator_ = est
        n_experts, m = self.expert_index_.shape
        if (
            self.copy_from_.shape != (self.n_targets_,)
            or self.expert_alpha_.shape != (n_experts, m, self.free_columns_.size)
            or self.centres_.shape != (n_experts, self.train_inputs_.shape[1])
            or self.expert_index_.max(initial=0) >= self.train_inputs_.shape[0]
        ):
            raise ValueError("the stored arrays do not fit together")
        self._restore_columns(state)

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        tags.target_tags.required = True
        return tags


def _solve_kernel(K: np.ndarray, Y: np.ndarray, noise: float, amplitude: float) -> np.ndarray:
    """``(K + (noise + jitter) I)⁻¹ Y`` by Cholesky; the jitter grows 100x a try if needed.

    Duplicated training rows make ``K`` singular; with the noise at its lower
    bound the first jitter may not be enough.
    """
    jitter = _JITTER * amplitude
    for _ in range(4):
        A = K.copy()
        A[np.diag_indices_from(A)] += noise + jitter
        try:
            factor = linalg.cho_factor(A, lower=True, check_finite=False)
        except linalg.LinAlgError:
            jitter *= 100.0
            continue
        return linalg.cho_solve(factor, Y, check_finite=False)
    raise linalg.LinAlgError(
        "the GP kernel matrix is not positive definite even with jitter "
        f"{jitter / 100.0:.3g}: are many training rows repeated?"
    )


def _sq_dist(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Squared Euclidean distances between the rows of A and of B, clipped at 0."""
    out = (A * A).sum(1)[:, None] + (B * B).sum(1)[None, :] - 2.0 * (A @ B.T)
    np.maximum(out, 0.0, out=out)
    return out
