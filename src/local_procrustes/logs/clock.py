"""One clock for a log: segments at gaps, trimming, resampling at a rate or on another clock.

Joints are interpolated linearly and rotations by slerp, never extrapolated
and never across a gap: a gap longer than ``max_gap`` splits the log into
segments, and every resampled time lies inside one segment's span.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ._log import JointLog
from ._rotation import interp_linear, slerp

__all__ = ["default_max_gap", "resample", "split_segments", "trim"]

GAP_PERIODS = 4.0  # a gap of more than this many median sample periods splits the log


def default_max_gap(log: JointLog) -> float:
    """``GAP_PERIODS`` times the median sample period (within segments)."""
    dt = np.diff(log.times)
    dt = dt[(np.diff(log.segments) == 0) & (dt > 0)]
    return float(GAP_PERIODS * np.median(dt)) if len(dt) else np.inf


def split_segments(log: JointLog, max_gap: float | None = None) -> JointLog:
    """Start a new segment wherever consecutive stamps are more than `max_gap` seconds apart.

    Existing segments (episodes) stay apart; ids are renumbered 0, 1, ... in order.
    """
    if len(log) < 2:
        return log
    gap = default_max_gap(log) if max_gap is None else float(max_gap)
    if not gap > 0:
        raise ValueError(f"max_gap={max_gap}: expected a positive number of seconds")
    new = np.zeros(len(log), dtype=bool)
    new[1:] = (np.diff(log.times) > gap) | (np.diff(log.segments) != 0)
    stats = {**log.stats, "gaps": int(np.count_nonzero(new[1:] & (np.diff(log.segments) == 0)))}
    return replace(log, segments=np.cumsum(new).astype(np.int64), stats=stats)


def trim(log: JointLog, start: float | None = None, end: float | None = None) -> JointLog:
    """Rows with ``start <= time <= end`` (either bound optional)."""
    keep = np.ones(len(log), dtype=bool)
    if start is not None:
        keep &= log.times >= start
    if end is not None:
        keep &= log.times <= end
    if not keep.any():
        span = f"{log.times[0]:.9g}..{log.times[-1]:.9g}" if len(log) else "empty"
        raise ValueError(f"no row between start={start} and end={end}; the log spans {span}")
    return log.take(keep)


def _grid(t0: float, t1: float, rate: float) -> np.ndarray:
    # Multiples of the period, so that two logs resampled at one rate share their stamps.
    k0 = np.ceil(t0 * rate - 1e-9)
    k1 = np.floor(t1 * rate + 1e-9)
    return np.arange(k0, k1 + 1) / rate if k1 >= k0 else np.empty(0)


def resample(
    log: JointLog,
    *,
    rate: float | None = None,
    clock=None,
    max_gap: float | None = None,
) -> JointLog:
    """The log on a new clock: `rate` Hz, or the times of `clock`.

    Parameters
    ----------
    log : JointLog
    rate : float, optional
        Samples a second, on multiples of ``1 / rate`` inside each segment.
    clock : JointLog or array-like of float, optional
        Times to sample at (another log's times); those outside every segment
        are dropped, never extrapolated.
    max_gap : float, optional
        Seconds; longer gaps split the log first (see :func:`split_segments`).

    Returns
    -------
    JointLog
        With ``stats["resampled_from"]`` the number of rows before.
    """
    if (rate is None) == (clock is None):
        raise ValueError("give exactly one of rate= (Hz) and clock= (times or another log)")
    if rate is not None and not (np.isfinite(rate) and rate > 0):
        raise ValueError(f"rate={rate}: expected a positive number of samples a second")
    log = split_segments(log, max_gap)
    if clock is not None:
        query = np.asarray(clock.times if isinstance(clock, JointLog) else clock, np.float64)
        if query.ndim != 1 or not np.isfinite(query).all():
            raise ValueError("clock times must be a finite 1-D array of seconds")
        query = np.unique(query)
    parts = []
    for seg in np.unique(log.segments):
        rows = np.flatnonzero(log.segments == seg)
        t = log.times[rows]
        if rate is not None:
            q = _grid(t[0], t[-1], rate)
        else:
            q = query[(query >= t[0]) & (query <= t[-1])]
        if not len(q):
            continue
        pose = None
        if log.pose is not None:
            pose = np.hstack(
                [interp_linear(t, log.pose[rows, :3], q), slerp(t, log.pose[rows, 3:], q)]
            )
        parts.append(
            (
                q,
                interp_linear(t, log.positions[rows], q),
                interp_linear(t, log.velocities[rows], q),
                interp_linear(t, log.efforts[rows], q),
                np.full(len(q), seg, np.int64),
                pose,
            )
        )
    if not parts:
        raise ValueError("no resampled time falls inside the log's segments")
    cat = [np.concatenate(p) if p[0] is not None else None for p in zip(*parts, strict=True)]
    stats = {**log.stats, "resampled_from": len(log)}
    src = {**log.source, "clock": f"{rate} Hz" if rate is not None else "other clock"}
    return JointLog(
        times=cat[0],
        joint_names=log.joint_names,
        positions=cat[1],
        velocities=cat[2],
        efforts=cat[3],
        segments=cat[4],
        pose=cat[5],
        source=src,
        stats=stats,
    )
