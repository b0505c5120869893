"""Mappings built on PA and LPA: a local-GP correction and an automatic choice among mappings.

:class:`LocalGPMapping` (a base map plus local exact GP experts) and
:class:`AutoMapping` (the default of the transfer entry points: picks among
PA, LPA and GP-corrected maps by a held-out split of the pairs).
"""

from .auto import CANDIDATES, DEFAULT_CANDIDATES, AutoMapping, make_candidate
from .gp import GPSupport, LocalGPMapping, fit_hyperparameters, identical_columns

__all__ = [
    "CANDIDATES",
    "DEFAULT_CANDIDATES",
    "AutoMapping",
    "GPSupport",
    "LocalGPMapping",
    "fit_hyperparameters",
    "identical_columns",
    "make_candidate",
]
