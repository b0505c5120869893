"""Joint velocities and accelerations of a uniformly sampled log: a Savitzky-Golay differentiator.

A torque sensor logs ``tau``; identification needs ``[q, qd, qdd]`` at the same
times, and no log records ``qdd``. :func:`savgol_derivatives` fits, at every
sample, a polynomial of degree `order` to the `window` seconds of positions
around it (least squares; Savitzky & Golay 1964, SciPy's ``savgol_filter`` with
``deriv=1, 2`` and ``delta`` the period) and returns its derivatives there:

* exact on polynomials of degree <= `order` (the interior and, with SciPy's
  ``mode='interp'``, the first and last half-windows, where the polynomial fitted
  to the segment's first / last window is differentiated: no padding, no
  trimming);
* a white position noise of std ``s`` becomes a derivative noise of std
  ``s * noise_gain(...)`` (:func:`noise_gain`: the root of the sum of the
  filter's squared coefficients, ``delta`` included);
* applied segment by segment (:attr:`JointLog.segments`): no window reaches
  across a gap, and a segment shorter than the window is dropped with a
  :class:`~local_procrustes.logs.LogWarning` that says how many rows went.

Defaults (``window=0.2`` s, ``order=4``): the motion of an arm doing tasks or an
excitation trajectory lies below about 2 Hz (Fourier excitation trajectories use
0.1-0.5 Hz harmonics, Swevers et al. 1997; the study's task paths are slower).
At those settings the acceleration filter passes 0.5 / 1 / 2 Hz with gains
1.0000 / 0.9998 / 0.9967 of the exact ``(2 pi f)^2`` and 4 Hz with 0.954
(computed from ``scipy.signal.savgol_coeffs`` at 200 Hz; the gains depend on the
window in seconds, not on the rate), while the noise gains at 200 Hz are
6.6 s^-1 (velocity) and 351 s^-2 (acceleration): an encoder noise of 1e-5 rad
gives 3.5e-3 rad/s^2. A shorter window passes faster motion and amplifies noise
as ``window^-2.5`` for ``qdd``; an order below 4 makes the acceleration's bias at
1 Hz a few percent (0.97 at order 3).

Velocity: the log's own where it has one (a JointState's ``velocity`` field,
finite), otherwise the Savitzky-Golay derivative of the positions (counted
per joint in the result's ``stats``). Accelerations are always the second
derivative of the positions (a log's velocities are often the driver's own
finite differences, no better than the positions').

:func:`dynamics_table` turns a log into the rows ``[q, qd, qdd, tau]`` of an
inverse-dynamics model, named ``q_<joint>``, ``qd_<joint>``, ``qdd_<joint>``,
``tau_<joint>``.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import replace

import numpy as np

from ._log import JointLog
from .ros import LogWarning

__all__ = [
    "DEFAULT_ORDER",
    "DEFAULT_WINDOW",
    "DynamicsTable",
    "dynamics_names",
    "dynamics_table",
    "noise_gain",
    "savgol_derivatives",
    "window_samples",
]

DEFAULT_WINDOW = 0.2
"""Seconds of positions each derivative is fitted on (see the module)."""
DEFAULT_ORDER = 4
"""Degree of the local polynomial (see the module)."""
_UNIFORM_RTOL = 1e-3
"""Largest deviation of a step from the segment's median period, relative (float seconds at
today's epoch resolve 0.24 us: 5e-5 of a 200 Hz period)."""


def _check(window: float, order: int) -> tuple[float, int]:
    if isinstance(window, bool) or not isinstance(window, (int, float, np.number)):
        raise TypeError(f"window must be a number of seconds; got {window!r}.")
    if not (math.isfinite(window) and window > 0):
        raise ValueError(f"window must be a positive, finite number of seconds; got {window!r}.")
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)):
        raise TypeError(f"order must be an int (the polynomial's degree); got {order!r}.")
    if order < 2:
        raise ValueError(
            f"order must be at least 2 (accelerations are second derivatives); got {order}."
        )
    return float(window), int(order)


