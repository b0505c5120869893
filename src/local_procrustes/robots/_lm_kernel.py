"""Compiled Levenberg–Marquardt for one target at a time (numba).

IK is a loop of tiny linear-algebra steps per target: NumPy's per-call
overhead dominates it (about 0.2 ms an iteration, whatever the batch size),
while the compiled loop takes microseconds. The algorithm is the one
described in :mod:`local_procrustes.robots.ik`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

LAMBDA_MIN = 1e-6  # metres; keeps J Jᵀ + λ² I well conditioned at singular postures
LAMBDA_MAX = 1e6
# A target stops once this many accepted steps in a row each lowered its error by
# less than STALL_GAIN (relative): a local minimum of the distance (unreachable target,
# or one blocked by the limits).
STALL_STEPS = 8
STALL_GAIN = 1e-4


@njit(cache=True)
def fk_jac_one(fixed, revolute, q, m, x, J):
    """Position (first m coordinates) into x (m,), position Jacobian into J (m, n)."""
    n = q.shape[0]
    R = fixed[0, :3, :3].copy()
    p = fixed[0, :3, 3].copy()
    axes = np.empty((n, 3))
    origins = np.empty((n, 3))
    for i in range(n):
        for r in range(3):
            axes[i, r] = R[r, 2]
            origins[i, r] = p[r]
        if revolute[i]:
            c = np.cos(q[i])
            s = np.sin(q[i])
            for r in range(3):
                r0 = R[r, 0]
                r1 = R[r, 1]
                R[r, 0] = r0 * c + r1 * s
                R[r, 1] = r1 * c - r0 * s
        else:
            for r in range(3):
                p[r] += R[r, 2] * q[i]
        F = fixed[i + 1]
        newR = np.zeros((3, 3))
        for r in range(3):
            t = p[r]
            for k in range(3):
                t += R[r, k] * F[k, 3]
                for j in range(3):
                    newR[r, j] += R[r, k] * F[k, j]
            p[r] = t
        R = newR
    for r in range(m):
        x[r] = p[r]
    for i in range(n):
        z = axes[i]
        if revolute[i]:
            d0 = p[0] - origins[i, 0]
            d1 = p[1] - origins[i, 1]
            d2 = p[2] - origins[i, 2]
            c0 = z[1] * d2 - z[2] * d1
            c1 = z[2] * d0 - z[0] * d2
            c2 = z[0] * d1 - z[1] * d0
        else:
            c0, c1, c2 = z[0], z[1], z[2]
        J[0, i] = c0
        J[1, i] = c1
        if m > 2:
            J[2, i] = c2


@njit(cache=True)
def _cholesky_solve(A, b):
    """Solve A y = b for a small symmetric positive definite A (in place on copies)."""
    k = A.shape[0]
    L = np.zeros((k, k))
    for i in range(k):
        for j in range(i + 1):
            s = A[i, j]
            for t in range(j):
                s -= L[i, t] * L[j, t]
            if i == j:
                L[i, i] = np.sqrt(max(s, 1e-300))
            else:
                L[i, j] = s / L[j, j]
    y = np.empty(k)
    for i in range(k):
        s = b[i]
        for t in range(i):
            s -= L[i, t] * y[t]
        y[i] = s / L[i, i]
    for i in range(k - 1, -1, -1):
        s = y[i]
        for t in range(i + 1, k):
            s -= L[t, i] * y[t]
        y[i] = s / L[i, i]
    return y


@njit(cache=True)
def _dls(J, e, lam, free):
    """Damped least-squares step with the columns of non-free joints removed."""
    m, n = J.shape
    Jf = J.copy()
    for i in range(n):
        if not free[i]:
            for r in range(m):
                Jf[r, i] = 0.0
    lam2 = lam * lam
    dq = np.zeros(n)
    # Explicit loops instead of `@`: these matrices are tiny, and numba's matmul pulls in
    # BLAS, which makes compiling several times slower.
    if n >= m:
        A = np.zeros((m, m))
        for r in range(m):
            for c in range(m):
                for i in range(n):
                    A[r, c] += Jf[r, i] * Jf[c, i]
            A[r, r] += lam2
        y = _cholesky_solve(A, e)
        for i in range(n):
            s = 0.0
            for r in range(m):
                s += Jf[r, i] * y[r]
            dq[i] = s
    else:
        A = np.zeros((n, n))
        g = np.zeros(n)
        for i in range(n):
            for j in range(n):
                for r in range(m):
                    A[i, j] += Jf[r, i] * Jf[r, j]
            A[i, i] += lam2
            for r in range(m):
                g[i] += Jf[r, i] * e[r]
        dq = _cholesky_solve(A, g)
    return dq


@njit(cache=True)
def _step(J, e, lam, q, low, high, cap):
    n = q.shape[0]
    free = np.ones(n, dtype=np.bool_)
    dq = _dls(J, e, lam, free)
    any_blocked = False
    for i in range(n):
        eps = 1e-12 * max(1.0, abs(high[i] - low[i]))
        if (q[i] <= low[i] + eps and dq[i] < 0) or (q[i] >= high[i] - eps and dq[i] > 0):
            free[i] = False
            any_blocked = True
    if any_blocked:
        dq = _dls(J, e, lam, free)
        for i in range(n):
            if not free[i]:
                dq[i] = 0.0
    ratio = 0.0
    for i in range(n):
        ratio = max(ratio, abs(dq[i]) / cap[i])
    if ratio > 1.0:
        for i in range(n):
            dq[i] /= ratio
    return dq


@njit(cache=True)
def lm_one(fixed, revolute, low, high, cap, m, x_target, q0, tol, max_iter, lam0, q_out):
    """Levenberg–Marquardt from q0 towards x_target; writes q_out, returns (residual, iterations).

    An iteration is one trial step (one forward-kinematics and Jacobian evaluation).
    """
    n = q0.shape[0]
    q = np.empty(n)
    for i in range(n):
        q[i] = min(max(q0[i], low[i]), high[i])
    x = np.empty(m)
    J = np.empty((m, n))
    fk_jac_one(fixed, revolute, q, m, x, J)
    e = x_target - x
    err = np.sqrt(np.sum(e * e))
    xn = np.empty(m)
    Jn = np.empty((m, n))
    qn = np.empty(n)
    lam = lam0
    stall = 0
    iterations = 0
    for _ in range(max_iter):
        if err <= tol:
            break
        iterations += 1
        dq = _step(J, e, lam, q, low, high, cap)
        for i in range(n):
            qn[i] = min(max(q[i] + dq[i], low[i]), high[i])
        fk_jac_one(fixed, revolute, qn, m, xn, Jn)
        en = x_target - xn
        errn = np.sqrt(np.sum(en * en))
        if errn < err:
            gain = (err - errn) / max(err, 1e-300)
            q[:] = qn
            e = en
            err = errn
            J[:, :] = Jn
            lam = max(lam / 3.0, LAMBDA_MIN)
            stall = stall + 1 if gain < STALL_GAIN else 0
            if stall >= STALL_STEPS:
                break
        else:
            lam *= 4.0
            if lam >= LAMBDA_MAX:
                break
    q_out[:] = q
    return err, iterations


@njit(cache=True)
def lm_batch(fixed, revolute, low, high, cap, m, X, Q0, tol, max_iter, lam0):
    """lm_one for every row of X (N, m) from the seeds Q0 (N, n): (Q, residuals, iterations)."""
    N, n = Q0.shape
    Q = np.empty((N, n))
    err = np.empty(N)
    iterations = np.empty(N, dtype=np.int64)
    for k in range(N):
        err[k], iterations[k] = lm_one(
            fixed, revolute, low, high, cap, m, X[k], Q0[k], tol, max_iter, lam0, Q[k]
        )
    return Q, err, iterations


@njit(cache=True)
def lm_track(
    fixed, revolute, low, high, cap, m, X, q_start, tol, max_iter, lam0, restarts, random_seeds
):
    """Trajectory mode: targets in order, each seeded from the previous solutions.

    The seed is the linear extrapolation of the last two solutions; a failed
    point is retried from the previous solution, then ``q_start``, then the
    rows of ``random_seeds[t]`` (shape (N, >= restarts, n)), ``restarts``
    attempts in all, keeping the best. Returns (Q, residuals, iterations), the
    iterations of a point summed over its attempts.
    """
    N = X.shape[0]
    n = q_start.shape[0]
    Q = np.empty((N, n))
    err = np.empty(N)
    iterations = np.zeros(N, dtype=np.int64)
    seed = np.empty(n)
    tmp = np.empty(n)
    for t in range(N):
        if t == 0:
            seed[:] = q_start
        elif t == 1:
            seed[:] = Q[0]
        else:
            for i in range(n):
                seed[i] = min(max(2.0 * Q[t - 1, i] - Q[t - 2, i], low[i]), high[i])
        e, it = lm_one(fixed, revolute, low, high, cap, m, X[t], seed, tol, max_iter, lam0, Q[t])
        iterations[t] += it
        n_fallback = 2 if t >= 2 else 1
        attempt = 0
        while e > tol and attempt < restarts:
            if attempt < n_fallback:
                if t >= 2 and attempt == 0:
                    seed[:] = Q[t - 1]
                else:
                    seed[:] = q_start
            else:
                seed[:] = random_seeds[t, attempt - n_fallback]
            er, it = lm_one(
                fixed, revolute, low, high, cap, m, X[t], seed, tol, max_iter, lam0, tmp
            )
            iterations[t] += it
            if er < e:
                Q[t] = tmp
                e = er
            attempt += 1
        err[t] = e
    return Q, err, iterations
