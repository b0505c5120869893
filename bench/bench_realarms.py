"""Real arms: every mapping against N, with times (BENCHMARKS.md, "Real arms").

For each set-up of :mod:`local_procrustes.experiments.realarms` (UR5 -> UR10,
UR3 -> UR5, Panda -> xArm7 with the same commands; Panda -> UR5 matched by
end-effector position) and each N, every method is fitted on N pairs and
scored on ``--n-test`` held-out rows (the experiment's error: end-effector
error of the transferred rows, m), with its fit time and its predict time for
the held-out rows (s, this machine, one BLAS thread). At the largest N the
default (``auto``) and ``gp_identity`` also predict 100 000 rows, timed
(the issue's scale goal: fit <= 60 s, predict 100 000 rows <= 1 s).

One JSON line per (pair, N, method) goes to ``--out`` (default
``results/bench_realarms.jsonl``; appended, so a run can be
resumed by pair); ``--table`` prints the Markdown tables of BENCHMARKS.md from it.

    .venv/bin/python bench/bench_realarms.py --quick            # N = 200, 1000 (~5 min)
    .venv/bin/python bench/bench_realarms.py --pairs ur5_ur10   # N = 100 ... 20 000
    .venv/bin/python bench/bench_realarms.py --scale            # fit 20 000, predict 100 000
    .venv/bin/python bench/bench_realarms.py --table            # tables from the JSON lines
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np

from local_procrustes._threads import limit_threads
from local_procrustes.experiments import realarms
from local_procrustes.mappings import LocalGPMapping
from local_procrustes.transfer import make_learner

SIZES = (100, 200, 500, 1000, 2000, 5000, 20_000)
PAIRS = {realarms.pair_name(s, t): (s, t, k) for s, t, k in realarms.Config().pairs}
_COLUMNS = ("rmse_mm", "max_mm", "fit_s", "predict_s")


def _measure(pair, n, method, data, seed, big=None):
    kind = PAIRS[pair][2]
    Zs_all, Zt_all, Zs_test, Zt_test, tgt = data
    nj = tgt.n_joints
    Zs, Zt = Zs_all[:n], Zt_all[:n]
    picked = ""
    start = time.perf_counter()
    if method in ("target_gp", "target_lwpr"):
        if method == "target_gp":
            model = LocalGPMapping(base="zero", random_state=seed)
        else:
            model = make_learner("lwpr")
        model.fit(Zt[:, :nj], Zt[:, nj:])
        fit_s = time.perf_counter() - start
        start = time.perf_counter()
        pred = np.asarray(model.predict(Zt_test[:, :nj]))
        predict_s = time.perf_counter() - start
        err = np.linalg.norm(pred - Zt_test[:, nj:], axis=1)
    else:
        est = realarms._mapping(method, seed, PAIRS[pair][0])
        est.fit(Zs, Zt)
        fit_s = time.perf_counter() - start
        start = time.perf_counter()
        pred = np.asarray(est.predict(Zs_test))
        predict_s = time.perf_counter() - start
        err = realarms._errors(kind, tgt, pred, Zt_test)
        picked = getattr(est, "best_", "")
        if method == "gp_identity" or method == "auto":
            copied = getattr(est, "copy_from_", None)
            if copied is not None and (copied >= 0).any():
                cols = np.flatnonzero(copied >= 0)
                exact = float(np.abs(pred[:, cols] - Zt_test[:, cols]).max())
            else:
                exact = float("nan")
        if big is not None:
            start = time.perf_counter()
            est.predict(big)
            big_s = time.perf_counter() - start
    row = {
        "pair": pair,
        "kind": kind,
        "n": n,
        "method": method,
        "rmse_mm": 1000 * float(np.sqrt(np.mean(err**2))),
        "max_mm": 1000 * float(err.max()),
        "fit_s": fit_s,
        "predict_s": predict_s,
        "n_test": int(Zs_test.shape[0]),
        "picked": picked,
    }
    if method in ("gp_identity", "auto"):
        row["copied_max_abs_error"] = exact
    if big is not None and method not in ("target_gp", "target_lwpr"):
        row["predict_100k_s"] = big_s
    return row


def run(pairs, sizes, methods, n_test, out: Path, seed: int = 0) -> None:
    cfg = realarms.Config()
    for pair in pairs:
        source, target, kind = PAIRS[pair]
        p = list(PAIRS).index(pair)
        seeds = realarms.sub_seeds(seed + 7919 * p, 3)
        Zs_all, Zt_all, tgt = realarms.make_pairs(
            source, target, kind, max(sizes), seeds[0], cfg.joint_range
        )
        Zs_test, Zt_test, _ = realarms.make_pairs(
            source, target, kind, n_test, seeds[1], cfg.joint_range
        )
        big = None
        data = (Zs_all, Zt_all, Zs_test, Zt_test, tgt)
        for n in sizes:
            if n == max(sizes) and n >= 20_000:
                big = realarms.make_pairs(source, target, kind, 100_000, seeds[1] + 1)[0]
            for method in methods:
                if method in ("lpa", "lpa_cv", "gp_lpa") and n > cfg.max_lpa_pairs:
                    continue
                if method == "target_lwpr" and n > cfg.max_lwpr_pairs:
                    continue
                if (
                    method in ("gp_identity", "chain", "chain_gp", "auto_chain")
                    and kind != "joints"
                ):
                    continue  # the identity and the chain need the same commands on both arms
                row = _measure(
                    pair,
                    n,
                    method,
                    data,
                    seeds[2],
                    big if method in ("auto", "gp_identity") else None,
                )
                row["machine"] = platform.machine()
                with out.open("a") as fh:
                    fh.write(json.dumps(row) + "\n")
                extra = f" picked {row['picked']}" if row["picked"] else ""
                big_s = row.get("predict_100k_s")
                extra += f" predict 100k {big_s:.2f} s" if big_s is not None else ""
                print(
                    f"{pair:12s} N={n:6d} {method:12s} rmse {row['rmse_mm']:10.4f} mm "
                    f"max {row['max_mm']:10.3f} mm fit {row['fit_s']:7.2f} s "
                    f"predict {row['predict_s']:.3f} s{extra}",
                    flush=True,
                )


def scale_check(out: Path, n: int = 20_000, n_predict: int = 100_000) -> None:
    """The issue's scale goal on UR5 -> UR10: fit on `n` pairs, predict `n_predict` rows.

    Predict time is the best of three calls; memory is the peak of Python-side
    allocations during the fit (tracemalloc, which sees NumPy's buffers).
    """
    import os
    import tracemalloc

    from local_procrustes.mappings import AutoMapping

    source, target, kind = PAIRS["ur5_ur10"]
    Zs, Zt, _ = realarms.make_pairs(source, target, kind, n, 0)
    big_s, big_t, _ = realarms.make_pairs(source, target, kind, n_predict, 1)
    for name, est in (
        ("scale_gp_identity", LocalGPMapping(base="identity", random_state=0)),
        ("scale_auto", AutoMapping(random_state=0)),
    ):
        load = os.getloadavg()[0]
        tracemalloc.start()
        start = time.perf_counter()
        est.fit(Zs, Zt)
        fit_s = time.perf_counter() - start
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        times = []
        for _ in range(3):
            start = time.perf_counter()
            pred = est.predict(big_s)
            times.append(time.perf_counter() - start)
        err = np.linalg.norm(pred[:, 6:] - big_t[:, 6:], axis=1)
        row = {
            "pair": "ur5_ur10",
            "kind": kind,
            "n": n,
            "method": name,
            "rmse_mm": 1000 * float(np.sqrt(np.mean(err**2))),
            "max_mm": 1000 * float(err.max()),
            "fit_s": fit_s,
            "predict_s": min(times),
            "n_test": n_predict,
            "picked": getattr(est, "best_", ""),
            "peak_fit_mb": peak / 1e6,
            "load_average_1min": load,
            "copied_max_abs_error": float(np.abs(pred[:, :6] - big_t[:, :6]).max()),
        }
        with out.open("a") as fh:
            fh.write(json.dumps(row) + "\n")
        print(json.dumps(row), flush=True)


def table(path: Path) -> str:
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    # The last measurement of a (pair, n, method) wins (a rerun replaces an earlier one).
    latest = {(r["pair"], r["n"], r["method"]): r for r in rows}
    out = []
    for pair in dict.fromkeys(r["pair"] for r in rows):
        sizes = sorted({n for (p, n, _) in latest if p == pair})
        methods = [m for m in realarms.METHODS if any((pair, n, m) in latest for n in sizes)]
        out.append(f"\n**{pair.replace('_', ' -> ')}**: RMSE / max error (mm)\n")
        out.append("| method | " + " | ".join(f"N = {n}" for n in sizes) + " |")
        out.append("|---|" + "---:|" * len(sizes))
        for m in methods:
            cells = []
            for n in sizes:
                r = latest.get((pair, n, m))
                cells.append("" if r is None else f"{r['rmse_mm']:.4g} / {r['max_mm']:.4g}")
            out.append(f"| {m} | " + " | ".join(cells) + " |")
        picks = [
            f"{n}: {latest[(pair, n, 'auto')]['picked']}"
            for n in sizes
            if (pair, n, "auto") in latest
        ]
        if picks:
            out.append(f"\n`auto` picked — {', '.join(picks)}.")
        times = [
            f"N = {n}: fit {r['fit_s']:.1f} s, predict {r['n_test']} rows {r['predict_s']:.2f} s"
            + (f", 100 000 rows {r['predict_100k_s']:.2f} s" if "predict_100k_s" in r else "")
            for n in sizes
            if (r := latest.get((pair, n, "auto"))) is not None
        ]
        if times:
            out.append(f"`auto` times — {'; '.join(times)}.")
    scale = [r for r in latest.values() if r["method"].startswith("scale_")]
    if scale:
        out.append(
            "\n| scale check (UR5 -> UR10) | N | fit (s) | predict 100 000 rows (s) | "
            "peak fit memory (MB) | RMSE / max (mm) | load average |"
        )
        out.append("|---|---:|---:|---:|---:|---:|---:|")
        for r in scale:
            out.append(
                f"| {r['method'][6:]} {r['picked']} | {r['n']} | {r['fit_s']:.1f} | "
                f"{r['predict_s']:.2f} | {r['peak_fit_mb']:.0f} | "
                f"{r['rmse_mm']:.4f} / {r['max_mm']:.3f} | {r['load_average_1min']:.1f} |"
            )
    return "\n".join(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", nargs="+", default=list(PAIRS), choices=list(PAIRS))
    parser.add_argument("--sizes", nargs="+", type=int, default=list(SIZES))
    parser.add_argument("--methods", nargs="+", default=list(realarms.METHODS))
    parser.add_argument("--n-test", type=int, default=10_000)
    parser.add_argument("--quick", action="store_true", help="N = 200 and 1000 only")
    parser.add_argument("--out", type=Path, default=Path("results/bench_realarms.jsonl"))
    parser.add_argument("--table", action="store_true", help="print the tables and exit")
    parser.add_argument(
        "--scale", action="store_true", help="only the N = 20 000 fit / 100 000-row predict goal"
    )
    args = parser.parse_args()
    if args.table:
        print(table(args.out))
        return
    sizes = [200, 1000] if args.quick else args.sizes
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with limit_threads(1):
        if args.scale:
            scale_check(args.out)
        else:
            run(args.pairs, sizes, args.methods, args.n_test, args.out)


if __name__ == "__main__":
    main()
