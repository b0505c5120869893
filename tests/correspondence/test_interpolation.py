"""The interpolant of log rows at fractional positions (sub-sample pairs)."""

import numpy as np
import pytest

from local_procrustes.correspondence import interpolate_rows


def test_polynomials_up_to_degree_five_are_reproduced():
    # A polynomial through 6 rows reproduces any quintic in the row index exactly, so the
    # error is rounding only (values up to ~1e3 here: 1e-9 is ~1e4 ulps of margin).
    rows = np.arange(30.0)
    X = np.column_stack([rows**5 / 2e4 - rows**2, 3 * rows - 7, np.full(30, 2.5)])
    u = np.linspace(0.0, 29.0, 301)
    want = np.column_stack([u**5 / 2e4 - u**2, 3 * u - 7, np.full(u.size, 2.5)])
    np.testing.assert_allclose(interpolate_rows(X, u), want, rtol=0, atol=1e-9)
    # Whole positions are the logged rows bit for bit.
    np.testing.assert_array_equal(interpolate_rows(X, [0, 7, 29]), X[[0, 7, 29]])


def test_stencil_stays_on_the_smooth_side_of_a_kink():
    # A ramp that stops (a pause): every interval has a stencil lying on one piece, so the
    # linear ramp and the flat pause are both reproduced exactly; a centred stencil across
    # the kink would be off by O(1) x the ramp's step there.
    rows = np.arange(40.0)
    ramp = np.minimum(rows, 20.0)[:, None]
    u = np.linspace(0.0, 39.0, 391)
    np.testing.assert_allclose(interpolate_rows(ramp, u)[:, 0], np.minimum(u, 20.0), atol=1e-10)


def test_short_logs_are_interpolated_linearly_and_bad_positions_rejected():
    X = np.array([[0.0, 1.0], [2.0, 3.0], [4.0, 7.0]])
    np.testing.assert_allclose(interpolate_rows(X, [0.5, 1.25]), [[1.0, 2.0], [2.5, 4.0]])
    np.testing.assert_array_equal(interpolate_rows(X[:1], [0.0]), X[:1])
    for bad in ([-0.1], [2.01], [np.nan]):
        with pytest.raises(ValueError, match="within the 3 rows"):
            interpolate_rows(X, bad)


def test_noisy_log_is_read_on_centred_stencils():
    # On white noise every stencil's fifth difference has one distribution, so the plain ENO
    # choice is random, and a stencil with the interval at its end multiplies the noise
    # variance of a mid-interval row by sum_m L_m(x)^2 = 2.52 (Lagrange weights; the centred
    # stencil 0.706 = 46 259 / 65 536). With the centred stencil wherever it is no rougher than
    # 10x the median (all but a few rows), the variance is 0.706 within the scatter of its
    # estimate over 2 x 3000 rows (neighbours share stencils: a few % relative); the plain
    # choice gives 1.18 on these logs.
    rng = np.random.default_rng(0)
    n = 3000
    smooth = np.column_stack([np.sin(np.linspace(0, 3, n)), np.cos(np.linspace(0, 2, n))])
    noise = rng.normal(scale=1e-3, size=(n, 2))
    u = np.arange(5, n - 6) + 0.5
    truth = np.column_stack([np.sin(3 * u / (n - 1)), np.cos(2 * u / (n - 1))])
    err = interpolate_rows(smooth + noise, u) - truth
    ratio = float(np.mean(err**2)) / 1e-6
    assert abs(ratio - 46259 / 65536) <= 0.1
