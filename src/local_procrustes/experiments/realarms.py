"""Real arms (issue 15): transfer between arms of example-robot-data, every mapping measured.

Arms are read from their URDFs (:func:`~local_procrustes.robots.load_description`).
Same-joint pairs (``kind = "joints"``): both arms get the same commands, every
joint uniform in ``[-joint_range, joint_range]`` intersected with both arms'
limits; rows ``[q, x]``. The different-DoF pair (``kind = "workspace"``,
Panda -> UR5): pairs matched by end-effector position with
:func:`~local_procrustes.datasets.workspace_pairs` as in the hetero experiment:
every joint of both arms within ``task_half_width`` of its working posture, the
UR5 mounted so that both hands meet at those postures, UR5 postures by IK from
a fixed prior (one branch); rows ``[q_source, x]`` -> ``[q_target, x]``.

For each pair and size N, every method maps held-out source rows; the error of
a row is the target end-effector error, Euclidean, in metres:

* joints pairs: ``|x̂ - x_target|`` of the transferred position columns;
* workspace pair: ``|fk_target(q̂) - x|``, how far the transferred target
  joints put the target's end effector from the position they were paired with
  (the position columns themselves are copied exactly).

Methods: ``pa``, ``lpa`` (the paper's, defaults), ``lpa_cv`` (LPA with ``n_min``
chosen by a held-out split), ``gp_identity`` / ``gp_pa`` / ``gp_zero`` /
``gp_lpa`` (:class:`~local_procrustes.mappings.LocalGPMapping` with that base),
``auto`` (:class:`~local_procrustes.mappings.AutoMapping`, the library's
default), ``chain`` / ``chain_gp`` (:class:`~local_procrustes.mappings.ChainMapping`:
the source's description calibrated on the pairs, without / with a GP correction
of its residuals; same-command pairs only) and two no-transfer models of the
target's forward kinematics learned from the target rows of the N pairs only:
``target_gp`` (the same local GP on ``q -> x``) and ``target_lwpr`` (LWPR, the
paper's setting). Rows hold errors only; the fit and predict times are
measured by ``bench/bench_realarms.py``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..datasets import workspace_pairs
from ..mappings import make_mapping
from ..robots import KinematicChain, home_posture, load_description
from ..transfer import make_learner
from ._common import Claim, mm, plot_curves, pyplot, save_figure, select, sub_seeds, to_float

NAME = "realarms"
RUN_COST = 360
"""CPU seconds of one run at paper scale, roughly (the runner starts the costliest first)."""

METHODS = (
    "pa",
    "lpa",
    "lpa_cv",
    "gp_identity",
    "gp_pa",
    "gp_zero",
    "gp_lpa",
    "auto",
    "target_gp",
    "target_lwpr",
    "chain",
    "chain_gp",
    "auto_chain",
)
_CHAIN_BASED = ("chain", "chain_gp", "auto_chain")
_TARGET_ONLY = ("target_gp", "target_lwpr")
_LPA_BASED = ("lpa", "lpa_cv", "gp_lpa")

SUMMARY_COLUMNS = ("rmse", "max_error")


@dataclass(frozen=True)
class Config:
    """Settings of the real-arms benchmark."""

    n_runs: int = 1
    sizes: tuple[int, ...] = (100, 200, 500, 1000, 2000, 5000, 20_000)
    pairs: tuple[tuple[str, str, str], ...] = (
        ("ur5", "ur10", "joints"),
        ("ur3", "ur5", "joints"),
        ("panda", "xarm7", "joints"),
        ("panda", "ur5", "workspace"),
    )
    """(source, target, kind): kind 'joints' (same commands) or 'workspace' (same position)."""
    joint_range: float = math.pi / 2
    task_half_width: float = 0.6
    """Workspace pairs: every joint within this many radians of the arm's working posture."""
    n_test: int = 10_000
    methods: tuple[str, ...] = METHODS
    max_lpa_pairs: int = 5000
    """LPA-based methods are skipped above this N (LPA's fit grows to minutes at 20 000)."""
    max_lwpr_pairs: int = 2000
    """LWPR is skipped above this N (18 s at 2000 rows of 6 joints, and no better)."""


SCALES = {
    "paper": Config(),
    "quick": Config(
        sizes=(100, 200),
        pairs=(
            ("ur5", "ur10", "joints"),
            ("panda", "xarm7", "joints"),
            ("panda", "ur5", "workspace"),
        ),
        n_test=2000,
    ),
    "tiny": Config(
        sizes=(30, 60),
        pairs=(("ur5", "ur10", "joints"), ("panda", "ur5", "workspace")),
        n_test=200,
        methods=("pa", "lpa", "gp_identity", "auto", "target_gp", "target_lwpr", "chain"),
    ),
}


