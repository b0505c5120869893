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
* :class:`~local_procrustes.mappings.ChainMapping` (any compliance; and an
  AutoMapping or TargetModel that chose one): greedy *I-optimal design* on the
  linearised calibration. With ``G_i`` the Jacobian of row ``i``'s fitted residuals
  (its tip position) with respect to the parameters the fit estimated
  (:func:`chain_calibration_jacobian` on the :attr:`~ChainMapping.rank_`
  directions it did not pin, :func:`chain_free_jacobians`), least squares with
  i.i.d. noise ``σ²`` gives the parameters the covariance ``σ² M⁻¹``,
  ``M = Σ_train G_iᵀ G_i`` (plus a ridge of 1e-12 of its mean eigenvalue), and a
  pool row the prediction variance ``σ² tr(G_c M⁻¹ G_cᵀ)`` (Seber & Wild 1989,
  sec. 2.1; in calibration, Borm & Menq 1991, Sun & Hollerbach 2008). Each pick
  is the candidate whose pairing most lowers the pool's mean
  ``tr(S M⁻¹)``, ``S = mean_c G_cᵀ G_c``, and ``M`` is conditioned on it: a
  rank-3 Woodbury update, the analogue of the GP rule (the variance does not
  depend on the unmeasured positions either). Measured (``bench/bench_active.py
  --mapping chain --noise 0.5 --criterion i|d``: 0.5 mm noise on the training
  positions, 20 random pairs then batches of 20, mean of 5 random starts): the
  pairs needed for the held-out RMSE of 200 random ones are 140 (70 %) on
  UR5 -> UR10 and on Panda -> xArm7 with this rule, 180 (90 %) and 140 (70 %)
  with D-optimal picks (max ``log det M``), so I-optimal is the rule (10 starts:
  160 and 160, 146 and 149 interpolated). No rule can reach 50 % there: the
  optimal design measure on the pool (``--bound``) needs 81 % and 71 % of
  random's pairs for its variance. With a GP correction the gain adds the GP's
  integrated variance reduction, each in metres squared (the chain's ``σ²``
  from its fit residuals, the GP's columns by their ``residual_scale_``).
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
of ``m`` pairs, and ``O(n P²)`` for the picks. The chain's: ``O(P k r²)`` once
and ``O(n P k² r)`` for the picks (``k`` residuals a row, ``r`` free
parameters): 0.3 s of CPU for 100 picks from 2 000 rows of a UR5.
"""

from __future__ import annotations

import numpy as np
from scipy import linalg
from sklearn.utils import check_random_state

from .._validation import as_2d_float, check_int, check_n_features
from ..local import LocalProcrustes
from ..procrustes import Procrustes
from ..robots.compliance import gravity_loads
from .chain import ChainMapping
from .gp import LocalGPMapping

__all__ = [
    "DEFAULT_MAX_CANDIDATES",
    "chain_calibration_jacobian",
    "chain_design",
    "chain_free_jacobians",
    "gp_posterior_covariance",
    "suggest",
]

DEFAULT_MAX_CANDIDATES = 2000
"""Larger pools are subsampled to this many rows (the covariance is P x P)."""

# Relative jitter on the training kernel's diagonal, as the GP's own fit uses: noise-free
# data drive the white noise to its lower bound.
_JITTER = 1e-10
# The chain's rule: I-optimal ('i') or D-optimal ('d'); the module docstring has the numbers.
_CHAIN_CRITERION = "i"


def _chosen(est):
    """The estimator whose uncertainty the picks follow (an AutoMapping's or a model's choice)."""
    seen = 0
    while not isinstance(est, (LocalGPMapping, ChainMapping, Procrustes, LocalProcrustes)):
        inner = getattr(est, "estimator_", None)
        if inner is None or seen > 4:
            raise TypeError(
                f"suggest needs a fitted LocalGPMapping, ChainMapping, AutoMapping, Procrustes, "
                f"LocalProcrustes or a model learned with a GP; got {type(est).__name__}, which "
                "has no predictive uncertainty to select by."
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


def chain_calibration_jacobian(chain: ChainMapping, X=None) -> np.ndarray:
    """Derivatives of a calibrated chain's fitted residuals with respect to its parameters.

    At the calibrated chain (and compliances) of a fitted :class:`ChainMapping`: for each
    row, the derivative of what the fit matched, the tip position (and, with orientation
    columns, the tip's rotation times ``orientation_weight``), with respect to the
    ``n_parameters_`` parameters of the fit in its units: the product-of-exponentials
    chart of ``model_`` (``ProductOfExponentials.parameter_jacobian``; for a planar
    chain its in-plane entries, those the fit moves), then with
    ``compliance='gravity'`` the joint compliances scaled by the training rows' largest
    RMS gravity torque, as :func:`~local_procrustes.robots.compliance.calibrate_compliance`
    fits them (its columns: ``J_q[:, i](q_eff) τ_g,i(q) / scale``). Read from the fitted
    model's public attributes only; the GP correction, if any, is not included.

    Parameters
    ----------
    chain : ChainMapping, fitted
    X : array-like of shape (n_rows, n_source), optional
        Source rows (their first ``n_joints_`` columns are read); default the training
        configurations (rebuilt from ``train_joints_``).

    Returns
    -------
    ndarray of shape (n_rows, n_residuals, n_parameters_)
        ``n_residuals``: the position width, plus 3 with orientation columns.
    """
    n = chain.n_joints_
    q_train = chain.train_joints_ * chain.joint_scale_ + chain.joint_mean_
    if X is None:
        q = q_train
    else:
        X = as_2d_float(X, "X")
        check_n_features(X, chain.n_features_in_, type(chain).__name__)
        q = X[:, :n]
    model = chain.model_
    if chain.compliance_ is not None:  # positions of a spatial chain only (ChainMapping's rule)
        loads = gravity_loads(chain.gravity_model_, q)
        train_loads = loads if X is None else gravity_loads(chain.gravity_model_, q_train)
        scale = float(np.sqrt(np.mean(train_loads**2, axis=0)).max())
        q_eff = q + loads * chain.compliance_
        _, J = model.parameter_jacobian(q_eff)
        _, Jq = model.joint_jacobian(q_eff)
        return np.concatenate([J, Jq * (loads / scale)[:, None, :]], axis=2)
    if chain.calibrated_chain_.planar:  # x, y of the tip, by the entries the fit moves
        return model.parameter_jacobian(q)[1][:, :2][:, :, _planar_entries(model)]
    if chain.orientation_ == "none":
        return model.parameter_jacobian(q)[1]
    _, Jx, _, JR = model.parameter_jacobian(q, orientation=True)
    return np.concatenate([Jx, chain.orientation_weight * JR], axis=1)


def _planar_entries(model) -> list[int]:
    """The chart entries a planar calibration moves: the joints' in-plane shifts, the tip's x, y."""
    names = model.parameter_names(False)
    return [i for i, s in enumerate(names) if "shift" in s or s in ("tip x", "tip y")]


def chain_free_jacobians(chain: ChainMapping, X) -> tuple[np.ndarray, np.ndarray]:
    """The calibration Jacobians of the training rows and of `X` on the chain's free directions.

    The fit pins the directions its configurations cannot determine and estimates
    the other :attr:`~ChainMapping.rank_`; those are the right singular vectors of the
    stacked training Jacobian (:func:`chain_calibration_jacobian`) with the
    largest singular values. Both Jacobians are expressed in that basis, so the
    linearised information of the training rows, ``Σ_i G_iᵀ G_i``, is invertible.

    Parameters
    ----------
    chain : ChainMapping, fitted
    X : array-like of shape (n_rows, n_source)

    Returns
    -------
    G_train : ndarray of shape (n_train, n_residuals, rank_)
    G : ndarray of shape (n_rows, n_residuals, rank_)
    """
    J_train = chain_calibration_jacobian(chain)
    J = chain_calibration_jacobian(chain, X)
    p = J_train.shape[2]
    _, _, Vt = np.linalg.svd(J_train.reshape(-1, p), full_matrices=False)
    V = Vt[: max(1, min(int(chain.rank_), Vt.shape[0]))].T
    return J_train @ V, J @ V


def _information_inverse(G_train: np.ndarray) -> np.ndarray:
    """``(Σ_i G_iᵀ G_i + λ I)⁻¹``, with a ridge ``λ`` of 1e-12 of the mean eigenvalue for rank."""
    r = G_train.shape[2]
    M = np.einsum("nkr,nks->rs", G_train, G_train)
    M[np.diag_indices(r)] += 1e-12 * max(float(np.trace(M)) / r, np.finfo(float).tiny)
    return linalg.cho_solve(linalg.cho_factor(M, lower=True), np.eye(r))


def _linear_design(
    G: np.ndarray,
    A: np.ndarray,
    n: int,
    criterion: str,
    gp_posterior: np.ndarray | None = None,
    gp_noise: float = 0.0,
    weights: tuple[float, float] = (1.0, 0.0),
) -> np.ndarray:
    """Greedy batch design for a linear(ised) model with ``k`` observations a row.

    `G` (P, k, r): each pool row's Jacobian; `A` (r, r): the current inverse information
    ``M⁻¹``. Picking row ``j`` adds ``G_jᵀ G_j`` to ``M``; by Woodbury (a rank-``k``
    update), with ``K_j = I + G_j A G_jᵀ``, ``A ← A - A G_jᵀ K_j⁻¹ G_j A``. Criteria
    (Atkinson, Donev & Tobias 2007, *Optimum Experimental Designs*): 'i' lowers the
    pool's integrated prediction variance ``mean_c tr(G_c A G_cᵀ) = tr(A S)``,
    ``S = mean_c G_cᵀ G_c``, by ``tr(K_j⁻¹ G_j A S A G_jᵀ)``; 'd' raises ``log det M``
    by ``log det K_j``.
    The pool's ``B = G A``, ``B S`` and ``H = G A Gᵀ`` (per row) are updated with each
    pick at ``O(P k² r)``, not recomputed at ``O(P k r²)``.

    With `gp_posterior` (the pool's GP covariance ``C`` and its noise), the 'i' gain
    is ``weights[0]`` times the chain's plus ``weights[1]`` times the GP's summed
    variance reduction ``Σ_c C_cj² / (C_jj + σ²) / P``, and ``C`` is conditioned too.
    """
    P, k, _ = G.shape
    S = np.einsum("pkr,pks->rs", G, G) / P
    B = G @ A
    BS = B @ S
    H = np.einsum("pkr,pjr->pkj", B, G)
    eye = np.eye(k)
    C = None if gp_posterior is None else gp_posterior.copy()
    chosen = np.empty(n, dtype=np.intp)
    taken = np.zeros(P, dtype=bool)
    for i in range(n):
        K = H + eye
        if criterion == "d":
            gain = np.linalg.slogdet(K)[1]
        else:
            Q = np.einsum("pkr,pjr->pkj", BS, B)
            gain = weights[0] * np.einsum("pkk->p", np.linalg.solve(K, Q))
            if C is not None:
                d = np.maximum(np.diag(C), 0.0)
                gain = gain + weights[1] * np.einsum("ij,ij->j", C, C) / (d + gp_noise) / P
        gain[taken] = -np.inf
        j = int(np.argmax(gain))
        chosen[i], taken[j] = j, True
        K_inv = np.linalg.inv(K[j])
        U = B[j].T.copy()  # A G_jᵀ (r, k); a copy, B changes below
        GU_K = (G @ U) @ K_inv  # G_c A G_jᵀ K_j⁻¹, (P, k, k)
        B -= GU_K @ U.T
        BS -= GU_K @ (U.T @ S)
        H = np.einsum("pkr,pjr->pkj", B, G)
        if C is not None:
            c = C[:, j].copy()
            C -= np.outer(c, c) / (max(C[j, j], 0.0) + gp_noise)
    return chosen


def chain_design(chain: ChainMapping, X, n: int, criterion: str = "i") -> np.ndarray:
    """Greedy picks of `n` rows of `X` for a fitted :class:`ChainMapping` (see :func:`suggest`).

    Parameters
    ----------
    chain : ChainMapping, fitted
    X : array-like of shape (n_rows, n_source)
        The pool.
    n : int
    criterion : {'i', 'd'}, default='i'
        I-optimal (the pool's integrated prediction variance) or D-optimal (log det of
        the information); the module docstring compares them.

    Returns
    -------
    ndarray of shape (n,)
        Row indices into `X`, in the order picked.
    """
    if criterion not in ("i", "d"):
        raise ValueError(f"criterion must be 'i' or 'd'; got {criterion!r}.")
    G_train, G = chain_free_jacobians(chain, X)
    A = _information_inverse(G_train)
    gp = chain.correction_
    if gp is None or criterion == "d":
        return _linear_design(G, A, n, criterion)
    # The chain's variance is σ² tr(G A Gᵀ), σ² its residual variance a coordinate; the
    # GP's, a column's residual_scale_² times its standardised posterior variance.
    n_rows, k = G_train.shape[:2]
    width = k - (0 if chain.orientation_ == "none" else 3)  # fit_rmse_ is of the positions
    sigma2 = chain.fit_rmse_**2 / width * n_rows * k / max(n_rows * k - chain.rank_, 1)
    Xa = as_2d_float(X, "X")
    C = _posterior(gp, _gp_inputs(gp, Xa))
    weights = (sigma2, float(np.sum(gp.residual_scale_**2)))
    return _linear_design(G, A, n, "i", C, float(gp.noise_), weights)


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
    mapping : fitted estimator
        A LocalGPMapping, ChainMapping, AutoMapping, Procrustes, LocalProcrustes
        or TargetModel: the model to improve (see the module docstring for each rule). For a
        :class:`~local_procrustes.models.target.TargetModel` the candidates are
        rows of its inputs and its learner must be the GP.
    candidates : array-like of shape (n_candidates, n_features)
        Rows that could be paired, in the model's input (source) columns.
    n : int
        Rows to pick, ``1 <= n <= n_candidates``.
    max_candidates : int, default=2000
        Pools of more rows are subsampled at random to this many (GP, chain and
        PA rules; LocalProcrustes subsamples by its own rule).
    random_state : int, RandomState or None, default=None
        Seeds the subsample; None: the model's own ``random_state`` if it is an
        int, else 0 (the same pool gives the same picks).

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
    if random_state is None:
        # A model without an int seed of its own (a ChainMapping has none) subsamples with 0:
        # the same pool then gives the same picks, as a user of `lpa suggest` expects.
        own = getattr(mapping, "random_state", None)
        random_state = own if isinstance(own, (int, np.integer)) else 0
    rng = check_random_state(random_state)
    pool = rng.permutation(X.shape[0])[: max(n, min(X.shape[0], max_candidates))]
    if isinstance(est, Procrustes):
        return pool[_d_optimal(est, X[pool], n)]
    if isinstance(est, ChainMapping):
        return pool[chain_design(est, X[pool], n, _CHAIN_CRITERION)]
    C = _posterior(est, _gp_inputs(est, X[pool]))
    return pool[_greedy_variance_reduction(C, float(est.noise_), n)]
