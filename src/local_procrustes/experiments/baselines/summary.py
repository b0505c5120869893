"""Aggregation, tables, figures and claims of the baselines study, from saved rows only."""

from __future__ import annotations

import numpy as np

from .config import ARMS, MAPPING_NAMES, MODEL_METHODS


def samples_to_target(n_train: np.ndarray, rmse: np.ndarray, goal: float) -> float:
    """Smallest N at which the (log-log interpolated) error curve reaches `goal`.

    Returns ``nan`` if the curve never reaches it on the measured grid, and the
    first N if it is already there.
    """
    n = np.asarray(n_train, dtype=float)
    e = np.asarray(rmse, dtype=float)
    order = np.argsort(n)
    n, e = n[order], e[order]
    if e[0] <= goal:
        return float(n[0])
    for i in range(1, len(n)):
        if e[i] <= goal:
            # Interpolate log e linearly in log n between the bracketing sizes.
            t = (np.log(goal) - np.log(e[i - 1])) / (np.log(e[i]) - np.log(e[i - 1]))
            return float(np.exp(np.log(n[i - 1]) + t * (np.log(n[i]) - np.log(n[i - 1]))))
    return float("nan")


# -- aggregation, tables and figures (from saved rows; CSV cells may be strings) ----------------

_MAPPING_LABELS = {
    "pa": "PA",
    "lpa": "LPA (rmse)",
    "lpa_paper": "LPA (paper eq. 8)",
    "lpa_shrunk": "LPA + CV shrinkage (c)",
    "lpa_joint": "LPA, joint-space clusters (b)",
    "lpa_std": "LPA, standardised PCA (b)",
    "gmr": "GMR",
    "gp": "GP (ARD)",
    "krr": "kernel ridge",
    "knn": "k-NN",
    "mlp": "MLP",
}
_METHOD_LABELS = {
    "none": "no transfer",
    "pa": "PA transfer",
    "lpa": "LPA transfer",
    "lpa+res": "LPA transfer + residual GP (a)",
    "feature": "feature transfer (d)",
    "lpa_direct": "LPA of source FK, no learner",
    "lpa_direct+res": "LPA of source FK + residual GP (a)",
}


def _f(value) -> float:
    if value is None or value == "":
        return float("nan")
    return float(value)


def aggregate(rows, kind: str, **where) -> dict[tuple, dict[float, tuple[float, float, int]]]:
    """``{(arm, method, learner): {n: (rmse, success, n_runs, fit_time)}}``, medians over runs."""
    groups: dict[tuple, dict[float, list]] = {}
    for row in rows:
        if row.get("kind") != kind or any(str(row.get(k)) != str(v) for k, v in where.items()):
            continue
        key = (row["arm"], row["method"], row.get("learner") or "")
        groups.setdefault(key, {}).setdefault(_f(row["n_train"]), []).append(
            (_f(row["rmse"]), _f(row["success_rate"]), _f(row.get("fit_time")))
        )
    out = {}
    for key, by_n in groups.items():
        # Medians over runs: one failed GP hyperparameter optimisation in a run
        # (it happens, see BENCHMARKS.md) must not decide a cell.
        out[key] = {
            n: (
                float(np.median([v[0] for v in vals])),
                float(np.median([v[1] for v in vals])),
                len(vals),
                float(np.median([v[2] for v in vals])),
            )
            for n, vals in sorted(by_n.items())
        }
    return out


def _cell(stats) -> str:
    if stats is None:
        return "–"
    rmse, success = stats[0], stats[1]
    mm = rmse * 1000
    text = f"{mm:.3g}" if mm >= 0.01 else f"{mm:.1e}"
    return f"{text} ({success * 100:.0f} %)"


