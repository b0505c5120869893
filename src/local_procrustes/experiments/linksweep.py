"""Sec. IV-A, experiment 2: the target's links swept over a grid (Fig. 6).

The source arm is fixed (0.3/0.25 m); each target link takes every value of a
grid (the paper: 0.1 to 1.5 m in 0.1 m steps, 225 arms). With N = 100 pairs in
joint space, PA and LPA map the source data to each target arm and LWPR learns
its forward kinematics (with no transfer as the reference). The paper's claim:
both errors vanish where the link ratios agree, L1s/L2s = L1t/L2t, where the
target's manifold is a scaled copy of the source's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..robots import planar_2link
from ._common import (
    Claim,
    joint_rows,
    learner_for,
    method_result,
    mm,
    pyplot,
    result_row,
    save_figure,
    sub_seeds,
    to_float,
)

NAME = "linksweep"
RUN_COST = 180
"""CPU seconds of one run at paper scale, roughly (the runner starts the costliest first)."""
_HALF_PI = math.pi / 2
_PAPER_GRID = tuple(round(0.1 * i, 1) for i in range(1, 16))


@dataclass(frozen=True)
class Config:
    """Settings of the link sweep (defaults: the paper's)."""

    n_runs: int = 1
    links: tuple[float, ...] = _PAPER_GRID
    """Values of each target link (m); every (L1, L2) combination is an arm."""
    source_links: tuple[float, float] = (0.3, 0.25)
    limits: tuple[tuple[float, float], ...] = ((0.0, _HALF_PI), (0.0, math.pi))
    n_train: int = 100
    n_source: int = 10_000
    n_test: int = 10_000
    latent_dim: int | None = 3
    n_min: int = 7
    c_min: float = 1e-3
    cluster_error: str = "rmse"
    methods: tuple[str, ...] = ("no_transfer", "pa", "lpa")
    train_on: str = "both"
    learner: str = "lwpr"
    learner_params: dict[str, Any] = field(default_factory=dict)


# Quick grid: 6 values (36 arms) holding two arms on the equal-ratio line (0.6/0.5, 1.2/1.0).
_QUICK_GRID = (0.2, 0.5, 0.6, 1.0, 1.2, 1.5)
SCALES = {
    "paper": Config(),
    "quick": Config(n_runs=1, links=_QUICK_GRID, n_source=1500, n_test=1500),
    "tiny": Config(
        n_runs=1, links=(0.3, 0.5, 0.6), n_train=60, n_source=300, n_test=300, learner="knn"
    ),
}


def run(config: Config, seed: int) -> list[dict]:
    """One run: every target arm of the grid, every method, N = ``config.n_train``.

    Correspondences are in joint space, so the joint samples are shared by all
    target arms of the run.
    """
    source = planar_2link(*config.source_links, limits=config.limits)
    seeds = sub_seeds(seed, 5)
    q_source = source.sample(config.n_source, random_state=seeds[0])
    q_pairs = source.sample(config.n_train, random_state=seeds[1])
    q_test = source.sample(config.n_test, random_state=seeds[2])
    learner = learner_for(config.learner, config.learner_params, seeds[3])
    Z_source = joint_rows(source, q_source)
    Zs_pairs = joint_rows(source, q_pairs)
    ratio_source = config.source_links[0] / config.source_links[1]
    rows = []
    for l1 in config.links:
        for l2 in config.links:
            target = planar_2link(l1, l2, limits=config.limits)
            Z_true = joint_rows(target, q_source)
            Zt_pairs = joint_rows(target, q_pairs)
            x_test = target.fk(q_test)
            extra = {
                "target_l1": l1,
                "target_l2": l2,
                "d_l1": round(l1 - config.source_links[0], 10),
                "d_l2": round(l2 - config.source_links[1], 10),
                "log_ratio": math.log((l1 / l2) / ratio_source),
            }
            for method in config.methods:
                result = method_result(
                    method,
                    config,
                    seeds[4],
                    Z_source,
                    Zs_pairs,
                    Zt_pairs,
                    q_test,
                    x_test,
                    n_joints=source.n_joints,
                    learner=learner,
                    Z_target_true=Z_true,
                )
                rows.append(result_row(result, **extra))
    return rows


def _grid(rows: list[dict], method: str, column: str):
    """Mean of `column` over runs on the (d_l1, d_l2) grid."""
    cells: dict[tuple[float, float], list[float]] = {}
    for row in rows:
        if row["method"] == method:
            key = (to_float(row["d_l1"]), to_float(row["d_l2"]))
            cells.setdefault(key, []).append(to_float(row[column]))
    d1 = np.array(sorted({k[0] for k in cells}))
    d2 = np.array(sorted({k[1] for k in cells}))
    grid = np.full((len(d2), len(d1)), np.nan)
    for (a, b), values in cells.items():
        grid[np.searchsorted(d2, b), np.searchsorted(d1, a)] = np.nanmean(values)
    return d1, d2, grid


def _source_links(rows: list[dict]) -> tuple[float, float]:
    row = rows[0]
    return (
        to_float(row["target_l1"]) - to_float(row["d_l1"]),
        to_float(row["target_l2"]) - to_float(row["d_l2"]),
    )


def figures(rows: list[dict], arts: dict | None, out_dir: Path) -> list[Path]:
    """Fig. 6: mapping and model errors of PA and LPA over the link differences."""
    from matplotlib.colors import LogNorm

    plt = pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(11, 9))
    panels = [
        ("mapping_rmse_x", "mapping RMSE, end effector (m)"),
        ("model_rmse", "model RMSE (m)"),
    ]
    s1, s2 = _source_links(rows)
    for r, (column, label) in enumerate(panels):
        grids = [_grid(rows, m, column) for m in ("pa", "lpa")]
        values = np.concatenate([g[2].ravel() for g in grids])
        values = values[np.isfinite(values) & (values > 0)]
        vmin = max(values.min(), 1e-6) if len(values) else 1e-6
        vmax = values.max() if len(values) else 1.0
        for c, (method, (d1, d2, grid)) in enumerate(zip(("PA", "LPA"), grids, strict=True)):
            ax = axes[r, c]
            mesh = ax.pcolormesh(
                d1,
                d2,
                np.maximum(grid, vmin),
                shading="nearest",
                norm=LogNorm(vmin=vmin, vmax=max(vmax, vmin * 10)),
                cmap="viridis",
            )
            # The equal-ratio line L1t / L2t = L1s / L2s in difference coordinates.
            lt2 = np.linspace(d2.min() + s2, d2.max() + s2, 50)
            ax.plot(lt2 * s1 / s2 - s1, lt2 - s2, "w--", lw=1, label="equal L1/L2")
            ax.set(
                xlim=(d1.min() - 0.05, d1.max() + 0.05),
                ylim=(d2.min() - 0.05, d2.max() + 0.05),
                xlabel="L1 target - L1 source (m)",
                ylabel="L2 target - L2 source (m)",
                title=f"{method}: {label}",
            )
            ax.legend(fontsize=7, loc="upper left")
            fig.colorbar(mesh, ax=ax)
    return [save_figure(fig, out_dir, "fig6_link_sweep")]


