"""Sec. IV-B: forward kinematics of two 3-DoF arms (Figs. 7, 8).

Arms with a yaw joint and two pitch joints, links as in Sec. IV-A (source
0.3/0.25 m, target 0.6/0.2 m), yaw in [-pi/2, pi/2] and pitches in [0, pi/2];
correspondences in joint space. LPA clusters in the original 6-D space (no
latent space) with n_min 10. For each training size: the mapping's mean
end-effector error and success rate (share of transferred points within 1 cm),
and the LWPR target model's error and success rate, against no transfer and the
ground-truth model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..robots import arm_3dof
from ._common import Claim, curve, joint_space_rows, mean_of, mm, plot_curves, pyplot, save_figure
from .twolink import _LABELS, _STYLES

NAME = "threedof"
RUN_COST = 60
"""CPU seconds of one run at paper scale, roughly (the runner starts the costliest first)."""
_HALF_PI = math.pi / 2


@dataclass(frozen=True)
class Config:
    """Settings of the 3-DoF experiment (defaults: the paper's)."""

    n_runs: int = 10
    sizes: tuple[int, ...] = (500, 1000, 2000, 5000, 10_000)
    source_links: tuple[float, float] = (0.3, 0.25)
    target_links: tuple[float, float] = (0.6, 0.2)
    limits: tuple[tuple[float, float], ...] = (
        (-_HALF_PI, _HALF_PI),
        (0.0, _HALF_PI),
        (0.0, _HALF_PI),
    )
    n_source: int = 100_000
    """Source points transferred (the mapping errors are measured on them)."""
    n_test: int = 10_000
    n_truth: int = 100_000
    latent_dim: int | None = None
    n_min: int = 10
    c_min: float = 1e-3
    cluster_error: str = "rmse"
    methods: tuple[str, ...] = ("no_transfer", "pa", "lpa")
    train_on: str = "both"
    learner: str = "lwpr"
    learner_params: dict[str, Any] = field(default_factory=dict)


# A fit on the 100 000 transferred points plus N makes 20 LWPR passes by default, 4x the
# work of 5 for the same model: 5 passes give the 20-pass model RMSE to 0.1 % (PA and LPA,
# N = 1000 and 10 000, and the ground truth; BENCHMARKS.md). The budget leaves every fit of
# at most 30 000 rows (no transfer, the quick scale) all 20 passes.
_PAPER_LWPR_UPDATES = 600_000

SCALES = {
    "paper": Config(learner_params={"max_updates": _PAPER_LWPR_UPDATES}),
    "quick": Config(
        n_runs=2, sizes=(250, 500, 1000, 2000), n_source=2500, n_test=2000, n_truth=4000
    ),
    "tiny": Config(n_runs=1, sizes=(60, 120), n_source=300, n_test=300, n_truth=400, learner="knn"),
}


def run(config: Config, seed: int) -> list[dict]:
    """One run: every method at every training size, plus the ground-truth model."""
    source = arm_3dof(*config.source_links, limits=config.limits)
    target = arm_3dof(*config.target_links, limits=config.limits)
    return joint_space_rows(source, target, config, seed)


def figures(rows: list[dict], arts: dict | None, out_dir: Path) -> list[Path]:
    """Fig. 7 (mapping mean error, success rate) and Fig. 8 (model error, success rate)."""
    plt = pyplot()
    paths = []
    panels = {
        "fig7_mapping": (
            ["pa", "lpa"],
            [
                ("mapping_mean_error_x", "mapping mean error (m)", "log"),
                ("mapping_success_rate", "mapping success rate (< 1 cm)", "linear"),
            ],
        ),
        "fig8_model": (
            ["no_transfer", "pa", "lpa"],
            [
                ("model_rmse", "model RMSE (m)", "log"),
                ("success_rate", "model success rate (< 1 cm)", "linear"),
            ],
        ),
    }
    for name, (methods, cols) in panels.items():
        fig, axes = plt.subplots(1, 2, figsize=(11, 4))
        for ax, (column, label, yscale) in zip(axes, cols, strict=True):
            plot_curves(ax, rows, methods, column, _STYLES, _LABELS.get)
            if name == "fig8_model":
                value = mean_of(rows, column, method="ground_truth")
                if not math.isnan(value):
                    ax.axhline(value, ls="--", color="tab:green", label="ground truth")
            ax.set(xscale="log", yscale=yscale, xlabel="training pairs N", ylabel=label)
            ax.legend(fontsize=8)
            ax.grid(alpha=0.3, which="both")
        paths.append(save_figure(fig, out_dir, name))
    return paths


def claims(rows: list[dict], arts: dict | None = None) -> list[Claim]:
    """The claims of Sec. IV-B, measured on the rows."""
    out = []
    xs, lpa_err, _ = curve(rows, "lpa", "mapping_mean_error_x")
    _, pa_err, _ = curve(rows, "pa", "mapping_mean_error_x")
    if len(xs) < 2 or len(pa_err) != len(lpa_err):
        return [Claim("Sec. IV-B claims", "needs at least two training sizes", None)]
    out.append(
        Claim(
            "LPA's mapping error decreases significantly with more training data",
            f"LPA mean error {mm(lpa_err[0])} at N = {xs[0]:.0f} -> {mm(lpa_err[-1])} at "
            f"N = {xs[-1]:.0f} ({lpa_err[0] / lpa_err[-1]:.1f}x lower)",
            bool(lpa_err[-1] < 0.5 * lpa_err[0]),
        )
    )
    out.append(
        Claim(
            "PA converges to a suboptimal transformation and cannot improve with more data",
            f"PA mean error {mm(pa_err[0])} -> {mm(pa_err[-1])}; at N = {xs[-1]:.0f} "
            f"{pa_err[-1] / lpa_err[-1]:.1f}x LPA's",
            bool(pa_err[-1] > 0.8 * pa_err[0] and pa_err[-1] > 2 * lpa_err[-1]),
        )
    )
    _, lpa_sr, _ = curve(rows, "lpa", "mapping_success_rate")
    _, pa_sr, _ = curve(rows, "pa", "mapping_success_rate")
    out.append(
        Claim(
            "a high share of PA's transferred points is inaccurate (> 1 cm), unlike LPA's",
            f"mapping success rate at N = {xs[-1]:.0f}: PA {pa_sr[-1]:.0%}, LPA {lpa_sr[-1]:.0%}",
            bool(pa_sr[-1] < 0.5 and lpa_sr[-1] > pa_sr[-1]),
        )
    )
    _, lpa_model, _ = curve(rows, "lpa", "model_rmse")
    _, pa_model, _ = curve(rows, "pa", "model_rmse")
    _, nt_model, _ = curve(rows, "no_transfer", "model_rmse")
    if len(nt_model) == len(lpa_model) == len(pa_model):
        better = int(np.sum(lpa_model < nt_model))
        out.append(
            Claim(
                "transferring with LPA (slightly) improves learning of the target model",
                f"LPA model below no transfer at {better} of {len(xs)} sizes "
                f"(N = {xs[0]:.0f}: LPA {mm(lpa_model[0])}, no transfer {mm(nt_model[0])})",
                bool(better > len(xs) / 2),
            )
        )
        pa_worse = int(np.sum(pa_model >= nt_model))
        out.append(
            Claim(
                "PA fails to improve learning of the model",
                f"PA model no better than no transfer at {pa_worse} of {len(xs)} sizes "
                f"(N = {xs[-1]:.0f}: PA {mm(pa_model[-1])}, no transfer {mm(nt_model[-1])})",
                bool(pa_worse > len(xs) / 2),
            )
        )
    return out
