"""An identified inverse-dynamics model: the arm's rigid-body regressor, friction and armature.

Inverse dynamics of a rigid arm is linear in its parameters (Atkeson, An &
Hollerbach 1986; Khalil & Dombre, ch. 12):

    tau = Y(q, qd, qdd) pi + diag(qd) f_v + diag(tanh(qd / v_c)) f_c + diag(qdd) I_a

with ``Y`` Pinocchio's joint-torque regressor on the arm's description
(``computeJointTorqueRegressor``; its kinematics are trusted, its inertias are
not), ``pi`` the ten inertial parameters of every moving body in its joint's
frame (Pinocchio's order ``[m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz,
I_yz, I_zz]``, the inertia about the frame's origin), viscous ``f_v`` and
Coulomb ``f_c`` friction and rotor inertia ``I_a`` per joint. The Coulomb sign
is smoothed as ``tanh(qd / v_c)`` with ``v_c = coulomb_velocity`` (0.05 rad/s):
it is the sign away from ``|qd| < 2 v_c`` and continuous through zero, so that
samples near rest do not see a jump the data cannot resolve.

:class:`IdentifiedDynamics` solves the least squares problem with a ridge
towards a prior (the description's own parameters by default, or any
parameters, e.g. another robot's identified ones):

    min ||W (A x - b)||² + alpha Σ_k c_k² (pi_k - pi0_k)² + eps Σ_k c_k² (phi_k - phi0_k)²

where each joint's equations are divided by that joint's torque spread (``W``:
the worst joint counts as much as the strongest), ``c_k`` is column ``k``'s RMS
(so ``alpha`` is dimensionless), ``pi`` the inertial parameters and ``phi`` the
friction and armature (the description knows nothing of them: a ridge of
``eps = 1e-8`` only keeps the system well posed). Directions the data cannot
identify (the unidentifiable combinations of Gautier's base parameters, e.g.
a first link's mass) stay at the prior. The prior's weight ``alpha`` is chosen
by K-fold cross-validation over a grid (the folds' summed nMSE).

A payload on the tip changes only the last body's parameters, so the last body
gets its own weight (``payload_alpha``; ``payload=False``: one weight for all):
the two are chosen together by cross-validation over the grid's pairs. Where the
description's other bodies are right, the data then choose to trust them and
identify only the load, friction and armature, about 28 unknowns of a six-joint
arm's 96 (on 400 noisy samples of the dynamics study's UR3 -> UR10 pair, median
of 10 runs: worst-joint nMSE 2.2e-4 -> 1.6e-4, closed loop 5.0e-4 -> 3.9e-4 rad;
BENCHMARKS.md, "Dynamics"); where they are wrong (every other body's mass and
inertia off by up to 20 %), the folds choose a weak prior for them too and the
fit is within 5 % of one weight's (0.83-1.05x in nMSE, 0.78-0.85x in the closed
loop). The grid runs to 1e6: in these units the data's weight is the number of
equations, ``n_samples x n_joints`` (2 400 at N = 400), so a weight of 1e2 does
not yet make the prior dominate.

Physical consistency (Wensing, Kim & Slotine 2017): every body's pseudo-inertia

    J = [[½ tr(I) 1 - I, h], [hᵀ, m]]      (h = m c)

must be positive definite (positive mass, positive-definite inertia, triangle
inequalities), and friction and armature non-negative. When the ridge solution
breaks this, it is projected (each ``J``'s eigenvalues floored, friction
clipped at zero) and refined with the same objective in the log-Cholesky
parametrisation of Rucker & Wensing (2022), ``J = U Uᵀ`` with ``U`` upper
triangular of positive diagonal, where every parameter vector is consistent:
so every fit's parameters are (checked at the end; :func:`is_consistent`). An
optimum on the boundary (a body the data want singular, which log-Cholesky
reaches only in the limit, where ``U Uᵀ`` rounds to semidefinite) has its
eigenvalues floored like the projection's, not discarded. The pseudo-inertia and
the chart are in :mod:`local_procrustes.models._inertia`.
"""

from __future__ import annotations

import numpy as np
from scipy import linalg
from scipy.optimize import least_squares
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.utils import check_random_state
from sklearn.utils.validation import check_is_fitted

