"""Pairs without supervision (issue 14): mappings fitted on found pairs against true pairs.

The paper assumes the correspondences are given (Sec. II, Sec. V: "an
algorithm that automatically finds correspondences would remove the need for
human supervision"). Here two logs are recorded separately, one per robot,
and :mod:`local_procrustes.correspondence` finds the pairs; PA, LPA and a
GP-corrected map (``Config.mappings``) are fitted on them and on baseline
pairs with the same number of rows (below), and every map is scored on
held-out points with their true images.

Setups: the paper's 2-link arms (Sec. IV-A, 0.3/0.25 -> 0.6/0.2 m), its
3-DoF arms (Sec. IV-B, same links) and UR5 -> UR10 (example-robot-data
descriptions, or the vendor DH tables without that extra). Ways of pairing:

- ``time``: the same task logged at other speeds. 2-link and 3-DoF: both arms
  run one smooth random joint-space motion, DTW on the joint angles; UR5 ->
  UR10: both track 70 % of a circle in their shared workspace (IK), DTW on the
  end-effector positions; each sample of the sparser log is then paired with
  the nearest sample of the denser one near the DTW path (``time_refine``), and
  matched to a fractional row of it (a local quintic; ``time_interpolate``): the
  mappings are fitted on every column of the denser log interpolated there.
  The target log runs at a varying speed (±50 %), pauses twice (5 % of its
  time each), has 1.3x the samples, starts 10 % of the task later and the
  source log ends 10 % earlier. Held-out points: the task's own path (the map
  is only asked to hold there).
- ``task``: both logs visited the same N positions (``workspace_pairs``,
  target by IK; 3-DoF: the arms of Sec. IV-C, 0.4/0.4 -> 0.3/0.6 m with
  θ3 in [-π/2, 0], because those of Sec. IV-B share no end-effector
  position), each log also holds 0.25 N rows of its own at positions the
  other never visited, and each is shuffled. Pairing on the end-effector
  positions (tolerance ``max(5 σ sqrt(2 m), 1 mm)`` for noise σ). Held-out
  points: other workspace pairs.
- ``unpaired``: independent clouds: N source rows at uniform joint angles,
  N target rows at other uniform joint angles. The oracle pairs each source
  row with the target row nearest to its true image (per-column
  standardised rows). Held-out points: joint-space pairs.

Baselines (``kind``), each with as many pairs as were found:

- ``true``: exact pairs. ``time``: source rows inside the target's span, each
  with the target arm's row at the source row's own instant of the task (a
  sample the target log does not hold; noise drawn afresh); ``task``: the
  planted partners; ``unpaired``: each source row with its true image.
- ``oracle``: the best pairing of the *logged* rows. ``time``: the same
  source rows, each with the logged target row nearest in task time (what a
  perfect alignment could pick: up to half a target sample away);
  ``unpaired``: each source row with the target row nearest to its true
  image. Two logs sampled at different instants hold no exact pair, so
  without noise ``found / true`` measures the sampling, ``found / oracle``
  the pairing.

Noise: Gaussian, ``noise`` metres on positions and radians on angles, on
every logged value (the held-out points are exact).
Columns: ``mapping_rmse`` (all target columns), ``mapping_rmse_x``
(end effector), ``share_correct`` (found pairs whose target row lies within
``tol`` of the true image of the source row, end-effector distance; for
``task`` the planted partner itself), ``pair_seconds`` (wall clock of the
pairing; the one column the seed does not decide), ``ambiguous`` (``unpaired``: 1 when
another alignment fits the clouds as well and maps them differently), ``arms`` (``paper``:
the paper's arms; ``urdf``: the UR5/UR10 descriptions of example-robot-data; ``dh``: their
vendor DH tables, used with a warning when the descriptions cannot be loaded).
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np
from scipy.spatial import cKDTree

from ..correspondence import pair_by_task_space, pair_by_time, pair_unpaired
from ..datasets import paired_samples, workspace_pairs, workspace_samples
from ..mappings import make_mapping
from ..robots import KinematicChain, arm_3dof, planar_2link, ur5, ur10
from ._common import Claim, pyplot, save_figure, select, sub_seeds, to_float

NAME = "correspondence"
RUN_COST = 250
"""CPU seconds of one run at paper scale, roughly (the runner starts the costliest first)."""

SUMMARY_COLUMNS = ("mapping_rmse", "mapping_rmse_x", "share_correct", "pair_seconds")


@dataclass(frozen=True)
class Config:
    """Settings of the correspondence experiment."""

    n_runs: int = 5
    setups: tuple[str, ...] = ("twolink", "threedof", "ur5_ur10")
    pairings: tuple[str, ...] = ("time", "task", "unpaired")
    sizes: tuple[int, ...] = (250, 1000, 10_000)
    """Rows of the source log (the target log of ``time`` has 1.3x as many)."""
    unpaired_sizes: tuple[int, ...] = (1000, 10_000)
    """Sizes at which ``unpaired`` runs (its cost at small N is dominated by its fixed parts)."""
    noises: tuple[float, ...] = (0.0, 0.001)
    mappings: tuple[str, ...] = ("pa", "lpa", "gp")
    """Mappings fitted on every set of pairs: ``pa``, ``lpa`` (the paper's settings of the
    setup), ``gp`` (:class:`~local_procrustes.mappings.LocalGPMapping`, identity base when
    the widths agree) and ``auto`` (:class:`~local_procrustes.mappings.AutoMapping`)."""
    unpaired_stages: tuple[str, ...] = ("pa", "lpa")
    """Refinement stages of ``unpaired`` (names as in `mappings`; ``lpa`` is coarse:
    clusters of at least a tenth of the rows)."""
    unpaired_fit_matches: str = "all"
    """``fit_matches`` of :func:`~local_procrustes.correspondence.pair_unpaired`."""
    n_eval: int = 2000
    tol: float = 0.01
    """End-effector distance (m) within which a found pair counts as correct."""
    c_min: float = 1e-3
    cluster_error: str = "rmse"
    time_refine: bool = True
    """``refine`` of :func:`~local_procrustes.correspondence.pair_by_time` (False: the
    mutual-best cells of the DTW path)."""
    time_interpolate: bool = True
    """``interpolate`` of :func:`~local_procrustes.correspondence.pair_by_time`: fit on the
    rows interpolated at the sub-sample positions (False: the logged rows)."""
    time_min_confidence: float = 0.0
    """Keep only the DTW pairs of at least this confidence (0: all mutual-best pairs)."""


SCALES = {
    "paper": Config(),
    "quick": Config(n_runs=2, sizes=(250, 1000), unpaired_sizes=(1000,)),
    "tiny": Config(
        n_runs=1,
        setups=("twolink",),
        sizes=(150,),
        unpaired_sizes=(150,),
        noises=(0.0,),
        n_eval=300,
    ),
}

# LPA settings of the paper per setup (Sec. IV-A: latent 3, N_min 7; IV-B: no PCA, N_min 10).
_LPA = {"twolink": (3, 7), "threedof": (None, 10), "ur5_ur10": (None, None)}
# Target log of `time`: samples per source sample, late start, early end of the source.
_RATE, _LATE, _EARLY = 1.3, 0.1, 0.1


class _Arms(NamedTuple):
    """The two arms of a setup and where they come from (the rows' ``arms`` column)."""

    source: KinematicChain
    target: KinematicChain
    kind: str
    """``paper``: the paper's arms; ``urdf``: example-robot-data's descriptions;
    ``dh``: the vendor DH tables (:func:`~local_procrustes.robots.ur5`), used when the
    descriptions cannot be loaded."""


def _arms(setup: str) -> _Arms:
    if setup == "twolink":
        return _Arms(planar_2link(0.3, 0.25), planar_2link(0.6, 0.2), "paper")
    if setup == "threedof":
        return _Arms(arm_3dof(0.3, 0.25), arm_3dof(0.6, 0.2), "paper")
    if setup == "ur5_ur10":
        try:
            from ..robots import load_description

            return _Arms(load_description("ur5"), load_description("ur10"), "urdf")
        except (ImportError, OSError, ValueError) as err:
            # Another model of the arms, so other numbers: never silently. The rows say which
            # arms they measured, and the run warns.
            warnings.warn(
                "correspondence experiment, setup 'ur5_ur10': the UR5/UR10 robot "
                f"descriptions could not be loaded ({type(err).__name__}: {err}); using the "
                "vendor DH tables ur5()/ur10() instead (rows: arms='dh')",
                RuntimeWarning,
                stacklevel=2,
            )
            return _Arms(ur5(), ur10(), "dh")
    raise ValueError(f"unknown setup {setup!r}; known: {sorted(_LPA)}")


def _shared_workspace_3dof():
    """The 3-DoF arms of Sec. IV-C (0.4/0.4 -> 0.3/0.6 m, θ3 in [-π/2, 0]).

    Those of Sec. IV-B share no end-effector position at all (reach 0.39–0.55 m
    against 0.63–0.80 m), so pairing them by task space finds nothing.
    """
    limits = ((-math.pi / 2, math.pi / 2), (0.0, math.pi / 2), (-math.pi / 2, 0.0))
    return arm_3dof(0.4, 0.4, limits=limits), arm_3dof(0.3, 0.6, limits=limits)


def _mapping(name: str, setup: str, config: Config, n_pairs: int, seed: int):
    """A registered mapping; LPA with this experiment's settings of `setup`."""
    if name != "lpa":
        return make_mapping(name, random_state=seed)
    latent, n_min = _LPA[setup]
    if latent is not None and latent > n_pairs:
        latent = None
    return make_mapping(
        "lpa",
        latent_dim=latent,
        n_min=n_min,
        c_min=config.c_min,
        cluster_error=config.cluster_error,
        random_state=seed,
    )


def _rows(arm, q: np.ndarray) -> np.ndarray:
    return np.hstack([q, arm.fk(q)])


def _noisy(Z: np.ndarray, noise: float, rng) -> np.ndarray:
    return Z + rng.normal(scale=noise, size=Z.shape) if noise > 0 else Z.copy()


# -- the task of `time`: a path parameter s in [0, 1] -> joint angles of both arms -------------


class _Task:
    """Joint angles of both arms at any point s in [0, 1] of one task."""

    def __init__(self, setup: str, source, target, rng) -> None:
        self.source, self.target = source, target
        if setup == "ur5_ur10":
            # Both arms track 70 % of one circle in their shared workspace (a whole circle
            # is periodic: DTW could not tell its start from its end); angles between the
            # tracked points are interpolated (4000 points: 1e-7 m off the circle).
            traj = workspace_samples(source, target, 4000, "circle", random_state=rng)
            arc = int(0.7 * traj.q_source.shape[0])
            self.grid = np.linspace(0.0, 1.0, arc)
            self.q_s, self.q_t = traj.q_source[:arc], traj.q_target[:arc]
            self.signal = "x"
        else:
            # One smooth random joint-space motion for both arms: three sinusoids a joint.
            k = source.n_joints
            self.freq = rng.uniform(0.5, 2.5, size=(3, k))
            self.phase = rng.uniform(0, 2 * np.pi, size=(3, k))
            self.amp = rng.uniform(0.5, 1.0, size=(3, k))
            self.signal = "theta"
            self.grid = None

    def angles(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self.grid is not None:
            q_s = np.column_stack(
                [np.interp(s, self.grid, self.q_s[:, c]) for c in range(self.q_s.shape[1])]
            )
            q_t = np.column_stack(
                [np.interp(s, self.grid, self.q_t[:, c]) for c in range(self.q_t.shape[1])]
            )
            return q_s, q_t
        wave = np.sum(
            self.amp[None] * np.sin(2 * np.pi * self.freq[None] * s[:, None, None] + self.phase),
            axis=1,
        ) / self.amp.sum(axis=0)
        limits = self.source.limits
        low, high = limits[:, 0], limits[:, 1]
        q = low + (high - low) * (0.5 + 0.45 * wave)
        return q, q.copy()


def _warp(n: int, rng) -> np.ndarray:
    """Monotone path parameters of n target samples: varying speed and two pauses."""
    tau = np.linspace(0.0, 1.0, n)
    speed = 1.0 + 0.5 * np.sin(2 * np.pi * (2 * tau + rng.uniform()))
    for start in rng.uniform(0.1, 0.85, size=2):
        speed[(tau >= start) & (tau < start + 0.05)] = 0.0
    s = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(tau))])
    return s / s[-1]