def tables(rows) -> str:
    """Markdown tables: mapping errors, model errors and samples-to-ground-truth per arm."""
    out = []
    maps = aggregate(rows, "mapping")
    models = aggregate(rows, "model")
    truth = aggregate(rows, "truth")
    arms = [a for a in ARMS if any(k[0] == a for k in maps) or any(k[0] == a for k in models)]
    for arm in arms:
        ns = sorted({n for k, v in {**maps, **models}.items() if k[0] == arm for n in v})
        head = "| method | " + " | ".join(f"N={int(n)}" for n in ns) + " | fit s (N) |"
        sep = "|" + "---|" * (len(ns) + 2)
        out += [
            f"\n**{arm}: mapping end-effector RMSE, mm (share < 1 cm), median over runs**\n",
            head,
            sep,
        ]
        for name in MAPPING_NAMES:
            stats = maps.get((arm, name, ""))
            if not stats:
                continue
            n_big = (
                max(n for n in stats if not np.isnan(stats[n][3]))
                if any(not np.isnan(s[3]) for s in stats.values())
                else None
            )
            t = f"{stats[n_big][3]:.2g} ({int(n_big)})" if n_big else "–"
            cells = " | ".join(_cell(stats.get(n)) for n in ns)
            out.append(f"| {_MAPPING_LABELS.get(name, name)} | {cells} | {t} |")
        out += [
            f"\n**{arm}: target model RMSE, mm (share < 1 cm), median over runs; ground truth "
            "in the last column**\n",
            "| learner | method | " + " | ".join(f"N={int(n)}" for n in ns) + " | truth |",
            "|" + "---|" * (len(ns) + 3),
        ]
        learners = sorted({k[2] for k in models if k[0] == arm and k[2]}, key=_learner_order)
        for learner in learners:
            t = truth.get((arm, "truth", learner))
            t_cell = _cell(next(iter(t.values()))) if t else "–"
            for method in MODEL_METHODS:
                stats = models.get((arm, method, learner))
                if not stats:
                    continue
                cells = " | ".join(_cell(stats.get(n)) for n in ns)
                out.append(f"| {learner} | {_METHOD_LABELS[method]} | {cells} | {t_cell} |")
        stats = models.get((arm, "lpa_direct", ""))
        if stats:
            cells = " | ".join(_cell(stats.get(n)) for n in ns)
            out.append(f"| – | {_METHOD_LABELS['lpa_direct']} | {cells} | – |")
    out.append(efficiency_table(rows))
    return "\n".join(out) + "\n"


def _learner_order(name: str) -> int:
    order = ("lwpr", "gp", "knn", "mlp")
    return order.index(name) if name in order else len(order)


def samples_needed(rows, tolerance: float = 0.10) -> dict[tuple, tuple[float, float]]:
    """``{(arm, learner, method): (N, truth rmse)}``: target samples to reach the truth + 10 %.

    N is interpolated log-log on the median curve over runs; NaN when the curve
    never gets within ``(1 + tolerance)`` of the ground-truth model's error.
    """
    models = aggregate(rows, "model")
    truth = aggregate(rows, "truth")
    out = {}
    for (arm, method, learner), stats in models.items():
        t = truth.get((arm, "truth", learner))
        if not t:
            continue
        goal = next(iter(t.values()))[0]
        ns = np.array(list(stats))
        errs = np.array([stats[n][0] for n in ns])
        out[(arm, learner, method)] = (
            samples_to_target(ns, errs, (1 + tolerance) * goal),
            goal,
        )
    return out


