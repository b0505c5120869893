"""Pairs from logs, without supervision (the paper's stated limitation, Sec. V).

Every mapping estimator needs row-paired source and target data. These
functions find the pairs in two logs recorded separately, one per robot:

- :func:`pair_by_time`: both robots performed the same task at different
  speeds, phases or sampling rates, perhaps with pauses; dynamic time warping
  (dtaidistance) aligns a shared signal.
- :func:`pair_by_task_space`: both logs carry a position in one shared frame;
  mutual nearest neighbours within a tolerance, with a ratio test.
- :func:`pair_unpaired`: no shared signal; Gromov–Wasserstein optimal
  transport (POT) on the clouds' shapes, refined by alternating a mapping fit
  with re-matching.

Each returns :class:`Correspondences`: source and target row indices, a
confidence a pair and the share of each log that found a partner; pairs by time
also carry fractional row positions (sub-sample alignment), read by
:func:`interpolate_rows`.
"""

from ._interpolation import interpolate_rows
from ._result import Correspondences
from .by_time import pair_by_time
from .task_space import pair_by_task_space
from .unpaired import pair_unpaired

__all__ = [
    "Correspondences",
    "interpolate_rows",
    "pair_by_task_space",
    "pair_by_time",
    "pair_unpaired",
]
