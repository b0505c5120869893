"""The numba kernels of LPA: sums over mixture components that skip negligible terms.

Terms of a mixture whose responsibility is below ``exp(-LOG_CUT)`` times the
row's largest are skipped in sums over components (eqs. 6, 9, 10): their
total share is < K · 1e-26, far below float64 rounding, and skipping them
makes a point cost a few components instead of K. NumPy cannot express such
a per-row ragged sum without an (n, K, d) scratch, hence the compiled loops.
"""

from __future__ import annotations

import numba
import numpy as np

LOG_CUT = 60.0


@numba.njit(cache=True, nogil=True)
def log_normaliser(log_p):  # pragma: no cover - compiled
    """``log Σ_k exp(log_p[i, k])`` of every row (the log-likelihood of eq. 6).

    Terms below ``exp(-LOG_CUT)`` times a row's largest are skipped (their
    share is below float64 rounding), so a row costs a few exponentials.
    """
    n, K = log_p.shape
    out = np.empty(n)
    for i in range(n):
        top = -np.inf
        for k in range(K):
            if log_p[i, k] > top:
                top = log_p[i, k]
        total = 0.0
        for k in range(K):
            a = log_p[i, k] - top
            if a >= -LOG_CUT:
                total += np.exp(a)
        out[i] = np.log(total) + top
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
