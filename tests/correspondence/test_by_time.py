"""pair_by_time: planted time warps, pauses, offsets and sampling rates are recovered."""

import numpy as np
import pytest

from local_procrustes.correspondence import pair_by_time


def _path(s):
    """A smooth 2-D curve without self-intersections, parametrised by s in [0, 1]."""
    return np.column_stack([np.cos(3 * s) + 2 * s, np.sin(5 * s) + s])


def test_identical_logs_pair_row_for_row():
    X = _path(np.linspace(0, 1, 200))
    found = pair_by_time(X, X, max_offset=0.0)
    np.testing.assert_array_equal(found.source_index, np.arange(200))
    np.testing.assert_array_equal(found.target_index, np.arange(200))
    assert found.fraction_source == found.fraction_target == 1.0
    np.testing.assert_allclose(found.confidence, 1.0)


def test_warp_pauses_rate_and_late_start_are_recovered():
    s_src = np.linspace(0.0, 0.9, 400)  # the source log stops early
    tau = np.linspace(0.0, 1.0, 520)  # 1.3x the samples
    speed = 1 + 0.5 * np.sin(2 * np.pi * 2 * tau)
    speed[(tau > 0.3) & (tau < 0.36)] = 0.0  # a pause
    s_tgt = np.cumsum(speed)
    s_tgt = 0.1 + 0.9 * (s_tgt - s_tgt[0]) / (s_tgt[-1] - s_tgt[0])  # starts late
    S, T = _path(s_src), _path(s_tgt)
    found = pair_by_time(S, T)
    # A correct pair joins samples at most one sample spacing apart along the path
    # (the coarser of the two spacings, plus the warp's local speed-up of 1.5x).
    spacing = 1.5 * max(np.diff(s_src).max(), np.diff(s_tgt).max())
    gap = np.abs(s_src[found.source_index] - s_tgt[found.target_index])
    assert gap.max() <= spacing
    # One to one: no row twice, and pairs only where both logs cover the task.
    assert np.unique(found.source_index).size == len(found)
    assert np.unique(found.target_index).size == len(found)
    assert s_src[found.source_index].min() >= 0.1 - spacing
    assert 0.5 < found.fraction_source < 1.0
    assert np.all((found.confidence >= 0) & (found.confidence <= 1))


def test_path_cells_when_not_one_to_one():
    s_src, s_tgt = np.linspace(0, 1, 100), np.linspace(0, 1, 300)
    found = pair_by_time(_path(s_src), _path(s_tgt), max_offset=0.0, one_to_one=False)
    i, j = found.source_index, found.target_index
    # The cells of a warping path: from the first samples to the last, each step one row
    # of either log or both, never back, so every sample of both logs is on it.
    assert (i[0], j[0], i[-1], j[-1]) == (0, 0, 99, 299)
    di, dj = np.diff(i), np.diff(j)
    assert np.isin(di, (0, 1)).all() and np.isin(dj, (0, 1)).all() and (di + dj >= 1).all()
    assert found.fraction_target == 1.0 and found.fraction_source == 1.0
    # Both logs sample one curve: each target sample lies between two source samples
    # and the path pairs it with one of them, at most one source spacing (1/99) away.
    assert np.abs(s_src[i] - s_tgt[j]).max() <= 1 / 99


def test_a_corrupted_sample_gets_a_vanishing_confidence():
    # Both logs carry noise (1e-3), so the robust scale σ of the aligned distances is the
    # noise's; one target sample moved by 0.5 lies hundreds of σ from every source
    # sample. The path cells (one_to_one=False, no interpolation, which would drop the
    # kink) pair every target sample, so the corrupted one cannot escape by being left
    # out: its confidence exp(-d²/2σ²) must vanish (< 1e-6 needs only d > 5.3 σ).
    rng = np.random.default_rng(0)
    clean = _path(np.linspace(0, 1, 300))
    S = clean + rng.normal(scale=1e-3, size=clean.shape)
    T = clean + rng.normal(scale=1e-3, size=clean.shape)
    T[150] += 0.5
    found = pair_by_time(S, T, max_offset=0.0, one_to_one=False, interpolate=False, smooth=None)
    corrupted = found.target_index == 150
    assert corrupted.any() and found.confidence[corrupted].max() < 1e-6
    # The others agree as well as is typical: σ = 1.4826 x the median distance, so a pair
    # at the median distance has confidence exp(-1 / (2 x 1.4826²)) = 0.797.
    typical = np.exp(-0.5 / 1.4826**2)
    assert abs(np.median(found.confidence[~corrupted]) - typical) < 0.05