def efficiency_table(rows, tolerance: float = 0.10) -> str:
    """Markdown table of :func:`samples_needed`."""
    need = samples_needed(rows, tolerance)
    methods = [m for m in MODEL_METHODS if any(k[2] == m for k in need)]
    lines = [
        f"\n**Target samples N needed to get within {tolerance:.0%} of the ground-truth "
        "model's error** (> max: never on the measured grid)\n",
        "| arm | learner | truth RMSE mm | "
        + " | ".join(_METHOD_LABELS[m] for m in methods)
        + " |",
        "|" + "---|" * (len(methods) + 3),
    ]
    models = aggregate(rows, "model")
    for arm in ARMS:
        for learner in sorted({k[1] for k in need if k[0] == arm}, key=_learner_order):
            goal = next(v[1] for k, v in need.items() if k[0] == arm and k[1] == learner)
            cells = []
            for m in methods:
                if (arm, learner, m) not in need:
                    cells.append("–")
                    continue
                n = need[(arm, learner, m)][0]
                top = int(max(models[(arm, m, learner)]))
                cells.append(f"> {top}" if np.isnan(n) else f"{n:.0f}")
            lines.append(f"| {arm} | {learner} | {goal * 1000:.3g} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def figures(rows, artefacts=None, out_dir=".") -> list:
    """PNGs: mapping error vs N, model error vs N per learner, samples-to-truth bars."""
    from pathlib import Path

    from .._common import pyplot, save_figure

    plt = pyplot()
    from matplotlib.ticker import NullFormatter

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    maps = aggregate(rows, "mapping")
    models = aggregate(rows, "model")
    truth = aggregate(rows, "truth")
    arms = [a for a in ARMS if any(k[0] == a for k in {**maps, **models})]
    if not arms:
        return paths
    noise = {str(r.get("noise")) for r in rows}
    tag = "" if noise <= {"0.0", "0"} else "_noisy"

    fig, axes = plt.subplots(1, len(arms), figsize=(5 * len(arms), 4), squeeze=False)
    for ax, arm in zip(axes[0], arms, strict=True):
        for name in MAPPING_NAMES:
            stats = maps.get((arm, name, ""))
            if stats:
                ns = list(stats)
                style = "-" if name.startswith(("pa", "lpa")) else "--"
                ax.plot(
                    ns,
                    [stats[n][0] for n in ns],
                    style,
                    marker="o",
                    ms=3,
                    label=_MAPPING_LABELS[name],
                )
        ax.set(
            xscale="log", yscale="log", xlabel="N pairs", ylabel="mapping EE RMSE (m)", title=arm
        )
        ax.axhline(0.01, color="grey", lw=0.8, ls=":")
    axes[0][0].legend(fontsize=7)
    paths.append(save_figure(fig, out_dir, f"baselines_mapping{tag}"))

    learners = sorted({k[2] for k in models if k[2]}, key=_learner_order)
    fig, axes = plt.subplots(
        len(arms), len(learners), figsize=(3.6 * len(learners), 3.2 * len(arms)), squeeze=False
    )
    for i, arm in enumerate(arms):
        for j, learner in enumerate(learners):
            ax = axes[i][j]
            for method in MODEL_METHODS:
                stats = models.get((arm, method, learner))
                if stats:
                    ns = list(stats)
                    ax.plot(
                        ns,
                        [stats[n][0] for n in ns],
                        marker="o",
                        ms=3,
                        label=_METHOD_LABELS[method],
                    )
            t = truth.get((arm, "truth", learner))
            if t:
                ax.axhline(
                    next(iter(t.values()))[0], color="k", lw=0.8, ls="--", label="ground truth"
                )
            ax.set(xscale="log", yscale="log", title=f"{arm}, {learner}")
            ax.xaxis.set_minor_formatter(NullFormatter())
            if i == len(arms) - 1:
                ax.set_xlabel("N target samples")
            if j == 0:
                ax.set_ylabel("model RMSE (m)")
    # The GP panel has every method (the learner-free LPA + residual GP too).
    axes[0][min(1, len(learners) - 1)].legend(fontsize=6)
    fig.tight_layout()
    paths.append(save_figure(fig, out_dir, f"baselines_models{tag}"))

    need = samples_needed(rows)
    keys = [(a, lr) for a in arms for lr in learners if (a, lr, "none") in need]
    if keys:
        fig, ax = plt.subplots(figsize=(max(6, 0.9 * len(keys)), 3.6))
        methods = [m for m in ("none", "lpa", "lpa+res", "feature") if any(k[2] == m for k in need)]
        width = 0.8 / len(methods)
        for j, m in enumerate(methods):
            vals, never = [], []
            for a, lr in keys:
                n = need.get((a, lr, m), (np.nan,))[0]
                top = max(models[(a, m, lr)]) if (a, m, lr) in models else np.nan
                vals.append(n if not np.isnan(n) else 2 * top)
                never.append(bool(np.isnan(n)))
            x = np.arange(len(keys)) + j * width
            color = f"C{j}"
            ok = ~np.array(never)
            vals = np.array(vals)
            ax.bar(x[ok], vals[ok], width, color=color, label=_METHOD_LABELS[m])
            # Not reached on the grid: a pale hatched bar at twice the largest N measured.
            ax.bar(x[~ok], vals[~ok], width, color=color, alpha=0.3, hatch="//")
        ax.set_xticks(np.arange(len(keys)) + 0.4 - width / 2)
        ax.set_xticklabels([f"{a}\n{lr}" for a, lr in keys], fontsize=7)
        ax.set(yscale="log", ylabel="N to truth + 10 %\n(hatched: not reached)")
        ax.legend(fontsize=7)
        paths.append(save_figure(fig, out_dir, f"baselines_efficiency{tag}"))
    return paths


def claims(rows, artefacts=None) -> list:
    """The paper's data-efficiency claim for 2-link + LWPR, and the GP baseline of issue 6."""
    from .._common import Claim

    need = samples_needed(rows)
    out = []
    lpa = need.get(("2link", "lwpr", "lpa"))
    none = need.get(("2link", "lwpr", "none"))
    if lpa and none:
        holds = None
        if not np.isnan(lpa[0]):
            holds = bool(np.isnan(none[0]) or none[0] > 2 * lpa[0])
        out.append(
            Claim(
                "2-link + LWPR: ~200 target samples reach the ground truth with LPA, "
                "well over 1000 without",
                f"LPA {lpa[0]:.0f}, no transfer {none[0]:.0f} (NaN: not on the grid)",
                holds,
            )
        )
    models = aggregate(rows, "model")
    for arm in ARMS:
        gp = models.get((arm, "none", "gp"))
        best = [v for (a, m, lr), v in models.items() if a == arm and m in ("pa", "lpa") and lr]
        if gp and best:
            n = min(gp)
            t_best = min(v[n][0] for v in best if n in v)
            out.append(
                Claim(
                    f"{arm}: transfer beats a GP on the N = {int(n)} target points",
                    f"GP {gp[n][0] * 1000:.3g} mm, best PA/LPA transfer {t_best * 1000:.3g} mm",
                    bool(t_best < gp[n][0]),
                )
            )
    return out