from .._serialization import SerializableMixin
from .._threads import limit_threads
from .._validation import as_2d_float, check_int, check_n_features, check_paired, check_real
from ..robots.dynamics import ArmDynamics
from ._inertia import N_BODY as _N_BODY
from ._inertia import (
    is_consistent,
    params_of_theta,
    project,
    pseudo_inertia,
    theta_of_pseudo,
)

__all__ = ["IdentifiedDynamics", "is_consistent", "pseudo_inertia"]

_ALPHAS = tuple(float(a) for a in np.logspace(-8, 6, 29))
"""Default grid of prior weights: 1e-8 (the data alone) to 1e6 (the prior dominates up to
about 1e5 equations; see the module)."""
_FRICTION_RIDGE = 1e-8
"""Relative ridge of friction and armature towards their priors (only for a well-posed solve)."""


def _joint_weights(tau: np.ndarray) -> np.ndarray:
    spread = tau.std(axis=0)
    floor = 1e-9 * max(float(np.abs(tau).max()), 1e-300)
    return 1.0 / np.where(spread > floor, spread, max(floor, 1.0))


class IdentifiedDynamics(SerializableMixin, RegressorMixin, BaseEstimator):
    """Identified inverse dynamics ``[q, qd, qdd] -> tau`` of an arm with a known description.

    Parameters
    ----------
    arm : str, default='ur5'
        The arm whose description gives the kinematics and the regressor (a key of
        :data:`local_procrustes.robots.dynamics.ARMS`).
    prior : array-like of shape (10 * n_bodies,), optional
        The inertial parameters the ridge pulls towards (Pinocchio's order, body
        by body); None: the description's own. Another robot's identified
        :attr:`parameters_` on matching bodies is the prior of a target known
        only by its kinematics.
    bodies : sequence of int, optional
        Indices (0-based among the moving bodies; negative from the tip) of the
        bodies whose inertial parameters are identified; the others stay at the
        prior (e.g. ``[-1]``: a payload on a known arm). None: all.
    alpha : float, optional
        The prior's weight (dimensionless, see the module); None: chosen from
        `alphas` by `cv`-fold cross-validation.
    payload : bool, default=True
        Give the last body's prior its own weight, `payload_alpha` (a payload
        changes only that body; see the module). False: `alpha` for every body.
        Without effect when the last body is not identified or is the only one.
    payload_alpha : float, optional
        The last body's prior weight when `payload`; None: chosen from `alphas`
        by cross-validation, jointly with `alpha` when that is None too.
    alphas : sequence of float, optional
        The grid of `alpha` and `payload_alpha` (default 29 values log-spaced
        over 1e-8..1e6).
    cv : int, default=5
        Folds of the cross-validation (samples, not equations, are split).
    cv_shuffle : bool, default=True
        Folds of shuffled samples (independent states); False: contiguous
        blocks in the order given, for the rows of a log in time order, whose
        neighbours are nearly the same state (shuffled folds would score a
        sample by its neighbours and choose too weak a prior).
    friction : bool, default=True
        Identify viscous and Coulomb friction per joint.
    armature : bool, default=True
        Identify rotor inertia per joint.
    coulomb_velocity : float, default=0.05
        ``v_c`` of the smoothed Coulomb sign ``tanh(qd / v_c)`` (rad/s).
    random_state : int, RandomState or None
        Shuffles the cross-validation folds.

    Attributes
    ----------
    parameters_ : ndarray of shape (10 * n_bodies,)
        The identified inertial parameters, physically consistent.
    viscous_, coulomb_, armature_ : ndarray of shape (n_joints,)
        Friction and rotor inertia (zero when not identified); non-negative.
    alpha_ : float
        The prior weight used (of every body but the last when `payload`).
    payload_alpha_ : float
        The last body's prior weight used (``alpha_`` without a payload group).
    cv_errors_ : ndarray
        Cross-validated mean nMSE per grid value: shape (n_alphas,) for one
        weight, (n_alphas, n_alphas) (``alpha`` by ``payload_alpha``) for two,
        (n_alphas,) of the one searched when the other is given, empty when
        nothing was searched.
    projected_ : bool
        Whether the ridge solution broke physical consistency and was projected.
    n_features_in_ : int
        ``3 * n_joints``.
    n_outputs_ : int
        ``n_joints``.
    """

    def __init__(
        self,
        arm: str = "ur5",
        prior=None,
        bodies=None,
        alpha: float | None = None,
        alphas=None,
        payload: bool = True,
        payload_alpha: float | None = None,
        cv: int = 5,
        cv_shuffle: bool = True,
        friction: bool = True,
        armature: bool = True,
        coulomb_velocity: float = 0.05,
        random_state=None,
    ):
        self.arm = arm
        self.prior = prior
        self.bodies = bodies
        self.alpha = alpha
        self.alphas = alphas
        self.payload = payload
        self.payload_alpha = payload_alpha
        self.cv = cv
        self.cv_shuffle = cv_shuffle
        self.friction = friction
        self.armature = armature
        self.coulomb_velocity = coulomb_velocity
        self.random_state = random_state

    # -- the description -----------------------------------------------------------------
    def _model(self):
        cached = getattr(self, "_pin_model", None)
        if cached is None or cached[0] != self.arm:
            model = ArmDynamics(self.arm).model_nominal
            cached = (self.arm, model, model.createData())
            self._pin_model = cached
        return cached[1], cached[2]

    def nominal_parameters(self) -> np.ndarray:
        """The description's inertial parameters (the default prior), shape (10 * n_bodies,)."""
        model, _ = self._model()
        return np.concatenate(
            [model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)]
        )

    def joint_names(self) -> list[str]:
        """The description's joint names, in the order of the columns of ``X`` and ``y``."""
        model, _ = self._model()
        return [str(model.names[j]) for j in range(1, model.njoints)]

    def _split(self, X: np.ndarray, nj: int):
        return X[:, :nj], X[:, nj : 2 * nj], X[:, 2 * nj :]

    def _design(self, X: np.ndarray) -> np.ndarray:
        """The regressor rows ``[Y, diag(qd), diag(tanh(qd/v_c)), diag(qdd)]``, (n, nj, p)."""
        import pinocchio as pin

        model, data = self._model()
        nj = model.nv
        Q, V, A = self._split(X, nj)
        n_rb = _N_BODY * (model.njoints - 1)
        extra = 2 * nj * bool(self.friction) + nj * bool(self.armature)
        out = np.zeros((len(X), nj, n_rb + extra))
        for i in range(len(X)):
            out[i, :, :n_rb] = pin.computeJointTorqueRegressor(model, data, Q[i], V[i], A[i])
        col, diag = n_rb, np.arange(nj)
        if self.friction:
            out[:, diag, col + diag] = V
            out[:, diag, col + nj + diag] = np.tanh(V / self.coulomb_velocity)
            col += 2 * nj
        if self.armature:
            out[:, diag, col + diag] = A
        return out

    def _check_params(self, model) -> tuple[np.ndarray, np.ndarray]:
        n_bodies = model.njoints - 1
        if self.prior is None:
            prior = self.nominal_parameters()
        else:
            prior = np.asarray(self.prior, dtype=np.float64).reshape(-1)
            if prior.shape != (_N_BODY * n_bodies,) or not np.all(np.isfinite(prior)):
                raise ValueError(
                    f"prior must hold {_N_BODY} finite inertial parameters for each of the "
                    f"{n_bodies} bodies of {self.arm} ({_N_BODY * n_bodies} values); got shape "
                    f"{prior.shape}."
                )
            if not np.all(is_consistent(prior)):
                raise ValueError(
                    "prior must be physically consistent (positive-definite pseudo-inertia "
                    f"per body); bodies {np.flatnonzero(~is_consistent(prior)).tolist()} are not."
                )
        if self.bodies is None:
            bodies = np.arange(n_bodies)
        else:
            raw = np.asarray(self.bodies).reshape(-1)
            if raw.size == 0 or not np.issubdtype(raw.dtype, np.integer):
                raise TypeError(
                    f"bodies must be a non-empty sequence of ints; got {self.bodies!r}."
                )
            if np.any(raw >= n_bodies) or np.any(raw < -n_bodies):
                raise ValueError(
                    f"bodies must index the {n_bodies} moving bodies of {self.arm}; got "
                    f"{self.bodies!r}."
                )
            bodies = np.unique(raw % n_bodies)
        if self.alpha is not None:
            check_real(self.alpha, "alpha", low=0.0)
        if self.payload_alpha is not None:
            check_real(self.payload_alpha, "payload_alpha", low=0.0)
        if not isinstance(self.payload, (bool, np.bool_)):
            raise TypeError(f"payload must be a bool; got {self.payload!r}.")
        alphas = _ALPHAS if self.alphas is None else self.alphas
        alphas = np.asarray(alphas, dtype=np.float64).reshape(-1)
        if alphas.size == 0 or not np.all(np.isfinite(alphas)) or np.any(alphas < 0):
            raise ValueError(f"alphas must be non-negative finite numbers; got {self.alphas!r}.")
        check_int(self.cv, "cv", low=2)
        if not isinstance(self.cv_shuffle, (bool, np.bool_)):
            raise TypeError(f"cv_shuffle must be a bool; got {self.cv_shuffle!r}.")
        check_real(self.coulomb_velocity, "coulomb_velocity", low=0.0, low_inclusive=False)
        return prior, bodies, alphas

    # -- fit -------------------------------------------------------------------------------
    def fit(self, X, y, sample_weight=None) -> IdentifiedDynamics:
        """Identify the parameters from samples ``X = [q, qd, qdd]`` and torques ``y``.

        Parameters
        ----------
        X : array-like of shape (n_samples, 3 * n_joints)
        y : array-like of shape (n_samples, n_joints)
        sample_weight : array-like of shape (n_samples,), optional
            Positive weights of the samples' equations.
        """
        # Problems of ~80 unknowns: BLAS threads only add contention.
        with limit_threads(1):
            return self._fit(X, y, sample_weight)

    def _fit(self, X, y, sample_weight) -> IdentifiedDynamics:
        if y is None:
            raise ValueError(
                "IdentifiedDynamics requires y to be passed, but the target y is None; pass "
                "the torques of shape (n_samples, n_joints)."
            )
        if not isinstance(self.arm, str):
            raise TypeError(f"arm must be an arm's name (str); got {type(self.arm).__name__}.")
        X, T, _ = check_paired(X, y, min_rows=2)
        model, _ = self._model()
        nj = model.nv
        if X.shape[1] != 3 * nj or T.shape[1] != nj:
            raise ValueError(
                f"{self.arm} has {nj} joints: X must be [q, qd, qdd] with {3 * nj} columns and y "
                f"the {nj} joint torques; got X of shape {X.shape} and y of shape {T.shape}."
            )
        prior, bodies, alphas = self._check_params(model)
        w = np.ones(len(X)) if sample_weight is None else np.asarray(sample_weight, float)
        if w.shape != (len(X),) or not np.all(np.isfinite(w)) or np.any(w <= 0):
            raise ValueError(
                f"sample_weight must hold one positive finite weight per sample ({len(X)})."
            )
        n_rb = _N_BODY * (model.njoints - 1)
        D = self._design(X)
        p_extra = D.shape[2] - n_rb
        # Prior of the whole vector: inertial prior, zero friction, the description's armature.
        x0 = np.concatenate([prior, np.zeros(p_extra)])
        if self.armature:
            x0[-nj:] = model.armature
        # Free columns: the identified bodies' ten each, then friction and armature.
        free = np.concatenate(
            [(_N_BODY * bodies[:, None] + np.arange(_N_BODY)).ravel(), n_rb + np.arange(p_extra)]
        ).astype(np.int64)
        is_inertial = free < n_rb
        scale = _joint_weights(T) * np.sqrt(w)[:, None]
        Aw = D * scale[:, :, None]  # (n, nj, p)
        bw = (T - np.einsum("njp,p->nj", D, x0)) * scale  # residual of the prior
        A_free = Aw[:, :, free]
        c2 = np.mean(A_free.reshape(-1, free.size) ** 2, axis=0)
        c2 = np.maximum(c2, 1e-12 * max(float(c2.max()), 1e-300))
        # The ridge's groups: the bodies, the last body apart when it carries a payload
        # group, friction and armature (a fixed tiny ridge).
        last = is_inertial & (free // _N_BODY == model.njoints - 2)
        grouped = bool(self.payload) and last.any() and bool((is_inertial & ~last).any())
        if not grouped:
            last = np.zeros_like(last)
        bodies_penalty = np.where(is_inertial & ~last, c2, 0.0)
        payload_penalty = np.where(last, c2, 0.0)
        fixed = np.where(is_inertial, 0.0, _FRICTION_RIDGE * c2)

        alpha, payload_alpha, self.cv_errors_ = self._choose_weights(
            A_free, bw, bodies_penalty, payload_penalty, fixed, alphas, grouped
        )
        A2 = A_free.reshape(-1, free.size)
        b2 = bw.reshape(-1)
        ridge = alpha * bodies_penalty + payload_alpha * payload_penalty + fixed
        delta = _ridge_solve(A2.T @ A2, A2.T @ b2, ridge)
        x = x0.copy()
        x[free] += delta

        consistent = self._consistent(x, n_rb, p_extra)
        self.projected_ = not consistent
        if not consistent:
            x = self._refine(x, x0, free, A2, b2, ridge, n_rb, nj)
        if not self._consistent(x, n_rb, p_extra, rtol=0.0):
            raise RuntimeError(  # pragma: no cover - the refinement stays in the open set
                "identification ended on physically inconsistent parameters"
            )
        self.alpha_ = alpha
        self.payload_alpha_ = payload_alpha
        self.parameters_ = x[:n_rb].copy()
        extra = x[n_rb:]
        zeros = np.zeros(nj)
        self.viscous_ = extra[:nj].copy() if self.friction else zeros
        self.coulomb_ = extra[nj : 2 * nj].copy() if self.friction else zeros.copy()
        self.armature_ = extra[-nj:].copy() if self.armature else zeros.copy() + model.armature
        self.n_features_in_ = 3 * nj
        self.n_outputs_ = nj
        return self

    @staticmethod
    def _consistent(x: np.ndarray, n_rb: int, p_extra: int, rtol: float = 0.0) -> bool:
        return bool(np.all(is_consistent(x[:n_rb], rtol=rtol)) and np.all(x[n_rb:] >= 0))

    def _choose_weights(self, A, b, bodies_penalty, payload_penalty, fixed, alphas, grouped):
        """(alpha, payload_alpha, cv errors): the given weights, the others by CV."""
        a_given, p_given = self.alpha is not None, self.payload_alpha is not None
        if not grouped:
            # One weight for every body (payload_alpha has no body of its own to weigh).
            penalty = bodies_penalty + payload_penalty
            if a_given:
                return float(self.alpha), float(self.alpha), np.empty(0)
            errors = self._cross_validate(A, b, [penalty], [alphas], fixed)
            alpha = float(alphas[int(np.argmin(errors))])
            return alpha, alpha, errors
        if a_given and p_given:
            return float(self.alpha), float(self.payload_alpha), np.empty(0)
        if a_given or p_given:
            # One weight given: the other's grid, the given one as a fixed ridge.
            known = float(self.alpha) if a_given else float(self.payload_alpha)
            searched = payload_penalty if a_given else bodies_penalty
            other = bodies_penalty if a_given else payload_penalty
            errors = self._cross_validate(A, b, [searched], [alphas], fixed + known * other)
            found = float(alphas[int(np.argmin(errors))])
            return (known, found, errors) if a_given else (found, known, errors)
        errors = self._cross_validate(
            A, b, [bodies_penalty, payload_penalty], [alphas, alphas], fixed
        )
        i, j = np.unravel_index(int(np.argmin(errors)), errors.shape)
        return float(alphas[i]), float(alphas[j]), errors

    def _cross_validate(self, A, b, penalties, grids, fixed) -> np.ndarray:
        """Mean nMSE of the folds for every combination of the grids' weights.

        ``penalties[g]`` is group ``g``'s ridge shape, weighted by ``grids[g]``; the
        result has one axis per group. All combinations of a fold are solved in
        one batched call (a 29 x 29 grid of ~96 unknowns: ~0.1 s a fold).
        """
        n = len(A)
        k = min(self.cv, n)
        if self.cv_shuffle:
            folds = np.array_split(check_random_state(self.random_state).permutation(n), k)
        else:
            folds = np.array_split(np.arange(n), k)
        mesh = np.meshgrid(*[np.asarray(g, dtype=np.float64) for g in grids], indexing="ij")
        shape = mesh[0].shape
        ridges = fixed + sum(w.reshape(-1, 1) * pen for w, pen in zip(mesh, penalties, strict=True))
        errors = np.zeros(ridges.shape[0])
        p = A.shape[2]
        G_all = np.einsum("njp,njq->pq", A, A)
        r_all = np.einsum("njp,nj->p", A, b)
        diag = np.arange(p)
        for test in folds:
            At, bt = A[test], b[test]
            G = G_all - np.einsum("njp,njq->pq", At, At)
            r = r_all - np.einsum("njp,nj->p", At, bt)
            At2, bt2 = At.reshape(-1, p), bt.reshape(-1)
            for chunk in np.array_split(np.arange(len(ridges)), max(1, len(ridges) // 64)):
                M = np.broadcast_to(G, (len(chunk), p, p)).copy()
                M[:, diag, diag] += ridges[chunk]
                try:
                    delta = np.linalg.solve(M, np.broadcast_to(r, (len(chunk), p))[..., None])
                    delta = delta[..., 0]
                except np.linalg.LinAlgError:
                    delta = np.stack([_ridge_solve(G, r, ridge) for ridge in ridges[chunk]])
                # Equations are scaled by the joints' spreads: squared residuals are nMSE units.
                errors[chunk] += np.sum((delta @ At2.T - bt2) ** 2, axis=1)
        return (errors / (n * A.shape[1])).reshape(shape)

    def _refine(self, x, x0, free, A2, b2, ridge, n_rb, nj):
        """The ridge objective in log-Cholesky parameters, from the projected solution."""
        bodies = np.unique(free[free < n_rb] // _N_BODY)
        extra_idx = free[free >= n_rb]
        # ||A2 d - b2||² = ||R d - Qᵀ b2||² + const (A2 = QR): the search then works on
        # p + p rows, whatever the number of samples.
        Qm, A2 = np.linalg.qr(A2)
        b2 = Qm.T @ b2
        start = x.copy()
        start[:n_rb] = project(x[:n_rb])
        start[n_rb:] = np.maximum(x[n_rb:], 0.0)
        theta0 = theta_of_pseudo(pseudo_inertia(start[:n_rb])[bodies]).reshape(-1)
        # Columns of the free parameters in A2's order (free = bodies' tens, then extras).
        n_theta = theta0.size
        sqrt_ridge = np.sqrt(ridge)
        x0_free = x0[free]

        def unpack(z):
            params, dparams = params_of_theta(z[:n_theta])
            xf = np.concatenate([params.reshape(-1), z[n_theta:]])
            return xf, dparams

        def residual(z):
            xf, _ = unpack(z)
            delta = xf - x0_free
            return np.concatenate([A2 @ delta - b2, sqrt_ridge * delta])

        def jacobian(z):
            _, dparams = unpack(z)
            dx = linalg.block_diag(*dparams) if len(dparams) else np.zeros((0, 0))
            full = np.zeros((free.size, z.size))
            full[:n_theta, :n_theta] = dx
            full[n_theta:, n_theta:] = np.eye(z.size - n_theta)
            return np.vstack([A2 @ full, sqrt_ridge[:, None] * full])

        z0 = np.concatenate([theta0, start[extra_idx]])
        lower = np.r_[np.full(n_theta, -np.inf), np.zeros(extra_idx.size)]
        res = least_squares(
            residual,
            z0,
            jac=jacobian,
            bounds=(lower, np.full(z0.size, np.inf)),
            method="trf",
            max_nfev=100,
        )
        xf, _ = unpack(res.x)
        out = start.copy()
        out[free] = xf
        if not self._consistent(out, n_rb, 0):
            # The optimum can lie on the boundary of the consistent set (a body the data
            # want degenerate, e.g. with the unidentifiable directions free): log-Cholesky
            # reaches it only as an exponent runs off, and J = U U^T rounds to semidefinite.
            # Floor its eigenvalues as the start's were: a move of ~1e-6 of the body's scale,
            # where returning the start would throw the whole search away.
            inertial = free[free < n_rb]
            out[inertial] = project(out[:n_rb])[inertial]
        # The projected start is consistent by construction: keep it if the search did not
        # improve on it.
        start_cost = float(np.sum(residual(z0) ** 2))
        delta = out[free] - x0_free
        cost = float(np.sum((A2 @ delta - b2) ** 2) + np.sum((sqrt_ridge * delta) ** 2))
        if not self._consistent(out, n_rb, 0) or cost > start_cost:
            return start
        return out

    # -- predict ---------------------------------------------------------------------------
    def predict(self, X) -> np.ndarray:
        """Torques, shape (n_samples, n_joints)."""
        check_is_fitted(self, "parameters_")
        X = as_2d_float(X, "X")
        check_n_features(X, self.n_features_in_, "IdentifiedDynamics", "X")
        import pinocchio as pin

        model, _ = self._model()
        identified = self._identified_model(model)
        data = identified.createData()
        nj = model.nv
        Q, V, A = self._split(X, nj)
        out = np.empty((len(X), nj))
        for i in range(len(X)):
            out[i] = pin.rnea(identified, data, Q[i], V[i], A[i])
        return out + V * self.viscous_ + self.coulomb_ * np.tanh(V / self.coulomb_velocity)

    def _identified_model(self, model):
        """The description with the identified inertias and armature (RNEA: 2 us a sample,
        against 100 us for the regressor; the same torques up to rounding)."""
        import pinocchio as pin

        cached = getattr(self, "_rnea_model", None)
        key = (self.arm, self.parameters_.tobytes(), self.armature_.tobytes())
        if cached is not None and cached[0] == key:
            return cached[1]
        identified = model.copy()
        P = self.parameters_.reshape(-1, _N_BODY)
        for j in range(1, model.njoints):
            identified.inertias[j] = pin.Inertia.FromDynamicParameters(P[j - 1])
        identified.armature = self.armature_.copy()
        self._rnea_model = (key, identified)
        return identified

    def base_parameter_error(self, reference: np.ndarray, X) -> float:
        """Largest error of the identifiable combinations against `reference`, relative.

        The parameter error ``x - x_ref`` projected on the row space of the
        regressor at states `X` (the directions the data identify), as
        ``max |A (x - x_ref)| / max |A x_ref|``: zero when the two models give
        the same torques at every state of `X`.
        """
        check_is_fitted(self, "parameters_")
        D = self._design(as_2d_float(X, "X"))
        x = np.concatenate(
            [self.parameters_]
            + ([self.viscous_, self.coulomb_] if self.friction else [])
            + ([self.armature_] if self.armature else [])
        )
        ref = np.asarray(reference, dtype=np.float64).reshape(-1)
        A = D.reshape(-1, D.shape[2])
        return float(np.abs(A @ (x - ref)).max() / np.abs(A @ ref).max())

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        tags.target_tags.single_output = False
        tags.target_tags.required = True
        return tags

    # -- save / load -----------------------------------------------------------------------
    def _get_state(self):
        state = {
            "alpha_": self.alpha_,
            "payload_alpha_": self.payload_alpha_,
            "projected_": bool(self.projected_),
            "n_features_in_": int(self.n_features_in_),
            "n_outputs_": int(self.n_outputs_),
        }
        arrays = {
            "parameters_": self.parameters_,
            "viscous_": self.viscous_,
            "coulomb_": self.coulomb_,
            "armature_": self.armature_,
            "cv_errors_": self.cv_errors_,
        }
        return state, arrays

    def _set_state(self, state, arrays):
        self.alpha_ = float(state["alpha_"])
        # Files written before the payload group had one weight for every body.
        self.payload_alpha_ = float(state.get("payload_alpha_", self.alpha_))
        self.projected_ = bool(state["projected_"])
        self.n_features_in_ = int(state["n_features_in_"])
        self.n_outputs_ = int(state["n_outputs_"])
        for name in ("parameters_", "viscous_", "coulomb_", "armature_", "cv_errors_"):
            setattr(self, name, np.asarray(arrays[name], dtype=np.float64))
        model, _ = self._model()
        nj = model.nv
        if (
            self.parameters_.shape != (_N_BODY * (model.njoints - 1),)
            or self.n_features_in_ != 3 * nj
            or any(getattr(self, k).shape != (nj,) for k in ("viscous_", "coulomb_", "armature_"))
        ):
            raise ValueError(f"the stored arrays do not fit the arm {self.arm}")


def _ridge_solve(G: np.ndarray, r: np.ndarray, ridge: np.ndarray) -> np.ndarray:
    """``(G + diag(ridge))⁻¹ r`` by Cholesky (symmetric positive definite once ridged)."""
    M = G + np.diag(ridge)
    try:
        return linalg.cho_solve(linalg.cho_factor(M, lower=True, check_finite=False), r)
    except linalg.LinAlgError:
        return linalg.lstsq(M, r, check_finite=False)[0]
