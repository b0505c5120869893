"""Locally Weighted Projection Regression (LWPR), the paper's model learner.

A scikit-learn estimator around the numba-compiled update and prediction of
:mod:`local_procrustes.models._lwpr_core`. The algorithm is the published one
(Vijayakumar, D'Souza & Schaal 2005, Neural Computation 17(12), the LPA
paper's ref. [7]) with the defaults and safeguards of the original C library
by Klanke & Vijayakumar.
"""

from __future__ import annotations

import numbers

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.utils import check_random_state
from sklearn.utils.validation import check_is_fitted

from .._serialization import SerializableMixin
from .._validation import as_2d_float, check_int, check_real
from . import _lwpr_core as core

_INITIAL_CAPACITY = 16


def _as_square(value, n: int, name: str, *, positive_definite: bool) -> np.ndarray:
    """A scalar, a length-n diagonal or an n×n matrix parameter as an n×n array."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0:
        out = float(arr) * np.eye(n)
    elif arr.ndim == 1 and arr.shape[0] == n:
        out = np.diag(arr)
    elif arr.shape == (n, n):
        out = arr.copy()
    else:
        raise ValueError(
            f"{name} must be a scalar, a vector of length n_features ({n}) or an "
            f"({n}, {n}) matrix; got shape {arr.shape}."
        )
    if not np.all(np.isfinite(out)):
        raise ValueError(f"{name} must be finite; got {value!r}.")
    if positive_definite:
        if not np.allclose(out, out.T):
            raise ValueError(f"{name} must be symmetric; got {value!r}.")
        if np.linalg.eigvalsh(out).min() <= 0:
            raise ValueError(f"{name} must be positive definite; got {value!r}.")
    return out


def _as_norm(value, n: int, name: str) -> np.ndarray:
    if value is None:
        return np.ones(n)
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ValueError(
            f"{name} must be None, a positive scalar or a vector of length {n}; "
            f"got shape {arr.shape}."
        )
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ValueError(f"{name} must hold positive finite numbers; got {value!r}.")
    return arr


class LWPR(SerializableMixin, RegressorMixin, BaseEstimator):
    """Locally Weighted Projection Regression (Vijayakumar, D'Souza & Schaal 2005).

    Receptive fields (RFs) with Gaussian kernels
    ``w = exp(-½ (x - c)ᵀ D (x - c))``, ``D = MᵀM``, each holding a local
    linear model fitted by incremental partial least squares (PLS). The
    distance metrics adapt by stochastic gradient descent on the
    leave-one-out cost with a penalty on ``D``, optionally with second-order
    (IDBD, "meta") learning rates; an RF is added wherever no RF's activation
    exceeds `w_gen`, and one of two RFs both activated above `w_prune` is
    removed.

    Each output dimension is learned by an independent sub-model with its own
    receptive fields, as the original C library does; ``n_receptive_fields_``
    therefore holds one count per output.

    Parameters
    ----------
    init_D : float, array of shape (n_features,) or (n_features, n_features), default=25.0
        Distance metric of new RFs (a scalar means ``init_D * I``), in
        normalised input units. Must be symmetric positive definite.
    init_alpha : float or array, default=50.0
        Initial learning rate(s) of the distance-metric update.
    w_gen : float, default=0.1
        A sample whose largest activation is at most `w_gen` creates an RF.
    w_prune : float, default=1.0
        When the second-largest activation exceeds `w_prune`, the narrower of
        the two most active RFs (larger trace of D) is removed. The default 1.0
        (the library's) never prunes.
    diag_only : bool, default=True
        Keep D (and M, the learning rates and memories) diagonal.
    meta : bool, default=False
        Adapt the learning rates by incremental delta-bar-delta.
    meta_rate : float, default=250.0
        Second-order learning rate of the meta adaptation.
    penalty : float, default=1e-6
        Weight γ of the penalty ``(γ/n) Σ D_ij²``; it is weighed against
        squared errors in normalised output units (see `norm_out`).
    update_D : bool, default=True
        Adapt the distance metrics; otherwise they stay at their initial value.
    init_lambda, final_lambda, tau_lambda : float, default=0.999, 0.99999, 0.9999
        Forgetting factor: per RF and PLS direction ``λ ← τλ + λ_final (1-τ)``
        after every update, starting from `init_lambda`.
    init_S2 : float, default=1e-10
        Initial variance statistic of a PLS direction.
    add_threshold : float, default=0.5
        A PLS direction is added when the cross-validated MSE of the last one
        fell below `add_threshold` times that of the one before (and enough
        data support it).
    norm_in : None, float or array of shape (n_features,), default=None
        Inputs are divided by `norm_in` before anything else; None means 1.
    norm_out : None, float or array of shape (n_outputs,), default=None
        Outputs are divided by `norm_out` for learning; None means 1.
    n_epochs : int, default=20
        Passes over the data made by :meth:`fit`.
    max_updates : int or None, default=None
        A budget of sample presentations for :meth:`fit`: it makes
        ``min(n_epochs, max(1, max_updates // n_samples))`` whole passes. On
        large datasets the model stops changing long before `n_epochs` passes
        (3-DoF arm, 110 000 rows: 5 passes give the model RMSE of 20 to 0.1 %,
        see BENCHMARKS.md), while small ones still get all of them. None: no
        budget.
    w_cutoff : float, default=1e-3
        RFs with activation at most `w_cutoff` do not contribute to predictions.
    shuffle : bool, default=True
        Whether :meth:`fit` shuffles the samples before every pass.
    random_state : int, RandomState or None, default=None
        Seeds the shuffling of :meth:`fit`.

    Attributes
    ----------
    n_features_in_ : int
        Number of inputs.
    n_outputs_ : int
        Number of outputs (independent sub-models).
    n_receptive_fields_ : ndarray of shape (n_outputs,)
        Receptive fields per output.
    n_updates_ : int
        Training samples presented so far (each counts once for all outputs).

    Notes
    -----
    Where the C library predicts exactly 0 because no trustworthy RF (one
    that has seen more than ``2 n_features`` samples) is active above
    `w_cutoff`, this implementation predicts with the nearest RF instead
    (smallest Mahalanobis distance ``(x-c)ᵀD(x-c)``, trustworthy RFs first),
    reports an infinite confidence bound there and flags the point with
    ``support=False`` (see :meth:`predict`).

    Choices where the published algorithm and the C library differ or leave
    details open: of two RFs activated above `w_prune` the one with the larger
    trace of D is removed (the paper's rule; the C code removes the wider
    one); the "transient multiplier" ``(sum_e2 / sum_e_cv2)^4`` scales the
    distance-metric step (as the library's documentation describes it); the
    meta update's curvature keeps ``∂J1/∂w ∂²w/∂M²`` and the penalty's exact
    second derivative and drops the ``∂²J1/∂w²`` term; a PLS direction added
    later starts with the forgetting factor of the one before it. The
    confidence bound is
    ``σ_pred = sqrt(Σ_k w_k (ŷ_k - ŷ)² + Σ_k w_k σ_k² (1 + w_k s_kᵀ P_k s_k)) / Σ_k w_k``
    over the contributing RFs, with ``σ_k²`` an RF's cross-validated mean
    squared error.

    Speed: the per-sample update and the prediction are compiled with numba
    (``cache=True``), for up to three inputs also in versions specialised on
    the width, used by calls with at least 10^4 updates or predictions (the
    same results to the last bit; each costs a few seconds of compilation
    once per machine); the RF state lives in preallocated arrays that double
    when full. ``bench/bench_lwpr.py`` and ``BENCHMARKS.md`` compare accuracy
    and throughput with the C library, run in the same process.

    Examples
    --------
    >>> import numpy as np
    >>> from local_procrustes.models import LWPR
    >>> rng = np.random.default_rng(0)
    >>> X = rng.uniform(0, 1, (500, 2))
    >>> y = np.sin(3 * X[:, 0]) + X[:, 1]
    >>> model = LWPR(n_epochs=5, random_state=0).fit(X, y)
    >>> pred, conf, support = model.predict(X[:3], return_conf=True, return_support=True)
    """

    def __init__(
        self,
        init_D=25.0,
        init_alpha=50.0,
        w_gen: float = 0.1,
        w_prune: float = 1.0,
        diag_only: bool = True,
        meta: bool = False,
        meta_rate: float = 250.0,
        penalty: float = 1e-6,
        update_D: bool = True,
        init_lambda: float = 0.999,
        final_lambda: float = 0.99999,
        tau_lambda: float = 0.9999,
        init_S2: float = 1e-10,
        add_threshold: float = 0.5,
        norm_in=None,
        norm_out=None,
        n_epochs: int = 20,
        max_updates: int | None = None,
        w_cutoff: float = 1e-3,
        shuffle: bool = True,
        random_state=None,
    ):
        self.init_D = init_D
        self.init_alpha = init_alpha
        self.w_gen = w_gen
        self.w_prune = w_prune
        self.diag_only = diag_only
        self.meta = meta
        self.meta_rate = meta_rate
        self.penalty = penalty
        self.update_D = update_D
        self.init_lambda = init_lambda
        self.final_lambda = final_lambda
        self.tau_lambda = tau_lambda
        self.init_S2 = init_S2
        self.add_threshold = add_threshold
        self.norm_in = norm_in
        self.norm_out = norm_out
        self.n_epochs = n_epochs
        self.max_updates = max_updates
        self.w_cutoff = w_cutoff
        self.shuffle = shuffle
        self.random_state = random_state

    # ------------------------------------------------------------------ checks
    def _check_params(self) -> None:
        check_real(self.w_gen, "w_gen", low=0.0, low_inclusive=False, high=1.0)
        check_real(self.w_prune, "w_prune", low=0.0, low_inclusive=False)
        check_real(self.meta_rate, "meta_rate", low=0.0)
        check_real(self.penalty, "penalty", low=0.0)
        check_real(self.init_lambda, "init_lambda", low=0.0, low_inclusive=False, high=1.0)
        check_real(self.final_lambda, "final_lambda", low=0.0, low_inclusive=False, high=1.0)
        check_real(self.tau_lambda, "tau_lambda", low=0.0, high=1.0)
        check_real(self.init_S2, "init_S2", low=0.0, low_inclusive=False)
        check_real(self.add_threshold, "add_threshold", low=0.0, low_inclusive=False)
        check_real(self.w_cutoff, "w_cutoff", low=0.0)
        if self.w_cutoff >= 1.0:
            raise ValueError(f"w_cutoff must be < 1; got {self.w_cutoff!r}.")
        check_int(self.n_epochs, "n_epochs", low=1)
        if self.max_updates is not None:
            check_int(self.max_updates, "max_updates", low=1)
        for name in ("diag_only", "meta", "update_D", "shuffle"):
            value = getattr(self, name)
            if not isinstance(value, (bool, np.bool_, numbers.Integral)) or value not in (0, 1):
                raise TypeError(f"{name} must be a bool; got {value!r}.")

    def _check_xy(self, X, Y, *, reset: bool):
        if Y is None:
            raise ValueError(
                "LWPR requires y to be passed, but the target y is None; pass the targets "
                "Y of shape (n_samples,) or (n_samples, n_outputs)."
            )
        Y = np.asarray(Y)
        y_was_1d = Y.ndim == 1
        Xa = as_2d_float(X, "X")
        Ya = as_2d_float(np.reshape(Y, (-1, 1)) if y_was_1d else Y, "Y")
        if Xa.shape[0] != Ya.shape[0]:
            raise ValueError(
                f"X and Y must have the same number of rows; got {Xa.shape[0]} and {Ya.shape[0]}."
            )
        if not reset:
            self._check_n_features(Xa)
            if Ya.shape[1] != self.n_outputs_:
                raise ValueError(
                    f"Y has {Ya.shape[1]} columns, but the model was fitted on "
                    f"{self.n_outputs_}; pass targets with the same columns."
                )
        return Xa, Ya, y_was_1d

    def _check_n_features(self, Xa: np.ndarray) -> None:
        # scikit-learn's wording, so that its estimator checks recognise it.
        if Xa.shape[1] != self.n_features_in_:
            raise ValueError(
                f"X has {Xa.shape[1]} features, but LWPR is expecting {self.n_features_in_} "
                "features as input; pass rows with the same columns as at fit time."
            )

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        tags.target_tags.single_output = True
        return tags

    # ------------------------------------------------------------------- state
    def _reset(self, n: int, n_out: int, y_was_1d: bool) -> None:
        self._check_params()
        init_d = _as_square(self.init_D, n, "init_D", positive_definite=True)
        if self.diag_only:
            init_d = np.diag(np.diag(init_d))
        self._init_m = np.ascontiguousarray(np.linalg.cholesky(init_d).T)
        if np.ndim(self.init_alpha) == 0:
            check_real(self.init_alpha, "init_alpha", low=0.0, low_inclusive=False)
            alpha = np.full((n, n), float(self.init_alpha))
        else:
            alpha = _as_square(self.init_alpha, n, "init_alpha", positive_definite=False)
        if np.any(alpha <= 0):
            raise ValueError(f"init_alpha must be positive; got {self.init_alpha!r}.")
        self._init_alpha = alpha
        self._norm_in = _as_norm(self.norm_in, n, "norm_in")
        self._norm_out = _as_norm(self.norm_out, n_out, "norm_out")
        self._prm = np.zeros(core.N_PRM)
        self._prm[core.P_W_GEN] = self.w_gen
        self._prm[core.P_W_PRUNE] = self.w_prune
        self._prm[core.P_PENALTY] = self.penalty
        self._prm[core.P_INIT_LAMBDA] = self.init_lambda
        self._prm[core.P_FINAL_LAMBDA] = self.final_lambda
        self._prm[core.P_TAU_LAMBDA] = self.tau_lambda
        self._prm[core.P_INIT_S2] = self.init_S2
        self._prm[core.P_ADD_THRESHOLD] = self.add_threshold
        self._prm[core.P_META_RATE] = self.meta_rate
        self._prm[core.P_W_UPDATE] = 1e-3  # the library's fixed update cutoff
        self._flags = np.array(
            [int(bool(self.diag_only)), int(bool(self.meta)), int(bool(self.update_D))],
            dtype=np.int64,
        )
        self._mats = np.zeros((n_out, _INITIAL_CAPACITY, core.N_MAT, n, n))
        self._vecs = np.zeros((n_out, _INITIAL_CAPACITY, core.N_VEC, n))
        self._scal = np.zeros((n_out, _INITIAL_CAPACITY, core.N_SC))
        self._counts = np.zeros(n_out, dtype=np.int64)
        self.n_features_in_ = n
        self.n_outputs_ = n_out
        self._y_was_1d = y_was_1d
        self.n_updates_ = 0

    def _grow(self) -> None:
        n_out, cap = self._mats.shape[:2]
        new_cap = 2 * cap

        def grown(a):
            out = np.zeros((n_out, new_cap, *a.shape[2:]))
            out[:, :cap] = a
            return out

        self._mats = grown(self._mats)
        self._vecs = grown(self._vecs)
        self._scal = grown(self._scal)

    def _flat(self):
        """Flat views of the RF arrays (no copies) for the compiled kernels."""
        return (
            self._mats.reshape(-1),
            self._vecs.reshape(-1),
            self._scal.reshape(-1),
            self._mats.shape[1],
        )

    def _train(self, Xn: np.ndarray, Yn: np.ndarray, order: np.ndarray, n_passes: int = 1) -> None:
        pos = 0
        # The work of the whole call (all `n_passes` passes) picks the kernel.
        dims = core.dims_of(Xn.shape[1], n_passes * order.shape[0] * Yn.shape[1])
        while pos < order.shape[0]:
            mf, vf, sf, cap = self._flat()
            pos = core.train(
                Xn, Yn, order, pos, mf, vf, sf, cap, self._counts,
                self._init_m, self._init_alpha, self._prm, self._flags, dims,
            )  # fmt: skip
            if pos < order.shape[0]:
                self._grow()
        self.n_updates_ += int(order.shape[0])

    @property
    def n_receptive_fields_(self) -> np.ndarray:
        check_is_fitted(self, "n_features_in_")
        return self._counts.copy()

    # ---------------------------------------------------------------- training
    def fit(self, X, Y, n_epochs: int | None = None) -> LWPR:
        """Learn a fresh model from `X`, `Y` in `n_epochs` (shuffled) passes.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Inputs.
        Y : array-like of shape (n_samples,) or (n_samples, n_outputs)
            Targets; a 1-D `Y` gives 1-D predictions.
        n_epochs : int, optional
            Overrides the `n_epochs` parameter for this call (`max_updates`
            still caps it).

        Returns
        -------
        self : LWPR
        """
        Xa, Ya, y_was_1d = self._check_xy(X, Y, reset=True)
        epochs = self.n_epochs if n_epochs is None else n_epochs
        check_int(epochs, "n_epochs", low=1)
        self._reset(Xa.shape[1], Ya.shape[1], y_was_1d)
        Xn = np.ascontiguousarray(Xa / self._norm_in)
        Yn = np.ascontiguousarray(Ya / self._norm_out)
        rng = check_random_state(self.random_state)
        n = Xa.shape[0]
        if self.max_updates is not None:
            epochs = min(epochs, max(1, self.max_updates // n))
        for _ in range(epochs):
            order = rng.permutation(n) if self.shuffle else np.arange(n)
            self._train(Xn, Yn, order.astype(np.int64), n_passes=epochs)
        return self

    def partial_fit(self, X, Y) -> LWPR:
        """Update the model with one in-order pass over `X`, `Y` (online learning).

        The first call starts a new model; later calls continue it, so
        feeding a stream in chunks gives the same model as one call on the
        whole stream (and as ``fit(X, Y, n_epochs=1)`` with ``shuffle=False``).

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
        Y : array-like of shape (n_samples,) or (n_samples, n_outputs)

        Returns
        -------
        self : LWPR
        """
        first = not hasattr(self, "n_features_in_")
        Xa, Ya, y_was_1d = self._check_xy(X, Y, reset=first)
        if first:
            self._reset(Xa.shape[1], Ya.shape[1], y_was_1d)
        Xn = np.ascontiguousarray(Xa / self._norm_in)
        Yn = np.ascontiguousarray(Ya / self._norm_out)
        self._train(Xn, Yn, np.arange(Xa.shape[0], dtype=np.int64))
        return self

    # -------------------------------------------------------------- prediction
    def predict(self, X, return_conf: bool = False, return_support: bool = False):
        """Predict with the blended local models of the trustworthy RFs.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Query inputs.
        return_conf : bool, default=False
            Also return the confidence bounds σ_pred of the paper (one
            standard deviation, in output units); ``inf`` where no
            trustworthy RF is active.
        return_support : bool, default=False
            Also return a boolean array, False where no trustworthy RF is
            active above `w_cutoff` and the prediction falls back to the
            nearest RF's local model.

        Returns
        -------
        Y : ndarray of shape (n_samples,) or (n_samples, n_outputs)
        conf : ndarray, same shape as Y
            Only when `return_conf`.
        support : ndarray of bool, same shape as Y
            Only when `return_support`.
        """
        check_is_fitted(self, "n_features_in_")
        Xa = as_2d_float(X, "X")
        self._check_n_features(Xa)
        Xn = np.ascontiguousarray(Xa / self._norm_in)
        m = Xa.shape[0]
        yp = np.zeros((m, self.n_outputs_))
        conf = np.zeros((m, self.n_outputs_))
        support = np.zeros((m, self.n_outputs_), dtype=np.bool_)
        mf, vf, sf, cap = self._flat()
        dims = core.dims_of(Xn.shape[1], m * self.n_outputs_)
        core.predict(
            Xn, mf, vf, sf, cap, self._counts, float(self.w_cutoff),
            bool(self.diag_only), bool(return_conf), yp, conf, support, dims,
        )  # fmt: skip
        yp *= self._norm_out
        conf *= self._norm_out
        if self._y_was_1d:
            yp, conf, support = yp[:, 0], conf[:, 0], support[:, 0]
        out = (yp,)
        if return_conf:
            out += (conf,)
        if return_support:
            out += (support,)
        return out[0] if len(out) == 1 else out

    # ----------------------------------------------------------- serialisation
    def _get_state(self):
        check_is_fitted(self, "n_features_in_")
        k = max(int(self._counts.max()), 1)
        state = {
            "n_features_in_": int(self.n_features_in_),
            "n_outputs_": int(self.n_outputs_),
            "n_updates_": int(self.n_updates_),
            "y_was_1d": bool(self._y_was_1d),
        }
        arrays = {
            "mats": self._mats[:, :k],
            "vecs": self._vecs[:, :k],
            "scal": self._scal[:, :k],
            "counts": self._counts,
        }
        return state, arrays

    def _set_state(self, state, arrays) -> None:
        n = int(state["n_features_in_"])
        n_out = int(state["n_outputs_"])
        self._reset(n, n_out, bool(state["y_was_1d"]))
        mats = np.ascontiguousarray(arrays["mats"], dtype=np.float64)
        vecs = np.ascontiguousarray(arrays["vecs"], dtype=np.float64)
        scal = np.ascontiguousarray(arrays["scal"], dtype=np.float64)
        counts = np.ascontiguousarray(arrays["counts"], dtype=np.int64)
        k = mats.shape[1]
        if (
            mats.shape != (n_out, k, core.N_MAT, n, n)
            or vecs.shape != (n_out, k, core.N_VEC, n)
            or scal.shape != (n_out, k, core.N_SC)
            or counts.shape != (n_out,)
            or counts.min() < 0
            or counts.max() > k
        ):
            raise ValueError("receptive-field arrays have inconsistent shapes")
        self._mats, self._vecs, self._scal, self._counts = mats, vecs, scal, counts
        self.n_updates_ = int(state["n_updates_"])
