"""Closed-loop use of a learned inverse-dynamics model: tracking a joint trajectory.

:func:`simulate_tracking` runs a controller on an
:class:`~local_procrustes.robots.dynamics.ArmDynamics` (the true arm: rigid body,
payload, armature, friction) integrated with Pinocchio's forward dynamics (ABA):

* ``'feedforward'`` (default): ``tau = f(q_r, qd_r, qdd_r) + Kp (q_r - q) + Kd (qd_r - qd)``,
  the model's torques along the reference (one batch prediction) plus PD;
* ``'computed_torque'``: ``tau = f(q, qd, qdd_r + Kp (q_r - q) + Kd (qd_r - qd))``, the
  model evaluated at the measured state every control period.

Torques are held over a control period (zero-order hold) and the arm is
integrated with semi-implicit Euler over `substeps` sub-steps per period.
The PD gains default to a low bandwidth (``omega = 2 pi * 2 Hz``, critical
damping, scaled by the diagonal of the arm's true inertia at its nominal
posture) so that the tracking error measures the model, not the feedback.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ._validation import check_choice, check_int, check_real
from .excitation import Trajectory
from .robots.dynamics import ArmDynamics

__all__ = ["TrackingResult", "default_gains", "simulate_tracking"]


class TrackingResult(NamedTuple):
    """What a tracking run did."""

    q: np.ndarray
    """Joint positions at the reference's samples, shape (T, n_joints)."""
    qd: np.ndarray
    tau: np.ndarray
    """Commanded torques, one per control period."""
    joint_rmse: float
    """RMS over time and joints of ``q - q_ref`` (rad)."""
    task_rmse: float
    """RMS over time of the tip's position error (m)."""
    joint_max: float
    """Largest absolute joint error (rad)."""
    diverged_at: int = -1
    """First sample whose state is not finite (the model drove the arm unstable; the
    errors are then ``inf`` and the states from there on NaN), -1 if none."""


def default_gains(arm: ArmDynamics, bandwidth_hz: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """PD gains ``Kp = m w^2``, ``Kd = 2 m w`` with ``m`` the diagonal of ``M(home)``."""
    check_real(bandwidth_hz, "bandwidth_hz", low=0.0, low_inclusive=False)
    m = np.diag(arm.mass_matrix(arm.home))
    w = 2 * math.pi * bandwidth_hz
    return m * w**2, 2 * m * w


def _predict(model, X: np.ndarray, n: int) -> np.ndarray:
    out = model.predict(X) if hasattr(model, "predict") else model(X)
    out = np.asarray(out, dtype=np.float64).reshape(len(X), -1)
    if out.shape[1] != n:
        raise ValueError(f"the model predicts {out.shape[1]} torques; the arm has {n} joints.")
    return out


def simulate_tracking(
    arm: ArmDynamics,
    reference: Trajectory,
    model,
    *,
    mode: str = "feedforward",
    kp=None,
    kd=None,
    substeps: int = 4,
) -> TrackingResult:
    """Track `reference` on the true arm with a controller built on `model`.

    Parameters
    ----------
    arm : ArmDynamics
        The arm simulated (its unmodelled effects included).
    reference : Trajectory
        Desired ``q, qd, qdd`` at the control rate (``reference.t`` evenly spaced).
    model : estimator with ``predict`` or callable
        Inverse dynamics on rows ``[q, qd, qdd]`` -> torques.
    mode : {'feedforward', 'computed_torque'}, default='feedforward'
    kp, kd : float or array of shape (n_joints,), optional
        PD gains; default :func:`default_gains`.
    substeps : int, default=4
        Semi-implicit Euler steps per control period.

    Returns
    -------
    TrackingResult
        The arm starts on the reference (``q_r(0), qd_r(0)``). A model whose
        torques drive the simulation to non-finite states (a learner far
        outside its data can predict torques the integrator cannot follow) is
        a result, not an error: ``diverged_at`` says where, and the errors
        are ``inf``.
    """
    check_choice(mode, "mode", ("feedforward", "computed_torque"))
    check_int(substeps, "substeps", low=1)
    n = arm.n_joints
    Q_r, V_r, A_r = (np.asarray(a, dtype=np.float64) for a in reference[1:4])
    if Q_r.ndim != 2 or Q_r.shape[1] != n or len(Q_r) < 2:
        raise ValueError(
            f"the reference must hold at least 2 samples of {n} joints; got {Q_r.shape}."
        )
    dt = float(reference.t[1] - reference.t[0])
    if dt <= 0:
        raise ValueError("reference times must increase.")
    gains = default_gains(arm) if kp is None or kd is None else None
    Kp = np.broadcast_to(np.asarray(kp if kp is not None else gains[0], dtype=np.float64), (n,))
    Kd = np.broadcast_to(np.asarray(kd if kd is not None else gains[1], dtype=np.float64), (n,))
    h = dt / substeps
    T = len(Q_r)
    Q, V, U = np.empty((T, n)), np.empty((T, n)), np.empty((T, n))
    q, qd = Q_r[0].copy(), V_r[0].copy()
    ff = _predict(model, np.hstack([Q_r, V_r, A_r]), n) if mode == "feedforward" else None
    Q[:], V[:], U[:] = np.nan, np.nan, np.nan  # what a diverged run never reaches stays NaN
    diverged_at = -1
    for i in range(T):
        Q[i], V[i] = q, qd
        e, ed = Q_r[i] - q, V_r[i] - qd
        if ff is not None:
            tau = ff[i] + Kp * e + Kd * ed
        else:
            tau = _predict(model, np.concatenate([q, qd, A_r[i] + Kp * e + Kd * ed])[None], n)[0]
        U[i] = tau
        if not np.isfinite(tau).all():
            diverged_at = i
            break
        with np.errstate(over="ignore", invalid="ignore"):
            for _ in range(substeps):
                qdd = arm.step_acceleration(q, qd, tau)
                qd = qd + h * qdd
                q = q + h * qd
        if i + 1 < T and not (np.isfinite(q).all() and np.isfinite(qd).all()):
            diverged_at = i + 1
            break
    if diverged_at >= 0:
        return TrackingResult(Q, V, U, math.inf, math.inf, math.inf, diverged_at)
    err = Q - Q_r
    x_err = arm.tip_position(Q) - arm.tip_position(Q_r)
    return TrackingResult(
        Q,
        V,
        U,
        float(np.sqrt(np.mean(err**2))),
        float(np.sqrt(np.mean(np.sum(x_err**2, axis=1)))),
        float(np.abs(err).max()),
    )
