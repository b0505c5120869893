"""Beyond the paper: transfer of inverse-dynamics models between real arms (issue 12).

The paper's first future work, done as Makondo et al. (ICRA 2018) did it: both
robots track the same task-space paths (tip displacements and tool rotations,
:func:`local_procrustes.excitation.task_paths`, 4 s closed paths at 100 Hz,
tracked by inverse kinematics), rows ``[q, qd, qdd, tau]`` are paired by time
step, a mapping (PA, LPA, or the library's best mapping) is fitted on the
pairs and transfers the source's rows of every task it has done, and the
target learns its inverse dynamics from its own samples plus the transferred
rows. Arms are Pinocchio models of the example-robot-data URDFs
(:class:`~local_procrustes.robots.dynamics.ArmDynamics`); the target's real
arm carries a 2 kg payload, friction, armature and torque-sensor noise that its
description (the nominal model) does not hold, and the source has its own
friction, armature and noise.

Per pair (``ur5_ur10``, same DoF; ``panda_ur5``, 7 -> 6 joints through a shared
space of the target's width; ``ur3_ur10``, small to large) and size N of the
target's samples (drawn from the paired paths), every learner — LWPR (the
paper's), a subset-of-data GP, the semiparametric standard (nominal model +
GP residual) and, for equal DoF, the semiparametric model with the source's
learned model as a feature — is trained without transfer (``:none``) and with
the transferred rows of each mapping (``:pa``, ``:lpa``, ...; transferred rows
weigh ``transfer_weight`` of a target row in the GP). Scores: torque nMSE per
joint (MSE over the variance of the true torque) on held-out task paths the
source has done and the target has not, noise-free; the nominal model and the
ground truth (each learner on ``n_truth`` of the target's own samples on all
the source's paths) as references. Closed loop: with ``control_size`` samples,
each model's feed-forward + low-gain PD controller tracks a held-out path on
the simulated arm (:func:`local_procrustes.control.simulate_tracking`); joint
and tip RMSE.

The claims count as "with transfer" every method that uses the source
robot: transferred rows, and ``source_feature`` even without rows (the
source's model is itself transferred knowledge); "without transfer" is
``gp:none``, ``semiparametric:none`` and ``lwpr:none``.

Mappings are named in ``config.mappings`` and built by :data:`MAPPINGS`
(``pa``, ``lpa``, ``best``: the library's default mapping,
:func:`local_procrustes.transfer.make_mapping`); a new mapping is one entry
there. Rows are scored noise-free, trained on noisy torques.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..control import simulate_tracking
from ..excitation import paired_rows, split_rows, task_paths, track_path, tracked_rows
from ..mappings import make_mapping
from ..models import LWPR
from ..models.dynamics import RigidBodyModel, SemiparametricID, SubsetGP
from ..robots.dynamics import ArmDynamics, typical_effects
from ..transfer import DEFAULT_MAPPING
from ._common import Claim, pyplot, save_figure, select, sub_seeds, to_float

NAME = "dynamics"
RUN_COST = 650
"""CPU seconds of one run at paper scale, roughly (the runner starts the costliest first)."""
PAIRS = {"ur5_ur10": ("ur5", "ur10"), "panda_ur5": ("panda", "ur5"), "ur3_ur10": ("ur3", "ur10")}
_REACH_SCALE = {"ur3_ur10": 0.5}
"""Path amplitudes of a pair relative to the config's: the UR3 (0.5 m reach) cannot track
0.3 m excursions, and both arms must track the same paths."""
ROW_KINDS = ("tau", "residual")
LEARNERS = ("lwpr", "gp", "semiparametric", "source_feature")
SUMMARY_COLUMNS = ("nmse_mean", "nmse_max", "joint_rmse", "task_rmse")


def _shared(width_s: int, width_t: int) -> int | None:
    return None if width_s == width_t else min(width_s, width_t)


MAPPINGS = ("pa", "lpa", "best")
"""The mappings of the study: PA, LPA with the study's settings, and ``best``, the library's
default (:func:`_mapping`)."""


def _mapping(name: str, n_pairs: int, width_s: int, width_t: int, seed: int):
    """The registered mapping of `name` (``best``: the default) for rows of these widths."""
    shared = _shared(width_s, width_t)
    if name == "lpa":
        # Clusters of rows 24-28 wide need many pairs each: at most ~4 clusters.
        return make_mapping(
            "lpa", n_min=max(width_s, n_pairs // 4), c_min=0.0, shared_dim=shared, random_state=seed
        )
    if name == "pa":
        return make_mapping("pa", shared_dim=shared)
    mapping = make_mapping(DEFAULT_MAPPING, random_state=seed)
    if shared is not None and "shared_dim" in mapping.get_params():
        mapping.set_params(shared_dim=shared)
    return mapping


@dataclass(frozen=True)
class Config:
    """Settings of the dynamics experiment."""

    n_runs: int = 2
    pairs: tuple[str, ...] = tuple(PAIRS)
    sizes: tuple[int, ...] = (50, 100, 200, 400, 800, 1600)
    """Target samples N (from the paired paths)."""
    learners: tuple[str, ...] = LEARNERS
    mappings: tuple[str, ...] = ("pa", "lpa", "best")
    """Keys of :data:`MAPPINGS`."""
    n_pair_paths: int = 8
    """Paths both arms track (the pool of the N target samples and their pairs)."""
    n_source_paths: int = 24
    """Further paths only the source has tracked (its tasks); the test paths are among them."""
    n_test_paths: int = 4
    duration: float = 4.0
    rate: float = 100.0
    amplitude: float = 0.3
    rotation_amplitude: float = 1.0
    target_payload: float = 2.0
    source_payload: float = 0.0
    n_transfer: int = 2000
    """Source rows transferred (drawn from all its paths)."""
    transfer_weight: float = 0.3
    row_kinds: tuple[str, ...] = ROW_KINDS
    """What the mapping transfers. ``'tau'``: rows ``[q, qd, qdd, tau]`` (the ICRA 2018
    protocol; methods ``learner:mapping``). ``'residual'``: rows ``[q, qd, qdd, tau - RBD(q,
    qd, qdd)]``, each arm's torque minus its own nominal model (both descriptions are known, so
    only what they miss is mapped; the target's nominal torques are added back; methods
    ``learner:mapping_res``)."""
    n_truth: int = 1500
    """Target samples of the ground-truth models (its own rows on the source's paths)."""
    gp_optimise: int = 200
    gp_active: int = 1500
    lwpr_epochs: int = 3
    lwpr_init_D: float = 2.0
    control_size: int = 400
    """N of the closed-loop runs (0: none)."""
    control_rate: float = 500.0


SCALES = {
    "paper": Config(),
    "quick": Config(
        n_runs=1,
        sizes=(100, 400),
        learners=("gp", "semiparametric"),
        mappings=("pa",),
        n_pair_paths=6,
        n_source_paths=12,
        n_test_paths=3,
        n_transfer=1000,
        n_truth=800,
        gp_optimise=150,
        gp_active=1200,
    ),
    "tiny": Config(
        n_runs=1,
        pairs=("ur5_ur10",),
        sizes=(60,),
        learners=("semiparametric", "source_feature", "lwpr"),
        mappings=("pa",),
        n_pair_paths=2,
        n_source_paths=3,
        n_test_paths=1,
        duration=1.0,
        n_transfer=100,
        n_truth=100,
        gp_optimise=40,
        gp_active=200,
        lwpr_epochs=1,
        control_size=60,
        control_rate=200.0,
    ),
}


def arms(
    pair: str, seed: int, *, target_payload: float = 2.0, source_payload: float = 0.0
) -> tuple[ArmDynamics, ArmDynamics]:
    """Source and target of `pair`, each with seeded :func:`typical_effects`."""
    if pair not in PAIRS:
        raise ValueError(f"unknown pair {pair!r}; known: {', '.join(PAIRS)}")
    s, t = PAIRS[pair]
    seeds = sub_seeds(seed, 2)
    return (
        ArmDynamics(s, typical_effects(s, payload_mass=source_payload, random_state=seeds[0])),
        ArmDynamics(t, typical_effects(t, payload_mass=target_payload, random_state=seeds[1])),
    )


def _learner(name: str, config: Config, target: ArmDynamics, source_model, X, T, seed: int):
    gp = SubsetGP(n_optimise=config.gp_optimise, n_active=config.gp_active, random_state=seed)
    if name == "gp":
        return gp
    if name == "semiparametric":
        return SemiparametricID(RigidBodyModel(target), gp)
    if name == "source_feature":
        return SemiparametricID(RigidBodyModel(target), gp, source_model=source_model)
    if name == "lwpr":
        return LWPR(
            init_D=config.lwpr_init_D,
            norm_in=np.where(X.std(0) > 0, X.std(0), 1.0),
            norm_out=np.where(T.std(0) > 0, T.std(0), 1.0),
            n_epochs=config.lwpr_epochs,
            random_state=seed,
        )
    raise ValueError(f"unknown learner {name!r}; known: {', '.join(LEARNERS)}")


def _fit(model, X, T, weight):
    if isinstance(model, LWPR) or weight is None:
        return model.fit(X, T)
    return model.fit(X, T, sample_weight=weight)


def _nmse(pred: np.ndarray, truth: np.ndarray) -> np.ndarray:
    return np.mean((pred - truth) ** 2, axis=0) / truth.var(axis=0)


def _score_row(pair, method, learner, transfer, n, nmse, **extra) -> dict:
    row = {
        "method": method,
        "n_train": n,
        "pair": pair,
        "learner": learner,
        "transfer": transfer,
        "kind": "nmse",
        "nmse_mean": float(np.mean(nmse)),
        "nmse_max": float(np.max(nmse)),
    }
    row.update({f"nmse_j{j + 1}": float(v) for j, v in enumerate(nmse)})
    row.update(extra)
    return row


def _residual_rows(Z: np.ndarray, nominal: RigidBodyModel, n: int) -> np.ndarray:
    """Rows ``[q, qd, qdd, tau - nominal(q, qd, qdd)]``."""
    X, T = split_rows(Z, n)
    return np.hstack([X, T - nominal(X)])


def _paths(config: Config, n: int, rate: float, scale: float, seed: int):
    """The first `n` task paths of the experiment's draw, sampled at `rate`."""
    return task_paths(
        n,
        duration=config.duration,
        rate=rate,
        amplitude=config.amplitude * scale,
        rotation_amplitude=config.rotation_amplitude * scale,
        random_state=seed,
    )


def _pair_rows(pair: str, config: Config, seed: int) -> list[dict]:
    seeds = sub_seeds(seed, 8)
    source, target = arms(
        pair, seeds[0], target_payload=config.target_payload, source_payload=config.source_payload
    )
    ns, nt = source.n_joints, target.n_joints
    scale = _REACH_SCALE.get(pair, 1.0)
    paths = _paths(
        config, config.n_pair_paths + config.n_source_paths, config.rate, scale, seeds[1]
    )
    pair_paths, source_paths = paths[: config.n_pair_paths], paths[config.n_pair_paths :]
    Zs_pool, Zt_pool, _ = paired_rows(
        source, target, pair_paths, rate=config.rate, random_state=seeds[2]
    )
    Zs_all, _ = tracked_rows(source, source_paths, rate=config.rate, random_state=seeds[3])
    # Held-out tasks: the first source paths the target can track, scored noise-free.
    test_paths = source_paths[: config.n_test_paths]
    Zt_test, _ = tracked_rows(target, test_paths, rate=config.rate, noise=False)
    Zt_own, _ = tracked_rows(target, source_paths, rate=config.rate, random_state=seeds[4])
    rng = np.random.default_rng(seeds[5])
    perm = rng.permutation(len(Zt_pool))
    transfer_idx = rng.choice(len(Zs_all), min(config.n_transfer, len(Zs_all)), replace=False)
    truth_idx = rng.choice(len(Zt_own), min(config.n_truth, len(Zt_own)), replace=False)
    X_test, T_test = split_rows(Zt_test, nt)
    nominal = RigidBodyModel(target)
    rows = [_score_row(pair, "nominal", "nominal", "none", 0, _nmse(nominal(X_test), T_test))]

    source_model = None
    if "source_feature" in config.learners and ns == nt:
        Xs, Ts = split_rows(Zs_all, ns)
        idx = rng.choice(len(Xs), min(config.n_truth, len(Xs)), replace=False)
        source_model = SemiparametricID(
            RigidBodyModel(source),
            SubsetGP(
                n_optimise=config.gp_optimise, n_active=config.gp_active, random_state=seeds[6]
            ),
        ).fit(Xs[idx], Ts[idx])
    learners = [
        name for name in config.learners if name != "source_feature" or source_model is not None
    ]
    check_kinds = sorted(set(config.row_kinds) - set(ROW_KINDS))
    if check_kinds:
        raise ValueError(f"unknown row kinds {check_kinds}; known: {ROW_KINDS}")
    source_nominal = RigidBodyModel(source)
    views = {
        "tau": (Zs_pool, Zt_pool, Zs_all[transfer_idx]),
        "residual": (
            _residual_rows(Zs_pool, source_nominal, ns),
            _residual_rows(Zt_pool, nominal, nt),
            _residual_rows(Zs_all[transfer_idx], source_nominal, ns),
        ),
    }
    control_models: dict[str, object] = {}
    for n in config.sizes:
        n = min(n, len(perm))
        sel = perm[:n]
        X_t, T_t = split_rows(Zt_pool[sel], nt)
        transferred = {}
        rest = perm[n : n + 1000]
        for kind in config.row_kinds:
            src_rows, tgt_rows, src_all = views[kind]
            for m in config.mappings:
                mapping = _mapping(m, n, 4 * ns, 4 * nt, seeds[7]).fit(src_rows[sel], tgt_rows[sel])
                X_h, T_h = split_rows(mapping.predict(src_all), nt)
                err = math.nan
                if len(rest):
                    # Torque error (N m) on pairs the mapping has not seen.
                    X_r, T_r = split_rows(mapping.predict(src_rows[rest]), nt)
                    if kind == "residual":
                        T_r = T_r + nominal(X_r)
                    err = float(np.sqrt(np.mean((T_r - Zt_pool[rest, 3 * nt :]) ** 2)))
                if kind == "residual":
                    T_h = T_h + nominal(X_h)
                transferred[m if kind == "tau" else f"{m}_res"] = (X_h, T_h, err)
        for learner in learners:
            variants = [("none", X_t, T_t, None, math.nan)]
            for m, (X_h, T_h, err) in transferred.items():
                w = np.r_[np.ones(n), np.full(len(X_h), config.transfer_weight)]
                variants.append((m, np.vstack([X_t, X_h]), np.vstack([T_t, T_h]), w, err))
            for transfer, X, T, w, err in variants:
                model = _learner(learner, config, target, source_model, X, T, seeds[6])
                _fit(model, X, T, w)
                method = f"{learner}:{transfer}"
                rows.append(
                    _score_row(
                        pair,
                        method,
                        learner,
                        transfer,
                        n,
                        _nmse(model.predict(X_test), T_test),
                        mapping_rmse=err,
                    )
                )
                if n == config.control_size:
                    control_models[method] = model
    X_own, T_own = split_rows(Zt_own[truth_idx], nt)
    for learner in learners:
        model = _learner(learner, config, target, source_model, X_own, T_own, seeds[6])
        _fit(model, X_own, T_own, None)
        rows.append(
            _score_row(
                pair,
                f"truth:{learner}",
                learner,
                "truth",
                len(truth_idx),
                _nmse(model.predict(X_test), T_test),
            )
        )
    if control_models:
        reference, path_index = _feasible_reference(config, target, scale, seeds[1])
        if reference is not None:
            rows += [
                {**row, "reference_path": path_index}
                for row in _tracking_rows(pair, config, target, reference, nominal, control_models)
            ]
    return rows


def _feasible_reference(config: Config, target: ArmDynamics, scale: float, seed: int):
    """The first held-out path the target can follow at the control rate, and its index.

    The held-out paths again, sampled at the control rate (the same Fourier coefficients:
    `task_paths` draws them independently of the rate and of their number). Tracking one by
    IK at 500 Hz can pass a near-singular posture where the joints jump: then even the exact
    model drives the simulated arm unstable (seen on Panda -> UR5), and the path tests no
    model. Such a path is skipped; (None, -1) when no held-out path is feasible.
    """
    fine = _paths(
        config, config.n_pair_paths + config.n_test_paths, config.control_rate, scale, seed
    )[config.n_pair_paths :]
    for index, path in enumerate(fine):
        reference = track_path(target, path, rate=config.control_rate)
        if simulate_tracking(target, reference, _true_model(target)).diverged_at < 0:
            return reference, index
    return None, -1


def _true_model(arm: ArmDynamics):
    def model(X):
        n = arm.n_joints
        return arm.inverse_dynamics(X[:, :n], X[:, n : 2 * n], X[:, 2 * n :])

    return model


def _tracking_rows(pair, config, target, reference, nominal, models) -> list[dict]:
    rows = []
    for method, model in {"true_model": _true_model(target), "nominal": nominal, **models}.items():
        res = simulate_tracking(target, reference, model)
        rows.append(
            {
                "method": method,
                "n_train": config.control_size if ":" in method else 0,
                "pair": pair,
                "kind": "tracking",
                "joint_rmse": res.joint_rmse,
                "task_rmse": res.task_rmse,
                "joint_max": res.joint_max,
                "diverged_at": res.diverged_at,
            }
        )
    return rows


def run(config: Config, seed: int) -> list[dict]:
    """One run: every pair, size, learner and transfer variant, references and tracking.

    Returns
    -------
    list of dict
        ``kind='nmse'`` rows (one per pair x method x size: ``nmse_mean``,
        ``nmse_max``, ``nmse_j1..``) and ``kind='tracking'`` rows (``joint_rmse``,
        ``task_rmse``, ``joint_max``, ``diverged_at``, and ``reference_path``: which
        held-out path was tracked, see :func:`_feasible_reference`).
    """
    # A pair's seed depends on its place in PAIRS only: running a pair alone gives its rows.
    pair_seeds = dict(zip(PAIRS, sub_seeds(seed, len(PAIRS)), strict=True))
    rows = []
    for pair in config.pairs:
        if pair not in PAIRS:
            raise ValueError(f"unknown pair {pair!r}; known: {', '.join(PAIRS)}")
        rows += _pair_rows(pair, config, pair_seeds[pair])
    return rows


# -- figures and claims, from saved rows -----------------------------------------------------
def _mean(rows, column, **where) -> float:
    values = [to_float(r.get(column)) for r in select(rows, **where)]
    values = [v for v in values if not math.isnan(v)]
    return float(np.mean(values)) if values else math.nan


def _curve(rows, pair, method, column="nmse_max"):
    sizes = sorted(
        {to_float(r["n_train"]) for r in select(rows, pair=pair, method=method, kind="nmse")}
    )
    return np.array(sizes), np.array(
        [_mean(rows, column, pair=pair, method=method, kind="nmse", n_train=_fmt(n)) for n in sizes]
    )


def _fmt(n: float) -> str:
    return str(int(n)) if float(n).is_integer() else str(n)


def figures(rows: list[dict], arts, out_dir: Path) -> list[Path]:
    """Per pair: worst-joint torque nMSE against target samples, every learner and transfer."""
    plt = pyplot()
    pairs = sorted({r["pair"] for r in rows})
    fig, axes = plt.subplots(1, len(pairs), figsize=(5.5 * len(pairs), 4.2), squeeze=False)
    for ax, pair in zip(axes[0], pairs, strict=True):
        methods = sorted(
            {
                r["method"]
                for r in select(rows, pair=pair, kind="nmse")
                if ":" in r["method"] and not r["method"].startswith("truth")
            }
        )
        for method in methods:
            xs, ys = _curve(rows, pair, method)
            ls = "-" if method.endswith(":none") else "--"
            ax.plot(xs, ys, ls, marker="o", ms=3, label=method)
        nominal = _mean(rows, "nmse_max", pair=pair, method="nominal", kind="nmse")
        ax.axhline(nominal, color="k", lw=1, label="nominal model")
        ax.axhline(0.05, color="tab:red", lw=0.8, ls=":", label="goal 0.05")
        ax.set(
            xscale="log",
            yscale="log",
            xlabel="target samples N",
            ylabel="worst-joint torque nMSE",
            title=pair,
        )
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=6, ncol=2)
    paths = [save_figure(fig, out_dir, "dynamics_nmse")]
    track = select(rows, kind="tracking")
    if track:
        fig, axes = plt.subplots(1, len(pairs), figsize=(5.5 * len(pairs), 4.2), squeeze=False)
        for ax, pair in zip(axes[0], pairs, strict=True):
            sub = select(track, pair=pair)
            names = [r["method"] for r in sub]
            # A diverged run (inf) draws no bar; its name stays on the axis.
            widths = [to_float(r["joint_rmse"]) for r in sub]
            ax.barh(names, [w if math.isfinite(w) else math.nan for w in widths])
            ax.set(xscale="log", xlabel="joint tracking RMSE (rad)", title=pair)
            ax.tick_params(axis="y", labelsize=6)
        paths.append(save_figure(fig, out_dir, "dynamics_tracking"))
    return paths


