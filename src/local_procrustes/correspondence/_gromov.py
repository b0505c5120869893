"""Gromov–Wasserstein starts of the unpaired pairing (:func:`~.unpaired.pair_unpaired`).

Both clouds are summarised by k-means anchors; the couplings between the anchors that
start the alternation come from POT (``ot.emd`` on principal coordinates, then
``ot.gromov.gromov_wasserstein``), of the optional extra ``correspondence``.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from scipy.spatial.distance import cdist
from sklearn.cluster import KMeans

from ._refinement import Cloud

__all__ = ["Anchors", "gromov", "starting_couplings"]


def _ot():
    """POT, or an ImportError that names the extra which installs it."""
    try:
        import ot
    except ImportError as err:
        raise ImportError(
            "pair_unpaired needs POT (package 'pot'), of the optional extra 'correspondence': "
            "pip install 'local-procrustes[correspondence]'"
        ) from err
    return ot


def _anchors(cloud: Cloud, k: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """k-means centres of the standardised rows and their masses (all rows if there are few)."""
    n = cloud.Z.shape[0]
    if n <= k:
        return cloud.Z.copy(), np.full(n, 1.0 / n)
    km = KMeans(n_clusters=k, n_init=1, max_iter=50, random_state=seed).fit(cloud.Z)
    mass = np.bincount(km.labels_, minlength=k).astype(np.float64)
    keep = mass > 0
    return km.cluster_centers_[keep], mass[keep] / mass[keep].sum()


def _principal_coordinates(Z: np.ndarray, w: np.ndarray, r: int) -> np.ndarray:
    """Weighted principal coordinates of the anchors, each axis scaled to unit variance."""
    centred = Z - w @ Z
    cov = (centred * w[:, None]).T @ centred
    vals, vecs = np.linalg.eigh(cov)
    order = np.argsort(vals)[::-1][:r]
    coords = centred @ vecs[:, order]
    return coords / np.sqrt(np.maximum(vals[order], 1e-300))


def starting_couplings(As, ps, At, pt, n_axes: int) -> list[np.ndarray | None]:
    """The independent coupling (None), then exact OT couplings of the clouds' principal
    coordinates under every order and sign of the first `n_axes` axes.

    Principal axes of similar variance come out in either order, and an axis has no sign:
    each of the ``n_axes! 2**n_axes`` choices is a different guess at the alignment.
    """
    ot = _ot()

    starts: list[np.ndarray | None] = [None]
    r = min(n_axes, As.shape[1], At.shape[1], As.shape[0] - 1, At.shape[0] - 1)
    if r < 1:
        return starts
    Ps, Pt = _principal_coordinates(As, ps, r), _principal_coordinates(At, pt, r)
    for order in itertools.permutations(range(r)):
        for code in range(2**r):
            signs = np.array([-1.0 if (code >> b) & 1 else 1.0 for b in range(r)])
            M = cdist(Ps[:, list(order)] * signs, Pt, "sqeuclidean")
            starts.append(ot.emd(ps, pt, M))
    return starts


def gromov(As, ps, At, pt, G0, max_iter: int) -> tuple[np.ndarray, float]:
    ot = _ot()

    C1, C2 = cdist(As, As), cdist(At, At)
    C1 /= C1.mean()
    C2 /= C2.mean()
    G, log = ot.gromov.gromov_wasserstein(
        C1, C2, ps, pt, "square_loss", G0=G0, log=True, max_iter=max_iter
    )
    return np.asarray(G), float(log["gw_dist"])


@dataclass(frozen=True)
class Anchors:
    """k-means anchors of both clouds (standardised), their masses and raw coordinates."""

    As: np.ndarray
    ps: np.ndarray
    At: np.ndarray
    pt: np.ndarray
    As_raw: np.ndarray
    At_raw: np.ndarray

    @classmethod
    def of(cls, source: Cloud, target: Cloud, k: int, seed: int) -> Anchors:
        As, ps = _anchors(source, k, seed)
        At, pt = _anchors(target, k, seed + 1)
        return cls(As, ps, At, pt, As * source.scale + source.mean, At * target.scale + target.mean)

    def pairs(self, G: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rows paired by an anchor coupling: each source anchor, its coupled barycentre."""
        mass = G.sum(axis=1)
        ok = mass > 0
        return self.As_raw[ok], (G[ok] @ self.At_raw) / mass[ok, None]
