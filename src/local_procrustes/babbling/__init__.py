"""Goal babbling: an online inverse-model learner, GoalBabbling, and transfer into babbling.

:class:`LocalLinearInverse` (local linear maps ``x -> q`` with weighted ``partial_fit``),
:class:`GoalBabbling` (online goal babbling from a home posture, resumable),
:class:`Robot` (any ``forward(q) -> x`` with joint limits; adapters for the project's
chains and robot descriptions), :func:`direction_weight` / :func:`efficiency_weight`,
:func:`workspace_grid` / :func:`reaching_scores`, and :func:`transfer_into` (seed the
target's learner with a source's babbling data mapped by LPA, PA or AutoMapping).
"""

from .bootstrap import TransferInfo, transfer_into
from .evaluation import reaching_scores, workspace_grid
from .goal_babbling import GoalBabbling
from .inverse import LocalLinearInverse
from .robot import Robot, as_robot
from .weights import direction_weight, efficiency_weight

__all__ = [
    "GoalBabbling",
    "LocalLinearInverse",
    "Robot",
    "TransferInfo",
    "as_robot",
    "direction_weight",
    "efficiency_weight",
    "reaching_scores",
    "transfer_into",
    "workspace_grid",
]
