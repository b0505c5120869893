"""Sec. IV-A, experiment 1: two 2-link planar arms (Figs. 3, 4, 5).

Source links 0.3/0.25 m, target 0.6/0.2 m, joints in [0, pi/2] x [0, pi];
correspondences in joint space (same joint angles on both arms). For each
training size, PA and LPA (latent_dim 3, n_min 7, c_min 1 mm) are fitted on the
pairs, the source dataset is transferred, and LWPR learns the target's forward
kinematics from the transferred data plus the pairs' target rows. Baselines:
no transfer (LWPR on the pairs' target rows) and the ground-truth model (LWPR on
plenty of true target data; the paper reports 6.1 mm), with the paper's LWPR
setting and with a tuned one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..datasets import paired_samples
from ..robots import planar_2link
from ._common import (
    Claim,
    curve,
    first_reaching,
    joint_space_rows,
    mapping_for,
    mean_of,
    mm,
    plot_curves,
    pyplot,
    save_figure,
    sub_seeds,
)

NAME = "twolink"
RUN_COST = 7
"""CPU seconds of one run at paper scale, roughly (the runner starts the costliest first)."""
_HALF_PI = math.pi / 2


@dataclass(frozen=True)
class Config:
    """Settings of the 2-link experiment (defaults: the paper's)."""

    n_runs: int = 100
    sizes: tuple[int, ...] = (25, 50, 100, 200, 400, 800, 1600)
    source_links: tuple[float, float] = (0.3, 0.25)
    target_links: tuple[float, float] = (0.6, 0.2)
    limits: tuple[tuple[float, float], ...] = ((0.0, _HALF_PI), (0.0, math.pi))
    n_source: int = 10_000
    """Source points transferred (the mapping RMSE is measured on them)."""
    n_test: int = 10_000
    n_truth: int = 10_000
    """True target points of the ground-truth model."""
    latent_dim: int | None = 3
    n_min: int = 7
    c_min: float = 1e-3
    cluster_error: str = "rmse"
    methods: tuple[str, ...] = ("no_transfer", "pa", "lpa")
    train_on: str = "both"
    learner: str = "lwpr"
    learner_params: dict[str, Any] = field(default_factory=dict)
    """Overrides of the paper's LWPR setting (init_D=25, init_alpha=10, w_gen=0.2)."""
    tuned_params: dict[str, Any] | None = field(default_factory=lambda: {"init_D": 100.0})
    """A tuned learner setting for a second ground-truth model (None: skip it)."""
    map_size: int = 100
    """Training size of the error maps and transferred-point figures (Figs. 4, 5)."""


SCALES = {
    "paper": Config(),
    "quick": Config(n_runs=5, n_source=3000, n_test=3000, n_truth=10_000),
    "tiny": Config(
        n_runs=2,
        sizes=(25, 100),
        n_source=300,
        n_test=300,
        n_truth=400,
        learner="knn",
        tuned_params={"n_neighbors": 3},
        map_size=50,
    ),
}


def _arms(config: Config):
    return (
        planar_2link(*config.source_links, limits=config.limits),
        planar_2link(*config.target_links, limits=config.limits),
    )


def run(config: Config, seed: int) -> list[dict]:
    """One run: every method at every training size, plus the ground-truth models.

    Parameters
    ----------
    config : Config
    seed : int
        Seed of the run; all randomness derives from it.

    Returns
    -------
    list of dict
        One row per method and size (ground-truth rows have ``n_train = n_truth``).
    """
    source, target = _arms(config)
    return joint_space_rows(source, target, config, seed, tuned_params=config.tuned_params)


def _full_covariances(gmm) -> np.ndarray:
    """Covariances of every component as full matrices, whatever the covariance type."""
    cov = np.asarray(gmm.covariances_)
    k, d = gmm.means_.shape
    kind = getattr(gmm, "covariance_type", "full")
    if kind == "full":
        return cov
    if kind == "tied":
        return np.repeat(cov[None], k, axis=0)
    if kind == "diag":
        return np.stack([np.diag(c) for c in cov])
    return np.stack([np.eye(d) * c for c in cov])  # spherical


def _cluster_ellipses(lpa, Zs_pairs: np.ndarray, Zt_pairs: np.ndarray, n_joints: int):
    """1-sigma ellipses (means, 2x2 covariances) of the LPA components in both workspaces.

    Source side: the GMM components, brought back from the latent space through
    the PCA (``mean + mu C``, ``C^T Sigma C``), end-effector block. Target side:
    the components are transferred by correspondence (Sec. III-A), so each is the
    mean and covariance of the target rows of its cluster.
    """
    gmm = lpa.gmm_
    means, covs = np.asarray(gmm.means_), _full_covariances(gmm)
    pca = getattr(lpa, "pca_", None)
    if pca is not None:
        comp = np.asarray(pca.components_)
        means = pca.inverse_transform(means)
        covs = np.einsum("ld,kle,ef->kdf", comp, covs, comp)
    src_means = means[:, n_joints:]
    src_covs = covs[:, n_joints:, n_joints:]
    labels = getattr(lpa, "labels_", None)
    if labels is None:
        latent = Zs_pairs if pca is None else pca.transform(Zs_pairs)
        labels = gmm.predict(latent)
    tgt_means, tgt_covs = [], []
    for k in range(means.shape[0]):
        pts = Zt_pairs[np.asarray(labels) == k, n_joints:]
        if len(pts) < 2:
            tgt_means.append(np.full(pts.shape[1] if pts.ndim == 2 else 2, np.nan))
            tgt_covs.append(np.full((2, 2), np.nan))
            continue
        tgt_means.append(pts.mean(axis=0))
        tgt_covs.append(np.cov(pts.T))
    return src_means, src_covs, np.array(tgt_means), np.array(tgt_covs)


def artefacts(config: Config, seed: int) -> dict[str, np.ndarray]:
    """Arrays of Figs. 4 and 5: per-point errors and transferred points of PA and LPA.

    Uses ``config.map_size`` training pairs and the run's source dataset.
    """
    source, target = _arms(config)
    seeds = sub_seeds(seed, 3)
    Z_source, Z_true = paired_samples(source, target, config.n_source, random_state=seeds[0])
    Zs_pairs, Zt_pairs = paired_samples(source, target, config.map_size, random_state=seeds[1])
    n_joints = source.n_joints
    out: dict[str, np.ndarray] = {
        "x_source": Z_source[:, n_joints:],
        "x_target": Z_true[:, n_joints:],
        "pairs_source": Zs_pairs[:, n_joints:],
        "pairs_target": Zt_pairs[:, n_joints:],
        "map_size": np.array(config.map_size),
    }
    for method in ("pa", "lpa"):
        est = mapping_for(method, config, seeds[2]).fit(Zs_pairs, Zt_pairs)
        Z_pred = est.predict(Z_source)
        out[f"x_{method}"] = Z_pred[:, n_joints:]
        out[f"err_{method}"] = np.linalg.norm(Z_pred[:, n_joints:] - Z_true[:, n_joints:], axis=1)
        if method == "lpa":
            sm, sc, tm, tc = _cluster_ellipses(est, Zs_pairs, Zt_pairs, n_joints)
            out.update(
                ellipse_source_means=sm,
                ellipse_source_covs=sc,
                ellipse_target_means=tm,
                ellipse_target_covs=tc,
            )
    return out


_STYLES = {
    "no_transfer": {"color": "tab:gray"},
    "pa": {"color": "k"},
    "lpa": {"color": "m"},
}
_LABELS = {
    "no_transfer": "no transfer",
    "pa": "PA",
    "lpa": "LPA",
    "ground_truth": "ground truth",
    "ground_truth_tuned": "ground truth (tuned LWPR)",
}


def _ellipse(ax, mean, cov, **kw) -> None:
    from matplotlib.patches import Ellipse

    if not np.all(np.isfinite(cov)):
        return
    vals, vecs = np.linalg.eigh(cov)
    vals = np.maximum(vals, 0.0)
    angle = math.degrees(math.atan2(vecs[1, 1], vecs[0, 1]))
    ax.add_patch(
        Ellipse(
            mean,
            2 * math.sqrt(vals[1]),
            2 * math.sqrt(vals[0]),
            angle=angle,
            fill=False,
            **kw,
        )
    )


def figures(rows: list[dict], arts: dict[str, np.ndarray] | None, out_dir: Path) -> list[Path]:
    """Figs. 3 (error curves), 4 (error maps with ellipses) and 5 (transferred points)."""
    plt = pyplot()
    paths = []
    fig, (ax_map, ax_model) = plt.subplots(1, 2, figsize=(11, 4))
    plot_curves(ax_map, rows, ["pa", "lpa"], "mapping_rmse", _STYLES, _LABELS.get)
    ax_map.set(
        xscale="log",
        yscale="log",
        xlabel="training pairs N",
        ylabel="mapping RMSE",
        title="(a) mapping error on the transferred points",
    )
    plot_curves(ax_model, rows, ["no_transfer", "pa", "lpa"], "model_rmse", _STYLES, _LABELS.get)
    for method, style in (("ground_truth", "--"), ("ground_truth_tuned", ":")):
        value = mean_of(rows, "model_rmse", method=method)
        if not math.isnan(value):
            ax_model.axhline(value, ls=style, color="tab:green", label=_LABELS[method])
    ax_model.set(
        xscale="log",
        yscale="log",
        xlabel="training pairs N",
        ylabel="model RMSE (m)",
        title="(b) target model error on test samples",
    )
    for ax in (ax_map, ax_model):
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3, which="both")
    paths.append(save_figure(fig, out_dir, "fig3_errors"))
    if arts:
        paths += _maps(plt, arts, out_dir)
    return paths


