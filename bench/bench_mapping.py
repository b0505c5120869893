"""Fit and predict times, K, mapping RMSE and peak memory of PA and LPA.

The paper's two set-ups (Sec. IV-A and IV-B): the planar 2-link arms (source
links 0.3/0.25 m, target 0.6/0.2 m, joints in [0, pi/2] x [0, pi], rows
[theta1, theta2, x, y], latent_dim 3, n_min 7) and the 3-DoF arms (yaw in
[-pi/2, pi/2], two pitch joints in [0, pi/2], same links, rows
[theta1..3, x, y, z], no PCA, n_min 10), c_min = 1e-3 throughout.

Every LPA figure is set against a straightforward reference implementation of
the same algorithm (``NaiveLPA`` below: per-cluster Python loops, the stock
scikit-learn steps, per-point prediction), run in the same process, so the
speed-ups are measured ratios.

    .venv/bin/python bench/bench_mapping.py            # the BENCHMARKS.md figures
    .venv/bin/python bench/bench_mapping.py --quick    # a tiny smoke run
"""

from __future__ import annotations

import argparse
import platform
import time
import tracemalloc

import numpy as np
from sklearn.cluster import KMeans
from sklearn.mixture import GaussianMixture

from local_procrustes import LocalProcrustes, Procrustes
from local_procrustes._threads import limit_threads
from local_procrustes.robots import arm_3dof, planar_2link

SOURCE_LINKS, TARGET_LINKS = (0.3, 0.25), (0.6, 0.2)


# -- data ----------------------------------------------------------------------------
def two_link_pairs(n: int, rng: np.random.Generator):
    q = rng.uniform([0.0, 0.0], [np.pi / 2, np.pi], size=(n, 2))
    src, tgt = planar_2link(*SOURCE_LINKS), planar_2link(*TARGET_LINKS)
    return np.column_stack([q, src.fk(q)]), np.column_stack([q, tgt.fk(q)])


def three_dof_pairs(n: int, rng: np.random.Generator):
    q = rng.uniform([-np.pi / 2, 0.0, 0.0], [np.pi / 2, np.pi / 2, np.pi / 2], size=(n, 3))
    src, tgt = arm_3dof(*SOURCE_LINKS), arm_3dof(*TARGET_LINKS)
    return np.column_stack([q, src.fk(q)]), np.column_stack([q, tgt.fk(q)])


SETUPS = {
    "2-link": dict(pairs=two_link_pairs, joints=2, lpa=dict(latent_dim=3, n_min=7)),
    "3-DoF": dict(pairs=three_dof_pairs, joints=3, lpa=dict(latent_dim=None, n_min=10)),
}


# -- the straightforward reference -------------------------------------------------------
class NaiveLPA:
    """Algorithm 1 and 2 written the obvious way, for timing comparisons only.

    Per-cluster Python loops with a `Procrustes` object for every split test,
    the stock `GaussianMixture` (its E and M steps loop over the components),
    default BLAS threading, and eq. 10 evaluated point by point.
    """

    def __init__(self, latent_dim, n_min, c_min=1e-3, n_init=3, cluster_error="rmse", seed=0):
        self.latent_dim, self.n_min, self.c_min = latent_dim, n_min, c_min
        self.n_init, self.cluster_error, self.seed = n_init, cluster_error, seed

    def _error(self, Zs, Zt):
        residual = Procrustes().fit(Zs, Zt).predict(Zs) - Zt
        sum_sq = np.sum(residual**2)
        n = len(Zs)
        return np.sqrt(sum_sq) / n if self.cluster_error == "paper" else np.sqrt(sum_sq / n)

    def _split(self, Zs, Zt, rng):
        h = np.zeros(len(Zs), dtype=int)
        final = [False]
        K, changed = 1, True
        while changed:
            changed = False
            for k in range(K):
                if final[k]:
                    continue
                idx = np.flatnonzero(h == k)
                if self._error(Zs[idx], Zt[idx]) <= self.c_min:
                    final[k] = True
                    continue
                halves = KMeans(2, n_init=1, random_state=rng.randint(2**31 - 1)).fit_predict(
                    Zs[idx]
                )
                if min(np.sum(halves == 0), np.sum(halves == 1)) >= self.n_min:
                    h[idx[halves == 1]] = K
                    K += 1
                    final.append(False)
                    changed = True
                else:
                    final[k] = True
        return h, K

    def fit(self, Xs, Xt):
        from sklearn.decomposition import PCA

        if self.latent_dim:
            self.pca_s = PCA(self.latent_dim).fit(Xs)
            Zs, Zt = self.pca_s.transform(Xs), PCA(self.latent_dim).fit_transform(Xt)
        else:
            self.pca_s, Zs, Zt = None, Xs, Xt
        rng = np.random.RandomState(self.seed)
        best = None
        for _ in range(self.n_init):
            h, K = self._split(Zs, Zt, rng)
            w = np.array([np.mean(h == k) for k in range(K)])
            mu = np.array([Zs[h == k].mean(0) for k in range(K)])
            cov = np.array(
                [np.cov(Zs[h == k].T, bias=True) + 1e-6 * np.eye(Zs.shape[1]) for k in range(K)]
            )
            gmm = GaussianMixture(
                K,
                init_params="random_from_data",  # the *_init below replace it
                weights_init=w,
                means_init=mu,
                precisions_init=np.linalg.inv(cov),
            )
            score = _naive_log_likelihood(Zs, w, mu, cov)
            if best is None or score > best[0]:
                best = (score, gmm)
        self.gmm = best[1].fit(Zs)
        labels = self.gmm.predict(Zs)
        self.maps = [
            Procrustes().fit(Xs[labels == k], Xt[labels == k])
            for k in range(self.gmm.n_components)
            if np.sum(labels == k) >= 2
        ]
        self.keep = [k for k in range(self.gmm.n_components) if np.sum(labels == k) >= 2]
        return self

    def predict(self, X):
        Z = self.pca_s.transform(X) if self.pca_s is not None else X
        gamma = self.gmm.predict_proba(Z)[:, self.keep]
        gamma /= gamma.sum(1, keepdims=True)
        coef = np.stack([m.coef_ for m in self.maps])
        intercept = np.stack([m.intercept_ for m in self.maps])
        out = np.empty((len(X), coef.shape[1]))
        for i in range(len(X)):
            out[i] = gamma[i] @ (coef @ X[i] + intercept)
        return out

    @property
    def n_clusters(self):
        return len(self.maps)


