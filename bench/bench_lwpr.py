"""Accuracy and throughput of local_procrustes.models.LWPR against the original C library.

Runs the tasks of ``../shared/reference/lwpr.md`` on data generated here (the
'cross' function, the 2-link and the 3-DoF arm), prints a Markdown table with
the reference figures and the ratios, and measures the compiled (numba)
update against a small NumPy variant vectorised across receptive fields.

Throughput is measured as CPU time of this process (``time.process_time``),
single thread, best of the seeds run; the machine is shared, so the load
average is printed too.

With ``--c-lib DIR`` (a clone of the original C library,
https://github.com/ipab-slmc/lwpr, v1.2.6) the script also compiles that
library with a small batch driver (``cc -O2``; one ctypes call trains on a
whole epoch order or predicts a whole test set, so Python's call overhead
stays out of its timing) and runs it on the same data, with the same sample
orders and parameters, in the same process, giving throughput ratios that
the machine's load affects alike.

    .venv/bin/python bench/bench_lwpr.py           # full (a few minutes)
    .venv/bin/python bench/bench_lwpr.py --quick   # fewer seeds and tasks
    git clone https://github.com/ipab-slmc/lwpr /tmp/lwpr_c
    .venv/bin/python bench/bench_lwpr.py --c-lib /tmp/lwpr_c
"""

from __future__ import annotations

import argparse
import ctypes
import math
import os
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from local_procrustes.models import LWPR, _lwpr_core

# ----------------------------------------------------------------- the tasks


def cross(X: np.ndarray) -> np.ndarray:
    x1, x2 = X[:, 0], X[:, 1]
    return np.maximum.reduce(
        [np.exp(-10 * x1**2), np.exp(-50 * x2**2), 1.25 * np.exp(-5 * (x1**2 + x2**2))]
    )


def two_link_fk(q: np.ndarray) -> np.ndarray:
    t1, t2 = q[:, 0], q[:, 1]
    return np.c_[0.6 * np.cos(t1) + 0.2 * np.cos(t1 + t2), 0.6 * np.sin(t1) + 0.2 * np.sin(t1 + t2)]


def three_dof_fk(q: np.ndarray) -> np.ndarray:
    yaw, p1, p2 = q.T
    r = 0.6 * np.cos(p1) + 0.2 * np.cos(p1 + p2)
    z = 0.6 * np.sin(p1) + 0.2 * np.sin(p1 + p2)
    return np.c_[r * np.cos(yaw), r * np.sin(yaw), z]


def cross_data(seed: int):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, (500, 2))
    y = cross(X) + 0.1 * rng.standard_normal(500)
    g = np.linspace(-1, 1, 41)
    grid = np.array(np.meshgrid(g, g)).reshape(2, -1).T
    return X, y, grid, cross(grid)


def arm2_data(seed: int, n_train: int = 10_000, n_test: int = 10_000):
    rng = np.random.default_rng(seed)

    def joints(n):
        return np.c_[rng.uniform(0, np.pi / 2, n), rng.uniform(0, np.pi, n)]

    X, Xt = joints(n_train), joints(n_test)
    return X, two_link_fk(X), Xt, two_link_fk(Xt)


def arm3_data(seed: int, n_train: int = 10_000, n_test: int = 100_000):
    rng = np.random.default_rng(seed)

    def joints(n):
        return np.c_[rng.uniform(-np.pi / 2, np.pi / 2, n), rng.uniform(0, np.pi / 2, (n, 2))]

    X, Xt = joints(n_train), joints(n_test)
    return X, three_dof_fk(X), Xt, three_dof_fk(Xt)


CROSS_BEST = {"init_D": 25.0, "init_alpha": 250.0, "w_gen": 0.2, "diag_only": False, "meta": True}
D = {25: {"init_D": 25.0}, 50: {"init_D": 50.0}, 100: {"init_D": 100.0}, 400: {"init_D": 400.0}}
PAPER = {"init_alpha": 10.0, "w_gen": 0.2}

