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
    S = _path(np.linspace(0, 1, 100))
    T = _path(np.linspace(0, 1, 300))
    found = pair_by_time(S, T, max_offset=0.0, one_to_one=False)
    # Every target sample lies on the warping path: DTW aligns all samples of both logs.
    assert found.fraction_target == 1.0 and found.fraction_source == 1.0
    assert len(found) >= 300


def test_noise_lowers_confidence_of_outliers():
    S = _path(np.linspace(0, 1, 300))
    T = S.copy()
    T[150] += 0.5  # one corrupted sample
    found = pair_by_time(S, T, max_offset=0.0)
    k = np.flatnonzero(found.target_index == 150)
    assert k.size == 0 or found.confidence[k[0]] < 1e-6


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
