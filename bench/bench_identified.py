"""The identified inverse-dynamics model in the dynamics study (issue 26; BENCHMARKS.md "Dynamics").

Runs the study's own pairs, task paths and scoring (``experiments/dynamics.py`` at paper
scale: 8 paired paths, 24 source paths, 4 held-out test paths, 2000 transferred rows,
closed loop at N = 400) for the identified learners only, one run per seed, and prints the
median and the spread (min-max) over the runs of

* the worst-joint torque nMSE per method and N, against the goals (<= 0.01 at N = 100,
  <= 0.005 at N = 400);
* "never lose": per N, the best method using the source against the best without;
* closed-loop joint RMSE per method against 0.1x today's best (issue 26).

Each (pair, seed) is one call of the experiment's ``_pair_rows`` with the seed
``run(config, seed)`` gives that pair, so the rows are those of ``lpa reproduce dynamics``
with these learners. Rows are appended to ``--out`` (JSON lines) as they come, and a rerun
skips the (pair, seed) already there.

    .venv/bin/python bench/bench_identified.py --runs 5                      # identified only
    .venv/bin/python bench/bench_identified.py --runs 5 --learners identified,identified_gp \\
        --mappings pa --row-kinds residual --out /tmp/bench_identified_gp.jsonl
    .venv/bin/python bench/bench_identified.py --priors --runs 10     # the payload's own weight

``--priors`` measures the prior's weighting on the study's own rows (N = 100 and 400, the
same seeds and reference paths): the payload's own weight (the default) against one weight
for every body (``payload=False``) and against identifying the last body alone
(``bodies=[-1]``: the description trusted outright), with the description as the study's
simulator has it (its bodies are the truth's but for the payload) and with every body but
the last scaled by a factor drawn uniformly in ``1 +- --prior-error`` (a description whose
masses and inertias are that far off; scaling a whole body keeps it physically consistent).
"""

from __future__ import annotations

import argparse
import json
import time
from collections import defaultdict
from dataclasses import replace
from pathlib import Path

import numpy as np

TODAY_BEST_TRACKING = {"ur5_ur10": 0.028, "panda_ur5": 0.0059, "ur3_ur10": 0.0029}
"""Closed-loop joint RMSE (rad) of the best learner before issue 26 (BENCHMARKS.md)."""
GOALS = {100: 0.01, 400: 0.005}


def _rows(args) -> list[dict]:
    from local_procrustes.experiments import dynamics
    from local_procrustes.experiments._common import sub_seeds

    config = replace(
        dynamics.SCALES["paper"],
        learners=tuple(args.learners.split(",")),
        mappings=tuple(args.mappings.split(",")),
        row_kinds=tuple(args.row_kinds.split(",")),
        sizes=tuple(int(n) for n in args.sizes.split(",")),
    )
    out = Path(args.out)
    done = set()
    rows = []
    if out.exists():
        for line in out.read_text().splitlines():
            row = json.loads(line)
            rows.append(row)
            done.add((row["pair"], row["seed"]))
    for seed in range(args.runs):
        pair_seeds = dict(zip(dynamics.PAIRS, sub_seeds(seed, len(dynamics.PAIRS)), strict=True))
        for pair in args.pairs.split(","):
            if (pair, seed) in done:
                continue
            start = time.perf_counter()
            new = dynamics._pair_rows(pair, config, pair_seeds[pair])
            wall = time.perf_counter() - start
            with out.open("a") as handle:
                for row in new:
                    row = {**row, "seed": seed, "wall": wall}
                    rows.append(row)
                    handle.write(json.dumps(row) + "\n")
            print(f"# {pair} seed {seed}: {len(new)} rows, {wall:.0f} s wall", flush=True)
    return rows


def _stats(values: list[float]) -> str:
    v = np.array(values, dtype=float)
    if v.size == 0:
        return ""
    return f"{np.median(v):.3g} [{v.min():.2g}, {v.max():.2g}]"