def _maps(plt, arts, out_dir: Path) -> list[Path]:
    n = int(arts["map_size"])
    fig, axes = plt.subplots(2, 2, figsize=(12, 9))
    for row, method in enumerate(("pa", "lpa")):
        err = np.minimum(arts[f"err_{method}"], 0.01)
        for col, (side, pts) in enumerate((("source", "x_source"), ("target", "x_target"))):
            ax = axes[row, col]
            sc = ax.scatter(*arts[pts].T, c=err, s=3, cmap="jet", vmin=0.0, vmax=0.01)
            if method == "lpa":
                for mean, cov in zip(
                    arts[f"ellipse_{side}_means"], arts[f"ellipse_{side}_covs"], strict=True
                ):
                    _ellipse(ax, mean, cov, color="k", lw=0.8)
            ax.set(
                aspect="equal",
                xlabel="x (m)",
                ylabel="y (m)",
                title=f"{_LABELS[method]}, {side} workspace, N = {n}",
            )
            fig.colorbar(sc, ax=ax, label="error (m), capped at 1 cm")
    paths = [save_figure(fig, out_dir, "fig4_error_maps")]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.5))
    for ax, method in zip(axes, ("lpa", "pa"), strict=True):
        ax.scatter(*arts["x_target"].T, s=2, color="0.75", label="ground truth")
        ax.scatter(*arts[f"x_{method}"].T, s=2, color=_STYLES[method]["color"], label="transferred")
        ax.scatter(*arts["pairs_target"].T, s=8, color="r", label="training pairs")
        ax.set(aspect="equal", xlabel="x (m)", ylabel="y (m)", title=f"{_LABELS[method]}, N = {n}")
        ax.legend(fontsize=8, markerscale=3)
    paths.append(save_figure(fig, out_dir, "fig5_transferred_points"))
    return paths


