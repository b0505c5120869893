"""The verdict of ``learn_target_model`` against held-out truth (issue 24).

For every pair of ``bench_realarms`` (UR5 -> UR10, UR3 -> UR5, Panda -> xArm7 with
the same commands; Panda -> UR5 matched by position) and N in ``--sizes``, the
target's model ``q -> x`` (its forward kinematics, from the target columns of the
pairs) is learned by :func:`local_procrustes.transfer.learn_target_model` with the
defaults (``mapping='auto'``, ``learner='gp'``, ``transfer='auto'``, 3 folds) from N
pairs and ``--n-log`` source rows (a separate draw, the source's log). The model it
did not keep is fitted too (the target-only GP on the N target rows, or the
with-transfer model: the default mapping on all pairs, the log transferred, the GP on
it plus the N rows), and both are scored on ``--n-test`` held-out target rows. The
goal: the saved model's held-out RMSE <= 1.05x the better of the two.

``--learners`` instead compares the learners of the target-only model (the library's
GP experts, LWPR with the paper's setting, scikit-learn's ARD GP) at N = 200 and 1000.

One JSON line per cell goes to ``--out``; ``--table`` prints the Markdown tables.

    .venv/bin/python bench/bench_learn.py                  # 4 pairs x N = 100, 200, 1000
    .venv/bin/python bench/bench_learn.py --learners
    .venv/bin/python bench/bench_learn.py --table
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from local_procrustes._threads import limit_threads
from local_procrustes.experiments import realarms
from local_procrustes.models import make_gp
from local_procrustes.models.target import TargetModel
from local_procrustes.transfer import learn_target_model, make_mapping

PAIRS = {realarms.pair_name(s, t): (s, t, k) for s, t, k in realarms.Config().pairs}
SIZES = (100, 200, 1000)
GOAL = 1.05


def _rmse_mm(model, X, Y) -> float:
    pred = np.asarray(model.predict(X)).reshape(Y.shape)
    return 1000 * float(np.sqrt(np.mean(np.sum((pred - Y) ** 2, axis=1))))


def _data(pair: str, n: int, n_log: int, n_test: int):
    source, target, kind = PAIRS[pair]
    p = list(PAIRS).index(pair)
    Zs, Zt, tgt = realarms.make_pairs(source, target, kind, n, 100 + p)
    log = realarms.make_pairs(source, target, kind, n_log, 200 + p)[0]
    test = realarms.make_pairs(source, target, kind, n_test, 300 + p)[1]
    return Zs, Zt, log, test, tgt.n_joints


def verdict_cell(pair: str, n: int, args) -> dict:
    Zs, Zt, log, test, nj = _data(pair, n, args.n_log, args.n_test)
    ins, outs = list(range(nj)), list(range(nj, Zt.shape[1]))
    start = time.perf_counter()
    model, verdict = learn_target_model(log, Zs, Zt, inputs=ins, outputs=outs, random_state=0)
    learn_s = time.perf_counter() - start
    X_test, Y_test = test[:, :nj], test[:, nj:]
    saved = _rmse_mm(model, X_test, Y_test)
    if verdict.kept == "transfer":
        other = TargetModel(random_state=0).fit(Zt[:, :nj], Zt[:, nj:])
        with_t, own = saved, _rmse_mm(other, X_test, Y_test)
    else:
        mapping = make_mapping("auto", random_state=0).fit(Zs, Zt)
        rows = np.vstack([np.asarray(mapping.predict(log)).reshape(len(log), -1), Zt])
        other = TargetModel(random_state=0).fit(rows[:, :nj], rows[:, nj:])
        with_t, own = _rmse_mm(other, X_test, Y_test), saved
    best = min(with_t, own)
    return {
        "pair": pair,
        "n": n,
        "kept": verdict.kept,
        "factor": verdict.factor,
        "cv_with_transfer_mm": 1000 * verdict.error_with_transfer,
        "cv_target_only_mm": 1000 * verdict.error_target_only,
        "heldout_with_transfer_mm": with_t,
        "heldout_target_only_mm": own,
        "heldout_saved_mm": saved,
        "ratio_to_best": saved / best,
        "goal_met": bool(saved <= GOAL * best),
        "learn_s": learn_s,
        "n_log": args.n_log,
        "n_test": args.n_test,
        "message": verdict.message,
    }


def learner_cell(pair: str, n: int, learner: str, args) -> dict:
    _, Zt, _, test, nj = _data(pair, n, 1, args.n_test)
    if learner == "sklearn_gp":
        model = make_gp(nj, random_state=0)
    else:
        model = TargetModel(learner, random_state=0)
    start = time.perf_counter()
    model.fit(Zt[:, :nj], Zt[:, nj:])
    fit_s = time.perf_counter() - start
    return {
        "pair": pair,
        "n": n,
        "learner": learner,
        "heldout_mm": _rmse_mm(model, test[:, :nj], test[:, nj:]),
        "fit_s": fit_s,
        "n_test": args.n_test,
    }


def table(path: Path) -> str:
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    verdicts = {(r["pair"], r["n"]): r for r in rows if "kept" in r}
    learners = {(r["pair"], r["n"], r["learner"]): r for r in rows if "learner" in r}
    out = []
    if verdicts:
        out += [
            "| pair | N | k-fold RMSE with transfer / own rows (mm) | factor | kept | held-out "
            "RMSE with transfer / own rows (mm) | saved / best | <= 1.05x | learn (s) |",
            "|---|---:|---:|---:|---|---:|---:|---|---:|",
        ]
        for (pair, n), r in verdicts.items():
            out.append(
                f"| {pair.replace('_', ' -> ')} | {n} | {r['cv_with_transfer_mm']:.3g} / "
                f"{r['cv_target_only_mm']:.3g} | {r['factor']:.3g} | {r['kept']} | "
                f"{r['heldout_with_transfer_mm']:.3g} / {r['heldout_target_only_mm']:.3g} | "
                f"{r['ratio_to_best']:.3f} | {'yes' if r['goal_met'] else 'no'} | "
                f"{r['learn_s']:.0f} |"
            )
        met = sum(r["goal_met"] for r in verdicts.values())
        out.append(f"\nGoal (saved <= 1.05x the better): met in {met} of {len(verdicts)} cells.")
    if learners:
        names = list(dict.fromkeys(k[2] for k in learners))
        out += [
            "",
            "| pair | N | " + " | ".join(f"{m} held-out RMSE (mm) / fit (s)" for m in names) + " |",
            "|---|---:|" + "---:|" * len(names),
        ]
        for pair, n in dict.fromkeys(k[:2] for k in learners):
            cells = []
            for m in names:
                r = learners.get((pair, n, m))
                cells.append("" if r is None else f"{r['heldout_mm']:.3g} / {r['fit_s']:.1f}")
            out.append(f"| {pair.replace('_', ' -> ')} | {n} | " + " | ".join(cells) + " |")
    return "\n".join(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", nargs="+", default=list(PAIRS), choices=list(PAIRS))
    parser.add_argument("--sizes", nargs="+", type=int, default=list(SIZES))
    parser.add_argument("--n-log", type=int, default=10_000)
    parser.add_argument("--n-test", type=int, default=5000)
    parser.add_argument("--learners", action="store_true", help="compare the learners")
    parser.add_argument("--out", type=Path, default=Path("results/bench_learn.jsonl"))
    parser.add_argument("--table", action="store_true", help="print the tables and exit")
    args = parser.parse_args()
    if args.table:
        print(table(args.out))
        return
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with limit_threads(1):
        for pair in args.pairs:
            for n in args.sizes if not args.learners else (200, 1000):
                if args.learners:
                    rows = [learner_cell(pair, n, m, args) for m in ("gp", "lwpr", "sklearn_gp")]
                else:
                    rows = [verdict_cell(pair, n, args)]
                for row in rows:
                    with args.out.open("a") as fh:
                        fh.write(json.dumps(row) + "\n")
                    print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
