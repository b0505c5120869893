"""Mapping estimators built on PA and LPA, and the one registry of mapping names.

:class:`LocalGPMapping` (a base map plus local exact GP experts) and
:class:`AutoMapping` (the default of the transfer entry points: picks among
PA, LPA and GP-corrected maps by held-out folds of the pairs);
:class:`ChainMapping` (the source's kinematic chain calibrated on the pairs,
names ``"chain"`` and ``"chain_gp"``; :func:`export_urdf` writes its chain as a URDF). Every mapping
derives from :class:`MappingEstimator`; :func:`make_mapping` builds one by
its registered name (:func:`mapping_names`: ``"pa"``, ``"lpa"``, ``"gp"``,
``"gp_identity"``, …, ``"auto"``). Importing this package registers them all.
"""

from .._mapping import (
    MappingEstimator,
    identical_columns,
    make_mapping,
    mapping_names,
    mapping_summary,
)
from ..robots.urdf_export import ChainNames, chain_joint_names, export_urdf
from .auto import DEFAULT_CANDIDATES, AutoMapping
from .chain import ChainMapping
from .gp import GPSupport, LocalGPMapping, fit_hyperparameters

__all__ = [
    "DEFAULT_CANDIDATES",
    "AutoMapping",
    "ChainMapping",
    "ChainNames",
    "GPSupport",
    "LocalGPMapping",
    "MappingEstimator",
    "chain_joint_names",
    "export_urdf",
    "fit_hyperparameters",
    "identical_columns",
    "make_mapping",
    "mapping_names",
    "mapping_summary",
]
