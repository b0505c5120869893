"""The default mapping: the best of PA, LPA and GP-corrected maps on held-out pairs.

:class:`AutoMapping` fits every candidate on all folds of the pairs but one,
``n_splits`` times, scores it on the held-out folds (RMSE of the target rows, Euclidean per row,
over the columns that are not copied exactly) and keeps the candidate with the
lowest validation RMSE among those whose validation maximum error is not above
PA's (PA, a default candidate, always qualifies, so the default choice is never
worse than PA on the held-out pairs in either measure). The winner is then refitted on all pairs.

Target columns equal to a source column in every pair (the joint angles, when
both arms get the same commands) are copied exactly, whatever the winner.

Candidates (names of :data:`CANDIDATES`):

* ``pa`` — :class:`~local_procrustes.Procrustes`;
* ``lpa``, ``lpa_nmin4``, ``lpa_nmin10`` — :class:`~local_procrustes.LocalProcrustes`
  as the paper defines it, with ``n_min`` = its default, 4 and 10 times the row
  width: LPA's hyper-parameter chosen from the pairs by the validation split;
* ``gp_identity``, ``gp_pa``, ``gp_zero``, ``gp_lpa`` —
  :class:`~local_procrustes.mappings.LocalGPMapping` correcting the identity
  (same widths only), PA, nothing, or LPA.

Large sets of pairs are ranked on a random subset of ``max_selection_pairs``
of them (the ranking of smooth maps is stable in N, and this keeps the
selection within a fixed cost); the winner is refitted on every pair.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.utils.validation import check_is_fitted

from .._serialization import SerializableMixin
from .._validation import (
    as_2d_float,
    as_generator,
    check_int,
    check_n_features,
    check_paired,
    check_target_present,
)
from ..local import LocalProcrustes
from ..procrustes import Procrustes
from .gp import LocalGPMapping, identical_columns

__all__ = ["CANDIDATES", "DEFAULT_CANDIDATES", "AutoMapping", "make_candidate"]


def _lpa(factor: int | None) -> Callable:
    def make(width: int, seed: int):
        return LocalProcrustes(n_min=None if factor is None else factor * width, random_state=seed)

    return make


def _gp(base: str) -> Callable:
    def make(width: int, seed: int):
        return LocalGPMapping(base=base, random_state=seed)

    return make


CANDIDATES: dict[str, Callable] = {
    "pa": lambda width, seed: Procrustes(),
    "lpa": _lpa(None),
    "lpa_nmin4": _lpa(4),
    "lpa_nmin10": _lpa(10),
    "gp_identity": _gp("identity"),
    "gp_pa": _gp("procrustes"),
    "gp_zero": _gp("zero"),
    "gp_lpa": _gp("local_procrustes"),
}
"""Candidate name -> ``factory(row_width, seed)`` returning an unfitted estimator."""

DEFAULT_CANDIDATES = ("pa", "lpa", "lpa_nmin4", "gp_identity", "gp_pa", "gp_zero")
"""The candidates of :class:`AutoMapping` by default (``gp_lpa`` and ``lpa_nmin10``
are measured in BENCHMARKS.md but never won there, and cost more)."""

# Classes an AutoMapping file may hold as its winner.
_CLASSES = {
    "Procrustes": Procrustes,
    "LocalProcrustes": LocalProcrustes,
    "LocalGPMapping": LocalGPMapping,
}
_PREFIX = "estimator__"
# Below this many pairs there is nothing to hold out: PA is fitted directly.
_MIN_PAIRS = 10
# While ranking, the GP candidates learn their kernel on at most this many pairs (the
# refitted winner on its own n_hyper): the hyper-parameter search is most of a GP's
# fit, and the ranking of the bases does not hinge on it (BENCHMARKS.md, "Real arms").
_SELECTION_N_HYPER = 300


def make_candidate(name: str, width: int, random_state=None):
    """An unfitted candidate estimator by its name in :data:`CANDIDATES`."""
    if name not in CANDIDATES:
        raise ValueError(f"unknown candidate {name!r}; known: {', '.join(CANDIDATES)}.")
    seed = int(as_generator(random_state).integers(2**31 - 1))
    return CANDIDATES[name](width, seed)


def _row_errors(pred: np.ndarray, truth: np.ndarray) -> np.ndarray:
    return np.sqrt(np.sum((pred - truth) ** 2, axis=1))


class AutoMapping(SerializableMixin, RegressorMixin, BaseEstimator):
    """The mapping with the lowest held-out error among PA, LPA and GP-corrected maps.

    Parameters
    ----------
    candidates : sequence of str or None, default=None
        Names from :data:`CANDIDATES`; None: :data:`DEFAULT_CANDIDATES`. PA is
        always scored (it is the reference of the maximum-error rule) but only
        chosen when listed; if no listed candidate meets PA's maximum error, the
        lowest RMSE wins. ``gp_identity`` is skipped when the sides have
        different widths.
    n_splits : int, default=3
        Folds of the selection pairs: each candidate is fitted ``n_splits``
        times, each time on all folds but one and scored on the held-out one,
        so every selection pair is held out once and the errors are pooled (a
        single 80/20 split measured noisier choices on the Panda -> UR5 pairs,
        whose errors are heavy-tailed).
    max_selection_pairs : int, default=1500
        At most this many pairs (a random subset) are used for the ranking.
    copy_identical : bool, default=True
        Copy target columns that equal a source column in every pair.
    random_state : int, RandomState, Generator or None, default=None
        Seeds the split and every candidate.

    Attributes
    ----------
    best_ : str
        The chosen candidate.
    estimator_ : estimator
        The chosen candidate refitted on all pairs.
    validation_rmse_, validation_max_error_ : dict of str to float
        Held-out RMSE and maximum error of every candidate (inf if it failed to
        fit on the split).
    n_validation_ : int
        Held-out pairs, pooled over the folds (0 below 10 pairs, where PA is
        fitted directly).
    copy_from_ : ndarray of shape (n_targets_,)
        For each target column the copied source column, or -1.
    n_features_in_, n_targets_ : int
        Source and target widths.

    Examples
    --------
    >>> import numpy as np
    >>> from local_procrustes.mappings import AutoMapping
    >>> rng = np.random.default_rng(0)
    >>> q = rng.uniform(-1, 1, size=(200, 2))
    >>> Xs = np.column_stack([q, np.cos(q).sum(1)])
    >>> Xt = np.column_stack([q, 1.5 * np.cos(q).sum(1) + q[:, 0] ** 2])
    >>> auto = AutoMapping(random_state=0).fit(Xs, Xt)
    >>> bool(np.all(auto.predict(Xs)[:, :2] == q))  # the joint columns are copied
    True
    """

    def __init__(
        self,
        candidates: Sequence[str] | None = None,
        n_splits: int = 3,
        max_selection_pairs: int = 1500,
        copy_identical: bool = True,
        random_state=None,
    ):
        self.candidates = candidates
        self.n_splits = n_splits
        self.max_selection_pairs = max_selection_pairs
        self.copy_identical = copy_identical
        self.random_state = random_state

    def _candidate_names(self, same_width: bool) -> list[str]:
        if isinstance(self.candidates, str):
            raise TypeError("candidates must be a sequence of names, not one string.")
        names = list(DEFAULT_CANDIDATES if self.candidates is None else self.candidates)
        for name in names:
            if name not in CANDIDATES:
                raise ValueError(f"unknown candidate {name!r}; known: {', '.join(CANDIDATES)}.")
        if not same_width:
            names = [n for n in names if n != "gp_identity"]
        if not names:
            raise ValueError("no candidate applies to sides of different widths; add 'pa'.")
        return list(dict.fromkeys(names))

    def fit(self, X_source, X_target) -> AutoMapping:
        """Rank the candidates on held-out folds, then refit the winner on all pairs.

        Parameters
        ----------
        X_source : array-like of shape (n_samples, n_source)
        X_target : array-like of shape (n_samples, n_target) or (n_samples,)

        Returns
        -------
        self : AutoMapping
        """
        check_int(self.n_splits, "n_splits", low=2)
        check_int(self.max_selection_pairs, "max_selection_pairs", low=_MIN_PAIRS)
        if not isinstance(self.copy_identical, (bool, np.bool_)):
            raise TypeError(f"copy_identical must be a bool; got {self.copy_identical!r}.")
        check_target_present(X_target, type(self).__name__)
        Xs, Xt, self._target_1d = check_paired(X_source, X_target, min_rows=2)
        n, width = Xs.shape
        self.n_features_in_, self.n_targets_ = width, Xt.shape[1]
        names = self._candidate_names(width == self.n_targets_)
        scored = names if "pa" in names else ["pa", *names]
        rng = as_generator(self.random_state)
        seeds = {name: int(rng.integers(2**31 - 1)) for name in CANDIDATES}
        if self.copy_identical:
            self.copy_from_ = identical_columns(Xs, Xt)
        else:
            self.copy_from_ = np.full(self.n_targets_, -1, dtype=np.int64)
        free = self.copy_from_ < 0
        self.validation_rmse_, self.validation_max_error_ = {}, {}
        if n < _MIN_PAIRS:
            self.n_validation_ = 0
            best = "pa" if "pa" in names else names[0]
        else:
            order = rng.permutation(n)[: min(n, self.max_selection_pairs)]
            folds = np.array_split(order, min(self.n_splits, order.size))
            self.n_validation_ = int(order.size)
            for name in scored:
                errors = []
                try:
                    for k, val in enumerate(folds):
                        train = np.concatenate([f for j, f in enumerate(folds) if j != k])
                        est = CANDIDATES[name](width, seeds[name])
                        if isinstance(est, LocalGPMapping):
                            est.set_params(n_hyper=min(est.n_hyper, _SELECTION_N_HYPER))
                        est.fit(Xs[train], Xt[train])
                        pred = np.asarray(est.predict(Xs[val])).reshape(val.size, -1)
                        errors.append(_row_errors(pred[:, free], Xt[val][:, free]))
                    err = np.concatenate(errors)
                    rmse, worst = float(np.sqrt(np.mean(err**2))), float(err.max())
                except (ValueError, np.linalg.LinAlgError):
                    # A candidate that cannot be fitted on these pairs (too few for its
                    # clusters, a singular kernel) simply does not compete.
                    rmse = worst = math.inf
                self.validation_rmse_[name] = rmse
                self.validation_max_error_[name] = worst
            bound = self.validation_max_error_["pa"]
            allowed = [m for m in names if self.validation_max_error_[m] <= bound] or names
            best = min(allowed, key=lambda m: (self.validation_rmse_[m], names.index(m)))
        self.best_ = best
        self.estimator_ = CANDIDATES[best](width, seeds[best]).fit(Xs, Xt)
        return self

    def predict(self, X_source) -> np.ndarray:
        """Map source rows with the chosen candidate (copied columns exact).

        Parameters
        ----------
        X_source : array-like of shape (n_queries, n_source)

        Returns
        -------
        X_target : ndarray of shape (n_queries, n_target)
            (or (n_queries,) when the model was fitted on a 1-D target).
        """
        check_is_fitted(self)
        X = as_2d_float(X_source, "X_source")
        check_n_features(X, self.n_features_in_, type(self).__name__)
        out = np.asarray(self.estimator_.predict(X), dtype=float).reshape(X.shape[0], -1)
        copied = self.copy_from_ >= 0
        out[:, copied] = X[:, self.copy_from_[copied]]
        return out[:, 0] if self._target_1d else out

    @property
    def n_clusters_(self) -> int | None:
        """Clusters of the chosen LPA (its own or its base map's), else None."""
        check_is_fitted(self)
        est = self.estimator_
        est = getattr(est, "base_estimator_", None) or est
        return getattr(est, "n_clusters_", None)

    @property
    def support(self):
        """The chosen candidate's ``support(X_source)`` (LPA's mixture, or the GP's distance).

        An attribute only when the chosen candidate has one (PA has none), so
        that ``hasattr(auto, "support")`` tells whether support scores exist.
        """
        check_is_fitted(self)
        if not hasattr(self.estimator_, "support"):
            raise AttributeError(f"the chosen candidate {self.best_!r} has no support score")
        return self.estimator_.support

    @property
    def support_threshold(self):
        """The chosen candidate's ``support_threshold(quantile)`` (see :attr:`support`)."""
        check_is_fitted(self)
        if not hasattr(self.estimator_, "support_threshold"):
            raise AttributeError(f"the chosen candidate {self.best_!r} has no support score")
        return self.estimator_.support_threshold

    # -- persistence hooks (see _serialization.SerializableMixin) ------------------------------
    def _get_state(self):
        est = self.estimator_
        est_state, est_arrays = est._get_state()
        state = {
            "n_features_in_": self.n_features_in_,
            "n_targets_": self.n_targets_,
            "target_1d": self._target_1d,
            "best_": self.best_,
            "n_validation_": self.n_validation_,
            # JSON has no infinity: a failed candidate is stored as None.
            "validation_rmse_": {
                k: (v if math.isfinite(v) else None) for k, v in self.validation_rmse_.items()
            },
            "validation_max_error_": {
                k: (v if math.isfinite(v) else None) for k, v in self.validation_max_error_.items()
            },
            "estimator": {
                "class": type(est).__name__,
                "params": est.get_params(deep=False),
                "state": est_state,
            },
        }
        arrays = {"copy_from_": self.copy_from_}
        arrays.update({_PREFIX + k: v for k, v in est_arrays.items()})
        self._columns_state(state)
        return state, arrays

    def _set_state(self, state, arrays):
        self.n_features_in_ = int(state["n_features_in_"])
        self.n_targets_ = int(state["n_targets_"])
        self._target_1d = bool(state["target_1d"])
        self.best_ = str(state["best_"])
        self.n_validation_ = int(state["n_validation_"])
        self.validation_rmse_ = {
            str(k): (math.inf if v is None else float(v))
            for k, v in state["validation_rmse_"].items()
        }
        self.validation_max_error_ = {
            str(k): (math.inf if v is None else float(v))
            for k, v in state["validation_max_error_"].items()
        }
        self.copy_from_ = np.asarray(arrays["copy_from_"], dtype=np.int64)
        if self.copy_from_.shape != (self.n_targets_,):
            raise ValueError("copy_from_ does not match the target width")
        saved = state["estimator"]
        if saved["class"] not in _CLASSES:
            raise ValueError(f"unknown estimator class {saved['class']!r}")
        est = _CLASSES[saved["class"]](**saved["params"])
        est._set_state(
            saved["state"],
            {k[len(_PREFIX) :]: v for k, v in arrays.items() if k.startswith(_PREFIX)},
        )
        if est.n_features_in_ != self.n_features_in_:
            raise ValueError("the stored estimator does not match the source width")
        self.estimator_ = est
        self._restore_columns(state)

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        tags.target_tags.required = True
        return tags
