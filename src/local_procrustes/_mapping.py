"""The mapping contract: one base class for every mapping, one registry of mapping names.

A *mapping* learns, from row-paired samples ``(s_i, t_i)`` of a source and a
target robot, a function ``t ≈ f(s)`` (Sec. II of Makondo et al. 2015: PA,
LPA, and the estimators built on them). :class:`MappingEstimator` does the
work they share, as POT's ``BaseTransport`` does for its transport
variants: it validates the pairs and the parameters, refuses fewer pairs
than the model can be determined from, records the widths, the target
columns copied exactly from a source column (``copy_identical``) and the
column names, and holds the persistence and the description; a subclass
adds one solver (``_fit``) and one prediction (``_predict``).

The registry maps the names users and experiments type (``"pa"``, ``"lpa"``,
``"gp_identity"``, ``"auto"``, …) to factories. Each mapping module registers
its own names when it is imported (:func:`register_mapping`), so this module
knows no mapping class and the layers stay one-way; import
:mod:`local_procrustes.mappings` (which imports them all) before asking
:func:`make_mapping` for a name.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.utils.validation import check_is_fitted

from ._serialization import SerializableMixin, serializable_class
from ._validation import as_2d_float, check_n_features, check_paired, check_target_present

__all__ = [
    "MappingEstimator",
    "check_mapping_names",
    "identical_columns",
    "make_mapping",
    "mapping_names",
    "mapping_summary",
    "nested_state",
    "register_mapping",
    "restore_nested",
]


def identical_columns(X_source: np.ndarray, X_target: np.ndarray, rtol: float = 1e-9) -> np.ndarray:
    """For each target column, the source column equal to it in every row, or -1.

    Equal means ``|s - t| <= rtol · max(1, max|t|)`` in every row: a logged
    copy, or positions matched by inverse kinematics to 1e-10 m
    (:func:`~local_procrustes.datasets.workspace_pairs`); 1e-9 is also the
    exactness the copied columns promise. The same-index source column is
    preferred.
    """
    n_target = X_target.shape[1]
    out = np.full(n_target, -1, dtype=np.int64)
    for j in range(n_target):
        t = X_target[:, j]
        tol = rtol * max(1.0, float(np.max(np.abs(t))))
        order = [j] if j < X_source.shape[1] else []
        order += [i for i in range(X_source.shape[1]) if i != j]
        for i in order:
            if np.max(np.abs(X_source[:, i] - t)) <= tol:
                out[j] = i
                break
    return out


def _check_names(names, width: int, what: str) -> list[str] | None:
    if names is None:
        return None
    if isinstance(names, str):
        raise TypeError(f"{what} must be a sequence of column names, not one string.")
    names = [str(name) for name in names]
    if len(names) != width:
        raise ValueError(f"{what} names {len(names)} columns; the rows have {width}.")
    return names


class MappingEstimator(SerializableMixin, RegressorMixin, BaseEstimator):
    """Base class of the mappings from source rows to target rows.

    Subclasses implement the hooks below; the public methods are written once
    here. ``fit`` → ``_validate_params()``, the pairs' checks, ``_min_pairs``,
    the widths and ``copy_from_`` (when the class has a ``copy_identical``
    parameter), then ``_fit(Xs, Xt)``; ``predict`` → the input's checks,
    ``_predict(X)``, then the copied columns.

    Hooks
    -----
    _validate_params() -> None
        Check the constructor's parameters (raise ValueError/TypeError).
    _min_pairs(n_source, n_target) -> int
        The fewest pairs the model is determined from (default 2).
    _fit(Xs, Xt) -> None
        Fit on validated float64 arrays of shapes (n, n_source), (n, n_target).
    _predict(X) -> ndarray of shape (n, n_target)
    _state() -> (dict, dict) and _load_state(state, arrays) -> None
        The subclass's own fitted attributes, for the safe model format.
    _describe() -> dict
        Extra entries of :meth:`describe`.
    support(X) -> a named tuple with ``log_likelihood`` and ``far`` or ``mass``
        Only where the model has a support score (see :attr:`has_support`).
    """

    _abstract = True  # not a class a model file can name

    # -- hooks -----------------------------------------------------------------------------------
    def _validate_params(self) -> None:
        """Check the constructor's parameters (none by default)."""

    def _min_pairs(self, n_source: int, n_target: int) -> int:
        return 2

    def _fit(self, Xs: np.ndarray, Xt: np.ndarray) -> None:
        raise NotImplementedError

    def _predict(self, X: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _state(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        return {}, {}

    def _load_state(self, state: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        """Restore what :meth:`_state` stored."""

    def _describe(self) -> dict[str, Any]:
        return {}

    # -- the shared work -------------------------------------------------------------------------
    @property
    def _copies(self) -> bool:
        return bool(getattr(self, "copy_identical", False))

    def _check_copy_param(self) -> None:
        if "copy_identical" in self.get_params(deep=False) and not isinstance(
            self.copy_identical, (bool, np.bool_)
        ):
            raise TypeError(f"copy_identical must be a bool; got {self.copy_identical!r}.")

    def fit(self, X_source, X_target, *, source_columns=None, target_columns=None):
        """Fit the mapping on row-paired data.

        Parameters
        ----------
        X_source : array-like of shape (n_samples, n_source)
            Source rows.
        X_target : array-like of shape (n_samples, n_target) or (n_samples,)
            Target rows, row-paired with `X_source`; a 1-D array is one column
            (`predict` then returns 1-D).
        source_columns, target_columns : sequence of str, optional
            Names of the columns (kept as ``source_columns_`` /
            ``target_columns_`` and saved with the model, so that it can read
            tables by name).

        Returns
        -------
        self : MappingEstimator
        """
        self._check_copy_param()
        self._validate_params()
        name = type(self).__name__
        check_target_present(X_target, name)
        Xs, Xt, target_1d = check_paired(X_source, X_target, min_rows=2)
        source_names = _check_names(source_columns, Xs.shape[1], "source_columns")
        target_names = _check_names(target_columns, Xt.shape[1], "target_columns")
        if (source_names is None) != (target_names is None):
            raise ValueError("give both source_columns and target_columns, or neither.")
        need = self._min_pairs(Xs.shape[1], Xt.shape[1])
        if Xs.shape[0] < need:
            raise ValueError(
                f"{name} needs at least {need} pairs to determine a map from {Xs.shape[1]} "
                f"source to {Xt.shape[1]} target columns; got {Xs.shape[0]}."
            )
        self._target_1d = target_1d
        self.n_features_in_, self.n_targets_ = Xs.shape[1], Xt.shape[1]
        if self._copies:
            self.copy_from_ = identical_columns(Xs, Xt)
        else:
            self.copy_from_ = np.full(self.n_targets_, -1, dtype=np.int64)
        self._fit(Xs, Xt)
        self.source_columns_, self.target_columns_ = source_names, target_names
        return self

    def _check_X(self, X_source) -> np.ndarray:
        check_is_fitted(self)
        X = as_2d_float(X_source, "X_source")
        check_n_features(X, self.n_features_in_, type(self).__name__)
        return X

    def _finish(self, X: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Copied columns from `X`, and the 1-D shape of a 1-D target."""
        copied = self.copy_from_ >= 0
        if copied.any():
            out[:, copied] = X[:, self.copy_from_[copied]]
        return out[:, 0] if self._target_1d else out

    def predict(self, X_source) -> np.ndarray:
        """Map source rows into the target space.

        Parameters
        ----------
        X_source : array-like of shape (n_queries, n_source)

        Returns
        -------
        X_target : ndarray of shape (n_queries, n_target)
            (or (n_queries,) when the model was fitted on a 1-D target).
        """
        X = self._check_X(X_source)
        out = np.asarray(self._predict(X), dtype=np.float64).reshape(X.shape[0], self.n_targets_)
        return self._finish(X, out)

    @property
    def has_support(self) -> bool:
        """Whether :meth:`support` scores how well the training pairs back a row."""
        return type(self).support is not MappingEstimator.support

    def support(self, X_source):
        """How well the training pairs back each row; not every mapping has a score.

        Raises
        ------
        NotImplementedError
            If the mapping has none (see :attr:`has_support`).
        """
        raise NotImplementedError(f"{type(self).__name__} has no support score")

    def describe(self) -> dict[str, Any]:
        """What the fitted mapping is, as ``{label: value}`` for ``lpa inspect`` and logs."""
        check_is_fitted(self)
        copied = np.flatnonzero(self.copy_from_ >= 0)
        out: dict[str, Any] = {
            "model": type(self).__name__,
            "source columns": self.n_features_in_,
            "target columns": self.n_targets_,
        }
        if self.source_columns_ is not None:
            out["source names"] = ", ".join(self.source_columns_)
            out["target names"] = ", ".join(self.target_columns_)
        if self._copies:
            names = self.target_columns_ or [f"c{j}" for j in range(self.n_targets_)]
            out["copied exactly"] = ", ".join(names[j] for j in copied) or "none"
        out.update(self._describe())
        return out

    # -- persistence (see _serialization.SerializableMixin) --------------------------------------
    def _get_state(self):
        state, arrays = self._state()
        state = {
            "n_features_in_": self.n_features_in_,
            "n_targets_": self.n_targets_,
            "target_1d": self._target_1d,
            **state,
        }
        arrays = dict(arrays)
        if self._copies:
            arrays["copy_from_"] = self.copy_from_
        self._columns_state(state)
        return state, arrays

    def _set_state(self, state, arrays):
        self.n_features_in_ = int(state["n_features_in_"])
        self.n_targets_ = int(state["n_targets_"])
        self._target_1d = bool(state["target_1d"])
        if "copy_from_" in arrays:
            self.copy_from_ = np.asarray(arrays["copy_from_"], dtype=np.int64)
            if self.copy_from_.shape != (self.n_targets_,):
                raise ValueError("copy_from_ does not match the target width")
        else:
            self.copy_from_ = np.full(self.n_targets_, -1, dtype=np.int64)
        self._load_state(state, arrays)
        self.source_columns_ = self.target_columns_ = None
        self._restore_columns(state)

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        tags.target_tags.required = True
        return tags


# -- nested estimators (a base map, an AutoMapping's winner) -------------------------------------
def nested_state(est, prefix: str) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The JSON entry and the prefixed arrays of a fitted estimator held by another."""
    est_state, est_arrays = est._get_state()
    entry = {"class": type(est).__name__, "params": est.get_params(deep=False), "state": est_state}
    return entry, {prefix + k: v for k, v in est_arrays.items()}


def restore_nested(entry: dict[str, Any], arrays: dict[str, np.ndarray], prefix: str):
    """The estimator :func:`nested_state` stored, rebuilt from the package's saved classes."""
    cls = serializable_class(entry["class"])
    est = cls(**entry["params"])
    est._set_state(
        entry["state"], {k[len(prefix) :]: v for k, v in arrays.items() if k.startswith(prefix)}
    )
    return est


# -- the registry of mapping names ---------------------------------------------------------------
class _Entry(NamedTuple):
    factory: Callable[..., MappingEstimator]
    summary: str
    needs_width: bool


_REGISTRY: dict[str, _Entry] = {}


def register_mapping(name: str, summary: str, *, needs_width: bool = False) -> Callable:
    """Register ``factory(width, random_state, **params)`` under `name` (a decorator).

    Called by each mapping module for its own names; a name is registered once.
    """

    def decorate(factory: Callable[..., MappingEstimator]) -> Callable[..., MappingEstimator]:
        if name in _REGISTRY and _REGISTRY[name].factory is not factory:
            raise ValueError(f"the mapping name {name!r} is registered twice")
        _REGISTRY[name] = _Entry(factory, summary, needs_width)
        return factory

    return decorate


def mapping_names() -> tuple[str, ...]:
    """The registered mapping names, in the order of registration."""
    return tuple(_REGISTRY)


def mapping_summary(name: str) -> str:
    """One line on what the mapping `name` is."""
    return _entry(name).summary


def _entry(name: str) -> _Entry:
    if not isinstance(name, str) or name not in _REGISTRY:
        raise ValueError(f"unknown mapping {name!r}; known: {', '.join(_REGISTRY)}.")
    return _REGISTRY[name]


def make_mapping(
    name: str, *, width: int | None = None, random_state=None, **params
) -> MappingEstimator:
    """An unfitted mapping by its registered name.

    Parameters
    ----------
    name : str
        One of :func:`mapping_names` (e.g. ``"pa"``, ``"lpa"``, ``"gp"``,
        ``"gp_identity"``, ``"auto"``).
    width : int, optional
        Width of the source rows, for the names whose parameters depend on it
        (``"lpa_nmin4"``: ``n_min = 4 · width``).
    random_state : int, RandomState, Generator or None
        Passed to the estimator (ignored by the deterministic ones, e.g. PA).
    **params
        Constructor parameters, overriding the name's.

    Returns
    -------
    MappingEstimator
    """
    entry = _entry(name)
    if entry.needs_width and width is None:
        raise ValueError(f"the mapping {name!r} needs the source width (width=).")
    return entry.factory(width, random_state, **params)


def check_mapping_names(names: Sequence[str]) -> list[str]:
    """`names` as a list, each a registered name (ValueError naming the unknown ones)."""
    if isinstance(names, str):
        raise TypeError("give a sequence of mapping names, not one string.")
    names = list(names)
    unknown = [n for n in names if n not in _REGISTRY]
    if unknown:
        raise ValueError(f"unknown mapping {unknown[0]!r}; known: {', '.join(_REGISTRY)}.")
    return names
