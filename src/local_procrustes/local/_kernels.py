"""The numba kernels of LPA: sums over mixture components that skip negligible terms,
the fused E step of the mixture, and the 2-means and cluster errors of Algorithm 2.

Terms of a mixture whose responsibility is below ``exp(-LOG_CUT)`` times the
row's largest are skipped in sums over components (eqs. 6, 9, 10): their
total share is < K · 1e-26, far below float64 rounding, and skipping them
makes a point cost a few components instead of K. NumPy cannot express such
a per-row ragged sum without an (n, K, d) scratch, hence the compiled loops.
:func:`responsibility_moments` turns a block of log-densities into the M
step's sums in one read of each row. :func:`lloyd_two_means` is
scikit-learn's Lloyd iteration for two clusters without its fixed cost per
call, and :func:`lstsq_residual_sum_sq` the least-squares residual of a
cluster (Algorithm 2 runs hundreds, thousands of them).
"""

from __future__ import annotations

import numba
import numpy as np

LOG_CUT = 60.0


@numba.njit(cache=True, nogil=True, inline="always")
def _pair_max(a, b):  # pragma: no cover - compiled
    return a if a > b else b


@numba.njit(cache=True, nogil=True, inline="always")
def _row_candidates(log_p, i, chunk_max, cand):  # pragma: no cover - compiled
    """Row `i`'s maximum ``top`` and, into `cand`, the ``k`` with ``log_p[i, k] − top >= -LOG_CUT``.

    The numbers of a running maximum ``if x > top: top = x`` over the row
    (NaNs ignored) and of a scan of the row for those terms, in increasing
    ``k``. The row is read in chunks of eight: a tree of compares gives each
    chunk's maximum without one long chain of dependent compares (a maximum
    does not depend on the order it is taken in), and a chunk whose maximum
    fails the test (a rounded difference is monotone in its first operand,
    so then all its entries fail) is not read again. The tree is exact for
    NaN-free chunks; a row with a NaN takes the plain loops. Returns
    ``(top, number of candidates)``.
    """
    K = log_p.shape[1]
    n_chunks = K // 8
    top = -np.inf
    nan = False
    for c in range(n_chunks):
        b = 8 * c
        x0, x1, x2, x3 = log_p[i, b], log_p[i, b + 1], log_p[i, b + 2], log_p[i, b + 3]
        x4, x5, x6, x7 = log_p[i, b + 4], log_p[i, b + 5], log_p[i, b + 6], log_p[i, b + 7]
        nan |= (x0 != x0) | (x1 != x1) | (x2 != x2) | (x3 != x3)
        nan |= (x4 != x4) | (x5 != x5) | (x6 != x6) | (x7 != x7)
        m = _pair_max(
            _pair_max(_pair_max(x0, x1), _pair_max(x2, x3)),
            _pair_max(_pair_max(x4, x5), _pair_max(x6, x7)),
        )
        chunk_max[c] = m
        if m > top:
            top = m
    n_cand = 0
    if nan:
        top = -np.inf
        for k in range(K):
            if log_p[i, k] > top:
                top = log_p[i, k]
        for k in range(K):
            if log_p[i, k] - top >= -LOG_CUT:
                cand[n_cand] = k
                n_cand += 1
        return top, n_cand
    for k in range(8 * n_chunks, K):
        if log_p[i, k] > top:
            top = log_p[i, k]
    for c in range(n_chunks):
        if chunk_max[c] - top >= -LOG_CUT:
            for k in range(8 * c, 8 * c + 8):
                if log_p[i, k] - top >= -LOG_CUT:
                    cand[n_cand] = k
                    n_cand += 1
    for k in range(8 * n_chunks, K):
        if log_p[i, k] - top >= -LOG_CUT:
            cand[n_cand] = k
            n_cand += 1
    return top, n_cand


