"""Goal babbling with transfer (the paper's last future-work item; Makondo & Rosman 2019).

The target learns its inverse kinematics online by goal babbling (Rolf et al. 2010/2011).
After ``transfer_after`` samples, the source (which babbled its own inverse model) replays
the target's commands, a mapping fitted on those free pairs maps the source's babbling data
into the target's space, and the target's learner is seeded with them
(:func:`~local_procrustes.babbling.transfer_into`); babbling then goes on. Every
``checkpoint`` samples the reaching rate (share of evenly spaced reachable test points
reached within 1 cm) and the mean error are measured.

Setups: the 2019 robots (``2link``: source 0.5/0.5 m, target 0.7/0.4 m, joints in
[-pi/2, 0] x [0.4, 2.9]; ``3link`` redundant: source 0.4/0.3/0.3 m, target 0.5/0.25/0.5 m,
joint limits not stated by the paper, chosen here as [-pi/2, 0] x [0.4, 2.9] x [0.4, 2.9]);
``2link_elastic``: the 2-link target with an unmodelled elastic elbow that sags under
gravity (``q2 + 0.15 cos(q1)``; no serial chain with the measured joints describes it);
``7dof``: xArm7 -> Panda (3-D positions) and ``ur``: UR5 -> UR10, both within +-0.6 rad of
the target's home posture. Paths between goals take 25 steps on the 2-link arms and 3 on the
others, returns home 10 and 5 (``Config.path_steps``, ``Config.home_steps``, measured); the
Panda's local maps have radius 0.06 m and width 2/3 (``Config.radius``, ``Config.width``).
Samples are calls of the target's ``forward``.

Methods: ``scratch`` (goal babbling alone), ``auto`` / ``lpa`` / ``pa`` (transfer with that
mapping), ``random`` (random initialisation at T: the learner re-initialised with one map at
every goal fitted to a uniform random posture, instead of the transferred data),
``motor`` (motor babbling: uniform random commands, same learner, weight 1) and
``gp_ik`` (model-based: a GP forward model on the same own samples as scratch, inverted by
damped Gauss-Newton from the nearest own sample) and ``chain_ik`` (model-based: the source's
chain calibrated to the same own samples, product of exponentials,
:func:`~local_procrustes.robots.calibration.calibrate_chain`, inverted by
:func:`~local_procrustes.robots.solve_ik`).
"""

from __future__ import annotations

import copy
import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._threads import limit_threads
from ..babbling import (
    GoalBabbling,
    LocalLinearInverse,
    Robot,
    reaching_scores,
    transfer_into,
    workspace_grid,
)
from ..robots import home_posture, load_description, planar_2link
from ..robots.chain import KinematicChain
from ._common import Claim, curve, pyplot, save_figure, sub_seeds

NAME = "babbling"
RUN_COST = 120
"""CPU seconds of one run at paper scale, roughly."""
TOL = 0.01
_HALF_PI = math.pi / 2
_PLANAR_LIMITS = ((-_HALF_PI, 0.0), (0.4, 2.9))
_PLANAR3_LIMITS = ((-_HALF_PI, 0.0), (0.4, 2.9), (0.4, 2.9))
TRANSFER_METHODS = ("auto", "lpa", "pa")
SUMMARY_COLUMNS = ("reaching_rate", "mean_error")


