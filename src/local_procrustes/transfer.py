"""The transfer pipeline of Sec. IV: map source data to the target robot and learn from it.

Given a large source dataset ``Z_source`` (rows ``[theta, x]``), a few
corresponding source/target pairs, a mapping estimator (:class:`Procrustes`,
:class:`LocalProcrustes` or anything with ``fit(X_source, X_target)`` /
``predict(X_source)``) and a model learner (LWPR by default, or any
scikit-learn regressor, cloned for every use), :func:`transfer_and_evaluate`

1. fits the mapping on the pairs,
2. transfers the whole source dataset to the target robot,
3. trains the target's forward-kinematics model (joints -> end effector) on the
   transferred rows, the target's own samples, or both (``train_on``),
4. scores the mapping against the true target rows (when given) and the model
   on fresh target test samples: RMSE and success rate, the share of test points
   whose end-effector error is below ``threshold`` (1 cm in the paper).

Two options from the "Is the transfer worth it?" study (BENCHMARKS.md), off by
default: ``residual_learner`` (residual transfer) and ``source_model`` (feature
transfer), see :func:`transfer_and_evaluate`.

The no-transfer model (target samples only) and the ground-truth model
(plenty of true target data) go through the same code path with
``mapping=None`` (:func:`no_transfer`, :func:`ground_truth`).

All errors are Euclidean: an RMSE is ``sqrt(mean_i ||e_i||^2)`` over points.

Support gate: with ``min_support=q`` (any mapping with a support score),
:func:`support_gate` keeps only the transferred rows whose source support
(for LPA the log-likelihood under the source mixture, eq. 6) is at least the
``q``-quantile of the training pairs' own scores (the rule of
:meth:`LocalProcrustes.support_threshold`): about a share ``q`` of points
distributed like the pairs is dropped, and so is every point in a region the
pairs do not reach. ``lpa transfer --min-support`` applies the same function.
The kept share is reported as ``TransferResult.kept_fraction``.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any, Literal, NamedTuple

import numpy as np
from sklearn.base import clone

from ._validation import as_2d_float, check_choice, check_int, check_real

SUCCESS_THRESHOLD = 0.01
"""End-effector error (m) below which a point counts as a success (Sec. IV)."""

TrainOn = Literal["both", "transferred", "target"]
_TRAIN_ON = ("both", "transferred", "target")

# The paper's LWPR ground-truth setting (0.0061 m on the 2-link target with 10 000 points).
PAPER_LWPR_PARAMS: dict[str, float] = {"init_D": 25.0, "init_alpha": 10.0, "w_gen": 0.2}


class MappingScores(NamedTuple):
    """Errors of transferred rows against the true target rows."""

    rmse: float
    """RMSE of the whole row ``[theta, x]`` (rad and m mixed, as in Fig. 3a)."""
    rmse_x: float
    """RMSE of the end-effector part (m)."""
    mean_error_x: float
    """Mean Euclidean end-effector error (m), Fig. 7a."""
    success_rate: float
    """Share of rows with end-effector error below the threshold, Fig. 7b."""


class ModelScores(NamedTuple):
    """Errors of a forward-kinematics model on test samples."""

    rmse: float
    mean_error: float
    max_error: float
    success_rate: float


@dataclass(frozen=True)
class TransferResult:
    """Scores of one transfer (or no-transfer / ground-truth) model.

    Mapping fields are NaN when there is no mapping or no ground truth to
    compare with.
    """

    method: str
    n_train: int
    """Number of corresponding pairs (or, without a mapping, of target samples)."""
    n_model_data: int
    """Rows the model was trained on."""
    kept_fraction: float
    """Share of the transferred rows used for training (1.0 without a support gate)."""
    mapping_rmse: float
    mapping_rmse_x: float
    mapping_mean_error_x: float
    mapping_success_rate: float
    model_rmse: float
    model_mean_error: float
    model_max_error: float
    success_rate: float
    n_clusters: int | None
    mapping_time: float
    model_time: float

    def as_row(self) -> dict[str, Any]:
        """The result as a flat dict (one row of ``results.csv``)."""
        return asdict(self)


def _rmse(err: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum(err**2, axis=1))))


def mapping_scores(
    Z_predicted: np.ndarray,
    Z_true: np.ndarray,
    n_joints: int,
    threshold: float = SUCCESS_THRESHOLD,
) -> MappingScores:
    """Score transferred rows ``[theta, x]`` against the true target rows.

    Parameters
    ----------
    Z_predicted, Z_true : ndarray of shape (n, n_joints + n_outputs)
        Transferred rows and the target's true rows for the same points.
    n_joints : int
        Number of leading joint columns.
    threshold : float, default=0.01
        End-effector error (m) below which a row counts as a success.

    Returns
    -------
    MappingScores
    """
    Zp = as_2d_float(Z_predicted, "Z_predicted")
    Zt = as_2d_float(Z_true, "Z_true")
    if Zp.shape != Zt.shape:
        raise ValueError(
            f"Z_predicted and Z_true must have the same shape; got {Zp.shape} and {Zt.shape}."
        )
    _check_n_joints(n_joints, Zp.shape[1])
    err = Zp - Zt
    err_x = np.linalg.norm(err[:, n_joints:], axis=1)
    return MappingScores(
        rmse=_rmse(err),
        rmse_x=float(np.sqrt(np.mean(err_x**2))),
        mean_error_x=float(np.mean(err_x)),
        success_rate=float(np.mean(err_x < threshold)),
    )


def model_scores(
    model, theta_test: np.ndarray, x_test: np.ndarray, threshold: float = SUCCESS_THRESHOLD
) -> ModelScores:
    """Score a fitted forward-kinematics model on test joints and true end-effector positions.

    Parameters
    ----------
    model : fitted regressor
        Predicts end-effector positions from joint angles.
    theta_test : ndarray of shape (n, n_joints)
    x_test : ndarray of shape (n, n_outputs)
    threshold : float, default=0.01
        End-effector error (m) below which a test point counts as a success.

    Returns
    -------
    ModelScores
    """
    x_true = as_2d_float(x_test, "x_test")
    x_pred = np.asarray(model.predict(as_2d_float(theta_test, "theta_test")), dtype=float)
    x_pred = x_pred.reshape(x_true.shape)
    err = np.linalg.norm(x_pred - x_true, axis=1)
    return ModelScores(
        rmse=float(np.sqrt(np.mean(err**2))),
        mean_error=float(np.mean(err)),
        max_error=float(np.max(err)),
        success_rate=float(np.mean(err < threshold)),
    )


def make_learner(name: str = "lwpr", **params):
    """A model learner by name: ``'lwpr'`` (the paper's) or ``'knn'``.

    Parameters
    ----------
    name : {'lwpr', 'knn'}
        ``'lwpr'``: :class:`local_procrustes.models.LWPR`, defaulting to the
        paper's setting :data:`PAPER_LWPR_PARAMS`; ``'knn'``: distance-weighted
        k-nearest neighbours (k = 5), a fast stand-in for tests.
    **params
        Constructor parameters, overriding the defaults.

    Returns
    -------
    estimator
        An unfitted scikit-learn regressor. Any other regressor can be passed
        to :func:`transfer_and_evaluate` directly.
    """
    check_choice(name, "learner", ("lwpr", "knn"))
    if name == "lwpr":
        from .models import LWPR

        return LWPR(**{**PAPER_LWPR_PARAMS, **params})
    from sklearn.neighbors import KNeighborsRegressor

    return KNeighborsRegressor(**{"n_neighbors": 5, "weights": "distance", **params})


DEFAULT_MAPPING = "auto"
"""The library's default mapping (:func:`make_mapping`):
:class:`~local_procrustes.mappings.AutoMapping`, the lowest held-out error among PA
and GP-corrected maps (measured best on real arms, BENCHMARKS.md "Real arms"); pass
``mapping="auto"`` to :func:`transfer_and_evaluate`."""


def make_mapping(name: str = DEFAULT_MAPPING, **params):
    """A mapping estimator by its registered name (:func:`local_procrustes.mappings.make_mapping`).

    Parameters
    ----------
    name : str, default='auto'
        One of :func:`local_procrustes.mappings.mapping_names`: ``'auto'``
        (:class:`~local_procrustes.mappings.AutoMapping`, the default),
        ``'pa'`` (:class:`~local_procrustes.Procrustes`), ``'lpa'``
        (:class:`~local_procrustes.LocalProcrustes` as the paper defines it),
        ``'gp'`` (:class:`~local_procrustes.mappings.LocalGPMapping`), …
    **params
        Constructor parameters (``width=`` for the names that need the row width).

    Returns
    -------
    estimator
        An unfitted mapping estimator.
    """
    from .mappings import make_mapping as _make

    return _make(name, **params)


def _check_n_joints(n_joints: int, width: int) -> None:
    check_int(n_joints, "n_joints", low=1)
    if n_joints >= width:
        raise ValueError(
            f"n_joints={n_joints} leaves no end-effector columns in rows of width {width}; "
            "rows are [theta (n_joints), x (n_outputs)]."
        )


class SupportGate(NamedTuple):
    """Which rows a support gate keeps (:func:`support_gate`)."""

    keep: np.ndarray
    """Boolean mask of the rows whose support reaches the threshold."""
    log_likelihood: np.ndarray
    """Every row's support score (``mapping.support(X).log_likelihood``)."""
    threshold: float
    """The support score a row needs to be kept."""


def support_gate(
    mapping,
    X_source,
    quantile: float | None = None,
    *,
    log_likelihood: float | None = None,
) -> SupportGate:
    """Keep the source rows that the mapping's training pairs back well enough.

    One rule for every mapping with a support score (``mapping.has_support``:
    LPA's source mixture, the GP mapping's distance to its pairs, an
    :class:`~local_procrustes.mappings.AutoMapping` whose chosen candidate has
    one): a row is kept when ``mapping.support(X).log_likelihood`` reaches the
    threshold, which is ``mapping.support_threshold(quantile)`` (a quantile of
    the training pairs' own scores, so that about a share `quantile` of points
    distributed like the pairs is dropped, and every point far from them) or
    the score `log_likelihood` itself.

    Parameters
    ----------
    mapping : fitted mapping estimator
        A mapping with a support score.
    X_source : array-like of shape (n_rows, n_source)
        Source rows to gate.
    quantile : float in [0, 1], optional
        The threshold as a quantile of the training pairs' support.
    log_likelihood : float, optional
        The threshold as a (finite) support score. Give exactly one of
        `quantile` and `log_likelihood`.

    Returns
    -------
    SupportGate
        ``keep`` (bool mask), ``log_likelihood`` (every row's score) and
        ``threshold``.

    Raises
    ------
    ValueError
        If the mapping has no support score, if not exactly one threshold is
        given, or if `log_likelihood` is not finite (NaN would keep no row).
    """
    if (quantile is None) == (log_likelihood is None):
        raise ValueError("give exactly one of quantile and log_likelihood for the support gate")
    if not getattr(mapping, "has_support", False):
        raise ValueError(
            "a support gate needs a mapping with a support score (LPA's source mixture, the "
            f"GP mapping's distance to its pairs); {type(mapping).__name__} has none"
        )
    if quantile is not None:
        check_real(quantile, "quantile", low=0.0, high=1.0)
        threshold = float(mapping.support_threshold(quantile))
    else:
        check_real(log_likelihood, "log_likelihood")
        threshold = float(log_likelihood)
    scores = np.asarray(mapping.support(X_source).log_likelihood, dtype=float)
    return SupportGate(scores >= threshold, scores, threshold)


def _select_transferred(
    mapping, Z_source: np.ndarray, Z_transferred: np.ndarray, min_support: float | None = None
) -> np.ndarray:
    """Boolean mask of the transferred rows that train the target model.

    Keeps every row without a gate; with ``min_support=q``, the rows of
    :func:`support_gate` at the quantile ``q`` (see the module docstring).
    """
    if min_support is None:
        return np.ones(Z_transferred.shape[0], dtype=bool)
    return support_gate(mapping, Z_source, min_support).keep


def _fit_model(learner, theta: np.ndarray, x: np.ndarray):
    model = clone(make_learner() if learner is None else learner)
    return model.fit(theta, x)


def transfer_and_evaluate(
    mapping,
    Z_source: np.ndarray | None,
    Z_source_pairs: np.ndarray | None,
    Z_target_pairs: np.ndarray,
    theta_test: np.ndarray,
    x_test: np.ndarray,
    *,
    n_joints: int,
    learner=None,
    Z_target_true: np.ndarray | None = None,
    train_on: TrainOn = "both",
    threshold: float = SUCCESS_THRESHOLD,
    method: str | None = None,
    min_support: float | None = None,
    residual_learner=None,
    source_model=None,
) -> TransferResult:
    """Fit a mapping, transfer the source data, train and score the target model.

    Parameters
    ----------
    mapping : estimator, str or None
        Anything with ``fit(X_source, X_target)`` and ``predict(X_source)``
        (cloned before fitting when it is a scikit-learn estimator), or a name
        for :func:`make_mapping`: ``'auto'`` (:data:`DEFAULT_MAPPING`, the
        recommended default), ``'pa'``, ``'lpa'``, ``'gp'``. ``None``: no
        transfer, the model learns from `Z_target_pairs` only.
    Z_source : ndarray of shape (n_source, n_joints + n_outputs) or None
        The source robot's large dataset, rows ``[theta, x]``, to transfer.
        Ignored (may be None) without a mapping.
    Z_source_pairs, Z_target_pairs : ndarray of shape (n_train, n_joints + n_outputs)
        Corresponding rows of the two robots; the mapping is fitted on them.
        Without a mapping only `Z_target_pairs` is used.
    theta_test, x_test : ndarray
        Fresh target test samples: joints (n_test, n_joints) and true
        end-effector positions (n_test, n_outputs).
    n_joints : int
        Number of leading joint columns of every row (the target's).
    learner : regressor or None
        Learns ``theta -> x``; cloned for every use. ``None``: LWPR with the
        paper's setting (:func:`make_learner`).
    Z_target_true : ndarray of shape (n_source, n_joints + n_outputs), optional
        The target's true rows for the points of `Z_source` (known in
        simulation); enables the mapping scores.
    train_on : {'both', 'transferred', 'target'}, default='both'
        Model training data: transferred rows plus the target's own samples,
        transferred rows only, or the target's samples only.
    threshold : float, default=0.01
        Success threshold on the end-effector error (m).
    method : str, optional
        Name stored in the result; defaults to ``'no_transfer'`` without a
        mapping and to the mapping's class name otherwise.
    min_support : float in [0, 1) or None, default=None
        Support gate (LocalProcrustes mappings only): train on the transferred
        rows whose source log-likelihood is at least this quantile of the
        training pairs' own log-likelihoods; the mapping scores still cover all
        rows. None keeps every row.
    residual_learner : regressor or None, default=None
        Residual transfer (needs a mapping): after the model is trained, a
        clone of this regressor is fitted on the residuals ``x - model(theta)``
        of the target's own pairs, and the scored model is ``model +
        residual`` (:class:`~local_procrustes.models.ResidualRegressor`).
        Measured (BENCHMARKS.md, "Is the transfer worth it?", LPA transfer
        with ``train_on='transferred'`` and an ARD GP on the residuals,
        :func:`~local_procrustes.models.make_gp`): on the 2-link arms at
        N = 200 pairs LWPR 6.73 -> 1.05 mm and MLP 1.82 -> 0.0015 mm; no gain
        with k-NN or on the 6-DoF arms, and never better than a GP on the
        target points alone. Use it with a local or online learner (LWPR) on
        arms with few joints, and with ``train_on='transferred'``: a learner
        that interpolates its training rows leaves no residual at the target
        pairs it was trained on. None (the default) scores the model as trained.
    source_model : fitted regressor, callable or None, default=None
        Feature transfer, for arms that share a joint space: the source arm's
        end-effector position at given joints (``predict(theta)`` or
        ``source_model(theta)``, e.g. its known forward kinematics). The
        learner's inputs become ``[theta, source_model(theta)]``
        (:class:`~local_procrustes.models.FeatureTransferRegressor`), for the
        transferred rows and the target's own alike. Measured (same section,
        the source's exact kinematics): the best model at N >= 100 pairs on
        every arm with a GP or MLP learner (without any mapping: 2-link
        N = 25 GP 0.42 -> 0.013 mm; 6-DoF N = 100 GP 81 -> 21 mm); smaller
        gains with k-NN (2-link N = 100: 42.8 -> 40.8 mm) or LWPR (N = 400:
        6.55 -> 5.12 mm). None (the default) learns from ``theta`` only.

    Returns
    -------
    TransferResult
    """
    check_choice(train_on, "train_on", _TRAIN_ON)
    if residual_learner is not None:
        if mapping is None:
            raise ValueError(
                "residual_learner needs a mapping: without transfer the model already "
                "learns from the target's own pairs; got mapping=None."
            )
        if not (hasattr(residual_learner, "fit") and hasattr(residual_learner, "predict")):
            raise TypeError(
                "residual_learner must be a regressor with fit and predict; "
                f"got {type(residual_learner).__name__}."
            )
    if source_model is not None and not (
        hasattr(source_model, "predict") or callable(source_model)
    ):
        raise TypeError(
            "source_model must be a fitted regressor with predict or a callable "
            f"theta -> x_source; got {type(source_model).__name__}."
        )
    if min_support is not None:
        check_real(min_support, "min_support", low=0.0, high=1.0)
    check_real(threshold, "threshold", low=0.0, low_inclusive=False)
    Zt_pairs = as_2d_float(Z_target_pairs, "Z_target_pairs")
    _check_n_joints(n_joints, Zt_pairs.shape[1])
    nan = float("nan")
    scores = MappingScores(nan, nan, nan, nan)
    n_clusters = None
    mapping_time = 0.0
    kept_fraction = nan
    if mapping is None:
        if train_on == "transferred":
            raise ValueError("train_on='transferred' needs a mapping; got mapping=None.")
        Z_model = Zt_pairs
        method = method or "no_transfer"
    else:
        if Z_source is None or Z_source_pairs is None:
            raise ValueError("a mapping needs Z_source and Z_source_pairs; got None.")
        Zs = as_2d_float(Z_source, "Z_source")
        Zs_pairs = as_2d_float(Z_source_pairs, "Z_source_pairs")
        if Zs.shape[1] != Zs_pairs.shape[1]:
            raise ValueError(
                f"Z_source has {Zs.shape[1]} columns but Z_source_pairs has {Zs_pairs.shape[1]}."
            )
        if Zs_pairs.shape[0] != Zt_pairs.shape[0]:
            raise ValueError(
                "Z_source_pairs and Z_target_pairs must be row-paired; got "
                f"{Zs_pairs.shape[0]} and {Zt_pairs.shape[0]} rows."
            )
        if isinstance(mapping, str):
            mapping = make_mapping(mapping)
        est = clone(mapping) if hasattr(mapping, "get_params") else mapping
        start = time.perf_counter()
        est.fit(Zs_pairs, Zt_pairs)
        Z_transferred = np.asarray(est.predict(Zs), dtype=float)
        mapping_time = time.perf_counter() - start
        if Z_transferred.shape != (Zs.shape[0], Zt_pairs.shape[1]):
            raise ValueError(
                f"the mapping returned shape {Z_transferred.shape}; expected "
                f"{(Zs.shape[0], Zt_pairs.shape[1])} (rows in the target's columns)."
            )
        n_clusters = getattr(est, "n_clusters_", None)
        n_clusters = None if n_clusters is None else int(n_clusters)
        if Z_target_true is not None:
            scores = mapping_scores(Z_transferred, Z_target_true, n_joints, threshold)
        keep = _select_transferred(est, Zs, Z_transferred, min_support)
        if train_on == "transferred" and not keep.any():
            raise ValueError(
                f"the support gate (min_support={min_support}) kept none of the "
                f"{keep.size} transferred rows; lower min_support or train on 'both'"
            )
        kept_fraction = float(np.mean(keep))
        parts = []
        if train_on in ("both", "transferred"):
            parts.append(Z_transferred[keep])
        if train_on in ("both", "target"):
            parts.append(Zt_pairs)
        Z_model = np.vstack(parts)
        method = method or type(mapping).__name__.lower()
    start = time.perf_counter()
    if source_model is None:
        model = _fit_model(learner, Z_model[:, :n_joints], Z_model[:, n_joints:])
    else:
        from .models import FeatureTransferRegressor

        # Not cloned as a whole: clone() would unfit a fitted source model. The
        # wrapper clones the learner itself.
        base = make_learner() if learner is None else learner
        model = FeatureTransferRegressor(source_model, base)
        model.fit(Z_model[:, :n_joints], Z_model[:, n_joints:])
    if residual_learner is not None:
        from .models import ResidualRegressor

        model = ResidualRegressor(model, residual_learner).fit(
            Zt_pairs[:, :n_joints], Zt_pairs[:, n_joints:]
        )
    model_time = time.perf_counter() - start
    ms = model_scores(model, theta_test, x_test, threshold)
    return TransferResult(
        method=method,
        n_train=int(Zt_pairs.shape[0]),
        n_model_data=int(Z_model.shape[0]),
        kept_fraction=kept_fraction,
        mapping_rmse=scores.rmse,
        mapping_rmse_x=scores.rmse_x,
        mapping_mean_error_x=scores.mean_error_x,
        mapping_success_rate=scores.success_rate,
        model_rmse=ms.rmse,
        model_mean_error=ms.mean_error,
        model_max_error=ms.max_error,
        success_rate=ms.success_rate,
        n_clusters=n_clusters,
        mapping_time=mapping_time,
        model_time=model_time,
    )


def no_transfer(
    Z_target: np.ndarray,
    theta_test: np.ndarray,
    x_test: np.ndarray,
    *,
    n_joints: int,
    learner=None,
    threshold: float = SUCCESS_THRESHOLD,
    source_model=None,
) -> TransferResult:
    """The target model learned from the target's own samples only (method ``no_transfer``).

    Same code path as :func:`transfer_and_evaluate` with ``mapping=None``.
    With `source_model` (see there) it is feature transfer: the learner's
    inputs are ``[theta, source_model(theta)]`` and the method is
    ``'feature_transfer'``.
    """
    return transfer_and_evaluate(
        None,
        None,
        None,
        Z_target,
        theta_test,
        x_test,
        n_joints=n_joints,
        learner=learner,
        threshold=threshold,
        method="no_transfer" if source_model is None else "feature_transfer",
        source_model=source_model,
    )


def ground_truth(
    Z_target_truth: np.ndarray,
    theta_test: np.ndarray,
    x_test: np.ndarray,
    *,
    n_joints: int,
    learner=None,
    threshold: float = SUCCESS_THRESHOLD,
    method: str = "ground_truth",
) -> TransferResult:
    """The ground-truth model: the learner on plenty of true target data (Sec. IV-A).

    Same code path as :func:`transfer_and_evaluate` with ``mapping=None``;
    ``n_train`` of the result is the size of `Z_target_truth`.
    """
    return transfer_and_evaluate(
        None,
        None,
        None,
        Z_target_truth,
        theta_test,
        x_test,
        n_joints=n_joints,
        learner=learner,
        threshold=threshold,
        method=method,
    )


# -- learning the target's model, with a verdict (issue 24) ---------------------------------------
# Implemented in :mod:`local_procrustes.models.learn` (this module is at its size limit) and
# loaded on first use: importing it pulls in the learners (LWPR's numba kernels), which
# plain transfers do not need.
_LEARN_NAMES = ("DEFAULT_LEARNER", "LearnResult", "LearnVerdict", "learn_target_model")
if TYPE_CHECKING:
    from .models.learn import DEFAULT_LEARNER, LearnResult, LearnVerdict, learn_target_model


def __getattr__(name: str):
    if name in _LEARN_NAMES:
        from .models import learn

        return getattr(learn, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "DEFAULT_LEARNER",
    "DEFAULT_MAPPING",
    "PAPER_LWPR_PARAMS",
    "SUCCESS_THRESHOLD",
    "LearnResult",
    "LearnVerdict",
    "MappingScores",
    "ModelScores",
    "SupportGate",
    "TransferResult",
    "ground_truth",
    "learn_target_model",
    "make_learner",
    "make_mapping",
    "mapping_scores",
    "model_scores",
    "no_transfer",
    "support_gate",
    "transfer_and_evaluate",
]
