"""Which poses to record next: active selection of pairs for every mapping.

:func:`suggest` picks the `n` rows of a candidate pool (source rows the user
could pair, i.e. measure on the target) that a fitted mapping most needs:

* :class:`~local_procrustes.mappings.LocalGPMapping` (and an
  :class:`~local_procrustes.mappings.AutoMapping` or a
  :class:`~local_procrustes.models.target.TargetModel` whose chosen estimator
  is one): greedy *integrated variance reduction* on the GP's predictive
  covariance. With the kernel ``k`` and noise ``σ²`` the model learned, the
  posterior covariance of the pool given the training pairs is
  ``C = K_PP - K_PT (K_TT + σ² I)⁻¹ K_TP`` (Rasmussen & Williams 2006,
  eq. 2.24). Each pick is the candidate ``j`` whose pairing lowers the summed
  variance of the whole pool most, ``Σ_c C_cj² / (C_jj + σ²)``, and ``C`` is
  then conditioned on it (``C -= C_:j C_j: / (C_jj + σ²)``; the GP's variance
  does not depend on the unmeasured target values). The pool is the reference
  density: a pick far from every candidate reduces little, so unlike picking
  the largest variance the batch does not run to the corners of the pool, and
  conditioning on each pick keeps the batch diverse. (Weighting the pool by the
  GP's leave-one-out error scale, ``α_i² / [K⁻¹]_ii``, clumped the picks and did
  worse on Panda -> UR5: 24.8 against 9.8 mm at 140 pairs; not kept.) Only the fitted public
  attributes of the GP are read (its kernel, training inputs and experts);
  with local experts (above ``max_exact`` pairs) the covariance is that of the
  candidate's own expert and zero between candidates of different experts.
* :class:`~local_procrustes.Procrustes` (PA, an affine map): greedy
  D-optimal design in PA's whitened source coordinates ``w = B_s (s - ω_s)``
  (eqs. 1-2): each pick maximises the leverage ``xᵀ M⁻¹ x`` of ``x = [1, w]``
  and is added to ``M`` (the determinant of the information matrix grows by
  ``1 + leverage``, the most a pair can add). ``M`` starts as the information
  of the training pairs, which is ``n · I`` in whitened coordinates; PA does
  not store its ``n``, so the training pairs count as ``d + 1`` (the fewest
  that determine it).
* :class:`~local_procrustes.LocalProcrustes`: its own rule,
  :meth:`LocalProcrustes.suggest` (:func:`local_procrustes.local._active.suggest`).

Cost of the GP rule: ``O(P² m)`` for the covariance of a pool of ``P`` rows
(at most `max_candidates`, a random subset of larger pools) against experts
of ``m`` pairs, and ``O(n P²)`` for the picks.
"""

from __future__ import annotations

import numpy as np
from scipy import linalg
from sklearn.utils import check_random_state

from .._validation import as_2d_float, check_int, check_n_features
from ..local import LocalProcrustes
from ..procrustes import Procrustes
from .gp import LocalGPMapping

__all__ = ["DEFAULT_MAX_CANDIDATES", "gp_posterior_covariance", "suggest"]

DEFAULT_MAX_CANDIDATES = 2000
"""Larger pools are subsampled to this many rows (the covariance is P x P)."""

# Relative jitter on the training kernel's diagonal, as the GP's own fit uses: noise-free
# data drive the white noise to its lower bound.
_JITTER = 1e-10


def _chosen(est):
    """The estimator whose uncertainty the picks follow (an AutoMapping's or a model's choice)."""
    seen = 0
    while not isinstance(est, (LocalGPMapping, Procrustes, LocalProcrustes)):
        inner = getattr(est, "estimator_", None)
        if inner is None or seen > 4:
            raise TypeError(
                f"suggest needs a fitted LocalGPMapping, AutoMapping, Procrustes, LocalProcrustes "
                f"or a model learned with a GP; got {type(est).__name__}, which has no "
                "predictive uncertainty to select by."
            )
        est, seen = inner, seen + 1
    return est


def _gp_inputs(gp: LocalGPMapping, X: np.ndarray) -> np.ndarray:
    """Rows in the GP kernel's metric (standardised, divided by the length scales)."""
    return (X[:, gp.input_columns_] - gp.input_mean_) / gp.input_scale_ / gp.length_scales_


def _kernel(amplitude: float, A: np.ndarray, B: np.ndarray) -> np.ndarray:
    sq = (A * A).sum(1)[:, None] + (B * B).sum(1)[None, :] - 2.0 * (A @ B.T)
    return amplitude * np.exp(-0.5 * np.maximum(sq, 0.0))


def _cholesky(K: np.ndarray, diagonal: float) -> np.ndarray:
    """Lower Cholesky factor of ``K + diagonal I``; the jitter grows 100x a try if needed."""
    extra = 0.0
    for _ in range(5):
        A = K.copy()
        A[np.diag_indices_from(A)] += diagonal + extra
        try:
            return linalg.cholesky(A, lower=True, check_finite=False)
        except linalg.LinAlgError:
            extra = max(100.0 * extra, 1e-8 * float(np.max(np.diag(K), initial=1.0)))
    raise linalg.LinAlgError("the GP's training kernel is not positive definite even with jitter")


def _owners(gp: LocalGPMapping, Z: np.ndarray) -> np.ndarray:
    centres = gp.centres_
    if len(centres) == 1:
        return np.zeros(Z.shape[0], dtype=np.int64)
    sq = (Z * Z).sum(1)[:, None] + (centres * centres).sum(1)[None, :] - 2.0 * Z @ centres.T
    return np.argmin(sq, axis=1)