def _tables(rows: list[dict]) -> None:
    nmse = defaultdict(list)
    tracking = defaultdict(list)
    seeds = sorted({r["seed"] for r in rows})
    for r in rows:
        if r["kind"] == "nmse":
            nmse[(r["pair"], r["method"], int(r["n_train"]))].append(r["nmse_max"])
        elif r["kind"] == "tracking":
            tracking[(r["pair"], r["method"])].append(r["joint_rmse"])
    print(f"\nworst-joint nMSE, median [min, max] over {len(seeds)} runs (seeds {seeds})")
    for pair in sorted({k[0] for k in nmse}):
        sizes = sorted({k[2] for k in nmse if k[0] == pair and k[2] > 0 and k[1][:5] != "truth"})
        methods = sorted({k[1] for k in nmse if k[0] == pair})
        print(f"\n| {pair} | " + " | ".join(f"N={n}" for n in sizes) + " |")
        print("| --- |" + " --- |" * len(sizes))
        for m in methods:
            if m == "nominal" or m.startswith("truth:"):
                cells = [_stats(v) for k, v in nmse.items() if k[0] == pair and k[1] == m]
                print(f"| {m} | {cells[0]} |" + " |" * (len(sizes) - 1))
                continue
            print(f"| {m} | " + " | ".join(_stats(nmse[(pair, m, n)]) for n in sizes) + " |")
        for n, goal in GOALS.items():
            best = _best_median(nmse, pair, n, lambda m: True)
            if best:
                ok = "met" if best[1] <= goal else "NOT met"
                print(f"goal N={n}: best {best[0]} median {best[1]:.3g} <= {goal}: {ok}")
        from local_procrustes.experiments.dynamics import uses_source

        for n in sizes:
            with_t = _best_median(nmse, pair, n, uses_source)
            without = _best_median(nmse, pair, n, lambda m: not uses_source(m))
            if with_t and without:
                verdict = "never lose: ok" if with_t[1] <= without[1] else "transfer LOSES"
                print(
                    f"N={n}: with transfer {with_t[0]} {with_t[1]:.3g}; without "
                    f"{without[0]} {without[1]:.3g} -> {verdict}"
                )
    print("\nclosed-loop joint RMSE (rad), median [min, max]")
    for pair in sorted({k[0] for k in tracking}):
        limit = 0.1 * TODAY_BEST_TRACKING[pair]
        for (p, m), v in sorted(tracking.items()):
            if p != pair:
                continue
            med = float(np.median(v))
            flag = "" if m in ("true_model", "nominal") else (" <= " if med <= limit else " > ")
            goal = f"{flag}{limit:.2g} (0.1x today's best)" if flag else ""
            print(f"{pair} {m}: {_stats(v)}{goal}")


def _best_median(nmse, pair, n, keep):
    cells = {
        k[1]: float(np.median(v))
        for k, v in nmse.items()
        if k[0] == pair and k[2] == n and ":" in k[1] and not k[1].startswith("truth:")
        and keep(k[1])
    }  # fmt: skip
    if not cells:
        return None
    best = min(cells, key=cells.get)
    return best, cells[best]


def _priors(args) -> None:
    """The prior's weighting against the description's error (see the module)."""
    from local_procrustes.control import simulate_tracking
    from local_procrustes.excitation import split_rows
    from local_procrustes.experiments import dynamics
    from local_procrustes.experiments._common import sub_seeds
    from local_procrustes.models.identified import IdentifiedDynamics

    config = dynamics.SCALES["paper"]
    variants = {
        "payload weight (default)": {},
        "one weight": {"payload": False},
        "last body alone": {"bodies": [-1]},
    }
    cells = defaultdict(list)
    for seed in range(args.runs):
        pair_seeds = dict(zip(dynamics.PAIRS, sub_seeds(seed, len(dynamics.PAIRS)), strict=True))
        for pair in args.pairs.split(","):
            d = dynamics._pair_data(pair, config, pair_seeds[pair])
            nt = d.target.n_joints
            ref, _ = dynamics._feasible_reference(config, d.target, d.scale, d.seeds[1])
            nominal = IdentifiedDynamics(d.target.name).nominal_parameters().reshape(-1, 10)
            factors = np.random.default_rng([seed, 26]).uniform(
                1 - args.prior_error, 1 + args.prior_error, len(nominal)
            )
            factors[-1] = 1.0
            priors = {"right": None, f"+-{args.prior_error:g}": (nominal * factors[:, None])}
            for n in (100, 400):
                X, T = split_rows(d.Zt_pool[d.perm[:n]], nt)
                for prior_name, prior in priors.items():
                    for name, kw in variants.items():
                        prior_kw = {} if prior is None else {"prior": prior.reshape(-1)}
                        model = IdentifiedDynamics(
                            d.target.name, random_state=d.seeds[6], **kw, **prior_kw
                        ).fit(X, T)
                        nmse = float(np.max(dynamics._nmse(model.predict(d.X_test), d.T_test)))
                        cells[(pair, prior_name, name, n, "nmse")].append(nmse)
                        if n == 400:
                            track = simulate_tracking(d.target, ref, model).joint_rmse
                            cells[(pair, prior_name, name, n, "track")].append(track)
            print(f"# {pair} seed {seed}", flush=True)
    print(
        f"\nworst-joint nMSE at N = 100 / 400 and closed loop at N = 400 (rad), median "
        f"[min, max] over {args.runs} runs"
    )
    print("\n| pair | description | prior weighting | nMSE N = 100 | nMSE N = 400 | closed loop |")
    print("| --- | --- | --- | --- | --- | --- |")
    for key in sorted({k[:3] for k in cells}):
        pair, prior_name, name = key
        print(
            f"| {pair} | {prior_name} | {name} | {_stats(cells[(*key, 100, 'nmse')])} | "
            f"{_stats(cells[(*key, 400, 'nmse')])} | {_stats(cells[(*key, 400, 'track')])} |"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--pairs", default="ur5_ur10,panda_ur5,ur3_ur10")
    parser.add_argument("--learners", default="identified")
    parser.add_argument("--mappings", default="pa")
    parser.add_argument("--row-kinds", default="residual")
    parser.add_argument("--sizes", default="50,100,200,400")
    parser.add_argument("--out", default="/tmp/bench_identified.jsonl")
    parser.add_argument("--priors", action="store_true", help="the prior's weighting (module)")
    parser.add_argument("--prior-error", type=float, default=0.2)
    args = parser.parse_args()
    if args.priors:
        _priors(args)
        return
    _tables(_rows(args))


if __name__ == "__main__":
    main()