# -- one setup, pairing, size and noise ----------------------------------------------------------


def _score(est, Z_eval_s, Z_eval_t, n_joints_t) -> tuple[float, float]:
    err = np.asarray(est.predict(Z_eval_s)).reshape(Z_eval_t.shape) - Z_eval_t
    return (
        float(np.sqrt(np.mean(np.sum(err**2, axis=1)))),
        float(np.sqrt(np.mean(np.sum(err[:, n_joints_t:] ** 2, axis=1)))),
    )


@dataclass
class _Paired:
    """What one way of pairing produced, and what the mappings fitted on it are scored on."""

    found: object
    """The :class:`~local_procrustes.correspondence.Correspondences` found."""
    seconds: float
    correct: np.ndarray
    """Per found pair: whether it is correct (module docstring, ``share_correct``)."""
    found_pairs: tuple[np.ndarray, np.ndarray]
    refs: dict[str, tuple[np.ndarray, np.ndarray]]
    """The baseline pairs by ``kind``: ``true`` and (not ``task``) ``oracle``."""
    evaluation: tuple[np.ndarray, np.ndarray]
    """Held-out source rows and their true images."""
    n_joints_target: int
    info: dict = field(default_factory=dict)
    """Extra columns of the rows."""


def _pair_time(setup, n, noise, config, source, target, rng) -> _Paired:
    """Two logs of one task at other speeds, paired by DTW (module docstring, ``time``)."""
    task = _Task(setup, source, target, rng)
    s_src = np.linspace(0.0, 1.0 - _EARLY, n)
    s_tgt = _LATE + (1.0 - _LATE) * _warp(round(_RATE * n), rng)
    qs, _ = task.angles(s_src)
    _, qt = task.angles(s_tgt)
    Zs, Zt = _rows(source, qs), _rows(target, qt)
    Ls, Lt = _noisy(Zs, noise, rng), _noisy(Zt, noise, rng)
    cols_s = slice(0, source.n_joints) if task.signal == "theta" else slice(source.n_joints, None)
    cols_t = slice(0, target.n_joints) if task.signal == "theta" else slice(target.n_joints, None)
    t0 = time.perf_counter()
    found = pair_by_time(
        Ls[:, cols_s],
        Lt[:, cols_t],
        refine=config.time_refine,
        interpolate=config.time_interpolate,
    )
    seconds = time.perf_counter() - t0
    if config.time_min_confidence > 0:
        found = found.select(config.time_min_confidence)
    _, q_true = task.angles(s_src[found.source_index])
    image = target.fk(q_true)
    correct = np.linalg.norm(Zt[found.target_index, target.n_joints :] - image, axis=1)
    correct = correct <= config.tol
    # True pairs: as many source rows inside the target's span, with their exact partners.
    inside = np.flatnonzero(s_src >= _LATE)
    pick = rng.choice(inside, size=min(len(found), inside.size), replace=False)
    _, q_pick = task.angles(s_src[pick])
    true_s = Ls[pick]
    true_t = _noisy(_rows(target, q_pick), noise, rng)
    s_eval = rng.uniform(_LATE, 1.0 - _EARLY, size=config.n_eval)
    qe_s, qe_t = task.angles(s_eval)
    evaluation = (_rows(source, qe_s), _rows(target, qe_t))
    found_pairs = found.take(Ls, Lt)
    # Oracle: the same source rows, each with the logged target row nearest to it in
    # task time (the best any pairing of the logged rows can do; "true" pairs are
    # exact, sampled at the source's own instants, which no logged row is).
    near = np.clip(np.searchsorted(s_tgt, s_src[pick]), 1, s_tgt.size - 1)
    near -= np.abs(s_tgt[near - 1] - s_src[pick]) < np.abs(s_tgt[near] - s_src[pick])
    refs = {"true": (true_s, true_t), "oracle": (true_s, Lt[near])}
    return _Paired(found, seconds, correct, found_pairs, refs, evaluation, target.n_joints)


