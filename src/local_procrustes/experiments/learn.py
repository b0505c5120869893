"""The product's main path: pairs -> the target robot's model, with a verdict against its own rows.

For real arms from robot descriptions (UR5 -> UR10 given the same joint
commands; Panda -> UR5 paired by end-effector position), N target samples in
correspondence with the source and a source log of ``n_source`` rows,
:func:`local_procrustes.transfer.learn_target_model` trains the target's
forward model ``q -> x`` twice, with the transferred source rows and from the
target's own N rows alone, scores both by k-fold on the target's rows and keeps
the better one. Each run scores all three on ``n_test`` held-out target rows:
the verdict is right when the kept model's held-out error is within 5 % of
the better of the two (issue 24's goal).

Rows: one per (pair, N): ``pair, method`` (the pair again, for the report's table),
``n_target, n_train`` (N), ``heldout_transfer, heldout_target_only,
heldout_kept, cv_transfer, cv_target_only, kept, factor`` (errors in metres).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..robots import home_posture, load_description
from ..transfer import learn_target_model
from ._common import Claim, pyplot, save_figure, select, sub_seeds, to_float

NAME = "learn"
RUN_COST = 300
"""CPU seconds of one run at paper scale, roughly (the runner starts the costliest first)."""
SUMMARY_COLUMNS = ("heldout_transfer", "heldout_target_only", "heldout_kept")
# The verdict's goal: the kept model within 5 % of the better one on held-out rows.
VERDICT_TOLERANCE = 1.05


@dataclass(frozen=True)
class Config:
    """Settings of the main-path experiment."""

    n_runs: int = 1
    pairs: tuple[tuple[str, str, str], ...] = (("ur5", "ur10", "joints"),)
    """(source, target, kind): ``joints`` = the same commands; ``workspace`` = matched by
    end-effector position near both arms' working postures."""
    sizes: tuple[int, ...] = (20, 50, 100, 200)
    n_source: int = 2000
    """Rows of the source's log, transferred."""
    n_test: int = 1000
    half_range: float = math.pi / 2
    learner: str = "gp"
    n_splits: int = 3


SCALES = {
    "tiny": Config(sizes=(12, 30), n_source=200, n_test=200),
    "quick": Config(),
    "paper": Config(
        n_runs=5,
        pairs=(("ur5", "ur10", "joints"), ("panda", "xarm7", "joints"), ("ur3", "ur5", "joints")),
        sizes=(20, 50, 100, 200, 1000),
        n_source=10_000,
        n_test=2000,
    ),
}


def pair_name(source: str, target: str) -> str:
    return f"{source}_{target}"


def _rows_of(arm, q: np.ndarray) -> np.ndarray:
    return np.column_stack([q, arm.fk(q)])


def _sample(source, target, n: int, half_range: float, seed: int):
    """``n`` rows ``[q, x]`` of both arms given the same joint angles near their homes."""
    home = home_posture("panda") if source.n_joints == 7 else np.zeros(source.n_joints)
    lo = np.maximum(source.limits[:, 0], target.limits[:, 0])
    hi = np.minimum(source.limits[:, 1], target.limits[:, 1])
    lo, hi = np.maximum(lo, home - half_range), np.minimum(hi, home + half_range)
    q = np.random.default_rng(seed).uniform(lo, hi, size=(n, source.n_joints))
    return _rows_of(source, q), _rows_of(target, q)


