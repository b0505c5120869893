"""What a LocalProcrustes model file holds, and how it is read back.

:func:`model_state` reads a fitted estimator into the JSON state and the
arrays of the safe format (``_serialization.py``); :func:`restored_attributes`
turns them back into the fitted attributes, checking every shape, and returns
them for the estimator to store. The layout is that of the files written
since the format's version 1 (``tests/data/legacy_*.npz`` holds such files).
"""

from __future__ import annotations

import numpy as np
from sklearn.decomposition import PCA

from .._projection import projections_from_state, projections_state
from ._incremental import ARRAY_FIELDS
from ._maps import LocalMaps
from ._mixture import SUPPORT_GRID, mixture_from_state, mixture_state

MAP_ARRAYS = (*(f"{name}_" for name in LocalMaps._fields), "cluster_errors_")
PCA_ARRAYS = (
    "components_",
    "mean_",
    "explained_variance_",
    "explained_variance_ratio_",
    "singular_values_",
)


def model_state(est) -> tuple[dict, dict[str, np.ndarray]]:
    """JSON state and arrays of a fitted LocalProcrustes `est` (read only)."""
    state = {
        "n_features_in_": est.n_features_in_,
        "n_targets_": est.n_targets_,
        "target_1d": est._target_1d,
        "n_clusters_": est.n_clusters_,
        "n_dropped_components_": est.n_dropped_components_,
        "pca": None,
    }
    arrays = {name: getattr(est, name) for name in MAP_ARRAYS}
    arrays["labels_"] = est.labels_
    projections = {"shared": None, "local": None}
    if est.shared_projection_source_ is not None:
        projections["shared"] = (est.shared_projection_source_, est.shared_projection_target_)
    if getattr(est, "local_projection_source_", None) is not None:
        projections["local"] = (est.local_projection_source_, est.local_projection_target_)
    state["shared"], shared_arrays = projections_state(projections)
    arrays.update(shared_arrays)
    state["gmm"], gmm_arrays = mixture_state(est.gmm_)
    arrays.update(gmm_arrays)
    if est.pca_ is not None:
        state["pca"] = {}
        for side, pca in (("source", est.pca_), ("target", est.pca_target_)):
            state["pca"][side] = {
                "n_samples_": int(pca.n_samples_),
                "noise_variance_": float(pca.noise_variance_),
            }
            arrays.update({f"pca_{side}.{name}": getattr(pca, name) for name in PCA_ARRAYS})
    if all(hasattr(est, f"{name}_") for name in ARRAY_FIELDS):
        state["stats"] = {"n_seen_": int(est.n_seen_), "n_updates_": int(est.n_updates_)}
        arrays.update({f"stats.{name}_": getattr(est, f"{name}_") for name in ARRAY_FIELDS})
    else:
        state["stats"] = None
    return state, arrays


def _stats_attributes(stats_state, arrays, K, n_source, n_target, shared) -> dict:
    """The incremental statistics of a file (none for files saved without them)."""
    if stats_state is None:
        return {}
    out = {}
    for name in ARRAY_FIELDS:
        value = np.asarray(arrays[f"stats.{name}_"])
        out[f"{name}_"] = value.astype(np.intp if name == "buffer_labels" else np.float64)
    out["n_seen_"] = int(stats_state["n_seen_"])
    out["n_updates_"] = int(stats_state["n_updates_"])
    # Widths of the space the statistics live in: the original rows, or the
    # shared space of a model with ``shared_dim``.
    n_s, D = out["component_means_"].shape[-1], out["pair_means_"].shape[-1]
    if not shared and (n_s, D) != (n_source, n_source + n_target):
        raise ValueError("the incremental statistics do not match the widths")
    expected = {
        "pair_counts_": (K,),
        "pair_means_": (K, D),
        "pair_scatters_": (K, D, D),
        "component_masses_": (K,),
        "component_means_": (K, n_s),
        "component_scatters_": (K, n_s, n_s),
        "seen_mean_": (D,),
        "seen_scatter_": (D, D),
        "support_quantiles_": (SUPPORT_GRID.size,),
    }
    for name, shape in expected.items():
        if out[name].shape != shape:
            raise ValueError(f"the incremental statistic {name} does not match K and the widths")
    if out["buffer_"].ndim != 2 or out["buffer_"].shape[1] != D:
        raise ValueError("the stored reservoir of pairs does not match the widths")
    if out["buffer_labels_"].shape != (out["buffer_"].shape[0],):
        raise ValueError("the stored reservoir labels do not match the reservoir")
    return out


def restored_attributes(est, state: dict, arrays: dict[str, np.ndarray]) -> dict:
    """The fitted attributes of a file written by :func:`model_state`, checked.

    `est` supplies the constructor parameters only.

    Raises
    ------
    ValueError, KeyError
        If the file's arrays and state are inconsistent.
    """
    out = {
        "n_features_in_": int(state["n_features_in_"]),
        "n_targets_": int(state["n_targets_"]),
        "_target_1d": bool(state["target_1d"]),
        "n_clusters_": int(state["n_clusters_"]),
        "n_dropped_components_": int(state["n_dropped_components_"]),
    }
    for name in MAP_ARRAYS:
        out[name] = np.asarray(arrays[name], dtype=np.float64)
    out["labels_"] = np.asarray(arrays["labels_"], dtype=np.intp)
    K, n_s, n_t = out["n_clusters_"], out["n_features_in_"], out["n_targets_"]
    if out["coef_"].shape != (K, n_t, n_s) or out["intercept_"].shape != (K, n_t):
        raise ValueError("the local maps do not match the stored widths and K")
    out.update(
        _stats_attributes(state.get("stats"), arrays, K, n_s, n_t, est.shared_dim is not None)
    )
    projections, J = projections_from_state(state.get("shared"), arrays, n_s, n_t)
    for kind in ("shared", "local"):
        src, tgt = projections.get(kind, (None, None))
        out[f"{kind}_projection_source_"] = src
        out[f"{kind}_projection_target_"] = tgt
    # The mixture and latent PCA live in the shared space when there is one.
    w_s, w_t = (n_s, n_t) if J is None else (J, J)

    gmm = mixture_from_state(
        state["gmm"], arrays, K, tol=est.tol, reg_covar=est.reg_covar, max_iter=est.max_iter
    )
    out["gmm_"] = gmm
    out["n_iter_"] = gmm.n_iter_
    d = gmm.n_features_in_
    if state["pca"] is None:
        if d != w_s:
            raise ValueError("the mixture width does not match the source width")
        out["pca_"] = out["pca_target_"] = None
        return out
    for side, width, attr in (("source", w_s, "pca_"), ("target", w_t, "pca_target_")):
        pca = PCA(n_components=est.latent_dim, svd_solver="full")
        for name in PCA_ARRAYS:
            setattr(pca, name, np.asarray(arrays[f"pca_{side}.{name}"], dtype=np.float64))
        if pca.components_.shape != (d, width):
            raise ValueError(f"the {side} PCA does not match the stored widths")
        pca.n_components_ = d
        pca.n_features_in_ = width
        pca.n_samples_ = int(state["pca"][side]["n_samples_"])
        pca.noise_variance_ = float(state["pca"][side]["noise_variance_"])
        out[attr] = pca
    return out