def _pair_task(setup, n, noise, config, source, target, rng) -> _Paired:
    """Two shuffled logs sharing N positions, paired on them (module docstring, ``task``)."""
    m = source.n_outputs  # of the setup's arms (the shared-workspace 3-DoF arms have as many)
    if setup == "threedof":
        source, target = _shared_workspace_3dof()
    wp = workspace_pairs(source, target, n, random_state=rng)
    n_extra = n // 4
    Zs = np.vstack([wp.Z_source, _rows(source, source.sample(n_extra, rng))])
    Zt = np.vstack([wp.Z_target, _rows(target, target.sample(n_extra, rng))])
    perm_s, perm_t = rng.permutation(Zs.shape[0]), rng.permutation(Zt.shape[0])
    Zs, Zt = Zs[perm_s], Zt[perm_t]
    partner = np.full(Zs.shape[0], -1)  # planted partner of each shuffled source row
    inv_t = np.argsort(perm_t)
    planted = perm_s < wp.Z_source.shape[0]
    partner[planted] = inv_t[perm_s[planted]]
    Ls, Lt = _noisy(Zs, noise, rng), _noisy(Zt, noise, rng)
    tol = max(5.0 * noise * math.sqrt(2 * m), 1e-3)
    t0 = time.perf_counter()
    found = pair_by_task_space(Ls[:, source.n_joints :], Lt[:, target.n_joints :], tol)
    seconds = time.perf_counter() - t0
    correct = partner[found.source_index] == found.target_index
    rows_planted = np.flatnonzero(planted)
    pick = rng.choice(rows_planted, size=min(len(found), rows_planted.size), replace=False)
    refs = {"true": (Ls[pick], Lt[partner[pick]])}
    ev = workspace_pairs(source, target, config.n_eval, random_state=rng)
    return _Paired(
        found,
        seconds,
        correct,
        found.take(Ls, Lt),
        refs,
        (ev.Z_source, ev.Z_target),
        target.n_joints,
        {"tol_pairing": tol},
    )


