"""Beyond the paper: transfer between arms with different numbers of joints (issue 7).

The paper's own limitation (Sec. V) is that both robots need the same number
of DoF. Here the mappings act through a shared latent space (``shared_dim``:
one PCA per side, J = the narrower width unless set) and three pairs are run:

* ``toy``: the paper's 3-DoF arm (0.3/0.25 m, Sec. IV-B limits) -> a planar
  2-link arm (0.6/0.2 m, Sec. IV-A limits). Rows are 6 wide on the source,
  4 on the target, and the end effectors live in different spaces (3-D and
  2-D): a source point corresponds to the 2-link point at the same place in
  the arm's vertical plane, ``(r, z) = (sqrt(x² + y²), z)`` (the target
  imitates the reach and height of the source, whatever its azimuth).
  The 2-link arm's IK is closed-form (unique within its elbow range);
  positions it cannot reach are counted and dropped.
* ``ur10_ur5``: UR10 -> UR5, same joints, different links (9 -> 9 columns).
* ``panda_ur5``: Franka Panda -> UR5, 7 -> 6 joints (10 -> 9 columns).

For the real arms correspondences are by end-effector position in the
workspace both reach (:func:`local_procrustes.datasets.workspace_pairs`), and
every arm works in a task domain: each joint within ``task_half_width`` rad of
a nominal posture (:func:`local_procrustes.robots.home_posture`; UR:
``(0, -π/2, π/2, -π/2, -π/2, 0)``; Panda: its "ready" pose), with the UR bases
placed so that the nominal end effectors of all arms coincide. Unreachable
candidates are counted (``n_unreachable``) and dropped.

For every pair and training size: the mapping error of the transferred
end-effector positions (and of whole rows) on source points in the shared
workspace, the target's forward-kinematics model trained without transfer
(its own pairs only) and with transfer (plus the transferred rows; PA, LPA
with global projections, LPA with per-cluster projections), scored on fresh
target points of the shared workspace. With the largest training set, a
trajectory tracked by the source is transferred and executed by the target:
the target's actual end-effector path (its forward kinematics of the
transferred joints) against the desired one (RMSE, max error).

What works and what does not is stated in the claims below, measured on the
rows. Run it with ``lpa reproduce hetero --scale quick`` (two runs, about
2 minutes on two cores) or ``--scale paper`` (the full scale, five runs, N up
to 1600). The comparison of global and per-cluster projections over several
shared widths J is ``bench/bench_hetero.py`` (BENCHMARKS.md, "Different
numbers of joints").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from ..robots import (
    KinematicChain,
    arm_3dof,
    home_posture,
    panda,
    planar_2link,
    solve_ik,
    ur5,
    ur10,
)
from ..transfer import no_transfer, transfer_and_evaluate
from ._common import (
    Claim,
    curve,
    joint_rows,
    learner_for,
    mm,
    plot_curves,
    pyplot,
    result_row,
    save_figure,
    select,
    sub_seeds,
    to_float,
)

NAME = "hetero"
RUN_COST = 15
"""CPU seconds of one run at paper scale, roughly (the runner starts the costliest first)."""
PAIRS = ("toy", "ur10_ur5", "panda_ur5")
MAPPINGS = ("pa", "lpa", "lpa_local", "lpa_full")
"""Mappings; ``lpa_full``: LPA without a shared space (rectangular local maps between the
full widths), the reference the shared-space variants are measured against."""
_PI = math.pi
_UR_HOME = home_posture("ur5")  # the same for the UR10
_PANDA_READY = home_posture("panda")
_LABELS = {
    "no_transfer": "no transfer (same learner)",
    "no_transfer_krr": "no transfer, kernel ridge",
    "pa": "PA",
    "lpa": "LPA (global projection)",
    "lpa_local": "LPA (per-cluster projection)",
    "lpa_full": "LPA (full widths, no shared space)",
}
_STYLES = {
    "no_transfer": {"color": "tab:gray"},
    "no_transfer_krr": {"color": "tab:green", "ls": "--"},
    "pa": {"color": "k"},
    "lpa": {"color": "m"},
    "lpa_local": {"color": "tab:orange"},
    "lpa_full": {"color": "tab:blue", "ls": ":"},
}
_TITLES = {
    "toy": "3-DoF -> 2-link",
    "ur10_ur5": "UR10 -> UR5",
    "panda_ur5": "Panda -> UR5",
}


@dataclass(frozen=True)
class Config:
    """Settings of the different-DoF experiment."""

    n_runs: int = 5
    pairs: tuple[str, ...] = PAIRS
    sizes: tuple[int, ...] = (50, 100, 200, 400, 800, 1600)
    """Corresponding pairs of the data-efficiency curve."""
    n_source: int = 5000
    """Source points (in the shared workspace) transferred to the target."""
    n_test: int = 3000
    """Target test points (in the shared workspace) of the FK model."""
    methods: tuple[str, ...] = (
        "no_transfer",
        "no_transfer_krr",
        "pa",
        "lpa",
        "lpa_local",
        "lpa_full",
    )
    """``no_transfer_krr``: a strong no-transfer reference, kernel ridge on the target's pairs."""
    shared_dim: int | None = None
    """Width J of the shared space; None: the narrower of the two row widths."""
    latent_dim: int | None = None
    n_min_factor_toy: float = 2.0
    """LPA's n_min is this times the source row width (toy pair)."""
    n_min_factor_arm: float = 4.0
    """The same for the real arms, whose clusters need more pairs (9-10 wide rows)."""
    c_min: float = 1e-3
    toy_source_links: tuple[float, float] = (0.3, 0.25)
    toy_target_links: tuple[float, float] = (0.6, 0.2)
    task_half_width: float = 0.6
    """Half-width (rad) of every real arm's joint box around its nominal posture."""
    pair_method: str = "ik"
    """Real arms' correspondences (`workspace_pairs` ``method``): ``'ik'``, every point solved
    from the posture prior; ``'paths'``, random paths (its clusters hold single paths: see
    BENCHMARKS.md)."""
    n_path: int = 100
    learner_toy: str = "lwpr"
    """Learner of the 2-link target's FK (2 joints: LWPR is quick)."""
    learner_arm: str = "knn"
    """Learner of the UR5's FK. LWPR in 6-D costs minutes a fit (127 s on 4000 points)."""
    learner_params: dict[str, Any] = field(default_factory=dict)