def _naive_log_likelihood(Z, w, mu, cov):
    from scipy.stats import multivariate_normal

    dens = sum(w[k] * multivariate_normal(mu[k], cov[k]).pdf(Z) for k in range(len(w)))
    return float(np.mean(np.log(dens)))


# -- measurement ----------------------------------------------------------------------------
def timed(fn, repeat: int):
    """Best wall time of `repeat` calls and the result of the last one."""
    best, result = np.inf, None
    for _ in range(repeat):
        start = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - start)
    return best, result


def peak_mib(fn) -> float:
    """Peak traced allocation (MiB) of one call."""
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1] / 2**20
    finally:
        tracemalloc.stop()


def ee_rmse(pred, truth, joints):
    """Root mean squared end-effector distance (the x, y[, z] part of a row), metres."""
    return float(np.sqrt(np.mean(np.sum((pred - truth)[:, joints:] ** 2, axis=1))))


def run_case(setup_name, n_train, n_test, args, rng_seed=0):
    setup = SETUPS[setup_name]
    rng = np.random.default_rng(rng_seed)
    Xs, Xt = setup["pairs"](n_train, rng)
    Qs, Qt = setup["pairs"](n_test, rng)
    joints = setup["joints"]
    rows = []
    repeat = 3 if n_train <= 1000 else 1

    fit_t, pa = timed(lambda: Procrustes().fit(Xs, Xt), repeat)
    pred_t, pred = timed(lambda: pa.predict(Qs), repeat)
    rows.append(
        dict(
            setup=setup_name,
            n=n_train,
            method="PA",
            K=1,
            fit=fit_t,
            predict=pred_t,
            rmse=ee_rmse(pred, Qt, joints),
            fit_mib=peak_mib(lambda: Procrustes().fit(Xs, Xt)),
            predict_mib=peak_mib(lambda: pa.predict(Qs)),
        )
    )
    for cluster_error in ("rmse", "paper"):
        params = dict(c_min=1e-3, cluster_error=cluster_error, random_state=0, **setup["lpa"])
        fit_t, lpa = timed(lambda p=params: LocalProcrustes(**p).fit(Xs, Xt), repeat)
        pred_t, pred = timed(lambda m=lpa: m.predict(Qs), repeat)
        row = dict(
            setup=setup_name,
            n=n_train,
            method=f"LPA ({cluster_error})",
            K=lpa.n_clusters_,
            fit=fit_t,
            predict=pred_t,
            rmse=ee_rmse(pred, Qt, joints),
            fit_mib=peak_mib(lambda p=params: LocalProcrustes(**p).fit(Xs, Xt)),
            predict_mib=peak_mib(lambda m=lpa: m.predict(Qs)),
        )
        # The arithmetic bound: evaluating all K local maps (2 d_t d_s flops each)
        # and all K log-densities (2 q flops each, q = d(d+1)/2 + d + 1) for every
        # query, at the GEMM throughput this process measures.
        d = lpa.gmm_.means_.shape[1]
        q = d * (d + 1) // 2 + d + 1
        flops = n_test * lpa.n_clusters_ * 2 * (Xt.shape[1] * Xs.shape[1] + q)
        row["bound"] = flops / args.flop_rate
        if cluster_error == "rmse" and not args.skip_naive:
            naive_params = dict(cluster_error=cluster_error, seed=0, **setup["lpa"])
            naive_fit, naive = timed(lambda p=naive_params: NaiveLPA(**p).fit(Xs, Xt), 1)
            naive_pred, npred = timed(lambda m=naive: m.predict(Qs), 1)
            with limit_threads(1):
                naive1_fit, _ = timed(lambda p=naive_params: NaiveLPA(**p).fit(Xs, Xt), 1)
            row.update(
                naive1_fit=naive1_fit,
                naive_fit=naive_fit,
                naive_predict=naive_pred,
                naive_K=naive.n_clusters,
                naive_rmse=ee_rmse(npred, Qt, joints),
                naive_predict_mib=peak_mib(lambda m=naive: m.predict(Qs)),
            )
        rows.append(row)
        print(
            f"  {setup_name} N={n_train} {row['method']}: K={row['K']} fit {fit_t:.3f}s "
            f"predict {pred_t:.3f}s",
            flush=True,
        )
    return rows