# name, data, params, kwargs of data, reference (accuracy, extra, RFs, updates/s, predictions/s)
TASKS = [
    ("cross, meta", "cross", CROSS_BEST, {}, (0.035, None, 40, 0.45e6, 0.95e6), False),
    (
        "cross, init_D=50",
        "cross",
        {**D[50], **PAPER, "init_alpha": 250.0},
        {},
        (0.037, None, 49, None, None),
        False,
    ),
    ("cross, defaults", "cross", {}, {}, (0.093, None, 22, None, None), False),
    ("2-link, defaults", "arm2", {}, {}, (7.2, None, 23, 389e3, 751e3), False),
    ("2-link, init_D=25", "arm2", {**D[25], **PAPER}, {}, (6.2, None, 30, None, None), False),
    ("2-link, init_D=100", "arm2", {**D[100], **PAPER}, {}, (1.35, None, 110, None, None), False),
    ("2-link, init_D=400", "arm2", {**D[400], **PAPER}, {}, (0.36, None, 398, 42e3, 48e3), True),
    (
        "2-link, 1000 pts, init_D=100",
        "arm2",
        {**D[100], **PAPER},
        {"n_train": 1000},
        (2.0, None, None, None, None),
        False,
    ),
    (
        "2-link, 500 pts, init_D=100",
        "arm2",
        {**D[100], **PAPER},
        {"n_train": 500},
        (2.8, None, None, None, None),
        False,
    ),
    ("3-DoF, defaults", "arm3", {}, {}, (10.0, 73.0, 91, 79e3, 145e3), False),
    ("3-DoF, init_D=50", "arm3", {**D[50], **PAPER}, {}, (4.1, 97.4, 335, None, None), True),
    ("3-DoF, init_D=100", "arm3", {**D[100], **PAPER}, {}, (2.21, 99.82, 797, 14e3, 16e3), True),
]


# ------------------------------------------------- the original C library

_C_DRIVER = r"""
#include <stdlib.h>
#include <lwpr.h>

void *drv_new(int n_in, int n_out, double init_d, double init_alpha, double w_gen,
              int diag_only, int meta) {
    LWPR_Model *m = (LWPR_Model *)malloc(sizeof(LWPR_Model));
    if (m == NULL || !lwpr_init_model(m, n_in, n_out, "bench")) return NULL;
    lwpr_set_init_D_spherical(m, init_d);
    lwpr_set_init_alpha(m, init_alpha);
    m->w_gen = w_gen;
    m->diag_only = diag_only;
    m->meta = meta;
    return m;
}

int drv_train(void *p, const double *X, const double *Y, const long *order, long n) {
    LWPR_Model *m = (LWPR_Model *)p;
    double yp[64];
    for (long t = 0; t < n; t++) {
        long i = order[t];
        if (!lwpr_update(m, X + i * m->nIn, Y + i * m->nOut, yp, NULL)) return 0;
    }
    return 1;
}

void drv_predict(void *p, const double *X, long n, double cutoff, double *Y) {
    LWPR_Model *m = (LWPR_Model *)p;
    for (long i = 0; i < n; i++)
        lwpr_predict(m, X + i * m->nIn, cutoff, Y + i * m->nOut, NULL, NULL);
}

void drv_n_rfs(void *p, int *out) {
    LWPR_Model *m = (LWPR_Model *)p;
    for (int o = 0; o < m->nOut; o++) out[o] = m->sub[o].numRFS;
}

void drv_free(void *p) { lwpr_free_model((LWPR_Model *)p); free(p); }
"""

_C_CONFIG = "#define HAVE_LIBEXPAT 0\n#define NUM_THREADS 1\n#define LIBRARY_API\n"


def build_c_library(src: Path, out_dir: Path) -> ctypes.CDLL:
    """Compile the C library at `src` with the batch driver; load it with ctypes."""
    (out_dir / "lwpr_config.h").write_text(_C_CONFIG)
    (out_dir / "driver.c").write_text(_C_DRIVER)
    names = ["lwpr", "lwpr_aux", "lwpr_math", "lwpr_mem", "lwpr_binio", "lwpr_xml"]
    lib_path = out_dir / "liblwpr_bench.so"
    cmd = [
        "cc", "-O2", "-fPIC", "-shared", "-DHAVE_CONFIG_H", f"-I{out_dir}", f"-I{src / 'include'}",
        str(out_dir / "driver.c"), *(str(src / "src" / f"{n}.c") for n in names),
        "-lm", "-lpthread", "-o", str(lib_path),
    ]  # fmt: skip
    subprocess.run(cmd, check=True, capture_output=True)
    lib = ctypes.CDLL(str(lib_path))
    ptr = ctypes.c_void_p
    f64 = np.ctypeslib.ndpointer(np.float64, flags="C")
    i64 = np.ctypeslib.ndpointer(np.int64, flags="C")
    lib.drv_new.restype = ptr
    lib.drv_new.argtypes = [ctypes.c_int, ctypes.c_int] + [ctypes.c_double] * 3 + [ctypes.c_int] * 2
    lib.drv_train.argtypes = [ptr, f64, f64, i64, ctypes.c_long]
    lib.drv_predict.argtypes = [ptr, f64, ctypes.c_long, ctypes.c_double, f64]
    lib.drv_n_rfs.argtypes = [ptr, np.ctypeslib.ndpointer(np.int32, flags="C")]
    lib.drv_free.argtypes = [ptr]
    return lib