SCALES = {
    "paper": Config(),
    "quick": Config(n_runs=2, sizes=(50, 100, 200, 400, 800), n_source=2000, n_test=1000),
    "tiny": Config(
        n_runs=1,
        sizes=(40, 80),
        n_source=150,
        n_test=100,
        n_path=20,
        learner_toy="knn",
    ),
}


# -- arms -----------------------------------------------------------------------------------------
def _task_domain(arm: KinematicChain, nominal, half_width: float) -> KinematicChain:
    """`arm` with every joint limited to ``nominal ± half_width`` (within its own limits).

    Joints that leave the box (transferred joints may) are clipped onto it, as
    a real arm stops at its limits.
    """
    c = np.asarray(nominal, dtype=float)
    low = np.maximum(c - half_width, arm.limits[:, 0])
    high = np.minimum(c + half_width, arm.limits[:, 1])
    return arm.with_limits(np.column_stack([low, high]), out_of_limits="clip")


def _placed(factory, nominal, half_width: float, work_point: np.ndarray | None):
    """A task-domain arm whose base is turned (UR: by π about z) and moved onto `work_point`."""
    base = np.eye(4)
    if work_point is not None:
        base = np.diag([-1.0, -1.0, 1.0, 1.0])
        home = factory(base=base).fk(np.asarray([nominal], dtype=float))[0]
        base[:3, 3] = work_point - home
    return _task_domain(factory(base=base), nominal, half_width)


