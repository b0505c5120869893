"""Linear Procrustes Analysis (PA), Sec. II-A of Makondo et al. (2015).

The building block of Local Procrustes Analysis: centre and whiten both sides
of the paired data (eqs. 1–2), fit the linear map between the whitened sides
that minimises the expected squared error (eqs. 3–4), and map new points back
into the target's original coordinates. The solver is the package's one,
:func:`local_procrustes._linalg.fit_procrustes` (re-exported here); this
module adds the estimator and the shared-width variant (``shared_dim``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ._linalg import ProcrustesResult, WhiteningResult, fit_procrustes, whiten
from ._mapping import MappingEstimator, register_mapping
from ._projection import (
    Projection,
    check_shared_dim,
    check_shared_params,
    compose,
    fit_projection,
    project,
    projections_from_state,
    projections_state,
)
from ._validation import check_real

__all__ = [
    "Procrustes",
    "ProcrustesResult",
    "SharedProcrustesFit",
    "WhiteningResult",
    "fit_procrustes",
    "fit_shared_procrustes",
    "whiten",
]


class SharedProcrustesFit(NamedTuple):
    """A Procrustes map fitted in the shared space, with its projections."""

    fit: ProcrustesResult  # in the shared space
    source: Projection
    target: Projection
    coef: np.ndarray
    intercept: np.ndarray


def fit_shared_procrustes(
    X_source: np.ndarray, X_target: np.ndarray, shared_dim: int, reg: float
) -> SharedProcrustesFit:
    """PA between the PCA projections of both sides, folded back to the original widths."""
    src = fit_projection(X_source, shared_dim)
    tgt = fit_projection(X_target, shared_dim)
    fit = fit_procrustes(
        project(X_source, src.mean, src.components),
        project(X_target, tgt.mean, tgt.components),
        reg,
    )
    coef, intercept = compose(fit.coef, fit.intercept, src, tgt)
    return SharedProcrustesFit(fit, src, tgt, coef, intercept)


class Procrustes(MappingEstimator):
    """Linear Procrustes Analysis between row-paired source and target data.

    Each side is centred and whitened (eqs. 1–2), the whitened sides are
    aligned by the least-squares linear map ``A`` (eqs. 3–5, with the factor
    order of eq. 5 corrected), and a source point is mapped as
    ``ẑ_t = B_t⁻¹ A B_s (z_s − ω_s) + ω_t``.

    At full rank this is exactly affine least-squares regression of the target
    on the source (the whitening of the target cancels); the eigenvalue floor
    only matters for rank-deficient data, where the map is the minimum-norm
    least-squares solution on the directions the data span.

    Parameters
    ----------
    reg : float, default=1e-12
        Relative floor on the covariance eigenvalues used for whitening:
        eigenvalues below ``reg * max_eigenvalue`` are raised to it.
    shared_dim : int or None, default=None
        Width J of a shared latent space for sides of different widths: each
        side is reduced to J dimensions by its own PCA (fitted on the pairs),
        the map ``A`` (J × J, as in Sec. II-A) acts between them, and
        predictions return to the target's full width through the target
        PCA's inverse. Must be in ``1 .. min(n_source, n_target)``. None maps
        the original spaces directly (the paper's setting).

    Attributes
    ----------
    mean_source_, mean_target_ : ndarray of shape (n_source,), (n_target,)
        The means ω_s and ω_t (eqs. 1–2); with `shared_dim`, of the shared
        coordinates (shape (J,)), as are the whitening matrices and ``A_``.
    shared_projection_source_, shared_projection_target_ : Projection or None
        With `shared_dim`: each side's PCA (``mean``, ``components`` of shape
        (J, width), ``explained_variance_ratio``); None without.
    whitening_source_, whitening_target_ : ndarray
        The whitening matrices B_s and B_t (eqs. 1–2).
    dewhitening_target_ : ndarray of shape (n_target, n_target)
        B_t⁻¹, which maps whitened target points back.
    A_ : ndarray of shape (n_target, n_source)
        The map between the whitened spaces (eq. 5, corrected).
    coef_, intercept_ : ndarray
        The composed affine map, ``predict(X) = X @ coef_.T + intercept_``.
    n_features_in_ : int
        Width of the source rows.
    n_targets_ : int
        Width of the target rows.

    Examples
    --------
    >>> import numpy as np
    >>> from local_procrustes import Procrustes
    >>> rng = np.random.default_rng(0)
    >>> Xs = rng.normal(size=(50, 3))
    >>> Xt = Xs @ rng.normal(size=(3, 3)) + 1.0
    >>> pa = Procrustes().fit(Xs, Xt)
    >>> bool(np.allclose(pa.predict(Xs), Xt))
    True
    """

    def __init__(self, reg: float = 1e-12, shared_dim: int | None = None):
        self.reg = reg
        self.shared_dim = shared_dim

    def _validate_params(self) -> None:
        check_real(self.reg, "reg", low=0.0, low_inclusive=False, high=1.0)
        check_shared_params(self.shared_dim)

    def _min_pairs(self, n_source: int, n_target: int) -> int:
        # An affine map of n_source inputs has n_source + 1 unknowns a target column:
        # fewer pairs leave it undetermined (the minimum-norm solution is then arbitrary).
        return (self.shared_dim or n_source) + 1

    def _fit(self, Xs: np.ndarray, Xt: np.ndarray) -> None:
        self.shared_projection_source_ = self.shared_projection_target_ = None
        if self.shared_dim is None:
            result = fit_procrustes(Xs, Xt, self.reg)
        else:
            check_shared_dim(self.shared_dim, Xs.shape[1], Xt.shape[1])
            shared = fit_shared_procrustes(Xs, Xt, self.shared_dim, self.reg)
            result = shared.fit._replace(coef=shared.coef, intercept=shared.intercept)
            self.shared_projection_source_ = shared.source
            self.shared_projection_target_ = shared.target
        self.mean_source_ = result.source.mean
        self.whitening_source_ = result.source.whitening
        self.mean_target_ = result.target.mean
        self.whitening_target_ = result.target.whitening
        self.dewhitening_target_ = result.target.dewhitening
        self.A_ = result.A
        self.coef_ = result.coef
        self.intercept_ = result.intercept

    def _predict(self, X: np.ndarray) -> np.ndarray:
        return X @ self.coef_.T + self.intercept_

    def _describe(self) -> dict:
        return {"map": "one affine map (PA)"}

    # -- persistence hooks (see _serialization.SerializableMixin) ---------------
    _ARRAYS = (
        "mean_source_",
        "whitening_source_",
        "mean_target_",
        "whitening_target_",
        "dewhitening_target_",
        "A_",
        "coef_",
        "intercept_",
    )

    def _state(self):
        arrays = {name: getattr(self, name) for name in self._ARRAYS}
        shared = None
        if self.shared_projection_source_ is not None:
            shared = (self.shared_projection_source_, self.shared_projection_target_)
        state = {}
        state["shared"], shared_arrays = projections_state({"shared": shared})
        arrays.update(shared_arrays)
        return state, arrays

    def _load_state(self, state, arrays):
        for name in self._ARRAYS:
            setattr(self, name, np.asarray(arrays[name], dtype=np.float64))
        if self.coef_.shape != (self.n_targets_, self.n_features_in_):
            raise ValueError("coef_ does not match the stored widths")
        projections, _ = projections_from_state(
            state.get("shared"), arrays, self.n_features_in_, self.n_targets_
        )
        self.shared_projection_source_, self.shared_projection_target_ = projections.get(
            "shared", (None, None)
        )


@register_mapping("pa", "linear Procrustes Analysis (Bocsi et al. 2013): one affine map")
def _make_pa(width, random_state, **params) -> Procrustes:
    return Procrustes(**params)
