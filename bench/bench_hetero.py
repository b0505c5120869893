"""Different numbers of joints: global vs per-cluster shared-space projections (BENCHMARKS.md).

For the three pairs of ``lpa reproduce hetero`` (3-DoF -> 2-link, UR10 -> UR5,
Panda -> UR5; see :mod:`local_procrustes.experiments.hetero`) and several
shared widths J, every mapping is fitted on N pairs and scored on held-out
source points of the shared workspace:

* ``x_rmse``: RMSE of the mapping's end-effector columns against the true
  corresponding position (m);
* ``exec_rmse``: RMSE of the target's forward kinematics of the transferred
  joints against that position (m): where the transferred joints really put
  the target;
* K, fit and predict times (s, this machine, single thread).

Mappings: PA in the shared space, LPA with global projections, LPA with
per-cluster projections, and LPA without a shared space (its local maps are
rectangular least-squares maps between the full widths) as the reference.
For the real arms the correspondences of ``workspace_pairs(method='ik')`` are
used, plus one row with ``method='paths'`` (random paths), the set-up whose
failure is recorded in BENCHMARKS.md.

    .venv/bin/python bench/bench_hetero.py --quick   # N = 800, one seed (~3 min)
    .venv/bin/python bench/bench_hetero.py           # N = 400 and 1600, three seeds
"""

from __future__ import annotations

import argparse
import dataclasses
import platform
import time

import numpy as np

from local_procrustes import LocalProcrustes, Procrustes
from local_procrustes._threads import limit_threads
from local_procrustes.experiments import hetero

J_VALUES = {"toy": (2, 3, 4), "ur10_ur5": (3, 6, 9), "panda_ur5": (3, 6, 9)}


def _scores(pair, config, est, test) -> dict[str, float]:
    _, target = hetero.arms(pair, config)
    n = target.n_joints
    start = time.perf_counter()
    Z = est.predict(test.Z_source)
    t_pred = time.perf_counter() - start
    x_true = test.Z_target[:, n:]
    x_err = np.linalg.norm(Z[:, n:] - x_true, axis=1)
    exec_err = np.linalg.norm(target.fk(Z[:, :n]) - x_true, axis=1)
    return {
        "x_rmse": float(np.sqrt(np.mean(x_err**2))),
        "exec_rmse": float(np.sqrt(np.mean(exec_err**2))),
        "predict_s": t_pred,
    }


def _mappings(config, J, width, seed):
    n_min = hetero.lpa_n_min(config, width)
    common = {"n_min": n_min, "c_min": config.c_min, "random_state": seed}
    yield "PA", Procrustes(shared_dim=J)
    yield "LPA global", LocalProcrustes(shared_dim=J, projection="global", **common)
    yield "LPA per-cluster", LocalProcrustes(shared_dim=J, projection="local", **common)


def bench(pairs, sizes, seeds, n_test):
    rows = []
    for pair in pairs:
        for pair_method in ("ik", "paths") if pair != "toy" else ("-",):
            config = dataclasses.replace(
                hetero.Config(), pair_method="ik" if pair_method == "-" else pair_method
            )
            source, _ = hetero.arms(pair, config)
            width = source.n_joints + source.n_outputs
            j_values = J_VALUES[pair] if pair_method in ("ik", "-") else J_VALUES[pair][-1:]
            for seed in seeds:
                test = hetero.pairs_for(pair, config, n_test, 1000 + seed)
                for n in sizes:
                    train = hetero.pairs_for(pair, config, n, seed)
                    candidates = [
                        (J, name, est)
                        for J in j_values
                        for name, est in _mappings(config, J, width, seed)
                    ]
                    n_min = hetero.lpa_n_min(config, width)
                    candidates.append(
                        (
                            None,
                            "LPA full width",
                            LocalProcrustes(n_min=n_min, c_min=config.c_min, random_state=seed),
                        )
                    )
                    for J, name, est in candidates:
                        start = time.perf_counter()
                        est.fit(train.Z_source, train.Z_target)
                        fit_s = time.perf_counter() - start
                        row = {
                            "pair": pair,
                            "pairs": pair_method,
                            "seed": seed,
                            "N": n,
                            "J": "-" if J is None else J,
                            "mapping": name,
                            "K": int(getattr(est, "n_clusters_", 1)),
                            "fit_s": fit_s,
                        }
                        row.update(_scores(pair, config, est, test))
                        rows.append(row)
                        print(_fmt(row), flush=True)
    return rows


def _fmt(row) -> str:
    return (
        f"{row['pair']:>9} {row['pairs']:>5} N={row['N']:<5} J={row['J']!s:<2} "
        f"{row['mapping']:<16} K={row['K']:<4} x {row['x_rmse'] * 1000:9.3f} mm  "
        f"exec {row['exec_rmse'] * 1000:9.3f} mm  fit {row['fit_s']:6.2f} s  "
        f"predict {row['predict_s'] * 1000:7.1f} ms"
    )


def summary(rows) -> str:
    """Markdown table: means over seeds."""
    keys = []
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        key = (r["pair"], r["pairs"], r["N"], r["J"], r["mapping"])
        if key not in groups:
            keys.append(key)
            groups[key] = []
        groups[key].append(r)
    lines = [
        "| pair | pairs | N | J | mapping | K | x RMSE (mm) | executed RMSE (mm) | fit (s) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for key in keys:
        g = groups[key]
        lines.append(
            f"| {key[0]} | {key[1]} | {key[2]} | {key[3]} | {key[4]} | "
            f"{np.mean([r['K'] for r in g]):.0f} | "
            f"{np.mean([r['x_rmse'] for r in g]) * 1000:.2f} | "
            f"{np.mean([r['exec_rmse'] for r in g]) * 1000:.2f} | "
            f"{np.mean([r['fit_s'] for r in g]):.2f} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="N = 800, one seed")
    parser.add_argument("--pairs", nargs="+", default=list(hetero.PAIRS), choices=hetero.PAIRS)
    args = parser.parse_args()
    sizes, seeds = ((800,), (0,)) if args.quick else ((400, 1600), (0, 1, 2))
    print(f"# {platform.processor() or platform.machine()}, numpy {np.__version__}")
    with limit_threads(1):
        rows = bench(args.pairs, sizes, seeds, n_test=1000)
    print()
    print(summary(rows))


if __name__ == "__main__":
    main()