@dataclass(frozen=True)
class Config:
    """Settings of the goal-babbling experiment."""

    n_runs: int = 10
    setups: tuple[str, ...] = ("2link", "3link", "2link_elastic", "7dof", "ur")
    methods: tuple[str, ...] = (
        "scratch",
        "auto",
        "lpa",
        "pa",
        "random",
        "motor",
        "gp_ik",
        "chain_ik",
    )
    n_samples_planar: int = 10_000
    n_samples_spatial: int = 20_000
    checkpoint: int = 250
    """Checkpoint interval (samples) of the planar setups; spatial ones use 4x."""
    transfer_after: int = 1000
    """T: samples of the target before transfer (planar; spatial ones use 2x)."""
    spacing_planar: float = 0.05
    spacing_spatial: float = 0.1
    gp_every: int = 1000
    """Evaluate the GP baseline at checkpoints that are multiples of this (planar; 4x spatial)."""
    gp_max_train: int = 1000
    radius_planar: float = 0.05
    radius_spatial: float = 0.1
    radius: tuple[tuple[str, float], ...] = (("7dof", 0.06),)
    """Per-setup radius of the local maps, overriding ``radius_planar`` / ``radius_spatial``.
    Measured (3 seeds, scratch at 10 000 samples, width 0.5): Panda 0.826 / 0.872 / 0.886 /
    0.849 with 0.06 / 0.07 / 0.08 / 0.1 m; UR10 0.829 / 0.858 with 0.08 / 0.1 m. The Panda's
    0.06 goes with `width` 2/3 (the same Gaussian, sigma 0.04 m, maps 1.5 sigma apart): see
    `width`."""
    width: tuple[tuple[str, float], ...] = (("7dof", 2 / 3),)
    """Per-setup width of the maps' Gaussian (``sigma = width * radius``; default 0.5).
    On the Panda the kernel's sigma has its optimum at about 0.04 m (scratch at 10 000
    samples, seeds 20-69: 0.921 / 0.933 / 0.916 with sigma 0.036 / 0.04 / 0.048 m at radius
    0.06), but placing the maps 1.5 sigma apart instead of 2 sigma (radius 0.06 instead of
    0.08 at the same sigma: neighbours overlap at activation 0.32 instead of 0.14, a smoother
    blend, about 780 maps instead of 390) gains on every set of 10 seeds, 0.899 / 0.910 /
    0.934 / 0.918 / 0.901 / 0.924 / 0.912 / 0.924 -> 0.932 / 0.936 / 0.934 / 0.929 / 0.924 /
    0.927 / 0.934 / 0.937 (the bench's seeds, then ``lpa reproduce``'s runs 0-9, 10-19, ...,
    60-69; chosen on runs 20-69). 1.25 sigma (radius 0.05): 0.934 on runs 20-69, with 50 %
    more maps. Neutral elsewhere (runs 20-39): UR10 0.859 -> 0.855 (10 000 samples), 3-link
    0.911 -> 0.914 (20 000), 2-link 0.985 -> 0.987 (4000), so only the Panda uses it."""
    path_steps: tuple[tuple[str, int], ...] = (
        ("2link", 25),
        ("2link_elastic", 25),
        ("3link", 3),
        ("7dof", 3),
        ("ur", 3),
    )
    """Steps a path between two goals, per setup (Rolf et al.: 25). Measured (1 seed, 10 000
    samples, old noise): Panda 0.727 / 0.616 / 0.467 with 5 / 10 / 25 steps; 3-link 0.929 /
    0.853 / 0.81 with 5 / 10 / 25; with `home_steps` below, see there."""
    home_steps: tuple[tuple[str, int], ...] = (("3link", 5), ("7dof", 5), ("ur", 5))
    """Steps of a return home, per setup (default 10). Measured with 3 path steps against 5 path
    steps and 10 home steps (scratch, 10 000 samples, seeds 10-19 / 5 seeds): Panda 0.934 against
    0.872 (3 / 3: 0.924, 2 / 5: 0.918, 5 / 5: 0.889); UR10 0.850 against 0.807; 3-link (20 000
    samples) 0.902 against 0.901 (0.792 against 0.757 at 4000)."""
    transfer_weight: float = 0.25
    transfer_weights: tuple[tuple[str, float], ...] = (("7dof", 0.1),)
    """Per-setup weight of the transferred samples, overriding `transfer_weight`. On the Panda
    (with its maps above) the target's own samples must take over sooner: 0.90 reached at 4000
    instead of 4500 samples with 0.1 instead of 0.25, on each of two sets of 10 seeds (runs
    20-29 and 30-39; 0.5 / 1.0: 5500 / > 6000 on runs 20-29); confirmed on the bench's 10
    seeds: 3000 instead of 3500 (scratch: 7500), final 0.984 against 0.985."""
    max_error: float = 0.005


SCALES = {
    "paper": Config(),
    "quick": Config(
        n_runs=3,
        setups=("2link", "3link", "2link_elastic"),
        n_samples_planar=5000,
        checkpoint=250,
        transfer_after=1000,
    ),
    "tiny": Config(
        n_runs=1,
        setups=("2link",),
        methods=("scratch", "pa", "random", "motor", "gp_ik", "chain_ik"),
        n_samples_planar=400,
        checkpoint=100,
        transfer_after=200,
        spacing_planar=0.15,
        gp_every=400,
        gp_max_train=100,
    ),
}