def pair_name(source: str, target: str) -> str:
    return f"{source}_{target}"


def _joint_box(source: KinematicChain, target: KinematicChain, half_range: float) -> np.ndarray:
    lo = np.maximum.reduce(
        [source.limits[:, 0], target.limits[:, 0], np.full(source.n_joints, -half_range)]
    )
    hi = np.minimum.reduce(
        [source.limits[:, 1], target.limits[:, 1], np.full(source.n_joints, half_range)]
    )
    return np.column_stack([lo, hi])


def _task_domains(source: str, target: str, half_width: float):
    """Both arms limited to ``home ± half_width``, the target mounted so the nominal hands meet.

    As in the hetero experiment: with every joint near a working posture
    (:func:`~local_procrustes.robots.home_posture`) the follower's inverse
    kinematics stays on one branch, and the target's base is placed so that
    both arms' end effectors coincide at their working postures.
    """
    src, src_home = load_description(source), home_posture(source)
    tgt, tgt_home = load_description(target), home_posture(target)
    work_point = src.fk(src_home[None])[0]
    tgt = load_description(target, base=work_point - tgt.fk(tgt_home[None])[0])
    out = []
    for arm, home in ((src, src_home), (tgt, tgt_home)):
        low = np.maximum(home - half_width, arm.limits[:, 0])
        high = np.minimum(home + half_width, arm.limits[:, 1])
        out.append(arm.with_limits(np.column_stack([low, high]), out_of_limits="clip"))
    return out[0], out[1]


def make_pairs(
    source: str,
    target: str,
    kind: str,
    n: int,
    seed: int,
    half_range: float = math.pi / 2,
    task_half_width: float = 0.6,
):
    """``n`` row pairs (source rows, target rows) of one set-up, and the target arm.

    ``half_range``: the joint box of same-command pairs; ``task_half_width``:
    the half-width of the joint boxes around the working postures of
    workspace pairs (arms with a home posture: UR5, UR10, Panda).
    """
    if kind == "joints":
        src, tgt = load_description(source), load_description(target)
        if src.n_joints != tgt.n_joints:
            raise ValueError(
                f"{source} and {target} have different numbers of joints; use 'workspace'"
            )
        box = _joint_box(src, tgt, half_range)
        q = np.random.default_rng(seed).uniform(box[:, 0], box[:, 1], size=(n, src.n_joints))
        return np.column_stack([q, src.fk(q)]), np.column_stack([q, tgt.fk(q)]), tgt
    if kind == "workspace":
        src, tgt = _task_domains(source, target, task_half_width)
        pairs = workspace_pairs(src, tgt, n, random_state=seed)
        return pairs.Z_source, pairs.Z_target, tgt
    raise ValueError(f"kind must be 'joints' or 'workspace'; got {kind!r}")


def _mapping(method: str, seed: int, source: str | None = None):
    """A registered mapping; ``lpa_cv``: LPA with its ``n_min`` chosen by held-out folds;
    ``auto_chain``: the default given the source's description (``lpa fit --source-robot``),
    which adds the calibrated chain to its candidates; the chain-based ones read `source`."""
    if method == "auto_chain":
        return make_mapping("auto", source_chain=source, random_state=seed)
    if method in _CHAIN_BASED:
        return make_mapping(method, source_chain=source, random_state=seed)
    if method == "lpa_cv":
        lpas = ("lpa", "lpa_nmin4", "lpa_nmin10")
        return make_mapping("auto", candidates=lpas, random_state=seed)
    return make_mapping(method, random_state=seed)


def _errors(
    kind: str, target: KinematicChain, Z_pred: np.ndarray, Z_true: np.ndarray
) -> np.ndarray:
    nj = target.n_joints
    if kind == "workspace":
        # Any predicted angle is a posture of a revolute joint: evaluate the
        # kinematics outside the URDF limits rather than refuse or clip.
        free = target.with_limits(np.tile([-1e6, 1e6], (nj, 1)))
        return np.linalg.norm(free.fk(Z_pred[:, :nj]) - Z_true[:, nj:], axis=1)
    return np.linalg.norm(Z_pred[:, nj:] - Z_true[:, nj:], axis=1)