def run_c(lib, params, X, Y, Xt, seed, n_epochs=20):
    """Train the C library like ``LWPR(random_state=seed, **params).fit``: same orders.

    Returns (test predictions, RFs per output, updates/s, predictions/s).
    """
    Y = Y.reshape(len(Y), -1)
    model = lib.drv_new(
        X.shape[1], Y.shape[1], float(params.get("init_D", 25.0)),
        float(params.get("init_alpha", 50.0)), float(params.get("w_gen", 0.1)),
        int(params.get("diag_only", True)), int(params.get("meta", False)),
    )  # fmt: skip
    if not model:
        raise RuntimeError("lwpr_init_model failed")
    rng = np.random.RandomState(seed)  # as check_random_state(seed) in LWPR.fit
    order = np.concatenate([rng.permutation(X.shape[0]) for _ in range(n_epochs)])
    Xc, Yc = np.ascontiguousarray(X, dtype=float), np.ascontiguousarray(Y, dtype=float)
    t0 = time.process_time()
    if not lib.drv_train(model, Xc, Yc, order.astype(np.int64), order.size):
        raise RuntimeError("lwpr_update failed")
    ups = order.size / (time.process_time() - t0)
    P = np.zeros((Xt.shape[0], Y.shape[1]))
    reps = max(1, 10_000 // Xt.shape[0])
    t0 = time.process_time()
    for _ in range(reps):
        lib.drv_predict(model, np.ascontiguousarray(Xt, dtype=float), Xt.shape[0], 1e-3, P)
    pps = reps * Xt.shape[0] / (time.process_time() - t0)
    rfs = np.zeros(Y.shape[1], dtype=np.int32)
    lib.drv_n_rfs(model, rfs)
    lib.drv_free(model)
    return P, rfs, ups, pps


def _accuracy(kind, P, Yt):
    P = P.reshape(Yt.shape)
    if kind == "cross":
        return float(np.mean((P - Yt) ** 2) / np.var(Yt)), None
    err = np.linalg.norm(P - Yt, axis=1)
    return 1e3 * math.sqrt(np.mean(err**2)), 100 * float(np.mean(err < 0.01))


def run_task(kind, params, data_kw, seeds, quick, clib=None):
    """Ours (and the C library's, if given) on `seeds`.

    Returns means of accuracy, share under 1 cm, RFs and the best
    updates/s and predictions/s, for ours and (or None) for the C library.
    """
    ours, theirs = [], []
    for seed in seeds:
        if kind == "cross":
            X, Y, Xt, Yt = cross_data(seed)
        elif kind == "arm2":
            X, Y, Xt, Yt = arm2_data(seed, **data_kw)
        else:
            X, Y, Xt, Yt = arm3_data(seed, n_test=20_000 if quick else 100_000, **data_kw)
        model = LWPR(random_state=seed, **params)
        t0 = time.process_time()
        model.fit(X, Y)
        ups = X.shape[0] * model.n_epochs / (time.process_time() - t0)
        reps = max(1, 10_000 // Xt.shape[0])
        t0 = time.process_time()
        for _ in range(reps):
            P = model.predict(Xt)
        pps = reps * Xt.shape[0] / (time.process_time() - t0)
        acc, extra = _accuracy(kind, P, Yt)
        ours.append((acc, extra, float(np.mean(model.n_receptive_fields_)), ups, pps))
        if clib is not None:
            Pc, rfs, ups_c, pps_c = run_c(clib, params, X, Y, Xt, seed)
            acc, extra = _accuracy(kind, Pc, Yt)
            theirs.append((acc, extra, float(np.mean(rfs)), ups_c, pps_c))

    def summary(rows):
        if not rows:
            return None
        acc, extra, rfs, ups, pps = zip(*rows, strict=True)
        return (
            float(np.mean(acc)),
            None if extra[0] is None else float(np.mean(extra)),
            float(np.mean(rfs)),
            max(ups),
            max(pps),
        )

    return summary(ours), summary(theirs)


def fmt_rate(v):
    return "–" if v is None else (f"{v / 1e6:.2f} M" if v >= 1e6 else f"{v / 1e3:.0f} k")


def fmt_ratio(ours, ref):
    return "–" if ref is None else f"{ours / ref:.2f}"


# ------------------------------------------------ NumPy variant for comparison


def numpy_update_pass(Xn, Yn, w_gen=0.1, init_d=25.0, init_lambda=0.999, tau=0.9999,
                      final=0.99999, init_s2=1e-10):  # fmt: skip
    """One in-order pass of LWPR (diag D, update_D=False, n_in = 2) vectorised across RFs.

    Per sample and output, the kernel activations of all RFs and the means,
    PLS and regression updates of the active ones are NumPy array operations;
    it is the same algorithm as the compiled update with ``update_D=False``
    for two inputs (two PLS directions from the start, no direction added).
    """
    n = Xn.shape[1]
    assert n == 2
    out = []
    for o in range(Yn.shape[1]):
        cap = 256
        C = np.zeros((cap, n))
        Md = np.full((cap, n), math.sqrt(init_d))
        MX = np.zeros((cap, n))
        B0 = np.zeros(cap)
        SW = np.zeros((cap, n))
        LAM = np.zeros((cap, n))
        ND = np.zeros((cap, n))
        SS = np.zeros((cap, n))
        SY = np.zeros((cap, n))
        BETA = np.zeros((cap, n))
        U = np.zeros((cap, n, n))
        P = np.zeros((cap, n, n))
        SXY = np.zeros((cap, n, n))
        SXX = np.zeros((cap, n, n))
        k = 0
        for i in range(Xn.shape[0]):
            x, y = Xn[i], Yn[i, o]
            q = np.sum(((x - C[:k]) * Md[:k]) ** 2, axis=1)
            w_all = np.exp(-0.5 * q)
            act = np.flatnonzero(w_all > 1e-3)
            if act.size:
                w = w_all[act]
                swl = SW[act, 0] * LAM[act, 0]
                den = swl + w
                B0[act] = (swl * B0[act] + w * y) / den
                MX[act] = (swl[:, None] * MX[act] + w[:, None] * x) / den[:, None]
                z = x - MX[act]
                res = y - B0[act]
                lam = LAM[act]
                for r in range(n):
                    lam_r = lam[:, r]
                    sxy = (1 - (1 - lam_r) * 0.1)[:, None] * SXY[act, r] + (w * res)[:, None] * z
                    SXY[act, r] = sxy
                    nrm = np.sqrt(np.sum(sxy**2, axis=1))
                    u = np.where(
                        nrm[:, None] > 0, sxy / np.maximum(nrm, 1e-300)[:, None], U[act, r]
                    )
                    U[act, r] = u
                    s = np.sum(u * z, axis=1)
                    ss = lam_r * SS[act, r] + w * s * s
                    sy = lam_r * SY[act, r] + w * s * res
                    SS[act, r], SY[act, r] = ss, sy
                    beta = sy / ss
                    BETA[act, r] = beta
                    sxx = lam_r[:, None] * SXX[act, r] + (w * s)[:, None] * z
                    SXX[act, r] = sxx
                    p = sxx / ss[:, None]
                    P[act, r] = p
                    z = z - s[:, None] * p
                    res = res - s * beta
                SW[act] = lam * SW[act] + w[:, None]
                ND[act] = lam * ND[act] + 1.0
                LAM[act] = tau * lam + final * (1 - tau)
            if k == 0 or w_all.max() <= w_gen:
                if k == cap:
                    raise RuntimeError("NumPy variant: raise cap")
                C[k], MX[k], B0[k] = x, x, y
                SW[k], ND[k], LAM[k], SS[k] = 1e-10, 1e-10, init_lambda, init_s2
                U[k], P[k] = np.eye(n), np.eye(n)
                k += 1
        out.append(k)
    return out


def compare_numpy(quick: bool):
    X, Y, _, _ = arm2_data(0, n_train=2000 if quick else 10_000)
    model = LWPR(update_D=False, shuffle=False)
    model.partial_fit(X[:5], Y[:5])  # compile outside the timing
    t0 = time.process_time()
    model = LWPR(update_D=False).partial_fit(X, Y)
    t_numba = time.process_time() - t0
    t0 = time.process_time()
    counts = numpy_update_pass(X, Y)
    t_numpy = time.process_time() - t0
    assert counts == model.n_receptive_fields_.tolist(), (counts, model.n_receptive_fields_)
    return X.shape[0] / t_numba, X.shape[0] / t_numpy, counts


# ---------------------------------------------------------------------- main


def compile_kernels() -> None:
    """Compile (or load from numba's cache) every kernel the tasks use, outside the timings.

    Small calls use the generic kernels, large ones those specialised on the
    input width (``_lwpr_core.dims_of``); both are compiled here for 1-3 inputs.
    """
    rng = np.random.default_rng(0)
    saved = _lwpr_core.MIN_WORK_SPECIALISED
    try:
        for threshold in (saved, 0):
            _lwpr_core.MIN_WORK_SPECIALISED = threshold
            for n in (1, 2, 3):
                X = rng.uniform(size=(20, n))
                LWPR(n_epochs=1).fit(X, X[:, :1]).predict(X, return_conf=True)
    finally:
        _lwpr_core.MIN_WORK_SPECIALISED = saved


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer seeds and tasks")
    parser.add_argument(
        "--c-lib", type=Path, default=None,
        help="clone of https://github.com/ipab-slmc/lwpr: also run the C library, same process",
    )  # fmt: skip
    parser.add_argument(
        "--tasks", nargs="*", default=None, help="run only tasks whose name contains one of these"
    )
    args = parser.parse_args()
    seeds = [0] if args.quick else [0, 1, 2]
    compile_kernels()
    clib = None
    if args.c_lib is not None:
        build_dir = Path(tempfile.mkdtemp(prefix="lwpr_c_"))
        clib = build_c_library(args.c_lib, build_dir)
    print(f"load average before: {os.getloadavg()[0]:.1f} (2 cores)\n")
    print(
        "| task (20 epochs) | ours: accuracy | C lib | ours: RFs/output | C lib | "
        "ours: updates/s | C lib | ratio | ours: predictions/s | C lib | ratio |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    same_process = []
    for name, kind, params, data_kw, ref, slow in TASKS:
        if args.quick and slow:
            continue
        if args.tasks and not any(t in name for t in args.tasks):
            continue
        # The cross task is cheap and its nMSE varies by ±20 % between seeds:
        # average over more of them.
        task_seeds = {"arm3": seeds[:1], "cross": list(range(10 if not args.quick else 3))}.get(
            kind, seeds
        )
        ours, theirs = run_task(kind, params, data_kw, task_seeds, args.quick, clib)
        acc, extra, rfs, ups, pps = ours
        acc_s = f"{acc:.3f}" if kind == "cross" else f"{acc:.2f} mm"
        ref_s = f"{ref[0]:.3f}" if kind == "cross" else f"{ref[0]} mm"
        if extra is not None:
            acc_s += f", {extra:.2f} % < 1 cm"
            ref_s += f", {ref[1]} %" if ref[1] is not None else ""
        print(
            f"| {name} | {acc_s} | {ref_s} | {rfs:.0f} | {ref[2] or '–'} | {fmt_rate(ups)} | "
            f"{fmt_rate(ref[3])} | {fmt_ratio(ups, ref[3])} | {fmt_rate(pps)} | "
            f"{fmt_rate(ref[4])} | {fmt_ratio(pps, ref[4])} |",
            flush=True,
        )
        if theirs is not None:
            same_process.append((name, kind, ours, theirs))
    if same_process:
        print(
            "\nSame process, same data and sample orders, C library built here (cc -O2):\n\n"
            "| task | C here: accuracy | C here: RFs/output | C here: updates/s | ours / C | "
            "C here: predictions/s | ours / C |\n|---|---|---|---|---|---|---|"
        )
        for name, kind, ours, theirs in same_process:
            acc, extra, rfs, ups, pps = theirs
            acc_s = f"{acc:.3f}" if kind == "cross" else f"{acc:.2f} mm"
            if extra is not None:
                acc_s += f", {extra:.2f} % < 1 cm"
            print(
                f"| {name} | {acc_s} | {rfs:.0f} | {fmt_rate(ups)} | {ours[3] / ups:.2f} | "
                f"{fmt_rate(pps)} | {ours[4] / pps:.2f} |",
                flush=True,
            )
    numba_rate, numpy_rate, counts = compare_numpy(args.quick)
    print(
        f"\nupdate_D=False, 2-link defaults, one in-order pass (RFs {counts}): "
        f"numba {fmt_rate(numba_rate)} updates/s, NumPy vectorised across RFs "
        f"{fmt_rate(numpy_rate)} updates/s, ratio {numba_rate / numpy_rate:.1f}"
    )
    print(f"load average after: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
