"""The local maps of LPA (Algorithm 1, steps 5–8) and their mixture (eqs. 9–10).

* :func:`fit_local_maps` — one Procrustes map a cluster, in the original
  space (or between per-cluster PCAs, :func:`fit_local_projected_maps`);
* :func:`maps_from_moments` — the same maps from the clusters' moments;
* :func:`fold` — maps of a shared space folded into maps of the original
  spaces; :func:`shrink` — maps blended towards the global PA;
* :func:`keep_top` and :func:`mix` — the prediction of eq. 10 for a block.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .._linalg import ProcrustesResult, fit_procrustes, procrustes_from_moments
from .._projection import Projection, compose, fit_projection, project, stack
from ._kernels import mix_local_maps


class LocalMaps(NamedTuple):
    """K stacked Procrustes maps; field ``name`` is the estimator's attribute ``name_``."""

    means_source: np.ndarray  # (K, n_source)
    whitening_source: np.ndarray  # (K, n_source, n_source)
    means_target: np.ndarray  # (K, n_target)
    whitening_target: np.ndarray  # (K, n_target, n_target)
    dewhitening_target: np.ndarray  # (K, n_target, n_target)
    A: np.ndarray  # (K, n_target, n_source)
    coef: np.ndarray  # (K, n_target, n_source)
    intercept: np.ndarray  # (K, n_target)


def groups(labels: np.ndarray, K: int) -> list[np.ndarray]:
    """Row indices of each cluster ``0 .. K-1`` (in increasing row order)."""
    order = np.argsort(labels, kind="stable")
    bounds = np.cumsum(np.bincount(labels, minlength=K))[:-1]
    return np.split(order, bounds)


def _stacked(fits: list[ProcrustesResult], coef=None, intercept=None) -> LocalMaps:
    return LocalMaps(
        np.stack([f.source.mean for f in fits]),
        np.stack([f.source.whitening for f in fits]),
        np.stack([f.target.mean for f in fits]),
        np.stack([f.target.whitening for f in fits]),
        np.stack([f.target.dewhitening for f in fits]),
        np.stack([f.A for f in fits]),
        np.stack([f.coef for f in fits]) if coef is None else coef,
        np.stack([f.intercept for f in fits]) if intercept is None else intercept,
    )


def fit_local_maps(
    X_source: np.ndarray, X_target: np.ndarray, clusters: list[np.ndarray], reg: float
) -> LocalMaps:
    """One Procrustes map per cluster in the original space (steps 5–8), stacked over K."""
    return _stacked([fit_procrustes(X_source[idx], X_target[idx], reg) for idx in clusters])


def maps_from_moments(means: np.ndarray, covs: np.ndarray, n_source: int, reg: float) -> LocalMaps:
    """The maps of :func:`fit_local_maps` from the clusters' joint means and covariances."""
    fit = procrustes_from_moments(means, covs, n_source, reg)
    return LocalMaps(
        fit.source.mean,
        fit.source.whitening,
        fit.target.mean,
        fit.target.whitening,
        fit.target.dewhitening,
        fit.A,
        fit.coef,
        fit.intercept,
    )


def fold(maps: LocalMaps, source: Projection, target: Projection) -> LocalMaps:
    """Maps between shared coordinates as maps of the original rows (``coef`` and ``intercept``)."""
    coef, intercept = compose(maps.coef, maps.intercept, source, target)
    return maps._replace(coef=coef, intercept=intercept)


def fit_local_projected_maps(
    X_source: np.ndarray,
    X_target: np.ndarray,
    clusters: list[np.ndarray],
    shared_dim: int,
    reg: float,
) -> tuple[LocalMaps, Projection, Projection]:
    """One local PCA per side and one PA between them for every cluster (``projection='local'``).

    A robot's rows ``[theta, x]`` lie on a manifold of the dimension of its
    joint space, so locally far fewer than ``width`` directions carry
    variance; a local PCA keeps those, where a global one must keep the
    directions of largest variance over the whole workspace.

    Returns
    -------
    maps : LocalMaps
        The per-cluster PA parameters in the local coordinates, with ``coef``
        and ``intercept`` folded back to the original widths.
    source, target : Projection
        The stacked local projections, shapes (K, width) and (K, J, width).
    """
    fits, sources, targets = [], [], []
    for idx in clusters:
        src = fit_projection(X_source[idx], shared_dim)
        tgt = fit_projection(X_target[idx], shared_dim)
        fits.append(
            fit_procrustes(
                project(X_source[idx], src.mean, src.components),
                project(X_target[idx], tgt.mean, tgt.components),
                reg,
            )
        )
        sources.append(src)
        targets.append(tgt)
    source, target = stack(sources), stack(targets)
    coef, intercept = compose(
        np.stack([f.coef for f in fits]), np.stack([f.intercept for f in fits]), source, target
    )
    return _stacked(fits, coef, intercept), source, target


def shrink(
    maps: LocalMaps, counts: np.ndarray, glob: ProcrustesResult, tau: float
) -> tuple[LocalMaps, np.ndarray]:
    """Blend every local map towards the global PA `glob`: ``w_k f_k + (1 − w_k) f_PA``.

    ``w_k = N_k / (N_k + tau)``. Blending affine maps blends ``coef`` and
    ``intercept``; the whitening arrays and ``A`` stay those of the unblended
    maps. Returns the blended maps and the ``w_k``.
    """
    w = counts / (counts + tau)
    coef = w[:, None, None] * maps.coef + (1 - w)[:, None, None] * glob.coef[None]
    intercept = w[:, None] * maps.intercept + (1 - w)[:, None] * glob.intercept[None]
    return maps._replace(coef=coef, intercept=intercept), w


def keep_top(log_p: np.ndarray, n_components: int | None) -> np.ndarray:
    """Set all but each row's `n_components` largest entries to −inf (Sec. III-C), in place."""
    K = log_p.shape[1]
    if n_components is not None and n_components < K:
        drop = np.argpartition(log_p, K - n_components, axis=1)[:, : K - n_components]
        np.put_along_axis(log_p, drop, -np.inf, axis=1)
    return log_p


def mix(
    X: np.ndarray, log_p: np.ndarray, coef: np.ndarray, intercept: np.ndarray, out: np.ndarray
) -> None:
    """``out = Σ_k γ_k (coef_k x + intercept_k)`` (eq. 10) for a block, γ from `log_p` (eq. 9).

    For each row only the components with a non-negligible responsibility are
    visited (compiled loop, no (n, K, d) scratch).
    """
    mix_local_maps(X, log_p, coef, intercept, out)
