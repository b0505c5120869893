"""Is the transfer worth it? PA/LPA against strong mappings and strong no-transfer learners.

Runs :mod:`local_procrustes.experiments.baselines` on the 2-link, 3-DoF and 6-DoF
(Puma 560 -> variant) arm pairs, noise-free and with 2 mm measurement noise, and
writes

* ``results/baselines/<scale>/rows.csv`` — every measured row (with timings);
* ``results/baselines/<scale>/tables.md`` — the tables of BENCHMARKS.md;
* the figures ``baselines_*.png`` (into ``docs/figures/`` at full scale,
  ``results/baselines/quick/`` with ``--quick``).

Each (arm, noise, seed) task is saved on its own as it finishes, under a name
that holds :func:`local_procrustes.runner.cache_key` of the task (experiment,
config, seed and the package's code fingerprint), so an interrupted run
resumes where it stopped, and a changed configuration or code never reuses a
stale result (``--fresh`` deletes the saved tasks).

Usage::

    .venv/bin/python bench/bench_baselines.py --quick   # whole comparison, small scale (~2 min)
    .venv/bin/python bench/bench_baselines.py           # full scale (~25 min, 3 workers, loaded)
    .venv/bin/python bench/bench_baselines.py --collect # tables and figures from saved rows
    .venv/bin/python bench/bench_baselines.py --sweep   # LPA variants (b), (c) over many seeds
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import os
import sys
import time
import warnings
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")  # one BLAS thread a worker: tasks run in parallel

from joblib import Parallel, delayed

from local_procrustes.experiments import baselines as exp
from local_procrustes.runner import cache_key

ROOT = Path(__file__).resolve().parents[1]

# Seeds per arm at full scale, and the training sizes of the larger arms.
FULL_RUNS = {"2link": 5, "3dof": 3, "6dof": 4}
NOISY_RUNS = 3
FULL_SIZES = {"3dof": (25, 100, 400, 1000), "6dof": (25, 100, 400, 1000)}
NOISE = 0.002


def tasks(quick: bool) -> list[tuple[str, exp.Config, int]]:
    """(name, config, seed) of every task: the ground truth and each N on their own.

    Small tasks keep an interrupted run useful: each is saved when it ends. The
    noise-free comparison runs on every arm, the noisy one (2 mm) on the
    2-link and 6-DoF arms.
    """
    base = dataclasses.replace(exp.SCALES["quick" if quick else "paper"], timings=True)
    noisy = dataclasses.replace(
        base,
        noise=NOISE,
        learners=("lwpr", "gp", "knn"),
        mappings=("pa", "lpa", "lpa_shrunk", "gp", "krr"),
        # One optimiser start stopped at the all-noise optimum in 2 of 3 runs.
        gp_restarts=2,
    )
    plans = []
    for arm in exp.ARMS:
        sizes = base.n_train if quick else FULL_SIZES.get(arm, base.n_train)
        for seed in range(1 if quick else FULL_RUNS[arm]):
            plans.append((f"{arm}_clean", base, arm, sizes, seed))
    for arm in ("2link",) if quick else ("2link", "6dof"):
        sizes = (25, 100) if quick else (25, 100, 400)
        for seed in range(1 if quick else NOISY_RUNS):
            plans.append((f"{arm}_noisy", noisy, arm, sizes, seed))
    out = []
    for name, cfg, arm, sizes, seed in plans:
        cfg = dataclasses.replace(cfg, arms=(arm,))
        out.append((f"{name}_{seed}_truth", dataclasses.replace(cfg, n_train=()), seed))
        for n in sizes:
            out.append(
                (f"{name}_{seed}_n{n}", dataclasses.replace(cfg, n_train=(n,), truth=False), seed)
            )
    return out


def part_path(parts: Path, name: str, config: exp.Config, seed: int) -> Path:
    """Where a task's rows are saved: its name and the key of everything they depend on."""
    return parts / f"{name}-{cache_key(exp.NAME, config, seed)}.json"


def _run_task(name: str, config: exp.Config, seed: int, parts: Path) -> str:
    path = part_path(parts, name, config, seed)
    if path.exists():
        return f"{name}: cached"
    start = time.perf_counter()
    with warnings.catch_warnings():
        # GP/MLP convergence chatter; the errors measured are what counts.
        warnings.simplefilter("ignore")
        rows = exp.run(config, seed)
    for row in rows:
        row["seed"] = seed
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(rows))
    tmp.replace(path)
    return f"{name}: {len(rows)} rows in {time.perf_counter() - start:.0f} s"


SWEEP = {
    "2link": ((25, 100, 400, 1000), 20),
    "3dof": ((25, 100, 400), 10),
    "6dof": ((25, 100, 400), 10),
}


