"""Checks of LocalProcrustes' parameters and of its input, with messages that say what to pass."""

from __future__ import annotations

import numpy as np

from .._projection import check_shared_dim, check_shared_params
from .._validation import check_choice, check_int, check_n_features, check_paired, check_real
from ._split import CLUSTER_ERRORS


def check_params(est) -> None:
    """Type and range checks of the constructor values of `est` (before the data are known)."""
    check_mixture_params(est)
    check_shared_params(est.shared_dim, est.projection)
    check_real(est.shrinkage, "shrinkage", low=0.0)


def check_mixture_params(est) -> None:
    """The checks of the parameters of Algorithms 1-2 and of the mixture (eqs. 6-10)."""
    check_int(est.latent_dim, "latent_dim", low=1, allow_none=True)
    check_real(est.c_min, "c_min", low=0.0, allow_inf=True)
    check_int(est.n_min, "n_min", low=1, allow_none=True)
    check_int(est.n_init, "n_init", low=1)
    check_choice(est.cluster_error, "cluster_error", CLUSTER_ERRORS)
    check_int(est.n_components_predict, "n_components_predict", low=1, allow_none=True)
    check_real(est.reg, "reg", low=0.0, low_inclusive=False, high=1.0)
    check_real(est.reg_covar, "reg_covar", low=0.0)
    check_int(est.max_iter, "max_iter", low=0)
    check_real(est.tol, "tol", low=0.0)


def resolve_n_min(est, n_rows: int, n_source: int, n_target: int) -> int:
    """The effective `n_min` of `est`, after checking it and the widths against the data."""
    n_min = n_source if est.n_min is None else est.n_min
    if n_min < n_source:
        raise ValueError(
            f"n_min must be at least the width of the source rows ({n_source}), so that "
            f"every local PA is determined; got n_min={n_min}."
        )
    if n_rows < n_min:
        raise ValueError(
            f"LocalProcrustes needs at least n_min = {n_min} row pairs; got "
            f"n_samples = {n_rows}. Pass more pairs or lower n_min (not below {n_source})."
        )
    if est.latent_dim is not None and est.latent_dim > min(n_source, n_target):
        raise ValueError(
            f"latent_dim must be between 1 and min(n_source, n_target) = "
            f"{min(n_source, n_target)}; got latent_dim={est.latent_dim}."
        )
    if est.shared_dim is not None:
        check_shared_dim(est.shared_dim, n_source, n_target)
        if est.latent_dim is not None and est.latent_dim > est.shared_dim:
            raise ValueError(
                "latent_dim is a PCA of the shared space, so it must be at most "
                f"shared_dim = {est.shared_dim}; got latent_dim={est.latent_dim}."
            )
    return n_min


def check_update(est, X_source, X_target, stat_fields) -> tuple[np.ndarray, np.ndarray]:
    """Validate a ``partial_fit`` batch against the fitted `est`; return the float arrays."""
    name = type(est).__name__
    Xs, Xt, target_1d = check_paired(X_source, X_target, min_rows=1)
    check_n_features(Xs, est.n_features_in_, name)
    if Xt.shape[1] != est.n_targets_ or target_1d != est._target_1d:
        raise ValueError(
            f"X_target has {Xt.shape[1]} columns, but {name} was fitted on "
            f"{est.n_targets_}: pass target rows with the same columns as at fit time."
        )
    if est.shared_dim is not None:
        raise ValueError(
            f"partial_fit updates a {name} in the original spaces; with shared_dim set it "
            "is not supported: refit on all pairs instead"
        )
    if not all(hasattr(est, f"{f}_") for f in stat_fields):
        raise ValueError(
            f"this {name} has no incremental statistics (it was loaded from a file "
            "saved without them); fit it again before calling partial_fit"
        )
    return Xs, Xt
