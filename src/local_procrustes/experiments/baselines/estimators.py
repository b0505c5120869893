"""The mappings and learners the baselines study compares with PA and LPA.

* :func:`make_mapping` — the source-vector -> target-vector mappings compared with
  PA/LPA on the same pairs: Gaussian mixture regression (:class:`GMRRegressor`,
  built on the ``gmr`` package from a scikit-learn ``GaussianMixture``), a GP with
  an ARD RBF kernel, kernel ridge, k-NN and a small MLP.
* :func:`make_learner` — the forward-kinematics learners (LWPR, GP, k-NN, MLP)
  trained with or without transferred data.
"""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.compose import TransformedTargetRegressor
from sklearn.kernel_ridge import KernelRidge
from sklearn.mixture import GaussianMixture
from sklearn.model_selection import GridSearchCV, KFold
from sklearn.neighbors import KNeighborsRegressor
from sklearn.neural_network import MLPRegressor
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.utils.validation import check_is_fitted, validate_data

from ..._validation import check_choice, check_int, check_real
from ...mappings import make_mapping as _registered
from ...models.adapters import make_gp
from ...transfer import make_learner as _transfer_learner

MAPPINGS = ("pa", "lpa", "lpa_paper", "gmr", "gp", "krr", "knn", "mlp")
LEARNERS = ("lwpr", "gp", "knn", "mlp")

__all__ = ["LEARNERS", "MAPPINGS", "GMRRegressor", "make_learner", "make_mapping"]


def _scaled(regressor) -> TransformedTargetRegressor:
    """Standardise inputs and outputs around `regressor` (mixed rad/m columns)."""
    return TransformedTargetRegressor(
        regressor=make_pipeline(StandardScaler(), regressor), transformer=StandardScaler()
    )


def _knn(n_neighbors: int = 5) -> TransformedTargetRegressor:
    return _scaled(KNeighborsRegressor(n_neighbors=n_neighbors, weights="distance"))


def _mlp(random_state=None) -> TransformedTargetRegressor:
    # L-BFGS converges far better than Adam on a few hundred noise-free points.
    mlp = MLPRegressor(
        hidden_layer_sizes=(64, 64),
        activation="tanh",
        solver="lbfgs",
        alpha=1e-6,
        max_iter=300,
        tol=1e-8,
        random_state=random_state,
    )
    return _scaled(mlp)


def _krr() -> GridSearchCV:
    grid = {
        "regressor__kernelridge__alpha": [1e-7, 1e-5, 1e-3],
        "regressor__kernelridge__gamma": [0.02, 0.1, 0.5],
    }
    return GridSearchCV(
        _scaled(KernelRidge(kernel="rbf")),
        grid,
        cv=KFold(3, shuffle=True, random_state=0),
        scoring="neg_mean_squared_error",
    )


def make_mapping(
    name: str, *, n_features: int, random_state=None, gp_restarts: int = 0, **lpa_options
):
    """Return an unfitted mapping estimator (source rows -> target rows).

    Parameters
    ----------
    name : {'pa', 'lpa', 'lpa_paper', 'gmr', 'gp', 'krr', 'knn', 'mlp'}
        ``'lpa'`` uses the RMSE cluster error (the package default),
        ``'lpa_paper'`` the literal eq. (8).
    n_features : int
        Width of the source rows (for the GP's ARD kernel).
    random_state : int or None
    gp_restarts : int, default=0
        Optimiser restarts of the GP mapping (see :func:`make_gp`).
    **lpa_options
        Passed to :class:`~local_procrustes.LocalProcrustes` for the LPA variants
        (``latent_dim``, ``n_min``, ``c_min``, ...).
    """
    check_choice(name, "name", MAPPINGS)
    if name == "pa":
        return _registered("pa")
    if name in ("lpa", "lpa_paper"):
        error = "rmse" if name == "lpa" else "paper"
        return _registered("lpa", cluster_error=error, random_state=random_state, **lpa_options)
    if name == "gmr":
        return GMRRegressor(random_state=random_state)
    if name == "gp":
        return make_gp(n_features, n_restarts=gp_restarts, random_state=random_state)
    if name == "krr":
        return _krr()
    if name == "knn":
        return _knn()
    return _mlp(random_state)