def test_bad_input():
    X = _path(np.linspace(0, 1, 10))
    with pytest.raises(ValueError, match="same columns"):
        pair_by_time(X, X[:, :1])
    with pytest.raises(ValueError, match="max_offset"):
        pair_by_time(X, X, max_offset=2.0)
    with pytest.raises(ValueError, match="max_cells"):
        pair_by_time(X, X, max_cells=50)
    bad = X.copy()
    bad[0, 0] = np.nan
    with pytest.raises(ValueError):
        pair_by_time(bad, X)


def test_low_memory_alignment_matches_the_full_one():
    S = _path(np.linspace(0, 1, 120))
    T = _path(np.linspace(0, 1, 150) ** 1.2)
    full = pair_by_time(S, T, max_offset=0.0)
    low = pair_by_time(S, T, max_offset=0.0, max_cells=100)
    assert low.info["low_memory"] and not full.info["low_memory"]
    np.testing.assert_array_equal(full.source_index, low.source_index)
    np.testing.assert_array_equal(full.target_index, low.target_index)


def test_nearest_on_path_pairs_the_sparser_log_with_its_nearest_sample():
    # Source at 1x, target at 1.3x the rate over the same stretch, at constant speed: the
    # refined partner of each source sample is the target sample nearest in time, so the
    # gap is at most half a target spacing (plus rounding); the mutual-best cells of the
    # path only promise a whole spacing.
    s_src = np.linspace(0.0, 1.0, 300)
    s_tgt = np.linspace(0.0, 1.0, 390)
    S, T = _path(s_src), _path(s_tgt)
    found = pair_by_time(S, T, max_offset=0.0)
    half = 0.5 * (s_tgt[1] - s_tgt[0])
    gap = np.abs(s_src[found.source_index] - s_tgt[found.target_index])
    assert gap.max() <= half * (1 + 1e-9)
    nearest = np.abs(s_tgt[None, :] - s_src[found.source_index, None]).argmin(axis=1)
    np.testing.assert_array_equal(found.target_index, nearest)
    # Every source sample finds a partner (the target is denser everywhere), one to one.
    assert found.fraction_source == 1.0
    assert np.unique(found.target_index).size == len(found)
    mutual = pair_by_time(S, T, max_offset=0.0, refine=False)
    assert len(found) >= len(mutual)


def test_nearest_on_path_when_the_source_is_the_denser_log():
    s_src = np.linspace(0.0, 1.0, 390)
    s_tgt = np.linspace(0.0, 1.0, 300)
    found = pair_by_time(_path(s_src), _path(s_tgt), max_offset=0.0)
    gap = np.abs(s_src[found.source_index] - s_tgt[found.target_index])
    assert gap.max() <= 0.5 * (s_src[1] - s_src[0]) * (1 + 1e-9)
    assert found.fraction_target == 1.0
    assert np.all(np.diff(found.source_index) > 0)
    with pytest.raises(TypeError, match="refine"):
        pair_by_time(_path(s_src), _path(s_tgt), refine="yes")
    with pytest.raises(ValueError, match="reach"):
        pair_by_time(_path(s_src), _path(s_tgt), reach=-1)