def window_samples(window: float, period: float, order: int = DEFAULT_ORDER) -> int:
    """The odd number of samples of `window` seconds at `period`, at least ``order + 1``.

    Raises
    ------
    ValueError
        When `window` holds fewer than ``order + 2`` samples (the polynomial would
        interpolate the samples and smooth nothing).
    """
    window, order = _check(window, order)
    if not (math.isfinite(period) and period > 0):
        raise ValueError(f"period must be a positive number of seconds; got {period!r}.")
    n = 2 * round(window / period / 2.0) + 1
    if n < order + 2:
        raise ValueError(
            f"window={window} s is {n} samples at {1 / period:.4g} Hz; a degree-{order} fit "
            f"needs at least {order + 2} to smooth: give a longer window or a lower order."
        )
    return n


def noise_gain(window: float, period: float, order: int = DEFAULT_ORDER, deriv: int = 2) -> float:
    """Std of the `deriv`-th derivative per unit std of white position noise (interior samples).

    ``sqrt(sum_k c_k^2)`` of the filter's coefficients ``c`` (``delta`` = `period`).
    """
    from scipy.signal import savgol_coeffs  # imported late: see savgol_derivatives

    n = window_samples(window, period, order)
    c = savgol_coeffs(n, order, deriv=deriv, delta=period, use="dot")
    return float(np.sqrt(np.sum(c**2)))


def _period(t: np.ndarray, seg) -> float:
    dt = np.diff(t)
    # The mean step: float epoch seconds resolve 0.24 us, so one step is off by up to 5e-5 of
    # a 200 Hz period, the mean over a segment by that over its length.
    period = float((t[-1] - t[0]) / (len(t) - 1))
    if not period > 0 or np.max(np.abs(dt - period)) > _UNIFORM_RTOL * period:
        raise ValueError(
            f"segment {seg} is not uniformly sampled (steps {dt.min():.6g}..{dt.max():.6g} s): "
            "resample the log first (read_log(..., rate=HZ), or --rate HZ)."
        )
    return period


def savgol_derivatives(
    log: JointLog, *, window: float = DEFAULT_WINDOW, order: int = DEFAULT_ORDER
) -> tuple[JointLog, np.ndarray]:
    """Velocities and accelerations of a uniformly sampled log, segment by segment.

    Parameters
    ----------
    log : JointLog
        Uniformly sampled within each segment (a log read with a rate, or
        :func:`~local_procrustes.logs.resample`), positions finite.
    window : float, default=0.2
        Seconds of samples each fit uses (rounded to an odd number of samples).
    order : int, default=4
        Degree of the fitted polynomial (>= 2).

    Returns
    -------
    log : JointLog
        The rows kept (segments shorter than the window dropped), its
        ``velocities`` the log's own where finite and differentiated elsewhere;
        ``stats`` gains ``derivative_window_samples`` (per kept segment),
        ``derivative_rows_dropped`` and ``velocity_differentiated`` (rows a joint).
    accelerations : ndarray of shape (n_kept, n_joints)

    Raises
    ------
    ValueError
        On bad parameters, a segment that is not uniformly sampled, positions
        that are not finite, or no segment as long as the window.
    """
    window, order = _check(window, order)
    if not np.all(np.isfinite(log.positions)):
        raise ValueError(
            "positions must be finite to differentiate: the log has NaN positions "
            f"({int(np.count_nonzero(~np.isfinite(log.positions)))} values)."
        )
    keep = np.zeros(len(log), dtype=bool)
    # scipy.signal costs ~1.2 s to import (its array-API backends); every `lpa` command
    # imports this package to read logs, and only differentiating needs it.
    from scipy.signal import savgol_filter

    vel = np.array(log.velocities, dtype=np.float64, copy=True)
    acc = np.full(log.positions.shape, np.nan)
    windows, dropped, short = [], 0, []
    for seg in np.unique(log.segments):
        rows = np.flatnonzero(log.segments == seg)
        if len(rows) < order + 2:
            dropped += len(rows)
            short.append(int(seg))
            continue
        period = _period(log.times[rows], seg)
        n = window_samples(window, period, order)
        if len(rows) < n:
            dropped += len(rows)
            short.append(int(seg))
            continue
        q = log.positions[rows]
        d1 = savgol_filter(q, n, order, deriv=1, delta=period, axis=0, mode="interp")
        acc[rows] = savgol_filter(q, n, order, deriv=2, delta=period, axis=0, mode="interp")
        v = vel[rows]
        vel[rows] = np.where(np.isfinite(v), v, d1)
        keep[rows] = True
        windows.append(n)
    if dropped:
        warnings.warn(
            f"{dropped} rows dropped: segment(s) {short} are shorter than the {window} s "
            f"differentiation window",
            LogWarning,
            stacklevel=2,
        )
    if not keep.any():
        raise ValueError(
            f"no segment of the log is as long as the {window} s differentiation window "
            f"({len(log)} rows in {log.n_segments} segment(s)): record longer or give a "
            "shorter window."
        )
    differentiated = (~np.isfinite(log.velocities[keep])).sum(axis=0)
    stats = {
        **log.stats,
        "derivative_window_samples": windows,
        "derivative_order": order,
        "derivative_rows_dropped": dropped,
        "velocity_differentiated": dict(
            zip(log.joint_names, (int(c) for c in differentiated), strict=True)
        ),
    }
    out = replace(log.take(keep), velocities=vel[keep], stats=stats)
    return out, acc[keep]