# -- setups ---------------------------------------------------------------------------------------


def _elastic_forward(chain: KinematicChain):
    def forward(q):
        q = np.asarray(q, dtype=np.float64)
        sag = q.copy()
        sag[..., 1] = q[..., 1] + 0.15 * np.cos(q[..., 0])
        return chain.fk(np.clip(sag, chain.limits[:, 0], chain.limits[:, 1]))

    return forward


def _near_home(chain: KinematicChain, home: np.ndarray, span: float) -> KinematicChain:
    lim = np.array(chain.limits)
    new = np.stack([np.maximum(lim[:, 0], home - span), np.minimum(lim[:, 1], home + span)], 1)
    return chain.with_limits(new)


def _setup(name: str):
    """(source Robot, target Robot, home posture, source chain) of a setup."""
    if name == "2link":
        s = planar_2link(0.5, 0.5, limits=_PLANAR_LIMITS)
        t = planar_2link(0.7, 0.4, limits=_PLANAR_LIMITS)
        return Robot.from_chain(s), Robot.from_chain(t), np.array([-math.pi / 4, 1.65]), s
    if name == "2link_elastic":
        s = planar_2link(0.5, 0.5, limits=_PLANAR_LIMITS)
        t = planar_2link(0.7, 0.4, limits=((-_HALF_PI, 0.0), (0.4, 3.1)))
        forward = _elastic_forward(t)
        target = Robot(forward, _PLANAR_LIMITS, name="elastic", batch=forward)
        return Robot.from_chain(s), target, np.array([-math.pi / 4, 1.65]), s
    if name == "3link":
        dh_s = [[a, 0, 0, 0] for a in (0.4, 0.3, 0.3)]
        dh_t = [[a, 0, 0, 0] for a in (0.5, 0.25, 0.5)]
        s = KinematicChain(dh_s, limits=_PLANAR3_LIMITS, planar=True)
        t = KinematicChain(dh_t, limits=_PLANAR3_LIMITS, planar=True)
        return Robot.from_chain(s), Robot.from_chain(t), np.array([-math.pi / 4, 1.65, 1.65]), s
    if name == "7dof":
        t0 = load_description("panda")
        home = np.array(home_posture("panda"))
        t = _near_home(t0, home, 0.6)
        s = load_description("xarm7").with_limits(np.array(t.limits))
        return Robot.from_chain(s, "xarm7"), Robot.from_chain(t, "panda"), home, s
    if name == "ur":
        t0 = load_description("ur10")
        home = np.array(home_posture("ur10"))
        t = _near_home(t0, home, 0.6)
        s = load_description("ur5").with_limits(np.array(t.limits))
        return Robot.from_chain(s, "ur5"), Robot.from_chain(t, "ur10"), home, s
    raise ValueError(f"unknown setup {name!r}; known: 2link, 3link, 2link_elastic, 7dof, ur")


def _sizes(config: Config, name: str) -> dict:
    spatial = name in ("7dof", "ur")
    return {
        "n": config.n_samples_spatial if spatial else config.n_samples_planar,
        "every": config.checkpoint * (4 if spatial else 1),
        "T": config.transfer_after * (2 if spatial else 1),
        "spacing": config.spacing_spatial if spatial else config.spacing_planar,
        "radius": dict(config.radius).get(
            name, config.radius_spatial if spatial else config.radius_planar
        ),
        "width": dict(config.width).get(name, 0.5),
        "gp_every": config.gp_every * (4 if spatial else 1),
        "path_steps": dict(config.path_steps).get(name, 25),
        "home_steps": dict(config.home_steps).get(name, 10),
        "transfer_weight": dict(config.transfer_weights).get(name, config.transfer_weight),
    }


# -- the model-based baseline ---------------------------------------------------------------------


