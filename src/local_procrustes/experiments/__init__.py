"""The paper's experiments (Sec. IV), one module each, as data.

An experiment module defines

- ``NAME``: its name on the command line;
- ``Config``: a frozen dataclass of every setting, with an ``n_runs`` field;
- ``SCALES``: ``{"tiny": Config, "quick": Config, "paper": Config}`` (tiny is for tests);
- ``run(config, seed) -> list[dict]``: one run, pure: the same config and seed give the
  same rows anywhere (the runner adds the ``experiment``, ``run`` and ``seed`` columns);
- optionally ``artefacts(config, seed) -> dict[str, ndarray]``: arrays a figure needs
  beyond the rows (error maps, ellipses, trajectories), computed once with the first
  run's seed and saved as ``artefacts.npz``;
- ``figures(rows, artefacts, out_dir) -> list[Path]``: PNGs drawn from the saved rows
  (CSV cells as strings) and artefacts only;
- ``claims(rows, artefacts) -> list[Claim]``: the paper's claims, measured on the rows;
- optionally ``SUMMARY_COLUMNS``: the columns averaged in the report's results table.

Adding an experiment is one module plus one line in :data:`REGISTRY`.
"""

from __future__ import annotations

from importlib import import_module
from types import ModuleType
from typing import Any

REGISTRY: dict[str, str] = {
    "learn": "local_procrustes.experiments.learn",
    "twolink": "local_procrustes.experiments.twolink",
    "linksweep": "local_procrustes.experiments.linksweep",
    "threedof": "local_procrustes.experiments.threedof",
    "trajectory": "local_procrustes.experiments.trajectory",
    "baselines": "local_procrustes.experiments.baselines",
    "hetero": "local_procrustes.experiments.hetero",
    "correspondence": "local_procrustes.experiments.correspondence",
    "realarms": "local_procrustes.experiments.realarms",
    "dynamics": "local_procrustes.experiments.dynamics",
    "babbling": "local_procrustes.experiments.babbling",
}
"""Experiment name -> module. ``all`` on the command line means every entry, in order."""

SCALE_NAMES = ("tiny", "quick", "paper")


def names() -> list[str]:
    """Names of all registered experiments, in registry order."""
    return list(REGISTRY)


def get(name: str) -> ModuleType:
    """The module of experiment `name`.

    Raises
    ------
    ValueError
        If no experiment of that name is registered.
    """
    if name not in REGISTRY:
        raise ValueError(f"unknown experiment {name!r}; known: {', '.join(REGISTRY)} (or 'all')")
    return import_module(REGISTRY[name])


def config_for(name: str, scale: str = "quick", overrides: dict[str, Any] | None = None):
    """The config of experiment `name` at `scale`, with `overrides` applied.

    Parameters
    ----------
    name : str
        A registered experiment.
    scale : {'tiny', 'quick', 'paper'}
    overrides : dict, optional
        Field values replacing the scale's (e.g. from a TOML file).

    Returns
    -------
    Config
        The experiment's frozen config dataclass.
    """
    module = get(name)
    if scale not in module.SCALES:
        raise ValueError(f"unknown scale {scale!r} for {name}; known: {sorted(module.SCALES)}")
    config = module.SCALES[scale]
    if not overrides:
        return config
    from ._common import with_overrides

    return with_overrides(config, overrides)


def __getattr__(name: str):
    # Claim and with_overrides load on first use: `lpa --help` lists the experiments'
    # names without importing NumPy and the estimators behind _common.
    if name in ("Claim", "with_overrides"):
        from . import _common

        return getattr(_common, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["REGISTRY", "SCALE_NAMES", "Claim", "config_for", "get", "names"]
