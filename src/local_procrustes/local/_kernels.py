"""The numba kernels of LPA: sums over mixture components that skip negligible terms,
and the 2-means of Algorithm 2.

Terms of a mixture whose responsibility is below ``exp(-LOG_CUT)`` times the
row's largest are skipped in sums over components (eqs. 6, 9, 10): their
total share is < K · 1e-26, far below float64 rounding, and skipping them
makes a point cost a few components instead of K. NumPy cannot express such
a per-row ragged sum without an (n, K, d) scratch, hence the compiled loops.
:func:`lloyd_two_means` is scikit-learn's Lloyd iteration for two clusters
without its fixed cost per call (Algorithm 2 runs hundreds of them).
"""

from __future__ import annotations

import numba
import numpy as np

LOG_CUT = 60.0


@numba.njit(cache=True, nogil=True, inline="always")
def _row_log_normaliser(log_p, i):  # pragma: no cover - compiled
    """``log Σ_k exp(log_p[i, k])`` of row `i`, skipping terms below ``exp(-LOG_CUT)``."""
    K = log_p.shape[1]
    top = -np.inf
    for k in range(K):
        if log_p[i, k] > top:
            top = log_p[i, k]
    total = 0.0
    for k in range(K):
        a = log_p[i, k] - top
        if a >= -LOG_CUT:
            total += np.exp(a)
    return np.log(total) + top


@numba.njit(cache=True, nogil=True)
def log_normaliser(log_p):  # pragma: no cover - compiled
    """``log Σ_k exp(log_p[i, k])`` of every row (the log-likelihood of eq. 6).

    Terms below ``exp(-LOG_CUT)`` times a row's largest are skipped (their
    share is below float64 rounding), so a row costs a few exponentials.
    """
    n = log_p.shape[0]
    out = np.empty(n)
    for i in range(n):
        out[i] = _row_log_normaliser(log_p, i)
    return out


@numba.njit(cache=True, nogil=True)
def sparse_exp(log_resp):  # pragma: no cover - compiled
    """CSR arrays ``(data, indices, indptr)`` of ``exp(log_resp)`` without the entries
    below ``exp(-LOG_CUT)`` (a row keeps a few of its K responsibilities)."""
    n, K = log_resp.shape
    indptr = np.zeros(n + 1, dtype=np.int64)
    for i in range(n):
        count = 0
        for k in range(K):
            if log_resp[i, k] >= -LOG_CUT:
                count += 1
        indptr[i + 1] = indptr[i] + count
    data = np.empty(indptr[n])
    indices = np.empty(indptr[n], dtype=np.int64)
    for i in range(n):
        j = indptr[i]
        for k in range(K):
            if log_resp[i, k] >= -LOG_CUT:
                data[j] = np.exp(log_resp[i, k])
                indices[j] = k
                j += 1
    return data, indices, indptr


@numba.njit(cache=True, nogil=True)
def mix_local_maps(X, log_p, coef, intercept, out):  # pragma: no cover - compiled
    """``out[i] = Σ_k γ_ik (coef[k] @ X[i] + intercept[k])`` with γ from `log_p` (eqs. 9–10)."""
    n, n_s = X.shape
    K, n_t, _ = coef.shape
    for i in range(n):
        top = -np.inf
        for k in range(K):
            if log_p[i, k] > top:
                top = log_p[i, k]
        total = 0.0
        for j in range(n_t):
            out[i, j] = 0.0
        for k in range(K):
            a = log_p[i, k] - top
            if not a >= -LOG_CUT:
                continue
            w = np.exp(a)
            total += w
            for j in range(n_t):
                acc = intercept[k, j]
                for s in range(n_s):
                    acc += coef[k, j, s] * X[i, s]
                out[i, j] += w * acc
        for j in range(n_t):
            out[i, j] /= total


