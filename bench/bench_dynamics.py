"""Dynamics of real arms: simulator throughput and the transfer study (BENCHMARKS.md, "Dynamics").

Part 1, throughput: 10^6 samples of the UR10's true inverse dynamics (payload,
armature, friction, noise) through :class:`ArmDynamics` (Pinocchio's
``rneaInParallel``, one thread) against a Python loop over ``pin.rnea``
(timed on 10^5 samples), and forward dynamics (``abaInParallel``).

Part 2, the study: ``lpa reproduce dynamics`` at a scale, through the runner
(cache and resume under ``--out``), then the tables: worst-joint and mean
torque nMSE per method and N, per-joint nMSE at N = 400, the N from which
each method's worst joint stays at or below 0.05, and the closed-loop table.

    .venv/bin/python bench/bench_dynamics.py --throughput-only
    .venv/bin/python bench/bench_dynamics.py --scale quick          # ~2 min
    .venv/bin/python bench/bench_dynamics.py --scale paper --jobs 2 # the full study
    .venv/bin/python bench/bench_dynamics.py --scale paper --pairs ur5_ur10 --runs 1
"""

from __future__ import annotations

import argparse
import math
import platform
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits


def throughput() -> None:
    import pinocchio as pin

    from local_procrustes.robots.dynamics import ArmDynamics, typical_effects

    arm = ArmDynamics("ur10", typical_effects("ur10", random_state=0))
    rng = np.random.default_rng(0)
    n = 10**6
    Q = arm.home + rng.uniform(-1, 1, (n, 6))
    V, A = rng.uniform(-2, 2, (n, 6)), rng.uniform(-4, 4, (n, 6))
    start = time.perf_counter()
    tau = arm.inverse_dynamics(Q, V, A, noise=True, random_state=1)
    t_batch = time.perf_counter() - start
    model, data = arm.model_true, arm.model_true.createData()
    m = 10**5
    out = np.empty((m, 6))
    start = time.perf_counter()
    for i in range(m):
        out[i] = pin.rnea(model, data, Q[i], V[i], A[i])
    t_loop = (time.perf_counter() - start) / m
    start = time.perf_counter()
    arm.forward_dynamics(Q[:m], V[:m], tau[:m])
    t_fd = (time.perf_counter() - start) / m
    print(f"# Throughput ({platform.processor() or platform.machine()}, 1 thread)\n")
    print("| call | us / sample | 10^6 samples (s) |\n| --- | --- | --- |")
    print(
        "| ArmDynamics.inverse_dynamics (batch, all effects + noise) | "
        f"{t_batch:.3g} | {t_batch:.3g} |"
    )
    print(
        f"| Python loop over pin.rnea (rigid body only) | {t_loop * 1e6:.3g} | {t_loop * 1e6:.3g} |"
    )
    print(f"| ArmDynamics.forward_dynamics (batch ABA) | {t_fd * 1e6:.3g} | {t_fd * 1e6:.3g} |")
    print()


def _f(v: float) -> str:
    return "n/a" if math.isnan(v) else f"{v:.3g}"


