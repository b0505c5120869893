"""Pairs by time: align two logs of the same task with dynamic time warping (DTW).

Both robots performed the same task (the same task-space path, or the same
joint-space motion) but at different speeds, with pauses, from different
starting points and sampled at different rates. DTW finds the monotone
alignment of the two signals that minimises the summed distance of aligned
samples. A warping path cell is the best *monotone* choice, not the nearest
sample, so each sample of the sparser log is then paired with the sample of
the denser log nearest to it in the signal among those the path aligns
nearby (``refine``; one to one). Two logs sampled at different instants
hold no exact pair: a pair of logged rows stays up to half a sample of the
denser log apart. ``interpolate`` (sub-sample alignment) therefore places
each paired sample between the rows of the denser log, at the point of a
local quintic through them nearest in the signal, and the pairs are fitted
on rows interpolated there (BENCHMARKS.md, "Correspondences", third round).

Noise larger than the distance the signal moves between two samples (a densely
sampled log) makes DTW align to the noise. ``smooth='auto'`` therefore smooths
the signals that *find* the alignment and the positions, each column by a local
cubic (Savitzky–Golay) whose window follows from that log's own noise level
(:func:`_auto_windows`), and leaves noise-free and low-noise logs untouched; the
pairs and positions still index the raw rows (BENCHMARKS.md, "Correspondences",
fourth round).

The alignment itself is dtaidistance's C implementation (``dtw_ndim``,
multivariate "dependent" DTW with psi relaxation for free starts and ends):
10 000 x 13 000 samples take 2–4 s on one core. It keeps the full
(n_s + 1) x (n_t + 1) cost matrix (8 bytes a cell: 1 GB at 10 000 x 13 000),
so above ``max_cells`` cells the alignment switches to dtaidistance's
Hirschberg-style low-memory path (O(n_s + n_t) memory, about twice the time),
which cannot skip free starts and ends (psi): logs that large must cover the
same stretch of the task, or be trimmed first.
"""

from __future__ import annotations

from math import comb

import numpy as np

from .._validation import as_2d_float, check_int, check_real
from ._interpolation import NODES, coefficients, evaluate, roughness, stencil_start
from ._result import Correspondences

__all__ = ["pair_by_time"]

# A stencil this many times rougher than the log's median straddles a kink (noise-free
# smooth logs: rougher by 1e4 or more there; noise keeps the ratio below ~10).
_KINK_FACTOR = 1000.0
# 2.5e8 cells of 8 bytes: 2 GB for the full DTW matrix, the most we let one call hold.
_MAX_CELLS = 250_000_000
# Smoothing of the alignment signals (smooth='auto'): a local cubic (Savitzky–Golay), the
# noise read from 4th differences, windows from 5 rows up to a quarter of the log (<= 401).
_SMOOTH_ORDER = 3
_NOISE_DIFFERENCE = 4
_MAX_WINDOW = 401