def _gp_inverse_scores(target: Robot, Xo, Qo, X_test, max_train: int, seed: int):
    """Reaching rate / mean error of a GP forward model on own samples, inverted numerically."""
    from scipy.spatial import cKDTree
    from sklearn.exceptions import ConvergenceWarning
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

    rng = np.random.default_rng(seed)
    if Xo.shape[0] > max_train:
        keep = rng.choice(Xo.shape[0], max_train, replace=False)
        Xo, Qo = Xo[keep], Qo[keep]
    n_q = Qo.shape[1]
    kernel = ConstantKernel(1.0) * RBF(np.ones(n_q)) + WhiteKernel(1e-8, (1e-12, 1e-2))
    with warnings.catch_warnings():  # a length scale at its bound is no error here
        warnings.simplefilter("ignore", ConvergenceWarning)
        gp = GaussianProcessRegressor(kernel, normalize_y=True, random_state=seed).fit(Qo, Xo)
    low, high = target.limits[:, 0], target.limits[:, 1]
    q = Qo[cKDTree(Xo).query(X_test)[1]].copy()
    lam = 1e-3
    h = 1e-4
    for _ in range(25):
        f = gp.predict(q)
        r = X_test - f
        J = np.empty((q.shape[0], X_test.shape[1], n_q))
        for j in range(n_q):
            dq = q.copy()
            dq[:, j] += h
            J[:, :, j] = (gp.predict(dq) - f) / h
        JT = np.transpose(J, (0, 2, 1))
        step = np.linalg.solve(JT @ J + lam * np.eye(n_q), (JT @ r[:, :, None]))[:, :, 0]
        q = np.clip(q + step, low, high)
    err = np.linalg.norm(target.forward_batch(q) - X_test, axis=1)
    return float(np.mean(err <= TOL)), float(np.mean(err))


def _chain_inverse_scores(source_chain, target: Robot, Xo, Qo, X_test, max_train: int, seed: int):
    """The same for the source's chain calibrated to the own samples (PoE), inverted by solve_ik."""
    from scipy.spatial import cKDTree

    from ..robots import solve_ik
    from ..robots.calibration import calibrate_chain

    rng = np.random.default_rng(seed)
    if Xo.shape[0] > max_train:
        keep = rng.choice(Xo.shape[0], max_train, replace=False)
        Xo, Qo = Xo[keep], Qo[keep]
    chain = calibrate_chain(source_chain, Qo, Xo).chain.with_limits(target.limits)
    q0 = Qo[cKDTree(Xo).query(X_test)[1]]
    q = solve_ik(chain, X_test, q0, tol=1e-6, restarts=1, random_state=seed).q
    err = np.linalg.norm(target.forward_batch(q) - X_test, axis=1)
    return float(np.mean(err <= TOL)), float(np.mean(err))


# -- one run --------------------------------------------------------------------------------------


def _row(setup, method, n, rate, err, **extra):
    row = {
        "setup": setup,
        "method": method,
        "n_samples": int(n),
        "n_train": int(n),  # the report's summary table groups by n_train
        "reaching_rate": rate,
        "mean_error": err,
    }
    row.update(extra)
    return row


def _babbler(goals, home, size, seed):
    return GoalBabbling(
        goals=goals,
        home=home,
        radius=size["radius"],
        width=size["width"],
        path_steps=size["path_steps"],
        home_steps=size["home_steps"],
        random_state=seed,
    )