def make_learner(name: str, *, n_features: int, random_state=None, gp_restarts: int = 0):
    """Return an unfitted forward-kinematics learner (joints -> end-effector position).

    Parameters
    ----------
    name : {'lwpr', 'gp', 'knn', 'mlp'}
    n_features : int
        Input width (number of joints, more for feature transfer).
    random_state : int or None
    gp_restarts : int, default=0
        Optimiser restarts of the GP (see :func:`make_gp`).
    """
    check_choice(name, "name", LEARNERS)
    if name == "lwpr":
        # The paper's LWPR setting, shared with the reproduction experiments.
        return _transfer_learner("lwpr", random_state=random_state)
    if name == "gp":
        return make_gp(n_features, n_restarts=gp_restarts, random_state=random_state)
    if name == "knn":
        return _knn()
    return _mlp(random_state)


class GMRRegressor(RegressorMixin, BaseEstimator):
    """Gaussian mixture regression on the joint [input, output] vectors.

    A scikit-learn ``GaussianMixture`` is fitted on the standardised joint
    vectors; the ``gmr`` package then conditions it on the inputs (the
    conditional mean of a Gaussian mixture).

    Parameters
    ----------
    n_components : int or None, default=None
        Number of Gaussians; ``None`` picks the best BIC among 1, 2, 4, ...,
        up to one component per ``samples_per_component`` rows (at most 32).
    samples_per_component : int, default=15
        Rows per component when `n_components` is None.
    reg_covar : float, default=1e-6
        Added to the covariances' diagonals (standardised units).
    random_state : int or None
    """

    def __init__(
        self, n_components=None, samples_per_component=15, reg_covar=1e-6, random_state=None
    ):
        self.n_components = n_components
        self.samples_per_component = samples_per_component
        self.reg_covar = reg_covar
        self.random_state = random_state

    def fit(self, X, y) -> GMRRegressor:
        from gmr import GMM

        check_int(self.n_components, "n_components", low=1, allow_none=True)
        check_int(self.samples_per_component, "samples_per_component", low=1)
        check_real(self.reg_covar, "reg_covar", low=0.0)
        X, Y = validate_data(self, X, y, multi_output=True, y_numeric=True, ensure_min_samples=2)
        self._y_1d = Y.ndim == 1
        Y = Y.reshape(X.shape[0], -1)
        self.scaler_ = StandardScaler().fit(np.hstack([X, Y]))
        joint = self.scaler_.transform(np.hstack([X, Y]))
        if self.n_components is not None:
            candidates = [self.n_components]
        else:
            top = max(1, min(32, X.shape[0] // self.samples_per_component))
            candidates = sorted({min(2**i, top) for i in range(6)})
        best = None
        for k in candidates:
            gm = GaussianMixture(
                k, covariance_type="full", reg_covar=self.reg_covar, random_state=self.random_state
            ).fit(joint)
            bic = gm.bic(joint)
            if best is None or bic < best[0]:
                best = (bic, gm)
        self.mixture_ = best[1]
        self.gmm_ = GMM(
            n_components=self.mixture_.n_components,
            priors=self.mixture_.weights_,
            means=self.mixture_.means_,
            covariances=self.mixture_.covariances_,
        )
        return self

    def predict(self, X) -> np.ndarray:
        check_is_fitted(self, "gmm_")
        X = validate_data(self, X, reset=False)
        d = self.n_features_in_
        mean, scale = self.scaler_.mean_, self.scaler_.scale_
        out = self.gmm_.predict(np.arange(d), (X - mean[:d]) / scale[:d])
        out = out * scale[d:] + mean[d:]
        return out[:, 0] if self._y_1d else out

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        return tags