def _n_arms(rows: list[dict]) -> int:
    return len({(r["target_l1"], r["target_l2"]) for r in rows})


def claims(rows: list[dict], arts: dict | None = None) -> list[Claim]:
    """The claims of Sec. IV-A, experiment 2, measured on the rows."""
    out = []
    on_line = [r for r in rows if abs(to_float(r["log_ratio"])) < 1e-9]
    off_line = [r for r in rows if abs(to_float(r["log_ratio"])) >= 1e-9]

    def med(rs, method, column):
        values = [to_float(r[column]) for r in rs if r["method"] == method]
        return float(np.median(values)) if values else math.nan

    if not on_line:
        out.append(Claim("both errors vanish where L1/L2 of the arms agree", "no arm on it", None))
    else:
        on_map = max(med(on_line, m, "mapping_rmse_x") for m in ("pa", "lpa"))
        off_map = med(off_line, "pa", "mapping_rmse_x")
        out.append(
            Claim(
                "mapping error of PA and LPA vanishes where L1/L2 of the arms agree",
                f"largest on the line {on_map:.2g} m ({_n_arms(on_line)} arm(s)); "
                f"PA's median off it {mm(off_map)}",
                bool(on_map < 1e-6),
            )
        )
        on_model = max(med(on_line, m, "model_rmse") for m in ("pa", "lpa"))
        off_model = max(med(off_line, m, "model_rmse") for m in ("pa", "lpa"))
        out.append(
            Claim(
                "model error vanishes there too (relative to the other arms)",
                f"largest median on the line {mm(on_model)}, off it {mm(off_model)}",
                bool(on_model < 0.5 * off_model),
            )
        )
    if off_line:
        pa = np.array([to_float(r["mapping_rmse_x"]) for r in off_line if r["method"] == "pa"])
        lpa = np.array([to_float(r["mapping_rmse_x"]) for r in off_line if r["method"] == "lpa"])
        ratio = np.array([abs(to_float(r["log_ratio"])) for r in off_line if r["method"] == "pa"])
        from scipy.stats import spearmanr

        rho = float(spearmanr(ratio, pa).statistic) if len(pa) > 2 else math.nan
        out.append(
            Claim(
                "PA's error grows as the ratios part, LPA's stays relatively low",
                f"Spearman(|log ratio difference|, PA error) = {rho:.2f}; median mapping error "
                f"PA {mm(float(np.median(pa)))}, LPA {mm(float(np.median(lpa)))}; "
                f"LPA below PA on {np.mean(lpa < pa):.0%} of the arms",
                bool(rho > 0.3 and np.median(lpa) < 0.5 * np.median(pa)),
            )
        )
        lpa_model = np.array([to_float(r["model_rmse"]) for r in off_line if r["method"] == "lpa"])
        nt_model = np.array(
            [to_float(r["model_rmse"]) for r in off_line if r["method"] == "no_transfer"]
        )
        if len(nt_model) == len(lpa_model) and len(lpa_model):
            out.append(
                Claim(
                    "LPA still improves the target model when the arms differ a lot; "
                    "most model errors under 1 cm",
                    f"LPA model better than no transfer on {np.mean(lpa_model < nt_model):.0%} "
                    f"of the arms; under 1 cm on {np.mean(lpa_model < 0.01):.0%}",
                    bool(np.mean(lpa_model < nt_model) > 0.5 and np.mean(lpa_model < 0.01) > 0.5),
                )
            )
    return out