def arms(pair: str, config: Config) -> tuple[KinematicChain, KinematicChain]:
    """Source and target arms of `pair`.

    Parameters
    ----------
    pair : {'toy', 'ur10_ur5', 'panda_ur5'}
    config : Config

    Returns
    -------
    source, target : KinematicChain
    """
    if pair == "toy":
        return (
            arm_3dof(*config.toy_source_links),
            planar_2link(*config.toy_target_links, out_of_limits="clip"),
        )
    if pair not in PAIRS:
        raise ValueError(f"unknown pair {pair!r}; known: {', '.join(PAIRS)}")
    h = config.task_half_width
    franka = _task_domain(panda(), _PANDA_READY, h)
    work_point = franka.fk(np.asarray([_PANDA_READY]))[0]
    target = _placed(ur5, _UR_HOME, h, work_point)
    if pair == "ur10_ur5":
        return _placed(ur10, _UR_HOME, h, work_point), target
    return franka, target


# -- correspondences ------------------------------------------------------------------------------
class Pairs(NamedTuple):
    """Row-paired data of a pair of arms and what was dropped to get it."""

    Z_source: np.ndarray
    Z_target: np.ndarray
    n_candidates: int
    n_unreachable: int


def planar_view(x: np.ndarray) -> np.ndarray:
    """The toy correspondence: a 3-D point as ``(r, z)`` in its arm's vertical plane."""
    return np.column_stack([np.hypot(x[:, 0], x[:, 1]), x[:, 2]])


def planar_2link_ik(target: KinematicChain, l1: float, l2: float, p: np.ndarray):
    """Closed-form IK of a planar 2-link arm, elbow angle in ``[0, π]``.

    Returns
    -------
    q : ndarray of shape (n, 2)
        NaN where unreachable.
    ok : ndarray of shape (n,)
        Whether the point is reachable within the arm's joint limits.
    """
    c2 = (np.sum(p**2, axis=1) - l1**2 - l2**2) / (2 * l1 * l2)
    inside = np.abs(c2) <= 1.0
    q2 = np.arccos(np.clip(c2, -1.0, 1.0))
    q1 = np.arctan2(p[:, 1], p[:, 0]) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
    q = np.column_stack([q1, q2])
    ok = inside & target.contains(q)
    q[~ok] = np.nan
    return q, ok


def _toy_target_rows(config: Config, target, x_source: np.ndarray):
    p = planar_view(x_source)
    q, ok = planar_2link_ik(target, *config.toy_target_links, p)
    return np.hstack([q, p]), ok


def toy_pairs(config: Config, n: int, random_state) -> Pairs:
    """`n` pairs of the toy arms: random source postures whose planar point the 2-link reaches.

    Candidates are drawn in batches until `n` are reachable; the unreachable
    ones are counted in ``n_unreachable`` and dropped.
    """
    source, target = arms("toy", config)
    rng = np.random.default_rng(random_state)
    kept_s, kept_t, n_cand, n_bad, have = [], [], 0, 0, 0
    while have < n:
        q = source.sample(max(2 * (n - have), 16), rng)
        Zs = joint_rows(source, q)
        Zt, ok = _toy_target_rows(config, target, Zs[:, 3:])
        n_cand += q.shape[0]
        n_bad += int((~ok).sum())
        kept_s.append(Zs[ok])
        kept_t.append(Zt[ok])
        have += int(ok.sum())
    Zs, Zt = np.vstack(kept_s), np.vstack(kept_t)
    # Candidates beyond the n-th reachable one are never looked at: count only up to it.
    extra = Zs.shape[0] - n
    return Pairs(Zs[:n], Zt[:n], n_cand - extra, n_bad)


def pairs_for(pair: str, config: Config, n: int, random_state: int) -> Pairs:
    """`n` corresponding rows of `pair` (see the module docstring for the correspondence)."""
    if pair == "toy":
        return toy_pairs(config, n, random_state)
    from ..datasets import workspace_pairs

    source, target = arms(pair, config)
    wp = workspace_pairs(source, target, n, random_state=random_state, method=config.pair_method)
    return Pairs(
        np.asarray(wp.Z_source, dtype=float),
        np.asarray(wp.Z_target, dtype=float),
        int(wp.n_candidates),
        int(wp.n_unreachable),
    )


def shared_dim_for(config: Config, Z_source: np.ndarray, Z_target: np.ndarray) -> int:
    """J of a pair: the configured one, else the narrower row width."""
    if config.shared_dim is not None:
        return int(config.shared_dim)
    return int(min(Z_source.shape[1], Z_target.shape[1]))