# -- sub-sample alignment (interpolate=True) ---------------------------------------------------
#
# Planted fractional positions are recovered to a tolerance derived from the interpolation
# error. The interpolant is a polynomial through 6 consecutive rows (interpolate_rows); its
# error at x is |g⁽⁶⁾(ξ)| / 6! · |∏(x - x_m)| (Lagrange remainder), the product at most 17 on
# any stencil holding the interval (row units), and Cauchy's estimate bounds the derivative of
# the analytic log g: |g⁽⁶⁾| <= 6! max_{|z - τ| = r} |g(z)| / r⁶. With ε that bound (in the
# scaled signal pair_by_time compares), the point found lies within 2ε of the true one, so
# along a curve of speed >= v_min a row, the position is within 2 ε / v_min rows (plus the
# rounding of the polynomial's evaluation).


def _scaled(S, T):
    both = np.vstack([S, T])
    scale = both.std(axis=0)
    return both.mean(axis=0), np.maximum(scale, 0.1 * scale.max())


def _interpolation_bound(g, tau, h, mean, scale):
    """Cauchy/Lagrange bound on the interpolation error of rows g(tau_j), spacing h in tau."""
    best = np.inf
    for r in (0.05, 0.1, 0.2, 0.3, 0.5, 1.0):
        z = tau[:, None] + r * np.exp(1j * np.linspace(0, 2 * np.pi, 64, endpoint=False))
        vals = (g(z.ravel()) - mean) / scale  # complex rows, scaled as pair_by_time does
        m_r = float(np.abs(vals).max()) * 1.05  # 64 points a circle: a 5 % margin on the max
        best = min(best, 17.0 * m_r * (h / r) ** 6)
    return best


def _speed(g, tau, h, mean, scale):
    d = 1e-6
    return float(np.linalg.norm((g(tau + d) - g(tau - d)) / (2 * d) / scale, axis=1).min() * h)


def _rounding(scale_rows):
    # Evaluating the stencil's polynomial: at most eps x sum_p |x^p| |V^-1|_p x max|value|.
    from local_procrustes.correspondence._interpolation import _VANDERMONDE_INV, NODES

    x = np.linspace(0, NODES - 1, 200)[:, None] ** np.arange(NODES)
    lebesgue = float((np.abs(x) @ np.abs(_VANDERMONDE_INV)).sum(axis=1).max())
    return 8 * np.finfo(float).eps * lebesgue * scale_rows


def _path_c(s):
    return np.column_stack([np.cos(3 * s) + 2 * s, np.sin(5 * s) + s])


def test_planted_sub_sample_shift_and_rate_are_recovered():
    # Target rows at s = (j + 0.37) h_t (a sub-sample shift) and 1.3x the source's rate.
    n_t, shift = 390, 0.37
    h_t = 1.0 / (n_t + 1)
    s_tgt = (np.arange(n_t) + shift) * h_t
    s_src = np.linspace(s_tgt[0], s_tgt[-1], 300)
    S, T = _path_c(s_src), _path_c(s_tgt)
    found = pair_by_time(S, T, max_offset=0.0)
    assert found.interpolated and len(found) == 300
    np.testing.assert_array_equal(found.source_position, found.source_index)
    truth = s_src[found.source_index] / h_t - shift
    mean, scale = _scaled(S, T)
    eps = _interpolation_bound(_path_c, s_tgt, h_t, mean, scale)
    v_min = _speed(_path_c, s_tgt, h_t, mean, scale)
    tol = 2 * (eps + _rounding(np.abs((T - mean) / scale).max())) / v_min
    err = np.abs(found.target_position - truth)
    assert err.max() <= tol
    # The whole-row pairs are up to half a row off: the gain is real, not rounding.
    assert np.abs(found.target_index - truth).max() > 0.4
    assert np.all(np.abs(found.target_position - found.target_index) <= 1.0)
    # take() reads every column at the positions: a column the pairing never saw (a
    # nonlinear function of the task, |h'| <= 3 a unit of s) is the true one within its own
    # interpolation bound plus the position error times its slope.
    extra = lambda s: np.column_stack([np.exp(s) * np.sin(2 * s)])  # noqa: E731
    Xt = np.hstack([T, extra(s_tgt)])
    _, rows = found.take(S, Xt)
    want = extra(s_src[found.source_index])[:, 0]
    bound_extra = _interpolation_bound(extra, s_tgt, h_t, 0.0, 1.0) + 3 * tol * h_t
    assert np.abs(rows[:, 2] - want).max() <= bound_extra + _rounding(3.0)
    _, whole = found.take(S, Xt, interpolate=False)
    assert np.abs(whole[:, 2] - want).max() > 100 * bound_extra


