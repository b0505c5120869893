"""Sec. IV-C: a trajectory tracked by the source arm, transferred to the target (Figs. 9, 10).

Two 3-DoF arms, source links 0.4/0.4 m, target 0.3/0.6 m, theta1 in
[-pi/2, pi/2], theta2 in [0, pi/2], theta3 in [-pi/2, 0]. Training pairs come
from inverse kinematics in the workspace both arms reach (correspondence = same
end-effector position), every point solved on its own (``workspace_pairs``
method ``'ik'``), so that the pairs spread over the common workspace; within
these limits each arm has one IK solution per position, so the pairs are
consistent. Pairs gathered along random joint-space paths (``pair_method =
'paths'``) clump on a few dozen segments: a cluster of LPA then holds one or two
segments, its mixture component is degenerate across them and its local map
extrapolates between them (see ``pair_method``). PA and LPA learn a global
mapping from the pairs; the source then tracks a path (its joint trajectory
from IK), the rows ``[theta, x]`` of the tracked path are transferred, and the
target executes the transferred joints: its actual end-effector path (its
forward kinematics of the transferred joints) is compared with the desired one
(RMSE, max error).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..datasets import workspace_pairs, workspace_samples
from ..robots import arm_3dof
from ._common import Claim, joint_rows, mapping_for, mean_of, mm, pyplot, save_figure, sub_seeds

NAME = "trajectory"
RUN_COST = 3
"""CPU seconds of one run at paper scale, roughly (the runner starts the costliest first)."""
_HALF_PI = math.pi / 2


@dataclass(frozen=True)
class Config:
    """Settings of the trajectory-transfer experiment."""

    n_runs: int = 10
    n_train: int = 2000
    """Corresponding pairs from IK in the common workspace (the paper does not say how many)."""
    pair_method: str = "ik"
    """How the training pairs are gathered (`workspace_pairs` ``method``): ``'ik'``, points
    drawn independently and solved by IK (the paper's "numerical IK in the common
    workspace"); ``'paths'``, 20 consecutive points along each of ``n_train / 20`` random
    joint-space segments. With ``'paths'`` the path lies 5-10x farther from its nearest
    training pair than pairs lie from each other, 99-100 % of its points fall below the 1 %
    log-likelihood quantile of the training pairs, and LPA's path RMSE is erratic (4.4 to
    28.5 mm over 10 seeds at 1000 pairs, mean 9.2 mm against PA's 7.5); see BENCHMARKS.md."""
    source_links: tuple[float, float] = (0.4, 0.4)
    target_links: tuple[float, float] = (0.3, 0.6)
    limits: tuple[tuple[float, float], ...] = (
        (-_HALF_PI, _HALF_PI),
        (0.0, _HALF_PI),
        (-_HALF_PI, 0.0),
    )
    n_path: int = 200
    shape: str = "circle"
    latent_dim: int | None = None
    n_min: int = 10
    c_min: float = 1e-3
    cluster_error: str = "rmse"
    methods: tuple[str, ...] = ("pa", "lpa")
    n_test_pairs: int = 500
    """Held-out pairs of the common workspace (always drawn independently, method ``'ik'``):
    the mapping's error off the path."""
    n_cloud: int = 3000
    """Workspace points drawn behind the 3-D plots."""


SUMMARY_COLUMNS = (
    "joint_rmse",
    "trajectory_rmse",
    "trajectory_max_error",
    "test_rmse",
    "test_median_error",
    "n_clusters",
    "path_low_support",
)
"""Columns of the report's results table."""

SCALES = {
    "paper": Config(),
    "quick": Config(n_runs=3, n_train=1000),
    "tiny": Config(n_runs=1, n_train=150, n_path=40, n_test_pairs=50, n_cloud=200),
}


def _arms(config: Config):
    # The target executes transferred joints, which may leave its ranges a little:
    # like a real arm, it stops at its joint limits (clip) rather than fail.
    return (
        arm_3dof(*config.source_links, limits=config.limits),
        arm_3dof(*config.target_links, limits=config.limits, out_of_limits="clip"),
    )


def _transfer(config: Config, seed: int):
    """Fit the mappings, track the path with the source, transfer it; all arrays of a run."""
    source, target = _arms(config)
    seeds = sub_seeds(seed, 4)
    pairs = workspace_pairs(
        source, target, config.n_train, random_state=seeds[0], method=config.pair_method
    )
    test = workspace_pairs(source, target, config.n_test_pairs, random_state=seeds[3], method="ik")
    path = workspace_samples(
        source, target, n_points=config.n_path, shape=config.shape, random_state=seeds[1]
    )
    x_desired = np.asarray(path.x_path, dtype=float)
    q_source = np.asarray(path.q_source, dtype=float)
    Z_path = joint_rows(source, q_source)
    out = {
        "x_desired": x_desired,
        "x_source": Z_path[:, source.n_joints :],
        "q_target": np.asarray(path.q_target, dtype=float),
        "success_target": np.asarray(path.success_target, dtype=bool),
        "n_candidates": int(pairs.n_candidates),
        "n_unreachable": int(pairs.n_unreachable),
        "n_pairs": int(np.shape(pairs.Z_source)[0]),
    }
    for method in config.methods:
        est = mapping_for(method, config, seeds[2]).fit(pairs.Z_source, pairs.Z_target)
        Z_pred = est.predict(Z_path)
        q_pred = Z_pred[:, : target.n_joints]
        out[f"q_{method}"] = q_pred
        out[f"x_{method}"] = target.fk(q_pred)
        out[f"x_pred_{method}"] = Z_pred[:, target.n_joints :]
        out[f"n_clusters_{method}"] = int(getattr(est, "n_clusters_", 1))
        if hasattr(est, "score_samples"):
            # Support of the path: share of its points less likely under the mixture
            # than 99 % of the training pairs (off the data the local maps extrapolate).
            floor = np.quantile(est.score_samples(pairs.Z_source), 0.01)
            out[f"low_support_{method}"] = float(np.mean(est.score_samples(Z_path) < floor))
        # Off the path: the target's FK of the joints transferred from held-out pairs.
        q_test = est.predict(test.Z_source)[:, : target.n_joints]
        out[f"test_err_{method}"] = np.linalg.norm(
            target.fk(q_test) - test.Z_target[:, target.n_joints :], axis=1
        )
    return out


def run(config: Config, seed: int) -> list[dict]:
    """One run: the path error of the target executing PA's and LPA's transferred joints."""
    arrays = _transfer(config, seed)
    x_desired = arrays["x_desired"]
    rows = []
    for method in config.methods:
        err = np.linalg.norm(arrays[f"x_{method}"] - x_desired, axis=1)
        # The mapping against the target's own IK of the path (where IK succeeded): joints,
        # and the whole row [theta, x]. Its x columns match the source's by construction
        # (pairs share the end-effector position), so only the joints carry information.
        ok = arrays["success_target"]
        q_err = arrays[f"q_{method}"][ok] - arrays["q_target"][ok]
        x_err = arrays[f"x_pred_{method}"][ok] - x_desired[ok]
        rows.append(
            {
                "method": method,
                "n_train": arrays["n_pairs"],
                "mapping_rmse": float(np.sqrt(np.mean(np.sum(q_err**2, 1) + np.sum(x_err**2, 1)))),
                "mapping_rmse_x": float(np.sqrt(np.mean(np.sum(x_err**2, axis=1)))),
                "joint_rmse": float(np.sqrt(np.mean(np.sum(q_err**2, axis=1)))),
                "trajectory_rmse": float(np.sqrt(np.mean(err**2))),
                "trajectory_max_error": float(err.max()),
                "trajectory_success_rate": float(np.mean(err < 0.01)),
                "test_rmse": float(np.sqrt(np.mean(arrays[f"test_err_{method}"] ** 2))),
                "test_median_error": float(np.median(arrays[f"test_err_{method}"])),
                "n_clusters": arrays[f"n_clusters_{method}"],
                "n_candidates": arrays["n_candidates"],
                "n_unreachable": arrays["n_unreachable"],
                "path_source_rmse": float(
                    np.sqrt(np.mean(np.sum((arrays["x_source"] - x_desired) ** 2, axis=1)))
                ),
            }
        )
        if f"low_support_{method}" in arrays:  # estimators with a density (LPA); else empty
            rows[-1]["path_low_support"] = arrays[f"low_support_{method}"]
    return rows


def artefacts(config: Config, seed: int) -> dict[str, np.ndarray]:
    """The paths of one run and workspace clouds of both arms, for Figs. 9 and 10."""
    arrays = _transfer(config, seed)
    source, target = _arms(config)
    cloud_seeds = sub_seeds(seed + 1, 2)
    out = {k: np.asarray(v) for k, v in arrays.items()}
    out["cloud_source"] = source.fk(source.sample(config.n_cloud, random_state=cloud_seeds[0]))
    out["cloud_target"] = target.fk(target.sample(config.n_cloud, random_state=cloud_seeds[1]))
    return out


def figures(rows: list[dict], arts: dict | None, out_dir: Path) -> list[Path]:
    """Figs. 9, 10 (3-D paths in the source's and target's workspaces) and the error along it."""
    plt = pyplot()
    if not arts:
        return []
    paths = []
    for name, cloud, lines in (
        ("fig9_source_trajectory", "cloud_source", [("x_source", "b", "source, tracked")]),
        (
            "fig10_target_trajectory",
            "cloud_target",
            [
                ("x_desired", "b", "desired"),
                ("x_pa", "k", "target with PA joints"),
                ("x_lpa", "m", "target with LPA joints"),
            ],
        ),
    ):
        fig = plt.figure(figsize=(13, 6))
        low, high = arts["x_desired"].min(axis=0), arts["x_desired"].max(axis=0)
        margin = 0.25 * float(np.max(high - low)) + 1e-3
        for i, zoom in enumerate((False, True)):
            ax = fig.add_subplot(1, 2, i + 1, projection="3d")
            if not zoom:
                ax.scatter(*arts[cloud].T, s=3, color="0.45", alpha=0.3, label="workspace")
            for key, color, label in lines:
                if key in arts:
                    ax.plot(*arts[key].T, color=color, lw=1.5, label=label)
            if zoom:
                ax.set(
                    xlim=(low[0] - margin, high[0] + margin),
                    ylim=(low[1] - margin, high[1] + margin),
                    zlim=(low[2] - margin, high[2] + margin),
                    title="close-up of the path",
                )
            ax.set(xlabel="x (m)", ylabel="y (m)", zlabel="z (m)")
            ax.legend(fontsize=8)
        paths.append(save_figure(fig, out_dir, name))
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for method, color in (("pa", "k"), ("lpa", "m")):
        if f"x_{method}" in arts:
            err = np.linalg.norm(arts[f"x_{method}"] - arts["x_desired"], axis=1)
            ax.plot(err, color=color, label=method.upper())
    ax.axhline(0.01, ls=":", color="0.5", label="1 cm")
    ax.set(yscale="log", xlabel="path point", ylabel="end-effector error (m)")
    ax.legend(fontsize=8)
    paths.append(save_figure(fig, out_dir, "fig10b_trajectory_error"))
    return paths


def claims(rows: list[dict], arts: dict | None = None) -> list[Claim]:
    """The claims of Sec. IV-C, measured on the rows."""
    lpa = mean_of(rows, "trajectory_rmse", method="lpa")
    pa = mean_of(rows, "trajectory_rmse", method="pa")
    lpa_max = mean_of(rows, "trajectory_max_error", method="lpa")
    pa_max = mean_of(rows, "trajectory_max_error", method="pa")
    low_support = mean_of(rows, "path_low_support", method="lpa")
    measured = (
        f"target path RMSE: LPA {mm(lpa)} (max {mm(lpa_max)}), PA {mm(pa)} (max {mm(pa_max)})"
    )
    if not math.isnan(low_support):
        measured += (
            f"; {100 * low_support:.0f} % of the path below the 1 % support quantile of the "
            "training pairs"
        )
    lpa_test = mean_of(rows, "test_rmse", method="lpa")
    pa_test = mean_of(rows, "test_rmse", method="pa")
    lpa_med = mean_of(rows, "test_median_error", method="lpa")
    pa_med = mean_of(rows, "test_median_error", method="pa")
    return [
        Claim(
            "LPA accurately transfers the trajectory to the target robot",
            measured,
            None if math.isnan(lpa) else bool(lpa < 0.01),
        ),
        Claim(
            "the linear method is not as accurate",
            f"PA's path RMSE is {pa / lpa:.1f}x LPA's" if lpa > 0 else measured,
            None if math.isnan(pa) else bool(pa > 2 * lpa),
        ),
        Claim(
            "LPA learns a global mapping between the robots (checked off the path)",
            f"held-out pairs of the common workspace, target FK error of the transferred "
            f"joints: RMSE LPA {mm(lpa_test)}, PA {mm(pa_test)}; median LPA {mm(lpa_med)}, "
            f"PA {mm(pa_med)}",
            None if math.isnan(lpa_test) else bool(lpa_test < pa_test),
        ),
    ]
