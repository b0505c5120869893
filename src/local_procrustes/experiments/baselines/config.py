"""Configuration of the baselines study: the arm pairs, the grid and the scales."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

NAME = "baselines"
RUN_COST = 280
"""CPU seconds of one run at paper scale, roughly (the runner starts the costliest first)."""
ARMS = ("2link", "3dof", "6dof")
MAPPING_NAMES = (
    "pa",
    "lpa",
    "lpa_paper",
    "lpa_shrunk",
    "lpa_joint",
    "lpa_std",
    "gmr",
    "gp",
    "krr",
    "knn",
    "mlp",
)
MODEL_METHODS = ("none", "pa", "lpa", "lpa+res", "feature", "lpa_direct", "lpa_direct+res")


@dataclass(frozen=True)
class Config:
    """The arm pairs and the grid of training sizes and methods to compare.

    Parameters
    ----------
    n_runs : int
        Seeds (runs) per arm.
    arms : tuple of {'2link', '3dof', '6dof'}
        The paper's 2-link pair (0.3/0.25 m -> 0.6/0.2 m), its 3-DoF pair (same
        links, yaw and two pitches), and a Puma 560 with a variant of other link
        lengths and offsets (position only, over half the joint ranges).
    n_train : tuple of int
        Numbers N of corresponding pairs (= target samples).
    n_source : int
        Size of the source robot's dataset that is transferred.
    n_test : int
        Fresh target test samples for the model errors.
    n_truth : int
        True target samples of the ground-truth model (GP: ``2 * gp_max_rows``).
    mappings, learners, methods : tuple of str
        What to compare (see the module docstring).
    noise : float
        Standard deviation (m) of Gaussian noise on every measured end-effector
        coordinate (source pool, pairs, target samples); test targets are clean.
    gp_max_rows : int
        A GP learner trains on at most this many rows (a random subset of the
        transferred pool; the N target points are always kept): its cost is cubic.
        GP learners, residual GPs and feature-transfer GPs are skipped above
        N = `gp_max_rows`.
    gp_mapping_max_n : int
        The GP, kernel-ridge, GMR and MLP mappings are skipped above this N.
    shrinkage : float or 'cv'
        Pseudo-count of variant (c), ``LocalProcrustes(shrinkage=...)``; ``'cv'``
        chooses it by cross-validation (:class:`.variants.ShrunkLocalProcrustes`).
    gp_restarts : int
        Extra random starts of every GP's hyperparameter optimiser.
    truth : bool
        Whether to compute the ground-truth rows.
    timings : bool
        Whether rows carry wall-clock ``fit_time``/``predict_time`` (off for
        ``lpa reproduce``, whose rows must depend on the seed only).
    """

    n_runs: int = 3
    arms: tuple[str, ...] = ARMS
    n_train: tuple[int, ...] = (25, 50, 100, 200, 400, 1000)
    n_source: int = 2000
    n_test: int = 2000
    n_truth: int = 5000
    mappings: tuple[str, ...] = MAPPING_NAMES
    learners: tuple[str, ...] = ("lwpr", "gp", "knn", "mlp")
    methods: tuple[str, ...] = MODEL_METHODS
    noise: float = 0.0
    gp_max_rows: int = 300
    gp_mapping_max_n: int = 400
    shrinkage: float | str = "cv"
    gp_restarts: int = 0
    truth: bool = True
    timings: bool = False


SCALES = {
    "paper": Config(
        n_runs=2,
        n_train=(25, 50, 100, 200, 400, 1000, 2000),
        n_source=1000,
        n_test=1000,
        n_truth=3000,
        gp_max_rows=300,
        gp_mapping_max_n=400,
    ),
    "quick": Config(
        n_runs=1,
        n_train=(25, 100),
        n_source=400,
        n_test=400,
        n_truth=800,
        gp_max_rows=100,
        gp_mapping_max_n=100,
    ),
    "tiny": Config(
        n_runs=1,
        arms=("2link",),
        n_train=(30,),
        n_source=150,
        n_test=100,
        n_truth=200,
        learners=("knn", "gp"),
        mappings=("pa", "lpa", "lpa_shrunk", "lpa_joint", "lpa_std", "gmr", "knn"),
        gp_max_rows=60,
    ),
}
"""``paper`` is the full scale of ``bench/bench_baselines.py`` (the paper ran no such study)."""


def arm_pair(name: str):
    """Return ``(source, target, lpa_options)`` for an arm pair of :data:`ARMS`."""
    from ... import robots

    if name == "2link":
        return (
            robots.planar_2link(0.3, 0.25),
            robots.planar_2link(0.6, 0.2),
            {
                "latent_dim": 3,
                "n_min": 7,
            },
        )
    if name == "3dof":
        return robots.arm_3dof(0.3, 0.25), robots.arm_3dof(0.6, 0.2), {"n_min": 10}
    if name == "6dof":
        source, target = _puma_pair()
        return source, target, {"n_min": 12}
    raise ValueError(f"arm must be one of {ARMS}; got {name!r}.")


def _half_range(limits: np.ndarray) -> np.ndarray:
    """The middle half of every joint range."""
    mid, quarter = limits.mean(axis=1), (limits[:, 1] - limits[:, 0]) / 4
    return np.column_stack([mid - quarter, mid + quarter])


def _puma_pair():
    """Puma 560 and a variant (other link lengths and offsets), middle half of the ranges.

    A tool offset off the last axis makes all six joints move the position.
    """
    from ...robots import KinematicChain, puma560

    tool = [0.05, 0.0, 0.10]
    source = puma560(tool=tool)
    limits = _half_range(source.limits)
    source = puma560(tool=tool)
    source = KinematicChain(source.dh, limits=limits, tool=tool)
    dh = source.dh.copy()
    dh[0, 2] = 0.60  # shoulder height d1
    dh[1, 0] = 0.50  # upper arm a2
    dh[2, 0] = 0.05  # elbow offset a3
    dh[2, 2] = 0.10  # shoulder offset d3
    dh[3, 2] = 0.38  # forearm d4
    target = KinematicChain(dh, limits=limits, tool=[0.08, 0.0, 0.12])
    return source, target