def _posterior(gp: LocalGPMapping, Z: np.ndarray) -> np.ndarray:
    """Posterior covariance at kernel-metric rows `Z` (see :func:`gp_posterior_covariance`)."""
    a = float(gp.amplitude_)
    owner = _owners(gp, Z)
    C = np.zeros((Z.shape[0], Z.shape[0]))
    for e in np.unique(owner):
        rows = np.flatnonzero(owner == e)
        T = gp.train_inputs_[gp.expert_index_[e]]
        L = _cholesky(_kernel(a, T, T), float(gp.noise_) + _JITTER * a)
        V = linalg.solve_triangular(L, _kernel(a, T, Z[rows]), lower=True, check_finite=False)
        C[np.ix_(rows, rows)] = _kernel(a, Z[rows], Z[rows]) - V.T @ V
    return C


def gp_posterior_covariance(gp: LocalGPMapping, X: np.ndarray) -> np.ndarray:
    """Posterior covariance of the GP correction at rows `X` given its training pairs.

    In units of the standardised residual (multiply by ``residual_scale_**2`` for a
    column's variance): one kernel serves every output column, so one matrix ranks
    them all. With local experts, a row belongs to the expert of its nearest centre
    and rows of different experts have covariance zero.

    Parameters
    ----------
    gp : LocalGPMapping, fitted
    X : array-like of shape (n_rows, n_source)

    Returns
    -------
    ndarray of shape (n_rows, n_rows)
    """
    X = as_2d_float(X, "X")
    check_n_features(X, gp.n_features_in_, type(gp).__name__)
    return _posterior(gp, _gp_inputs(gp, X))


def _greedy_variance_reduction(C: np.ndarray, noise: float, n: int) -> np.ndarray:
    C = C.copy()
    chosen = np.empty(n, dtype=np.intp)
    taken = np.zeros(C.shape[0], dtype=bool)
    for i in range(n):
        d = np.maximum(np.diag(C), 0.0)
        gain = np.einsum("ij,ij->j", C, C) / (d + noise)
        gain[taken] = -np.inf
        j = int(np.argmax(gain))
        chosen[i], taken[j] = j, True
        c = C[:, j].copy()
        C -= np.outer(c, c) / (d[j] + noise)
    return chosen


def _d_optimal(pa: Procrustes, X: np.ndarray, n: int) -> np.ndarray:
    S = X
    if getattr(pa, "shared_projection_source_", None) is not None:
        proj = pa.shared_projection_source_
        S = (X - proj.mean) @ proj.components.T
    W = (S - pa.mean_source_) @ pa.whitening_source_.T
    F = np.column_stack([np.ones(W.shape[0]), W])
    d = F.shape[1]
    M_inv = np.eye(d) / d  # the training pairs' information, counted as d pairs of unit weight
    chosen = np.empty(n, dtype=np.intp)
    taken = np.zeros(F.shape[0], dtype=bool)
    for i in range(n):
        G = F @ M_inv
        leverage = np.einsum("ij,ij->i", G, F)
        leverage[taken] = -np.inf
        j = int(np.argmax(leverage))
        chosen[i], taken[j] = j, True
        g = M_inv @ F[j]
        M_inv -= np.outer(g, g) / (1.0 + F[j] @ g)  # Sherman-Morrison: M += x xᵀ
    return chosen


def suggest(
    mapping,
    candidates,
    n: int,
    *,
    max_candidates: int = DEFAULT_MAX_CANDIDATES,
    random_state=None,
) -> np.ndarray:
    """Indices of the `n` candidate rows most worth pairing (measuring on the target) next.

    Parameters
    ----------
    mapping : fitted LocalGPMapping, AutoMapping, Procrustes, LocalProcrustes or TargetModel
        The model to improve (see the module docstring for each rule). For a
        :class:`~local_procrustes.models.target.TargetModel` the candidates are
        rows of its inputs and its learner must be the GP.
    candidates : array-like of shape (n_candidates, n_features)
        Rows that could be paired, in the model's input (source) columns.
    n : int
        Rows to pick, ``1 <= n <= n_candidates``.
    max_candidates : int, default=2000
        Pools of more rows are subsampled at random to this many (GP and PA
        rules; LocalProcrustes subsamples by its own rule).
    random_state : int, RandomState or None, default=None
        Seeds the subsample; None: the model's own ``random_state``.

    Returns
    -------
    indices : ndarray of shape (n,)
        Row indices into `candidates`, in the order picked (the best first).

    Raises
    ------
    TypeError
        If the model has no uncertainty to select by (e.g. an LWPR model).
    ValueError
        If `candidates` does not have the model's input width or has fewer than `n` rows.
    """
    X = as_2d_float(candidates, "candidates")
    check_int(n, "n", low=1)
    check_int(max_candidates, "max_candidates", low=1)
    if not hasattr(mapping, "n_features_in_"):
        raise ValueError(
            f"suggest needs a fitted model; this {type(mapping).__name__} is not fitted."
        )
    check_n_features(X, mapping.n_features_in_, type(mapping).__name__, name="candidates")
    if n > X.shape[0]:
        raise ValueError(f"n = {n} exceeds the number of candidates ({X.shape[0]}).")
    est = _chosen(mapping)
    if isinstance(est, LocalProcrustes):
        return np.asarray(est.suggest(n, X), dtype=np.intp)
    seed = getattr(mapping, "random_state", None) if random_state is None else random_state
    rng = check_random_state(seed if isinstance(seed, (int, np.integer, type(None))) else None)
    pool = rng.permutation(X.shape[0])[: max(n, min(X.shape[0], max_candidates))]
    if isinstance(est, Procrustes):
        return pool[_d_optimal(est, X[pool], n)]
    C = _posterior(est, _gp_inputs(est, X[pool]))
    return pool[_greedy_variance_reduction(C, float(est.noise_), n)]
