"""Pairs without supervision (BENCHMARKS.md, "Correspondences"): found pairs vs true pairs.

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python bench/bench_correspondence.py
    python bench/bench_correspondence.py --setups twolink --sizes 1000 --unpaired-sizes 1000

Runs the cases of ``lpa reproduce correspondence`` (see that module for the data) for the
given setups, sizes and noise levels with one seed each, and prints Markdown tables:
mapping RMSE on found pairs / on true pairs with the same rows (the best of the mappings
on each side, and LPA alone), found / oracle (``time``: the logged target row nearest in
task time; ``unpaired``: the target row nearest the true image), the share of correct pairs
and the wall time of the pairing itself. ``--out rows.csv`` keeps the rows.

    python bench/bench_correspondence.py --setups twolink,threedof --pairings unpaired \
        --sizes 1000 --unpaired-sizes 1000 --noises 0 --unpaired-stages pa,lpa,gp

measures a refinement with a GP last stage (``--fit-matches mutual``: fitted on mutual
nearest neighbours only). ``--no-time-interpolate`` fits ``time`` on the logged rows of the
pairs instead of the rows interpolated at their sub-sample positions (BENCHMARKS.md,
"Correspondences", third round: before / after). ``--no-time-smooth --plain-eno`` is the
fourth round's "before": ``pair_by_time(smooth=None)`` and the plain ENO stencil choice.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import time

from local_procrustes.experiments import correspondence as C
from local_procrustes.experiments._common import sub_seeds
from local_procrustes.report import write_results_csv


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--setups", default="twolink,threedof,ur5_ur10")
    ap.add_argument("--pairings", default="time,task,unpaired")
    ap.add_argument("--sizes", default="1000,10000")
    ap.add_argument("--unpaired-sizes", default="1000,10000")
    ap.add_argument(
        "--unpaired-big-setups",
        default="twolink,threedof",
        help="setups that run unpaired at sizes above 1000",
    )
    ap.add_argument("--noises", default="0,0.001")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--mappings", default="pa,lpa,gp", help="fitted on every set of pairs")
    ap.add_argument("--unpaired-stages", default="pa,lpa", help="refinement stages")
    ap.add_argument("--fit-matches", default="all", choices=("all", "mutual"))
    ap.add_argument(
        "--no-time-refine", action="store_true", help="time: mutual-best DTW cells (before)"
    )
    ap.add_argument(
        "--no-time-interpolate",
        action="store_true",
        help="time: fit on the logged rows, not on rows interpolated at sub-sample positions",
    )
    ap.add_argument(
        "--no-time-smooth",
        action="store_true",
        help="time: align the raw signals (pair_by_time smooth=None), not the smoothed ones",
    )
    ap.add_argument(
        "--plain-eno",
        action="store_true",
        help="time: interpolate rows on the plain ENO stencil, not the centred one on noisy logs",
    )
    ap.add_argument("--out")
    args = ap.parse_args()
    # Before/after switches of the fourth round, set on the modules for this process only.
    if args.no_time_smooth:
        C.pair_by_time = functools.partial(C.pair_by_time, smooth=None)
    if args.plain_eno:
        from local_procrustes.correspondence import _interpolation

        _interpolation._ENO_FLOOR = 0.0
    config = dataclasses.replace(
        C.SCALES["paper"],
        n_runs=1,
        mappings=tuple(args.mappings.split(",")),
        unpaired_stages=tuple(args.unpaired_stages.split(",")),
        unpaired_fit_matches=args.fit_matches,
        time_refine=not args.no_time_refine,
        time_interpolate=not args.no_time_interpolate,
    )
    setups = args.setups.split(",")
    big = set(args.unpaired_big_setups.split(","))
    cases = []
    for setup in setups:
        for pairing in args.pairings.split(","):
            sizes = args.unpaired_sizes if pairing == "unpaired" else args.sizes
            for n in (int(v) for v in sizes.split(",")):
                if pairing == "unpaired" and n > 1000 and setup not in big:
                    continue
                for noise in (float(v) for v in args.noises.split(",")):
                    cases.append((setup, pairing, n, noise))
    arms = {setup: C._arms(setup) for setup in setups}
    rows = []
    for case, seed in zip(cases, sub_seeds(args.seed, len(cases)), strict=True):
        t0 = time.perf_counter()
        new = C._case(*case, config, arms[case[0]], seed)
        rows += new
        print(f"# {case}: {time.perf_counter() - t0:.1f} s", flush=True)
    if args.out:
        write_results_csv(rows, args.out)

    maps = config.mappings
    label = "/".join(maps)
    print(
        "\n| setup | pairing | N | noise | pairs | share correct | pairing (s) | "
        f"found / true: best ({label}) | found / oracle: best ({label}) | "
        "oracle / true (best) | RMSE found best (m) |"
    )
    print("|---|---|---:|---:|---:|---:|---:|---|---|---:|---:|")

    def fmt(v: float) -> str:
        return "–" if v != v else (f"{v:.2f}" if v < 100 else f"{v:.3g}")

    for setup, pairing, n, noise in cases:
        sel = [
            r
            for r in rows
            if (r["setup"], r["pairing"], r["n_train"], r["noise"]) == (setup, pairing, n, noise)
        ]
        f = sel[0]
        best_found = min(r["mapping_rmse"] for r in sel if r["kind"] == "found")
        key = (rows, setup, pairing, n, noise)
        oracle = C.ratio(*key, "oracle")
        true_ratio = C.ratio(*key)
        per_true = "/".join(fmt(C.ratio(*key, mapping=m)) for m in maps)
        per_oracle = "/".join(fmt(C.ratio(*key, "oracle", mapping=m)) for m in maps)
        cells = [
            setup,
            pairing,
            str(n),
            f"{noise:g}",
            str(f["n_pairs"]),
            f"{f['share_correct']:.3f}",
            f"{f['pair_seconds']:.2f}",
            f"{fmt(true_ratio)} ({per_true})",
            "" if oracle != oracle else f"{fmt(oracle)} ({per_oracle})",
            "" if oracle != oracle else fmt(true_ratio / oracle),
            f"{best_found:.3g}",
        ]
        print("| " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
