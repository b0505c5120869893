"""Numba-compiled kernels of LWPR: the per-sample update and the prediction.

The state of every receptive field (RF) of every output's sub-model lives in
three preallocated, growable float arrays (see ``_MAT_*``, ``_VEC_*`` and
``_SC_*`` for the slots):

* ``mats[o, k, slot, :, :]``: n×n matrices (M, D, learning rates, meta
  memories, the PLS axes U and P and their sufficient statistics; the PLS
  matrices hold one direction per row);
* ``vecs[o, k, slot, :]``: length-n vectors (centre, means, per-direction
  statistics);
* ``scal[o, k, slot]``: scalars (offset, error sum, number of directions,
  trust flag).

``counts[o]`` is the number of live RFs of output ``o``. Everything is plain
arrays so that the hot loop compiles with ``cache=True`` and saving a model is
saving four arrays. The kernels receive flat 1-D views of these arrays and
index them with explicit offsets (RF ``row = o * cap + k``): with 5-D
arrays numba reloads shapes and strides on every access, which made the
receptive-field scan several times slower.

Every kernel takes the input width as ``dims``: a tuple of ``n`` zeros, whose
length numba knows at compile time, so that each width gets its own machine
code with the loops over inputs and PLS directions unrolled (1.6x the update
throughput of a run-time ``n`` at two inputs); or an int array of length
``n``, one generic compilation for all widths. The arithmetic is the same in
both, so are the results, to the last bit; a specialised compilation costs a
few seconds once per machine (numba's cache keeps it), so :func:`dims_of`
asks for one only for widths up to :data:`MAX_UNROLLED` and calls with enough
work to repay it.

The kernels are compiled without numba's reference counting (``_nrt=False``):
they allocate nothing (the scratch arrays come from the Python wrappers
:func:`train` and :func:`predict`), and otherwise every array argument of a
call and every row view pays two atomic reference-count updates, which took
a fifth of the update time. The per-RF update is inlined into the training
loop for the same reason (an array argument is seven machine words).

The equations follow Vijayakumar, D'Souza & Schaal (2005),
"Incremental online learning in high dimensions", Neural Computation 17(12):
the incremental PLS of their Table 1, the leave-one-out distance-metric
gradient of their Table 4 (derived again in the comments below), and the
numerical safeguards of the LWPR library's documentation.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# Matrix slots.
_M, _D, _ALPHA, _B, _HM, _U, _P, _SXY, _SXX = range(9)
N_MAT = 9
# Vector slots (per input dimension, or per PLS direction).
_C, _MX, _VX, _SS, _SY, _BETA, _SW, _SECV, _ND, _LAM, _H, _R = range(12)
N_VEC = 12
# Scalar slots.
_B0, _SE2, _NREG, _TRUST = range(4)
N_SC = 4

# Parameter vector layout (floats), shared with lwpr.py.
P_W_GEN, P_W_PRUNE, P_PENALTY, P_INIT_LAMBDA, P_FINAL_LAMBDA, P_TAU_LAMBDA = range(6)
P_INIT_S2, P_ADD_THRESHOLD, P_META_RATE, P_W_UPDATE = range(6, 10)
N_PRM = 10
# Flag vector layout (ints).
F_DIAG, F_META, F_UPDATE_D = range(3)
N_FLAGS = 3

# Widths up to this get code specialised on the width (see the module notes):
# the paper's planar and spatial arms. Each such width costs one compilation.
MAX_UNROLLED = 3

_LN2 = math.log(2.0)


# Calls with at least this many (sample, output) updates or predictions use
# the width-specialised code (~20 ms of generic work at two inputs). Far above
# the tiny fits of scikit-learn's estimator checks, which would otherwise
# compile a specialised version for each of their widths.
MIN_WORK_SPECIALISED = 10_000


def dims_of(n: int, work: int):
    """The ``dims`` argument of the kernels for `n` inputs and `work` updates or predictions."""
    if n <= MAX_UNROLLED and work >= MIN_WORK_SPECIALISED:
        return (0,) * n
    return np.zeros(n, dtype=np.int64)


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def _recompute_d(mat, dims, diag):
    """D = MᵀM from the upper-triangular Cholesky factor M (`mat`: one RF's matrices)."""
    n = len(dims)
    nn = n * n
    if diag:
        # Off-diagonal M and D stay exactly zero.
        for i in range(n):
            m = mat[_M * nn + i * n + i]
            mat[_D * nn + i * n + i] = m * m
        return
    for i in range(n):
        for j in range(i, n):
            acc = 0.0
            for r in range(min(i, j) + 1):
                acc += mat[_M * nn + r * n + i] * mat[_M * nn + r * n + j]
            mat[_D * nn + i * n + j] = acc
            mat[_D * nn + j * n + i] = acc


@njit(cache=True, error_model="numpy", _nrt=False)
def _sq_dist(mf, vf, row, x, dims, diag):
    """q = (x-c)ᵀ D (x-c) = |M (x-c)|² of RF `row`."""
    n = len(dims)
    nn = n * n
    bm = row * (N_MAT * nn)
    bv = row * (N_VEC * n)
    q = 0.0
    if diag:
        for j in range(n):
            v = mf[bm + _M * nn + j * n + j] * (x[j] - vf[bv + _C * n + j])
            q += v * v
    else:
        for r in range(n):
            v = 0.0
            for j in range(r, n):
                v += mf[bm + _M * nn + r * n + j] * (x[j] - vf[bv + _C * n + j])
            q += v * v
    return q


@njit(cache=True, error_model="numpy", _nrt=False)
def init_rf(mf, vf, sf, row, trow, use_template, x, y, init_m, init_alpha, prm, dims):
    """Initialise RF `row` centred on `x`, from RF `trow` or from the defaults."""
    n = len(dims)
    nn = n * n
    bm = row * (N_MAT * nn)
    bv = row * (N_VEC * n)
    bs = row * N_SC
    bt = trow * (N_MAT * nn)
    bst = trow * N_SC
    for i in range(N_MAT * nn):
        mf[bm + i] = 0.0
    for i in range(N_VEC * n):
        vf[bv + i] = 0.0
    for i in range(N_SC):
        sf[bs + i] = 0.0
    if use_template:
        for i in range(n):
            for j in range(n):
                mf[bm + _M * nn + i * n + j] = mf[bt + _M * nn + i * n + j]
                mf[bm + _ALPHA * nn + i * n + j] = mf[bt + _ALPHA * nn + i * n + j]
        sf[bs + _B0] = sf[bst + _B0]
    else:
        for i in range(n):
            for j in range(n):
                mf[bm + _M * nn + i * n + j] = init_m[i, j]
                mf[bm + _ALPHA * nn + i * n + j] = init_alpha[i, j]
        sf[bs + _B0] = y
    for i in range(n):
        for j in range(n):
            a = mf[bm + _ALPHA * nn + i * n + j]
            mf[bm + _B * nn + i * n + j] = math.log(a) if a > 0 else 0.0
        # PLS axes start as the coordinate axes; they turn towards the data
        # as soon as their sufficient statistics are non-zero.
        mf[bm + _U * nn + i * n + i] = 1.0
        mf[bm + _P * nn + i * n + i] = 1.0
    _recompute_d(mf[bm : bm + N_MAT * nn], dims, False)
    for j in range(n):
        vf[bv + _C * n + j] = x[j]
        vf[bv + _MX * n + j] = x[j]
        vf[bv + _SS * n + j] = prm[P_INIT_S2]
        vf[bv + _SW * n + j] = 1e-10
        vf[bv + _ND * n + j] = 1e-10
        vf[bv + _LAM * n + j] = prm[P_INIT_LAMBDA]
    sf[bs + _NREG] = 2.0 if n > 1 else 1.0


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def _update_metric(mat, vec, sca, w, wk, nreg, dims, prm, diag, meta, gg):
    """One stochastic gradient step on M for the leave-one-out cost (paper, Table 4).

    Cost of one RF: J = J1 + J2 with J1 = (1/W) Σ_i w_i e_cv,i² and
    J2 = (γ/n) Σ_ij D_ij². For the newest point, with P_r = 1/SS_r per PLS
    direction and the memory traces H_r, R_r:

        ∂J1/∂w ≈ -E/W² + (1/W) (e_cv² - Σ_r 2 P_r s_r e_r H_r - Σ_r 2 P_r² s_r² R_r)
        ∂w/∂M_kl = -w (M dx)_k dx_l                 (w = exp(-½ dxᵀMᵀM dx))
        ∂J2/∂M_kl = (4γ/n) (M D)_kl
        ∂J/∂M ≈ ∂J1/∂w ∂w/∂M + (w/W) ∂J2/∂M

    With `diag` the off-diagonal elements of M and D are zero, so the sums
    over them are skipped (the results are the same to the last bit).
    """
    n = len(dims)
    nn = n * n
    n_in = float(n)
    penalty = prm[P_PENALTY]
    big_w = vec[_SW * n + 0]
    big_e = vec[_SECV * n + nreg - 1]
    # The "transient multiplier" damps steps while the fit error is still far
    # below its cross-validated value (an RF that has not yet seen enough).
    ratio = sca[_SE2] / (big_e + 1e-10)
    if ratio > 1.0:
        ratio = 1.0
    tm = ratio * ratio * ratio * ratio
    e_cv = wk[2, nreg - 1]
    h = 0.0
    acc = 0.0
    for r in range(nreg):
        if vec[_ND * n + r] * (1.0 - vec[_LAM * n + r]) > 0.1:
            ps = wk[1, r] / vec[_SS * n + r]
            h += wk[1, r] * ps
            acc += 2.0 * ps * wk[3, r] * vec[_H * n + r] + 2.0 * ps * ps * vec[_R * n + r]
    h *= w
    dj1dw = -big_e / (big_w * big_w) + (e_cv * e_cv - acc) / big_w
    if h < 1.0:
        inv = 1.0 / (1.0 - h)
        for r in range(nreg):
            lam = vec[_LAM * n + r]
            vec[_H * n + r] = lam * vec[_H * n + r] + w * wk[1, r] * e_cv * inv
            ws = w * wk[1, r] * e_cv
            vec[_R * n + r] = lam * vec[_R * n + r] + ws * ws * inv
    pen = 4.0 * penalty / n_in
    w_over_w = w / big_w
    mmax = 0.0
    for ri in range(n):
        for ci in range(ri, ri + 1 if diag else n):
            a = abs(mat[_M * nn + ri * n + ci])
            if a > mmax:
                mmax = a
    for ri in range(n):
        l1 = ri + 1 if diag else n
        for ci in range(ri, l1):
            if diag:
                md = 0.0 + mat[_M * nn + ri * n + ri] * mat[_D * nn + ri * n + ri]
            else:
                md = 0.0
                for j in range(n):
                    md += mat[_M * nn + ri * n + j] * mat[_D * nn + j * n + ci]
            dwdm = -w * wk[5, ri] * wk[4, ci]
            gg[0, ri, ci] = tm * (dj1dw * dwdm + w_over_w * pen * md)
            if meta:
                d2w = w * wk[4, ci] * wk[4, ci] * (wk[5, ri] * wk[5, ri] - 1.0)
                if diag:
                    mr = mat[_M * nn + ri * n + ri]
                    rowsq = 0.0 + mr * mr
                else:
                    rowsq = 0.0
                    for j in range(n):
                        rowsq += mat[_M * nn + ri * n + j] * mat[_M * nn + ri * n + j]
                mkl = mat[_M * nn + ri * n + ci]
                d2j2 = pen * (mat[_D * nn + ci * n + ci] + rowsq + mkl * mkl)
                gg[1, ri, ci] = tm * (dj1dw * d2w + w_over_w * d2j2)
    for ri in range(n):
        l1 = ri + 1 if diag else n
        for ci in range(ri, l1):
            gk = gg[0, ri, ci]
            if meta:
                # Incremental delta-bar-delta on log learning rates.
                db = -prm[P_META_RATE] * gk * mat[_HM * nn + ri * n + ci]
                if db > 0.1:
                    db = 0.1
                elif db < -0.1:
                    db = -0.1
                b = mat[_B * nn + ri * n + ci] + db
                if b > 10.0:
                    b = 10.0
                elif b < -10.0:
                    b = -10.0
                mat[_B * nn + ri * n + ci] = b
                mat[_ALPHA * nn + ri * n + ci] = math.exp(b)
            step = mat[_ALPHA * nn + ri * n + ci] * gk
            if abs(step) > 0.1 * mmax:
                # Too large a step: reject it and halve this element's rate.
                mat[_ALPHA * nn + ri * n + ci] *= 0.5
                if meta:
                    mat[_B * nn + ri * n + ci] -= _LN2
            else:
                mat[_M * nn + ri * n + ci] -= step
                if meta:
                    f = 1.0 - mat[_ALPHA * nn + ri * n + ci] * gg[1, ri, ci]
                    if f < 0.0:
                        f = 0.0
                    mat[_HM * nn + ri * n + ci] = mat[_HM * nn + ri * n + ci] * f - step
    _recompute_d(mat, dims, diag)


@njit(cache=True, error_model="numpy", _nrt=False, inline="always")
def _update_rf(mat, vec, sca, x, y, w, dims, prm, flags, wk, gg):
    """Update one RF (`mat`, `vec`, `sca`: views of its state) with (x, y) at activation w.

    Paper, Table 1.

    Scratch rows of `wk`: 0 the deflated input z, 1 the projections s, 2 the
    residuals of the model before this update, 3 those after it, 4 x - c,
    5 M (x - c), 6 z deflated with the model before this update.
    """
    n = len(dims)
    nn = n * n
    nreg = int(sca[_NREG])
    diag = flags[F_DIAG] != 0
    meta = flags[F_META] != 0
    # Weighted means of input and output (the offset beta_0).
    swl = vec[_SW * n + 0] * vec[_LAM * n + 0]
    inv_den = 1.0 / (swl + w)
    sca[_B0] = (swl * sca[_B0] + w * y) * inv_den
    for j in range(n):
        mx = (swl * vec[_MX * n + j] + w * x[j]) * inv_den
        vec[_MX * n + j] = mx
        d = x[j] - mx
        vec[_VX * n + j] = (swl * vec[_VX * n + j] + w * d * d) * inv_den
        wk[0, j] = d
        wk[6, j] = d
    ymz = y - sca[_B0]
    # One pass over the PLS directions: the residuals of the model before
    # this update (the stochastic stand-in for the leave-one-out errors; they
    # read direction r before it is updated) and the incremental PLS, one
    # direction after the other on deflated residuals.
    res_old = ymz
    res = ymz
    for r in range(nreg):
        sr = 0.0
        for j in range(n):
            sr += mat[_U * nn + r * n + j] * wk[6, j]
        res_old -= vec[_BETA * n + r] * sr
        wk[2, r] = res_old
        if r < nreg - 1:
            for j in range(n):
                wk[6, j] -= sr * mat[_P * nn + r * n + j]
        lam = vec[_LAM * n + r]
        lam_slow = 1.0 - (1.0 - lam) * 0.1
        nrm = 0.0
        for j in range(n):
            v = lam_slow * mat[_SXY * nn + r * n + j] + w * wk[0, j] * res
            mat[_SXY * nn + r * n + j] = v
            nrm += v * v
        if nrm > 0.0:
            inv = 1.0 / math.sqrt(nrm)
            for j in range(n):
                mat[_U * nn + r * n + j] = mat[_SXY * nn + r * n + j] * inv
        sr = 0.0
        for j in range(n):
            sr += mat[_U * nn + r * n + j] * wk[0, j]
        wk[1, r] = sr
        ss = lam * vec[_SS * n + r] + w * sr * sr
        vec[_SS * n + r] = ss
        sy = lam * vec[_SY * n + r] + w * sr * res
        vec[_SY * n + r] = sy
        inv_ss = 1.0 / ss
        beta = sy * inv_ss
        vec[_BETA * n + r] = beta
        for j in range(n):
            v = lam * mat[_SXX * nn + r * n + j] + w * sr * wk[0, j]
            mat[_SXX * nn + r * n + j] = v
            p = v * inv_ss
            mat[_P * nn + r * n + j] = p
            wk[0, j] -= sr * p
        res -= sr * beta
        wk[3, r] = res
    e = wk[3, nreg - 1]
    # Error statistics only once the RF has seen enough data.
    # n_data > 0.1 / (1 - lambda), without the division.
    enough = vec[_ND * n + 0] * (1.0 - vec[_LAM * n + 0]) > 0.1
    if enough:
        for r in range(nreg):
            sv = vec[_SECV * n + r]
            vec[_SECV * n + r] = vec[_LAM * n + r] * sv + w * wk[2, r] * wk[2, r]
        sca[_SE2] = sca[_SE2] * vec[_LAM * n + nreg - 1] + w * e * e
    tau = prm[P_TAU_LAMBDA]
    fin = prm[P_FINAL_LAMBDA]
    for r in range(nreg):
        lam = vec[_LAM * n + r]
        vec[_SW * n + r] = lam * vec[_SW * n + r] + w
        vec[_ND * n + r] = lam * vec[_ND * n + r] + 1.0
        vec[_LAM * n + r] = tau * lam + fin * (1.0 - tau)
    if flags[F_UPDATE_D] != 0 and enough:
        _update_metric(mat, vec, sca, w, wk, nreg, dims, prm, diag, meta, gg)
    # Add a PLS direction while the last one still lowers the CV error enough
    # and has seen (almost) all of the RF's data.
    if nreg < n and nreg >= 2:
        mse_r = vec[_SECV * n + nreg - 1] / vec[_SW * n + nreg - 1] + 1e-10
        mse_r1 = vec[_SECV * n + nreg - 2] / vec[_SW * n + nreg - 2] + 1e-10
        nd = vec[_ND * n + nreg - 1]
        if (
            mse_r < prm[P_ADD_THRESHOLD] * mse_r1
            and nd / vec[_ND * n + 0] > 0.99
            and nd * (1.0 - vec[_LAM * n + nreg - 1]) > 0.5
        ):
            r = nreg
            vec[_SS * n + r] = prm[P_INIT_S2]
            vec[_SW * n + r] = 1e-10
            vec[_ND * n + r] = 0.0
            vec[_LAM * n + r] = vec[_LAM * n + r - 1]
            sca[_NREG] = nreg + 1.0
    if vec[_ND * n + 0] > 2.0 * n:
        sca[_TRUST] = 1.0


def train(xn, yn, order, start, mf, vf, sf, cap, counts, init_m, init_alpha, prm, flags, dims):
    """Present the samples ``order[start:]`` in turn to every output's sub-model.

    Returns the position in `order` reached: ``len(order)`` when done, or
    earlier when an output's RF arrays are full (the caller grows them and
    calls again from there).
    """
    n = xn.shape[1]
    wk = np.zeros((7, n))
    gg = np.zeros((2, n, n))
    qbuf = np.empty(cap)
    return _train(
        xn, yn, order, start, mf, vf, sf, cap, counts, init_m, init_alpha, prm, flags, dims,
        wk, gg, qbuf,
    )  # fmt: skip


@njit(cache=True, error_model="numpy", _nrt=False)
def _train(
    xn, yn, order, start, mf, vf, sf, cap, counts, init_m, init_alpha, prm, flags, dims,
    wk, gg, qbuf,
):  # fmt: skip
    """The loop of :func:`train`; `wk`, `gg`, `qbuf` are scratch (see _update_rf)."""
    n = len(dims)
    n_out = yn.shape[1]
    nn = n * n
    ms = N_MAT * nn
    vs = N_VEC * n
    diag = flags[F_DIAG] != 0
    w_upd = prm[P_W_UPDATE]
    w_gen = prm[P_W_GEN]
    w_prune = prm[P_W_PRUNE]
    # w > w_upd  <=>  q < q_upd: compare squared distances, exponentiate only
    # the RFs that are updated (the activation is monotone in q).
    q_upd = -2.0 * math.log(w_upd)
    for pos in range(start, order.shape[0]):
        for o in range(n_out):
            if counts[o] >= cap:
                return pos
        i = order[pos]
        x = xn[i]
        for o in range(n_out):
            y = yn[i, o]
            q1 = np.inf
            k1 = -1
            q2 = np.inf
            k2 = -1
            # Pass 1: squared distances only (no stores, no calls: it vectorises).
            base = o * cap
            nrf = counts[o]
            for k in range(nrf):
                # Inlined distance (_M and _C are slot 0): a call per RF here
                # costs more than the arithmetic.
                bm = (base + k) * ms
                bv = (base + k) * vs
                q = 0.0
                if diag:
                    for j in range(n):
                        v = mf[bm + j * n + j] * (x[j] - vf[bv + j])
                        q += v * v
                else:
                    for r in range(n):
                        v = 0.0
                        for j in range(r, n):
                            v += mf[bm + r * n + j] * (x[j] - vf[bv + j])
                        q += v * v
                qbuf[k] = q
                if q < q1:
                    q2 = q1
                    k2 = k1
                    q1 = q
                    k1 = k
                elif q < q2:
                    q2 = q
                    k2 = k
            # Pass 2: update the RFs active above the update cutoff.
            for k in range(nrf):
                if qbuf[k] < q_upd:
                    row = base + k
                    w = math.exp(-0.5 * qbuf[k])
                    bm = row * ms
                    bv = row * vs
                    for j in range(n):
                        wk[4, j] = x[j] - vf[bv + j]
                    for r in range(n):
                        v = 0.0
                        if diag:
                            v = mf[bm + r * n + r] * wk[4, r]
                        else:
                            for j in range(r, n):
                                v += mf[bm + r * n + j] * wk[4, j]
                        wk[5, r] = v
                    # Views of this RF's state (free without reference counting):
                    # offsets from constants and loop counters need no
                    # negative-index wraparound.
                    _update_rf(
                        mf[bm : bm + ms], vf[bv : bv + vs], sf[row * N_SC : (row + 1) * N_SC],
                        x, y, w, dims, prm, flags, wk, gg,
                    )  # fmt: skip
            w1 = math.exp(-0.5 * q1) if k1 >= 0 else 0.0
            w2 = math.exp(-0.5 * q2) if k2 >= 0 else 0.0
            if w1 <= w_gen:
                kn = counts[o]
                use_t = k1 >= 0 and w1 > 0.1 * w_gen and sf[(o * cap + k1) * N_SC + _TRUST] != 0
                kt = k1 if use_t else 0
                init_rf(
                    mf, vf, sf, o * cap + kn, o * cap + kt, use_t, x, y, init_m, init_alpha, prm,
                    dims,
                )  # fmt: skip
                counts[o] = kn + 1
            elif w2 > w_prune:
                # Two RFs overlap too much: remove the narrower one (larger
                # trace of D), as the published algorithm describes.
                tr1 = 0.0
                tr2 = 0.0
                for j in range(n):
                    tr1 += mf[(o * cap + k1) * ms + _D * nn + j * n + j]
                    tr2 += mf[(o * cap + k2) * ms + _D * nn + j * n + j]
                kr = k1 if tr1 > tr2 else k2
                last = counts[o] - 1
                if kr != last:
                    dst = o * cap + kr
                    src = o * cap + last
                    for j in range(ms):
                        mf[dst * ms + j] = mf[src * ms + j]
                    for j in range(vs):
                        vf[dst * vs + j] = vf[src * vs + j]
                    for j in range(N_SC):
                        sf[dst * N_SC + j] = sf[src * N_SC + j]
                counts[o] = last
    return order.shape[0]


@njit(cache=True, error_model="numpy", _nrt=False)
def _rf_predict(mf, vf, sf, row, x, z, dims, n_in_trust):
    """Local PLS prediction of one RF and its leverage Σ_r s_r²/SS_r."""
    n = len(dims)
    nn = n * n
    bm = row * (N_MAT * nn)
    bv = row * (N_VEC * n)
    bs = row * N_SC
    nreg = int(sf[bs + _NREG])
    # The last direction counts only once it has seen enough data itself.
    if nreg > 1 and vf[bv + _ND * n + nreg - 1] <= n_in_trust:
        nreg -= 1
    for j in range(n):
        z[j] = x[j] - vf[bv + _MX * n + j]
    y = sf[bs + _B0]
    lev = 0.0
    for r in range(nreg):
        sr = 0.0
        for j in range(n):
            sr += mf[bm + _U * nn + r * n + j] * z[j]
        y += vf[bv + _BETA * n + r] * sr
        lev += sr * sr / vf[bv + _SS * n + r]
        if r < nreg - 1:
            for j in range(n):
                z[j] -= sr * mf[bm + _P * nn + r * n + j]
    return y, lev, nreg


def predict(xn, mf, vf, sf, cap, counts, cutoff, diag, want_conf, yp, conf, support, dims):
    """Blend the trustworthy RFs' local predictions (paper, eqs. for ŷ and σ_pred).

    ŷ = Σ_k w_k ŷ_k / Σ_k w_k over trustworthy RFs with w_k > cutoff, and
    σ_pred² = [Σ_k w_k (ŷ_k - ŷ)² + Σ_k w_k σ_k² (1 + w_k s_kᵀ P_k s_k)] / (Σ_k w_k)²,
    with σ_k² the RF's cross-validated mean squared error. Points with no such
    RF get the prediction of the nearest RF (smallest Mahalanobis distance,
    trustworthy ones first), ``conf = inf`` and ``support = False``.
    """
    z = np.empty(xn.shape[1])
    _predict(xn, mf, vf, sf, cap, counts, cutoff, diag, want_conf, yp, conf, support, dims, z)


@njit(cache=True, error_model="numpy", _nrt=False)
def _predict(xn, mf, vf, sf, cap, counts, cutoff, diag, want_conf, yp, conf, support, dims, z):
    """The loop of :func:`predict`; `z` is scratch of length n."""
    n = len(dims)
    n_out = counts.shape[0]
    trust_n = 2.0 * n
    ms = N_MAT * n * n
    vs = N_VEC * n
    q_cut = -2.0 * math.log(cutoff) if cutoff > 0.0 else np.inf
    for i in range(xn.shape[0]):
        x = xn[i]
        for o in range(n_out):
            sw = 0.0
            swy = 0.0
            swyy = 0.0
            sconf = 0.0
            best_q = np.inf
            best_k = -1
            for k in range(counts[o]):
                row = o * cap + k
                if sf[row * N_SC + _TRUST] == 0.0:
                    continue
                # Inlined distance (_M and _C are slot 0), as in `train`.
                bm = row * ms
                bv = row * vs
                q = 0.0
                if diag:
                    for j in range(n):
                        v = mf[bm + j * n + j] * (x[j] - vf[bv + j])
                        q += v * v
                else:
                    for r in range(n):
                        v = 0.0
                        for j in range(r, n):
                            v += mf[bm + r * n + j] * (x[j] - vf[bv + j])
                        q += v * v
                if q < best_q:
                    best_q = q
                    best_k = k
                if q < q_cut:
                    w = math.exp(-0.5 * q)
                    yk, lev, nr = _rf_predict(mf, vf, sf, row, x, z, dims, trust_n)
                    sw += w
                    swy += w * yk
                    if want_conf:
                        swyy += w * yk * yk
                        s2 = vf[bv + _SECV * n + nr - 1] / vf[bv + _SW * n + nr - 1]
                        sconf += w * s2 * (1.0 + w * lev)
            if sw > 0.0:
                ym = swy / sw
                yp[i, o] = ym
                support[i, o] = True
                if want_conf:
                    v = swyy - sw * ym * ym
                    if v < 0.0:
                        v = 0.0
                    conf[i, o] = math.sqrt(v + sconf) / sw
            else:
                if best_k < 0:
                    for k in range(counts[o]):
                        q = _sq_dist(mf, vf, o * cap + k, x, dims, diag)
                        if q < best_q:
                            best_q = q
                            best_k = k
                if best_k >= 0:
                    yk, lev, nr = _rf_predict(mf, vf, sf, o * cap + best_k, x, z, dims, trust_n)
                    yp[i, o] = yk
                support[i, o] = False
                conf[i, o] = np.inf