def run(config: Config, seed: int) -> list[dict]:
    """Every method on every pair and size; one row each.

    Parameters
    ----------
    config : Config
    seed : int

    Returns
    -------
    list of dict
        Columns ``pair, source, target, kind, method, n_train, rmse, max_error,
        picked`` (the candidate ``auto`` and ``lpa_cv`` chose).
    """
    rows = []
    for p, (source, target, kind) in enumerate(config.pairs):
        seeds = sub_seeds(seed + 7919 * p, 3)
        n_max = max(config.sizes)
        ranges = (config.joint_range, config.task_half_width)
        Zs_all, Zt_all, tgt = make_pairs(source, target, kind, n_max, seeds[0], *ranges)
        Zs_test, Zt_test, _ = make_pairs(source, target, kind, config.n_test, seeds[1], *ranges)
        nj = tgt.n_joints
        for n in config.sizes:
            Zs, Zt = Zs_all[:n], Zt_all[:n]
            for method in config.methods:
                if method in _LPA_BASED and n > config.max_lpa_pairs:
                    continue
                if method == "target_lwpr" and n > config.max_lwpr_pairs:
                    continue
                if method in _CHAIN_BASED and kind != "joints":
                    continue  # the calibrated chain needs the same commands on both arms
                if method == "gp_identity" and Zs.shape[1] != Zt.shape[1]:
                    continue  # the identity needs rows of one width
                picked = ""
                if method in _TARGET_ONLY:
                    if method == "target_gp":
                        model = make_mapping("gp_zero", random_state=seeds[2])
                    else:
                        model = make_learner("lwpr")
                    model.fit(Zt[:, :nj], Zt[:, nj:])
                    pred = np.asarray(model.predict(Zt_test[:, :nj]))
                    err = np.linalg.norm(pred - Zt_test[:, nj:], axis=1)
                else:
                    est = _mapping(method, seeds[2], source)
                    est.fit(Zs, Zt)
                    err = _errors(kind, tgt, np.asarray(est.predict(Zs_test)), Zt_test)
                    picked = getattr(est, "best_", "")
                rows.append(
                    {
                        "pair": pair_name(source, target),
                        "source": source,
                        "target": target,
                        "kind": kind,
                        "method": method,
                        "n_train": n,
                        "rmse": float(np.sqrt(np.mean(err**2))),
                        "max_error": float(err.max()),
                        "picked": picked,
                    }
                )
    return rows


_LABELS = {
    "pa": "PA",
    "lpa": "LPA (paper)",
    "lpa_cv": "LPA, n_min by validation",
    "gp_identity": "identity + local GP",
    "gp_pa": "PA + local GP",
    "gp_zero": "local GP on source rows",
    "gp_lpa": "LPA + local GP",
    "auto": "auto (default)",
    "target_gp": "target-only GP",
    "target_lwpr": "target-only LWPR",
    "chain": "calibrated source chain",
    "chain_gp": "calibrated chain + GP",
    "auto_chain": "auto given the source's chain",
}
_STYLES = {
    "pa": {"color": "k"},
    "lpa": {"color": "m"},
    "lpa_cv": {"color": "m", "ls": "--"},
    "gp_identity": {"color": "tab:blue"},
    "gp_pa": {"color": "tab:cyan"},
    "gp_zero": {"color": "tab:olive"},
    "gp_lpa": {"color": "tab:pink"},
    "auto": {"color": "tab:red", "lw": 2.5},
    "target_gp": {"color": "tab:green", "ls": ":"},
    "target_lwpr": {"color": "tab:gray", "ls": ":"},
    "chain": {"color": "tab:purple", "lw": 2},
    "chain_gp": {"color": "tab:purple", "ls": "--"},
}


def _pairs_in(rows: list[dict]) -> list[str]:
    return list(dict.fromkeys(r["pair"] for r in rows))


def figures(rows: list[dict], arts=None, out_dir: Path = Path(".")) -> list[Path]:
    """Data efficiency: RMSE against N, one panel per pair, one line per method."""
    plt = pyplot()
    pairs = _pairs_in(rows)
    fig, axes = plt.subplots(1, len(pairs), figsize=(5.2 * len(pairs), 4.2), squeeze=False)
    for ax, pair in zip(axes[0], pairs, strict=True):
        sub = select(rows, pair=pair)
        methods = list(dict.fromkeys(r["method"] for r in sub))
        plot_curves(ax, sub, methods, "rmse", _STYLES, lambda m: _LABELS.get(m, m))
        match = "same commands" if sub[0]["kind"] == "joints" else "same position"
        ax.set(
            xscale="log",
            yscale="log",
            xlabel="training pairs N",
            ylabel="end-effector RMSE (m)",
            title=f"{pair.replace('_', ' -> ')} ({match})",
        )
        ax.grid(alpha=0.3, which="both")
    axes[0][0].legend(fontsize=7)
    return [save_figure(fig, out_dir, "realarms_data_efficiency")]