def _pair_unpaired(setup, n, noise, config, source, target, rng, seed) -> _Paired:
    """Two independent clouds, paired from their shapes (module docstring, ``unpaired``)."""
    Zs, Zs_image = paired_samples(source, target, n, random_state=rng)
    Zt = _rows(target, target.sample(n, rng))
    Ls, Lt = _noisy(Zs, noise, rng), _noisy(Zt, noise, rng)
    latent, n_min = _LPA[setup]
    stages = [_mapping(name, setup, config, n, seed) for name in config.unpaired_stages]
    for name, est in zip(config.unpaired_stages, stages, strict=True):
        if name == "lpa":  # coarse: finer clusters fit the matching noise and drift
            est.set_params(n_min=max(n_min or 0, n // 10), latent_dim=latent)
    t0 = time.perf_counter()
    found = pair_unpaired(
        Ls,
        Lt,
        mappings=stages,
        fit_matches=config.unpaired_fit_matches,
        random_state=seed,
    )
    seconds = time.perf_counter() - t0
    scale = Lt.std(axis=0)
    scale[scale <= 0] = 1.0
    _, oracle = cKDTree(Lt / scale).query(Zs_image / scale)
    image = Zs_image[found.source_index, target.n_joints :]
    correct = np.linalg.norm(Zt[found.target_index, target.n_joints :] - image, axis=1)
    correct = correct <= config.tol
    oracle_ok = np.linalg.norm(
        Zt[oracle, target.n_joints :] - Zs_image[:, target.n_joints :], axis=1
    )
    refs = {
        "true": (Ls, _noisy(Zs_image, noise, rng)),
        "oracle": (Ls, Lt[oracle]),
    }
    evaluation = paired_samples(source, target, config.n_eval, random_state=rng)
    info = {
        "oracle_share_correct": float(np.mean(oracle_ok <= config.tol)),
        "stage_iterations": ";".join(str(st["iterations"]) for st in found.info["stages"]),
        # 1: another alignment fits as well and maps differently (a symmetry the clouds
        # cannot break; pair_unpaired's docs).
        "ambiguous": float(bool(found.info["ambiguous"])),
    }
    return _Paired(
        found,
        seconds,
        correct,
        found.take(Ls, Lt),
        refs,
        tuple(evaluation),
        target.n_joints,
        info,
    )


def _scored_rows(paired: _Paired, common: dict, pairing, setup, config, seed) -> list[dict]:
    """One row per mapping and kind of pairs: the mapping fitted on them, scored held out."""
    Ze_s, Ze_t = paired.evaluation
    rows = []
    for mapping in config.mappings:
        for kind, (S, T) in [("found", paired.found_pairs), *paired.refs.items()]:
            est = _mapping(mapping, setup, config, S.shape[0], seed).fit(S, T)
            rmse, rmse_x = _score(est, Ze_s, Ze_t, paired.n_joints_target)
            rows.append(
                {
                    "method": f"{pairing}/{kind}/{mapping}",
                    **common,
                    "kind": kind,
                    "mapping": mapping,
                    "mapping_rmse": rmse,
                    "mapping_rmse_x": rmse_x,
                }
            )
    return rows


def _case(setup, pairing, n, noise, config, arms: _Arms, seed) -> list[dict]:
    """The rows of one setup, way of pairing, size and noise level."""
    rng = np.random.default_rng(seed)
    if pairing == "time":
        paired = _pair_time(setup, n, noise, config, arms.source, arms.target, rng)
    elif pairing == "task":
        paired = _pair_task(setup, n, noise, config, arms.source, arms.target, rng)
    else:
        paired = _pair_unpaired(setup, n, noise, config, arms.source, arms.target, rng, seed)
    found = paired.found
    common = {
        "setup": setup,
        "arms": arms.kind,
        "pairing": pairing,
        "n_train": n,
        "noise": noise,
        "n_pairs": len(found),
        "fraction_source": found.fraction_source,
        "fraction_target": found.fraction_target,
        "share_correct": float(np.mean(paired.correct)) if len(found) else math.nan,
        "pair_seconds": paired.seconds,
        **paired.info,
    }
    return _scored_rows(paired, common, pairing, setup, config, seed)


def run(config: Config, seed: int) -> list[dict]:
    """One run: every setup, way of pairing, size and noise level.

    Returns
    -------
    list of dict
        One row per (setup, pairing, size, noise, pairs used: ``found`` /
        ``true`` / ``oracle``, mapping); ``method`` is ``pairing/kind/mapping``.
    """
    cases = [
        (setup, pairing, n, noise)
        for setup in config.setups
        for pairing in config.pairings
        for n in (config.unpaired_sizes if pairing == "unpaired" else config.sizes)
        for noise in config.noises
    ]
    seeds = sub_seeds(seed, len(cases))
    arms = {setup: _arms(setup) for setup in config.setups}
    rows = []
    for (setup, pairing, n, noise), case_seed in zip(cases, seeds, strict=True):
        rows += _case(setup, pairing, n, noise, config, arms[setup], case_seed)
    return rows


# -- ratios, figures, claims ---------------------------------------------------------------------


def _mean(rows, column: str, **where) -> float:
    values = [to_float(r.get(column)) for r in select(rows, **where)]
    values = [v for v in values if not math.isnan(v)]
    return float(np.mean(values)) if values else math.nan


def ratio(rows, setup, pairing, n, noise, kind: str = "true", mapping: str | None = None) -> float:
    """Mean mapping RMSE on found pairs over that on `kind` pairs (best mapping each if None)."""

    def best(k):
        maps = [mapping] if mapping else sorted({r["mapping"] for r in rows})
        vals = [
            _mean(
                rows,
                "mapping_rmse",
                setup=setup,
                pairing=pairing,
                n_train=n,
                noise=noise,
                kind=k,
                mapping=mp,
            )
            for mp in maps
        ]
        vals = [v for v in vals if not math.isnan(v)]
        return min(vals) if vals else math.nan

    return best("found") / best(kind)


def _grid(rows):
    keys = sorted(
        {
            (r["setup"], r["pairing"], int(to_float(r["n_train"])), to_float(r["noise"]))
            for r in rows
        }
    )
    return keys


def figures(rows: list[dict], arts, out_dir: Path) -> list[Path]:
    """Ratio found / true (and found / oracle) per setup and way of pairing; share correct."""
    plt = pyplot()
    keys = _grid(rows)
    setups = sorted({k[0] for k in keys})
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2))
    for setup in setups:
        for pairing, marker in (("time", "o"), ("task", "s"), ("unpaired", "^")):
            for noise, ls in ((0.0, "-"), (0.001, "--")):
                ns = sorted({k[2] for k in keys if k[:2] == (setup, pairing) and k[3] == noise})
                if not ns:
                    continue
                for ax, kind in ((axes[0], "true"), (axes[1], "oracle")):
                    ys = [ratio(rows, setup, pairing, n, noise, kind) for n in ns]
                    if all(math.isnan(y) for y in ys):
                        continue
                    ax.plot(ns, ys, marker=marker, ls=ls, label=f"{setup} {pairing} σ={noise:g}")
    axes[0].axhline(1.2, color="k", lw=0.8, ls=":")
    axes[1].axhline(2.0, color="k", lw=0.8, ls=":")
    axes[0].set(
        xscale="log",
        yscale="log",
        xlabel="rows a log N",
        ylabel="RMSE found / RMSE true pairs",
        title="(a) against true pairs (goal 1.2)",
    )
    axes[1].set(
        xscale="log",
        yscale="log",
        xlabel="rows a cloud N",
        ylabel="RMSE found / RMSE oracle pairing",
        title="(b) against the oracle pairing (unpaired goal 2)",
    )
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=6)
    paths = [save_figure(fig, out_dir, "correspondence_ratios")]
    fig, ax = plt.subplots(figsize=(7, 4))
    labels, shares, secs = [], [], []
    for key in keys:
        sel = dict(setup=key[0], pairing=key[1], n_train=key[2], noise=key[3], kind="found")
        labels.append(f"{key[0]} {key[1]} N={key[2]} σ={key[3]:g}")
        shares.append(_mean(rows, "share_correct", **sel))
        secs.append(_mean(rows, "pair_seconds", **sel))
    y = np.arange(len(labels))
    ax.barh(y, shares, color="tab:blue")
    for k, s in enumerate(secs):
        ax.text(1.01, k, f"{s:.2g} s", va="center", fontsize=6)
    ax.set(yticks=y, yticklabels=labels, xlim=(0, 1.15), xlabel="share of found pairs correct")
    ax.tick_params(axis="y", labelsize=6)
    paths.append(save_figure(fig, out_dir, "correspondence_share_correct"))
    return paths


