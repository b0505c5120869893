"""One clock: resampling at a rate or on another log, slerp, gaps, trimming."""

from __future__ import annotations

import numpy as np
import pytest

from local_procrustes.logs import JointLog, resample, split_segments, trim
from local_procrustes.logs._rotation import quat_from_matrix, slerp


def _log(t, q, pose=None, segments=None):
    t = np.asarray(t, float)
    q = np.asarray(q, float).reshape(len(t), -1)
    nan = np.full_like(q, np.nan)
    seg = np.zeros(len(t), int) if segments is None else np.asarray(segments)
    return JointLog(t, tuple(f"j{i}" for i in range(q.shape[1])), q, nan, nan.copy(), seg, pose)


def test_rate_on_multiples_of_the_period_never_extrapolated():
    t = np.array([0.013, 0.05, 0.1, 0.21, 0.3])
    log = _log(t, 2 * t + 1)
    out = resample(log, rate=20.0, max_gap=1.0)
    np.testing.assert_allclose(out.times, np.arange(1, 7) / 20.0, atol=1e-15)
    np.testing.assert_allclose(out.positions[:, 0], 2 * out.times + 1, atol=1e-14)
    assert np.isnan(out.velocities).all()
    assert out.stats["resampled_from"] == 5


def test_other_clock_drops_times_outside_and_in_gaps():
    log = _log([0, 1, 2, 10, 11], [0, 1, 2, 10, 11])
    clock = _log([-1, 0.5, 1.5, 5.0, 10.5, 12], np.zeros(6))
    out = resample(log, clock=clock, max_gap=2.0)
    np.testing.assert_array_equal(out.times, [0.5, 1.5, 10.5])
    np.testing.assert_array_equal(out.positions[:, 0], [0.5, 1.5, 10.5])
    np.testing.assert_array_equal(out.segments, [0, 0, 1])
    with pytest.raises(ValueError, match=r"exactly one of rate"):
        resample(log)


def test_default_gap_and_segments():
    t = np.concatenate([np.arange(10) * 0.01, 1 + np.arange(10) * 0.01])
    out = split_segments(_log(t, t))
    assert out.n_segments == 2 and out.stats["gaps"] == 1
    # Episodes stay apart even without a gap in time.
    eps = split_segments(_log(np.arange(4.0), np.arange(4.0), segments=[3, 3, 7, 7]), 10.0)
    np.testing.assert_array_equal(eps.segments, [0, 0, 1, 1])


def test_trim():
    log = _log(np.arange(10.0), np.arange(10.0))
    np.testing.assert_array_equal(trim(log, 2, 5).times, [2, 3, 4, 5])
    with pytest.raises(ValueError, match=r"the log spans 0..9"):
        trim(log, 20)


def test_slerp_exact_for_constant_rate_turns():
    """A rotation about a fixed axis at a constant rate is slerp's own path."""
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    tk = np.array([0.0, 1.0, 2.5])
    angle = lambda t: 0.4 + 0.9 * t  # noqa: E731
    quat = lambda t: np.column_stack(  # noqa: E731
        [np.outer(np.sin(angle(t) / 2), axis), np.cos(angle(t) / 2)]
    )
    tq = np.linspace(0, 2.5, 11)
    np.testing.assert_allclose(slerp(tk, quat(tk), tq), quat(tq), atol=1e-14)
    assert np.isnan(slerp(tk, quat(tk), np.array([2.6]))).all()
    pose = np.hstack([np.zeros((3, 3)), quat(tk)])
    out = resample(_log(tk, tk, pose=pose), clock=tq, max_gap=10.0)
    np.testing.assert_allclose(out.pose[:, 3:], quat(tq), atol=1e-14)


def test_quat_from_matrix_round_trip():
    rng = np.random.default_rng(0)
    q = rng.normal(size=(200, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q[q[:, 3] < 0] *= -1
    x, y, z, w = q.T
    R = np.stack(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    ).transpose(2, 0, 1)
    np.testing.assert_allclose(quat_from_matrix(R), q, atol=1e-12)