def claims(rows: list[dict], arts: dict[str, np.ndarray] | None = None) -> list[Claim]:
    """The claims of Sec. IV-A, experiment 1, measured on the rows."""
    out = []
    gt = mean_of(rows, "model_rmse", method="ground_truth")
    gt_tuned = mean_of(rows, "model_rmse", method="ground_truth_tuned")
    n_truth = mean_of(rows, "n_train", method="ground_truth")
    out.append(
        Claim(
            "LWPR ground-truth model on 10 000 target points: RMSE 0.0061 m",
            f"{mm(gt)} on {n_truth:.0f} points (tuned LWPR: {mm(gt_tuned)})",
            None if math.isnan(gt) else bool(abs(gt - 0.0061) <= 0.25 * 0.0061),
        )
    )
    level = 1.1 * gt
    xs_l, lpa_model, _ = curve(rows, "lpa", "model_rmse")
    xs_n, nt_model, _ = curve(rows, "no_transfer", "model_rmse")
    n_lpa = first_reaching(xs_l, lpa_model, level)
    n_nt = first_reaching(xs_n, nt_model, level)
    largest = xs_n.max() if len(xs_n) else math.nan
    out.append(
        Claim(
            "LPA reaches the ground-truth model at about 200 points",
            f"LPA within 10 % of ground truth ({mm(level)}) from N = {n_lpa:.0f}"
            if not math.isnan(n_lpa)
            else f"LPA never within 10 % of ground truth ({mm(level)}); "
            f"best {mm(float(lpa_model.min()) if len(lpa_model) else math.nan)}",
            None if math.isnan(gt) else bool(not math.isnan(n_lpa) and n_lpa <= 400),
        )
    )
    out.append(
        Claim(
            "without transfer, not until well over 1000 points",
            f"no transfer within 10 % of ground truth from N = {n_nt:.0f}"
            if not math.isnan(n_nt)
            else f"no transfer never within 10 % of ground truth up to N = {largest:.0f} "
            f"(at N = {largest:.0f}: {mm(float(nt_model[-1]) if len(nt_model) else math.nan)})",
            None if math.isnan(gt) else bool(math.isnan(n_nt) or n_nt > 1000),
        )
    )
    xs_p, pa_map, _ = curve(rows, "pa", "mapping_rmse")
    _, lpa_map, _ = curve(rows, "lpa", "mapping_rmse")
    if len(xs_p) and len(lpa_map) == len(pa_map):
        better = int(np.sum(lpa_map < pa_map))
        out.append(
            Claim(
                "LPA offers a more accurate transfer of data than PA",
                f"LPA mapping RMSE below PA's at {better} of {len(xs_p)} sizes "
                f"(N = {xs_p[-1]:.0f}: LPA {lpa_map[-1]:.4g}, PA {pa_map[-1]:.4g})",
                bool(better == len(xs_p)),
            )
        )
    _, pa_model, _ = curve(rows, "pa", "model_rmse")
    if len(pa_model) and len(lpa_model):
        out.append(
            Claim(
                "PA converges to a much poorer model",
                f"at N = {xs_l[-1]:.0f}: PA {mm(pa_model[-1])}, LPA {mm(lpa_model[-1])}, "
                f"ground truth {mm(gt)}",
                bool(pa_model[-1] > 2 * lpa_model[-1]),
            )
        )
    if len(pa_map) and len(lpa_map):
        # "converges slightly faster" (Fig. 3a): the size from which the mapping error
        # stays within 10 % of the method's own final value.
        n_pa_conv = first_reaching(xs_p, pa_map, 1.1 * pa_map[-1])
        n_lpa_conv = first_reaching(xs_p, lpa_map, 1.1 * lpa_map[-1])
        out.append(
            Claim(
                "the linear method converges slightly faster",
                f"mapping error within 10 % of its final value from N = {n_pa_conv:.0f} (PA) "
                f"and N = {n_lpa_conv:.0f} (LPA)",
                bool(n_pa_conv <= n_lpa_conv),
            )
        )
    return out