def claims(rows: list[dict], arts=None) -> list[Claim]:
    """The goals of issue 14, measured on the rows (LPA and PA: the better of the two)."""
    keys = _grid(rows)
    out = []
    for pairing in ("time", "task"):
        at = [k for k in keys if k[1] == pairing and k[2] == 1000]
        if not at:
            continue
        vals = {k: ratio(rows, *k) for k in at}
        worst = max(vals.values())

        def oracle_note(k):
            v = ratio(rows, *k, kind="oracle")
            return "" if math.isnan(v) else f" ({v:.2f}x the best pairing of logged rows)"

        text = "; ".join(f"{k[0]} σ={k[3]:g}: {v:.2f}x{oracle_note(k)}" for k, v in vals.items())
        out.append(
            Claim(
                f"by {pairing}: mapping RMSE within 1.2x of the truly paired fit at N = 1000",
                text,
                bool(worst <= 1.2),
            )
        )
    for n in (1000, 10_000):
        at = [k for k in keys if k[1] == "unpaired" and k[2] == n]
        if not at:
            continue
        vals = {k: ratio(rows, *k, kind="oracle") for k in at}
        goal = [v for k, v in vals.items() if k[0] in ("twolink", "threedof")]

        def flagged(k):
            share = _mean(
                rows, "ambiguous", setup=k[0], pairing=k[1], n_train=k[2], noise=k[3], kind="found"
            )
            return "" if math.isnan(share) else f", ambiguity flagged in {share:.0%} of runs"

        text = "; ".join(
            f"{k[0]} σ={k[3]:g}: {v:.2f}x the oracle (oracle / true pairs: "
            f"{ratio(rows, *k) / v:.1f}x{flagged(k)})"
            for k, v in vals.items()
        )
        out.append(
            Claim(
                f"unpaired: within 2x of the oracle hard matching at N = {n} (2-link, 3-DoF)",
                text,
                bool(goal) and bool(max(goal) <= 2.0),
            )
        )
    slow = [k for k in keys if k[2] >= 10_000]
    if slow:
        secs = {
            k: _mean(
                rows,
                "pair_seconds",
                setup=k[0],
                pairing=k[1],
                n_train=k[2],
                noise=k[3],
                kind="found",
            )
            for k in slow
        }
        out.append(
            Claim(
                "pairing 10 000 x 10 000 rows in under 30 s",
                "; ".join(f"{k[0]} {k[1]} σ={k[3]:g}: {v:.1f} s" for k, v in secs.items()),
                bool(max(secs.values()) < 30.0),
            )
        )
    return out