def krr_learner():
    """Kernel ridge regression (RBF, ``gamma = 0.05`` on standardised joints, ``alpha = 1e-8``).

    A strong no-transfer reference: fixed settings, no tuning per size. On the
    UR5's task domain it learns the FK to 2.3 mm from 400 points and 0.13 mm
    from 1600 (LWPR: 14 mm from 4000).
    """
    from sklearn.kernel_ridge import KernelRidge
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    return make_pipeline(StandardScaler(), KernelRidge(kernel="rbf", gamma=0.05, alpha=1e-8))


def lpa_n_min(config: Config, width_source: int) -> int:
    """LPA's ``n_min`` for source rows of `width_source` columns (toy: 6; real arms: 9-10)."""
    factor = config.n_min_factor_toy if width_source <= 6 else config.n_min_factor_arm
    return max(width_source, math.ceil(factor * width_source))


def make_mapping(method: str, config: Config, J: int, width_source: int, seed: int):
    """The mapping estimator of `method` (one of :data:`MAPPINGS`) for shared width `J`."""
    from ..mappings import make_mapping as _registered

    if method == "pa":
        return _registered("pa", shared_dim=J)
    n_min = lpa_n_min(config, width_source)
    return _registered(
        "lpa",
        shared_dim=None if method == "lpa_full" else J,
        projection="local" if method == "lpa_local" else "global",
        latent_dim=config.latent_dim,
        n_min=n_min,
        c_min=config.c_min,
        random_state=seed,
    )


# -- trajectories ---------------------------------------------------------------------------------
class Path_(NamedTuple):
    """A path tracked by the source and the target's desired path."""

    Z_source: np.ndarray  # (n, source width): the source's rows along the path
    x_desired: np.ndarray  # (n, target n_outputs)
    valid: np.ndarray  # (n,) both arms reach the point


def path_for(pair: str, config: Config, random_state: int) -> Path_:
    """The trajectory of `pair`.

    Toy: an ellipse in the 3-DoF arm's joint box (its joints are the tracked
    trajectory), desired for the 2-link = its planar view. Real arms: a
    circle in the common workspace tracked by IK on both
    (:func:`local_procrustes.datasets.workspace_samples`).
    """
    source, target = arms(pair, config)
    if pair == "toy":
        rng = np.random.default_rng(random_state)
        low, high = source.limits[:, 0], source.limits[:, 1]
        center = low + (high - low) * rng.uniform(0.35, 0.65, size=3)
        amp = (high - low) * rng.uniform(0.15, 0.3, size=3)
        t = np.linspace(0.0, 2 * _PI, config.n_path, endpoint=False)
        q = center + amp * np.column_stack([np.cos(t), np.sin(t), 0.5 * np.sin(2 * t)])
        Z = joint_rows(source, q)
        _, ok = _toy_target_rows(config, target, Z[:, 3:])
        return Path_(Z, planar_view(Z[:, 3:]), ok)
    from ..datasets import workspace_samples

    traj = workspace_samples(
        source, target, n_points=config.n_path, shape="circle", random_state=random_state
    )
    x_path = np.asarray(traj.x_path, dtype=float)
    valid = np.asarray(traj.success_source, bool) & np.asarray(traj.success_target, bool)
    if config.pair_method == "ik":
        # The mapping learnt postures solved from the prior (the middle of the joint box):
        # the source tracks the path the same way, point by point.
        prior = np.tile(source.limits.mean(axis=1), (x_path.shape[0], 1))
        q, ok, _, _ = solve_ik(source, x_path, prior)
        valid &= np.asarray(ok, bool)
    else:
        q = np.asarray(traj.q_source, dtype=float)
    return Path_(joint_rows(source, q), x_path, valid)


def _execute(pair: str, config: Config, mapping, path: Path_) -> dict[str, np.ndarray]:
    """Transfer the source's path rows, run the target on the transferred joints."""
    _, target = arms(pair, config)
    Z_pred = np.asarray(mapping.predict(path.Z_source), dtype=float)
    q_pred = Z_pred[:, : target.n_joints]
    return {"x_actual": target.fk(q_pred), "x_predicted": Z_pred[:, target.n_joints :]}