def test_planted_smooth_time_warp_is_recovered():
    # The target runs at a varying speed s = τ + b sin(2πτ) (monotone: 2πb < 1).
    b, n_t = 0.08, 420
    h = 1.0 / (n_t - 1)
    tau = np.arange(n_t) * h
    warp = lambda t: t + b * np.sin(2 * np.pi * t)  # noqa: E731
    g = lambda t: _path_c(warp(t))  # noqa: E731
    s_src = np.linspace(0.0, 1.0, 300)
    S, T = _path_c(s_src), g(tau)
    found = pair_by_time(S, T, max_offset=0.0)
    # Where the target runs 1.5x faster it is locally the sparser log: one to one drops a few.
    assert len(found) >= 290 and found.info["kinked_pairs"] == 0
    # True position: invert the warp (Newton, to machine precision).
    t = s_src[found.source_index].copy()
    for _ in range(40):
        t -= (warp(t) - s_src[found.source_index]) / (1 + 2 * np.pi * b * np.cos(2 * np.pi * t))
    truth = t / h
    mean, scale = _scaled(S, T)
    eps = _interpolation_bound(g, tau, h, mean, scale)
    tol = 2 * (eps + _rounding(np.abs((T - mean) / scale).max())) / _speed(g, tau, h, mean, scale)
    assert np.abs(found.target_position - truth).max() <= tol
    assert np.abs(found.target_index - truth).max() > 0.3


def test_pause_kinks_are_dropped_and_the_rest_recovered():
    # Constant speed with a pause whose start and end fall between samples (half a step in
    # and out, as a trapezoid-integrated speed gives): no 6-row stencil is smooth there.
    n_t = 400
    step = np.ones(n_t - 1)
    step[150:200] = 0.0
    step[149] = step[200] = 0.5
    s_tgt = np.concatenate([[0.0], np.cumsum(step)]) / step.sum()
    h = 1.0 / step.sum()  # spacing in s where the target moves
    s_src = np.linspace(0.0, 1.0, 250)
    S, T = _path_c(s_src), _path_c(s_tgt)
    found = pair_by_time(S, T, max_offset=0.0)
    kept = pair_by_time(S, T, max_offset=0.0, drop_kinks=False)
    assert (
        1 <= found.info["kinked_pairs"] <= 4
        and len(kept) == len(found) + found.info["kinked_pairs"]
    )
    mean, scale = _scaled(S, T)
    eps = _interpolation_bound(_path_c, s_tgt, h, mean, scale)
    tol_x = 2 * (eps + _rounding(np.abs((T - mean) / scale).max()))
    # Every kept pair's interpolated target row is the true point within the bound (scaled).
    _, rows = found.take(S, T)
    err = np.linalg.norm((rows - S[found.source_index]) / scale, axis=1)
    assert err.max() <= tol_x
    # The dropped ones were off by far more (a kink: O(h^2)), and still inside the log.
    _, rows_k = kept.take(S, T)
    err_k = np.linalg.norm((rows_k - S[kept.source_index]) / scale, axis=1)
    assert err_k.max() > 100 * tol_x
    assert np.all((kept.target_position >= 0) & (kept.target_position <= n_t - 1))


def test_denser_source_gets_the_fractional_position():
    s_src = np.linspace(0.0, 1.0, 390)
    s_tgt = np.linspace(0.0, 1.0, 300)
    found = pair_by_time(_path_c(s_src), _path_c(s_tgt), max_offset=0.0)
    np.testing.assert_array_equal(found.target_position, found.target_index)
    truth = s_tgt[found.target_index] * 389
    assert np.abs(found.source_position - truth).max() < 1e-6  # ~1e-10 by the bound above
    assert np.abs(found.source_index - truth).max() > 0.3


