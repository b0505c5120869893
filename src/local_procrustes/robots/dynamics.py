"""Dynamics of real arms through Pinocchio, with the effects their descriptions miss.

:class:`ArmDynamics` loads an arm's URDF from ``example-robot-data`` (with its
link inertias) into Pinocchio and simulates it as a user's real robot would
behave: the rigid-body dynamics of the description *plus*
:class:`UnmodelledEffects`, each named and each off unless set:

* ``viscous`` and ``coulomb`` joint friction, the Coulomb part smoothed as
  ``coulomb * tanh(qd / coulomb_velocity)`` (smooth, so that forward dynamics
  stays an ODE a fixed-step integrator can follow);
* ``armature``: reflected motor (rotor) inertia, ``armature * qdd`` at each joint;
* an unknown ``payload`` on the last link: a solid sphere of mass
  ``payload_mass`` and radius ``payload_radius`` centred at ``payload_offset``
  in the tip frame;
* torque-sensor noise: zero-mean Gaussian of std ``noise_std`` per joint, drawn
  only when asked for, from a seeded generator.

``ArmDynamics.rigid_body`` is the *nominal* model (the description alone, what
a user computes from the URDF); ``inverse_dynamics`` is the true one,
``tau = M(q) qdd + C(q, qd) qd + g(q) + armature qdd + friction(qd)`` with the
payload inside ``M``, ``C`` and ``g``; ``forward_dynamics`` is its exact inverse
(Pinocchio's ABA on the same model, applied to ``tau - friction(qd)``).

Batches go through Pinocchio's ``rneaInParallel`` / ``abaInParallel`` (C++
loops over a model pool, ``n_threads`` threads). On a UR10 the algorithm itself
costs about 1.9 us a sample and a Python loop adds only ~0.4 us, so the loop
does not dominate; 10^6 samples with every effect take about 2 s on one thread
(``bench/bench_dynamics.py``, BENCHMARKS.md "Dynamics").

Needs the extras ``oracle`` (``pin``) and ``descriptions`` (``example-robot-data``).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, fields, replace
from typing import NamedTuple

import numpy as np

from .._validation import as_2d_float, check_int, check_real

__all__ = ["ARMS", "ArmDynamics", "UnmodelledEffects", "typical_effects"]

_PI = math.pi


class _Arm(NamedTuple):
    urdf: str  # relative to example-robot-data's robots/ directory
    tip: str  # the frame whose origin is the end effector
    home: tuple[float, ...]  # a nominal working posture (rad)
    summary: str


ARMS: dict[str, _Arm] = {
    "ur3": _Arm(
        "ur_description/urdf/ur3_robot.urdf",
        "tool0",
        (0.0, -_PI / 2, _PI / 2, -_PI / 2, -_PI / 2, 0.0),
        "UR3, 6-DoF, 3 kg payload class",
    ),
    "ur5": _Arm(
        "ur_description/urdf/ur5_robot.urdf",
        "tool0",
        (0.0, -_PI / 2, _PI / 2, -_PI / 2, -_PI / 2, 0.0),
        "UR5, 6-DoF, 5 kg payload class",
    ),
    "ur10": _Arm(
        "ur_description/urdf/ur10_robot.urdf",
        "tool0",
        (0.0, -_PI / 2, _PI / 2, -_PI / 2, -_PI / 2, 0.0),
        "UR10, 6-DoF, 10 kg payload class",
    ),
    "panda": _Arm(
        "panda_description/urdf/panda.urdf",
        "panda_hand_tcp",
        (0.0, -_PI / 4, 0.0, -3 * _PI / 4, 0.0, _PI / 2, _PI / 4),
        "Franka Emika Panda, 7-DoF (finger joints locked, their mass kept in the hand)",
    ),
}
"""Arm name -> URDF, tip frame and nominal posture of the arms :class:`ArmDynamics` knows."""


_RATED_TORQUE = {
    "ur3": (56.0, 56.0, 28.0, 12.0, 12.0, 12.0),
    "ur5": (150.0, 150.0, 150.0, 28.0, 28.0, 28.0),
    "ur10": (330.0, 330.0, 150.0, 56.0, 56.0, 56.0),
    "panda": (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0),
}
"""Rated joint torques (N m) from the makers' data sheets."""