def _path_errors(x: np.ndarray, x_desired: np.ndarray, valid: np.ndarray) -> np.ndarray:
    return np.linalg.norm(x[valid] - x_desired[valid], axis=1)


class _Recorded:
    """A mapping that keeps what it predicted (the transferred rows), for extra scores.

    Not a scikit-learn estimator on purpose: the pipeline then fits this very
    object instead of a clone.
    """

    def __init__(self, estimator):
        self.estimator = estimator
        self.transferred = None

    def fit(self, X_source, X_target):
        self.estimator.fit(X_source, X_target)
        return self

    def predict(self, X_source):
        self.transferred = np.asarray(self.estimator.predict(X_source), dtype=float)
        return self.transferred

    @property
    def n_clusters_(self):
        return getattr(self.estimator, "n_clusters_", None)


def _executed_scores(target: KinematicChain, Z_transferred, Z_true) -> dict[str, float]:
    """Where the transferred joints actually put the target, against the true position.

    ``executed_rmse``: RMSE of ``fk_t(theta_transferred) − x_true`` (the joints
    clipped onto the target's limits, as the arm would); ``consistency_rmse``:
    of ``fk_t(theta_transferred) − x_transferred``, how far the transferred rows
    are from being valid target samples (what the FK model learns from).
    """
    n = target.n_joints
    x_exec = target.fk(Z_transferred[:, :n])
    e_true = np.linalg.norm(x_exec - Z_true[:, n:], axis=1)
    e_self = np.linalg.norm(x_exec - Z_transferred[:, n:], axis=1)
    return {
        "executed_rmse": float(np.sqrt(np.mean(e_true**2))),
        "executed_success_rate": float(np.mean(e_true < 0.01)),
        "consistency_rmse": float(np.sqrt(np.mean(e_self**2))),
    }


# -- one run --------------------------------------------------------------------------------------
def _run_pair(pair: str, config: Config, seed: int) -> list[dict]:
    source, target = arms(pair, config)
    seeds = sub_seeds(seed, 6 + 2 * len(config.sizes))
    data = pairs_for(pair, config, config.n_source, seeds[0])
    test = pairs_for(pair, config, config.n_test, seeds[1])
    theta_test, x_test = test.Z_target[:, : target.n_joints], test.Z_target[:, target.n_joints :]
    learner_name = config.learner_toy if pair == "toy" else config.learner_arm
    learner = learner_for(learner_name, config.learner_params, seeds[2])
    J = shared_dim_for(config, data.Z_source, data.Z_target)
    extra_common = {
        "pair": pair,
        "shared_dim": J,
        "n_joints_source": source.n_joints,
        "n_joints_target": target.n_joints,
        "n_source_unreachable": data.n_unreachable,
        "n_source_candidates": data.n_candidates,
    }
    rows = []
    train = None
    for i, n in enumerate(config.sizes):
        train = pairs_for(pair, config, n, seeds[6 + 2 * i])
        extra = {
            **extra_common,
            "n_candidates": train.n_candidates,
            "n_unreachable": train.n_unreachable,
        }
        for method in config.methods:
            if method in ("no_transfer", "no_transfer_krr"):
                result = no_transfer(
                    train.Z_target,
                    theta_test,
                    x_test,
                    n_joints=target.n_joints,
                    learner=learner if method == "no_transfer" else krr_learner(),
                )
            else:
                mapping = _Recorded(
                    make_mapping(
                        method, config, J, source.n_joints + source.n_outputs, seeds[7 + 2 * i]
                    )
                )
                result = transfer_and_evaluate(
                    mapping,
                    data.Z_source,
                    train.Z_source,
                    train.Z_target,
                    theta_test,
                    x_test,
                    n_joints=target.n_joints,
                    learner=learner,
                    Z_target_true=data.Z_target,
                    method=f"{pair}/{method}",
                )
            row = result_row(result, **extra, mapping=method)
            row["method"] = f"{pair}/{method}"
            if method in MAPPINGS:
                row.update(_executed_scores(target, mapping.transferred, data.Z_target))
            rows.append(row)
    rows.extend(_trajectory_rows(pair, config, train, J, seeds[3], seeds[4]))
    return rows