def gemm_flop_rate(size: int = 1500) -> float:
    """Floating-point operations a second of a large matrix product, here and now."""
    a = np.random.default_rng(0).normal(size=(size, size))
    t, _ = timed(lambda: a @ a, 3)
    return 2 * size**3 / t


def big_predict(args):
    """Memory and time of mapping many points with the largest model (K ~ 350)."""
    rng = np.random.default_rng(1)
    Xs, Xt = three_dof_pairs(args.big_train, rng)
    lpa = LocalProcrustes(c_min=1e-3, n_min=10, random_state=0).fit(Xs, Xt)
    Q, _ = three_dof_pairs(args.big_points, rng)
    t, out = timed(lambda: lpa.predict(Q), 1)
    mib = peak_mib(lambda: lpa.predict(Q))
    return dict(K=lpa.n_clusters_, n=args.big_points, time=t, mib=mib, out_mib=out.nbytes / 2**20)


def fmt_table(rows):
    lines = [
        "| set-up | N | method | K | fit (s) | predict (s) | mapping RMSE (mm) "
        "| peak MiB fit / predict | reference fit (s) | reference fit, 1 thread (s) "
        "| reference predict (s) | speed-up fit / fit (1 thread) / predict "
        "| predict / arithmetic bound |",
        "|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        ref = ("", "", "", "")
        if "naive_fit" in r:
            ref = (
                f"{r['naive_fit']:.3f} (K={r['naive_K']})",
                f"{r['naive1_fit']:.3f}",
                f"{r['naive_predict']:.3f} ({r['naive_predict_mib']:.0f} MiB)",
                f"{r['naive_fit'] / r['fit']:.1f}x / {r['naive1_fit'] / r['fit']:.1f}x "
                f"/ {r['naive_predict'] / r['predict']:.1f}x",
            )
        bound = f"{r['predict'] / r['bound']:.1f}" if "bound" in r and r["K"] >= 50 else ""
        lines.append(
            f"| {r['setup']} | {r['n']} | {r['method']} | {r['K']} | {r['fit']:.3f} "
            f"| {r['predict']:.3f} | {r['rmse'] * 1e3:.3f} "
            f"| {r['fit_mib']:.1f} / {r['predict_mib']:.1f} | {' | '.join(ref)} "
            f"| {bound} |"
        )
    return "\n".join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="tiny sizes, a smoke run")
    parser.add_argument("--skip-naive", action="store_true", help="no reference runs")
    parser.add_argument(
        "--case",
        action="append",
        metavar="SETUP:N",
        help="run only these cases, e.g. --case 3-DoF:10000 (repeatable)",
    )
    parser.add_argument("--skip-big", action="store_true", help="no million-point predict")
    args = parser.parse_args(argv)
    if args.quick:
        cases = [("2-link", 100, 2000), ("3-DoF", 300, 2000)]
        args.big_train, args.big_points = 300, 20_000
    else:
        cases = [
            ("2-link", 100, 10_000),
            ("2-link", 800, 10_000),
            ("3-DoF", 2000, 100_000),
            ("3-DoF", 10_000, 100_000),
        ]
        args.big_train, args.big_points = 10_000, 1_000_000
    if args.case:
        cases = [c for c in cases if f"{c[0]}:{c[1]}" in args.case]
    print(f"python {platform.python_version()}, numpy {np.__version__}, {platform.machine()}")
    args.flop_rate = gemm_flop_rate()
    print(f"GEMM throughput: {args.flop_rate / 1e9:.1f} GFLOP/s")
    rows = []
    for setup_name, n_train, n_test in cases:
        rows.extend(run_case(setup_name, n_train, n_test, args))
    print()
    print(fmt_table(rows))
    if not args.skip_big:
        big = big_predict(args)
        print()
        print(
            f"LPA predict of {big['n']:,} points (3-DoF, K = {big['K']}): {big['time']:.2f} s, "
            f"peak {big['mib']:.0f} MiB traced (of which {big['out_mib']:.0f} MiB is the output)"
        )


if __name__ == "__main__":
    main()