def _setup_rows(config: Config, name: str, seed: int) -> list[dict]:
    source, target, home, source_chain = _setup(name)
    size = _sizes(config, name)
    seeds = sub_seeds(seed, 6)
    X_test = workspace_grid(target, size["spacing"], random_state=seeds[0])
    goals_src = workspace_grid(source, size["spacing"], random_state=seeds[1])
    rows: list[dict] = []
    every, n, T = size["every"], size["n"], size["T"]

    def checkpoints(method, babbler_holder):
        def cb(gb):
            rate, err = reaching_scores(target, gb.inverse_, X_test)
            rows.append(_row(name, method, gb.n_samples_, rate, err))

        return cb

    # Scratch, up to T, then on; the GP baseline uses the scratch run's own samples.
    scratch = _babbler(X_test, home, size, seeds[2])
    cb = checkpoints("scratch", None)
    scratch.run(target, T, callback=cb, every=every)
    at_t = copy.deepcopy(scratch)
    if {"scratch", "gp_ik", "chain_ik"} & set(config.methods):
        scratch.run(target, n, callback=cb, every=every)
        if "gp_ik" in config.methods:
            hx, hq = scratch.history_x_, scratch.history_q_
            for m in range(size["gp_every"], n + 1, size["gp_every"]):
                rate, err = _gp_inverse_scores(
                    target, hx[:m], hq[:m], X_test, config.gp_max_train, seeds[3]
                )
                rows.append(_row(name, "gp_ik", m, rate, err))
        if "chain_ik" in config.methods:
            hx, hq = scratch.history_x_, scratch.history_q_
            for m in range(size["gp_every"], n + 1, size["gp_every"]):
                rate, err = _chain_inverse_scores(
                    source_chain, target, hx[:m], hq[:m], X_test, config.gp_max_train, seeds[3]
                )
                rows.append(_row(name, "chain_ik", m, rate, err))
        if "scratch" not in config.methods:
            rows[:] = [r for r in rows if r["method"] != "scratch"]
    transfers = [m for m in config.methods if m in TRANSFER_METHODS]
    if transfers:
        src = _babbler(goals_src, home, size, seeds[4]).run(source, n)
        for method in transfers:
            gb = copy.deepcopy(at_t)
            # Its curve is scratch's up to T (the same samples), then its own.
            rows.extend(
                dict(r, method=method)
                for r in list(rows)
                if r["method"] == "scratch" and r["n_samples"] < T
            )
            info = transfer_into(
                gb,
                src,
                source,
                mapping=method,
                transfer_weight=size["transfer_weight"],
                max_error=config.max_error,
                random_state=seeds[5],
            )
            truth = target.forward_batch(info.transferred_q)
            acc = float(np.mean(np.linalg.norm(truth - info.transferred_x, axis=1) <= TOL))
            rate, err = reaching_scores(target, gb.inverse_, X_test)
            rows.append(
                _row(
                    name,
                    method,
                    T,
                    rate,
                    err,
                    transfer_accuracy=acc,
                    kept_share=info.n_kept / info.n_source,
                )
            )
            gb.run(target, n, callback=checkpoints(method, None), every=every)
    if "random" in config.methods:
        rows.extend(_random_init_rows(config, name, target, at_t, rows, X_test, size, seeds[5]))
    if "motor" in config.methods:
        rng = np.random.default_rng(seeds[2])
        inv = LocalLinearInverse(
            radius=size["radius"], width=size["width"], joint_limits=target.limits.tolist()
        )
        for start in range(0, n, every):
            Q = target.sample(every, rng)
            inv.partial_fit(np.stack([target(q) for q in Q]), Q)
            rate, err = reaching_scores(target, inv, X_test)
            rows.append(_row(name, "motor", start + every, rate, err))
    return rows


def _random_init_rows(config, name, target, at_t, rows, X_test, size, seed) -> list[dict]:
    """The random-initialisation baseline: at T the learner is re-initialised as a transfer
    would, but with uninformed data: one map at every goal, each fitted to one joint posture
    drawn uniformly within the limits (weight ``transfer_weight``), like a randomly initialised
    network of that size; then babbling goes on. It tells what transfer's information is worth
    beyond an initialisation of the model's maps."""
    n, T, every = size["n"], size["T"], size["every"]
    out = [
        dict(r, method="random") for r in rows if r["method"] == "scratch" and r["n_samples"] < T
    ]
    gb = copy.deepcopy(at_t)
    rng = np.random.default_rng([seed, 1])
    Xr = X_test[rng.permutation(X_test.shape[0])]
    Qr = target.sample(Xr.shape[0], rng)
    inv = LocalLinearInverse(**gb.inverse_.get_params())
    inv.partial_fit(Xr, Qr, np.full(Xr.shape[0], float(size["transfer_weight"])))
    gb.inverse_ = inv
    out.append(_row(name, "random", T, *reaching_scores(target, inv, X_test)))

    def cb(g):
        out.append(_row(name, "random", g.n_samples_, *reaching_scores(target, g.inverse_, X_test)))

    gb.run(target, n, callback=cb, every=every)
    return out


def run(config: Config, seed: int) -> list[dict]:
    """One run (BLAS on one thread: the GP baseline's small factorisations lose to hand-offs)."""
    with limit_threads(1):
        return _run(config, seed)


def _run(config: Config, seed: int) -> list[dict]:
    """One run: every setup and method, with checkpoints every ``checkpoint`` samples.

    Returns
    -------
    list of dict
        Rows ``setup, method, n_samples, reaching_rate, mean_error`` (transfer rows at
        ``n_samples = T`` add ``transfer_accuracy`` and ``kept_share``).
    """
    rows = []
    for i, name in enumerate(config.setups):
        rows.extend(_setup_rows(config, name, sub_seeds(seed, len(config.setups))[i]))
    return rows


# -- figures and claims ---------------------------------------------------------------------------

