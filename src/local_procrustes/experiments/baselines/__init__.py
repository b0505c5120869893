"""Is the transfer worth it? PA/LPA against strong mappings and strong no-transfer learners.

One run (one arm pair, one seed, every training size ``N``) returns rows of four kinds:

* ``mapping`` — a source-vector -> target-vector mapping fitted on the N pairs
  (PA, LPA with both cluster errors, the LPA variants (b) and (c), GMR, GP,
  kernel ridge, k-NN, MLP), scored on the transferred source pool: end-effector
  RMSE, success rate (< 1 cm), fit and predict time;
* ``model`` — a forward-kinematics model of the target: ``method='none'``
  (the learner on the N target points), ``'pa'``/``'lpa'`` (the learner on the
  transferred source pool plus the N target points), ``'lpa+res'`` (residual
  transfer (a): the LPA-transferred model plus a GP on its residuals at the N
  target points), ``'feature'`` (feature transfer (d): the learner on
  ``[theta, x_source(theta)]``), and ``'lpa_direct'`` / ``'lpa_direct+res'``
  (no learner at all: ``theta -> LPA([theta, x_source(theta)])``, optionally
  plus a residual GP);
* ``truth`` — the learner on plenty of true target data (the ground-truth
  model of Sec. IV-A), once per seed.

Every row carries ``arm, noise, seed, n_train, kind, method, learner, rmse,
success_rate, fit_time, predict_time, n_clusters``. Times are wall-clock seconds
in the process that ran the row (they are the only non-deterministic fields).

The package, by concern: :mod:`.config` (the arm pairs, the grid, the scales),
:mod:`.estimators` (the compared mappings and learners), :mod:`.variants` (LPA
variants (b) and (c), built on the library's LPA), :mod:`.run` (one run) and
:mod:`.summary` (tables, figures and claims from saved rows).
"""

from .config import (
    ARMS,
    MAPPING_NAMES,
    MODEL_METHODS,
    NAME,
    RUN_COST,
    SCALES,
    Config,
    arm_pair,
)
from .estimators import LEARNERS, MAPPINGS, GMRRegressor, make_learner, make_mapping
from .run import run
from .summary import (
    aggregate,
    claims,
    efficiency_table,
    figures,
    samples_needed,
    samples_to_target,
    tables,
)
from .variants import CV_SHRINKAGES, SharedSpaceLocalProcrustes, ShrunkLocalProcrustes

__all__ = [
    "ARMS",
    "CV_SHRINKAGES",
    "LEARNERS",
    "MAPPINGS",
    "MAPPING_NAMES",
    "MODEL_METHODS",
    "NAME",
    "RUN_COST",
    "SCALES",
    "Config",
    "GMRRegressor",
    "SharedSpaceLocalProcrustes",
    "ShrunkLocalProcrustes",
    "aggregate",
    "arm_pair",
    "claims",
    "efficiency_table",
    "figures",
    "make_learner",
    "make_mapping",
    "run",
    "samples_needed",
    "samples_to_target",
    "tables",
]