def uses_source(method: str) -> bool:
    """Whether a learner's method uses the source robot: transferred rows (``learner:mapping``)
    or the source's learned model as a feature (``source_feature:*``, even without rows)."""
    if ":" not in method or method.startswith("truth:"):
        return False
    learner, transfer = method.split(":", 1)
    return transfer != "none" or learner == "source_feature"


def samples_to_reach(rows, pair: str, method: str, level: float = 0.05) -> float:
    """Smallest N from which the worst joint's nMSE stays <= `level` (NaN if never)."""
    xs, ys = _curve(rows, pair, method)
    for i in range(len(xs)):
        if np.all(ys[i:] <= level):
            return float(xs[i])
    return math.nan


def claims(rows: list[dict], arts=None) -> list[Claim]:
    """The issue's goals, measured on the rows of each pair."""
    out = []
    for pair in sorted({r["pair"] for r in rows}):
        nom = _mean(rows, "nmse_mean", pair=pair, method="nominal", kind="nmse")
        out.append(
            Claim(
                f"{pair}: the nominal model is poor (issue: nMSE 0.79 on UR5 -> UR10)",
                f"nominal nMSE {nom:.3g} averaged over joints",
                None,
            )
        )
        methods = {
            r["method"]
            for r in select(rows, pair=pair, kind="nmse")
            if ":" in r["method"] and not r["method"].startswith("truth")
        }
        reach = {m: samples_to_reach(rows, pair, m) for m in methods}
        no_tr = {m: v for m, v in reach.items() if not uses_source(m)}
        tr = {m: v for m, v in reach.items() if uses_source(m)}
        best_tr = min(tr, key=lambda m: (math.isnan(tr[m]), tr[m]), default=None)
        best_nt = min(no_tr, key=lambda m: (math.isnan(no_tr[m]), no_tr[m]), default=None)
        if best_tr is None or best_nt is None:
            continue
        n_tr, n_nt = tr[best_tr], no_tr[best_nt]
        largest = max(to_float(r["n_train"]) for r in select(rows, pair=pair, method=best_tr))
        at_400 = {
            m: _mean(rows, "nmse_max", pair=pair, method=m, kind="nmse", n_train="400") for m in tr
        }
        best_400 = min(at_400, key=lambda m: (math.isnan(at_400[m]), at_400[m]))
        at_largest = {
            m: _mean(rows, "nmse_max", pair=pair, method=m, kind="nmse", n_train=_fmt(largest))
            for m in no_tr
        }
        nt_best = min(at_largest, key=lambda m: (math.isnan(at_largest[m]), at_largest[m]))
        best_nt_at_largest = f"{nt_best} {at_largest[nt_best]:.3g}"
        out.append(
            Claim(
                f"{pair}: with transfer, nMSE <= 0.05 on every joint with <= 400 target samples",
                (
                    f"{best_tr} from N = {n_tr:.0f}"
                    if not math.isnan(n_tr)
                    else "no transfer variant reaches it"
                )
                + (
                    f"; worst joint at N = 400: {best_400} {at_400[best_400]:.3g}"
                    if not math.isnan(at_400[best_400])
                    else ""
                ),
                None
                if math.isnan(n_tr) and largest < 400
                else bool(not math.isnan(n_tr) and n_tr <= 400),
            )
        )
        if math.isnan(n_nt):
            # No-transfer never got there: it needs more than the largest N run, so the
            # ratio is below n_tr / largest (decided only if that bound is <= 40 %).
            measured = (
                f"{best_tr}: N = {n_tr:.0f}" if not math.isnan(n_tr) else "no transfer variant"
            ) + (
                f"; no learner without transfer reaches 0.05 up to N = {largest:.0f} "
                f"(best there: {best_nt_at_largest})"
            )
            holds = None if math.isnan(n_tr) or n_tr > 0.4 * largest else True
        else:
            ratio = n_tr / n_nt if not math.isnan(n_tr) else math.inf
            measured = (
                f"{best_tr}: N = {n_tr:.0f}; best without transfer {best_nt}: "
                f"N = {n_nt:.0f} (ratio {ratio:.0%})"
            )
            holds = bool(ratio <= 0.4)
        out.append(
            Claim(
                f"{pair}: samples needed with transfer <= 40 % of the best no-transfer learner's",
                measured,
                holds,
            )
        )
        track = select(rows, pair=pair, kind="tracking")
        if track:
            nominal = _mean(track, "joint_rmse", method="nominal")
            transfer = {
                r["method"]: to_float(r["joint_rmse"]) for r in track if uses_source(r["method"])
            }
            none = {
                r["method"]: to_float(r["joint_rmse"])
                for r in track
                if ":" in r["method"] and not uses_source(r["method"])
            }
            if transfer:
                best = min(transfer, key=transfer.get)
                ratio = transfer[best] / nominal
                measured = (
                    f"{best}: {transfer[best]:.3g} rad vs nominal {nominal:.3g} rad "
                    f"(ratio {ratio:.2f})"
                )
                if none:
                    best_none = min(none, key=none.get)
                    measured += f"; best without transfer {best_none}: {none[best_none]:.3g} rad"
                diverged = sorted(
                    {r["method"] for r in track if to_float(r.get("diverged_at", -1)) >= 0}
                )
                if diverged:
                    measured += f"; unstable (diverged) with {', '.join(diverged)}"
                out.append(
                    Claim(
                        f"{pair}: closed-loop tracking RMSE with the transferred model "
                        "<= 1/3 of the nominal model's",
                        measured,
                        bool(ratio <= 1 / 3),
                    )
                )
        # The strongest no-transfer baseline: does transfer pay against it, size by size?
        base = "semiparametric:none"
        sizes = _curve(rows, pair, base)[0]
        if len(sizes) and tr:
            wins, cells = 0, []
            for n in sizes:
                b = _mean(rows, "nmse_max", pair=pair, method=base, kind="nmse", n_train=_fmt(n))
                vals = {
                    m: _mean(rows, "nmse_max", pair=pair, method=m, kind="nmse", n_train=_fmt(n))
                    for m in tr
                }
                m_best = min(vals, key=lambda m: (math.isnan(vals[m]), vals[m]))
                wins += int(vals[m_best] < b)
                cells.append(f"N={n:.0f}: {m_best} {vals[m_best]:.3g} vs {b:.3g}")
            out.append(
                Claim(
                    f"{pair}: transfer beats the semiparametric baseline (worst-joint nMSE)",
                    f"at {wins} of {len(sizes)} sizes; " + "; ".join(cells),
                    bool(wins == len(sizes)),
                )
            )
    return out