_STYLES = {
    "scratch": {"color": "tab:gray"},
    "auto": {"color": "tab:blue"},
    "lpa": {"color": "m"},
    "pa": {"color": "k"},
    "motor": {"color": "tab:orange", "ls": ":"},
    "gp_ik": {"color": "tab:green", "ls": "--"},
    "chain_ik": {"color": "tab:red", "ls": "--"},
    "random": {"color": "tab:brown", "ls": "-."},
}


def _of(rows, setup):
    return [r for r in rows if r.get("setup") == setup]


def _transfer_at(rows, method, setup) -> float:
    vals = [
        float(r["transfer_accuracy"])
        for r in _of(rows, setup)
        if r.get("method") == method and r.get("transfer_accuracy") not in (None, "", "nan")
    ]
    vals = [v for v in vals if not math.isnan(v)]
    return float(np.mean(vals)) if vals else math.nan


def figures(rows: list[dict], arts, out_dir: Path) -> list[Path]:
    """Reaching rate against samples, one panel per setup (the 2019 paper's Figs. 3-5)."""
    plt = pyplot()
    setups = list(dict.fromkeys(r["setup"] for r in rows))
    if not setups:
        return []
    fig, axes = plt.subplots(1, len(setups), figsize=(5 * len(setups), 4), squeeze=False)
    for ax, setup in zip(axes[0], setups, strict=True):
        sub = _of(rows, setup)
        for method in _STYLES:
            xs, means, stds = curve(sub, method, "reaching_rate", x="n_samples")
            if len(xs):
                ax.plot(xs, means, label=method, **_STYLES[method])
                ax.fill_between(xs, means - stds, means + stds, alpha=0.12)
        ax.set(
            xlabel="samples (calls of forward)",
            ylabel="reaching rate (1 cm)",
            title=setup,
            ylim=(0, 1.02),
        )
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    return [save_figure(fig, out_dir, "reaching_rate")]


def _first(xs, ys, level) -> float:
    hit = np.flatnonzero(ys >= level)
    return float(xs[hit[0]]) if hit.size else math.nan


def claims(rows: list[dict], arts=None) -> list[Claim]:
    """The issue's goals, measured on the rows."""
    out = []
    for setup in dict.fromkeys(r["setup"] for r in rows):
        sub = _of(rows, setup)
        xs_s, scratch, _ = curve(sub, "scratch", "reaching_rate", x="n_samples")
        xs_a, auto, _ = curve(sub, "auto", "reaching_rate", x="n_samples")
        if len(xs_s) and len(xs_a):
            common = np.intersect1d(xs_s, xs_a)
            s_at = np.array([scratch[xs_s == c][0] for c in common])
            a_at = np.array([auto[xs_a == c][0] for c in common])
            worst = float(np.min(a_at - s_at)) if len(common) else math.nan
            n_s, n_a = _first(xs_s, scratch, 0.9), _first(xs_a, auto, 0.9)
            out.append(
                Claim(
                    f"{setup}: transfer (auto) never below scratch at any checkpoint",
                    f"smallest (transfer - scratch) reaching rate {worst:+.3f}",
                    None if math.isnan(worst) else bool(worst >= -0.005),
                )
            )
            out.append(
                Claim(
                    f"{setup}: transfer reaches 0.90 in <= 40 % of the samples scratch needs",
                    f"0.90 at {n_a:.0f} (transfer) and {n_s:.0f} (scratch) samples; final "
                    f"{auto[-1]:.3f} / {scratch[-1]:.3f}",
                    None if math.isnan(n_s) else bool(n_a <= 0.4 * n_s),
                )
            )
        acc = _transfer_at(rows, "auto", setup)
        if not math.isnan(acc):
            out.append(
                Claim(
                    f"{setup}: transferred points within 1 cm >= 95 % (2019: 92.75 %)",
                    f"{100 * acc:.1f} %",
                    bool(acc >= 0.95),
                )
            )
        xs_g, gp, _ = curve(sub, "gp_ik", "reaching_rate", x="n_samples")
        if len(xs_g) and len(xs_s):
            c = xs_g[-1]
            s = scratch[np.argmin(np.abs(xs_s - c))]
            out.append(
                Claim(
                    f"{setup}: model-based GP forward model + IK vs goal babbling",
                    f"at {c:.0f} samples: GP+IK {gp[-1]:.3f}, scratch {s:.3f}",
                    None,
                )
            )
    return out
