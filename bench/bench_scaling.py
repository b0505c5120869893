"""How the costs grow: mappings against N and row width, LWPR against its receptive fields.

Three sweeps (and, with ``--sweeps lpafit``, issue 13's LPA goals), single-threaded
(``OMP_NUM_THREADS=1`` and friends are set before NumPy is imported):

1. **N** (10^2 ... 10^5 pairs) on the paper's 3-DoF set-up (source links
   0.3/0.25 m, target 0.6/0.2 m, yaw in [-pi/2, pi/2], two pitches in
   [0, pi/2], rows [theta1..3, x, y, z]): fit time, predict time of 10 000
   fresh rows, the peak traced memory of each (tracemalloc, a separate call)
   and K. Entries (``ENTRIES``, by name): PA; LPA as `bench_mapping.py` runs
   it (``n_min=10``, ``c_min=1e-3``, no PCA: K grows with N until the
   clusters meet ``c_min``); LPA at fixed K (``c_min=0``, so that only
   ``n_min = N / 64`` stops the splitting: K near 32-64 whatever N); LPA at a
   fixed number of points per component (``c_min=0``, ``n_min=32``: K grows
   in proportion to N, the point density); and the library's default mapping
   (:data:`local_procrustes.transfer.DEFAULT_MAPPING`), looked up by name and
   skipped with a note where it does not exist.
2. **Row width** 4 ... 20 at N = 2 000: planar J-link arms (J = 2 ... 18,
   rows [q1..qJ, x, y]; source links 0.55/J m each, target links drawn in
   [0.5, 1.5] times those, joints in [0, pi/2]).
3. **LWPR** on the 2-link arm (10 000 points, 5 epochs to grow the receptive
   fields, then one more timed in-order pass): updates/s and predictions/s of
   10 000 fresh points against the number of receptive fields (init_D = 25 ...
   1600, init_alpha = 10, w_gen = 0.2).

For every series the growth exponent is the slope of a least-squares line
through (log x, log time), printed over all points and over the upper half of
the range, where fixed per-call costs no longer dominate. Times are CPU time
of this process (``time.process_time``); the machine is shared, so the load
average is printed.

    .venv/bin/python bench/bench_scaling.py                 # all sweeps
    .venv/bin/python bench/bench_scaling.py --quick         # N <= 10^4, fewer widths
    .venv/bin/python bench/bench_scaling.py --sweeps n --entries PA LPA
    .venv/bin/python bench/bench_scaling.py --sweeps lpafit   # issue 13's LPA fit/predict goals
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import functools  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402
import tracemalloc  # noqa: E402
from collections.abc import Callable  # noqa: E402

import numpy as np  # noqa: E402

from local_procrustes.models import LWPR  # noqa: E402

SOURCE_LINKS, TARGET_LINKS = (0.3, 0.25), (0.6, 0.2)


# -- data ------------------------------------------------------------------------------------
def three_dof_fk(q: np.ndarray, l1: float, l2: float) -> np.ndarray:
    yaw, p1, p2 = q.T
    r = l1 * np.cos(p1) + l2 * np.cos(p1 + p2)
    z = l1 * np.sin(p1) + l2 * np.sin(p1 + p2)
    return np.c_[r * np.cos(yaw), r * np.sin(yaw), z]


def three_dof_pairs(n: int, rng: np.random.Generator):
    q = rng.uniform([-np.pi / 2, 0.0, 0.0], [np.pi / 2, np.pi / 2, np.pi / 2], size=(n, 3))
    return (
        np.column_stack([q, three_dof_fk(q, *SOURCE_LINKS)]),
        np.column_stack([q, three_dof_fk(q, *TARGET_LINKS)]),
    )


def planar_fk(q: np.ndarray, links: np.ndarray) -> np.ndarray:
    angles = np.cumsum(q, axis=1)
    return np.c_[np.cos(angles) @ links, np.sin(angles) @ links]


def planar_pairs(n: int, width: int, rng: np.random.Generator):
    """Rows [q1..qJ, x, y] of a source and a target planar J-link arm, J = width - 2."""
    n_joints = width - 2
    src = np.full(n_joints, 0.55 / n_joints)
    tgt = src * np.random.default_rng(n_joints).uniform(0.5, 1.5, n_joints)
    q = rng.uniform(0.0, np.pi / 2, size=(n, n_joints))
    return np.column_stack([q, planar_fk(q, src)]), np.column_stack([q, planar_fk(q, tgt)])


# -- the entries -----------------------------------------------------------------------------
def _make_mapping(name: str, **params):
    from local_procrustes import transfer

    return transfer.make_mapping(name, **params)


def _default_mapping(n: int, width: int):
    from local_procrustes import transfer

    name = getattr(transfer, "DEFAULT_MAPPING", None)
    if name is None:
        raise LookupError("local_procrustes.transfer has no DEFAULT_MAPPING")
    return _make_mapping(name, random_state=0)


# Largest N an entry is run at: with K growing in proportion to N, the EM's
# dense (N, K) responsibilities reach gigabytes (8 N K bytes each) at N = 10^5.
MAX_N = {"LPA, K ∝ N": 30_000}

# name -> factory(N, row width) of an unfitted mapping
ENTRIES: dict[str, Callable[[int, int], object]] = {
    "PA": lambda n, width: _make_mapping("pa"),
    "LPA": lambda n, width: _make_mapping(
        "lpa", n_min=max(10, width), c_min=1e-3, n_init=3, random_state=0
    ),
    "LPA, K fixed": lambda n, width: _make_mapping(
        "lpa", n_min=max(width, n // 64), c_min=0.0, n_init=3, random_state=0
    ),
    "LPA, K ∝ N": lambda n, width: _make_mapping(
        "lpa", n_min=max(width, 32), c_min=0.0, n_init=3, random_state=0
    ),
    "default mapping": _default_mapping,
}


def n_components(est) -> str:
    """K of an LPA (or of the LPA an automatic mapping picked), and the pick."""
    inner = getattr(est, "estimator_", est)
    k = getattr(inner, "n_clusters_", getattr(inner, "n_components_", None))
    out = "–" if k is None else str(int(k))
    best = getattr(est, "best_", None)
    return out if best is None else f"{out} ({best})"


def measure(make, Xs, Xt, Xq, memory: bool):
    """Fit and predict time (CPU s), peak traced MiB of each (or None) and the estimator."""
    est = make()
    t0 = time.process_time()
    est.fit(Xs, Xt)
    t_fit = time.process_time() - t0
    t0 = time.process_time()
    est.predict(Xq)
    t_pred = time.process_time() - t0
    # Calls of a few ms: best of repeats, so that the exponents are not noise.
    for _ in range(9 if t_fit < 0.05 else 0):
        t0 = time.process_time()
        make().fit(Xs, Xt)
        t_fit = min(t_fit, time.process_time() - t0)
    for _ in range(9 if t_pred < 0.05 else 0):
        t0 = time.process_time()
        est.predict(Xq)
        t_pred = min(t_pred, time.process_time() - t0)
    mem_fit = mem_pred = None
    if memory:
        again = make()
        tracemalloc.start()
        again.fit(Xs, Xt)
        mem_fit = tracemalloc.get_traced_memory()[1] / 2**20
        tracemalloc.reset_peak()
        base = tracemalloc.get_traced_memory()[0]
        again.predict(Xq)
        mem_pred = (tracemalloc.get_traced_memory()[1] - base) / 2**20
        tracemalloc.stop()
    return t_fit, t_pred, mem_fit, mem_pred, est


def exponent(x, t) -> str:
    """Least-squares slope of log t against log x, over all points and the upper half."""
    x, t = np.asarray(x, float), np.asarray(t, float)
    ok = t > 0
    x, t = x[ok], t[ok]
    if len(x) < 2:
        return "–"
    slope = np.polyfit(np.log(x), np.log(t), 1)[0]
    upper = x >= math.sqrt(x.min() * x.max())
    out = f"{slope:.2f}"
    if upper.sum() >= 2 and upper.sum() < len(x):
        out += f" (upper half: {np.polyfit(np.log(x[upper]), np.log(t[upper]), 1)[0]:.2f})"
    return out


def fmt_mib(v) -> str:
    return "–" if v is None else f"{v:.1f}"


def sweep_mappings(title, axis, values, data, entries, memory, budget, n_query):
    print(f"\n### {title}\n")
    print(
        f"| entry | {axis} | K | fit (s) | predict {n_query} rows (s) | "
        "peak MiB fit / predict |\n|---|---:|---:|---:|---:|---:|"
    )
    summary = []
    for name in entries:
        factory = ENTRIES[name]
        xs, fits, preds = [], [], []
        try:  # compile / load the numba kernels outside the timings
            Xs, Xt, Xq = data(values[0])
            factory(*Xs.shape).fit(Xs, Xt).predict(Xq[:10])
        except (ImportError, LookupError, AttributeError, ValueError, TypeError):
            pass  # reported below
        for v in values:
            Xs, Xt, Xq = data(v)
            n, width = Xs.shape
            if n > MAX_N.get(name, n):
                print(f"| {name} | {v} | not run: N > {MAX_N[name]} (see MAX_N) | | | |")
                break
            try:
                t_fit, t_pred, m_fit, m_pred, est = measure(
                    functools.partial(factory, n, width), Xs, Xt, Xq, memory
                )
            except (ImportError, LookupError, AttributeError, ValueError, TypeError) as exc:
                print(f"| {name} | {v} | skipped: {type(exc).__name__}: {exc} | | | |", flush=True)
                break
            xs.append(v)
            fits.append(t_fit)
            preds.append(t_pred)
            print(
                f"| {name} | {v} | {n_components(est)} | {t_fit:.3f} | {t_pred:.3f} | "
                f"{fmt_mib(m_fit)} / {fmt_mib(m_pred)} |",
                flush=True,
            )
            if t_fit > budget:
                print(f"| {name} | > {v} | not run: the fit took over {budget:.0f} s | | | |")
                break
        summary.append((name, exponent(xs, fits), exponent(xs, preds)))
    print(f"\nGrowth exponents against {axis} (slope of log time on log {axis}):\n")
    print("| entry | fit | predict |\n|---|---|---|")
    for name, e_fit, e_pred in summary:
        print(f"| {name} | {e_fit} | {e_pred} |")


def sweep_lwpr(init_ds, n_train=10_000, n_test=10_000, epochs=5):
    print("\n### LWPR against the number of receptive fields (2-link arm)\n")
    print(
        "| init_D | RFs per output | updates/s | predictions/s | µs per update and output | "
        "µs per prediction and output |\n|---:|---:|---:|---:|---:|---:|"
    )
    rng = np.random.default_rng(0)
    X = np.c_[rng.uniform(0, np.pi / 2, n_train), rng.uniform(0, np.pi, n_train)]
    Xq = np.c_[rng.uniform(0, np.pi / 2, n_test), rng.uniform(0, np.pi, n_test)]

    def fk(q):
        t1, t2 = q[:, 0], q[:, 1]
        return np.c_[
            0.6 * np.cos(t1) + 0.2 * np.cos(t1 + t2), 0.6 * np.sin(t1) + 0.2 * np.sin(t1 + t2)
        ]

    Y = fk(X)
    LWPR(n_epochs=1).fit(X[:10], Y[:10]).predict(X[:2])  # compile outside the timing
    rfs, t_up, t_pr = [], [], []
    for init_d in init_ds:
        model = LWPR(init_D=init_d, init_alpha=10.0, w_gen=0.2, random_state=0)
        model.fit(X, Y, n_epochs=epochs)
        t0 = time.process_time()
        model.partial_fit(X, Y)
        up = n_train / (time.process_time() - t0)
        t0 = time.process_time()
        model.predict(Xq)
        pr = n_test / (time.process_time() - t0)
        k = float(np.mean(model.n_receptive_fields_))
        rfs.append(k)
        t_up.append(1 / up)
        t_pr.append(1 / pr)
        print(
            f"| {init_d:g} | {k:.0f} | {up / 1e3:.0f} k | {pr / 1e3:.0f} k | "
            f"{1e6 / up / 2:.2f} | {1e6 / pr / 2:.2f} |",
            flush=True,
        )
    print(
        f"\nGrowth exponents against the RFs: update time {exponent(rfs, t_up)}, "
        f"prediction time {exponent(rfs, t_pr)} (1 = every RF costs the same)."
    )


def lpa_fit_and_predict(repeats: int = 3, predict_repeats: int = 7) -> None:
    """Issue 13's LPA goals: fit of the 3-DoF set-up at N = 10 000, predict of 100 000 rows.

    The fit against the same fit with the previous steps swapped back in,
    alternating in this process (``repeats`` each, best reported): the E step
    of scikit-learn's loop with dense (n, K) log-responsibilities (the base
    class's ``_e_step``; the fused one is ``_mixture.e_step``), Algorithm 2's
    cluster errors by LAPACK ``lstsq`` and its 2-means by scikit-learn's
    ``KMeans``. Every variant must give the same K, labels and predictions.
    Predict against the arithmetic bound of ``bench_mapping.py`` (K x 2 (d_t
    d_s + q) flops a row at the GEMM rate): a 1500^3 GEMM and the predict are
    timed in turn (single thread, CPU time), and the median of the
    ``predict_repeats`` ratios is reported, so that a change of the machine's
    load moves both sides of one ratio alike.
    """
    from sklearn.cluster import KMeans
    from sklearn.mixture._base import BaseMixture

    from local_procrustes import LocalProcrustes
    from local_procrustes.local import _mixture, _split

    def sklearn_two_means(C, seed, rs=None):
        return KMeans(n_clusters=2, n_init=1, random_state=seed).fit_predict(C)

    def lstsq_cluster_error(Zs, Zt, kind):
        S, T = Zs - Zs.mean(axis=0), Zt - Zt.mean(axis=0)
        residual = T - S @ np.linalg.lstsq(S, T, rcond=None)[0]
        sum_sq = float(np.einsum("ij,ij->", residual, residual))
        n = Zs.shape[0]
        return math.sqrt(sum_sq) / n if kind == "paper" else math.sqrt(sum_sq / n)

    originals = (_split.two_means, _split.cluster_error)
    variants = {
        "this code": {},
        "dense E step (scikit-learn's _e_step)": {"e_step": True},
        "dense E step + lstsq cluster errors": {"e_step": True, "lstsq": True},
        "dense E step + lstsq + scikit-learn KMeans": {"e_step": True, "lstsq": True, "km": True},
    }

    fused_e_step = _mixture.VectorisedGaussianMixture._e_step

    def swap(e_step=False, lstsq=False, km=False):
        _mixture.VectorisedGaussianMixture._e_step = BaseMixture._e_step if e_step else fused_e_step
        _split.cluster_error = lstsq_cluster_error if lstsq else originals[1]
        _split.two_means = sklearn_two_means if km else originals[0]

    Xs, Xt = three_dof_pairs(10_000, np.random.default_rng(0))
    Q = three_dof_pairs(100_000, np.random.default_rng(1))[0]

    def fit():
        return LocalProcrustes(latent_dim=None, n_min=10, c_min=1e-3, random_state=0).fit(Xs, Xt)

    fit()  # compile / load the kernels
    times = {name: [] for name in variants}
    models = {}
    try:
        for _ in range(repeats):
            for name, flags in variants.items():
                swap(**flags)
                t0 = time.process_time()
                models[name] = fit()
                times[name].append(time.process_time() - t0)
    finally:
        swap()
    ref = models["this code"]
    ref_pred = ref.predict(Q)
    print(f"\n### LPA fit, 3-DoF set-up, N = 10 000 (best of {repeats}, same process)\n")
    print("| variant | fit (s) | ratio | K | n_iter | same labels | max rel. change of predict |")
    print("|---|---:|---:|---:|---:|---|---:|")
    best = min(times["this code"])
    for name, ts in times.items():
        m = models[name]
        change = np.max(np.abs(m.predict(Q) - ref_pred)) / np.max(np.abs(ref_pred))
        print(
            f"| {name} | {min(ts):.3f} | {min(ts) / best:.2f} | {m.n_clusters_} | {m.n_iter_} "
            f"| {np.array_equal(m.labels_, ref.labels_)} | {change:.1e} |"
        )
    rng = np.random.default_rng(0)
    big = rng.normal(size=(1500, 1500))
    K, d = ref.gmm_.means_.shape
    q = d * (d + 1) // 2 + d + 1
    flops = Q.shape[0] * K * 2 * (Xt.shape[1] * Xs.shape[1] + q)
    rates, t_preds, ratios = [], [], []
    for _ in range(predict_repeats):
        rate = 2 * 1500**3 / _timed(lambda: big @ big)
        t_pred = _timed(lambda: ref.predict(Q))
        rates.append(rate)
        t_preds.append(t_pred)
        ratios.append(t_pred * rate / flops)
    print(
        f"\n- predict of {Q.shape[0]} rows (K = {K}), {predict_repeats} interleaved repeats: "
        f"median {np.median(t_preds):.3f} s (min {min(t_preds):.3f}); GEMM median "
        f"{np.median(rates) / 1e9:.1f} GFLOP/s (range {min(rates) / 1e9:.1f}–"
        f"{max(rates) / 1e9:.1f}), bound {flops / np.median(rates):.3f} s; "
        f"ratio predict / bound: median {np.median(ratios):.2f} "
        f"(range {min(ratios):.2f}–{max(ratios):.2f})"
    )


def _timed(f) -> float:
    t0 = time.process_time()
    f()
    return time.process_time() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="N <= 10^4, fewer widths and RFs")
    parser.add_argument("--sweeps", nargs="*", default=["n", "width", "lwpr"])
    parser.add_argument("--entries", nargs="*", default=list(ENTRIES), choices=list(ENTRIES))
    parser.add_argument("--no-memory", action="store_true", help="skip the tracemalloc calls")
    parser.add_argument(
        "--budget", type=float, default=120.0, help="stop an entry's sweep after a fit this long"
    )
    args = parser.parse_args()
    memory = not args.no_memory
    print(f"load average before: {os.getloadavg()[0]:.1f} (2 cores)")
    n_query = 10_000
    if "n" in args.sweeps:
        ns = [100, 300, 1000, 3000, 10_000] + ([] if args.quick else [30_000, 100_000])

        def data_n(n):
            rng = np.random.default_rng(n)
            Xs, Xt = three_dof_pairs(n, rng)
            return Xs, Xt, three_dof_pairs(n_query, np.random.default_rng(1))[0]

        sweep_mappings(
            "Mappings against N (3-DoF set-up, width 6)", "N", ns, data_n, args.entries,
            memory, args.budget, n_query,
        )  # fmt: skip
    if "width" in args.sweeps:
        widths = [4, 8, 12, 16, 20] if args.quick else [4, 6, 8, 10, 12, 14, 16, 18, 20]

        def data_w(width):
            rng = np.random.default_rng(width)
            Xs, Xt = planar_pairs(2000, width, rng)
            return Xs, Xt, planar_pairs(n_query, width, np.random.default_rng(1))[0]

        sweep_mappings(
            "Mappings against the row width (planar J-link arms, N = 2000)", "width", widths,
            data_w, args.entries, memory, args.budget, n_query,
        )  # fmt: skip
    if "lpafit" in args.sweeps:
        lpa_fit_and_predict()
    if "lwpr" in args.sweeps:
        sweep_lwpr([25, 100, 400] if args.quick else [25, 50, 100, 200, 400, 800, 1600])
    print(f"\nload average after: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
