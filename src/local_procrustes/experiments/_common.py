"""Helpers shared by the experiment modules: seeds, mappings, runs, rows, claims, figures."""

from __future__ import annotations

import dataclasses
import math
from collections import defaultdict
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..datasets import paired_samples
from ..mappings import make_mapping
from ..transfer import (
    TransferResult,
    ground_truth,
    make_learner,
    no_transfer,
    transfer_and_evaluate,
)


@dataclass(frozen=True)
class Claim:
    """One line of a report's claims table: paper claim | measured here | holds?"""

    claim: str
    measured: str
    holds: bool | None
    """True / False, or None when the data cannot decide (e.g. a size was not run)."""


def sub_seeds(seed: int, n: int) -> list[int]:
    """`n` independent integer seeds derived from `seed` (NumPy SeedSequence)."""
    state = np.random.SeedSequence(seed).generate_state(n, dtype=np.uint32)
    return [int(s) for s in state]


def learner_for(name: str, params: dict[str, Any], seed: int):
    """The model learner of a config, seeded when it takes a ``random_state``."""
    learner = make_learner(name, **params)
    if "random_state" in learner.get_params():
        learner.set_params(random_state=seed)
    return learner


# Wall-clock times differ from run to run; rows hold only what the seed decides,
# so that results.csv is the same serially, in parallel, on a cluster and after a resume.
_NONDETERMINISTIC = ("mapping_time", "model_time")


def result_row(result: TransferResult, **extra: Any) -> dict[str, Any]:
    """A TransferResult as a row (without its timings), extra columns (e.g. ``target_l1``) first."""
    row = dict(extra)
    row.update({k: v for k, v in result.as_row().items() if k not in _NONDETERMINISTIC})
    return row


def joint_rows(arm, q: np.ndarray) -> np.ndarray:
    """Rows ``[theta, x]`` of `arm`: the configurations `q` and their end-effector positions."""
    return np.hstack([q, arm.fk(q)])


def mapping_for(method: str, config, seed: int):
    """The unfitted mapping of `method`: PA for ``'pa'``, else LPA with the config's settings.

    `config` provides LPA's ``latent_dim``, ``n_min``, ``c_min`` and ``cluster_error``.
    """
    if method == "pa":
        return make_mapping("pa")
    return make_mapping(
        "lpa",
        latent_dim=config.latent_dim,
        n_min=config.n_min,
        c_min=config.c_min,
        cluster_error=config.cluster_error,
        random_state=seed,
    )


def method_result(
    method: str,
    config,
    mapping_seed: int,
    Z_source: np.ndarray,
    Zs_pairs: np.ndarray,
    Zt_pairs: np.ndarray,
    q_test: np.ndarray,
    x_test: np.ndarray,
    *,
    n_joints: int,
    learner,
    Z_target_true: np.ndarray,
) -> TransferResult:
    """The target model of `method` learnt from one set of pairs, scored on the test points.

    ``'no_transfer'``: the learner on the pairs' target rows alone. Any other
    method: its :func:`mapping_for` (seeded with `mapping_seed`) fitted on the
    pairs transfers `Z_source` (mapping error against `Z_target_true`), and the
    learner trains on what ``config.train_on`` says.
    """
    if method == "no_transfer":
        return no_transfer(Zt_pairs, q_test, x_test, n_joints=n_joints, learner=learner)
    return transfer_and_evaluate(
        mapping_for(method, config, mapping_seed),
        Z_source,
        Zs_pairs,
        Zt_pairs,
        q_test,
        x_test,
        n_joints=n_joints,
        learner=learner,
        Z_target_true=Z_target_true,
        train_on=config.train_on,
        method=method,
    )


def joint_space_rows(
    source, target, config, seed: int, *, tuned_params: dict[str, Any] | None = None
) -> list[dict]:
    """One run of two arms paired in joint space (same joint angles), as rows.

    Every method of ``config.methods`` at every size of ``config.sizes``, then
    the ground-truth model (the learner on ``config.n_truth`` true target rows;
    ``n_train = n_truth``) and, unless `tuned_params` is None, a second one
    (method ``ground_truth_tuned``) whose learner params are updated with them.
    The run's seeds (``sub_seeds(seed, 4 + 2 * len(sizes))``) go to the source
    data, the test points, the learner and the truth data, then two per size:
    its pairs and its mapping.

    `config` provides ``sizes``, ``methods``, ``n_source``, ``n_test``,
    ``n_truth``, ``learner``, ``learner_params`` and what :func:`method_result`
    needs.
    """
    seeds = sub_seeds(seed, 4 + 2 * len(config.sizes))
    Z_source, Z_true = paired_samples(source, target, config.n_source, random_state=seeds[0])
    q_test = target.sample(config.n_test, random_state=seeds[1])
    x_test = target.fk(q_test)
    n_joints = target.n_joints
    learner = learner_for(config.learner, config.learner_params, seeds[2])
    rows = []
    for i, n in enumerate(config.sizes):
        Zs_pairs, Zt_pairs = paired_samples(source, target, n, random_state=seeds[4 + 2 * i])
        for method in config.methods:
            result = method_result(
                method,
                config,
                seeds[5 + 2 * i],
                Z_source,
                Zs_pairs,
                Zt_pairs,
                q_test,
                x_test,
                n_joints=n_joints,
                learner=learner,
                Z_target_true=Z_true,
            )
            rows.append(result_row(result))
    Z_truth = joint_rows(target, target.sample(config.n_truth, random_state=seeds[3]))
    rows.append(
        result_row(ground_truth(Z_truth, q_test, x_test, n_joints=n_joints, learner=learner))
    )
    if tuned_params is not None:
        tuned = learner_for(config.learner, {**config.learner_params, **tuned_params}, seeds[2])
        rows.append(
            result_row(
                ground_truth(
                    Z_truth,
                    q_test,
                    x_test,
                    n_joints=n_joints,
                    learner=tuned,
                    method="ground_truth_tuned",
                )
            )
        )
    return rows