def tables(rows: list[dict]) -> None:
    from local_procrustes.experiments import dynamics as dyn
    from local_procrustes.experiments._common import select, to_float

    for pair in sorted({r["pair"] for r in rows}):
        scored = select(rows, pair=pair, kind="nmse")
        by = defaultdict(list)
        for r in scored:
            by[(r["method"], to_float(r["n_train"]))].append(r)
        sizes = sorted({n for (m, n) in by if ":" in m and not m.startswith("truth")})
        methods = sorted({m for (m, _) in by if ":" in m and not m.startswith("truth")})
        runs = len({r.get("run") for r in scored})
        print(f"## {pair}: worst-joint torque nMSE (mean over joints in brackets), {runs} run(s)\n")
        print("| method | " + " | ".join(f"N={n:.0f}" for n in sizes) + " | N to reach 0.05 |")
        print("|" + " --- |" * (len(sizes) + 2))
        for m in methods:
            cells = []
            for n in sizes:
                rs = by.get((m, n), [])
                worst = np.mean([to_float(r["nmse_max"]) for r in rs]) if rs else math.nan
                mean = np.mean([to_float(r["nmse_mean"]) for r in rs]) if rs else math.nan
                cells.append(f"{_f(worst)} ({_f(mean)})")
            reach = dyn.samples_to_reach(rows, pair, m)
            print(f"| {m} | " + " | ".join(cells) + f" | {_f(reach)} |")
        for m, n in sorted(by):
            if m == "nominal" or m.startswith("truth"):
                rs = by[(m, n)]
                worst = np.mean([to_float(r["nmse_max"]) for r in rs])
                mean = np.mean([to_float(r["nmse_mean"]) for r in rs])
                print(f"| {m} (N={n:.0f}) | {_f(worst)} ({_f(mean)}) |" + " |" * len(sizes))
        print()
        per_joint = [r for r in scored if to_float(r["n_train"]) in (400.0, 0.0)]
        if per_joint:
            n_j = len([k for k in per_joint[0] if k.startswith("nmse_j") and per_joint[0][k] != ""])
            print(f"### {pair}: per-joint nMSE at N = 400 (and the nominal model)\n")
            print("| method | " + " | ".join(f"j{j}" for j in range(1, n_j + 1)) + " |")
            print("|" + " --- |" * (n_j + 1))
            for m in sorted({r["method"] for r in per_joint}):
                rs = [r for r in per_joint if r["method"] == m]
                vals = [np.mean([to_float(r[f"nmse_j{j}"]) for r in rs]) for j in range(1, n_j + 1)]
                print(f"| {m} | " + " | ".join(_f(v) for v in vals) + " |")
            print()
        track = select(rows, pair=pair, kind="tracking")
        if track:
            print(f"### {pair}: closed-loop tracking of a held-out path (feed-forward + PD)\n")
            print("| model | N | joint RMSE (rad) | tip RMSE (mm) | max joint error (rad) |")
            print("| --- | --- | --- | --- | --- |")
            for m in sorted({r["method"] for r in track}):
                rs = [r for r in track if r["method"] == m]
                j = np.mean([to_float(r["joint_rmse"]) for r in rs])
                t = np.mean([to_float(r["task_rmse"]) for r in rs])
                mx = np.mean([to_float(r["joint_max"]) for r in rs])
                print(f"| {m} | {rs[0]['n_train']} | {_f(j)} | {_f(t * 1000)} | {_f(mx)} |")
            print()
    print("## Claims\n")
    from local_procrustes.report import claims_table

    print(claims_table(dyn.claims(rows)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scale", default="quick", choices=("tiny", "quick", "paper"))
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default="bench_out/dynamics")
    parser.add_argument("--throughput-only", action="store_true")
    parser.add_argument("--no-throughput", action="store_true")
    parser.add_argument("--pairs", nargs="+", help="override the scale's pairs")
    parser.add_argument("--runs", type=int, help="override the scale's n_runs")
    parser.add_argument("--learners", nargs="+", help="override the scale's learners")
    args = parser.parse_args()
    with threadpool_limits(1):
        if not args.no_throughput:
            throughput()
        if args.throughput_only:
            return
        from local_procrustes.experiments import config_for
        from local_procrustes.report import read_results_csv, write_results_csv
        from local_procrustes.runner import run_experiment

        overrides = {
            k: v
            for k, v in (("pairs", args.pairs), ("n_runs", args.runs), ("learners", args.learners))
            if v is not None
        }
        config = config_for("dynamics", args.scale, overrides)
        start, cpu = time.perf_counter(), time.process_time()
        result = run_experiment(
            "dynamics",
            config,
            base_seed=args.seed,
            cache_dir=Path(args.out) / "cache",
            jobs=args.jobs,
            progress=False,
        )
        elapsed, cpu = time.perf_counter() - start, time.process_time() - cpu
        path = Path(args.out) / f"results_{args.scale}.csv"
        path.parent.mkdir(parents=True, exist_ok=True)
        write_results_csv(result.rows, path)
        print(
            f"# Study, scale {args.scale}, {config.n_runs} run(s), {elapsed:.0f} s wall, "
            f"{cpu:.0f} s CPU of this process ({args.jobs} job(s))\n"
        )
        tables(read_results_csv(path))


if __name__ == "__main__":
    main()