def lpa_variant_sweep() -> str:
    """Mapping RMSE of PA, LPA and variants (b), (c) over many seeds (``--sweep``).

    For each arm and N: pairs from ``paired_samples(..., random_state=seed)``, scored on 2000
    fixed source points (seed 123); means over seeds, and the share of seeds in which LPA and
    the CV-shrunk LPA are worse than PA.
    """
    import numpy as np

    from local_procrustes import LocalProcrustes, Procrustes
    from local_procrustes.datasets import paired_samples
    from local_procrustes.experiments.baselines import (
        SharedSpaceLocalProcrustes,
        ShrunkLocalProcrustes,
    )

    lines = [
        "| arm, N | PA | LPA | (c) CV shrinkage | (b) joints | (b) standardised "
        "| LPA worse than PA (LPA / c) |",
        "|---|---|---|---|---|---|---|",
    ]
    for arm, (sizes, n_seeds) in SWEEP.items():
        source, target, opts = exp.arm_pair(arm)
        nj = target.n_joints
        Zs_pool, Zt_pool = paired_samples(source, target, 2000, random_state=123)
        for n in sizes:
            errs: dict[str, list[float]] = {}
            for seed in range(n_seeds):
                Zs, Zt = paired_samples(source, target, n, random_state=seed)
                models = {
                    "pa": Procrustes(),
                    "lpa": LocalProcrustes(random_state=seed, **opts),
                    "c": ShrunkLocalProcrustes(LocalProcrustes(random_state=seed, **opts)),
                    "joints": SharedSpaceLocalProcrustes(
                        space="joints", n_joints=nj, n_min=opts["n_min"], random_state=seed
                    ),
                    "std": SharedSpaceLocalProcrustes(
                        space="standardized",
                        latent_dim=opts.get("latent_dim"),
                        n_min=opts["n_min"],
                        random_state=seed,
                    ),
                }
                for key, model in models.items():
                    pred = model.fit(Zs, Zt).predict(Zs_pool)
                    e = np.linalg.norm(pred[:, nj:] - Zt_pool[:, nj:], axis=1)
                    errs.setdefault(key, []).append(float(np.sqrt(np.mean(e**2))) * 1000)
            pa = np.array(errs["pa"])
            worse = [f"{np.mean(np.array(errs[k]) > pa) * 100:.0f} %" for k in ("lpa", "c")]
            means = " | ".join(
                f"{np.mean(errs[k]):.3g}" for k in ("pa", "lpa", "c", "joints", "std")
            )
            lines.append(f"| {arm}, {n} | {means} | {' / '.join(worse)} |")
            print(lines[-1], flush=True)
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="small scale, about two minutes")
    parser.add_argument("--jobs", type=int, default=3, help="parallel worker processes")
    parser.add_argument("--fresh", action="store_true", help="ignore saved tasks")
    parser.add_argument(
        "--collect", action="store_true", help="only rebuild tables and figures from saved tasks"
    )
    parser.add_argument("--out", type=Path, default=None, help="results directory")
    parser.add_argument("--figures", type=Path, default=None, help="figure directory")
    parser.add_argument(
        "--sweep", action="store_true", help="only the many-seed sweep of the LPA variants"
    )
    args = parser.parse_args(argv)
    if args.sweep:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            text = lpa_variant_sweep()
        path = (args.out or ROOT / "results" / "baselines") / "lpa_variant_sweep.md"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        print(f"wrote {path}")
        return 0
    scale = "quick" if args.quick else "full"
    out = args.out or ROOT / "results" / "baselines" / scale
    figures = args.figures or (out if args.quick else ROOT / "docs" / "figures")
    parts = out / "parts"
    parts.mkdir(parents=True, exist_ok=True)
    if args.fresh:
        for p in parts.glob("*.json"):
            p.unlink()
    todo = tasks(args.quick)
    start = time.perf_counter()
    # First seeds first, then small N: an interrupted run still covers every arm.
    order = sorted(todo, key=lambda t: (t[2], max(t[1].n_train, default=0)))
    if not args.collect:
        for msg in Parallel(n_jobs=args.jobs, return_as="generator_unordered")(
            delayed(_run_task)(name, cfg, seed, parts) for name, cfg, seed in order
        ):
            print(msg, flush=True)
    rows = []
    for name, cfg, seed in todo:
        path = part_path(parts, name, cfg, seed)
        if path.exists():
            rows.extend(json.loads(path.read_text()))
        else:
            print(f"{name}: missing (not run yet), left out of the tables")
    columns = sorted({k for r in rows for k in r})
    with open(out / "rows.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=columns)
        writer.writeheader()
        writer.writerows(rows)
    clean = [r for r in rows if float(r["noise"]) == 0.0]
    noisy = [r for r in rows if float(r["noise"]) > 0.0]
    text = "### Noise-free\n" + exp.tables(clean)
    if noisy:
        text += f"\n### {NOISE * 1000:.0f} mm measurement noise\n" + exp.tables(noisy)
    (out / "tables.md").write_text(text)
    paths = exp.figures(clean, None, figures) + exp.figures(noisy, None, figures)
    print(text)
    for claim in exp.claims(clean):
        print(f"claim: {claim.claim} | {claim.measured} | holds: {claim.holds}")
    print("figures:", *[str(p) for p in paths])
    print(f"total {time.perf_counter() - start:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
