"""Position inverse kinematics: damped least squares (Levenberg–Marquardt) within joint limits.

Each iteration solves ``(J Jᵀ + λ² I) y = e`` and steps ``Δq = Jᵀ y`` (the
damped least-squares step; the ``n_joints × n_joints`` form is used when the
chain has fewer joints than outputs). The damping ``λ`` adapts per target as in
Levenberg–Marquardt: it shrinks after a step that lowers the error and grows
after one that does not, so the solver moves like Gauss–Newton (quadratic
convergence) near a solution and like gradient descent far from one. Joint
limits are respected by projection: a joint sitting on a bound whose step
points outward is frozen for that step and the step is recomputed without it.

The iterations run in a compiled (numba) loop over the targets
(:mod:`._lm_kernel`): NumPy's per-call overhead would otherwise dominate
these tiny steps, in batch and even more in trajectory mode.

This module sits on top of :mod:`.chain` and reads a chain through its public
interface only (``transforms``, ``revolute``, ``limits``, ``n_outputs``); the
chain knows nothing of IK (the split of robotics-toolbox-python's ``ETS`` and
``IK`` modules).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .._validation import as_generator, as_rows, check_int, check_real
from . import _lm_kernel as _kernel
from .chain import KinematicChain

__all__ = ["IKResult", "solve_ik"]

_MAX_STEP = 0.5  # largest change of one joint per iteration (rad or m), a crude trust region


class IKResult(NamedTuple):
    """What :func:`solve_ik` found, one entry per target (scalars for a single 1-D target).

    Attributes
    ----------
    q : ndarray of shape (N, n_joints)
        Solutions within the joint limits (for a failed target, the best
        configuration found).
    success : ndarray of bool, shape (N,)
        ``residual <= tol``.
    residual : ndarray of shape (N,)
        ``||fk(q) - x_target||`` in metres.
    iterations : ndarray of int, shape (N,)
        Levenberg–Marquardt iterations spent on each target, summed over its
        attempts (restarts included).
    """

    q: np.ndarray
    success: np.ndarray
    residual: np.ndarray
    iterations: np.ndarray


def _kernel_args(chain: KinematicChain):
    low = np.ascontiguousarray(chain.limits[:, 0])
    high = np.ascontiguousarray(chain.limits[:, 1])
    cap = np.minimum(_MAX_STEP, np.maximum(0.5 * (high - low), 1e-300))
    return chain.transforms, chain.revolute, low, high, cap, chain.n_outputs


def _lm(
    chain: KinematicChain, X: np.ndarray, Q: np.ndarray, tol: float, max_iter: int, lam0: float
):
    """Levenberg–Marquardt from seeds Q (N, n) for every target: (q, residual, iterations)."""
    return _kernel.lm_batch(
        *_kernel_args(chain),
        np.ascontiguousarray(X),
        np.ascontiguousarray(Q, dtype=np.float64),
        float(tol),
        int(max_iter),
        float(lam0),
    )


def _check_targets(chain: KinematicChain, x_targets):
    X, was_1d = as_rows(x_targets, "x_targets")
    if X.shape[1] != chain.n_outputs:
        raise ValueError(
            f"x_targets must have {chain.n_outputs} columns (the chain's end-effector "
            f"{'(x, y)' if chain.n_outputs == 2 else '(x, y, z)'}); "
            f"got shape {np.shape(x_targets)}."
        )
    return X, was_1d


def solve_ik(
    chain: KinematicChain,
    x_targets,
    q0,
    *,
    tol: float = 1e-10,
    max_iter: int | None = None,
    damping: float = 1e-3,
    restarts: int = 3,
    random_state=0,
) -> IKResult:
    """Joint configurations that put the end effector on the targets.

    Parameters
    ----------
    chain : KinematicChain
    x_targets : array-like of shape (N, n_outputs) or (n_outputs,)
        End-effector positions to reach.
    q0 : array-like of shape (n_joints,) or (N, n_joints)
        Seeds. Shape (n_joints,) selects **trajectory mode**: the targets are
        tracked in order, each seeded from the previous solutions (linear
        extrapolation of the last two, falling back to the previous solution),
        so that postures stay continuous along a path. Shape (N, n_joints)
        selects **batch mode**: one seed per target, all solved independently
        and vectorised over N. Seeds outside the limits are clipped onto them.
    tol : float, default=1e-10
        Success threshold on the Euclidean position residual (metres).
    max_iter : int, optional
        Iterations per attempt (default 100).
    damping : float, default=1e-3
        Initial Levenberg–Marquardt damping λ (metres); it adapts per target.
    restarts : int, default=3
        Extra attempts for targets that fail: in batch mode from seeds drawn
        uniformly within the limits; in trajectory mode from the previous
        solution without extrapolation, then ``q0``, then random seeds. The
        attempt with the smallest residual is kept.
    random_state : int, RandomState, Generator or None, default=0
        Seeds of the restarts (a fixed default, so results are reproducible).

    Returns
    -------
    IKResult
        ``(q, success, residual, iterations)``, see :class:`IKResult`.
        Unreachable targets get success False and their smallest residual
        found, never an exception. A 1-D ``x_targets`` (one target) gives q of
        shape (n_joints,) and scalar success, residual and iterations.

    Examples
    --------
    >>> import numpy as np
    >>> from local_procrustes.robots import planar_2link, solve_ik
    >>> arm = planar_2link(0.3, 0.25)
    >>> result = solve_ik(arm, arm.fk(np.array([[0.4, 0.9]])), np.array([[0.5, 0.5]]))
    >>> bool(result.success[0]), np.round(result.q, 6)
    (True, array([[0.4, 0.9]]))
    """
    X, single = _check_targets(chain, x_targets)
    check_real(tol, "tol", low=0.0, low_inclusive=False)
    check_real(damping, "damping", low=0.0, low_inclusive=False)
    check_int(max_iter, "max_iter", low=1, allow_none=True)
    check_int(restarts, "restarts", low=0)
    max_iter = 100 if max_iter is None else int(max_iter)
    n = chain.n_joints
    q0 = np.asarray(q0, dtype=np.float64) if not isinstance(q0, str) else None
    if q0 is None or q0.ndim not in (1, 2) or q0.shape[-1] != n:
        raise ValueError(
            f"q0 must have shape ({n},) (trajectory mode) or (N, {n}) (batch mode, one seed per "
            f"target); got shape {None if q0 is None else q0.shape}."
        )
    if not np.all(np.isfinite(q0)):
        raise ValueError("q0 must hold finite numbers (no NaN or infinity).")
    low, high = chain.limits[:, 0], chain.limits[:, 1]
    rng = as_generator(random_state)

    if q0.ndim == 2:
        if q0.shape[0] != X.shape[0]:
            raise ValueError(
                f"batch mode needs one seed per target: q0 has {q0.shape[0]} rows but x_targets "
                f"has {X.shape[0]}."
            )
        q, err, iterations = _lm(chain, X, q0, tol, max_iter, damping)
        for _ in range(restarts):
            fail = np.flatnonzero(err > tol)
            if fail.size == 0:
                break
            seeds = rng.uniform(low, high, size=(fail.size, n))
            q_r, err_r, it_r = _lm(chain, X[fail], seeds, tol, max_iter, damping)
            iterations[fail] += it_r
            better = err_r < err[fail]
            q[fail[better]], err[fail[better]] = q_r[better], err_r[better]
    else:
        q_start = np.clip(q0, low, high)
        random_seeds = rng.uniform(low, high, size=(X.shape[0], restarts, n))
        q, err, iterations = _kernel.lm_track(
            *_kernel_args(chain),
            np.ascontiguousarray(X),
            np.ascontiguousarray(q_start),
            float(tol),
            int(max_iter),
            float(damping),
            int(restarts),
            random_seeds,
        )
    success = err <= tol
    if single:
        return IKResult(q[0], bool(success[0]), float(err[0]), int(iterations[0]))
    return IKResult(q, success, err, iterations)