@numba.njit(cache=True, nogil=True, inline="always")
def _row_log_normaliser(log_p, i, chunk_max, cand):  # pragma: no cover - compiled
    """``log Σ_k exp(log_p[i, k])`` of row `i`, skipping terms below ``exp(-LOG_CUT)``.

    `chunk_max` (``K // 8``) and `cand` (``K``) are scratch for
    :func:`_row_candidates`; the kept terms are added in increasing ``k``.
    """
    top, n_cand = _row_candidates(log_p, i, chunk_max, cand)
    total = 0.0
    for c in range(n_cand):
        total += np.exp(log_p[i, cand[c]] - top)
    return np.log(total) + top


@numba.njit(cache=True, nogil=True)
def log_normaliser(log_p):  # pragma: no cover - compiled
    """``log Σ_k exp(log_p[i, k])`` of every row (the log-likelihood of eq. 6).

    Terms below ``exp(-LOG_CUT)`` times a row's largest are skipped (their
    share is below float64 rounding), so a row costs a few exponentials.
    """
    n, K = log_p.shape
    chunk_max = np.empty(K // 8)
    cand = np.empty(K, dtype=np.int64)
    out = np.empty(n)
    for i in range(n):
        out[i] = _row_log_normaliser(log_p, i, chunk_max, cand)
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
    chunk_max = np.empty(K // 8)
    cand = np.empty(K, dtype=np.int64)
    for i in range(n):
        top, n_cand = _row_candidates(log_p, i, chunk_max, cand)
        total = 0.0
        for j in range(n_t):
            out[i, j] = 0.0
        for c in range(n_cand):
            k = cand[c]
            w = np.exp(log_p[i, k] - top)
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
    chunk_max = np.empty(K // 8)
    cand = np.empty(K, dtype=np.int64)
    out = np.empty(n)
    for i in range(n):
        norm = _row_log_normaliser(log_p, i, chunk_max, cand)
        out[i] = norm
        for k in range(K):
            log_p[i, k] -= norm
    return out


@numba.njit(cache=True, nogil=True)
def quadratic_features(Z, center, iu, ju):  # pragma: no cover - compiled
    """Rows ``[y_iu y_ju, y, 1]`` of ``y = z − center`` (the products as NumPy forms them)."""
    n, d = Z.shape
    n_pairs = iu.shape[0]
    F = np.empty((n, n_pairs + d + 1))
    y = np.empty(d)
    for i in range(n):
        for j in range(d):
            y[j] = Z[i, j] - center[j]
        for p in range(n_pairs):
            F[i, p] = y[iu[p]] * y[ju[p]]
        for j in range(d):
            F[i, n_pairs + j] = y[j]
        F[i, n_pairs + d] = 1.0
    return F


@numba.njit(cache=True, nogil=True)
def responsibility_moments(log_p, Y, iu, ju, log_norm, labels, nk, s1, s2):  # pragma: no cover
    """The E step of a block of rows and the sums of the M step, in one pass (eqs. 6–7).

    For every (finite) row ``i`` of `log_p` (weighted log-densities,
    (B, K)): its log-normaliser into ``log_norm[i]`` (as
    :func:`log_normaliser`), the index of its largest log-responsibility
    into ``labels[i]`` (``argmax`` of ``log_p − norm``, the first on ties, as
    NumPy takes it), and, for every component whose log-responsibility
    ``a = log_p[i, k] − norm`` is at least ``-LOG_CUT``, adds ``r = exp(a)``,
    ``r · Y[i]`` and ``r · Y[i, iu] Y[i, ju]`` to ``nk[k]``, ``s1[k]`` and
    ``s2[k]``. These are the very numbers of :func:`normalise_log_rows`,
    :func:`sparse_exp` and the sparse products ``respᵀ Y`` (added in row
    order, as SciPy's CSC product adds them), from one read of the row
    instead of five passes over an (n, K) array.

    Since ``norm >= top`` and a rounded difference is monotone in the
    subtrahend, the entries kept with ``norm``, and the ties of the largest
    ``log_p − norm`` (which is ``>= −log K``), are among the candidates of
    :func:`_row_candidates`.
    """
    n, K = log_p.shape
    d = Y.shape[1]
    n_pairs = iu.shape[0]
    yy = np.empty(n_pairs)
    cand = np.empty(K, dtype=np.int64)
    chunk_max = np.empty(K // 8)
    for i in range(n):
        top, n_cand = _row_candidates(log_p, i, chunk_max, cand)
        total = 0.0
        for c in range(n_cand):
            total += np.exp(log_p[i, cand[c]] - top)
        norm = np.log(total) + top  # as _row_log_normaliser, whose candidates are reused
        log_norm[i] = norm
        for p in range(n_pairs):
            yy[p] = Y[i, iu[p]] * Y[i, ju[p]]
        best = -np.inf
        label = 0
        for c in range(n_cand):
            k = cand[c]
            a = log_p[i, k] - norm
            if a > best:
                best = a
                label = k
            if a >= -LOG_CUT:
                r = np.exp(a)
                nk[k] += r
                for j in range(d):
                    s1[k, j] += r * Y[i, j]
                for p in range(n_pairs):
                    s2[k, p] += r * yy[p]
        labels[i] = label


@numba.njit(cache=True, nogil=True, inline="always")
def _centred(M):  # pragma: no cover - compiled
    """A copy of `M` with each column's mean subtracted (sum, then divide: as before)."""
    n, d = M.shape
    out = np.empty((n, d))
    for j in range(d):
        mean = 0.0
        for i in range(n):
            mean += M[i, j]
        mean /= n
        for i in range(n):
            out[i, j] = M[i, j] - mean
    return out


@numba.njit(cache=True, nogil=True, inline="always")
def _reflect(M, v, v_sq, row, first_col):  # pragma: no cover - compiled
    """Apply the Householder reflector ``I − 2 v vᵀ / (vᵀv)`` (v from `row` down) to the
    columns of `M` from `first_col` on, in place."""
    n, d = M.shape
    for col in range(first_col, d):
        dot = 0.0
        for i in range(row, n):
            dot += v[i] * M[i, col]
        tau = 2.0 * dot / v_sq
        for i in range(row, n):
            M[i, col] -= tau * v[i]


@numba.njit(cache=True, nogil=True)
def lstsq_residual_sum_sq(S, T):  # pragma: no cover - compiled
    """``Σ ||t − c − A s||²`` of the affine least-squares map of the rows `S` to `T`.

    The rows are centred and the residual of ``T ≈ S A`` is read off a
    Householder QR of `S` (applied to `T` alongside): the rows of ``Qᵀ T``
    below the first ``d`` hold the residual, whose sum of squares is the
    orthogonally invariant one. Backward stable like LAPACK's SVD-based
    ``lstsq`` (the two agree to rounding for full-rank `S`) at a fraction of
    the cost of a call for the small clusters of Algorithm 2. Needs ``n > d``
    rows and `S` of full column rank (a zero pivot column is left as is).
    """
    n, d = S.shape
    m = T.shape[1]
    A = _centred(S)
    B = _centred(T)
    v = np.empty(n)
    for j in range(d):
        norm_sq = 0.0
        for i in range(j, n):
            norm_sq += A[i, j] * A[i, j]
        if norm_sq == 0.0:
            continue
        alpha = -np.sqrt(norm_sq) if A[j, j] > 0 else np.sqrt(norm_sq)
        for i in range(j, n):
            v[i] = A[i, j]
        v[j] -= alpha
        v_sq = 0.0
        for i in range(j, n):
            v_sq += v[i] * v[i]
        _reflect(A, v, v_sq, j, j)
        _reflect(B, v, v_sq, j, 0)
    total = 0.0
    for i in range(d, n):
        for j in range(m):
            total += B[i, j] * B[i, j]
    return total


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
