"""Model learners for the robots' forward kinematics: :class:`LWPR`, and adapters for any
scikit-learn regressor (:class:`ResidualRegressor`, :class:`FeatureTransferRegressor`), and
:class:`TargetModel`, the target robot's model that ``lpa learn`` saves, and
:class:`IdentifiedDynamics`, an arm's inverse dynamics identified with its description as the
prior (the learners of the dynamics study are in :mod:`.dynamics`)."""

from .adapters import FeatureTransferRegressor, ResidualRegressor, make_gp
from .identified import IdentifiedDynamics
from .lwpr import LWPR
from .target import TargetModel

__all__ = [
    "LWPR",
    "FeatureTransferRegressor",
    "IdentifiedDynamics",
    "ResidualRegressor",
    "TargetModel",
    "make_gp",
]
