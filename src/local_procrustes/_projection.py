"""Shared-width projections: mappings between sides of different widths (issue 7).

The paper assumes both datasets already live in spaces of the same width J
(Sec. II: "we assume that, if required, the datasets have already been mapped
into this latent space"; Bocsi et al. 2013 do it with a dimensionality
reduction). This module supplies that step for :class:`~local_procrustes.Procrustes`
and :class:`~local_procrustes.LocalProcrustes` (parameter ``shared_dim=J``):

* each side is reduced to J dimensions by its own PCA, fitted on the paired
  rows: ``u = W (z − m)`` with ``W`` of shape (J, width), orthonormal rows;
* the (local) Procrustes maps (eqs. 1–5) act between the J-dimensional sides;
* a prediction is brought back to the target's full width by the target
  side's inverse projection ``z = m + Wᵀ u``.

Every step is affine, so a map fitted in the shared space folds into one
affine map of the original spaces (:func:`compose`), and prediction costs
exactly what it costs without a shared space. With ``J = width`` on both
sides the projections are rotations, which the whitening of PA absorbs: the
maps equal those without a shared space up to rounding.

The module also holds :func:`project`, the one affine projection
``(X − mean) @ componentsᵀ`` that every latent space of the package uses, and
the (de)serialisation of projections.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from sklearn.decomposition import PCA

from ._validation import check_choice, check_int

PROJECTIONS = ("global", "local")

SIDES = ("source", "target")


class Projection(NamedTuple):
    """An orthonormal PCA projection ``u = (z − mean) @ components.T`` of one side."""

    mean: np.ndarray  # (width,) or (K, width)
    components: np.ndarray  # (J, width) or (K, J, width)
    explained_variance_ratio: np.ndarray  # (J,) or (K, J)


# -- validation -----------------------------------------------------------------------------------
def check_shared_params(shared_dim, projection: str | None = None) -> None:
    """Type and range checks of the constructor values (before the widths are known)."""
    check_int(shared_dim, "shared_dim", low=1, allow_none=True)
    if projection is not None:
        check_choice(projection, "projection", PROJECTIONS)


def check_shared_dim(shared_dim: int, n_source: int, n_target: int) -> None:
    """``1 <= shared_dim <= min(n_source, n_target)``, with a message saying why.

    Raises
    ------
    ValueError
        If `shared_dim` exceeds the width of either side.
    """
    limit = min(n_source, n_target)
    if shared_dim > limit:
        raise ValueError(
            f"shared_dim must be between 1 and min(n_source, n_target) = {limit} (the "
            f"source rows have {n_source} columns, the target rows {n_target}); got "
            f"shared_dim={shared_dim}. Each side is reduced to shared_dim dimensions by "
            "PCA, which cannot produce more dimensions than a side has."
        )


# -- projections ----------------------------------------------------------------------------------
def project(X: np.ndarray, mean: np.ndarray, components: np.ndarray) -> np.ndarray:
    """Latent coordinates ``(X − mean) @ componentsᵀ`` of rows (a PCA's ``transform``)."""
    return (X - mean) @ components.T


def fit_projection(X: np.ndarray, shared_dim: int) -> Projection:
    """PCA of `X` to `shared_dim` dimensions (scikit-learn's `PCA`, full SVD).

    Parameters
    ----------
    X : ndarray of shape (n_samples, width)
        Rows of one side (``n_samples >= 1``).
    shared_dim : int
        Number J of components, ``1 <= J <= width``.

    Returns
    -------
    Projection
        With fewer rows than J the missing components are completed to an
        orthonormal basis (they carry no variance of `X`).
    """
    n, width = X.shape
    k = min(shared_dim, n, width)
    pca = PCA(n_components=k, svd_solver="full").fit(X)
    components = pca.components_
    ratio = pca.explained_variance_ratio_
    if not np.all(np.isfinite(ratio)):  # constant data: 0/0
        ratio = np.zeros_like(ratio)
    if k < shared_dim:
        components = _complete_basis(components, shared_dim)
        ratio = np.concatenate([ratio, np.zeros(shared_dim - k)])
    return Projection(pca.mean_, components, ratio)


def _complete_basis(components: np.ndarray, J: int) -> np.ndarray:
    """Append orthonormal rows to `components` until it has `J` of them."""
    width = components.shape[1]
    q, _ = np.linalg.qr(np.vstack([components, np.eye(width)]).T)
    extra = q[:, components.shape[0] : J].T
    return np.vstack([components, extra])


def stack(projections: list[Projection]) -> Projection:
    """One Projection whose fields stack those of `projections` (one a cluster)."""
    return Projection(*(np.stack(parts) for parts in zip(*projections, strict=True)))


def compose(coef: np.ndarray, intercept: np.ndarray, src: Projection, tgt: Projection):
    """Fold affine maps of the shared space into maps of the original spaces.

    ``z_t = m_t + W_tᵀ (coef u_s + intercept)`` with ``u_s = W_s (z_s − m_s)``:
    ``coef_full = W_tᵀ coef W_s``, ``intercept_full = m_t + W_tᵀ (intercept − coef W_s m_s)``.
    Works for one map (coef (J, J), projections (J, width)) and for K stacked
    maps with one projection each (coef (K, J, J), projections (K, J, width)) or
    one shared projection for all.

    Returns
    -------
    coef_full : ndarray of shape ([K,] n_target, n_source)
    intercept_full : ndarray of shape ([K,] n_target)
    """
    Wt_T = np.swapaxes(tgt.components, -1, -2)
    coef_full = Wt_T @ coef @ src.components
    shift = intercept - np.einsum("...ij,...j->...i", coef @ src.components, src.mean)
    intercept_full = tgt.mean + np.einsum("...ij,...j->...i", Wt_T, shift)
    return coef_full, intercept_full


# -- persistence ----------------------------------------------------------------------------------
def projections_state(
    projections: dict[str, tuple[Projection, Projection] | None],
) -> tuple[dict | None, dict[str, np.ndarray]]:
    """JSON state and arrays of ``{kind: (source, target)}`` (None without a shared space).

    `kind` is ``'shared'`` (the global projections) or ``'local'`` (the
    per-cluster ones); a kind whose value is None is left out.
    """
    kinds = [kind for kind, pair in projections.items() if pair is not None]
    if "shared" not in kinds:
        return None, {}
    arrays = {}
    for kind in kinds:
        for side, proj in zip(SIDES, projections[kind], strict=True):
            for field, value in proj._asdict().items():
                arrays[f"{kind}_{side}.{field}"] = value
    return {"kinds": kinds}, arrays


def projections_from_state(
    state: dict | None, arrays, n_source: int, n_target: int
) -> tuple[dict[str, tuple[Projection, Projection]], int | None]:
    """Inverse of :func:`projections_state`: ``({kind: (source, target)}, J)`` (J None without).

    Raises
    ------
    ValueError
        If the stored projections do not match the stored widths.
    """
    if state is None:
        return {}, None
    out = {}
    J = None
    for kind in state["kinds"]:
        pair = []
        for side, width in zip(SIDES, (n_source, n_target), strict=True):
            proj = Projection(
                *(
                    np.asarray(arrays[f"{kind}_{side}.{field}"], dtype=np.float64)
                    for field in Projection._fields
                )
            )
            if proj.components.shape[-1] != width or proj.mean.shape[-1] != width:
                raise ValueError(f"the {kind} {side} projection does not match the stored widths")
            J = proj.components.shape[-2] if J is None else J
            if proj.components.shape[-2] != J:
                raise ValueError(f"the {kind} {side} projection has the wrong shared width")
            pair.append(proj)
        out[kind] = tuple(pair)
    return out, J