def _trajectory_rows(pair, config, train: Pairs, J: int, path_seed: int, map_seed: int):
    source, _ = arms(pair, config)
    path = path_for(pair, config, path_seed)
    rows = []
    for method in config.methods:
        if method not in MAPPINGS:
            continue
        est = make_mapping(method, config, J, source.n_joints + source.n_outputs, map_seed)
        est.fit(train.Z_source, train.Z_target)
        out = _execute(pair, config, est, path)
        err = _path_errors(out["x_actual"], path.x_desired, path.valid)
        err_pred = _path_errors(out["x_predicted"], path.x_desired, path.valid)
        rows.append(
            {
                "pair": pair,
                "mapping": method,
                "method": f"{pair}/{method}/path",
                "n_train": int(train.Z_source.shape[0]),
                "shared_dim": J,
                "n_clusters": int(getattr(est, "n_clusters_", 1)),
                "trajectory_rmse": float(np.sqrt(np.mean(err**2))),
                "trajectory_max_error": float(err.max()),
                "trajectory_success_rate": float(np.mean(err < 0.01)),
                "trajectory_mapping_rmse_x": float(np.sqrt(np.mean(err_pred**2))),
                "n_path": int(path.valid.size),
                "n_path_unreachable": int((~path.valid).sum()),
            }
        )
    return rows


def run(config: Config, seed: int) -> list[dict]:
    """One run: every pair, training size and method, then the transferred trajectories.

    Parameters
    ----------
    config : Config
    seed : int
        Seed of the run; all randomness derives from it.

    Returns
    -------
    list of dict
        Curve rows (method ``PAIR/METHOD``, columns of
        :class:`~local_procrustes.transfer.TransferResult` plus ``pair``,
        ``mapping``, ``shared_dim`` and the unreachable counts) and one
        trajectory row per pair and mapping (method ``PAIR/METHOD/path``).
    """
    seeds = sub_seeds(seed, len(PAIRS))
    rows = []
    for pair in config.pairs:
        rows.extend(_run_pair(pair, config, seeds[PAIRS.index(pair)]))
    return rows


def artefacts(config: Config, seed: int) -> dict[str, np.ndarray]:
    """Desired and executed paths of every pair (largest training size), for the figure."""
    seeds = sub_seeds(seed, len(PAIRS))
    out: dict[str, np.ndarray] = {}
    for pair in config.pairs:
        source, _ = arms(pair, config)
        s = sub_seeds(seeds[PAIRS.index(pair)], 6 + 2 * len(config.sizes))
        train = pairs_for(pair, config, config.sizes[-1], s[6 + 2 * (len(config.sizes) - 1)])
        J = shared_dim_for(config, train.Z_source, train.Z_target)
        path = path_for(pair, config, s[3])
        out[f"{pair}.x_desired"] = path.x_desired
        out[f"{pair}.x_source"] = path.Z_source[:, source.n_joints :]
        out[f"{pair}.valid"] = path.valid.astype(np.int8)
        for method in config.methods:
            if method not in MAPPINGS:
                continue
            est = make_mapping(method, config, J, source.n_joints + source.n_outputs, s[4])
            est.fit(train.Z_source, train.Z_target)
            out[f"{pair}.x_{method}"] = _execute(pair, config, est, path)["x_actual"]
    return out


# -- figures and claims ---------------------------------------------------------------------------
def _pairs_in(rows) -> list[str]:
    present = {str(r.get("pair")) for r in rows}
    return [p for p in PAIRS if p in present]