def _per_joint(value, n: int, name: str, *, nonnegative: bool = True) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ValueError(
            f"{name} must be a scalar or hold one value per joint ({n}); got {value!r}."
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite; got {value!r}.")
    if nonnegative and np.any(arr < 0):
        raise ValueError(f"{name} must be >= 0; got {value!r}.")
    return arr


@dataclass(frozen=True)
class UnmodelledEffects:
    """What a real arm has and its description does not (all zero: the description exactly).

    Per-joint values are a scalar (every joint) or one value per joint.

    Parameters
    ----------
    viscous : float or sequence, default=0
        Viscous friction coefficients (N m s / rad).
    coulomb : float or sequence, default=0
        Coulomb friction levels (N m), smoothed by ``tanh(qd / coulomb_velocity)``.
    coulomb_velocity : float, default=0.05
        Velocity (rad/s) over which the Coulomb friction turns over.
    armature : float or sequence, default=0
        Reflected rotor inertia (kg m^2) added at each joint.
    payload_mass : float, default=0
        Mass (kg) of an unknown load rigidly attached to the last link.
    payload_offset : sequence of 3 floats, default=(0, 0, 0.05)
        Centre of the load in the tip frame (m).
    payload_radius : float, default=0.05
        The load is a solid sphere of this radius (its rotational inertia).
    noise_std : float or sequence, default=0
        Standard deviation (N m) of the torque sensor's Gaussian noise.
    """

    viscous: float | tuple[float, ...] = 0.0
    coulomb: float | tuple[float, ...] = 0.0
    coulomb_velocity: float = 0.05
    armature: float | tuple[float, ...] = 0.0
    payload_mass: float = 0.0
    payload_offset: tuple[float, float, float] = (0.0, 0.0, 0.05)
    payload_radius: float = 0.05
    noise_std: float | tuple[float, ...] = 0.0

    def without(self, *names: str) -> UnmodelledEffects:
        """A copy with the named effects switched off (``'friction'`` means both frictions)."""
        known = {f.name for f in fields(self)} | {"friction", "payload", "noise"}
        unknown = sorted(set(names) - known)
        if unknown:
            raise ValueError(f"unknown effect(s) {unknown}; known: {sorted(known)}")
        off: dict = {}
        for name in names:
            if name == "friction":
                off.update(viscous=0.0, coulomb=0.0)
            elif name == "payload":
                off["payload_mass"] = 0.0
            elif name == "noise":
                off["noise_std"] = 0.0
            else:
                off[name] = 0.0
        return replace(self, **off)

    def as_dict(self) -> dict:
        """The effects as JSON-ready values (tuples as lists)."""
        out = {}
        for f in fields(self):
            value = getattr(self, f.name)
            out[f.name] = list(value) if isinstance(value, tuple) else value
        return out


def typical_effects(
    name: str,
    *,
    payload_mass: float = 2.0,
    friction: bool = True,
    armature: bool = True,
    noise: bool = True,
    random_state=None,
) -> UnmodelledEffects:
    """Effects of plausible size for the arm `name`, drawn around its joints' torque ratings.

    Each joint's levels scale with its rated torque ``E`` (maker's data sheets; the
    URDFs of example-robot-data give the UR3 the UR10's limits) (a
    larger motor and gearbox has more friction and rotor inertia): Coulomb
    ``0.02 E`` N m, viscous ``0.02 E`` N m s/rad, armature ``1e-3 E`` kg m^2,
    noise ``0.002 E`` N m, each multiplied by a factor drawn uniformly from
    ``[0.7, 1.3]`` per joint and effect with `random_state` (the same seed gives
    the same robot). On a UR10 that is about 6.6 N m of Coulomb friction at the
    shoulder and 1.1 N m at the wrist, where the links' own torques are a few
    N m, so friction dominates the wrist joints.

    Parameters
    ----------
    name : str
        A key of :data:`ARMS`.
    payload_mass : float, default=2.0
        Mass (kg) of the unknown load on the last link (0: none).
    friction, armature, noise : bool, default=True
        Which effects to include.
    random_state : int, Generator or None

    Returns
    -------
    UnmodelledEffects
    """
    _description(name)  # checks the name
    effort = np.array(_RATED_TORQUE[name.lower()])
    rng = np.random.default_rng(random_state)

    def draw(scale: float) -> tuple[float, ...]:
        return tuple(float(v) for v in scale * effort * rng.uniform(0.7, 1.3, effort.shape))

    viscous, coulomb, arm, std = draw(0.02), draw(0.02), draw(1e-3), draw(0.002)
    check_real(payload_mass, "payload_mass", low=0.0)
    return UnmodelledEffects(
        viscous=viscous if friction else 0.0,
        coulomb=coulomb if friction else 0.0,
        armature=arm if armature else 0.0,
        payload_mass=float(payload_mass),
        noise_std=std if noise else 0.0,
    )


def _pin():
    try:
        import pinocchio
    except ImportError as err:  # pragma: no cover - depends on the environment
        raise ImportError(
            "arm dynamics need Pinocchio; pip install 'local-procrustes[oracle]'"
        ) from err
    return pinocchio


def _robots_dir() -> str:
    # The path helper of the descriptions module (issue 15) knows every install layout.
    from .descriptions import description_path

    return os.fspath(description_path())


_CACHE: dict[str, tuple] = {}


def _description(name: str):
    """(model, tip frame id) of a named arm, gripper joints locked; cached, never mutated."""
    if not isinstance(name, str):
        raise TypeError(f"name must be a string; got {type(name).__name__}.")
    key = name.lower()
    if key not in ARMS:
        raise ValueError(f"unknown arm {name!r}; known: {', '.join(sorted(ARMS))}.")
    if key not in _CACHE:
        pin = _pin()
        path = os.path.join(_robots_dir(), ARMS[key].urdf)
        if not os.path.isfile(path):
            raise ImportError(f"{path} is missing; pip install 'local-procrustes[descriptions]'")
        model = pin.buildModelFromUrdf(path)
        # Grippers: lock the finger joints (their links' inertia joins the hand's).
        lock = [j for j in range(1, model.njoints) if "finger" in model.names[j]]
        if lock:
            model = pin.buildReducedModel(model, lock, pin.neutral(model))
        _CACHE[key] = (model, model.getFrameId(ARMS[key].tip))
    return _CACHE[key]


def _sphere(pin, mass: float, centre: np.ndarray, radius: float):
    inertia = 0.4 * mass * radius**2 * np.eye(3)
    return pin.Inertia(mass, centre, inertia)


class ArmDynamics:
    """Inverse and forward dynamics of a real arm: its description plus unmodelled effects.

    Parameters
    ----------
    name : str
        An arm of :data:`ARMS` (``'ur3'``, ``'ur5'``, ``'ur10'``, ``'panda'``).
    effects : UnmodelledEffects, optional
        What the real arm has beyond its description (default: nothing).
    n_threads : int, default=1
        Threads of Pinocchio's batch calls.

    Attributes
    ----------
    model_nominal, model_true : pinocchio.Model
        The description, and the description with the payload in the last
        link and the armature set (friction is applied outside Pinocchio).
    n_joints : int
    lower, upper : ndarray of shape (n_joints,)
        Joint limits of the URDF.
    effort_limit, velocity_limit : ndarray of shape (n_joints,)
    home : ndarray of shape (n_joints,)
        The arm's nominal working posture.

    Examples
    --------
    >>> import numpy as np
    >>> from local_procrustes.robots.dynamics import ArmDynamics, typical_effects
    >>> arm = ArmDynamics("ur10", typical_effects("ur10", random_state=0))  # doctest: +SKIP
    >>> q = np.tile(arm.home, (3, 1)); z = np.zeros_like(q)  # doctest: +SKIP
    >>> arm.inverse_dynamics(q, z, z).shape  # doctest: +SKIP
    (3, 6)
    """

    def __init__(self, name: str, effects: UnmodelledEffects | None = None, *, n_threads: int = 1):
        pin = _pin()
        model, tip = _description(name)
        if effects is None:
            effects = UnmodelledEffects()
        if not isinstance(effects, UnmodelledEffects):
            raise TypeError(f"effects must be an UnmodelledEffects; got {type(effects).__name__}.")
        check_int(n_threads, "n_threads", low=1)
        self.name = name.lower()
        self.effects = effects
        self.n_threads = int(n_threads)
        self.model_nominal = model
        self.tip_frame = tip
        n = model.nv
        self.n_joints = n
        self.lower = model.lowerPositionLimit.copy()
        self.upper = model.upperPositionLimit.copy()
        self.effort_limit = model.effortLimit.copy()
        self.velocity_limit = model.velocityLimit.copy()
        self.home = np.array(ARMS[self.name].home, dtype=np.float64)

        self._viscous = _per_joint(effects.viscous, n, "viscous")
        self._coulomb = _per_joint(effects.coulomb, n, "coulomb")
        check_real(effects.coulomb_velocity, "coulomb_velocity", low=0.0, low_inclusive=False)
        self._armature = _per_joint(effects.armature, n, "armature")
        check_real(effects.payload_mass, "payload_mass", low=0.0)
        check_real(effects.payload_radius, "payload_radius", low=0.0)
        self._noise = _per_joint(effects.noise_std, n, "noise_std")
        offset = np.asarray(effects.payload_offset, dtype=np.float64)
        if offset.shape != (3,) or not np.all(np.isfinite(offset)):
            raise ValueError(
                f"payload_offset must be 3 finite numbers; got {effects.payload_offset!r}."
            )

        true = model.copy()
        true.armature = model.armature + self._armature
        if effects.payload_mass > 0:
            frame = model.frames[tip]
            centre = frame.placement.act(offset)  # tip frame -> its parent joint's frame
            joint = frame.parentJoint
            true.inertias[joint] = true.inertias[joint] + _sphere(
                pin, float(effects.payload_mass), centre, float(effects.payload_radius)
            )
        self.model_true = true
        self._pools = (
            {
                "nominal": pin.ModelPool(model, self.n_threads),
                "true": pin.ModelPool(true, self.n_threads),
            }
            if hasattr(pin, "ModelPool")
            else None
        )
        self._data_true = true.createData()
        self._data_nominal = model.createData()

    def __repr__(self) -> str:
        return f"ArmDynamics({self.name!r}, {self.effects!r})"

    # ------------------------------------------------------------------ checks
    def _rows(self, values, name: str) -> np.ndarray:
        arr = as_2d_float(np.reshape(values, (1, -1)) if np.ndim(values) == 1 else values, name)
        if arr.shape[1] != self.n_joints:
            raise ValueError(
                f"{name} must have {self.n_joints} columns (the joints of {self.name}); "
                f"got shape {arr.shape}."
            )
        return arr

    def _states(self, q, qd, qdd_or_tau, last: str):
        was_1d = np.ndim(q) == 1
        Q = self._rows(q, "q")
        V = self._rows(qd, "qd")
        A = self._rows(qdd_or_tau, last)
        if not Q.shape == V.shape == A.shape:
            raise ValueError(
                f"q, qd and {last} must have the same shape; got {Q.shape}, {V.shape}, {A.shape}."
            )
        return Q, V, A, was_1d

    def _batch(self, which: str, algo: str, Q, V, A) -> np.ndarray:
        pin = _pin()
        fn = getattr(pin, "rneaInParallel" if algo == "rnea" else "abaInParallel", None)
        if fn is None or self._pools is None:  # a Pinocchio built without OpenMP
            model = self.model_nominal if which == "nominal" else self.model_true
            data, one = model.createData(), pin.rnea if algo == "rnea" else pin.aba
            return np.array([one(model, data, q, v, a) for q, v, a in zip(Q, V, A, strict=True)])
        # Pinocchio wants one column per sample.
        out = fn(self.n_threads, self._pools[which], Q.T.copy(), V.T.copy(), A.T.copy())
        # A batch of one comes back as a vector: shape it (n_joints, batch) before transposing.
        return np.ascontiguousarray(np.reshape(out, (self.n_joints, len(Q))).T)

    # ------------------------------------------------------------------ effects
    def friction(self, qd) -> np.ndarray:
        """Joint friction torques ``viscous qd + coulomb tanh(qd / coulomb_velocity)``."""
        V = self._rows(qd, "qd")
        out = V * self._viscous + self._coulomb * np.tanh(V / self.effects.coulomb_velocity)
        return out[0] if np.ndim(qd) == 1 else out

    def noise(self, n_samples: int, random_state=None) -> np.ndarray:
        """Torque-sensor noise for `n_samples` samples (zeros when ``noise_std`` is 0)."""
        rng = np.random.default_rng(random_state)
        return rng.standard_normal((int(n_samples), self.n_joints)) * self._noise

    # ------------------------------------------------------------------ dynamics
    def rigid_body(self, q, qd, qdd) -> np.ndarray:
        """The nominal model: torques of the description alone (RNEA, no effects).

        Parameters
        ----------
        q, qd, qdd : array-like of shape (n_samples, n_joints) or (n_joints,)

        Returns
        -------
        ndarray of the same shape
        """
        Q, V, A, was_1d = self._states(q, qd, qdd, "qdd")
        out = self._batch("nominal", "rnea", Q, V, A)
        return out[0] if was_1d else out

    def inverse_dynamics(self, q, qd, qdd, *, noise: bool = False, random_state=None):
        """The true torques ``tau = ID(q, qd, qdd)``: rigid body + payload + armature + friction.

        Parameters
        ----------
        q, qd, qdd : array-like of shape (n_samples, n_joints) or (n_joints,)
        noise : bool, default=False
            Add torque-sensor noise (what a torque sensor would read).
        random_state : int, Generator or None
            Seed of the noise.

        Returns
        -------
        ndarray of the same shape
        """
        Q, V, A, was_1d = self._states(q, qd, qdd, "qdd")
        out = self._batch("true", "rnea", Q, V, A) + self.friction(V)
        if noise:
            out = out + self.noise(len(out), random_state)
        return out[0] if was_1d else out

    def forward_dynamics(self, q, qd, tau) -> np.ndarray:
        """The true accelerations under torques `tau` (ABA with the same effects; no noise).

        The exact inverse of :meth:`inverse_dynamics` without noise.
        """
        Q, V, T, was_1d = self._states(q, qd, tau, "tau")
        out = self._batch("true", "aba", Q, V, T - self.friction(V))
        return out[0] if was_1d else out

    def step_acceleration(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Forward dynamics of one state, unchecked and unbatched (the controller's inner loop)."""
        pin = _pin()
        friction = qd * self._viscous + self._coulomb * np.tanh(qd / self.effects.coulomb_velocity)
        return pin.aba(self.model_true, self._data_true, q, qd, tau - friction).copy()

    # ------------------------------------------------------------------ kinematics
    def tip_position(self, q) -> np.ndarray:
        """Positions (m) of the tip frame in the base frame, shape (n_samples, 3) or (3,)."""
        pin = _pin()
        Q = self._rows(q, "q")
        model, data = self.model_nominal, self._data_nominal
        out = np.empty((len(Q), 3))
        for i, qi in enumerate(Q):
            pin.framesForwardKinematics(model, data, qi)
            out[i] = data.oMf[self.tip_frame].translation
        return out[0] if np.ndim(q) == 1 else out

    def tip_pose(self, q) -> tuple[np.ndarray, np.ndarray]:
        """Tip position (3,) and orientation (3, 3) at one configuration."""
        pin = _pin()
        pin.framesForwardKinematics(self.model_nominal, self._data_nominal, np.asarray(q, float))
        M = self._data_nominal.oMf[self.tip_frame]
        return M.translation.copy(), M.rotation.copy()

    def tip_pose_error(
        self, q: np.ndarray, x_des: np.ndarray, R_des: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Pose error ``[x_des - x, log(R_des R^T)]`` (world frame) and the tip Jacobian (6, n).

        The Jacobian is Pinocchio's in the ``LOCAL_WORLD_ALIGNED`` frame, the
        frame of the error, so that a Newton step is ``J^+ error``.
        """
        pin = _pin()
        model, data = self.model_nominal, self._data_nominal
        J = pin.computeFrameJacobian(model, data, q, self.tip_frame, pin.LOCAL_WORLD_ALIGNED)
        M = data.oMf[self.tip_frame]
        err = np.concatenate([x_des - M.translation, pin.log3(R_des @ M.rotation.T)])
        return err, J

    def mass_matrix(self, q) -> np.ndarray:
        """The true joint-space inertia ``M(q)`` at one configuration (payload, armature)."""
        pin = _pin()
        M = pin.crba(self.model_true, self._data_true, np.asarray(q, dtype=np.float64))
        return np.triu(M) + np.triu(M, 1).T