def run(config: Config, seed: int) -> list[dict]:
    rows = []
    for p, (src_name, tgt_name, kind) in enumerate(config.pairs):
        if kind != "joints":
            raise ValueError(f"kind must be 'joints'; got {kind!r}")
        source, target = load_description(src_name), load_description(tgt_name)
        if source.n_joints != target.n_joints:
            raise ValueError(f"{src_name} and {tgt_name} have different numbers of joints")
        s = sub_seeds(seed + 7919 * p, 4)
        Zs_pairs, Zt_pairs = _sample(source, target, max(config.sizes), config.half_range, s[0])
        Zs_log, _ = _sample(source, target, config.n_source, config.half_range, s[1])
        _, Zt_test = _sample(source, target, config.n_test, config.half_range, s[2])
        nj = target.n_joints
        inputs, outputs = list(range(nj)), list(range(nj, nj + 3))
        for n in config.sizes:
            fitted = {}
            for mode in ("always", "never"):
                fitted[mode] = learn_target_model(
                    Zs_log,
                    Zs_pairs[:n],
                    Zt_pairs[:n],
                    inputs=inputs,
                    outputs=outputs,
                    learner=config.learner,
                    transfer=mode,
                    n_splits=config.n_splits,
                    random_state=s[3],
                )
            verdict = fitted["always"].verdict  # both modes score both models alike
            held = {}
            for mode, result in fitted.items():
                pred = np.asarray(result.model.predict(Zt_test[:, inputs]))
                err = np.linalg.norm(pred - Zt_test[:, outputs], axis=1)
                held[mode] = float(np.sqrt(np.mean(err**2)))
            kept = "always" if verdict.error_with_transfer < verdict.error_target_only else "never"
            rows.append(
                {
                    "pair": pair_name(src_name, tgt_name),
                    "method": pair_name(src_name, tgt_name),  # the report's table: one a pair
                    "n_target": n,
                    "n_train": n,
                    "heldout_transfer": held["always"],
                    "heldout_target_only": held["never"],
                    "heldout_kept": held[kept],
                    "cv_transfer": verdict.error_with_transfer,
                    "cv_target_only": verdict.error_target_only,
                    "kept": "transfer" if kept == "always" else "target_only",
                    "factor": verdict.factor,
                }
            )
    return rows


def _median(rows, pair, n, column) -> float:
    values = [to_float(r[column]) for r in select(rows, pair=pair, n_target=n)]
    values = [v for v in values if math.isfinite(v)]
    return float(np.median(values)) if values else math.nan


def figures(rows, artefacts, out_dir: Path) -> list[Path]:
    out = []
    for pair in sorted({r["pair"] for r in rows}):
        sizes = sorted({int(to_float(r["n_target"])) for r in select(rows, pair=pair)})
        fig, ax = pyplot().subplots(figsize=(5.5, 4))
        for label, column, style in (
            ("with transfer", "heldout_transfer", {"color": "tab:blue", "marker": "o"}),
            ("target's own rows only", "heldout_target_only", {"color": "tab:gray", "marker": "s"}),
            ("kept by the verdict", "heldout_kept", {"color": "k", "ls": "--", "marker": "x"}),
        ):
            ax.plot(
                sizes, [1e3 * _median(rows, pair, n, column) for n in sizes], label=label, **style
            )
        ax.set(
            xscale="log",
            yscale="log",
            xlabel="target samples N",
            ylabel="held-out end-effector RMSE (mm)",
            title=f"{pair}: the target's model, with and without transfer",
        )
        ax.set_xticks(sizes, [str(n) for n in sizes])
        ax.minorticks_off()
        ax.legend()
        out.append(save_figure(fig, out_dir, f"learn_{pair}"))
    return out


def claims(rows, artefacts) -> list[Claim]:
    """The verdict keeps, on held-out rows, a model within 5 % of the better one."""
    out = []
    for pair in sorted({r["pair"] for r in rows}):
        worst, cells = 0.0, 0
        for r in select(rows, pair=pair):
            better = min(to_float(r["heldout_transfer"]), to_float(r["heldout_target_only"]))
            kept = to_float(r["heldout_kept"])
            if math.isfinite(better) and better > 0 and math.isfinite(kept):
                worst, cells = max(worst, kept / better), cells + 1
        out.append(
            Claim(
                f"{pair}: the saved model is within 5 % of the better of (with transfer, "
                "target only) on held-out rows, every N (issue 24)",
                f"worst ratio {worst:.3f} over {cells} cells",
                cells > 0 and worst <= VERDICT_TOLERANCE,
            )
        )
    return out
