"""Kinematic calibration: a serial chain fitted to measured end-effector poses.

A chain's forward kinematics is a product of exponentials (PoE; Okamura & Park
1996 for calibration), ``T(q) = exp([S_1] q_1) … exp([S_n] q_n) M``, with
``S_i`` the screw of joint ``i`` at ``q = 0`` (revolute: its axis direction and
a point on it; prismatic: its direction) and ``M`` the tip's home pose. The
screws live in the base frame and move freely, so every joint-offset error,
link-length error and base offset of a real arm is a change of them (an offset
``δ_i`` turns the screws after joint ``i`` about its axis): the PoE model is
*complete*, which a DH table is not near parallel axes (the UR's joints 2-4).
:class:`ProductOfExponentials` is that model with its analytic parameter
Jacobian; :func:`calibrate_chain` fits it by :func:`scipy.optimize.least_squares`
from an initial chain (the source robot's, or the target's own description).

Parametrisation: minimal per joint, unidentifiable directions pinned. Each
joint keeps a frame ``G_i = (R_i, p_i)`` whose z axis is its axis; the chart's
parameters are a revolute joint's tilts ``a, b`` (``R_i = R_i0 exp([a, b, 0])``)
and shifts ``c, d`` across the axis (``p_i = p_i0 + R_i0 [c, d, 0]``; turning
about or sliding along the axis leaves the line unchanged), a prismatic joint's
two tilts, the tip's position (3) and, with orientations, its rotation (3,
``R_M = exp([psi]) R_M0``): ``4 r + 2 p + 3 (+ 3)``, the number of independent
PoE parameters. Some stay unidentifiable: on the UR's and the Panda's the tip
lies on the last axis, so positions cannot tell that axis's direction (rank 25
of 27 on a UR, 29 of 31 on a Panda; with orientations, full rank). The data
Jacobian at the initial chain is decomposed by SVD: directions with a singular
value below ``1e-6`` of the largest (:attr:`Calibration.rank`,
:attr:`Calibration.unidentifiable`) get a prior of 1 m per unit that pins them
at the initial chain's value (else noise drags them far and the solver crawls
along them), the others the negligible ``prior_weight`` that keeps a fit on few
rows well-posed.

A joint that turns the other way on the target (the xArm7's joints 5 and 6
against the Panda's) is a half turn of its axis, out of a local search's reach:
when a fit on a few rows leaves more than 1 mm, each axis is tried turned round
and a flip that halves the cost is kept, then pairs of axes when no single one
does (``sign_search``).

:func:`local_procrustes.mappings.export_urdf` writes a calibrated chain as a
URDF; :func:`local_procrustes.experiments._perturbed.perturbed_arm` draws arms
that differ from their description.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import numpy as np
from scipy import optimize
from scipy.spatial.transform import Rotation

from .._threads import limit_threads
from .._validation import as_2d_float, check_choice, check_int, check_real
from ._so3 import axis_rotation, exp_so3, hat, left_jacobian, left_jacobian_one
from .chain import KinematicChain

__all__ = ["Calibration", "ProductOfExponentials", "calibrate_chain"]

_LOSSES = ("linear", "soft_l1", "huber", "cauchy", "arctan")
# Singular values of the data Jacobian at the start below this fraction of the largest are
# zero: those directions are pinned with _PIN_WEIGHT (m per unit of the chart).
_RANK_RTOL = 1e-6
_PIN_WEIGHT = 1.0
# Sign search: on this many rows, evaluations a trial, while the RMSE (m) stays above.
_SCREEN_ROWS = 40
_SCREEN_NFEV = 12
_SIGN_SEARCH_RMSE = 1e-3


def _chart_names(revolute: np.ndarray, orientation: bool) -> tuple[str, ...]:
    names = []
    for i, rev in enumerate(revolute):
        j = i + 1
        names += [f"joint {j} tilt x", f"joint {j} tilt y"]
        if rev:
            names += [f"joint {j} shift x", f"joint {j} shift y"]
    names += ["tip x", "tip y", "tip z"]
    if orientation:
        names += ["tip rotation x", "tip rotation y", "tip rotation z"]
    return tuple(names)


class ProductOfExponentials:
    """A serial chain as a product of exponentials, with its parameter Jacobian.

    Parameters
    ----------
    frames : array-like of shape (n_joints, 4, 4)
        Each joint's frame at ``q = 0`` in the base frame: its z axis is the
        joint's axis (direction of motion), its origin a point on the axis.
    revolute : array-like of bool, shape (n_joints,)
    tip : array-like of shape (4, 4)
        The tip's home pose ``M`` (at ``q = 0``).
    limits : array-like of shape (n_joints, 2)
        Joint limits, carried over to :meth:`to_chain`.
    out_of_limits : {'raise', 'clip'}, default='raise'
        The policy of the chain :meth:`to_chain` builds.

    Attributes
    ----------
    axes : ndarray of shape (n_joints, 3)
        Unit screw axes ``ω_i`` at ``q = 0``.
    points : ndarray of shape (n_joints, 3)
        A point on each axis (the frames' origins).
    """

    def __init__(self, frames, revolute, tip, limits, out_of_limits: str = "raise") -> None:
        self.frames = np.array(frames, dtype=np.float64)
        self.revolute = np.array(revolute, dtype=bool)
        self.tip = np.array(tip, dtype=np.float64)
        self.limits = np.array(limits, dtype=np.float64)
        self.out_of_limits = out_of_limits
        n = self.revolute.size
        if self.frames.shape != (n, 4, 4) or self.tip.shape != (4, 4) or n == 0:
            raise ValueError(
                "frames must have shape (n_joints, 4, 4) with n_joints >= 1 matching revolute, "
                f"and tip (4, 4); got {self.frames.shape}, {self.revolute.shape}, "
                f"{self.tip.shape}."
            )
        if self.limits.shape != (n, 2):
            raise ValueError(f"limits must have shape ({n}, 2); got {self.limits.shape}.")

    # -- conversions --------------------------------------------------------------------------
    @classmethod
    def from_chain(cls, chain: KinematicChain) -> ProductOfExponentials:
        """The PoE model of a :class:`KinematicChain` (exactly its forward kinematics)."""
        if not isinstance(chain, KinematicChain):
            raise TypeError(f"chain must be a KinematicChain; got {type(chain).__name__}.")
        F = chain.transforms
        frames = np.empty((chain.n_joints, 4, 4))
        G = np.eye(4)
        for i in range(chain.n_joints):
            G = G @ F[i]
            frames[i] = G
        return cls(frames, chain.revolute, G @ F[-1], chain.limits, chain.out_of_limits)

    def to_chain(self, *, planar: bool = False) -> KinematicChain:
        """The model as a :class:`KinematicChain` (normal form ``F_0 M(q_1) F_1 … F_n``).

        ``F_0 = G_1``, ``F_i = G_i⁻¹ G_{i+1}``, ``F_n = G_n⁻¹ M``: the chain's
        link frames are the joint frames, so its forward kinematics equals the
        model's.
        """
        inv = [_inverse(G) for G in self.frames]
        fixed = [self.frames[0]]
        fixed += [inv[i] @ self.frames[i + 1] for i in range(self.n_joints - 1)]
        fixed.append(inv[-1] @ self.tip)
        types = ["revolute" if r else "prismatic" for r in self.revolute]
        return KinematicChain.from_transforms(
            fixed, joint_types=types, limits=self.limits, planar=planar,
            out_of_limits=self.out_of_limits,
        )  # fmt: skip

    @property
    def n_joints(self) -> int:
        return int(self.revolute.size)

    @property
    def axes(self) -> np.ndarray:
        return self.frames[:, :3, 2].copy()

    @property
    def points(self) -> np.ndarray:
        return self.frames[:, :3, 3].copy()

    def n_parameters(self, orientation: bool = False) -> int:
        """Size of the chart: ``4 r + 2 p + 3``, plus 3 with orientation."""
        r = int(self.revolute.sum())
        return 4 * r + 2 * (self.n_joints - r) + 3 + (3 if orientation else 0)

    def parameter_names(self, orientation: bool = False) -> tuple[str, ...]:
        """Names of the chart's parameters, in order."""
        return _chart_names(self.revolute, orientation)

    def moved(self, theta, orientation: bool = False) -> ProductOfExponentials:
        """The model at chart coordinates `theta` around this one (see the module docstring)."""
        theta = np.asarray(theta, dtype=np.float64)
        if theta.shape != (self.n_parameters(orientation),):
            raise ValueError(
                f"theta must have {self.n_parameters(orientation)} entries; got {theta.shape}."
            )
        frames = self.frames.copy()
        k = 0
        for i, rev in enumerate(self.revolute):
            R0 = self.frames[i, :3, :3]
            frames[i, :3, :3] = R0 @ exp_so3([theta[k], theta[k + 1], 0.0])
            k += 2
            if rev:
                frames[i, :3, 3] = self.frames[i, :3, 3] + R0 @ [theta[k], theta[k + 1], 0.0]
                k += 2
        tip = self.tip.copy()
        tip[:3, 3] = self.tip[:3, 3] + theta[k : k + 3]
        if orientation:
            tip[:3, :3] = exp_so3(theta[k + 3 : k + 6]) @ self.tip[:3, :3]
        return ProductOfExponentials(frames, self.revolute, tip, self.limits, self.out_of_limits)

    # -- kinematics ---------------------------------------------------------------------------
    def _prefixes(self, q: np.ndarray):
        """Rotations (n+1, N, 3, 3) and translations (n+1, N, 3) of ``E_1 … E_i``, i = 0 … n."""
        N, n = q.shape[0], self.n_joints
        Rp = np.empty((n + 1, N, 3, 3))
        tp = np.empty((n + 1, N, 3))
        Rp[0], tp[0] = np.eye(3), 0.0
        for i in range(n):
            w, p = self.frames[i, :3, 2], self.frames[i, :3, 3]
            if self.revolute[i]:
                Q = axis_rotation(w, q[:, i])
                t = p - Q @ p
                Rp[i + 1] = Rp[i] @ Q
            else:
                t = np.outer(q[:, i], w)
                Rp[i + 1] = Rp[i]
            tp[i + 1] = np.einsum("nij,nj->ni", Rp[i], t) + tp[i]
        return Rp, tp

    def _check(self, q) -> np.ndarray:
        arr = as_2d_float(np.atleast_2d(q), "q")
        if arr.shape[1] != self.n_joints:
            raise ValueError(
                f"q must have {self.n_joints} columns (one per joint); got shape {np.shape(q)}."
            )
        return arr

    def fk(self, q) -> np.ndarray:
        """Tip positions (N, 3) at configurations `q` (N, n_joints)."""
        q = self._check(q)
        Rp, tp = self._prefixes(q)
        return Rp[-1] @ self.tip[:3, 3] + tp[-1]

    def fk_pose(self, q) -> np.ndarray:
        """Tip poses (N, 4, 4)."""
        q = self._check(q)
        Rp, tp = self._prefixes(q)
        T = np.zeros((q.shape[0], 4, 4))
        T[:, :3, :3] = Rp[-1] @ self.tip[:3, :3]
        T[:, :3, 3] = Rp[-1] @ self.tip[:3, 3] + tp[-1]
        T[:, 3, 3] = 1.0
        return T

    def joint_jacobian(self, q) -> tuple[np.ndarray, np.ndarray]:
        """Tip positions and their derivatives with respect to the joints.

        Column ``i`` is the spatial screw of joint ``i`` at `q` acting on the tip:
        ``ω_i × (x - p_i)`` for a revolute joint (axis ``ω_i`` through ``p_i``,
        both moved by the joints before it), ``ω_i`` for a prismatic one.

        Parameters
        ----------
        q : array-like of shape (N, n_joints)

        Returns
        -------
        x : ndarray of shape (N, 3)
        J : ndarray of shape (N, 3, n_joints)
        """
        q = self._check(q)
        Rp, tp = self._prefixes(q)
        x = Rp[-1] @ self.tip[:3, 3] + tp[-1]
        J = np.empty((q.shape[0], 3, self.n_joints))
        for i in range(self.n_joints):
            w = Rp[i] @ self.frames[i, :3, 2]
            if self.revolute[i]:
                J[:, :, i] = np.cross(w, x - (Rp[i] @ self.frames[i, :3, 3] + tp[i]))
            else:
                J[:, :, i] = w
        return x, J

    def parameter_jacobian(self, q, orientation: bool = False, theta=None):
        """Tip positions and their derivatives with respect to the chart's parameters.

        Parameters
        ----------
        q : array-like of shape (N, n_joints)
        orientation : bool, default=False
            Also the tip rotations and the derivative of the tip's spatial
            angular velocity (``dR = [Ω]× R``).
        theta : array-like, optional
            The chart point of this model the derivative is taken at (the
            model is then ``self.moved(theta)``); default the origin.

        Returns
        -------
        x : ndarray of shape (N, 3)
        J : ndarray of shape (N, 3, n_parameters)
        R, JR : ndarrays of shapes (N, 3, 3) and (N, 3, n_parameters)
            Only with ``orientation=True``.
        """
        q = self._check(q)
        n_par = self.n_parameters(orientation)
        theta = np.zeros(n_par) if theta is None else np.asarray(theta, dtype=np.float64)
        return self._parameter_jacobian(q, orientation, theta)  # moved() checks theta

    def _parameter_jacobian(self, q: np.ndarray, orientation: bool, theta: np.ndarray):
        """:meth:`parameter_jacobian` on checked arrays."""
        model = self.moved(theta, orientation)
        Rp, tp = model._prefixes(q)
        x = Rp[-1] @ model.tip[:3, 3] + tp[-1]
        J = np.zeros((q.shape[0], 3, theta.size))
        JR = np.zeros_like(J) if orientation else None
        k = 0
        for i, rev in enumerate(self.revolute):
            Ri, pi = model.frames[i, :3, :3], model.frames[i, :3, 3]
            # Body tilts through the right Jacobian of the chart's rotation: spatial axes W.
            W = Ri @ left_jacobian_one([-theta[k], -theta[k + 1], 0.0])[:, :2]
            if not rev:  # the direction of a slide: d(ω q) = (w × ω) q
                J[:, :, k : k + 2] = (Rp[i] @ (hat(Ri[:, 2]).T @ W)) * q[:, i, None, None]
                k += 2
                continue
            # A tilt about p_i is the spatial twist (w, p_i × w); with the tip in the frames
            # before and after joint i, y_A = P_{i-1}⁻¹ x and y_AE = P_i⁻¹ x,
            # dx = R_{i-1} (w × (y_A - p_i)) - R_i (w × (y_AE - p_i)).
            y_a = np.einsum("nji,nj->ni", Rp[i], x - tp[i]) - pi
            y_ae = np.einsum("nji,nj->ni", Rp[i + 1], x - tp[i + 1]) - pi
            J[:, :, k : k + 2] = Rp[i + 1] @ (hat(y_ae) @ W) - Rp[i] @ (hat(y_a) @ W)
            if orientation:
                JR[:, :, k : k + 2] = (Rp[i] - Rp[i + 1]) @ W
            # A shift of the line across itself: the spatial twist (0, v).
            J[:, :, k + 2 : k + 4] = (Rp[i] - Rp[i + 1]) @ self.frames[i, :3, :2]
            k += 4
        J[:, :, k : k + 3] = Rp[-1]
        if not orientation:
            return x, J
        R = Rp[-1] @ model.tip[:3, :3]
        JR[:, :, k + 3 : k + 6] = Rp[-1] @ left_jacobian_one(theta[k + 3 : k + 6])
        return x, J, R, JR


def _inverse(T: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = T[:3, :3].T, -T[:3, :3].T @ T[:3, 3]
    return out


# -- fitting --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Calibration:
    """The result of :func:`calibrate_chain`.

    Attributes
    ----------
    chain : KinematicChain
        The calibrated chain (its link frames are the joint frames of `model`).
    model, initial : ProductOfExponentials
        The calibrated model and the initial chain's.
    theta : ndarray
        Chart coordinates of `model` around `initial` with the `flipped` axes turned.
    parameter_names : tuple of str
    rank, n_parameters : int
        Numerical rank of the identification (data) Jacobian at the start, of how many.
    singular_values : ndarray
        Of that Jacobian (residuals in m; orientation ones times `orientation_weight`).
    unidentifiable : tuple of str
        For each null direction, the parameter it loads most on.
    rmse : float
        Position RMSE (m) on the fitted rows.
    orientation_rmse : float or None
        RMS rotation angle (rad) on the fitted rows, when orientations were fitted.
    n_evaluations : int
    flipped : tuple of int
        Joints (0-based) whose axis the fit turned round (sign search).
    """

    chain: KinematicChain
    model: ProductOfExponentials
    initial: ProductOfExponentials
    theta: np.ndarray
    parameter_names: tuple[str, ...]
    rank: int
    n_parameters: int
    singular_values: np.ndarray
    unidentifiable: tuple[str, ...]
    rmse: float
    orientation_rmse: float | None
    n_evaluations: int
    flipped: tuple[int, ...]


def _residuals(model, q, x, R_meas, theta, active, dims, w_o, prior):
    """Stacked residuals (positions, weighted rotation vectors, prior) and their Jacobian.

    `prior` is the (k, n_active) matrix of the prior's rows (``prior @ theta``).
    """
    orientation = R_meas is not None
    full = np.zeros(model.n_parameters(orientation))
    full[active] = theta
    if orientation:
        x_hat, J, R_hat, JR = model._parameter_jacobian(q, True, full)
    else:
        x_hat, J = model._parameter_jacobian(q, False, full)
    parts = [(x_hat[:, dims] - x).ravel()]
    jacs = [J[:, dims][:, :, active].reshape(-1, active.size)]
    if orientation:
        phi = Rotation.from_matrix(R_hat @ np.swapaxes(R_meas, 1, 2)).as_rotvec()
        parts.append(w_o * phi.ravel())
        JR = left_jacobian(phi, inverse=True) @ JR[:, :, active]
        jacs.append(w_o * JR.reshape(-1, active.size))
    parts.append(prior @ theta)
    jacs.append(prior)
    return np.concatenate(parts), np.vstack(jacs)


def _solve(model, q, x, R_meas, active, dims, w_o, prior, loss, f_scale, max_nfev):
    cache: dict = {}

    def both(theta):
        key = theta.tobytes()
        if key not in cache:
            cache.clear()
            cache[key] = _residuals(model, q, x, R_meas, theta, active, dims, w_o, prior)
        return cache[key]

    return optimize.least_squares(
        lambda t: both(t)[0],
        np.zeros(active.size),
        jac=lambda t: both(t)[1],
        # MINPACK's Levenberg-Marquardt for least squares (the prior rows make it
        # overdetermined at any N); the trust-region reflective method for a robust loss.
        method="lm" if loss == "linear" else "trf",
        loss=loss,
        f_scale=f_scale,
        x_scale=1.0,
        # Noise-free fits converge quadratically to round-off; these stop them there.
        ftol=1e-12,
        xtol=1e-12,
        gtol=1e-12,
        max_nfev=max_nfev,
    )


def _flip(model: ProductOfExponentials, *joints: int) -> ProductOfExponentials:
    """The model with the `joints`' axes turned round (a half turn of each frame about x)."""
    frames = model.frames.copy()
    for joint in joints:
        frames[joint, :3, :3] = frames[joint, :3, :3] @ np.diag([1.0, -1.0, -1.0])
    return ProductOfExponentials(
        frames, model.revolute, model.tip, model.limits, model.out_of_limits
    )


def _planar_active(model: ProductOfExponentials) -> np.ndarray:
    """Chart entries a planar chain fits: the in-plane shifts of its joints and the tip's x, y."""
    names = model.parameter_names(False)
    keep = [i for i, name in enumerate(names) if "shift" in name or name in ("tip x", "tip y")]
    return np.array(keep, dtype=np.int64)


def calibrate_chain(
    chain: KinematicChain | ProductOfExponentials,
    q,
    positions,
    rotations=None,
    *,
    loss: str = "linear",
    f_scale: float = 1e-3,
    prior_weight: float = 1e-6,
    orientation_weight: float = 0.1,
    max_nfev: int | None = 200,
    sign_search: bool = True,
) -> Calibration:
    """Fit a chain's product-of-exponentials parameters to measured tip poses.

    Parameters
    ----------
    chain : KinematicChain or ProductOfExponentials
        The initial chain: the source robot's, or the target's own description.
        For a planar chain (``chain.planar``) only the joints' in-plane points
        and the tip's x, y are fitted, from 2-column positions.
    q : array-like of shape (N, n_joints)
        The joint configurations of the measurements.
    positions : array-like of shape (N, 3), or (N, 2) for a planar chain
        Measured tip positions (m) in the base frame.
    rotations : array-like of shape (N, 3, 3), optional
        Measured tip orientations; fitted too when given.
    loss : {'linear', 'soft_l1', 'huber', 'cauchy', 'arctan'}, default='linear'
        :func:`scipy.optimize.least_squares`'s loss (robust ones for outliers).
    f_scale : float, default=1e-3
        The residual (m) where a robust loss turns over.
    prior_weight : float, default=1e-6
        Weight (m per unit) of the prior on the directions the data determine
        (those they cannot are pinned: see the module docstring).
    orientation_weight : float, default=0.1
        Metres a radian of orientation error counts as.
    max_nfev : int or None, default=200
        Most evaluations of the residual of one fit.
    sign_search : bool, default=True
        Try turning joint axes round when a first fit leaves more than 1 mm.

    Returns
    -------
    Calibration

    Raises
    ------
    ValueError
        For arrays of the wrong shape or non-finite values, or bad options.
    TypeError
        If `chain` is neither a chain nor a PoE model.
    """
    check_choice(loss, "loss", _LOSSES)
    check_real(f_scale, "f_scale", low=0.0, low_inclusive=False)
    check_real(prior_weight, "prior_weight", low=0.0, low_inclusive=False)
    check_real(orientation_weight, "orientation_weight", low=0.0, low_inclusive=False)
    check_int(max_nfev, "max_nfev", low=1, allow_none=True)
    if isinstance(chain, ProductOfExponentials):
        initial, planar = chain, False
    elif isinstance(chain, KinematicChain):
        initial, planar = ProductOfExponentials.from_chain(chain), chain.planar
    else:
        raise TypeError(
            "chain must be a KinematicChain or a ProductOfExponentials; got "
            f"{type(chain).__name__}."
        )
    q = as_2d_float(q, "q")
    if q.shape[1] != initial.n_joints:
        raise ValueError(
            f"q must have {initial.n_joints} columns (the chain's joints); got {q.shape[1]}."
        )
    width = 2 if planar else 3
    x = as_2d_float(positions, "positions")
    if x.shape != (q.shape[0], width):
        raise ValueError(
            f"positions must have shape ({q.shape[0]}, {width}), one tip position per row of q; "
            f"got {x.shape}."
        )
    R_meas = None
    if rotations is not None:
        if planar:
            raise ValueError("rotations are not fitted for planar chains; pass rotations=None.")
        R_meas = np.asarray(rotations, dtype=np.float64)
        if R_meas.shape != (q.shape[0], 3, 3) or not np.all(np.isfinite(R_meas)):
            raise ValueError(
                f"rotations must be finite, of shape ({q.shape[0]}, 3, 3); got {R_meas.shape}."
            )
    orientation = R_meas is not None
    n_full = initial.n_parameters(orientation)
    active = _planar_active(initial) if planar else np.arange(n_full)
    dims = np.arange(width)
    all_names = initial.parameter_names(orientation)
    names = tuple(all_names[i] for i in active)

    def fit(start, rows, budget):
        data = (q[rows], x[rows], None if R_meas is None else R_meas[rows], active, dims)
        prior, s, Vt, rank = _prior(start, *data, orientation_weight, prior_weight)
        res = _solve(start, *data, orientation_weight, prior, loss, f_scale, budget)
        return res, (s, Vt, rank)

    # Small dense problems: BLAS threads only contend (a 600 × 31 SVD is ~1 ms on one).
    with limit_threads(1):
        start, res, s, Vt, rank, flipped, n_eval = _search_and_fit(
            initial, fit, q.shape[0], width, sign_search and not planar, max_nfev
        )
    theta = np.zeros(n_full)
    theta[active] = res.x
    model = start.moved(theta, orientation)
    null = tuple(names[int(np.argmax(np.abs(v)))] for v in Vt[rank:])
    x_hat = model.fk(q)[:, dims]
    rmse = float(np.sqrt(np.mean(np.sum((x_hat - x) ** 2, axis=1))))
    o_rmse = None
    if orientation:
        R_hat = model.fk_pose(q)[:, :3, :3]
        angles = Rotation.from_matrix(R_hat @ np.swapaxes(R_meas, 1, 2)).magnitude()
        o_rmse = float(np.sqrt(np.mean(angles**2)))
    return Calibration(model.to_chain(planar=planar), model, initial, theta, names, rank,
                       len(names), s, null, rmse, o_rmse, n_eval, tuple(flipped))  # fmt: skip


def _search_and_fit(initial, fit, n_rows, width, sign_search, max_nfev):
    """The sign search (screened on a few rows, few iterations a trial), then the full fit."""
    everything = np.arange(n_rows)
    start, flipped, n_eval = initial, [], 0
    if sign_search:
        rows = np.unique(np.linspace(0, n_rows - 1, min(n_rows, _SCREEN_ROWS)).astype(int))
        res, _ = fit(start, rows, _SCREEN_NFEV)
        n_eval += int(res.nfev)
        # While the RMS tip-position error of the screening fit (its first residuals) is large:
        while np.sqrt(np.sum(res.fun[: rows.size * width] ** 2) / rows.size) > _SIGN_SEARCH_RMSE:
            free = [j for j in range(initial.n_joints) if j not in flipped]
            # Single flips first; when none halves the cost, pairs: two joints that turn
            # the other way (the xArm7's 5 and 6 against a Panda's) can each leave the
            # few-iteration screen stuck alone (measured: 2 of 4 draws of 1000 Panda
            # samples within +-0.6 rad of its ready posture, 25 mm left instead of 1e-11).
            for group in ([(j,) for j in free], list(combinations(free, 2))):
                trials = []
                for joints in group:
                    trial_res, _ = fit(_flip(start, *joints), rows, _SCREEN_NFEV)
                    n_eval += int(trial_res.nfev)
                    trials.append((trial_res.cost, joints, trial_res))
                if trials and min(trials, key=lambda t: t[0])[0] < 0.5 * res.cost:
                    break
            else:
                break
            _, joints, res = min(trials, key=lambda t: t[0])
            start = _flip(start, *joints)
            flipped.extend(joints)
    res, (s, Vt, rank) = fit(start, everything, max_nfev)
    n_eval += int(res.nfev)
    if flipped:  # the screening decided on a few rows: keep the flips if they win on all
        plain, plain_svd = fit(initial, everything, 2 * _SCREEN_NFEV)
        if plain.cost <= res.cost:
            plain, plain_svd = fit(initial, everything, max_nfev)
        n_eval += int(plain.nfev)
        if plain.cost <= res.cost:
            return initial, plain, *plain_svd, [], n_eval
    return start, res, s, Vt, rank, flipped, n_eval


def _prior(model, q, x, R_meas, active, dims, w_o, prior_weight):
    """The prior's rows, and the singular values, right vectors and rank of the data Jacobian.

    In the basis of its right singular vectors at the start, directions with a singular
    value above ``_RANK_RTOL`` of the largest get the weak `prior_weight`, the others
    (the configurations cannot determine them) are pinned with ``_PIN_WEIGHT``.
    """
    empty = np.zeros((0, active.size))
    _, J = _residuals(model, q, x, R_meas, np.zeros(active.size), active, dims, w_o, empty)
    s, Vt = _svd(J)
    rank = int(np.sum(s > _RANK_RTOL * s[0])) if s.size and s[0] > 0 else 0
    weights = np.where(np.arange(s.size) < rank, prior_weight, _PIN_WEIGHT)
    return weights[:, None] * Vt, s, Vt, rank


def _svd(J: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Singular values (padded with zeros to the number of columns) and right vectors."""
    if J.shape[0] < J.shape[1]:  # fewer equations than parameters: pad, the rest is null
        J = np.vstack([J, np.zeros((J.shape[1] - J.shape[0], J.shape[1]))])
    _, s, Vt = np.linalg.svd(J, full_matrices=False)
    return s, Vt