@numba.njit(cache=True, nogil=True)
def normalise_log_rows(log_p):  # pragma: no cover - compiled
    """Subtract from every row of `log_p` its :func:`log_normaliser`, in place; return those.

    The same numbers as ``norm = log_normaliser(log_p); log_p -= norm[:, None]``
    in one pass over the rows (each row is still in cache when it is shifted),
    which is what the E step of the mixture needs (log-responsibilities).
    """
    n, K = log_p.shape
    out = np.empty(n)
    for i in range(n):
        norm = _row_log_normaliser(log_p, i)
        out[i] = norm
        for k in range(K):
            log_p[i, k] -= norm
    return out


@numba.njit(cache=True, nogil=True)
def lloyd_two_means(X, centers, tol, max_iter, labels):  # pragma: no cover - compiled
    """Lloyd's iterations of 2-means from `centers`, exactly as scikit-learn's ``KMeans`` runs them.

    The same distances (``|c|² − 2 x·c``, ties to the first centre), centre
    updates (sums times the reciprocal count), convergence tests (labels
    unchanged, or the summed squared centre shift at most `tol`) and final
    E step when not strictly converged, so that from the same initial
    `centers` the labels are scikit-learn's. `X` must be centred as
    ``KMeans.fit`` centres it. Writes `labels` and the final `centers`;
    returns the number of iterations, or -1 if a cluster became empty
    (scikit-learn then relocates a centre; the caller defers to it).
    """
    n, d = X.shape
    new = np.zeros((2, d))
    old_labels = np.full(n, -1, dtype=np.int64)
    norms = np.zeros(2)
    strict = False
    n_iter = 0
    for _ in range(max_iter):
        n_iter += 1
        _two_means_e_step(X, centers, norms, labels)
        new[:] = 0.0
        count0 = 0.0
        count1 = 0.0
        for i in range(n):
            if labels[i] == 0:
                count0 += 1.0
            else:
                count1 += 1.0
            for k in range(d):
                new[labels[i], k] += X[i, k]
        if count0 == 0.0 or count1 == 0.0:
            return -1
        inv0 = 1.0 / count0
        inv1 = 1.0 / count1
        for k in range(d):
            new[0, k] *= inv0
            new[1, k] *= inv1
        shift = 0.0
        for j in range(2):
            # scikit-learn's _euclidean_dense_dense: blocks of four, then the rest.
            acc = 0.0
            k = 0
            while k + 4 <= d:
                t0 = new[j, k] - centers[j, k]
                t1 = new[j, k + 1] - centers[j, k + 1]
                t2 = new[j, k + 2] - centers[j, k + 2]
                t3 = new[j, k + 3] - centers[j, k + 3]
                acc += t0 * t0 + t1 * t1 + t2 * t2 + t3 * t3
                k += 4
            while k < d:
                t0 = new[j, k] - centers[j, k]
                acc += t0 * t0
                k += 1
            s = np.sqrt(acc)
            shift += s * s
        for j in range(2):
            for k in range(d):
                centers[j, k] = new[j, k]
        same = True
        for i in range(n):
            if labels[i] != old_labels[i]:
                same = False
                break
        if same:
            strict = True
            break
        if shift <= tol:
            break
        for i in range(n):
            old_labels[i] = labels[i]
    if not strict:
        _two_means_e_step(X, centers, norms, labels)
    return n_iter


@numba.njit(cache=True, nogil=True)
def _two_means_e_step(X, centers, norms, labels):  # pragma: no cover - compiled
    n, d = X.shape
    for j in range(2):
        acc = 0.0
        for k in range(d):
            acc += centers[j, k] * centers[j, k]
        norms[j] = acc
    for i in range(n):
        dot0 = 0.0
        dot1 = 0.0
        for k in range(d):
            dot0 += X[i, k] * centers[0, k]
            dot1 += X[i, k] * centers[1, k]
        labels[i] = 1 if norms[1] + -2.0 * dot1 < norms[0] + -2.0 * dot0 else 0
