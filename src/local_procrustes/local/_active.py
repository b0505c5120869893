"""Confidence and active sampling for a fitted LPA (Sec. V of the paper, made concrete).

These functions read a fitted :class:`~local_procrustes.LocalProcrustes` (through
its methods and fitted attributes) and never write it.

* :func:`support`: per query point, the log-likelihood under the source mixture
  (eq. 6) and the responsibility mass of the components the prediction uses
  (eq. 9 before renormalisation; 1 unless ``n_components_predict`` is set);
* :func:`support_threshold`: the log-likelihood below which a point has less
  support than a given share of the training pairs themselves;
* :func:`suggest`: which candidate source rows to pair next.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.spatial import cKDTree
from sklearn.utils import check_random_state

from .._projection import project
from ._kernels import log_normaliser
from ._mixture import SUPPORT_GRID

SUGGEST_SUPPORT_LEVEL = 0.05
"""Candidates below this quantile of the training pairs' own support count as unsupported."""

SUGGEST_MAX_CANDIDATES = 20_000
"""Larger candidate pools are subsampled (with the estimator's random_state)."""


class Support(NamedTuple):
    """Support of query points by the training data of a fitted LPA."""

    log_likelihood: np.ndarray
    """``log p(z)`` under the source mixture (eq. 6), in the source latent space."""
    mass: np.ndarray
    """Sum of the responsibilities (eq. 9) of the components the prediction uses."""


def support(est, X: np.ndarray) -> Support:
    """Per-row support of validated source rows `X` (see :class:`Support`)."""
    n = X.shape[0]
    ll = np.empty(n)
    mass = np.ones(n)
    M = est.n_components_predict
    for start, stop, log_p in est._log_p_blocks(X):
        norm = log_normaliser(log_p)
        ll[start:stop] = norm
        if M is not None and M < log_p.shape[1]:
            top = -np.partition(-log_p, M - 1, axis=1)[:, :M]
            mass[start:stop] = np.exp(top - norm[:, None]).sum(axis=1)
    return Support(ll, np.minimum(mass, 1.0))


def support_threshold(est, quantile: float) -> float:
    """The `quantile` of the training pairs' own log-likelihoods (``support_quantiles_``).

    Interpolated linearly between the stored levels ``0, 0.01, …, 1``. A gate
    at ``support_threshold(est, q)`` keeps all but about a share `q` of points
    distributed like the training pairs, and drops points in regions the
    training pairs do not reach.
    """
    if not 0.0 <= quantile <= 1.0:
        raise ValueError(f"the support quantile must be in [0, 1]; got {quantile!r}.")
    levels = getattr(est, "support_quantiles_", None)
    if levels is None:
        raise ValueError(
            "this model stores no support levels of its training pairs (saved without them); "
            "fit it again, or give the threshold as a log-likelihood"
        )
    return float(np.interp(quantile, SUPPORT_GRID, levels))


def suggest(est, n: int, X: np.ndarray) -> np.ndarray:
    """Indices of `n` rows of the validated candidates `X` to pair next.

    Weight of a candidate: ``1 + min(Σ_k γ_k c_k / c_min, 1)`` — between 1
    for a region whose clusters already meet the tolerance ``c_min`` and 2 for
    one whose clusters exceed it (they need pairs to split) — and 2 for a
    candidate with little support (log-likelihood below the
    :data:`SUGGEST_SUPPORT_LEVEL` quantile of the training pairs' own: its
    region is mapped by extrapolation).

    The `n` picks are greedy: each takes the candidate maximising
    ``weight · min(1, dist / h)²``, where ``dist`` is its latent distance to
    the nearest training pair kept by the model or earlier pick, and ``h``
    the median distance of the training pairs to their nearest neighbour. The
    distance term dominates: picks fill the gaps of the training set, and the
    weight breaks near-ties towards inaccurate or unsupported regions. (A
    weight proportional to the cluster error clumps the picks and does worse
    than uniform sampling; see BENCHMARKS.md.) Exact ties go to a random
    candidate drawn with the estimator's `random_state` (so the result is
    deterministic for an integer seed), which also subsamples pools of more
    than :data:`SUGGEST_MAX_CANDIDATES`.

    Cost: ``O(N K d²)`` for the weights of ``N`` candidates and ``O(n N d)``
    for the picks.
    """
    N = X.shape[0]
    rng = check_random_state(est.random_state)
    # Candidates in a random order (fixed by random_state): ties, common since
    # every candidate farther than h from the data has the same distance
    # factor, then go to a random candidate, not to the first rows of a sorted
    # candidate file.
    pool = rng.permutation(N)[: min(N, SUGGEST_MAX_CANDIDATES)]
    Xp = X[pool]
    sup = support(est, Xp)
    gamma = est.responsibilities(Xp)
    c_min = est.c_min
    ref = c_min if np.isfinite(c_min) and c_min > 0 else float(np.median(est.cluster_errors_))
    ref = ref if ref > 0 else 1.0
    score = 1.0 + np.minimum(gamma @ est.cluster_errors_ / ref, 1.0)
    score[sup.log_likelihood < support_threshold(est, SUGGEST_SUPPORT_LEVEL)] = 2.0

    Z = est._latent(Xp)
    n_s = est.component_means_.shape[1]  # the reservoir's source width (shared space)
    train = getattr(est, "buffer_", None)
    if train is not None and train.shape[0] >= 2:
        Zb = train[:, :n_s]
        if est.pca_ is not None:
            Zb = project(Zb, est.pca_.mean_, est.pca_.components_)
        nn, _ = cKDTree(Zb).query(Zb, k=2)
        h = float(np.median(nn[:, 1]))
        dist, _ = cKDTree(Zb).query(Z, k=1)
    else:
        nn, _ = cKDTree(Z).query(Z, k=2)
        h = float(np.median(nn[:, 1])) * np.sqrt(N / max(n, 1))
        dist = np.full(Z.shape[0], np.inf)
    h = h if h > 0 else 1.0
    chosen = np.empty(n, dtype=np.intp)
    taken = np.zeros(Z.shape[0], dtype=bool)
    for i in range(n):
        value = score * np.minimum(1.0, dist / h) ** 2
        value[taken] = -np.inf
        j = int(np.argmax(value))
        chosen[i] = j
        taken[j] = True
        dist = np.minimum(dist, np.linalg.norm(Z - Z[j], axis=1))
    return pool[chosen]