def _standardise_jointly(S: np.ndarray, T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Both signals in one scale per column (they share a frame, so one scale for both).

    A column that barely moves (the height of a horizontal path: only IK residue or
    noise) is not blown up to unit spread: scales are floored at a tenth of the largest.
    """
    both = np.vstack([S, T])
    mean = both.mean(axis=0)
    scale = both.std(axis=0)
    top = float(scale.max())
    scale = np.maximum(scale, 0.1 * top) if top > 0 else np.ones_like(scale)
    return (S - mean) / scale, (T - mean) / scale


def _noise_sigma(X: np.ndarray) -> np.ndarray:
    """Robust standard deviation of the white noise on each column of a smooth log.

    The k-th difference of white noise of variance σ² has variance C(2k, k) σ²; that of
    a smooth signal sampled densely is O(h^k |f⁽ᵏ⁾|), negligible beside it. The median
    absolute deviation (x 1.4826: consistent for Gaussian noise) ignores the few rows a
    pause or a kink spoils.
    """
    k = _NOISE_DIFFERENCE
    if X.shape[0] <= k:
        return np.zeros(X.shape[1])
    d = np.diff(X, n=k, axis=0)
    mad = np.median(np.abs(d - np.median(d, axis=0)), axis=0)
    return 1.4826 * mad / np.sqrt(comb(2 * k, k))


def _motion_per_sample(X: np.ndarray, sigma: np.ndarray) -> float:
    """Distance the noise-free signal moves per sample (median over the log).

    Over a lag of L rows the squared displacement is the motion's (L v)² plus the
    noise's 2 Σ σ²: the lag doubles until the noise is under a quarter of it (or
    reaches an eighth of the log), and the noise is then subtracted.
    """
    n = X.shape[0]
    noise2 = 2.0 * float(np.sum(sigma**2))
    lag = 1
    while True:
        d2 = float(np.median(np.sum((X[lag:] - X[:-lag]) ** 2, axis=1)))
        if d2 >= 4.0 * noise2 or 2 * lag > max(n // 8, 1):
            return float(np.sqrt(max(d2 - noise2, 0.0))) / lag
        lag *= 2


def _window_grid(n: int) -> list[int]:
    """Odd Savitzky–Golay windows from 5 rows to a quarter of the log, 25 % apart."""
    top = min(n // 4, _MAX_WINDOW)
    grid: list[int] = []
    w = float(_SMOOTH_ORDER + 2)
    while round(w) | 1 <= top:
        odd = round(w) | 1
        if not grid or odd > grid[-1]:
            grid.append(odd)
        w *= 1.25
    return grid


def _auto_windows(X: np.ndarray) -> list[int]:
    """The smoothing window of each column of a (standardised) alignment signal.

    Why: DTW and the nearest-sample matching order the samples by their distance in
    the signal. Where the noise of a column exceeds the distance the signal moves per
    sample, ``v``, neighbouring samples are no longer told apart by their position,
    and the alignment follows the noise (UR5 -> UR10 with 1 mm noise and 0.63 mm a
    sample). Below that the samples are ordered by the motion, and smoothing could
    only add bias (a noise-free log is left as it is, bit for bit): window 1. The
    test is per column: along the unit direction of motion u the noise has variance
    Σ u_c² σ_c² <= max σ_c², so once no column is noisier than v neither is the
    motion's direction. (Measured at N = 1000: 1 mrad on the 2-link and 3-DoF joint
    angles is 0.1–0.85 v, left alone, where a fixed window was worse; 1 mm on UR5 ->
    UR10 positions is 1.2–2 v in x and y and 11–20 v in the flat height.)

    Above it, a local polynomial of degree p over w samples (Savitzky–Golay) leaves
    white noise of variance σ² c₀(w), c₀ its centre weight (= the sum of its squared
    weights, a projection; ≈ (p + 1)/w, 2.25/w for the cubic), while its bias grows as
    the (p + 1)-th derivative times (w h)^(p+1): at a pause or a change of speed it
    rounds the corner over w/2 samples. Neither the derivative nor the pauses are known,
    so the window minimises Stein's unbiased estimate of the mean squared error of the
    smoothed column (Mallows' C_p for a linear smoother): with ``r = x - S_w x``,
    E|r|²/n = σ² (1 - c₀) + bias², hence MSE(w) ≈ mean(r²) - σ² + 2 σ² c₀(w), read
    over the rows every window leaves inside the log. The alignment error along the
    path is that residual error over ``v``, so the window with the smallest MSE is the
    best one for the alignment too. Columns differ: a column that barely moves (the
    height of a horizontal path) takes a long window at no cost in bias.
    """
    # scipy.signal costs ~1.2 s to import; only smoothing needs it (not every `lpa` command).
    from scipy.signal import savgol_coeffs, savgol_filter

    n, m = X.shape
    sigma = _noise_sigma(X)
    v = _motion_per_sample(X, sigma)
    grid = _window_grid(n)
    windows = [1] * m
    if not grid:
        return windows
    inner = slice(grid[-1] // 2, n - grid[-1] // 2)
    centre_weights = [float(savgol_coeffs(w, _SMOOTH_ORDER)[w // 2]) for w in grid]
    for c in range(m):
        s2 = float(sigma[c]) ** 2
        if sigma[c] <= v:
            continue
        best = s2  # w = 1: r = 0, c0 = 1
        for w, c0 in zip(grid, centre_weights, strict=True):
            r = X[:, c] - savgol_filter(X[:, c], w, _SMOOTH_ORDER)
            mse = float(np.mean(r[inner] ** 2)) - s2 + 2.0 * s2 * c0
            if mse < best:
                best, windows[c] = mse, w
    return windows


def _smooth_columns(X: np.ndarray, windows: list[int]) -> np.ndarray:
    if all(w == 1 for w in windows):
        return X
    from scipy.signal import savgol_filter  # imported late: see _auto_windows

    out = X.copy()
    for c, w in enumerate(windows):
        if w > 1:
            out[:, c] = savgol_filter(X[:, c], w, _SMOOTH_ORDER)
    return out


def _smoothing_windows(smooth, X: np.ndarray) -> list[int]:
    n, m = X.shape
    if smooth is None:
        return [1] * m
    if isinstance(smooth, str):
        return _auto_windows(X)
    w = min(int(smooth), n if n % 2 else n - 1)  # no longer than the log
    return [w if w > _SMOOTH_ORDER else 1] * m


def _mutual_best(i: np.ndarray, j: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Path cells that are the closest cell of their source row and of their target row."""
    order = np.lexsort((d, i))  # by source row, then distance
    best_of_i = np.zeros(i.size, dtype=bool)
    first = np.ones(order.size, dtype=bool)
    first[1:] = i[order][1:] != i[order][:-1]
    best_of_i[order[first]] = True
    order = np.lexsort((d, j))
    best_of_j = np.zeros(j.size, dtype=bool)
    first = np.ones(order.size, dtype=bool)
    first[1:] = j[order][1:] != j[order][:-1]
    best_of_j[order[first]] = True
    return np.flatnonzero(best_of_i & best_of_j)


def _nearest_on_path(
    S: np.ndarray, T: np.ndarray, i: np.ndarray, j: np.ndarray, reach: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each sample of the sparser log with the nearest sample of the other near the path.

    The candidates of sample ``a`` of the sparser log (rows of `S`) are the samples of
    the other log that the warping path aligns with any of ``a - reach .. a + reach``,
    widened by `reach` samples on each side; the pair is the candidate nearest in the
    signal. A sample the path aligns to a pause of the other log or that shares one
    partner with a neighbour keeps only the closest claim (one to one).
    """
    n_s, n_t = S.shape[0], T.shape[0]
    lo = np.full(n_s, n_t, dtype=np.intp)
    hi = np.full(n_s, -1, dtype=np.intp)
    np.minimum.at(lo, i, j)
    np.maximum.at(hi, i, j)
    on_path = np.flatnonzero(hi >= 0)
    # Spread each row's span over its `reach` neighbours along the sparser log.
    lo_w, hi_w = lo.copy(), hi.copy()
    for shift in range(1, reach + 1):
        lo_w[shift:] = np.minimum(lo_w[shift:], lo[:-shift])
        lo_w[:-shift] = np.minimum(lo_w[:-shift], lo[shift:])
        hi_w[shift:] = np.maximum(hi_w[shift:], hi[:-shift])
        hi_w[:-shift] = np.maximum(hi_w[:-shift], hi[shift:])
    start = np.maximum(lo_w[on_path] - reach, 0)
    stop = np.minimum(hi_w[on_path] + reach, n_t - 1)
    # Ragged candidate ranges, flattened (a pause of the other log makes one range long).
    counts = stop - start + 1
    owner = np.repeat(np.arange(on_path.size), counts)
    offsets = np.arange(owner.size) - np.repeat(np.cumsum(counts) - counts, counts)
    cand = start[owner] + offsets
    dist = np.linalg.norm(S[on_path[owner]] - T[cand], axis=1)
    order = np.lexsort((dist, owner))  # by row, then distance: the first of each row
    first = np.ones(order.size, dtype=bool)
    first[1:] = owner[order][1:] != owner[order][:-1]
    best = order[first]
    a, b, d = on_path[owner[best]], cand[best], dist[best]
    order = np.lexsort((d, b))  # by partner, then distance: the first of each partner wins
    first = np.ones(order.size, dtype=bool)
    first[1:] = b[order][1:] != b[order][:-1]
    keep = np.sort(order[first])
    return a[keep], b[keep], d[keep]


def _subsample_positions(
    A: np.ndarray, B: np.ndarray, a: np.ndarray, b: np.ndarray, kink_factor: float
) -> tuple[np.ndarray, np.ndarray]:
    """Fractional row of the denser log B nearest to each paired sample ``A[a]``.

    Minimises ``|| A[a] - C(u) ||`` over ``u`` in ``[b - 1, b + 1]`` (the two row
    intervals beside the matched row ``b``) and in the intervals beside both ends of a
    stationary run holding ``b`` (a pause: its exit is as near as its entry), ``C`` the
    local polynomial of
    :func:`interpolate_rows` (the same one that later builds the rows at ``u``). On
    each interval the squared distance is a polynomial of ``u``: it is sampled on a
    grid of 9 points, then Newton steps (clipped to the interval, only where the
    curvature is positive) polish the best one; a quadratic objective (a nearly
    straight curve over one sample, the usual case) is solved in one step.
    Hand-written rather than a scipy spline because the interpolant must be the
    ENO one (a global spline rings for samples around a pause) and vectorised over
    all pairs (scipy's minimisers solve one problem a call). The logged row ``b``
    stays where no point of the interpolant is nearer: a stationary stretch (a
    pause) and a log of fewer than ``NODES`` rows keep their integer rows, and
    ``u`` never leaves the log.

    Returns the positions and a mask of the *kinked* pairs: those whose position
    lies in an interval where even the smoothest stencil's highest difference is
    over `kink_factor` times the log's median (the log changes speed abruptly
    between two samples, e.g. the start or end of a pause without noise); there a
    sub-sample position is only O(h^2) accurate.
    """
    n = B.shape[0]
    u_best = b.astype(np.float64)
    kinked = np.zeros(b.size, dtype=bool)
    if n < NODES or a.size == 0:
        return u_best, kinked
    rough = roughness(B)
    S = A[a]
    d_best = np.sum((B[b] - S) ** 2, axis=1)
    grid = np.linspace(0.0, 1.0, 9)
    # A stationary run (a pause of B) holding row b: its exit is as near as its entry, so
    # the intervals beside both ends of the run are searched too.
    step = np.linalg.norm(np.diff(B, axis=0), axis=1)
    still = step <= 1e-9 * max(float(np.median(step)), np.finfo(float).tiny)
    run_id = np.concatenate([[0], np.cumsum(~still)])  # rows joined by still steps share it
    first = np.searchsorted(run_id, run_id[b], side="left")
    last = np.searchsorted(run_id, run_id[b], side="right") - 1
    for k in (b - 1, b, first - 1, last):  # [b - 1, b], [b, b + 1], and the run's sides
        ok = (k >= 0) & (k <= n - 2)
        k = np.clip(k, 0, n - 2)
        start = stencil_start(B, k, rough)
        coef = coefficients(B, start)
        lo = (k - start).astype(np.float64)  # the interval in the stencil's coordinates
        x = lo[:, None] + grid[None, :]  # (pairs, grid)
        d = np.sum((evaluate(coef, x) - S[:, None, :]) ** 2, axis=2)
        x = x[np.arange(x.shape[0]), np.argmin(d, axis=1)]
        for _ in range(4):
            r = evaluate(coef, x) - S
            v = evaluate(coef, x, 1)
            grad = np.sum(r * v, axis=1)
            curv = np.sum(v * v, axis=1) + np.sum(r * evaluate(coef, x, 2), axis=1)
            step = np.where(curv > 0, grad / np.where(curv > 0, curv, 1.0), 0.0)
            x = np.clip(x - step, lo, lo + 1.0)
        d = np.sum((evaluate(coef, x) - S) ** 2, axis=1)
        better = ok & (d < d_best)
        u_best = np.where(better, start + x, u_best)
        d_best = np.where(better, d, d_best)
        kinked = np.where(better, rough[start] > kink_factor * np.median(rough), kinked)
    return np.clip(u_best, 0.0, n - 1.0), kinked


def pair_by_time(
    source_signal,
    target_signal,
    *,
    max_offset: float = 0.25,
    one_to_one: bool = True,
    refine: bool = True,
    reach: int = 2,
    interpolate: bool = True,
    drop_kinks: bool = True,
    window: int | None = None,
    max_cells: int = _MAX_CELLS,
    smooth: str | int | None = "auto",
) -> Correspondences:
    """Pair the samples of two logs of one task by dynamic time warping.

    Parameters
    ----------
    source_signal : array-like of shape (n_source, n_signals)
        The shared signal of the source log in time order, e.g. end-effector
        positions (a task-space path) or joint angles (a joint-space motion).
    target_signal : array-like of shape (n_target, n_signals)
        The same signal of the target log, in the same frame and units.
        Columns are scaled by their common standard deviation before alignment
        (floored at a tenth of the largest, so that a column that barely moves
        does not turn its noise into signal).
    max_offset : float, default=0.25
        Share of each log, at its start and at its end, that may lie outside
        the other log (different starting points or phases of the task; psi
        relaxation): the alignment may begin anywhere in the first
        ``max_offset * n`` samples of either log, and end anywhere in the last.
        0 forces both logs to be aligned end to end.
    one_to_one : bool, default=True
        Keep only the aligned samples that are each other's closest along the
        warping path. DTW aligns every sample of the denser log to some sample
        of the sparser one, and a pause aligns many samples to one; the
        mutual-best pairs are the ones within half a sample spacing of each
        other. False returns every cell of the warping path.
    refine : bool, default=True
        With `one_to_one`: pair each sample of the sparser log with the sample
        of the denser log nearest to it in the signal among those the warping
        path aligns within `reach` samples (one to one) instead of the
        mutual-best path cells.
    reach : int, default=2
        Samples of slack around the warping path for `refine`.
    interpolate : bool, default=True
        Sub-sample alignment: each paired sample of the sparser log is matched
        to a fractional row ``u`` of the denser log, the point nearest to it in
        the signal of a local polynomial through the denser log's rows (a
        quintic in the row index on 6 rows, ENO stencil: see
        :func:`interpolate_rows`), within one row of the integer partner or
        beside either end of a stationary run holding it. The result then
        carries ``target_position`` and ``source_position`` (the sparser
        side's is its row), and :meth:`Correspondences.take` reads every
        column there. Two logs sampled at different instants hold no exact
        pair: integer pairs stay up to half a sample apart, sub-sample ones
        within the interpolation error, O(h^6) in the sample spacing on a
        smooth task (noise-free 2-link logs of 1000 rows: ~1e-13 rad against
        ~1e-3 for the rows; BENCHMARKS.md, "Correspondences", third round).
        A pause (stationary rows) or a log of fewer than 6 rows keeps the
        integer row, and ``u`` never leaves the log.
    drop_kinks : bool, default=True
        With `interpolate`: drop the pairs whose position falls where the
        denser log changes speed abruptly *between* two samples (a noise-free
        pause starting or ending mid-interval): no stencil is smooth there, so
        the position is only O(h^2) accurate, and a handful of such pairs
        ruin a GP fitted on otherwise exact pairs. Detected as an interval
        whose smoothest stencil has a fifth difference over 1000x the log's
        median (noise keeps that ratio far lower, so noisy logs drop none).
        The number is ``info['kinked_pairs']``; False keeps them.
    window : int, optional
        Sakoe–Chiba band: aligned samples differ by at most this many indices
        (after dtaidistance's length correction). None: no band.
    max_cells : int, default=250 000 000
        Above ``n_source * n_target`` cells, use the low-memory alignment
        (see the module docstring; requires ``max_offset == 0``).
    smooth : 'auto', int or None, default='auto'
        Smoothing of the signals used to *find* the alignment and the
        sub-sample positions (a local cubic, Savitzky–Golay, per column);
        the pairs still index, and :meth:`Correspondences.take` still reads,
        the raw logs. ``'auto'``: from each log's own noise, estimated from
        its 4th differences: a column whose noise is below the distance the
        signal moves per sample is left as it is (noise-free and low-noise
        logs are not smoothed at all); a noisier one gets the window that
        minimises the estimated mean squared error of the smoothed column
        (Stein's unbiased risk estimate), at most a quarter of the log or 401
        rows. An odd int of at least 5: that window for every column of both
        logs (shortened to the log). None or 1: no smoothing.

    Returns
    -------
    Correspondences
        ``method='time'``. ``confidence = exp(-d² / (2 σ²))`` with ``d`` the
        scaled (and smoothed, see `smooth`) distance of the aligned (integer)
        samples and ``σ`` a robust scale of those distances (1.4826 x their
        median): 1 for a sample that agrees as
        well as is typical, near 0 for one far worse. ``info``: ``dtw_distance``,
        ``path_length``, ``low_memory``, ``smooth_windows`` (the window of each
        signal column, ``{'source': [...], 'target': [...]}``, 1 = unsmoothed)
        and, with `interpolate`, ``kinked_pairs``.

    Notes
    -----
    DTW cannot tell repeated passes apart: a periodic task (a circle run
    several times) aligns equally well shifted by whole periods, and a log
    that covers a stretch the other does not has no partner there (rows
    outside the aligned span stay unpaired; see ``fraction_source`` /
    ``fraction_target``).
    """
    try:
        from dtaidistance import dtw, dtw_ndim
    except ImportError as err:
        raise ImportError(
            "pair_by_time needs dtaidistance, of the optional extra 'correspondence': "
            "pip install 'local-procrustes[correspondence]'"
        ) from err

    S = as_2d_float(source_signal, "source_signal", min_rows=2)
    T = as_2d_float(target_signal, "target_signal", min_rows=2)
    if S.shape[1] != T.shape[1]:
        raise ValueError(
            f"the signals must have the same columns to be compared; got {S.shape[1]} source "
            f"and {T.shape[1]} target columns"
        )
    check_real(max_offset, "max_offset", low=0.0, high=0.95)
    check_int(window, "window", low=1, allow_none=True)
    check_int(reach, "reach", low=0)
    for flag, name in (
        (refine, "refine"),
        (interpolate, "interpolate"),
        (drop_kinks, "drop_kinks"),
    ):
        if not isinstance(flag, bool | np.bool_):
            raise TypeError(f"{name} must be True or False; got {flag!r}")
    check_int(max_cells, "max_cells", low=1)
    if isinstance(smooth, str):
        if smooth != "auto":
            raise ValueError(f"smooth must be 'auto', None or an odd window; got {smooth!r}")
    elif smooth is not None:
        check_int(smooth, "smooth", low=1)
        if smooth != 1 and (smooth % 2 == 0 or smooth <= _SMOOTH_ORDER):
            raise ValueError(
                f"smooth must be 1 or an odd window of at least {_SMOOTH_ORDER + 2} rows "
                f"(a local cubic); got {smooth}"
            )
    Ss, Ts = _standardise_jointly(S, T)
    n_s, n_t = S.shape[0], T.shape[0]
    # Only the signals that find the alignment are smoothed; the rows stay the raw ones.
    windows_s = _smoothing_windows(smooth, Ss)
    windows_t = _smoothing_windows(smooth, Ts)
    Ss, Ts = _smooth_columns(Ss, windows_s), _smooth_columns(Ts, windows_t)
    kwargs: dict = {"use_c": True}
    if window is not None:
        kwargs["window"] = int(window)
    big = n_s * n_t > max_cells
    if big:
        if max_offset > 0:
            raise ValueError(
                f"{n_s} x {n_t} samples exceed max_cells={max_cells}: the low-memory alignment "
                "cannot skip free starts and ends; pass max_offset=0 (logs covering the same "
                "stretch of the task) or trim or subsample the logs"
            )
        kwargs["use_lowmem"] = True
    elif max_offset > 0:
        ps, pt = int(max_offset * n_s), int(max_offset * n_t)
        kwargs["psi"] = (ps, ps, pt, pt)
    if big:
        kwargs.pop("use_c")
        path = dtw.warping_path_fast(np.ascontiguousarray(Ss), np.ascontiguousarray(Ts), **kwargs)
    else:
        path = dtw_ndim.warping_path(Ss, Ts, **kwargs)
    path = np.asarray(path, dtype=np.intp).reshape(-1, 2)
    i, j = path[:, 0], path[:, 1]
    d = np.linalg.norm(Ss[i] - Ts[j], axis=1)
    dtw_distance = float(np.sqrt(np.sum(d**2)))
    if one_to_one and refine:
        if n_s <= n_t:
            i, j, d = _nearest_on_path(Ss, Ts, i, j, reach)
        else:
            j, i, d = _nearest_on_path(Ts, Ss, j, i, reach)
            order = np.argsort(i, kind="stable")
            i, j, d = i[order], j[order], d[order]
    elif one_to_one:
        keep = _mutual_best(i, j, d)
        i, j, d = i[keep], j[keep], d[keep]
    sigma = 1.4826 * float(np.median(d))
    confidence = np.exp(-0.5 * (d / sigma) ** 2) if sigma > 0 else np.ones_like(d)
    positions: dict = {}
    info_extra: dict = {}
    if interpolate:
        # The sparser log's samples anchor the pairs; the denser log is read between its
        # rows, where the interpolant is the more accurate (smaller spacing).
        if n_s <= n_t:
            u, kinked = _subsample_positions(Ss, Ts, i, j, _KINK_FACTOR)
            positions = {"source_position": i.astype(np.float64), "target_position": u}
        else:
            u, kinked = _subsample_positions(Ts, Ss, j, i, _KINK_FACTOR)
            positions = {"source_position": u, "target_position": j.astype(np.float64)}
        if drop_kinks and kinked.any():
            keep = ~kinked
            i, j, confidence = i[keep], j[keep], confidence[keep]
            positions = {name: value[keep] for name, value in positions.items()}
        info_extra["kinked_pairs"] = int(kinked.sum())
    return Correspondences(
        i,
        j,
        confidence,
        n_s,
        n_t,
        "time",
        {
            "dtw_distance": dtw_distance,
            "path_length": int(path.shape[0]),
            "low_memory": big,
            "smooth_windows": {"source": windows_s, "target": windows_t},
            **info_extra,
        },
        **positions,
    )
