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

The identified model (issue 26, :class:`~local_procrustes.models.identified.IdentifiedDynamics`:
Pinocchio's regressor on the target's description, friction, armature, a ridge towards
a prior, physically consistent) is trained on the target's own samples only:
``identified:none`` (the description as prior), ``identified:source`` (the source's
identified parameters on the matching bodies as prior, for a target without a
description), ``identified:source_cv`` (whichever of the two priors cross-validates
better); ``identified_gp:*`` adds a :class:`SubsetGP` residual trained on the target's
rows and, with transfer, the mapped rows weighted by ``transfer_weight`` times their
support (:func:`_support_weights`); ``identified_gp:source_cv`` puts the residual on the
gated ``identified:source_cv`` model (the target's rows only).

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
from scipy.spatial import cKDTree

from ..control import simulate_tracking
from ..excitation import paired_rows, split_rows, task_paths, track_path, tracked_rows
from ..mappings import make_mapping
from ..models import LWPR
from ..models.dynamics import RigidBodyModel, SemiparametricID, SubsetGP
from ..models.identified import IdentifiedDynamics
from ..robots.dynamics import ArmDynamics, typical_effects
from ..transfer import DEFAULT_MAPPING
from ._common import Claim, pyplot, save_figure, select, sub_seeds, to_float

NAME = "dynamics"
RUN_COST = 800
"""CPU seconds of one run at paper scale, roughly (the runner starts the costliest first):
5 runs took 34 min wall on 2 workers with every learner (2026-12-22)."""
PAIRS = {"ur5_ur10": ("ur5", "ur10"), "panda_ur5": ("panda", "ur5"), "ur3_ur10": ("ur3", "ur10")}
_REACH_SCALE = {"ur3_ur10": 0.5}
"""Path amplitudes of a pair relative to the config's: the UR3 (0.5 m reach) cannot track
0.3 m excursions, and both arms must track the same paths."""
ROW_KINDS = ("tau", "residual")
LEARNERS = ("lwpr", "gp", "semiparametric", "source_feature", "identified", "identified_gp")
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
        learners=("gp", "semiparametric", "identified", "identified_gp"),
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
        learners=("semiparametric", "source_feature", "lwpr", "identified", "identified_gp"),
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


def _subset_gp(config: Config, seed: int) -> SubsetGP:
    return SubsetGP(n_optimise=config.gp_optimise, n_active=config.gp_active, random_state=seed)


def _learner(name: str, config: Config, target: ArmDynamics, source_model, X, T, seed: int):
    gp = _subset_gp(config, seed)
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


@dataclass
class _PairData:
    """Everything one pair's rows are computed from (arms, rows, draws)."""

    pair: str
    source: ArmDynamics
    target: ArmDynamics
    scale: float
    seeds: list[int]
    Zs_pool: np.ndarray  # the source's rows on the paired paths
    Zt_pool: np.ndarray  # the target's rows paired with them
    Zs_all: np.ndarray  # the source's rows on all its paths
    Zt_own: np.ndarray  # the target's own rows on the source's paths (ground truth)
    X_test: np.ndarray
    T_test: np.ndarray
    perm: np.ndarray  # the order in which the paired rows enter the N samples
    transfer_idx: np.ndarray
    truth_idx: np.ndarray
    rng: np.random.Generator


def _pair_data(pair: str, config: Config, seed: int) -> _PairData:
    """Track the paths with both arms, pair the rows, hold out the test tasks, draw subsets."""
    seeds = sub_seeds(seed, 8)
    source, target = arms(
        pair, seeds[0], target_payload=config.target_payload, source_payload=config.source_payload
    )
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
    Zt_test, _ = tracked_rows(
        target, source_paths[: config.n_test_paths], rate=config.rate, noise=False
    )
    Zt_own, _ = tracked_rows(target, source_paths, rate=config.rate, random_state=seeds[4])
    rng = np.random.default_rng(seeds[5])
    perm = rng.permutation(len(Zt_pool))
    transfer_idx = rng.choice(len(Zs_all), min(config.n_transfer, len(Zs_all)), replace=False)
    truth_idx = rng.choice(len(Zt_own), min(config.n_truth, len(Zt_own)), replace=False)
    X_test, T_test = split_rows(Zt_test, target.n_joints)
    return _PairData(
        pair, source, target, scale, seeds, Zs_pool, Zt_pool, Zs_all, Zt_own,
        X_test, T_test, perm, transfer_idx, truth_idx, rng,
    )  # fmt: skip


def _source_models(d: _PairData, config: Config):
    """The source's learned model (the ``source_feature`` input, same DoF only) and its
    identified inertial parameters (the prior of ``identified:source``), or None each."""
    ns, nt = d.source.n_joints, d.target.n_joints
    Xs, Ts = split_rows(d.Zs_all, ns)
    source_model = source_params = None
    if "source_feature" in config.learners and ns == nt:
        idx = d.rng.choice(len(Xs), min(config.n_truth, len(Xs)), replace=False)
        source_model = SemiparametricID(
            RigidBodyModel(d.source), _subset_gp(config, d.seeds[6])
        ).fit(Xs[idx], Ts[idx])
    if "identified" in config.learners:
        idx = np.random.default_rng(d.seeds[7]).choice(
            len(Xs), min(config.n_truth, len(Xs)), replace=False
        )
        source_params = (
            IdentifiedDynamics(d.source.name, random_state=d.seeds[6])
            .fit(Xs[idx], Ts[idx])
            .parameters_
        )
    return source_model, source_params


def _matching_bodies(source_params: np.ndarray, target: ArmDynamics) -> np.ndarray:
    """The source's identified parameters on the target's bodies, matched from the tip.

    A 7-joint source gives its last six bodies to a 6-joint target; a shorter source
    leaves the target's first bodies at their description's values.
    """
    nb = target.n_joints
    src = source_params.reshape(-1, 10)
    own = IdentifiedDynamics(target.name).nominal_parameters().reshape(-1, 10)
    k = min(len(src), nb)
    out = own.copy()
    out[nb - k :] = src[len(src) - k :]
    return out.reshape(-1)


def _support_weights(pairs: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """How well the mapping's training pairs cover each transferred source row, in (0, 1].

    ``exp(-½ (d / r)²)`` of the distance ``d`` from a row to its nearest paired source
    row (columns scaled by the pairs' spread), with ``r`` the 0.99-quantile of the
    pairs' own nearest-neighbour distances: a row inside the pairs' cloud keeps its
    weight, one a few radii away counts for nothing (the mapping was not fitted there).
    PA has no support of its own, so every mapping gets this one.
    """
    scale = np.where(pairs.std(0) > 0, pairs.std(0), 1.0)
    tree = cKDTree(pairs / scale)
    own = tree.query(pairs / scale, k=2)[0][:, 1] if len(pairs) > 1 else np.ones(1)
    radius = max(float(np.quantile(own, 0.99)), 1e-12)
    distance = tree.query(rows / scale, k=1)[0]
    return np.exp(-0.5 * (distance / radius) ** 2)


def _transferred(d: _PairData, config: Config, views: dict, n: int, sel: np.ndarray) -> dict:
    """Each mapping's transferred rows at size `n`: name -> (X, T, mapping RMSE, support)."""
    ns, nt = d.source.n_joints, d.target.n_joints
    nominal = RigidBodyModel(d.target)
    rest = d.perm[n : n + 1000]
    out = {}
    for kind in config.row_kinds:
        src_rows, tgt_rows, src_all = views[kind]
        support = _support_weights(src_rows[sel, : 3 * ns], src_all[:, : 3 * ns])
        for m in config.mappings:
            mapping = _mapping(m, n, 4 * ns, 4 * nt, d.seeds[7])
            mapping.fit(src_rows[sel], tgt_rows[sel])
            X_h, T_h = split_rows(mapping.predict(src_all), nt)
            err = math.nan
            if len(rest):
                # Torque error (N m) on pairs the mapping has not seen.
                X_r, T_r = split_rows(mapping.predict(src_rows[rest]), nt)
                if kind == "residual":
                    T_r = T_r + nominal(X_r)
                err = float(np.sqrt(np.mean((T_r - d.Zt_pool[rest, 3 * nt :]) ** 2)))
            if kind == "residual":
                T_h = T_h + nominal(X_h)
            out[m if kind == "tau" else f"{m}_res"] = (X_h, T_h, err, support)
    return out


def _variants(learner: str, config: Config, X_t, T_t, transferred: dict) -> list[tuple]:
    """``(transfer, X, T, weights, mapping RMSE)`` a learner is trained on at one size.

    ``identified`` uses no transferred rows: its transfer variant ``source`` takes the
    source's identified parameters as the prior (a target without a description), and
    ``source_cv`` keeps whichever prior, the description's or the source's, has the
    lower cross-validated error on the target's own samples (the same folds: a gate that
    uses the source only where it helps, so that transfer does not lose). Every other
    learner gets the target's own rows alone (``none``) and with each mapping's rows,
    weighing ``transfer_weight`` of a target row, times their support for the identified
    model's GP residual.
    """
    out = [("none", X_t, T_t, None, math.nan)]
    if learner == "identified":
        return [*out, *((t, X_t, T_t, None, math.nan) for t in ("source", "source_cv"))]
    if learner == "identified_gp":
        # The gate of identified:source_cv under the residual too, so that this learner's
        # best with the source is never worse than its best without.
        out.append(("source_cv", X_t, T_t, None, math.nan))
    n = len(X_t)
    for m, (X_h, T_h, err, support) in transferred.items():
        w_h = np.full(len(X_h), config.transfer_weight)
        if learner == "identified_gp":
            # Rows the mapping does not cover would teach the residual the mapping's error.
            w_h = w_h * np.maximum(support, 1e-6)
        w = np.r_[np.ones(n), w_h]
        out.append((m, np.vstack([X_t, X_h]), np.vstack([T_t, T_h]), w, err))
    return out


def _fit_variant(learner, transfer, config, d, models, X, T, w, X_own, T_own):
    """The fitted model of one learner and variant (`X_own`: the target's own rows).

    The identified model of the target's own rows is fitted once a size and prior and
    shared by the variants (``models[2]`` caches it).
    """
    source_model, source_params, cache = models
    seed = d.seeds[6]
    if learner == "identified" and transfer == "source_cv":
        own, src = (
            _fit_variant(learner, t, config, d, models, X, T, w, X_own, T_own)
            for t in ("none", "source")
        )
        return src if src.cv_errors_.min() < own.cv_errors_.min() else own
    if learner == "identified_gp" and transfer == "source_cv":
        gated = _fit_variant("identified", "source_cv", config, d, models, X, T, w, X_own, T_own)
        return _fit(SemiparametricID(gated, _subset_gp(config, seed)), X, T, w)
    if learner in ("identified", "identified_gp"):
        key = (len(X_own), X_own[0].tobytes(), transfer == "source")
        if key not in cache:
            prior = None
            if transfer == "source":
                prior = _matching_bodies(source_params, d.target)
            ident = IdentifiedDynamics(d.target.name, prior=prior, random_state=seed)
            cache[key] = ident.fit(X_own, T_own)
        ident = cache[key]
        if learner == "identified":
            return ident
        model = SemiparametricID(ident, _subset_gp(config, seed))
        return _fit(model, X, T, w)
    model = _learner(learner, config, d.target, source_model, X, T, seed)
    return _fit(model, X, T, w)


def _pair_rows(pair: str, config: Config, seed: int) -> list[dict]:
    check_kinds = sorted(set(config.row_kinds) - set(ROW_KINDS))
    if check_kinds:
        raise ValueError(f"unknown row kinds {check_kinds}; known: {ROW_KINDS}")
    d = _pair_data(pair, config, seed)
    ns, nt = d.source.n_joints, d.target.n_joints
    nominal = RigidBodyModel(d.target)
    rows = [_score_row(pair, "nominal", "nominal", "none", 0, _nmse(nominal(d.X_test), d.T_test))]
    models = (*_source_models(d, config), {})
    learners = [
        name for name in config.learners if name != "source_feature" or models[0] is not None
    ]
    source_nominal = RigidBodyModel(d.source)
    src_all = d.Zs_all[d.transfer_idx]
    views = {
        "tau": (d.Zs_pool, d.Zt_pool, src_all),
        "residual": (
            _residual_rows(d.Zs_pool, source_nominal, ns),
            _residual_rows(d.Zt_pool, nominal, nt),
            _residual_rows(src_all, source_nominal, ns),
        ),
    }
    control_models: dict[str, object] = {}
    for n in config.sizes:
        n = min(n, len(d.perm))
        sel = d.perm[:n]
        X_t, T_t = split_rows(d.Zt_pool[sel], nt)
        transferred = _transferred(d, config, views, n, sel)
        for learner in learners:
            for transfer, X, T, w, err in _variants(learner, config, X_t, T_t, transferred):
                model = _fit_variant(learner, transfer, config, d, models, X, T, w, X_t, T_t)
                method = f"{learner}:{transfer}"
                nmse = _nmse(model.predict(d.X_test), d.T_test)
                rows.append(_score_row(pair, method, learner, transfer, n, nmse, mapping_rmse=err))
                if n == config.control_size:
                    control_models[method] = model
    rows += _truth_rows(d, config, learners, models)
    if control_models:
        reference, path_index = _feasible_reference(config, d.target, d.scale, d.seeds[1])
        if reference is not None:
            rows += [
                {**row, "reference_path": path_index}
                for row in _tracking_rows(
                    pair, config, d.target, reference, nominal, control_models
                )
            ]
    return rows


def _truth_rows(d: _PairData, config: Config, learners, models) -> list[dict]:
    """Each learner on ``n_truth`` of the target's own rows on all the source's paths."""
    X_own, T_own = split_rows(d.Zt_own[d.truth_idx], d.target.n_joints)
    rows = []
    for learner in learners:
        model = _fit_variant(learner, "none", config, d, models, X_own, T_own, None, X_own, T_own)
        nmse = _nmse(model.predict(d.X_test), d.T_test)
        rows.append(_score_row(d.pair, f"truth:{learner}", learner, "truth", len(X_own), nmse))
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


TODAY_BEST_TRACKING = {"ur5_ur10": 0.028, "panda_ur5": 0.0059, "ur3_ur10": 0.0029}
"""Closed-loop joint RMSE (rad) of the best learner before the identified model (issue 26)."""
IDENTIFIED_GOALS = {100: 0.01, 400: 0.005}
"""Worst-joint nMSE the best model must reach at these N (issue 26)."""


def _argmin(values: dict):
    """The key of the smallest non-NaN value; the first key if all are NaN; None if empty."""
    finite = {k: v for k, v in values.items() if not math.isnan(v)}
    if finite:
        return min(finite, key=finite.get)
    return next(iter(values), None)


def _at(rows, pair: str, method: str, n: float, column: str = "nmse_max") -> float:
    return _mean(rows, column, pair=pair, method=method, kind="nmse", n_train=_fmt(n))


def _learned_methods(rows, pair: str) -> set[str]:
    return {
        r["method"]
        for r in select(rows, pair=pair, kind="nmse")
        if ":" in r["method"] and not r["method"].startswith("truth")
    }


def _nominal_claim(rows, pair: str) -> Claim:
    nom = _mean(rows, "nmse_mean", pair=pair, method="nominal", kind="nmse")
    return Claim(
        f"{pair}: the nominal model is poor (issue: nMSE 0.79 on UR5 -> UR10)",
        f"nominal nMSE {nom:.3g} averaged over joints",
        None,
    )


def _reach_claims(rows, pair: str, methods: set[str]) -> list[Claim]:
    """nMSE <= 0.05 with <= 400 samples with transfer; samples <= 40 % of no transfer's."""
    reach = {m: samples_to_reach(rows, pair, m) for m in sorted(methods)}
    tr = {m: v for m, v in reach.items() if uses_source(m)}
    no_tr = {m: v for m, v in reach.items() if not uses_source(m)}
    best_tr, best_nt = _argmin(tr), _argmin(no_tr)
    if best_tr is None or best_nt is None:
        return []
    n_tr, n_nt = tr[best_tr], no_tr[best_nt]
    largest = max(
        to_float(r["n_train"]) for r in select(rows, pair=pair, method=best_tr, kind="nmse")
    )
    at_400 = {m: _at(rows, pair, m, 400) for m in tr}
    best_400 = _argmin(at_400)
    reached = f"{best_tr} from N = {n_tr:.0f}" if not math.isnan(n_tr) else "none reaches it"
    if not math.isnan(at_400[best_400]):
        reached += f"; worst joint at N = 400: {best_400} {at_400[best_400]:.3g}"
    out = [
        Claim(
            f"{pair}: with transfer, nMSE <= 0.05 on every joint with <= 400 target samples",
            reached,
            None
            if math.isnan(n_tr) and largest < 400
            else bool(not math.isnan(n_tr) and n_tr <= 400),
        )
    ]
    if math.isnan(n_nt):
        # No-transfer never got there: it needs more than the largest N run, so the ratio
        # is below n_tr / largest (decided only if that bound is <= 40 %).
        at_largest = {m: _at(rows, pair, m, largest) for m in no_tr}
        nt_best = _argmin(at_largest)
        measured = (
            f"{best_tr}: N = {n_tr:.0f}" if not math.isnan(n_tr) else "no transfer variant"
        ) + (
            f"; no learner without transfer reaches 0.05 up to N = {largest:.0f} "
            f"(best there: {nt_best} {at_largest[nt_best]:.3g})"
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
    return out


def _tracking_claims(rows, pair: str) -> list[Claim]:
    """Closed loop: the best transferred model <= 1/3 of nominal's RMSE; the best model
    <= 0.1x the best before the identified model (:data:`TODAY_BEST_TRACKING`); each
    method's joint RMSE is its median over the runs (issue 26 states its goals so)."""
    track = select(rows, pair=pair, kind="tracking")
    if not track:
        return []
    # The median over runs per method (a dict of the rows would keep the last run's only).
    by_method: dict[str, list[float]] = {}
    for r in track:
        value = to_float(r["joint_rmse"])
        if not math.isnan(value):
            by_method.setdefault(r["method"], []).append(value)
    joint = {m: float(np.median(v)) for m, v in by_method.items()}
    nominal = joint.get("nominal", math.nan)
    transfer = {m: v for m, v in joint.items() if uses_source(m)}
    none = {m: v for m, v in joint.items() if ":" in m and not uses_source(m)}
    out = []
    diverged = sorted({r["method"] for r in track if to_float(r.get("diverged_at", -1)) >= 0})
    if transfer:
        best = _argmin(transfer)
        ratio = transfer[best] / nominal
        measured = (
            f"{best}: {transfer[best]:.3g} rad vs nominal {nominal:.3g} rad (ratio {ratio:.2f})"
        )
        if none:
            best_none = _argmin(none)
            measured += f"; best without transfer {best_none}: {none[best_none]:.3g} rad"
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
    learned = {**transfer, **none}
    if learned and pair in TODAY_BEST_TRACKING:
        best = _argmin(learned)
        limit = 0.1 * TODAY_BEST_TRACKING[pair]
        out.append(
            Claim(
                f"{pair}: closed-loop joint RMSE of the best model <= 0.1x the best before the "
                f"identified model ({TODAY_BEST_TRACKING[pair]:.2g} rad)",
                f"{best}: {learned[best]:.3g} rad (limit {limit:.2g})",
                None if math.isnan(learned[best]) else bool(learned[best] <= limit),
            )
        )
    return out


def _baseline_claim(rows, pair: str, methods: set[str]) -> list[Claim]:
    """Transfer beats the semiparametric baseline (no transfer) at every size."""
    base = "semiparametric:none"
    tr = sorted(m for m in methods if uses_source(m))
    sizes = _curve(rows, pair, base)[0]
    if not len(sizes) or not tr:
        return []
    wins, cells = 0, []
    for n in sizes:
        b = _at(rows, pair, base, n)
        vals = {m: _at(rows, pair, m, n) for m in tr}
        m_best = _argmin(vals)
        wins += int(vals[m_best] < b)
        cells.append(f"N={n:.0f}: {m_best} {vals[m_best]:.3g} vs {b:.3g}")
    return [
        Claim(
            f"{pair}: transfer beats the semiparametric baseline (worst-joint nMSE)",
            f"at {wins} of {len(sizes)} sizes; " + "; ".join(cells),
            bool(wins == len(sizes)),
        )
    ]


def _sizes(rows, pair: str, methods) -> list[float]:
    return sorted(
        {
            to_float(r["n_train"])
            for r in select(rows, pair=pair, kind="nmse")
            if r["method"] in methods
        }
    )


def _identified_claims(rows, pair: str, methods: set[str]) -> list[Claim]:
    """Issue 26: the best model's worst joint at N = 100 and 400; transfer never loses."""
    out = []
    for n, goal in IDENTIFIED_GOALS.items():
        vals = {m: _at(rows, pair, m, n) for m in sorted(methods)}
        best = _argmin(vals)
        if best is None or math.isnan(vals[best]):
            continue
        out.append(
            Claim(
                f"{pair}: worst-joint nMSE <= {goal:g} at N = {n} (best model)",
                f"{best}: {vals[best]:.3g}",
                bool(vals[best] <= goal),
            )
        )
    tr = sorted(m for m in methods if uses_source(m))
    no_tr = sorted(m for m in methods if not uses_source(m))
    if tr and no_tr:
        losses, cells = [], []
        for n in _sizes(rows, pair, methods):
            with_t = {m: _at(rows, pair, m, n) for m in tr}
            without = {m: _at(rows, pair, m, n) for m in no_tr}
            bt, bn = _argmin(with_t), _argmin(without)
            if math.isnan(with_t[bt]) or math.isnan(without[bn]):
                continue
            cells.append(f"N={n:.0f}: {bt} {with_t[bt]:.3g} vs {bn} {without[bn]:.3g}")
            if with_t[bt] > without[bn]:
                losses.append(f"{n:.0f}")
        if cells:
            out.append(
                Claim(
                    f"{pair}: transfer never worse than no transfer, best model at every N",
                    ("; ".join(cells)) + (f"; loses at N = {', '.join(losses)}" if losses else ""),
                    not losses,
                )
            )
    return out


def claims(rows: list[dict], arts=None) -> list[Claim]:
    """The issues' goals (12 and 26), measured on the rows of each pair."""
    out = []
    for pair in sorted({r["pair"] for r in rows}):
        methods = _learned_methods(rows, pair)
        out.append(_nominal_claim(rows, pair))
        out += _reach_claims(rows, pair, methods)
        out += _identified_claims(rows, pair, methods)
        out += _tracking_claims(rows, pair)
        out += _baseline_claim(rows, pair, methods)
    return out
