"""Dynamics data of real arms: excitation trajectories, tracked task paths, rows of torques.

Two kinds of motion, both sampled at ``rate`` Hz (100 Hz or faster):

* :func:`fourier_excitation`: a finite Fourier series in every joint (the
  system-identification standard, Swevers et al., IEEE T-RA 13(5), 1997),
  ``q_j(t) = c_j + sum_l [a_jl sin(l w t) - b_jl cos(l w t)] / (l w)``,
  with its exact derivatives, scaled per joint to stay within a box of
  half-width ``half_width`` around the arm's nominal posture (and its joint
  limits) and below velocity and acceleration bounds;
* :func:`task_paths` and :func:`track_path`: smooth closed end-effector paths
  (displacements from the arm's nominal tip position), tracked by an arm
  through position inverse kinematics with a posture task in the null space,
  velocities and accelerations by second-order finite differences. This is
  the protocol of Makondo et al., ICRA 2018 ("Accelerating model learning with
  inter-robot knowledge transfer"): both robots track the *same* task-space
  paths and rows are paired by time step (:func:`paired_rows`).

:func:`dynamics_rows` turns a trajectory into rows ``[q, qd, qdd, tau]`` with
the arm's true inverse dynamics (and, by default, torque-sensor noise).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ._validation import as_2d_float, check_int, check_real
from .robots.dynamics import ArmDynamics

__all__ = [
    "Trajectory",
    "dynamics_rows",
    "fourier_excitation",
    "paired_rows",
    "split_rows",
    "task_paths",
    "track_path",
    "tracked_rows",
]


class Trajectory(NamedTuple):
    """A joint trajectory sampled at a fixed rate."""

    t: np.ndarray
    """Times (s), shape (T,)."""
    q: np.ndarray
    """Joint positions (rad), shape (T, n_joints)."""
    qd: np.ndarray
    """Joint velocities (rad/s)."""
    qdd: np.ndarray
    """Joint accelerations (rad/s^2)."""
    x: np.ndarray
    """Tip positions (m), shape (T, 3): the desired path of a tracked trajectory."""
    ok: bool
    """False when inverse kinematics missed the path or left the joint limits."""


def _seed_sequence(random_state) -> np.random.SeedSequence:
    if isinstance(random_state, np.random.SeedSequence):
        return random_state
    if isinstance(random_state, np.random.Generator):
        return np.random.SeedSequence(int(random_state.integers(2**63)))
    return np.random.SeedSequence(random_state)


def _check_rate(duration: float, rate: float) -> int:
    check_real(duration, "duration", low=0.0, low_inclusive=False)
    check_real(rate, "rate", low=0.0, low_inclusive=False)
    n = round(duration * rate)
    if n < 3:
        raise ValueError(f"duration * rate must give at least 3 samples; got {n}.")
    return n


def fourier_excitation(
    arm: ArmDynamics,
    *,
    duration: float = 10.0,
    rate: float = 100.0,
    n_harmonics: int = 5,
    base_frequency: float = 0.1,
    half_width: float = 0.6,
    max_velocity: float = 1.0,
    max_acceleration: float = 3.0,
    center=None,
    random_state=None,
) -> Trajectory:
    """A finite-Fourier-series excitation trajectory of every joint, within limits.

    Parameters
    ----------
    arm : ArmDynamics
    duration : float, default=10.0
        Seconds sampled (one period is ``1 / base_frequency``).
    rate : float, default=100.0
        Samples per second.
    n_harmonics : int, default=5
    base_frequency : float, default=0.1
        Fundamental frequency (Hz).
    half_width : float, default=0.6
        Every joint stays within this many rad of `center`.
    max_velocity, max_acceleration : float, default=1.0, 3.0
        Bounds (rad/s, rad/s^2) on every joint, also capped at the URDF's velocity limits.
    center : array-like of shape (n_joints,), optional
        Centre of the motion; default the arm's nominal posture. Moved inwards
        where the box would cross a joint limit.
    random_state : int, Generator or None
        Seed of the Fourier coefficients.

    Returns
    -------
    Trajectory
        Exact derivatives; ``x`` is the tip's path.
    """
    n_t = _check_rate(duration, rate)
    check_int(n_harmonics, "n_harmonics", low=1)
    for name, value in (
        ("base_frequency", base_frequency),
        ("half_width", half_width),
        ("max_velocity", max_velocity),
        ("max_acceleration", max_acceleration),
    ):
        check_real(value, name, low=0.0, low_inclusive=False)
    n = arm.n_joints
    c = arm.home.copy() if center is None else np.asarray(center, dtype=np.float64).copy()
    if c.shape != (n,):
        raise ValueError(f"center must hold {n} joint angles; got {center!r}.")
    half = np.minimum(half_width, (arm.upper - arm.lower) / 2 * 0.95)
    c = np.clip(c, arm.lower + half, arm.upper - half)
    rng = np.random.default_rng(random_state)
    a = rng.uniform(-1, 1, (n, n_harmonics))
    b = rng.uniform(-1, 1, (n, n_harmonics))
    t = np.arange(n_t) / rate
    w = 2 * math.pi * base_frequency
    lw = w * np.arange(1, n_harmonics + 1)  # (L,)
    phase = np.outer(t, lw)  # (T, L)
    sin, cos = np.sin(phase), np.cos(phase)
    q0 = (sin @ (a / lw).T) - (cos @ (b / lw).T)  # (T, n)
    qd0 = cos @ a.T + sin @ b.T
    qdd0 = -sin @ (a * lw).T + cos @ (b * lw).T
    # Centre the position part over one full period, then scale every joint to its bounds.
    period = np.arange(round(rate / base_frequency)) / rate
    ph = np.outer(period, lw)
    offset = ((np.sin(ph) @ (a / lw).T) - (np.cos(ph) @ (b / lw).T)).mean(axis=0)
    q0 = q0 - offset
    vmax = np.minimum(max_velocity, arm.velocity_limit)
    scale = np.min(
        np.stack(
            [
                half / np.abs(q0).max(axis=0),
                vmax / np.abs(qd0).max(axis=0),
                max_acceleration / np.abs(qdd0).max(axis=0),
            ]
        ),
        axis=0,
    )
    q = c + q0 * scale
    qd, qdd = qd0 * scale, qdd0 * scale
    ok = bool(np.all(q >= arm.lower) and np.all(q <= arm.upper))
    return Trajectory(t, q, qd, qdd, arm.tip_position(q), ok)


def task_paths(
    n_paths: int,
    *,
    duration: float = 10.0,
    rate: float = 100.0,
    amplitude: float = 0.15,
    rotation_amplitude: float = 0.5,
    n_harmonics: int = 3,
    random_state=None,
) -> np.ndarray:
    """Smooth closed end-effector paths: tip displacements (m) and tool rotations (rad).

    Each of the six coordinates (``dx, dy, dz`` from the starting tip position
    and a rotation vector ``r`` of the tool, applied in the tool's starting
    frame) is a Fourier series of `n_harmonics` harmonics of ``1 / duration``
    Hz with random amplitudes (falling as ``1/l``) and phases, shifted to start
    at 0; the largest displacement is `amplitude` and the largest rotation
    `rotation_amplitude`. A path closes on itself at ``t = duration``. The
    rotations make every joint move, the wrist's included (a position task
    alone leaves a UR's last joint still).

    Returns
    -------
    ndarray of shape (n_paths, round(duration * rate), 6)
    """
    check_int(n_paths, "n_paths", low=1)
    check_int(n_harmonics, "n_harmonics", low=1)
    check_real(amplitude, "amplitude", low=0.0, low_inclusive=False)
    check_real(rotation_amplitude, "rotation_amplitude", low=0.0)
    n_t = _check_rate(duration, rate)
    rng = np.random.default_rng(random_state)
    t = np.arange(n_t) / rate
    lw = 2 * math.pi / duration * np.arange(1, n_harmonics + 1)
    out = np.empty((n_paths, n_t, 6))
    for p in range(n_paths):
        amp = rng.standard_normal((6, n_harmonics)) / np.arange(1, n_harmonics + 1)
        phi = rng.uniform(0, 2 * math.pi, (6, n_harmonics))
        path = np.einsum("dl,tdl->td", amp, np.sin(t[:, None, None] * lw + phi[None]))
        path -= path[0]
        for block, size in ((slice(0, 3), amplitude), (slice(3, 6), rotation_amplitude)):
            peak = np.linalg.norm(path[:, block], axis=1).max()
            path[:, block] *= size / peak if peak > 0 else 0.0
        out[p] = path
    return out


def _ik_step(arm: ArmDynamics, q: np.ndarray, pose_des, posture, tol, max_iter):
    """Pose IK from `q`, the posture task in the null space of a redundant arm; (q, converged)."""
    n = arm.n_joints
    eye = np.eye(n)
    x_des, R_des = pose_des
    err_norm = np.inf
    for _ in range(max_iter):
        err, J = arm.tip_pose_error(q, x_des, R_des)
        err_norm = np.linalg.norm(err)
        # Tiny damping keeps the pseudo-inverse finite at a singularity; a redundant arm
        # converges to the KKT point of min |q - posture|^2 s.t. pose(q) = pose_des.
        J_pinv = J.T @ np.linalg.solve(J @ J.T + 1e-12 * np.eye(6), np.eye(6))
        dq = J_pinv @ err
        if n > 6:
            dq = dq + (eye - J_pinv @ J) @ (posture - q)
        q = q + dq
        if np.linalg.norm(dq) < tol:
            return q, True
    return q, bool(err_norm < 1e-6)


def track_path(
    arm: ArmDynamics,
    path,
    *,
    rate: float = 100.0,
    posture=None,
    tol: float = 1e-10,
    max_iter: int = 50,
) -> Trajectory:
    """The joint trajectory with which `arm` tracks a task path, starting from its posture.

    Parameters
    ----------
    arm : ArmDynamics
    path : array-like of shape (T, 6) or (T, 3)
        Tip displacements (m) from the tip position at `posture` and tool
        rotation vectors (rad, in the starting tool frame), one row per sample;
        three columns: displacements only, the tool's orientation held.
    rate : float, default=100.0
        Samples per second of `path`.
    posture : array-like of shape (n_joints,), optional
        Starting configuration (and null-space posture of a redundant arm);
        default the arm's nominal one.
    tol : float, default=1e-10
        Newton-step tolerance of the inverse kinematics; the finite-difference
        accelerations amplify it by ``rate^2`` (1e-6 rad/s^2 at 100 Hz).
    max_iter : int, default=50

    Returns
    -------
    Trajectory
        ``qd`` and ``qdd`` by second-order central differences (one-sided at
        the ends); ``ok`` is False if a point was missed or a joint left its limits.
    """
    P = as_2d_float(path, "path")
    if P.shape[1] == 3:
        P = np.hstack([P, np.zeros_like(P)])
    if P.shape[1] != 6:
        raise ValueError(
            f"path must have 6 columns (dx, dy, dz, rx, ry, rz) or 3; got shape {P.shape}."
        )
    check_real(rate, "rate", low=0.0, low_inclusive=False)
    if len(P) < 3:
        raise ValueError(f"path must have at least 3 samples; got {len(P)}.")
    q = arm.home.copy() if posture is None else np.asarray(posture, dtype=np.float64).copy()
    if q.shape != (arm.n_joints,):
        raise ValueError(f"posture must hold {arm.n_joints} joint angles; got {posture!r}.")
    x0, R0 = arm.tip_pose(q)
    posture = q.copy()
    Q = np.empty((len(P), arm.n_joints))
    ok = True
    q_prev = q.copy()
    for i, row in enumerate(P):
        # Start Newton from a linear extrapolation of the last two solutions: 2-3 steps a sample.
        start = 2 * q - q_prev if i > 1 else q
        q_prev = q
        q, converged = _ik_step(
            arm, start, (x0 + row[:3], R0 @ _exp3(row[3:])), posture, tol, max_iter
        )
        ok &= converged
        Q[i] = q
    dt = 1.0 / rate
    qd = np.gradient(Q, dt, axis=0, edge_order=2)
    qdd = np.gradient(qd, dt, axis=0, edge_order=2)
    ok &= bool(np.all(Q >= arm.lower) and np.all(Q <= arm.upper))
    return Trajectory(np.arange(len(P)) * dt, Q, qd, qdd, x0 + P[:, :3], bool(ok))


def _exp3(r: np.ndarray) -> np.ndarray:
    """Rotation matrix of a rotation vector (Rodrigues)."""
    angle = float(np.linalg.norm(r))
    if angle < 1e-12:
        return np.eye(3)
    k = r / angle
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * (K @ K)


def dynamics_rows(arm: ArmDynamics, traj: Trajectory, *, noise: bool = True, random_state=None):
    """Rows ``[q, qd, qdd, tau]`` of a trajectory, ``tau`` the arm's true (measured) torques.

    Returns
    -------
    ndarray of shape (T, 4 * n_joints)
    """
    tau = arm.inverse_dynamics(traj.q, traj.qd, traj.qdd, noise=noise, random_state=random_state)
    return np.hstack([traj.q, traj.qd, traj.qdd, tau])


def split_rows(Z, n_joints: int) -> tuple[np.ndarray, np.ndarray]:
    """Inputs ``[q, qd, qdd]`` and torques ``tau`` of rows ``[q, qd, qdd, tau]``."""
    Z = as_2d_float(Z, "Z")
    if Z.shape[1] != 4 * n_joints:
        raise ValueError(
            f"rows of a {n_joints}-joint arm are [q, qd, qdd, tau], {4 * n_joints} wide; "
            f"got {Z.shape[1]} columns."
        )
    return Z[:, : 3 * n_joints], Z[:, 3 * n_joints :]


def tracked_rows(
    arm: ArmDynamics,
    paths,
    *,
    rate: float = 100.0,
    noise: bool = True,
    random_state=None,
) -> tuple[np.ndarray, np.ndarray]:
    """Rows of `arm` tracking each path, stacked; and each row's path index.

    Paths the arm cannot track (``Trajectory.ok`` False) are left out.

    Returns
    -------
    rows : ndarray of shape (n_rows, 4 * n_joints)
    path_index : ndarray of shape (n_rows,)
    """
    paths = np.asarray(paths, dtype=np.float64)
    if paths.ndim != 3 or paths.shape[2] not in (3, 6):
        raise ValueError(
            f"paths must have shape (n_paths, T, 6) or (n_paths, T, 3); got {paths.shape}."
        )
    seeds = _seed_sequence(random_state).spawn(len(paths))
    rows, index = [], []
    for p, path in enumerate(paths):
        traj = track_path(arm, path, rate=rate)
        if traj.ok:
            rows.append(
                dynamics_rows(arm, traj, noise=noise, random_state=np.random.default_rng(seeds[p]))
            )
            index.append(np.full(len(path), p))
    if not rows:
        raise ValueError(f"{arm.name} could not track any of the {len(paths)} paths.")
    return np.vstack(rows), np.concatenate(index)


def paired_rows(
    source: ArmDynamics,
    target: ArmDynamics,
    paths,
    *,
    rate: float = 100.0,
    noise: bool = True,
    random_state=None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Both arms track the same task paths; rows paired by time step (ICRA 2018 protocol).

    Only paths both arms track are kept.

    Returns
    -------
    Z_source : ndarray of shape (n_rows, 4 * source.n_joints)
    Z_target : ndarray of shape (n_rows, 4 * target.n_joints)
    path_index : ndarray of shape (n_rows,)
    """
    ss, st = _seed_sequence(random_state).spawn(2)
    Zs, idx_s = tracked_rows(source, paths, rate=rate, noise=noise, random_state=ss)
    Zt, idx_t = tracked_rows(target, paths, rate=rate, noise=noise, random_state=st)
    common = np.intersect1d(idx_s, idx_t)
    if len(common) == 0:
        raise ValueError("no path is tracked by both arms.")
    keep_s, keep_t = np.isin(idx_s, common), np.isin(idx_t, common)
    return Zs[keep_s], Zt[keep_t], idx_s[keep_s]