def test_interpolate_false_keeps_whole_rows():
    S = _path_c(np.linspace(0, 1, 100))
    T = _path_c(np.linspace(0, 1, 130))
    found = pair_by_time(S, T, max_offset=0.0, interpolate=False)
    assert not found.interpolated and found.target_position is None
    assert found.table_columns == ["source_row", "target_row", "confidence"]
    _, b = found.take(S, T)
    np.testing.assert_array_equal(b, T[found.target_index])
    with pytest.raises(TypeError, match="interpolate"):
        pair_by_time(S, T, interpolate=1)
    with pytest.raises(TypeError, match="drop_kinks"):
        pair_by_time(S, T, drop_kinks="no")


# -- smoothing of the alignment signals (smooth='auto') -----------------------------------------
#
# With white noise σ a sample (per column, in the scaled signal pair_by_time compares) and a
# log moving v a sample, a matched position is off by the tangential noise of both signals over
# v (first order). A local cubic over w rows (Savitzky–Golay) leaves the noise variance
# σ² c₀(w), c₀ its centre weight (2.25/w for large w), so along the unit tangent u the position
# error of a pair has variance Σ_c u_c² σ_c² (c₀(w_source,c) + c₀(w_target,c)) / v_t² in
# target rows. The tolerance is 1.5 times that prediction (the smoother's bias and the noise
# estimate; measured 0.93–1.15 of it over 12 draws at two noise levels); without smoothing
# (c₀ = 1) the same logs miss it by more than 1.8x.


def _warped_noisy_logs(sigma, seed):
    rng = np.random.default_rng(seed)
    b, n_s, n_t = 0.08, 800, 1000
    warp = lambda t: t + b * np.sin(2 * np.pi * t)  # noqa: E731
    s_src = np.linspace(0.0, 1.0, n_s)
    S = _path_c(s_src) + rng.normal(scale=sigma, size=(n_s, 2))
    T = _path_c(warp(np.linspace(0.0, 1.0, n_t))) + rng.normal(scale=sigma, size=(n_t, 2))
    return S, T, s_src, warp, b, n_t