class DynamicsTable:
    """Rows ``[q, qd, qdd, tau]`` of a log, with their names, times and segments.

    Attributes
    ----------
    names : list of str
        ``q_<joint>..., qd_<joint>..., qdd_<joint>..., tau_<joint>...``.
    values : ndarray of shape (N, 4 * n_joints)
    times, segments : ndarray of shape (N,)
    joint_names : tuple of str
    stats : dict
        The log's stats and the differentiator's (see :func:`savgol_derivatives`).
    """

    def __init__(self, names, values, times, segments, joint_names, stats):
        self.names, self.values = list(names), values
        self.times, self.segments = times, segments
        self.joint_names, self.stats = tuple(joint_names), stats

    @property
    def n_joints(self) -> int:
        """Joints of the table."""
        return len(self.joint_names)

    @property
    def inputs(self) -> list[str]:
        """The names of ``[q, qd, qdd]``."""
        return self.names[: 3 * self.n_joints]

    @property
    def outputs(self) -> list[str]:
        """The names of ``tau``."""
        return self.names[3 * self.n_joints :]

    def X(self) -> np.ndarray:
        """``[q, qd, qdd]``, shape (N, 3 * n_joints)."""
        return self.values[:, : 3 * self.n_joints]

    def tau(self) -> np.ndarray:
        """Torques, shape (N, n_joints)."""
        return self.values[:, 3 * self.n_joints :]


def dynamics_names(joints) -> list[str]:
    """``q_<j>..., qd_<j>..., qdd_<j>..., tau_<j>...`` of joint names `joints`."""
    return [f"{p}_{j}" for p in ("q", "qd", "qdd", "tau") for j in joints]


def dynamics_table(
    log: JointLog, *, window: float = DEFAULT_WINDOW, order: int = DEFAULT_ORDER
) -> DynamicsTable:
    """The rows ``[q, qd, qdd] -> tau`` of a log, accelerations by :func:`savgol_derivatives`.

    Parameters
    ----------
    log : JointLog
        Uniformly sampled within each segment, with efforts (a JointState's
        ``effort`` field); rows where an effort is missing are dropped after
        differentiating (the positions around them still count).
    window, order
        The differentiator's (see :func:`savgol_derivatives`).

    Returns
    -------
    DynamicsTable

    Raises
    ------
    ValueError
        When the log has no efforts, or as :func:`savgol_derivatives`.
    """
    if len(log) == 0:
        raise ValueError("the log is empty: no rows to make a dynamics table of.")
    has_effort = np.isfinite(log.efforts)
    if not has_effort.any():
        raise ValueError(
            "the log has no efforts (the JointState messages' effort field is empty): "
            "a dynamics model needs measured joint torques."
        )
    missing = [j for j, ok in zip(log.joint_names, has_effort.any(axis=0), strict=True) if not ok]
    if missing:
        raise ValueError(f"the log has no effort for joint(s) {', '.join(missing)}.")
    kept, acc = savgol_derivatives(log, window=window, order=order)
    rows = np.isfinite(kept.efforts).all(axis=1)
    values = np.hstack([kept.positions, kept.velocities, acc, kept.efforts])[rows]
    stats = {**kept.stats, "rows_without_effort": int(np.count_nonzero(~rows))}
    return DynamicsTable(
        dynamics_names(log.joint_names),
        values,
        kept.times[rows],
        kept.segments[rows],
        log.joint_names,
        stats,
    )