def figures(rows: list[dict], arts: dict | None, out_dir: Path) -> list[Path]:
    """Mapping and model curves per pair, and the transferred trajectories."""
    plt = pyplot()
    pairs = _pairs_in(rows)
    paths = []
    if not pairs:
        return paths
    for name, methods, column, ylabel in (
        (
            "hetero_mapping",
            MAPPINGS,
            "executed_rmse",
            "end-effector RMSE of the transferred joints (m)",
        ),
        (
            "hetero_model",
            ("no_transfer", "no_transfer_krr", *MAPPINGS),
            "model_rmse",
            "target FK model RMSE (m)",
        ),
    ):
        fig, axes = plt.subplots(1, len(pairs), figsize=(4.5 * len(pairs), 3.8), squeeze=False)
        for ax, pair in zip(axes[0], pairs, strict=True):
            plot_curves(ax, rows, methods, column, _STYLES, _LABELS.get, prefix=f"{pair}/")
            ax.axhline(0.01, ls=":", color="0.5", lw=1)
            ax.set(xscale="log", yscale="log", xlabel="training pairs N", title=_TITLES[pair])
            sizes = sorted({to_float(r["n_train"]) for r in rows if r.get("pair") == pair})
            ax.set_xticks(sizes, [f"{x:.0f}" for x in sizes], minor=False)
            ax.set_xticks([], minor=True)
            ax.grid(alpha=0.3, which="both")
        axes[0, 0].set_ylabel(ylabel)
        axes[0, -1].legend(fontsize=7)
        paths.append(save_figure(fig, out_dir, name))
    if arts:
        fig = plt.figure(figsize=(5 * len(pairs), 4.5))
        for i, pair in enumerate(pairs):
            desired = arts.get(f"{pair}.x_desired")
            if desired is None:
                continue
            three_d = desired.shape[1] == 3
            ax = fig.add_subplot(1, len(pairs), i + 1, projection="3d" if three_d else None)
            ax.plot(*desired.T, color="b", lw=2, label="desired")
            for method in MAPPINGS:
                x = arts.get(f"{pair}.x_{method}")
                if x is not None:
                    ax.plot(*x.T, lw=1, label=f"target, {_LABELS[method]}", **_STYLES[method])
            ax.set(title=_TITLES[pair], xlabel="x (m)", ylabel="z (m)" if not three_d else "y (m)")
            if three_d:
                ax.set_zlabel("z (m)")
            else:
                ax.set_xlabel("r (m)")
                ax.set_aspect("equal")
            ax.legend(fontsize=6)
        paths.append(save_figure(fig, out_dir, "hetero_trajectory"))
    return paths


def _at(rows, pair: str, method: str, column: str, n: float | None = None) -> float:
    xs, means, _ = curve(rows, f"{pair}/{method}", column)
    if len(xs) == 0:
        return math.nan
    if n is None:
        return float(means[-1])
    hit = np.flatnonzero(xs == n)
    return float(means[hit[0]]) if hit.size else math.nan


def _path_mean(rows, pair: str, method: str, column: str) -> float:
    values = [to_float(r.get(column)) for r in select(rows, method=f"{pair}/{method}/path")]
    values = [v for v in values if not math.isnan(v)]
    return float(np.mean(values)) if values else math.nan