def _value(rows, pair, method, n, column="rmse") -> float:
    hits = select(rows, pair=pair, method=method, n_train=n)
    if not hits:
        hits = [r for r in select(rows, pair=pair, method=method) if to_float(r["n_train"]) == n]
    return float(np.mean([to_float(r[column]) for r in hits])) if hits else math.nan


def claims(rows: list[dict], arts=None) -> list[Claim]:
    """The issue's goals, measured on the rows."""
    out = []
    sizes = sorted({to_float(r["n_train"]) for r in rows})
    goals = [("ur5_ur10", 200, 3e-3), ("ur5_ur10", 1000, 1e-4)]
    for pair in _pairs_in(rows):
        kind = select(rows, pair=pair)[0]["kind"]
        source = select(rows, pair=pair)[0]["source"]
        if kind == "joints" and load_description(source).n_joints == 7:
            goals += [(pair, 200, 25e-3), (pair, 1000, 3e-3)]
    for pair, n, level in goals:
        value = _value(rows, pair, "auto", n)
        out.append(
            Claim(
                f"{pair.replace('_', ' -> ')}, default mapping, N = {n}: RMSE <= {mm(level)}",
                mm(value),
                None if math.isnan(value) else bool(value <= level),
            )
        )
    # Two GPs that both ignore the source (Panda -> xArm7) differ by ~1e-5 relative;
    # "never worse" allows 1 %, about the RMSE's spread over 10 000 held-out rows.
    tolerance = 1.01
    for kinds, refs, text in (
        (
            ("joints",),
            ("pa", "target_gp"),
            "same-command pairs: the default is never worse "
            "than PA nor the target-only GP (RMSE within 1 %, every pair and N)",
        ),
        (("workspace",), ("pa",), "position-matched pair: the default is never worse than PA"),
        (
            ("workspace",),
            ("target_gp",),
            "position-matched pair: the default's transferred rows "
            "are no worse than the target-only GP's model",
        ),
    ):
        worse, checked = [], 0
        for pair in _pairs_in(rows):
            if select(rows, pair=pair)[0]["kind"] not in kinds:
                continue
            for n in sizes:
                auto = _value(rows, pair, "auto", n)
                for ref in refs:
                    other = _value(rows, pair, ref, n)
                    if math.isnan(auto) or math.isnan(other):
                        continue
                    checked += 1
                    if auto > tolerance * other:
                        worse.append(f"{pair} N={n:.0f} vs {ref}: {mm(auto)} > {mm(other)}")
        if checked:
            out.append(
                Claim(
                    text,
                    "; ".join(worse) if worse else f"holds in all {checked} comparisons",
                    not worse,
                )
            )
    above = []
    checked = 0
    for pair in _pairs_in(rows):
        for n in sizes:
            auto, pa = (
                _value(rows, pair, "auto", n, "max_error"),
                _value(rows, pair, "pa", n, "max_error"),
            )
            if math.isnan(auto) or math.isnan(pa):
                continue
            checked += 1
            if auto > pa:
                above.append(f"{pair} N={n:.0f}: {mm(auto)} > {mm(pa)}")
    out.append(
        Claim(
            "the default's maximum error is never above PA's",
            "; ".join(above) if above else f"holds in all {checked} comparisons",
            None if checked == 0 else not above,
        )
    )
    # The results table below the claims averages over pairs; one line a pair here.
    for pair in _pairs_in(rows):
        cells = []
        for n in sizes:
            values = {m: _value(rows, pair, m, n) for m in ("auto", "pa", "lpa", "target_gp")}
            if not math.isnan(values["auto"]):
                cells.append(
                    f"N={n:.0f}: "
                    + ", ".join(f"{m} {mm(v)}" for m, v in values.items() if not math.isnan(v))
                )
        out.append(
            Claim(f"{pair.replace('_', ' -> ')}: RMSE by N (measured)", "; ".join(cells), None)
        )
    lpa_wins, lpa_checked = 0, 0
    ratios = []
    for pair in _pairs_in(rows):
        for n in sizes:
            lpa, pa, auto = (_value(rows, pair, m, n) for m in ("lpa", "pa", "auto"))
            if math.isnan(lpa) or math.isnan(pa):
                continue
            lpa_checked += 1
            lpa_wins += int(lpa < pa)
            if not math.isnan(auto) and auto > 0:
                ratios.append(lpa / auto)
    if lpa_checked:
        out.append(
            Claim(
                "where LPA stands: the paper's LPA against PA and the default",
                f"LPA below PA in {lpa_wins} of {lpa_checked} (pair, N); LPA's RMSE is "
                f"{np.min(ratios):.3g}-{np.max(ratios):.3g}x the default's",
                None,
            )
        )
    return out
