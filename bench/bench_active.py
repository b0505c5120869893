"""Active selection of pairs: how many pairs reach the error of 200 random ones (issue 24).

For each pair of arms (UR5 -> UR10, Panda -> xArm7, Panda -> UR5, as in
``bench_realarms``) a candidate pool of ``--pool`` source rows (with their true
target rows, known in simulation) and ``--n-test`` held-out rows are drawn. The
mapping is :class:`~local_procrustes.mappings.LocalGPMapping` with the base the
default (``AutoMapping``) picks for that pair at N = 200 (BENCHMARKS.md, "Real arms":
identity, zero, procrustes), or ``--mapping auto`` for the default itself.
``--mapping chain`` (:class:`~local_procrustes.mappings.ChainMapping`, the source's
chain calibrated) and ``--mapping auto_chain`` (``AutoMapping(source_chain=...)``) run
on the two same-command pairs, with ``--noise`` mm of Gaussian noise on the training
target positions (one draw per pool row and repeat, shared by random and active; the
held-out rows are exact); their picks are the chain's I-optimal rule of ``suggest``
(``--criterion d``: its D-optimal rival) on a fixed subsample of 2 000 pool rows.

* random: the mapping fitted on the first N rows of ``--repeats`` random orders of
  the pool, N in ``--random-sizes``; the reference is the mean RMSE at N = 200;
* active: ``--start`` random rows, then batches of ``--batch`` rows picked by
  :func:`local_procrustes.mappings.selection.suggest` from the rest of the pool,
  the mapping refitted after each batch, up to 200 rows, for each of the
  ``--repeats`` random starts.

The goal: active selection reaches the reference RMSE with <= 50 % of the pairs
(100). One JSON line per fitted mapping goes to ``--out``; ``--table`` prints the
Markdown of BENCHMARKS.md from it.

    .venv/bin/python bench/bench_active.py                    # the three pairs (~15 min)
    .venv/bin/python bench/bench_active.py --bound            # the design bound (~3 min)
    .venv/bin/python bench/bench_active.py --stationarity     # does the error hide? (~1 min)
    .venv/bin/python bench/bench_active.py --mapping chain --noise 0.5 --repeats 10  # (~2 min)
    .venv/bin/python bench/bench_active.py --mapping chain --bound  # any selection's bound (16 s)
    .venv/bin/python bench/bench_active.py --table
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from local_procrustes._threads import limit_threads
from local_procrustes.experiments import realarms
from local_procrustes.mappings import AutoMapping, ChainMapping, LocalGPMapping
from local_procrustes.mappings.selection import chain_design, suggest

PAIRS = {
    "ur5_ur10": ("ur5", "ur10", "joints", "identity"),
    "panda_xarm7": ("panda", "xarm7", "joints", "zero"),
    "panda_ur5": ("panda", "ur5", "workspace", "procrustes"),
}
REFERENCE_N = 200
CHAIN_MAPPINGS = ("chain", "auto_chain")  # same-command pairs only (the joints are shared)


def _mapping(name: str, base: str, seed: int, source: str):
    if name == "auto":
        return AutoMapping(random_state=seed)
    if name == "chain":
        return ChainMapping(source)
    if name == "auto_chain":
        return AutoMapping(source_chain=source, random_state=seed)
    return LocalGPMapping(base=base, random_state=seed)


def _label(args, base: str) -> str:
    if args.mapping in CHAIN_MAPPINGS:
        return f"{args.mapping}, {args.criterion}-optimal, noise {args.noise:g} mm"
    return args.mapping if args.mapping == "auto" else f"gp_{base}"


def _pick(est, X, n: int, args) -> np.ndarray:
    """suggest's picks; for the chain modes the criterion of --criterion (the rule's rival)."""
    if args.mapping not in CHAIN_MAPPINGS:
        return suggest(est, X, n)
    chain = est.estimator_ if isinstance(est, AutoMapping) else est
    if not isinstance(chain, ChainMapping):  # AutoMapping picked a GP or PA: its own rule
        return suggest(est, X, n)
    pool = np.random.default_rng(0).permutation(len(X))[:2000]  # suggest's max_candidates
    return pool[chain_design(chain, X[pool], n, args.criterion)]


def _score(est, data, kind, tgt) -> float:
    Ts, Tt = data
    err = realarms._errors(kind, tgt, np.asarray(est.predict(Ts)), Tt)
    return float(np.sqrt(np.mean(err**2)))


def _record(ctx: dict, strategy: str, repeat: int, idx: np.ndarray, seconds: float):
    """Fit the mapping on the pool rows `idx`, score it, append one JSON line."""
    args, base = ctx["args"], ctx["base"]
    start = time.process_time()
    est = _mapping(args.mapping, base, repeat, ctx["source"]).fit(ctx["Ps"][idx], ctx["Pt"][idx])
    fit_cpu = time.process_time() - start
    row = {
        "pair": ctx["pair"],
        "mapping": _label(args, base),
        "strategy": strategy,
        "repeat": repeat,
        "n": len(idx),
        "rmse_mm": 1000 * _score(est, ctx["test"], ctx["kind"], ctx["tgt"]),
        "select_s": seconds,
        "fit_cpu_s": fit_cpu,
        "chosen": getattr(est, "best_", None),
        "pool": args.pool,
        "n_test": args.n_test,
    }
    with args.out.open("a") as fh:
        fh.write(json.dumps(row) + "\n")
    print(
        f"{row['pair']:12s} {strategy:6s} repeat {repeat} N={row['n']:4d} "
        f"rmse {row['rmse_mm']:9.4f} mm select {seconds:.2f} s fit {fit_cpu:.2f} s "
        f"{row['chosen'] or ''}",
        flush=True,
    )
    return est


def run(pairs, args) -> None:
    for pair in pairs:
        p = list(PAIRS).index(pair)  # the pool of a pair does not depend on which others run
        source, target, kind, base = PAIRS[pair]
        Ps, Pt, tgt = realarms.make_pairs(source, target, kind, args.pool, 1000 + p)
        test = realarms.make_pairs(source, target, kind, args.n_test, 2000 + p)[:2]
        ctx = {"args": args, "base": base, "pair": pair, "kind": kind, "tgt": tgt}
        ctx.update(Ps=Ps, test=test, source=source)
        for repeat in range(args.repeats):
            # One measurement of each pool row's target position a repeat, shared by random
            # and active (a paired comparison); the held-out rows are exact.
            noise = np.random.default_rng(4000 + 100 * p + repeat).normal(size=(len(Pt), 3))
            ctx["Pt"] = Pt.copy()
            ctx["Pt"][:, Pt.shape[1] - 3 :] += 1e-3 * args.noise * noise
            order = np.random.default_rng(repeat).permutation(args.pool)
            for n in args.random_sizes:
                _record(ctx, "random", repeat, order[:n], 0.0)
            idx = list(order[: args.start])
            seconds = 0.0
            while True:
                est = _record(ctx, "active", repeat, np.array(idx), seconds)
                if len(idx) >= REFERENCE_N:
                    break
                rest = np.setdiff1d(np.arange(args.pool), idx)
                start = time.process_time()
                picks = _pick(est, Ps[rest], min(args.batch, REFERENCE_N - len(idx)), args)
                seconds = time.process_time() - start
                idx += [int(i) for i in rest[picks]]


def chain_bound(pairs, args, iterations: int = 3000) -> None:
    """The most any selection from the pool can save for the calibrated chain (noise only).

    With i.i.d. position noise the chain's held-out error is its linearised prediction
    variance, ``σ² mean_c tr(G_c M⁻¹ G_cᵀ) = σ² tr(S M⁻¹)`` (``G`` the calibration
    Jacobian on the free directions, ``S`` its pool mean, :mod:`.selection`). N random rows
    give about ``tr(S (N S)⁻¹) = r / N``; the best design measure ``w`` on the pool gives
    ``φ* / N`` with ``φ* = min_w tr(S M(w)⁻¹)``, ``M(w) = Σ_c w_c G_cᵀ G_c``, found by the
    multiplicative algorithm ``w_c ← w_c (d_c / φ)^(1/2)``, ``d_c = tr(G_c M⁻¹ S M⁻¹ G_cᵀ)``
    (Silvey, Titterington & Torsney 1978; the power 1/2 for linear criteria, Torsney 1983);
    the design is optimal when ``max_c d_c = φ`` (the general equivalence theorem, Kiefer
    1974), which the row reports. ``φ* / r`` is the least share of random's pairs any
    selection needs (an approximate design bounds the exact ones).
    """
    from local_procrustes.mappings.selection import chain_free_jacobians

    for pair in pairs:
        p = list(PAIRS).index(pair)
        source, target, kind, _ = PAIRS[pair]
        Ps, Pt, _ = realarms.make_pairs(source, target, kind, 2040, 1000 + p)
        chain = ChainMapping(source).fit(Ps[:40], Pt[:40])  # noise-free: the true chain
        _, G = chain_free_jacobians(chain, Ps[40:])
        F = np.einsum("pkr,pks->prs", G, G)
        S = F.mean(axis=0)
        w = np.full(len(F), 1.0 / len(F))
        for _ in range(iterations):
            M_inv = np.linalg.inv(np.einsum("p,prs->rs", w, F))
            phi = float(np.trace(S @ M_inv))
            d = np.einsum("prs,rs->p", F, M_inv @ S @ M_inv)
            w *= np.sqrt(d / phi)
            w /= w.sum()
        row = {
            "pair": pair,
            "chain_bound": True,
            "rank": G.shape[2],
            "phi_optimal": phi,
            "max_d_over_phi": float(d.max() / phi),
            "support_rows": int(np.sum(w > 1e-4)),
            "least_share": phi / G.shape[2],
        }
        with args.out.open("a") as fh:
            fh.write(json.dumps(row) + "\n")
        print(json.dumps(row), flush=True)


def design_bound(pairs, args) -> None:
    """What a variance-based design could save if the GP knew its kernel from the start.

    The kernel of a GP fitted on 1 000 random pairs stands for the true one; over a pool
    of 2 000 rows, the mean posterior variance (in units of the kernel's amplitude) after
    N random rows (mean of 3 draws) is compared with that after the first N picks of the
    greedy integrated variance reduction from no data. Where the picks need as many rows
    as random ones for the same variance, no selection by this GP's variance can do better.
    """
    from scipy import linalg

    from local_procrustes.mappings import selection

    for pair in pairs:
        p = list(PAIRS).index(pair)  # the pool of a pair does not depend on which others run
        source, target, kind, base = PAIRS[pair]
        Ps = realarms.make_pairs(source, target, kind, 3000, 3000 + p)
        gp = LocalGPMapping(base=base, random_state=0).fit(Ps[0][:1000], Ps[1][:1000])
        Z = selection._gp_inputs(gp, Ps[0][1000:])
        a, noise = gp.amplitude_, gp.noise_ + 1e-10 * gp.amplitude_
        K = selection._kernel(a, Z, Z)

        def mean_variance(idx, K=K, a=a, noise=noise):
            L = selection._cholesky(K[np.ix_(idx, idx)], noise)
            V = linalg.solve_triangular(L, K[idx], lower=True)
            return float(np.mean(np.diag(K) - np.sum(V * V, axis=0))) / a

        rng = np.random.default_rng(0)
        picks = selection._greedy_variance_reduction(K, noise, REFERENCE_N)
        for n in (50, 100, 150, REFERENCE_N):
            row = {
                "pair": pair,
                "bound": True,
                "n": n,
                "random_variance": float(
                    np.mean([mean_variance(rng.permutation(len(Z))[:n]) for _ in range(3)])
                ),
                "greedy_variance": mean_variance(picks[:n]),
            }
            with args.out.open("a") as fh:
                fh.write(json.dumps(row) + "\n")
            print(json.dumps(row), flush=True)


def _loo_error_scale(gp: LocalGPMapping) -> np.ndarray:
    """Each training pair's squared standardised leave-one-out residual, mean over columns.

    For an exact GP with ``α = K⁻¹ r`` the leave-one-out residual of pair i is
    ``α_i / [K⁻¹]_ii`` and its variance ``1 / [K⁻¹]_ii`` (Rasmussen & Williams 2006,
    eq. 5.12): ``z_i² = α_i² / [K⁻¹]_ii`` has mean 1 where the kernel's amplitude is
    right and is larger where the map errs more than the stationary kernel says.
    """
    from scipy import linalg

    from local_procrustes.mappings import selection

    a = float(gp.amplitude_)
    n = gp.train_inputs_.shape[0]
    total, count = np.zeros(n), np.zeros(n)
    for e, rows in enumerate(gp.expert_index_):
        T = gp.train_inputs_[rows]
        L = selection._cholesky(selection._kernel(a, T, T), float(gp.noise_) + 1e-10 * a)
        L_inv = linalg.solve_triangular(L, np.eye(len(rows)), lower=True)
        total[rows] += np.mean(gp.expert_alpha_[e] ** 2, axis=1) / np.sum(L_inv**2, axis=0)
        count[rows] += 1
    return total / np.maximum(count, 1)


def stationarity(pairs, args, k: int = 10) -> None:
    """Does the map err where a stationary GP cannot see it? (The premise of error weighting.)

    The mapping fitted on N random pool rows; at the held-out rows, the true squared error
    smoothed over each row's `k` nearest held-out rows (kernel metric) is rank-correlated
    (Spearman) with the GP's posterior variance and with a model of the local error scale:
    the mean squared standardised leave-one-out residual of the `k` nearest training pairs.
    A non-stationary error that the data reveal would make the second correlate; the
    selection weighted by it is only worth trying where it does.
    """
    from scipy.spatial import cKDTree
    from scipy.stats import spearmanr

    from local_procrustes.mappings import selection

    for pair in pairs:
        p = list(PAIRS).index(pair)  # the pool of a pair does not depend on which others run
        source, target, kind, base = PAIRS[pair]
        Ps, Pt, tgt = realarms.make_pairs(source, target, kind, args.pool, 1000 + p)
        Ts, Tt = realarms.make_pairs(source, target, kind, args.n_test, 2000 + p)[:2]
        for n in (100, REFERENCE_N):
            idx = np.random.default_rng(0).permutation(args.pool)[:n]
            gp = LocalGPMapping(base=base, random_state=0).fit(Ps[idx], Pt[idx])
            Z = selection._gp_inputs(gp, Ts)
            variance = np.maximum(np.diag(selection._posterior(gp, Z)), 0.0)
            z2 = _loo_error_scale(gp)
            scale = z2[cKDTree(gp.train_inputs_).query(Z, k=min(k, n))[1]].mean(axis=1)
            err2 = realarms._errors(kind, tgt, np.asarray(gp.predict(Ts)), Tt) ** 2
            smooth = err2[cKDTree(Z).query(Z, k=k)[1]].mean(axis=1)
            top = np.sort(err2)[::-1][: err2.size // 10].sum() / err2.sum()
            row = {
                "pair": pair,
                "stationarity": True,
                "n": n,
                "corr_variance": float(spearmanr(variance, smooth)[0]),
                "corr_loo_scale": float(spearmanr(scale, smooth)[0]),
                "corr_scale_times_variance": float(spearmanr(scale * variance, smooth)[0]),
                "loo_scale_q10_q50_q90": [float(v) for v in np.quantile(scale, [0.1, 0.5, 0.9])],
                "top_decile_mse_share": float(top),
            }
            with args.out.open("a") as fh:
                fh.write(json.dumps(row) + "\n")
            print(json.dumps(row), flush=True)


def table(path: Path) -> str:
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    bounds = [r for r in rows if r.get("bound")]
    stationary = [r for r in rows if r.get("stationarity")]
    chain_bounds = [r for r in rows if r.get("chain_bound")]
    rows = [r for r in rows if not r.get("bound") and not r.get("stationarity")]
    rows = [r for r in rows if not r.get("chain_bound")]
    latest = {(r["pair"], r["mapping"], r["strategy"], r["repeat"], r["n"]): r for r in rows}
    out = [
        "| pair (mapping) | random RMSE at N = 100 / 200 (mm) | active RMSE at N = 60 / 100 / "
        "140 / 200 (mm) | pairs active needs for random-200's RMSE | share |",
        "|---|---:|---:|---:|---:|",
    ]
    for pair, mapping in dict.fromkeys((k[0], k[1]) for k in latest):

        def mean(strategy, n, pair=pair, mapping=mapping):
            vals = [
                r["rmse_mm"]
                for k, r in latest.items()
                if k[:3] == (pair, mapping, strategy) and k[4] == n
            ]
            return float(np.mean(vals)) if vals else float("nan")

        reference = mean("random", REFERENCE_N)
        sizes = sorted({k[4] for k in latest if k[:3] == (pair, mapping, "active")})
        needed = next((n for n in sizes if mean("active", n) <= reference), None)
        share = "" if needed is None else f"{needed / REFERENCE_N:.0%}"
        cells = " / ".join(f"{mean('active', n):.3g}" for n in (60, 100, 140, 200))
        out.append(
            f"| {pair.replace('_', ' -> ')} ({mapping}) | {mean('random', 100):.3g} / "
            f"{reference:.3g} | {cells} | {needed if needed else '> 200'} | {share or '-'} |"
        )
    curves = [k for k in dict.fromkeys((k[0], k[1]) for k in latest) if "chain" in k[1]]
    if curves:
        sizes = list(range(20, REFERENCE_N + 1, 20))
        out += [
            "",
            "| pair (mapping) | strategy | " + " | ".join(f"N = {n}" for n in sizes) + " |",
            "|---|---|" + "---:|" * len(sizes),
        ]
        for pair, mapping in curves:
            for strategy in ("random", "active"):
                cells = []
                for n in sizes:
                    vals = [
                        r["rmse_mm"]
                        for k, r in latest.items()
                        if k[:3] == (pair, mapping, strategy) and k[4] == n
                    ]
                    cells.append(f"{np.mean(vals):.3g}" if vals else "")
                out.append(
                    f"| {pair.replace('_', ' -> ')} ({mapping}) | {strategy} | "
                    + " | ".join(cells)
                    + " |"
                )
    if chain_bounds:
        out += [
            "",
            "| pair | free parameters r | optimal design's φ* (random: r) | max d / φ* | "
            "rows in its support | least share of random's pairs any selection needs |",
            "|---|---:|---:|---:|---:|---:|",
        ]
        for r in {b["pair"]: b for b in chain_bounds}.values():
            out.append(
                f"| {r['pair'].replace('_', ' -> ')} | {r['rank']} | {r['phi_optimal']:.2f} | "
                f"{r['max_d_over_phi']:.3f} | {r['support_rows']} | {r['least_share']:.0%} |"
            )
    if bounds:
        out += [
            "",
            "| pair | mean posterior variance / amplitude, random vs greedy: "
            + " | ".join(f"N = {n}" for n in (50, 100, 150, REFERENCE_N))
            + " |",
            "|---|" + "---:|" * 4,
        ]
        for pair in dict.fromkeys(r["pair"] for r in bounds):
            last = {r["n"]: r for r in bounds if r["pair"] == pair}
            cells = [
                f"{last[n]['random_variance']:.3g} vs {last[n]['greedy_variance']:.3g}"
                for n in (50, 100, 150, REFERENCE_N)
                if n in last
            ]
            out.append(f"| {pair.replace('_', ' -> ')} | " + " | ".join(cells) + " |")
    if stationary:
        out += [
            "",
            "| pair | N | rank corr. of the smoothed squared error with: GP variance | "
            "LOO error scale | scale x variance | LOO scale q10 / q50 / q90 | "
            "MSE share of the worst 10 % rows |",
            "|---|---:|---:|---:|---:|---:|---:|",
        ]
        last = {(r["pair"], r["n"]): r for r in stationary}
        for (pair, n), r in last.items():
            q = " / ".join(f"{v:.2f}" for v in r["loo_scale_q10_q50_q90"])
            out.append(
                f"| {pair.replace('_', ' -> ')} | {n} | {r['corr_variance']:.2f} | "
                f"{r['corr_loo_scale']:.2f} | {r['corr_scale_times_variance']:.2f} | {q} | "
                f"{r['top_decile_mse_share']:.0%} |"
            )
    return "\n".join(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--pairs", nargs="+", choices=list(PAIRS), help="default: all (chain modes: same-command)"
    )
    parser.add_argument("--mapping", choices=["gp", "auto", *CHAIN_MAPPINGS], default="gp")
    parser.add_argument(
        "--noise",
        type=float,
        default=0.0,
        help="Gaussian noise (mm) on the pool's target positions",
    )
    parser.add_argument(
        "--criterion",
        choices=["i", "d"],
        default="i",
        help="chain modes: I-optimal (suggest's rule) or D-optimal picks",
    )
    parser.add_argument("--pool", type=int, default=5000)
    parser.add_argument("--n-test", type=int, default=2000)
    parser.add_argument("--start", type=int, default=20)
    parser.add_argument("--batch", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument(
        "--random-sizes",
        nargs="+",
        type=int,
        help="default: 100 and 200 (chain modes: 20, 40, ..., 200, cheap fits)",
    )
    parser.add_argument("--out", type=Path, default=Path("results/bench_active.jsonl"))
    parser.add_argument("--table", action="store_true", help="print the table and exit")
    parser.add_argument(
        "--stationarity",
        action="store_true",
        help="only the test of a non-stationary error (does the map err where the GP is sure?)",
    )
    parser.add_argument(
        "--bound", action="store_true", help="only the design bound (the GP's kernel known)"
    )
    args = parser.parse_args()
    chain = args.mapping in CHAIN_MAPPINGS
    if args.pairs is None:
        args.pairs = [p for p in PAIRS if PAIRS[p][2] == "joints" or not chain]
    if args.random_sizes is None:
        args.random_sizes = list(range(20, REFERENCE_N + 1, 20)) if chain else [100, REFERENCE_N]
    if chain:
        different = [p for p in args.pairs if PAIRS[p][2] != "joints"]
        if different:
            parser.error(f"--mapping {args.mapping} needs same-command pairs; not {different}")
    if args.table:
        print(table(args.out))
        return
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with limit_threads(1):
        if args.stationarity:
            stationarity(args.pairs, args)
        else:
            bound = chain_bound if chain else design_bound
            (bound if args.bound else run)(args.pairs, args)


if __name__ == "__main__":
    main()
