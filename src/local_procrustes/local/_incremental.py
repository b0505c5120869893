"""Incremental LPA: the update rules behind :meth:`LocalProcrustes.partial_fit`.

A fitted :class:`~local_procrustes.LocalProcrustes` keeps, next to its maps
and mixture, the sufficient statistics that define them (:class:`Stats`), so
that new pairs update the model without revisiting the old ones:

* per cluster ``k`` (one local PA map, hard assignment): the count ``n_k``,
  mean and scatter (sum of outer products about the mean) of the joint rows
  ``u = [z_s, z_t]`` in the original space. A Procrustes map (eqs. 1–5) is a
  function of the first two moments only, and so is the latent PA error
  ``c_k`` (eq. 8) once the latent projection is linear;
* per mixture component ``k`` (soft assignment): the responsibility mass
  ``Σγ``, mean and scatter of the source rows in the original space; the
  latent component (eqs. 6–7) is its linear projection plus ``reg_covar``;
* overall: count, mean and scatter of all joint rows, from which both PCAs
  (Algorithm 1, step 2) are refreshed;
* a bounded reservoir of raw pairs per cluster (at most
  :data:`BUFFER_PER_CLUSTER`), used only to split a cluster.

Moments are merged with Chan et al.'s pairwise rule, so an update is exact
and stable in any order. :func:`update` returns the new statistics, mixture,
PCAs and maps; the estimator stores them (nothing here writes its attributes).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, fields, replace
from typing import NamedTuple

import numpy as np
from scipy.stats import chi2
from sklearn.utils import check_random_state

from .._linalg import group_moments, hard_weights, merge_moments, pca_from_moments
from .._projection import project
from ._kernels import log_normaliser
from ._maps import LocalMaps, maps_from_moments
from ._mixture import (
    density_of,
    log_weighted_densities,
    support_quantiles,
    with_components,
)
from ._split import cluster_errors_from_moments, split_clusters

BUFFER_PER_CLUSTER = 256
"""Raw pairs kept per cluster for later splits (reservoir sampling beyond that)."""

NOVELTY_LEVEL = 1e-4
"""A pair is new territory when, under every component, its squared latent
Mahalanobis distance exceeds the ``1 - NOVELTY_LEVEL`` quantile of χ²(d):
fewer than 1 in 10 000 points the component itself generates lie that far."""

N_NEIGHBOURS = 2
"""Nearest clusters re-partitioned with one that exceeds ``c_min`` but cannot split."""


@dataclass
class Stats:
    """The sufficient statistics of a fitted LPA; field ``name`` is the attribute ``name_``."""

    pair_counts: np.ndarray  # (K,)
    pair_means: np.ndarray  # (K, D)
    pair_scatters: np.ndarray  # (K, D, D)
    component_masses: np.ndarray  # (K,)
    component_means: np.ndarray  # (K, n_source)
    component_scatters: np.ndarray  # (K, n_source, n_source)
    n_seen: int
    seen_mean: np.ndarray  # (D,)
    seen_scatter: np.ndarray  # (D, D)
    buffer: np.ndarray  # (n_kept, D)
    buffer_labels: np.ndarray  # (n_kept,)
    n_updates: int
    support_quantiles: np.ndarray  # (101,)

    @property
    def K(self) -> int:
        return int(self.pair_counts.size)


STAT_FIELDS = tuple(f.name for f in fields(Stats))
ARRAY_FIELDS = tuple(name for name in STAT_FIELDS if name not in ("n_seen", "n_updates"))
"""The array-valued statistics (saved as ``stats.<name>_`` in a model file)."""


class UpdateParams(NamedTuple):
    """The estimator parameters an update needs."""

    c_min: float
    n_min: int
    cluster_error: str
    reg: float
    reg_covar: float


class Update(NamedTuple):
    """What :func:`update` returns: the model after the batch."""

    stats: Stats
    gmm: object
    pca_source: object
    pca_target: object
    maps: LocalMaps
    cluster_errors: np.ndarray
    labels: np.ndarray


# ---------------------------------------------------------------------------
# Statistics of a batch fit
# ---------------------------------------------------------------------------
def init_stats(Xs: np.ndarray, Xt: np.ndarray, Zs: np.ndarray, labels: np.ndarray, gmm) -> Stats:
    """Sufficient statistics of a batch fit (its final `labels` and mixture `gmm`).

    `Xs`, `Xt` are the training pairs (in the shared space when there is one)
    and `Zs` their source latent rows.
    """
    U = np.hstack([Xs, Xt])
    K = gmm.weights_.size
    counts, means, scatters = group_moments(U, hard_weights(labels, K))
    masses, c_means, c_scatters = group_moments(Xs, gmm.predict_proba(Zs))
    seen_mean = U.mean(axis=0)
    Y = U - seen_mean
    # Reservoirs: the first BUFFER_PER_CLUSTER pairs of every cluster (in row
    # order, a uniform sample when the rows are in random order).
    keep = np.zeros(U.shape[0], dtype=bool)
    for k in range(K):
        keep[np.flatnonzero(labels == k)[:BUFFER_PER_CLUSTER]] = True
    return Stats(
        counts,
        means,
        scatters,
        masses,
        c_means,
        c_scatters,
        int(U.shape[0]),
        seen_mean,
        Y.T @ Y,
        U[keep],
        labels[keep].astype(np.intp),
        0,
        support_quantiles(gmm, Zs),
    )


# ---------------------------------------------------------------------------
# The model from the statistics
# ---------------------------------------------------------------------------
def _projections(pca_s, pca_t, n_source: int, n_target: int):
    """``(P_s, m_s, P_t, m_t)``: the latent projections (identity without a latent space)."""
    if pca_s is None:
        return np.eye(n_source), np.zeros(n_source), np.eye(n_target), np.zeros(n_target)
    return pca_s.components_, pca_s.mean_, pca_t.components_, pca_t.mean_


def _refreshed_pca(pca, stats: Stats, block: slice):
    """A copy of `pca` refitted from the moments of all pairs seen (one side's block)."""
    fit = pca_from_moments(
        stats.seen_mean[block], stats.seen_scatter[block, block], stats.n_seen, pca.n_components_
    )
    out = copy.copy(pca)
    out.mean_ = fit.mean
    out.components_ = fit.components
    out.explained_variance_ = fit.explained_variance
    out.explained_variance_ratio_ = fit.explained_variance_ratio
    out.singular_values_ = fit.singular_values
    out.noise_variance_ = fit.noise_variance
    out.n_samples_ = fit.n_samples
    return out


def _mixture(gmm, stats: Stats, P_s: np.ndarray, m_s: np.ndarray, reg_covar: float):
    """Latent mixture (eqs. 6–7) from the components' statistics and the latent projection."""
    masses = np.maximum(stats.component_masses, 10 * np.finfo(float).eps)
    cov = stats.component_scatters / masses[:, None, None]
    lat_cov = P_s @ cov @ P_s.T
    d = P_s.shape[0]
    lat_cov[:, np.arange(d), np.arange(d)] += reg_covar
    return with_components(
        gmm, masses / masses.sum(), (stats.component_means - m_s) @ P_s.T, lat_cov
    )


def _log_weighted(gmm, Z: np.ndarray) -> np.ndarray:
    return log_weighted_densities(Z, density_of(gmm))


def _mahalanobis_sq(gmm, Z: np.ndarray) -> np.ndarray:
    """Squared Mahalanobis distance of latent rows to every component, shape (n, K)."""
    U = gmm.precisions_cholesky_  # Σ⁻¹ = U Uᵀ
    Y = np.einsum("nd,kde->nke", Z, U) - np.einsum("kd,kde->ke", gmm.means_, U)[None]
    return np.einsum("nke,nke->nk", Y, Y)


# ---------------------------------------------------------------------------
# Changes of the clusters (on a Stats owned by the update)
# ---------------------------------------------------------------------------
def _append(stats: Stats, pair, component, keep: np.ndarray | None = None) -> None:
    """Append new clusters' moments (``pair``: counts, means, scatters; ``component``: same)."""
    names = (
        "pair_counts",
        "pair_means",
        "pair_scatters",
        "component_masses",
        "component_means",
        "component_scatters",
    )
    for name, values in zip(names, (*pair, *component), strict=True):
        old = getattr(stats, name)
        setattr(stats, name, np.concatenate([old if keep is None else old[keep], values], axis=0))


def _reservoir_add(stats: Stats, U_new: np.ndarray, labels: np.ndarray, rng) -> None:
    """Add pairs to their clusters' reservoirs (Algorithm R once a reservoir is full)."""
    buf, lab = list(stats.buffer), list(stats.buffer_labels)
    valid = stats.buffer_labels[stats.buffer_labels >= 0]
    sizes = list(np.bincount(valid, minlength=stats.K))
    # Pairs a cluster has seen before this batch.
    seen = stats.pair_counts.copy()
    slots: dict[int, list[int]] = {}
    for row, k in zip(U_new, labels, strict=True):
        k = int(k)
        if sizes[k] < BUFFER_PER_CLUSTER:
            buf.append(row)
            lab.append(k)
            sizes[k] += 1
        else:
            j = int(rng.randint(int(seen[k]) + 1))
            if j < BUFFER_PER_CLUSTER:
                if k not in slots:
                    slots[k] = [i for i, lk in enumerate(lab) if lk == k]
                buf[slots[k][j]] = row
        seen[k] += 1
    stats.buffer = np.array(buf).reshape(-1, U_new.shape[1])
    stats.buffer_labels = np.array(lab, dtype=np.intp)


def _replace_cluster(
    stats: Stats, k: int, U: np.ndarray, sub_labels: np.ndarray, scale: float, n_s: int
) -> None:
    """Replace cluster and component `k` by the sub-clusters of its reservoir rows `U`.

    Cluster statistics come from the reservoir rows, scaled by `scale` (the
    cluster's count over its reservoir size; 1 when the reservoir holds all of
    them). The new components share the old component's mass in proportion.
    """
    n_sub = int(sub_labels.max()) + 1
    hard = hard_weights(sub_labels, n_sub)
    counts, means, scatters = group_moments(U, hard)
    mass_share = counts / counts.sum()
    counts, scatters = counts * scale, scatters * scale
    c_mass, c_mean, c_scatter = group_moments(U[:, :n_s], hard)
    c_mass_new = stats.component_masses[k] * mass_share
    c_scatter = c_scatter * (c_mass_new / np.maximum(c_mass, 1e-300))[:, None, None]
    K = stats.K
    new_ids = [k, *range(K, K + n_sub - 1)]
    for name, values in (
        ("pair_counts", counts),
        ("pair_means", means),
        ("pair_scatters", scatters),
        ("component_masses", c_mass_new),
        ("component_means", c_mean),
        ("component_scatters", c_scatter),
    ):
        arr = np.concatenate([getattr(stats, name), values[1:]], axis=0)
        arr[k] = values[0]
        setattr(stats, name, arr)
    rows = np.flatnonzero(stats.buffer_labels == k)
    stats.buffer_labels[rows] = np.asarray(new_ids)[sub_labels]


def _repartition(
    stats: Stats, k: int, params: UpdateParams, rng, proj, n_s: int
) -> np.ndarray | None:
    """Run Algorithm 2 on cluster `k` and its nearest clusters together.

    Used when `k` exceeds ``c_min`` but its own 2-means split would leave a
    side below ``n_min`` (an order effect of streams: clusters grow one batch
    at a time). Applies only when the reservoirs hold every pair of the
    clusters involved, and keeps the result only if it lowers their summed
    squared error ``Σ n_k c_k²``. Returns the map from old to new cluster
    indices (-1: removed), or None when nothing changed.
    """
    P_s, m_s, P_t, m_t = proj
    K = stats.K
    if K < 2:
        return None
    centres = (stats.component_means - m_s) @ P_s.T
    dist = np.linalg.norm(centres - centres[k], axis=1)
    dist[k] = np.inf
    ids = np.array([k, *np.argsort(dist)[: min(N_NEIGHBOURS, K - 1)]])
    sizes = np.bincount(stats.buffer_labels, minlength=K)
    if np.any(sizes[ids] != np.rint(stats.pair_counts[ids])):
        return None
    rows = np.flatnonzero(np.isin(stats.buffer_labels, ids))
    U = stats.buffer[rows]
    sub, n_sub = split_clusters(
        project(U[:, :n_s], m_s, P_s),
        project(U[:, n_s:], m_t, P_t),
        c_min=params.c_min,
        n_min=params.n_min,
        cluster_error_kind=params.cluster_error,
        random_state=rng,
    )
    if n_sub < 2:
        return None
    hard = hard_weights(sub, n_sub)
    counts, means, scatters = group_moments(U, hard)
    kind, reg = params.cluster_error, params.reg
    new_err = cluster_errors_from_moments(
        counts, scatters / counts[:, None, None], P_s, P_t, reg, kind
    )
    old_cov = stats.pair_scatters[ids] / stats.pair_counts[ids, None, None]
    old_err = cluster_errors_from_moments(stats.pair_counts[ids], old_cov, P_s, P_t, reg, kind)
    if np.sum(counts * new_err**2) >= np.sum(stats.pair_counts[ids] * old_err**2):
        return None
    c_mass, c_mean, c_scatter = group_moments(U[:, :n_s], hard)
    c_mass_new = stats.component_masses[ids].sum() * counts / counts.sum()
    c_scatter = c_scatter * (c_mass_new / np.maximum(c_mass, 1e-300))[:, None, None]
    keep = np.ones(K, dtype=bool)
    keep[ids] = False
    _append(stats, (counts, means, scatters), (c_mass_new, c_mean, c_scatter), keep)
    new_index = np.full(K, -1, dtype=np.intp)
    new_index[keep] = np.arange(int(keep.sum()))
    labels = new_index[stats.buffer_labels]
    labels[rows] = int(keep.sum()) + sub
    stats.buffer_labels = labels
    return new_index


def _add_clusters(stats: Stats, U: np.ndarray, sub_labels: np.ndarray, n_s: int) -> list[int]:
    """Append new clusters and components made of the rows `U` (hard memberships)."""
    n_sub = int(sub_labels.max()) + 1
    hard = hard_weights(sub_labels, n_sub)
    first = stats.K
    _append(stats, group_moments(U, hard), group_moments(U[:, :n_s], hard))
    return list(range(first, first + n_sub))


# ---------------------------------------------------------------------------
# The update
# ---------------------------------------------------------------------------
def update(
    stats: Stats,
    gmm,
    pca_source,
    pca_target,
    Xs: np.ndarray,
    Xt: np.ndarray,
    *,
    params: UpdateParams,
    random_state,
) -> Update:
    """Update a fitted LPA with new validated pairs (the rules of ``partial_fit``).

    Update rules, for a batch of ``m`` pairs (``K`` clusters, latent width
    ``d``, pair width ``D = n_source + n_target``):

    1. the moments of all pairs seen are merged with the batch's and, with a
       latent space, both PCAs are refitted from them (``O(m D² + D³)``);
    2. the latent mixture is re-projected from the components' statistics
       (``O(K D³)``) and every new pair is scored against every component
       (``O(m K d²)``);
    3. a pair whose squared Mahalanobis distance to every component exceeds
       the ``1 − NOVELTY_LEVEL`` quantile of χ²(d) is *new territory*. When a
       batch holds at least ``2 n_min`` such pairs (enough for Algorithm 2 to
       split them once), Algorithm 2 runs on them alone and every resulting
       cluster becomes a new local map and a new component whose mixing
       weight is its share of all pairs seen. Fewer are treated as in 4 (their
       nearest component grows towards them, and rule 5 splits it);
    4. every other pair updates the component statistics with its
       responsibilities (one step of stepwise EM: the old pairs'
       responsibilities are not revisited) and the statistics of its most
       responsible cluster (the hard assignment of Sec. III-A), then its
       cluster's reservoir (``O(m K D²)``);
    5. each cluster that received pairs has its error ``c_k`` recomputed from
       its moments (``O(D³)``); if ``c_k > c_min`` and its reservoir holds at
       least ``2 n_min`` pairs, Algorithm 2 runs on the reservoir alone and
       the cluster (and its component) is replaced by the resulting
       sub-clusters (``O(R d)`` a k-means step, ``R <= BUFFER_PER_CLUSTER``).
       If it cannot split, :func:`_repartition` runs Algorithm 2 on it and
       its :data:`N_NEIGHBOURS` nearest clusters together and keeps the
       result if it lowers their ``Σ n_k c_k²``;
    6. the K local maps are rebuilt from the clusters' moments (``O(K D³)``).

    No step touches the pairs of unaffected clusters, so an update costs
    ``O(m K D² + K D³)`` plus the splits of the clusters it reached,
    independent of the number of pairs seen before. `stats` is not modified.
    """
    stats = replace(
        stats,
        **{name: np.array(getattr(stats, name)) for name in ARRAY_FIELDS},
        n_updates=int(stats.n_updates) + 1,
    )
    n_s, n_t = Xs.shape[1], Xt.shape[1]
    n_min = params.n_min
    U_new = np.hstack([Xs, Xt])
    base = check_random_state(random_state).randint(np.iinfo(np.int32).max)
    rng = np.random.RandomState((int(base) + 7919 * stats.n_updates) % (2**31 - 1))

    # 1. global moments and PCAs.
    m = U_new.shape[0]
    batch_mean = U_new.mean(axis=0)
    Y = U_new - batch_mean
    n_all, stats.seen_mean, stats.seen_scatter = merge_moments(
        stats.n_seen, stats.seen_mean, stats.seen_scatter, m, batch_mean, Y.T @ Y
    )
    stats.n_seen = int(n_all)
    if pca_source is not None:
        pca_source = _refreshed_pca(pca_source, stats, slice(0, n_s))
        pca_target = _refreshed_pca(pca_target, stats, slice(n_s, None))
    proj = _projections(pca_source, pca_target, n_s, n_t)
    P_s, m_s, P_t, m_t = proj
    gmm = _mixture(gmm, stats, P_s, m_s, params.reg_covar)

    # 2–3. score the new pairs; a group far from every component is new territory.
    Z_new = project(Xs, m_s, P_s) if pca_source is not None else Xs
    d = Z_new.shape[1]
    novel = _mahalanobis_sq(gmm, Z_new).min(axis=1) > float(chi2.ppf(1.0 - NOVELTY_LEVEL, d))
    labels = np.full(m, -1, dtype=np.intp)
    touched: set[int] = set()
    if np.count_nonzero(novel) >= 2 * n_min:
        idx = np.flatnonzero(novel)
        Zt_lat = U_new[idx, n_s:]
        if pca_target is not None:
            Zt_lat = project(Zt_lat, m_t, P_t)
        sub, _ = split_clusters(
            Z_new[idx],
            Zt_lat,
            c_min=params.c_min,
            n_min=n_min,
            cluster_error_kind=params.cluster_error,
            random_state=rng,
        )
        new_ids = _add_clusters(stats, U_new[idx], sub, n_s)
        labels[idx] = np.asarray(new_ids)[sub]
        touched.update(new_ids)
        stats.buffer = np.vstack([stats.buffer, U_new[idx]])
        stats.buffer_labels = np.concatenate([stats.buffer_labels, labels[idx]])
        gmm = _mixture(gmm, stats, P_s, m_s, params.reg_covar)

    # 4. the other pairs update the statistics of their components and clusters.
    known = np.flatnonzero(labels < 0)
    if known.size:
        log_p = _log_weighted(gmm, Z_new[known])
        resp = np.exp(log_p - log_normaliser(log_p)[:, None])
        hard_k = log_p.argmax(axis=1)
        comp = group_moments(U_new[known, :n_s], resp)
        (stats.component_masses, stats.component_means, stats.component_scatters) = merge_moments(
            stats.component_masses, stats.component_means, stats.component_scatters, *comp
        )
        pair = group_moments(U_new[known], hard_weights(hard_k, stats.K))
        _reservoir_add(stats, U_new[known], hard_k, rng)
        stats.pair_counts, stats.pair_means, stats.pair_scatters = merge_moments(
            stats.pair_counts, stats.pair_means, stats.pair_scatters, *pair
        )
        labels[known] = hard_k
        touched.update(int(k) for k in np.unique(hard_k))

    # 5. split the clusters whose error rose above c_min, or else re-partition
    # their neighbourhood.
    queue = sorted(touched)
    while queue:
        k = queue.pop(0)
        if k < 0:
            continue
        count = stats.pair_counts[k]
        cov = stats.pair_scatters[k] / count
        err = cluster_errors_from_moments(
            count[None], cov[None], P_s, P_t, params.reg, params.cluster_error
        )[0]
        if err <= params.c_min:
            continue
        rows = np.flatnonzero(stats.buffer_labels == k)
        if rows.size >= 2 * n_min:
            U_k = stats.buffer[rows]
            sub, n_sub = split_clusters(
                project(U_k[:, :n_s], m_s, P_s),
                project(U_k[:, n_s:], m_t, P_t),
                c_min=params.c_min,
                n_min=n_min,
                cluster_error_kind=params.cluster_error,
                random_state=rng,
            )
            if n_sub > 1:
                _replace_cluster(stats, k, U_k, sub, float(count) / rows.size, n_s)
                continue
        new_index = _repartition(stats, k, params, rng, proj, n_s)
        if new_index is not None:
            queue = [int(new_index[j]) for j in queue]

    # 6. rebuild the maps, the mixture and the support levels.
    gmm = _mixture(gmm, stats, P_s, m_s, params.reg_covar)
    covs = stats.pair_scatters / stats.pair_counts[:, None, None]
    maps = maps_from_moments(stats.pair_means, covs, n_s, params.reg)
    errors = cluster_errors_from_moments(
        stats.pair_counts, covs, P_s, P_t, params.reg, params.cluster_error
    )
    latent = (lambda X: project(X, m_s, P_s)) if pca_source is not None else (lambda X: X)
    stats.support_quantiles = support_quantiles(gmm, latent(stats.buffer[:, :n_s]))
    # Labels of this batch's pairs under the updated mixture (as MiniBatchKMeans does).
    final = _log_weighted(gmm, latent(Xs)).argmax(axis=1)
    return Update(stats, gmm, pca_source, pca_target, maps, errors, final)
