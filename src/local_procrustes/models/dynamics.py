"""Learners of a target arm's inverse dynamics ``tau = f(q, qd, qdd)``.

* :class:`SubsetGP` — one ARD-RBF Gaussian process per joint, the
  hyperparameters fitted by marginal likelihood on at most `n_optimise`
  rows and the posterior built on at most `n_active` rows (the subset-of-data
  approximation, Rasmussen & Williams, GPML, Sec. 8.3.1). Rows can carry
  weights: heavier rows enter the subsets first and a row of weight ``w``
  has noise variance ``sigma_n^2 / w`` (so transferred rows can count less
  than the target's own).
* :class:`RigidBodyModel` — the nominal model of an arm (its description's
  rigid-body dynamics) as a callable on rows ``[q, qd, qdd]``.
* :class:`SemiparametricID` — the semiparametric standard: the nominal model
  plus a learned residual (Nguyen-Tuong & Peters, ICRA 2010), optionally with
  the source robot's learned model as an extra input feature.

All take inputs ``X = [q, qd, qdd]`` of shape (n, 3 * n_joints) and torques
``y`` of shape (n, n_joints).
"""

from __future__ import annotations

import math

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin, clone
from sklearn.gaussian_process.kernels import RBF, ConstantKernel
from sklearn.utils.validation import check_is_fitted

from .._gp import (
    DYNAMICS_BOUNDS,
    SKLEARN_ALPHA,
    ard_negative_log_likelihood,
    fit_ard_hyperparameters,
    solve_jittered,
)
from .._validation import (
    as_2d_float,
    check_int,
    check_n_features,
    check_paired,
    check_real,
    check_width,
)

__all__ = ["RigidBodyModel", "SemiparametricID", "SubsetGP"]


def _weights(sample_weight, n: int) -> np.ndarray:
    if sample_weight is None:
        return np.ones(n)
    w = np.asarray(sample_weight, dtype=np.float64).reshape(-1)
    if w.shape != (n,):
        raise ValueError(f"sample_weight must hold one weight per row ({n}); got shape {w.shape}.")
    if not np.all(np.isfinite(w)) or np.any(w <= 0):
        raise ValueError("sample_weight must be positive and finite (no zero weights).")
    return w


_PREDICT_ROWS = 256
"""Rows a prediction block: a (256, n_active) kernel block is 3 MB at n_active = 1500."""


def _objective(theta: np.ndarray, X: np.ndarray, y: np.ndarray):
    # scikit-learn's -log marginal likelihood of c * RBF(l) + white (its alpha, its constant).
    return ard_negative_log_likelihood(theta, X, y, jitter=SKLEARN_ALPHA, constant=True)


def _fit_kernel(
    X: np.ndarray, y: np.ndarray, noise: float, max_iter: int, n_restarts: int, seed: int
) -> tuple[np.ndarray, int]:
    """Log-hyperparameters ``[log c, log l, log σ²]`` of one output by maximum likelihood.

    L-BFGS-B (the package's GP core, :func:`local_procrustes._gp.fit_ard_hyperparameters`)
    from ``c = 1, l = 1, σ² = noise`` within :data:`~local_procrustes._gp.DYNAMICS_BOUNDS`,
    plus `n_restarts` starts drawn uniformly in the log bounds from ``RandomState(seed)``:
    the protocol of scikit-learn's `GaussianProcessRegressor` with this kernel. A start
    that ends on `max_iter` rather than the optimiser's tolerance warns
    (:class:`~local_procrustes._gp.GPConvergenceWarning`). Returns the best start's
    parameters and the most iterations a start took.
    """
    d = X.shape[1]
    fit = fit_ard_hyperparameters(
        X,
        y,
        np.log(np.r_[1.0, np.ones(d), noise]),
        DYNAMICS_BOUNDS,
        jitter=SKLEARN_ALPHA,
        constant=True,
        max_iter=max_iter,
        n_restarts=n_restarts,
        seed=seed,
        who="SubsetGP",
    )
    return fit.theta, fit.n_iter