def to_float(value: Any) -> float:
    """A CSV cell (or row value) as float; empty and None give NaN."""
    if value is None or value == "":
        return math.nan
    return float(value)


def select(rows: Iterable[dict], **where: Any) -> list[dict]:
    """Rows whose columns equal the given values (compared as strings, as in a CSV)."""
    out = []
    for row in rows:
        if all(str(row.get(k)) == str(v) for k, v in where.items()):
            out.append(row)
    return out


def curve(
    rows: Iterable[dict], method: str, column: str, x: str = "n_train"
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean and standard deviation of `column` over runs, per value of `x`, for one method."""
    groups: dict[float, list[float]] = defaultdict(list)
    for row in rows:
        if row.get("method") == method:
            value = to_float(row.get(column))
            if not math.isnan(value):
                groups[to_float(row[x])].append(value)
    xs = np.array(sorted(groups))
    means = np.array([np.mean(groups[k]) for k in xs])
    stds = np.array([np.std(groups[k]) for k in xs])
    return xs, means, stds


def mean_of(rows: Iterable[dict], column: str, **where: Any) -> float:
    """Mean of `column` over the rows matching `where` (NaN if none)."""
    values = [to_float(r.get(column)) for r in select(rows, **where)]
    values = [v for v in values if not math.isnan(v)]
    return float(np.mean(values)) if values else math.nan


def first_reaching(xs: np.ndarray, ys: np.ndarray, level: float) -> float:
    """Smallest x from which every later y stays at or below `level` (NaN if never)."""
    ok = ys <= level
    for i in range(len(xs)):
        if ok[i:].all():
            return float(xs[i])
    return math.nan


def mm(value: float) -> str:
    """A length in metres formatted in millimetres."""
    return "n/a" if math.isnan(value) else f"{value * 1000:.2f} mm"


def with_overrides(config, overrides: dict[str, Any]):
    """A copy of a frozen config with some fields replaced (lists become tuples).

    Raises
    ------
    ValueError
        If a key is not a field of the config.
    """
    fields = {f.name: f for f in dataclasses.fields(config)}
    unknown = sorted(set(overrides) - set(fields))
    if unknown:
        raise ValueError(
            f"unknown setting(s) {unknown} for {type(config).__module__}.Config; "
            f"known: {sorted(fields)}"
        )

    def coerce(value):
        if isinstance(value, list):
            return tuple(coerce(v) for v in value)
        return value

    return dataclasses.replace(config, **{k: coerce(v) for k, v in overrides.items()})


def save_figure(fig, out_dir: Path, name: str) -> Path:
    """Save a matplotlib figure as PNG into `out_dir` and close it."""
    import matplotlib.pyplot as plt

    path = Path(out_dir) / f"{name}.png"
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def pyplot():
    """matplotlib.pyplot on the headless Agg backend."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def plot_curves(
    ax,
    rows: Sequence[dict],
    methods: Sequence[str],
    column: str,
    styles: dict[str, dict] | None = None,
    label: Callable[[str], str] = str.upper,
    prefix: str = "",
) -> None:
    """Mean ± std over runs of `column` against ``n_train``, one line per method.

    The rows of a method are those whose ``method`` is ``prefix + method``; its
    style and label are looked up by `method` alone.
    """
    styles = styles or {}
    for method in methods:
        xs, means, stds = curve(rows, prefix + method, column)
        if len(xs) == 0:
            continue
        (line,) = ax.plot(
            xs, means, marker="o", ms=3, label=label(method), **styles.get(method, {})
        )
        low = np.maximum(means - stds, 1e-12)
        ax.fill_between(xs, low, means + stds, alpha=0.15, color=line.get_color())