def claims(rows: list[dict], arts: dict | None = None) -> list[Claim]:
    """What works and what does not, per pair, measured on the rows."""
    out = []
    for pair in _pairs_in(rows):
        title = _TITLES[pair]
        xs, _, _ = curve(rows, f"{pair}/no_transfer", "model_rmse")
        if len(xs) == 0:
            continue
        n0, n1 = float(xs[0]), float(xs[-1])
        # The target's FK of the transferred joints against the true position: the mapping's
        # own x columns are trivially right when the correspondence is "same position".
        best = min(MAPPINGS, key=lambda m: _nan_inf(_at(rows, pair, m, "executed_rmse")))
        err = _at(rows, pair, best, "executed_rmse")
        out.append(
            Claim(
                f"{title}: the transferred joints put the target within 1 cm of the "
                "corresponding position",
                f"N = {n1:.0f}: {_LABELS[best]} RMSE {mm(err)}, PA "
                f"{mm(_at(rows, pair, 'pa', 'executed_rmse'))} (mapped x columns: "
                f"{mm(_at(rows, pair, best, 'mapping_rmse_x'))})",
                None if math.isnan(err) else bool(err < 0.01),
            )
        )
        pa_err = _at(rows, pair, "pa", "executed_rmse")
        lpa_err = min(_nan_inf(_at(rows, pair, m, "executed_rmse")) for m in ("lpa", "lpa_local"))
        if not math.isnan(pa_err) and math.isfinite(lpa_err):
            out.append(
                Claim(
                    f"{title}: LPA transfers more accurately than PA",
                    f"N = {n1:.0f}: best LPA {mm(lpa_err)} vs PA {mm(pa_err)} "
                    f"({pa_err / lpa_err:.1f}x)",
                    bool(lpa_err < pa_err),
                )
            )
        nt = _at(rows, pair, "no_transfer", "model_rmse", n0)
        best_m = min(MAPPINGS, key=lambda m: _nan_inf(_at(rows, pair, m, "model_rmse", n0)))
        tr = _at(rows, pair, best_m, "model_rmse", n0)
        out.append(
            Claim(
                f"{title}: transfer improves the target's FK model at the smallest N",
                f"N = {n0:.0f}: {_LABELS[best_m]} {mm(tr)} vs no transfer {mm(nt)}",
                None if math.isnan(tr) or math.isnan(nt) else bool(tr < nt),
            )
        )
        krr = _at(rows, pair, "no_transfer_krr", "model_rmse", n0)
        if not math.isnan(krr):
            out.append(
                Claim(
                    f"{title}: transfer beats a strong no-transfer learner at the smallest N",
                    f"N = {n0:.0f}: {_LABELS[best_m]} {mm(tr)} vs kernel ridge on the target's "
                    f"own pairs {mm(krr)}",
                    None if math.isnan(tr) else bool(tr < krr),
                )
            )
        nt1 = _at(rows, pair, "no_transfer", "model_rmse", n1)
        tr1 = {m: _at(rows, pair, m, "model_rmse", n1) for m in MAPPINGS}
        best1 = min(MAPPINGS, key=lambda m: _nan_inf(tr1[m]))
        out.append(
            Claim(
                f"{title}: transfer still helps at the largest N",
                f"N = {n1:.0f}: {_LABELS[best1]} {mm(tr1[best1])} vs no transfer {mm(nt1)}",
                None if math.isnan(tr1[best1]) or math.isnan(nt1) else bool(tr1[best1] < nt1),
            )
        )
        g = _at(rows, pair, "lpa", "executed_rmse")
        loc = _at(rows, pair, "lpa_local", "executed_rmse")
        if not (math.isnan(g) or math.isnan(loc)):
            same = _same(g, loc)
            out.append(
                Claim(
                    f"{title}: per-cluster projections map better than one global projection",
                    f"N = {n1:.0f}: per-cluster {mm(loc)}, global {mm(g)}"
                    + (" (identical: J equals both widths, nothing is reduced)" if same else ""),
                    None if same else bool(loc < g),
                )
            )
        full = _at(rows, pair, "lpa_full", "executed_rmse")
        shared = min(_nan_inf(g), _nan_inf(loc))
        if not math.isnan(full) and math.isfinite(shared):
            same = _same(shared, full)
            out.append(
                Claim(
                    f"{title}: the shared space helps LPA compared with full-width local maps",
                    f"N = {n1:.0f}: best shared-space LPA {mm(shared)} vs LPA on the full "
                    f"widths {mm(full)}"
                    + (" (identical: J equals both widths, nothing is reduced)" if same else ""),
                    None if same else bool(shared < full),
                )
            )
        path = {m: _path_mean(rows, pair, m, "trajectory_rmse") for m in MAPPINGS}
        best_p = min(MAPPINGS, key=lambda m: _nan_inf(path[m]))
        if not math.isnan(path[best_p]):
            out.append(
                Claim(
                    f"{title}: the target follows the transferred trajectory within 1 cm RMSE",
                    f"{_LABELS[best_p]}: RMSE {mm(path[best_p])}, max "
                    f"{mm(_path_mean(rows, pair, best_p, 'trajectory_max_error'))}; PA "
                    f"{mm(path.get('pa', math.nan))}",
                    bool(path[best_p] < 0.01),
                )
            )
    return out or [Claim("different-DoF transfer", "no rows", None)]


def _same(a: float, b: float) -> bool:
    """Equal up to rounding (the maps coincide when J equals both widths)."""
    return abs(a - b) <= 1e-9 * max(abs(a), abs(b), 1e-300)


def _nan_inf(value: float) -> float:
    return math.inf if math.isnan(value) else value