def _ard_kernel(theta: np.ndarray, A: np.ndarray, B: np.ndarray | None = None) -> np.ndarray:
    """``a · exp(-½ |A/l - B/l|²)`` for ``theta = log [a, l_1..l_d]``; B None: A's Gram matrix.

    The values of scikit-learn's ``ConstantKernel(a) * RBF(l)`` (inputs divided
    by l as it does), but the exponent ``-½ |u - v|² = u·v - ½|u|² - ½|v|²``
    comes from one matrix product of the inputs augmented with their half
    squared norms, and the rest runs in place on that one (n, m) result:
    scikit-learn's ``cdist`` / ``pdist`` + ``squareform``, its constant's
    ``np.full`` and the product's temporaries were 20 % of a paper-scale
    dynamics run. The product form loses ~eps·(|u|² + |v|²) to cancellation
    (absolute, in the exponent), so distances are clipped at 0 and a Gram
    matrix's diagonal is set to exactly 0, as ``pdist`` gives it.
    """
    U = A / np.exp(theta[1:])
    V = U if B is None else B / np.exp(theta[1:])
    left = np.empty((len(U), U.shape[1] + 2))
    right = np.empty((len(V), V.shape[1] + 2))
    left[:, :-2], right[:, :-2] = U, V
    left[:, -2] = -0.5 * np.einsum("ij,ij->i", U, U)
    right[:, -1] = -0.5 * np.einsum("ij,ij->i", V, V)
    left[:, -1] = right[:, -2] = 1.0
    K = left @ right.T
    np.minimum(K, 0.0, out=K)
    if B is None:
        K[np.diag_indices_from(K)] = 0.0
    np.exp(K, out=K)
    K *= math.exp(theta[0])
    return K


def _check_xy(X, y, estimator: str):
    if y is None:
        raise ValueError(
            f"{estimator} requires y to be passed, but the target y is None; pass the "
            "torques y of shape (n_samples,) or (n_samples, n_outputs)."
        )
    return check_paired(X, y, min_rows=2)


class _MultiOutput:
    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        tags.target_tags.single_output = True
        return tags


