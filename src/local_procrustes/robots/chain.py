"""Serial kinematic chains: vectorised forward kinematics, Jacobians and sampling.

Inverse kinematics lives in :mod:`.ik`, on top of this module: a chain knows
nothing of IK, and IK reads a chain only through its public interface
(``transforms``, ``revolute``, ``limits``, ``n_outputs``).

A chain is stored in one normal form that covers standard and modified
Denavit–Hartenberg tables and URDF joint trees alike::

    T(q) = F_0 · M(q_1) · F_1 · M(q_2) · … · M(q_n) · F_n

where every ``F_i`` is a constant 4×4 transform and ``M(q)`` moves along or
about the *local z axis* (a rotation for a revolute joint, a translation for a
prismatic one). Standard DH, ``Rz(θ) Tz(d) Tx(a) Rx(α)``, puts the motion first
in each row; modified (Craig) DH, ``Rx(α) Tx(a) Rz(θ) Tz(d)``, puts it last;
URDF joints with an arbitrary axis are rotated onto z by the loader.

Forward kinematics runs over all configurations at once: the rotation is kept
as its three columns, each a (3, N) array, so a joint costs a handful of
vector operations on N-long arrays instead of N small matrix products.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence

import numpy as np

from .._validation import as_2d_float, as_generator, as_rows, check_choice, check_int

__all__ = ["KinematicChain"]

_REVOLUTE = "revolute"
_PRISMATIC = "prismatic"
_JOINT_ALIASES = {
    "r": _REVOLUTE,
    "revolute": _REVOLUTE,
    "continuous": _REVOLUTE,
    "p": _PRISMATIC,
    "prismatic": _PRISMATIC,
}
# Entries of a constant transform this close to 0 or ±1 are snapped, so that
# cos(pi/2) = 6e-17 does not leak into results that are exactly zero.
_SNAP = 1e-15
# Slack allowed when checking configurations against the limits (round-off of
# a solution that sits on a bound must not be reported as out of limits).
_LIMIT_SLACK = 1e-12
_MAX_GRID = 50_000_000


def _snap(T: np.ndarray) -> np.ndarray:
    T = np.array(T, dtype=np.float64)
    for value in (0.0, 1.0, -1.0):
        T[np.abs(T - value) < _SNAP] = value
    return T


def _rot_z(theta: float) -> np.ndarray:
    T = np.eye(4)
    c, s = np.cos(theta), np.sin(theta)
    T[:2, :2] = [[c, -s], [s, c]]
    return T


def _rot_x(alpha: float) -> np.ndarray:
    T = np.eye(4)
    c, s = np.cos(alpha), np.sin(alpha)
    T[1:3, 1:3] = [[c, -s], [s, c]]
    return T


def _trans(x: float, y: float, z: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = [x, y, z]
    return T


def _as_transform(value, name: str) -> np.ndarray:
    """A 4×4 homogeneous transform from None, a 3-vector (pure translation) or a 4×4 array."""
    if value is None:
        return np.eye(4)
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape == (3,):
        return _trans(*arr)
    if arr.shape != (4, 4):
        raise ValueError(
            f"{name} must be a translation of shape (3,) or a homogeneous transform of shape "
            f"(4, 4); got shape {arr.shape}."
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must hold finite numbers; got {arr!r}.")
    if not np.allclose(arr[3], [0.0, 0.0, 0.0, 1.0]):
        raise ValueError(f"{name} must have last row [0, 0, 0, 1]; got {arr[3]}.")
    R = arr[:3, :3]
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0:
        raise ValueError(f"{name} must have a proper rotation (orthonormal, det +1) block.")
    return arr


def _parse_joint_types(joint_types, n: int) -> tuple[str, ...]:
    if joint_types is None:
        return (_REVOLUTE,) * n
    if isinstance(joint_types, str):
        joint_types = list(joint_types) if len(joint_types) == n else [joint_types]
    types = list(joint_types)
    if len(types) != n:
        raise ValueError(f"joint_types must have one entry per joint ({n}); got {len(types)}.")
    out = []
    for t in types:
        key = str(t).lower()
        if key not in _JOINT_ALIASES:
            raise ValueError(f"joint type must be 'revolute'/'R' or 'prismatic'/'P'; got {t!r}.")
        out.append(_JOINT_ALIASES[key])
    return tuple(out)


def _parse_limits(limits, types: tuple[str, ...]) -> np.ndarray:
    n = len(types)
    if limits is None:
        if _PRISMATIC in types:
            raise ValueError(
                "prismatic joints need explicit limits: pass limits=[(low, high), ...]."
            )
        return np.tile([-np.pi, np.pi], (n, 1))
    arr = np.asarray(limits, dtype=np.float64)
    if arr.shape != (n, 2):
        raise ValueError(
            f"limits must have shape (n_joints, 2) = ({n}, 2), one (low, high) pair per joint; "
            f"got shape {arr.shape}."
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError("limits must be finite numbers.")
    bad = np.flatnonzero(arr[:, 0] > arr[:, 1])
    if bad.size:
        j = int(bad[0])
        raise ValueError(
            f"limits must satisfy low <= high for every joint; joint {j} has "
            f"low={arr[j, 0]!r} > high={arr[j, 1]!r}."
        )
    return arr


class KinematicChain:
    """A serial robot arm: forward kinematics, position Jacobian and sampling.

    Inverse kinematics: :func:`local_procrustes.robots.solve_ik`.

    Parameters
    ----------
    dh : array-like of shape (n_joints, 4)
        Denavit–Hartenberg rows ``(a, alpha, d, theta_offset)`` in metres and
        radians. For a revolute joint ``theta = q + theta_offset``; for a
        prismatic one ``d = d + q``. With ``convention="modified"`` a row holds
        Craig's ``(a_{i-1}, alpha_{i-1}, d_i, theta_offset_i)``.
    joint_types : sequence of {"revolute", "prismatic", "R", "P"} or str, optional
        One entry per joint (a string such as ``"RRP"`` works too). Default:
        all revolute.
    limits : array-like of shape (n_joints, 2), optional
        ``(low, high)`` per joint. Default ``(-pi, pi)`` for revolute joints;
        prismatic joints must be given limits.
    tool : array-like of shape (3,) or (4, 4), optional
        Constant transform from the last link frame to the end effector (a
        3-vector is a pure translation).
    planar : bool, default=False
        For chains whose joints all rotate about the world z axis (every DH
        ``alpha`` zero): ``fk`` then returns ``(x, y)`` and ``jacobian`` has two
        rows. Any constant height (``d``) is dropped.
    convention : {"standard", "modified"}, default="standard"
        Standard DH ``Rz(θ) Tz(d) Tx(a) Rx(α)`` per row, or modified (Craig)
        DH ``Rx(α) Tx(a) Rz(θ) Tz(d)``.
    base : array-like of shape (3,) or (4, 4), optional
        Constant transform from the world frame to the chain's base frame.
    out_of_limits : {"raise", "clip"}, default="raise"
        What ``fk``, ``fk_pose`` and ``jacobian`` do with configurations outside
        ``limits``: raise ValueError, or clip them onto the limits first.

    Attributes
    ----------
    n_joints : int
    n_outputs : int
        2 for planar chains, else 3 (end-effector position only).
    limits : ndarray of shape (n_joints, 2)
    joint_types : tuple of str
    transforms : ndarray of shape (n_joints + 1, 4, 4)
        The constant transforms ``F_0 … F_n`` of the normal form (read-only).
    revolute : ndarray of bool, shape (n_joints,)
        Which joints are revolute (the others are prismatic; read-only).
    dh : ndarray of shape (n_joints, 4) or None
        None for chains built from joint transforms (e.g. from a URDF file).

    Examples
    --------
    >>> import numpy as np
    >>> from local_procrustes.robots import KinematicChain
    >>> arm = KinematicChain([[0.3, 0, 0, 0], [0.25, 0, 0, 0]], planar=True)
    >>> arm.fk(np.array([[0.0, 0.0]]))
    array([[0.55, 0.  ]])
    """

    def __init__(
        self,
        dh,
        joint_types=None,
        limits=None,
        tool=None,
        planar: bool = False,
        convention: str = "standard",
        base=None,
        out_of_limits: str = "raise",
    ) -> None:
        dh_arr = np.asarray(dh, dtype=np.float64) if not isinstance(dh, str) else None
        if dh_arr is None or dh_arr.ndim != 2 or dh_arr.shape[1] != 4 or dh_arr.shape[0] == 0:
            shape = None if dh_arr is None else dh_arr.shape
            raise ValueError(
                "dh must be a 2-D array with one row (a, alpha, d, theta_offset) per joint, "
                f"shape (n_joints, 4) with n_joints >= 1; got shape {shape}."
            )
        if not np.all(np.isfinite(dh_arr)):
            raise ValueError("dh must hold finite numbers (no NaN or infinity).")
        check_choice(convention, "convention", ("standard", "modified"))
        types = _parse_joint_types(joint_types, dh_arr.shape[0])
        fixed = _dh_to_fixed(dh_arr, convention)
        fixed[0] = _as_transform(base, "base") @ fixed[0]
        fixed[-1] = fixed[-1] @ _as_transform(tool, "tool")
        self._init(fixed, types, limits, planar, out_of_limits)
        self.dh = dh_arr.copy()
        self.convention = convention

    # -- construction ---------------------------------------------------------------------------

    @classmethod
    def from_transforms(
        cls,
        fixed: Sequence,
        joint_types=None,
        limits=None,
        planar: bool = False,
        out_of_limits: str = "raise",
    ) -> KinematicChain:
        """Build a chain from its normal form ``F_0 · M(q_1) · F_1 · … · M(q_n) · F_n``.

        Parameters
        ----------
        fixed : sequence of n_joints + 1 arrays of shape (4, 4)
            The constant transforms; joint ``i`` moves about (revolute) or
            along (prismatic) the local z axis between ``F_{i-1}`` and ``F_i``.
        joint_types, limits, planar, out_of_limits
            As for :class:`KinematicChain`.
        """
        fixed = [_as_transform(F, f"fixed[{i}]") for i, F in enumerate(fixed)]
        if len(fixed) < 2:
            raise ValueError(
                "fixed must hold n_joints + 1 >= 2 transforms (one before each joint and the tool)."
            )
        types = _parse_joint_types(joint_types, len(fixed) - 1)
        chain = cls.__new__(cls)
        chain._init(fixed, types, limits, planar, out_of_limits)
        chain.dh = None
        chain.convention = "transforms"
        return chain

    def with_limits(self, limits, *, out_of_limits: str | None = None) -> KinematicChain:
        """The same arm with other joint limits (e.g. a task domain inside the full range).

        Parameters
        ----------
        limits : array-like of shape (n_joints, 2)
            The new ``(low, high)`` of each joint.
        out_of_limits : {"raise", "clip"}, optional
            The policy for configurations outside the new limits; by default
            this chain's.

        Returns
        -------
        KinematicChain
            A new chain; this one is left unchanged.
        """
        chain = copy.copy(self)
        chain._init(
            self._fixed,
            self.joint_types,
            limits,
            self.planar,
            self.out_of_limits if out_of_limits is None else out_of_limits,
        )
        return chain

    def _init(self, fixed, types, limits, planar, out_of_limits) -> None:
        check_choice(out_of_limits, "out_of_limits", ("raise", "clip"))
        if not isinstance(planar, bool | np.bool_):
            raise TypeError(f"planar must be True or False; got {planar!r}.")
        self._fixed = [_snap(F) for F in fixed]
        # One contiguous read-only stack: what compiled consumers such as the IK kernel take.
        self._transforms = np.ascontiguousarray(np.stack(self._fixed))
        self._transforms.setflags(write=False)
        self.joint_types = types
        self._revolute = np.array([t == _REVOLUTE for t in types])
        self._revolute.setflags(write=False)
        self.limits = _parse_limits(limits, types)
        self.limits.setflags(write=False)
        self.out_of_limits = out_of_limits
        self.planar = bool(planar)
        if self.planar:
            self._check_planar()

    def _check_planar(self) -> None:
        if not self._revolute.all():
            raise ValueError(
                "planar=True needs revolute joints only (a prismatic joint moves along z)."
            )
        # Every joint axis must stay parallel to the world z axis: each constant
        # transform may only rotate about z.
        for i, F in enumerate(self._fixed):
            if abs(F[2, 2] - 1.0) > 1e-12:
                raise ValueError(
                    "planar=True needs every joint to rotate about the world z axis (all DH alpha "
                    f"zero and a base/tool that keeps z); transform {i} tilts the z axis."
                )

    # -- basic properties -----------------------------------------------------------------------

    @property
    def n_joints(self) -> int:
        """Number of joints (columns of a configuration)."""
        return len(self.joint_types)

    @property
    def n_outputs(self) -> int:
        """Width of ``fk``'s output: 2 (x, y) for planar chains, else 3 (x, y, z)."""
        return 2 if self.planar else 3

    @property
    def transforms(self) -> np.ndarray:
        """The constant transforms ``F_0 … F_n`` (n_joints + 1, 4, 4), read-only."""
        return self._transforms

    @property
    def revolute(self) -> np.ndarray:
        """Read-only boolean mask (n_joints,): True for a revolute joint, False for a prismatic."""
        return self._revolute

    def __repr__(self) -> str:
        kind = "planar " if self.planar else ""
        types = "".join("R" if r else "P" for r in self._revolute)
        return f"<KinematicChain {kind}{self.n_joints} joints ({types}), {self.convention}>"

    # -- input checks ---------------------------------------------------------------------------

    def _check_q(self, q, name: str = "q", *, policy: str | None = None):
        """Return (q as (N, n_joints) float array, input_was_1d)."""
        arr, was_1d = as_rows(q, name)
        if arr.shape[1] != self.n_joints:
            raise ValueError(
                f"{name} must have {self.n_joints} columns (one per joint); got shape "
                f"{np.shape(q)}."
            )
        return self._apply_limits(arr, name, policy or self.out_of_limits), was_1d

    def _apply_limits(self, q: np.ndarray, name: str, policy: str) -> np.ndarray:
        low, high = self.limits[:, 0], self.limits[:, 1]
        slack = _LIMIT_SLACK * np.maximum(1.0, np.abs(self.limits))
        below = q < low - slack[:, 0]
        above = q > high + slack[:, 1]
        if below.any() or above.any():
            if policy == "clip":
                return np.clip(q, low, high)
            row, col = np.argwhere(below | above)[0]
            raise ValueError(
                f"{name}[{row}, {col}] = {q[row, col]!r} is outside the joint limits "
                f"[{low[col]!r}, {high[col]!r}] of joint {col}; pass configurations within "
                "limits or build the chain with out_of_limits='clip'."
            )
        return q

    # -- kinematics -----------------------------------------------------------------------------

    def _forward(self, q: np.ndarray, *, want_jacobian: bool = False, want_rotation: bool = False):
        """Position (3, N), optionally the (3, 3, N) rotation and the (3, n_joints, N) Jacobian."""
        n = q.shape[0]
        F0 = self._fixed[0]
        # (3, 1) columns broadcast to (3, N) at the first joint, saving N-wide copies.
        cols = [F0[:3, j : j + 1] for j in range(3)]
        p = F0[:3, 3:4]
        axes, origins = [], []
        for i in range(self.n_joints):
            qi = q[:, i]
            if want_jacobian:
                axes.append(cols[2])
                origins.append(p)
            if self._revolute[i]:
                c, s = np.cos(qi), np.sin(qi)
                c0, c1 = cols[0], cols[1]
                cols = [c0 * c + c1 * s, c1 * c - c0 * s, cols[2]]
            else:
                p = p + cols[2] * qi
            cols, p = _apply_fixed(cols, p, self._fixed[i + 1])
        p = np.broadcast_to(p, (3, n))
        out = [p]
        if want_rotation:
            out.append(np.stack([np.broadcast_to(c, (3, n)) for c in cols], axis=1))
        if want_jacobian:
            J = np.empty((3, self.n_joints, n))
            for i in range(self.n_joints):
                z = axes[i]
                if self._revolute[i]:
                    r = p - origins[i]
                    z = np.broadcast_to(z, (3, n))
                    J[0, i, :] = z[1] * r[2] - z[2] * r[1]
                    J[1, i, :] = z[2] * r[0] - z[0] * r[2]
                    J[2, i, :] = z[0] * r[1] - z[1] * r[0]
                else:
                    J[:, i, :] = z
            out.append(J)
        return out[0] if len(out) == 1 else tuple(out)

    def fk(self, q) -> np.ndarray:
        """End-effector positions.

        Parameters
        ----------
        q : array-like of shape (N, n_joints) or (n_joints,)
            Joint configurations (radians for revolute, metres for prismatic joints).

        Returns
        -------
        ndarray of shape (N, n_outputs), or (n_outputs,) for a 1-D ``q``
        """
        arr, was_1d = self._check_q(q)
        x = self._forward(arr)[: self.n_outputs].T
        return x[0] if was_1d else np.ascontiguousarray(x)

    def fk_pose(self, q) -> np.ndarray:
        """End-effector homogeneous transforms (N, 4, 4), or (4, 4) for a 1-D ``q``.

        The pose is the full 3-D transform also for planar chains.
        """
        arr, was_1d = self._check_q(q)
        p, R = self._forward(arr, want_rotation=True)
        T = np.zeros((arr.shape[0], 4, 4))
        T[:, :3, :3] = np.moveaxis(R, 2, 0)
        T[:, :3, 3] = p.T
        T[:, 3, 3] = 1.0
        return T[0] if was_1d else T

    def jacobian(self, q) -> np.ndarray:
        """Position Jacobians ``d fk / d q``: (N, n_outputs, n_joints), or 2-D for a 1-D ``q``."""
        arr, was_1d = self._check_q(q)
        _, J = self._forward(arr, want_jacobian=True)
        J = np.ascontiguousarray(np.moveaxis(J[: self.n_outputs], 2, 0))
        return J[0] if was_1d else J

    def _fk_jac(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Unchecked (N, n_outputs) positions and (N, n_outputs, n_joints) Jacobians."""
        p, J = self._forward(q, want_jacobian=True)
        m = self.n_outputs
        return p[:m].T, np.moveaxis(J[:m], 2, 0)

    def _fk(self, q: np.ndarray) -> np.ndarray:
        """Unchecked (N, n_outputs) positions."""
        return self._forward(q)[: self.n_outputs].T

    # -- sampling -------------------------------------------------------------------------------

    def sample(self, n: int, random_state=None) -> np.ndarray:
        """``n`` configurations drawn uniformly within the joint limits, shape (n, n_joints)."""
        check_int(n, "n", low=1)
        rng = as_generator(random_state)
        return rng.uniform(self.limits[:, 0], self.limits[:, 1], size=(n, self.n_joints))

    def grid(self, k: int) -> np.ndarray:
        """A regular grid, ``k`` values per joint with the limits: shape (k**n_joints, n_joints).

        The last joint varies fastest.
        """
        check_int(k, "k", low=2)
        if k**self.n_joints > _MAX_GRID:
            raise ValueError(
                f"grid({k}) would hold {k}**{self.n_joints} = {k**self.n_joints} configurations "
                f"(more than {_MAX_GRID}); use a smaller k or sample()."
            )
        axes = [np.linspace(lo, hi, k) for lo, hi in self.limits]
        mesh = np.meshgrid(*axes, indexing="ij")
        return np.stack([m.ravel() for m in mesh], axis=1)

    def contains(self, q) -> np.ndarray:
        """Boolean (N,) mask: which configurations lie within the joint limits."""
        arr = as_2d_float(np.atleast_2d(q), "q")
        if arr.shape[1] != self.n_joints:
            raise ValueError(f"q must have {self.n_joints} columns; got shape {arr.shape}.")
        slack = _LIMIT_SLACK * np.maximum(1.0, np.abs(self.limits))
        return np.all(
            (arr >= self.limits[:, 0] - slack[:, 0]) & (arr <= self.limits[:, 1] + slack[:, 1]),
            axis=1,
        )


def _apply_fixed(cols, p, F: np.ndarray):
    """Right-multiply the running transform by the constant ``F``, skipping zero entries."""
    new_p = p
    for k in range(3):
        t = F[k, 3]
        if t != 0.0:
            new_p = new_p + cols[k] * t
    new_cols = []
    for j in range(3):
        acc = None
        for k in range(3):
            r = F[k, j]
            if r == 0.0:
                continue
            term = cols[k] if r == 1.0 else (-cols[k] if r == -1.0 else cols[k] * r)
            acc = term if acc is None else acc + term
        new_cols.append(acc)
    return new_cols, new_p


def _dh_to_fixed(dh: np.ndarray, convention: str) -> list[np.ndarray]:
    """The constant transforms F_0..F_n of a DH table (see the module docstring)."""
    if convention == "standard":
        # Row i: M(q_i) · [Rz(off) Tz(d) Tx(a) Rx(alpha)]
        fixed = [np.eye(4)]
        for a, alpha, d, off in dh:
            fixed.append(_rot_z(off) @ _trans(0.0, 0.0, d) @ _trans(a, 0.0, 0.0) @ _rot_x(alpha))
        return fixed
    # Modified: row i: [Rx(alpha) Tx(a) Rz(off) Tz(d)] · M(q_i)
    fixed = []
    for a, alpha, d, off in dh:
        fixed.append(_rot_x(alpha) @ _trans(a, 0.0, 0.0) @ _rot_z(off) @ _trans(0.0, 0.0, d))
    fixed.append(np.eye(4))
    return fixed
