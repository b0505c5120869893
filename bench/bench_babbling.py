"""Goal babbling with transfer: reaching-rate curves against scratch, and the step's cost.

Curves (``--part curves``): runs :mod:`local_procrustes.experiments.babbling` for one setup
over ``--seeds`` seeds with the methods asked, and prints per method the mean reaching rate
at every checkpoint, the samples to reach 0.90, the final rate, the worst checkpoint against
scratch and the transfer accuracy (transferred points within 1 cm of the truth). Samples
count calls of the target's ``forward``; the 2019 paper counts seconds of babbling and
states no rate in what the issue quotes, so only samples are reported.

Speed (``--part speed``): one babbling step (query + update, excluding the robot's own
``forward``) and a whole run at 7 joints (Panda, 3-D goals), as CPU time of this process
(``time.process_time``; the machine is shared, the load average is printed).

    .venv/bin/python bench/bench_babbling.py --part speed
    .venv/bin/python bench/bench_babbling.py --part curves --setup 2link --seeds 10 \\
        --samples 4000 --transfer-after 500 --every 250 --methods scratch,auto,pa,lpa
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import time
from collections import defaultdict

import numpy as np

from local_procrustes.babbling import Robot, workspace_grid
from local_procrustes.experiments import babbling as experiment


def _speed(n_samples: int, repeats: int) -> None:
    _, target, home, _ = experiment._setup("7dof")
    size = experiment._sizes(experiment.SCALES["paper"], "7dof")
    goals = workspace_grid(target, size["spacing"], random_state=0)
    spent = [0.0]
    fk = target.forward

    def timed(q):
        t = time.process_time()
        x = fk(q)
        spent[0] += time.process_time() - t
        return x

    robot = Robot(timed, target.limits, name="panda")
    step_us, totals = [], []
    for r in range(repeats):
        gb = experiment._babbler(goals, home, size, r)  # the experiment's own settings
        gb.run(robot, 200)  # compile (first repeat), then the same start for every repeat
        spent[0] = 0.0
        t = time.process_time()
        gb.run(robot, n_samples)
        total = time.process_time() - t
        totals.append(total)
        step_us.append(1e6 * (total - spent[0]) / (n_samples - 200))
    # The machine's state: CPU time of a trivial NumPy call (about 0.3 us on an idle core);
    # on the shared cores it varies by 2x with the other users' load.
    t = time.process_time()
    for _ in range(100_000):
        np.empty(3)
    ref = 10 * (time.process_time() - t)
    print(f"load average {os.getloadavg()[0]:.1f}; np.empty(3) {ref:.2f} us")
    print(
        f"7 joints, {n_samples - 200} steps, {repeats} runs: {min(totals):.2f} s CPU in all "
        f"(fastest run); babbling step (query + update, forward excluded) min "
        f"{min(step_us):.1f} us, median {float(np.median(step_us)):.1f} us, "
        f"{gb.inverse_.n_models_} local maps"
    )


def _curves(args) -> None:
    config = dataclasses.replace(
        experiment.SCALES["paper"],
        setups=(args.setup,),
        methods=tuple(args.methods.split(",")),
        n_samples_planar=args.samples,
        n_samples_spatial=args.samples,
        checkpoint=args.every,
        transfer_after=args.transfer_after,
        gp_every=args.gp_every,
    )
    size = experiment._sizes(config, args.setup)
    rows = []
    t = time.perf_counter()
    for seed in range(args.seeds):
        rows += [dict(r, run=seed) for r in experiment.run(config, seed)]
    print(f"{args.seeds} runs in {time.perf_counter() - t:.0f} s; load {os.getloadavg()[0]:.1f}")
    curves: dict[str, dict[int, list[float]]] = defaultdict(lambda: defaultdict(list))
    acc: dict[str, list[float]] = defaultdict(list)
    for r in rows:
        curves[r["method"]][r["n_samples"]].append(r["reaching_rate"])
        if "transfer_accuracy" in r:
            acc[r["method"]].append(r["transfer_accuracy"])
    scratch = {n: float(np.mean(v)) for n, v in curves.get("scratch", {}).items()}
    print(f"setup {args.setup}, T = {size['T']}, mean over {args.seeds} seeds")
    print("| method | samples to 0.90 | final | worst vs scratch | transfer acc. | curve |")
    print("|---|---|---|---|---|---|")
    for method, by_n in curves.items():
        ns = sorted(by_n)
        means = [float(np.mean(by_n[n])) for n in ns]
        hit = next((n for n, m in zip(ns, means, strict=True) if m >= 0.9), math.nan)
        diffs = [m - scratch[n] for n, m in zip(ns, means, strict=True) if n in scratch]
        worst = min(diffs) if diffs and method != "scratch" else math.nan
        a = f"{100 * np.mean(acc[method]):.1f} %" if acc.get(method) else ""
        pts = " ".join(f"{n}:{m:.3f}" for n, m in zip(ns, means, strict=True))
        print(f"| {method} | {hit} | {means[-1]:.3f} | {worst:+.3f} | {a} | {pts} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--part", choices=("speed", "curves"), default="speed")
    parser.add_argument("--setup", default="2link")
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--samples", type=int, default=10_000)
    parser.add_argument("--transfer-after", type=int, default=500)
    parser.add_argument("--every", type=int, default=250)
    parser.add_argument("--gp-every", type=int, default=1000)
    parser.add_argument("--methods", default="scratch,auto,pa,lpa")
    parser.add_argument("--repeats", type=int, default=5, help="speed: runs timed")
    args = parser.parse_args()
    if args.part == "speed":
        _speed(args.samples, args.repeats)
    else:
        _curves(args)


if __name__ == "__main__":
    main()