def _priority(w: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """Indices of `k` rows: heaviest first, random among equal weights."""
    order = np.lexsort((rng.random(len(w)), -w))
    return np.sort(order[: min(k, len(w))])


class SubsetGP(_MultiOutput, RegressorMixin, BaseEstimator):
    """Independent ARD-RBF Gaussian processes per output on subsets of the data.

    Inputs are standardised, each output is centred and scaled to unit
    variance; the kernel is ``c * RBF(l_1..l_d) + white``.

    Parameters
    ----------
    n_optimise : int, default=200
        Rows on which the hyperparameters are optimised.
    n_active : int, default=1500
        Rows the posterior conditions on (cost ``O(n_active^3)`` per output).
    n_restarts : int, default=0
        Extra random starts of the optimiser.
    max_iter : int, default=1000
        Cap on the L-BFGS-B iterations a start. The search stops on the
        optimiser's tolerance (relative decrease 2.2e-9, projected gradient
        1e-5), well before the cap on the dynamics study's rows; a start that
        reaches it warns (:class:`~local_procrustes._gp.GPConvergenceWarning`),
        because a cap-stopped optimum moves with rounding.
    noise : float, default=1e-2
        Initial noise variance (standardised units), optimised in ``[1e-8, 1]``.
    random_state : int, RandomState or None
        Seeds the subsets and the restarts.

    Attributes
    ----------
    n_features_in_, n_outputs_ : int
    kernel_theta_ : ndarray of shape (n_outputs, n_features + 1)
        Each output's fitted kernel ``c * RBF(l)`` as ``log [c, l_1..l_d]``
        (scikit-learn's ``theta`` of that kernel); what `predict` evaluates.
    kernels_ : list of kernels
        The same kernels as scikit-learn objects (without the white-noise
        term), for inspection.
    noise_ : ndarray of shape (n_outputs,)
        Each output's fitted noise variance (standardised units).
    n_iter_ : int
        Most optimiser iterations any output needed.
    X_active_ : ndarray
        The standardised rows the posterior conditions on.
    """

    def __init__(
        self,
        n_optimise: int = 200,
        n_active: int = 1500,
        n_restarts: int = 0,
        max_iter: int = 1000,
        noise: float = 1e-2,
        random_state=None,
    ):
        self.n_optimise = n_optimise
        self.n_active = n_active
        self.n_restarts = n_restarts
        self.max_iter = max_iter
        self.noise = noise
        self.random_state = random_state

    def fit(self, X, y, sample_weight=None) -> SubsetGP:
        """Fit the hyperparameters and the posterior of every output.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
        sample_weight : array-like of shape (n_samples,), optional
            Positive weights: heavier rows are used first, and a row's noise
            variance is divided by its weight.
        """
        check_int(self.n_optimise, "n_optimise", low=2)
        check_int(self.n_active, "n_active", low=2)
        check_int(self.n_restarts, "n_restarts", low=0)
        check_int(self.max_iter, "max_iter", low=1)
        check_real(self.noise, "noise", low=0.0, low_inclusive=False)
        X, Y, self._y_1d = _check_xy(X, y, "SubsetGP")
        w = _weights(sample_weight, len(X))
        rng = np.random.default_rng(
            self.random_state
            if not isinstance(self.random_state, np.random.RandomState)
            else self.random_state.randint(2**31)
        )
        self.n_features_in_ = X.shape[1]
        self.n_outputs_ = Y.shape[1]
        self.x_mean_ = X.mean(axis=0)
        self.x_scale_ = np.where(X.std(axis=0) > 0, X.std(axis=0), 1.0)
        self.y_mean_ = Y.mean(axis=0)
        self.y_scale_ = np.where(Y.std(axis=0) > 0, Y.std(axis=0), 1.0)
        Xs = (X - self.x_mean_) / self.x_scale_
        Ys = (Y - self.y_mean_) / self.y_scale_
        opt = _priority(w, self.n_optimise, rng)
        active = _priority(w, self.n_active, rng)
        d = X.shape[1]
        self.kernels_, self.noise_, alphas, iterations = [], [], [], []
        self.kernel_theta_ = np.empty((self.n_outputs_, d + 1))
        for j in range(self.n_outputs_):
            theta, n_iter = _fit_kernel(
                Xs[opt],
                Ys[opt, j],
                self.noise,
                self.max_iter,
                self.n_restarts,
                int(rng.integers(2**31)),
            )
            iterations.append(n_iter)
            self.kernel_theta_[j] = theta[:-1]
            noise = float(np.exp(theta[-1]))
            K = _ard_kernel(theta[:-1], Xs[active])
            alphas.append(solve_jittered(K, Ys[active, j], noise / w[active], SKLEARN_ALPHA))
            # For inspection only (fit and predict use kernel_theta_): the same kernel as
            # scikit-learn objects.
            self.kernels_.append(
                (
                    ConstantKernel(1.0, DYNAMICS_BOUNDS.amplitude)
                    * RBF(np.ones(d), DYNAMICS_BOUNDS.length)
                ).clone_with_theta(theta[:-1])
            )
            self.noise_.append(noise)
        self.noise_ = np.array(self.noise_)
        self.n_iter_ = max(iterations, default=0)
        self.X_active_ = Xs[active]
        self.alpha_ = np.stack(alphas, axis=1)
        return self

    def predict(self, X) -> np.ndarray:
        """Posterior means, shape (n_samples, n_outputs) (or (n_samples,) for 1-D ``y``)."""
        check_is_fitted(self, "alpha_")
        X = as_2d_float(X, "X")
        check_n_features(X, self.n_features_in_, "SubsetGP", "X")
        Xs = (X - self.x_mean_) / self.x_scale_
        out = np.empty((len(X), self.n_outputs_))
        # Blocks of rows keep the kernel block in cache and the memory bounded at any n.
        for start in range(0, len(X), _PREDICT_ROWS):
            block = slice(start, start + _PREDICT_ROWS)
            for j, theta in enumerate(self.kernel_theta_):
                out[block, j] = _ard_kernel(theta, Xs[block], self.X_active_) @ self.alpha_[:, j]
        out = out * self.y_scale_ + self.y_mean_
        return out[:, 0] if self._y_1d else out


class RigidBodyModel:
    """The nominal inverse dynamics of an arm as a callable ``[q, qd, qdd] -> tau``.

    Parameters
    ----------
    arm : local_procrustes.robots.dynamics.ArmDynamics
        Its description's rigid-body dynamics (:meth:`ArmDynamics.rigid_body`) are used;
        its unmodelled effects are not.
    """

    def __init__(self, arm):
        self.arm = arm

    def __call__(self, X) -> np.ndarray:
        X = as_2d_float(X, "X")
        n = self.arm.n_joints
        check_width(X, 3 * n, "X")
        return self.arm.rigid_body(X[:, :n], X[:, n : 2 * n], X[:, 2 * n :])

    predict = __call__


def _call(model, X: np.ndarray) -> np.ndarray:
    out = model.predict(X) if hasattr(model, "predict") else model(X)
    return np.asarray(out, dtype=np.float64).reshape(len(X), -1)


class SemiparametricID(_MultiOutput, RegressorMixin, BaseEstimator):
    """Nominal rigid-body model plus a learned residual, ``tau = nominal(x) + r(x [, s(x)])``.

    Parameters
    ----------
    nominal : callable or estimator with ``predict``, optional
        The target's nominal model on rows ``[q, qd, qdd]`` (e.g.
        :class:`RigidBodyModel`); used as given, never refitted. None: zero
        (the learner then learns the whole torque).
    learner : regressor, default=None
        Fitted on the residual ``tau - nominal(x)``; None: :class:`SubsetGP`.
    source_model : callable or fitted estimator, optional
        The source robot's learned inverse dynamics, evaluated at the same
        inputs and appended to them ("the source's model as a feature"; needs
        the same number of joints).

    Attributes
    ----------
    learner_ : the fitted residual learner
    n_features_in_ : int
    """

    def __init__(self, nominal=None, learner=None, source_model=None):
        self.nominal = nominal
        self.learner = learner
        self.source_model = source_model

    def _features(self, X: np.ndarray) -> np.ndarray:
        if self.source_model is None:
            return X
        return np.hstack([X, _call(self.source_model, X)])

    def _prior(self, X: np.ndarray, n_out: int) -> np.ndarray:
        if self.nominal is None:
            return np.zeros((len(X), n_out))
        return _call(self.nominal, X)

    def fit(self, X, y, sample_weight=None) -> SemiparametricID:
        """Fit the residual learner (`sample_weight` is passed on when given)."""
        X, Y, self._y_1d = _check_xy(X, y, "SemiparametricID")
        self.n_features_in_ = X.shape[1]
        self.n_outputs_ = Y.shape[1]
        residual = Y - self._prior(X, Y.shape[1])
        learner = clone(self.learner) if self.learner is not None else SubsetGP()
        kwargs = {} if sample_weight is None else {"sample_weight": sample_weight}
        self.learner_ = learner.fit(self._features(X), residual, **kwargs)
        return self

    def predict(self, X) -> np.ndarray:
        """Torques, shape (n_samples, n_joints)."""
        check_is_fitted(self, "learner_")
        X = as_2d_float(X, "X")
        check_n_features(X, self.n_features_in_, "SemiparametricID", "X")
        out = self._prior(X, self.n_outputs_) + np.reshape(
            self.learner_.predict(self._features(X)), (len(X), -1)
        )
        return out[:, 0] if self._y_1d else out