def _position_error_and_prediction(found, S, T, sigma, s_src, warp, b, n_t):
    from scipy.signal import savgol_coeffs

    s = s_src[found.source_index]
    t = s.copy()
    for _ in range(40):  # the true target time of each source sample (Newton on the warp)
        t -= (warp(t) - s) / (1 + 2 * np.pi * b * np.cos(2 * np.pi * t))
    err = found.target_position - t * (n_t - 1)
    _, scale = _scaled(S, T)
    d = 1e-6
    tangent = (_path_c(s + d) - _path_c(s - d)) / (2 * d) / scale
    speed = np.linalg.norm(tangent, axis=1)
    v_t = speed * (1 + 2 * np.pi * b * np.cos(2 * np.pi * t)) / (n_t - 1)  # a target row
    u = tangent / speed[:, None]

    def c0(w):
        return 1.0 if w == 1 else float(savgol_coeffs(w, 3)[w // 2])

    windows = found.info["smooth_windows"]
    var = sum(
        u[:, c] ** 2
        * (sigma / scale[c]) ** 2
        * (c0(windows["source"][c]) + c0(windows["target"][c]))
        for c in range(2)
    )
    return float(np.sqrt(np.mean(err**2))), float(np.sqrt(np.mean(var / v_t**2)))


@pytest.mark.parametrize("seed", [0, 1])
def test_noisy_time_warp_is_recovered_better_with_adaptive_smoothing(seed):
    # Noise 2.5x the motion of a sample: DTW on the raw signals aligns to the noise.
    sigma = 0.0015
    S, T, s_src, warp, b, n_t = _warped_noisy_logs(sigma, seed)
    auto = pair_by_time(S, T, max_offset=0.0)
    raw = pair_by_time(S, T, max_offset=0.0, smooth=None)
    windows = auto.info["smooth_windows"]
    assert max(windows["source"]) > 1 and max(windows["target"]) > 1
    assert raw.info["smooth_windows"] == {"source": [1, 1], "target": [1, 1]}
    rms, predicted = _position_error_and_prediction(auto, S, T, sigma, s_src, warp, b, n_t)
    assert rms <= 1.5 * predicted
    rms_raw, _ = _position_error_and_prediction(raw, S, T, sigma, s_src, warp, b, n_t)
    assert rms_raw > 1.8 * 1.5 * predicted
    # More pairs survive one to one, and rows are still read from the raw logs.
    assert len(auto) > len(raw)
    _, rows = auto.take(S, T)
    from local_procrustes.correspondence import interpolate_rows

    np.testing.assert_array_equal(rows, interpolate_rows(T, auto.target_position))


def test_noise_free_and_low_noise_logs_are_not_smoothed():
    S, T, *_ = _warped_noisy_logs(0.0, 0)
    auto = pair_by_time(S, T, max_offset=0.0)
    raw = pair_by_time(S, T, max_offset=0.0, smooth=None)
    assert auto.info["smooth_windows"] == {"source": [1, 1], "target": [1, 1]}
    np.testing.assert_array_equal(auto.target_position, raw.target_position)
    np.testing.assert_array_equal(auto.confidence, raw.confidence)
    # Noise a tenth of the motion of a sample: samples are ordered by the motion, left alone.
    S, T, *_ = _warped_noisy_logs(0.00006, 0)
    assert pair_by_time(S, T, max_offset=0.0).info["smooth_windows"]["target"] == [1, 1]


def test_fixed_smoothing_window_and_bad_values():
    S = _path_c(np.linspace(0, 1, 100))
    T = _path_c(np.linspace(0, 1, 130))
    found = pair_by_time(S, T, max_offset=0.0, smooth=15)
    assert found.info["smooth_windows"] == {"source": [15, 15], "target": [15, 15]}
    assert pair_by_time(S, T, smooth=1).info["smooth_windows"]["source"] == [1, 1]
    assert pair_by_time(S[:9], T, smooth=15).info["smooth_windows"]["source"] == [9, 9]
    for bad in ("yes", 4, 3, 0):
        with pytest.raises(ValueError, match="smooth"):
            pair_by_time(S, T, smooth=bad)
    for bad in (2.5, True):
        with pytest.raises(TypeError, match="smooth"):
            pair_by_time(S, T, smooth=bad)


def test_cli_smooth_option(tmp_path, capsys):
    # lpa pair --by time --smooth: the same choices; a bad one is exit 2, nothing written.
    from local_procrustes.cli import main
    from local_procrustes.io import write_table

    write_table(tmp_path / "a.csv", _path_c(np.linspace(0, 1, 80)), ["x", "y"])
    write_table(tmp_path / "b.csv", _path_c(np.linspace(0, 1, 100) ** 1.2), ["x", "y"])
    out = tmp_path / "p.csv"
    argv = ["pair", str(tmp_path / "a.csv"), str(tmp_path / "b.csv"), "--by", "time"]
    for value in ("auto", "none", "9"):
        assert main([*argv, "--smooth", value, "-o", str(out)]) == 0
    out.unlink()
    for value in ("4", "lots"):
        assert main([*argv, "--smooth", value, "-o", str(out)]) == 2
        err = capsys.readouterr().err
        assert err.startswith("lpa pair: ") and "smooth must be" in err and not out.exists()


def test_without_dtaidistance_the_error_names_the_extra(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "dtaidistance", None)  # `import dtaidistance` fails
    signal = np.linspace(0, 1, 20)[:, None]
    with pytest.raises(ImportError, match=r"optional extra 'correspondence': pip install"):
        pair_by_time(signal, signal)
