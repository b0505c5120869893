"""Paired datasets of two robots in the paper's layout ``z = [theta, x]``.

* :func:`paired_samples`: correspondence by joint configuration (both arms
  take the same ``theta``; Sec. IV-A/B), for arms with the same number of joints.
* :func:`workspace_samples`: a Cartesian trajectory (circle or line) inside
  the workspace both arms reach, tracked with inverse kinematics on each (Sec. IV-C).
* :func:`workspace_pairs`: correspondence by end-effector position for arms
  that share no joint space (different numbers of joints), from random paths
  tracked by both arms.
"""

from __future__ import annotations

import warnings
from typing import NamedTuple

import numpy as np
from scipy.spatial import cKDTree

from ._validation import as_2d_float, as_generator, check_choice, check_int, check_real
from .robots import IKResult, KinematicChain, solve_ik

__all__ = [
    "WorkspacePairs",
    "WorkspaceTrajectory",
    "circle_path",
    "line_path",
    "paired_samples",
    "split_joints",
    "workspace_pairs",
    "workspace_samples",
]


def _check_chain(chain, name: str) -> None:
    if not isinstance(chain, KinematicChain):
        raise TypeError(f"{name} must be a KinematicChain; got {type(chain).__name__}.")


def _check_same_outputs(source: KinematicChain, target: KinematicChain) -> None:
    if source.n_outputs != target.n_outputs:
        raise ValueError(
            "source and target must have end effectors in the same space to share a workspace; "
            f"got n_outputs {source.n_outputs} (source) and {target.n_outputs} (target) — e.g. a "
            "planar arm and a spatial one."
        )


def paired_samples(
    source: KinematicChain, target: KinematicChain, n: int, random_state=None
) -> tuple[np.ndarray, np.ndarray]:
    """Row-paired samples with the same joint configuration on both arms.

    The configurations are drawn uniformly within the joint limits both arms
    admit (the intersection of their limits).

    Returns
    -------
    Z_source : ndarray of shape (n, n_joints + source.n_outputs)
        Rows ``[theta, x_source(theta)]``.
    Z_target : ndarray of shape (n, n_joints + target.n_outputs)
        Rows ``[theta, x_target(theta)]``, the same ``theta`` row for row.
    """
    _check_chain(source, "source")
    _check_chain(target, "target")
    check_int(n, "n", low=1)
    if source.n_joints != target.n_joints:
        raise ValueError(
            "paired_samples pairs equal joint configurations, so both arms need the same number "
            f"of joints; got {source.n_joints} (source) and {target.n_joints} (target). Use "
            "workspace_pairs to pair by end-effector position instead."
        )
    low = np.maximum(source.limits[:, 0], target.limits[:, 0])
    high = np.minimum(source.limits[:, 1], target.limits[:, 1])
    if np.any(low > high):
        j = int(np.flatnonzero(low > high)[0])
        raise ValueError(f"the joint limits of source and target do not overlap at joint {j}.")
    theta = as_generator(random_state).uniform(low, high, size=(n, source.n_joints))
    return (
        np.hstack([theta, source.fk(theta)]),
        np.hstack([theta, target.fk(theta)]),
    )


def split_joints(Z, n_joints: int) -> tuple[np.ndarray, np.ndarray]:
    """Split rows ``[theta, x]`` into ``theta`` (N, n_joints) and ``x`` (N, width - n_joints)."""
    Z = as_2d_float(Z, "Z")
    check_int(n_joints, "n_joints", low=1)
    if n_joints >= Z.shape[1]:
        raise ValueError(
            f"Z has {Z.shape[1]} columns, so n_joints must be below that (rows are [theta, x]); "
            f"got n_joints={n_joints}."
        )
    return Z[:, :n_joints].copy(), Z[:, n_joints:].copy()


# -- paths ---------------------------------------------------------------------------------------


def _plane_basis(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    nrm = normal / np.linalg.norm(normal)
    helper = np.array([1.0, 0.0, 0.0]) if abs(nrm[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(nrm, helper)
    u /= np.linalg.norm(u)
    return u, np.cross(nrm, u)


def circle_path(
    center, radius: float, n_points: int = 200, normal=None, phase: float = 0.0
) -> np.ndarray:
    """Points on a circle, shape (n_points, dim) with dim = len(center) (2 or 3).

    The points are evenly spaced, starting at angle ``phase``, without
    repeating the first point. In 3-D the circle lies in the plane through
    ``center`` perpendicular to ``normal`` (default: the z axis, a horizontal circle).
    """
    c = np.asarray(center, dtype=np.float64)
    if c.shape not in ((2,), (3,)) or not np.all(np.isfinite(c)):
        raise ValueError(f"center must be a finite 2-D or 3-D point; got {center!r}.")
    check_real(radius, "radius", low=0.0, low_inclusive=False)
    check_int(n_points, "n_points", low=1)
    check_real(phase, "phase")
    phi = phase + np.linspace(0.0, 2 * np.pi, n_points, endpoint=False)
    if c.size == 2:
        if normal is not None:
            raise ValueError("normal is only meaningful for 3-D circles.")
        return c + radius * np.column_stack([np.cos(phi), np.sin(phi)])
    nrm = np.array([0.0, 0.0, 1.0]) if normal is None else np.asarray(normal, dtype=np.float64)
    if nrm.shape != (3,) or not np.all(np.isfinite(nrm)) or np.linalg.norm(nrm) == 0:
        raise ValueError(f"normal must be a non-zero finite 3-vector; got {normal!r}.")
    u, v = _plane_basis(nrm)
    return c + radius * (np.cos(phi)[:, None] * u + np.sin(phi)[:, None] * v)


def line_path(start, end, n_points: int = 200) -> np.ndarray:
    """``n_points`` evenly spaced points from ``start`` to ``end`` (both included)."""
    a = np.asarray(start, dtype=np.float64)
    b = np.asarray(end, dtype=np.float64)
    if a.ndim != 1 or a.shape != b.shape or not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        raise ValueError(
            f"start and end must be finite points of the same dimension; got {start!r}, {end!r}."
        )
    check_int(n_points, "n_points", low=2)
    s = np.linspace(0.0, 1.0, n_points)[:, None]
    return a + s * (b - a)


# Iterations per IK attempt while building datasets: from a nearby seed LM converges in
# well under 20; the cap bounds the time spent on the many unreachable candidates.
_TRACK_ITER = 50


class _Reach:
    """Batch reachability of Cartesian points for one arm, seeded by the nearest sampled posture."""

    def __init__(self, chain: KinematicChain, n_probe: int, rng, tol: float) -> None:
        self.chain = chain
        self.tol = tol
        self.q_table = chain.sample(n_probe, rng)
        self.x_table = chain._fk(self.q_table)
        self.tree = cKDTree(self.x_table)

    def solve(self, X: np.ndarray, restarts: int = 1) -> IKResult:
        _, idx = self.tree.query(X)
        return solve_ik(self.chain, X, self.q_table[idx], tol=self.tol, restarts=restarts)


class WorkspaceTrajectory(NamedTuple):
    """A Cartesian path tracked by two arms (see :func:`workspace_samples`)."""

    x_path: np.ndarray
    q_source: np.ndarray
    q_target: np.ndarray
    success_source: np.ndarray
    success_target: np.ndarray
    residual_source: np.ndarray
    residual_target: np.ndarray


def _track(chain: KinematicChain, path: np.ndarray, q_first: np.ndarray, tol: float) -> IKResult:
    return solve_ik(chain, path, q_first, tol=tol)


def workspace_samples(
    source: KinematicChain,
    target: KinematicChain,
    n_points: int = 200,
    shape: str = "circle",
    random_state=None,
    *,
    center=None,
    radius: float | None = None,
    normal=None,
    start=None,
    end=None,
    n_probe: int = 2000,
    max_tries: int = 50,
    tol: float = 1e-10,
) -> WorkspaceTrajectory:
    """A Cartesian trajectory in the workspace common to two arms, tracked by IK on each.

    Without an explicit geometry (``center``/``radius`` for a circle,
    ``start``/``end`` for a line), candidates are drawn at random around
    points both arms reach (found from ``n_probe`` sampled postures of the
    source and batch IK on the target), and the first candidate whose every
    point both arms reach is kept. Each arm then tracks the path in order with
    :meth:`KinematicChain.ik` in trajectory mode, seeded at the first point, so
    postures are continuous along the path.

    Parameters
    ----------
    source, target : KinematicChain
        Arms with the same ``n_outputs`` (joint counts may differ).
    n_points : int, default=200
    shape : {"circle", "line"}, default="circle"
    random_state : int, RandomState, Generator or None
    center, radius, normal : optional
        Circle geometry (see :func:`circle_path`); any missing part is searched.
    start, end : optional
        Line end points; if either is missing both are searched.
    n_probe : int, default=2000
        Sampled postures per arm used to find shared points and IK seeds.
    max_tries : int, default=50
        Candidate paths tried before giving up.
    tol : float, default=1e-10
        IK tolerance (metres).

    Returns
    -------
    WorkspaceTrajectory
        ``x_path`` (n_points, n_outputs); ``q_source``, ``q_target`` the joint
        trajectories; per-point success flags and residuals of each arm. If no
        candidate is tracked everywhere by both arms, the best one is returned
        with its failures flagged and a RuntimeWarning.
    """
    _check_chain(source, "source")
    _check_chain(target, "target")
    _check_same_outputs(source, target)
    check_choice(shape, "shape", ("circle", "line"))
    check_int(n_points, "n_points", low=2)
    check_int(n_probe, "n_probe", low=10)
    check_int(max_tries, "max_tries", low=1)
    rng = as_generator(random_state)
    dim = source.n_outputs

    fixed = (
        (center is not None and radius is not None)
        if shape == "circle"
        else (start is not None and end is not None)
    )
    if fixed:
        path = (
            circle_path(center, radius, n_points, normal)
            if shape == "circle"
            else line_path(start, end, n_points)
        )
        if path.shape[1] != dim:
            raise ValueError(f"the path must be {dim}-D like the arms' end effectors.")
    reach_s, reach_t = _Reach(source, n_probe, rng, tol), _Reach(target, n_probe, rng, tol)
    if fixed:
        candidates = [path]
    else:
        common = reach_s.x_table[reach_t.solve(reach_s.x_table, restarts=0).success]
        if common.shape[0] < 2:
            raise ValueError("the two arms share (almost) no workspace: no common point found.")
        scale = float(np.median(np.linalg.norm(common - common.mean(axis=0), axis=1)))
        candidates = _candidate_paths(
            shape, common, scale, n_points, max_tries, rng, center, radius, normal, dim
        )

    best, best_fail = None, np.inf
    for path in candidates:
        # A cheap vectorised check of every point first; only then the sequential tracking.
        qs, oks, _, _ = reach_s.solve(path)
        qt, okt, _, _ = reach_t.solve(path)
        if not (oks.all() and okt.all()) and not fixed:
            continue
        q_s, s_s, r_s, _ = _track(source, path, qs[0], tol)
        q_t, s_t, r_t, _ = _track(target, path, qt[0], tol)
        fails = int((~s_s).sum() + (~s_t).sum())
        if fails < best_fail:
            best, best_fail = WorkspaceTrajectory(path, q_s, q_t, s_s, s_t, r_s, r_t), fails
        if fails == 0:
            return best
    if best is None:
        raise ValueError(
            f"no {shape} of {n_points} points found that both arms reach after {max_tries} tries; "
            "give the geometry explicitly or raise max_tries."
        )
    warnings.warn(
        f"workspace_samples: the best {shape} found has {best_fail} point(s) that an arm could "
        "not reach; see success_source / success_target.",
        RuntimeWarning,
        stacklevel=2,
    )
    return best


def _candidate_paths(shape, common, scale, n_points, max_tries, rng, center, radius, normal, dim):
    for k in range(max_tries):
        # Sizes shrink geometrically with the tries: large paths first, then
        # smaller ones that fit in thin or non-convex shared workspaces.
        size = scale * 0.4 * 0.9**k * rng.uniform(0.7, 1.0)
        if shape == "circle":
            c = common[rng.integers(common.shape[0])] if center is None else center
            r = size if radius is None else radius
            path = circle_path(c, r, n_points, normal if dim == 3 else None)
        else:
            a = common[rng.integers(common.shape[0])]
            d = rng.normal(size=dim)
            path = line_path(a, a + size * 2.0 * d / np.linalg.norm(d), n_points)
        yield path


# -- correspondences by end-effector position (arms of different joint counts) -----------------


class WorkspacePairs(NamedTuple):
    """Pairs matched by end-effector position (see :func:`workspace_pairs`)."""

    Z_source: np.ndarray
    Z_target: np.ndarray
    n_candidates: int
    n_unreachable: int
    path_index: np.ndarray


def _pick_driver(tables: dict, rng, n_probe: int = 300) -> str:
    """The arm whose sampled end-effector positions the other arm reaches more often."""
    rate = {}
    for drive, follow in (("source", "target"), ("target", "source")):
        x = tables[drive].x_table[rng.choice(tables[drive].x_table.shape[0], n_probe)]
        rate[drive] = tables[follow].solve(x, restarts=0).success.mean()
    return "source" if rate["source"] >= rate["target"] else "target"


def _track_many(chain, paths, q_first, tol, fallback_seeds):
    """Track P paths (P, T, m) at once: step t solves all P targets in one batch IK call,
    each seeded by extrapolating its own path's last two solutions.

    A point that fails is retried from ``fallback_seeds(t)`` (a list of (P, n_joints)
    seed arrays) but never from random seeds, so that postures do not jump to another
    IK branch mid-path.
    """
    P, T, _ = paths.shape
    low, high = chain.limits[:, 0], chain.limits[:, 1]
    q = np.empty((P, T, chain.n_joints))
    ok = np.empty((P, T), dtype=bool)
    for t in range(T):
        if t == 0:
            seeds = [q_first]
        elif t == 1:
            seeds = [q[:, 0]]
        else:
            seeds = [np.clip(2.0 * q[:, t - 1] - q[:, t - 2], low, high)]
        q[:, t], err = _first_solutions(chain, paths[:, t], seeds + fallback_seeds(t), tol)
        ok[:, t] = err <= tol
    return q, ok


def _first_solutions(follower, x, seed_lists, tol, last_restarts=0):
    """Solve targets x (P, m) trying the seeds in order; keep the first success per target.

    Returns the solutions and their residuals (the best one for targets that all seeds fail).
    """
    P = x.shape[0]
    q_best = np.empty((P, follower.n_joints))
    err_best = np.full(P, np.inf)
    todo = np.arange(P)
    for k, seeds in enumerate(seed_lists):
        if todo.size == 0:
            break
        restarts = last_restarts if k == len(seed_lists) - 1 else 0
        q, ok, err, _ = solve_ik(
            follower, x[todo], seeds[todo], tol=tol, restarts=restarts, max_iter=_TRACK_ITER
        )
        better = err < err_best[todo]
        q_best[todo[better]], err_best[todo[better]] = q[better], err[better]
        todo = todo[~ok]
    return q_best, err_best


def workspace_pairs(
    source: KinematicChain,
    target: KinematicChain,
    n: int,
    random_state=None,
    *,
    method: str = "ik",
    points_per_path: int = 20,
    path_length: float = 0.25,
    driver: str = "auto",
    q_prior_source=None,
    q_prior_target=None,
    max_candidates: int | None = None,
    tol: float = 1e-10,
) -> WorkspacePairs:
    """Pairs of postures that put both arms' end effectors at the same position.

    For arms that share no joint space (different numbers of joints, e.g.
    Panda -> UR5) the correspondence is the end-effector position ``x``, in
    the workspace both arms reach. One arm, the *driver*, takes random postures
    (``method="ik"``, the default) or moves along random
    straight segments in its joint space (so its postures are exact and
    uniformly spread; ``method="paths"``); the other, the *follower*, reaches
    the same positions with inverse kinematics (seeded along each path with
    ``"paths"``), so that its postures stay consistent from one point to the next.

    Parameters
    ----------
    source, target : KinematicChain
        Arms with the same ``n_outputs``; their joint counts may differ.
    n : int
        Number of pairs to return.
    random_state : int, RandomState, Generator or None
    method : {"ik", "paths"}, default="ik"
        ``"ik"``: independent random driver postures, spread uniformly; the
        follower solves each point from a fixed posture prior (``q_prior_*``),
        so that its solutions stay on one IK branch. ``"paths"``: as above,
        consecutive points along random segments. ``"ik"`` is the default
        because pairs clumped on a few paths leave gaps that a mapping must
        extrapolate across: on the arms of Sec. IV-C the LPA path error was
        9.2 mm with ``"paths"`` against 2.1 mm with ``"ik"`` (1000 pairs, 10
        seeds; see BENCHMARKS.md, Reproduction).
    points_per_path : int, default=20
        Points of each random path (method "paths").
    path_length : float, default=0.25
        Length of a joint-space segment as a fraction of each joint's range.
    driver : {"auto", "source", "target"}, default="auto"
        Which arm drives; "auto" picks the arm whose sampled end-effector
        positions the other reaches more often (estimated on 300 points).
    q_prior_source, q_prior_target : array-like of shape (n_joints,), optional
        Posture priors: the follower's seed at the start of each path (method
        "paths", after the driver's own posture when both arms have the same
        number of joints) or for every point (method "ik"). Default: the middle
        of the joint limits. When the prior fails, seeds of nearby sampled
        postures and then random restarts are tried.
    max_candidates : int, optional
        Give up after this many candidate points (default ``50 * n``); fewer
        than ``n`` pairs then come back, with a RuntimeWarning.
    tol : float, default=1e-10
        IK tolerance in metres: the two end effectors of a pair agree to ``tol``.

    Returns
    -------
    WorkspacePairs
        ``Z_source`` (n, source.n_joints + m) and ``Z_target``
        (n, target.n_joints + m), rows ``[theta, x]`` with each arm's own
        forward kinematics; ``n_candidates`` points were tried, of which
        ``n_unreachable`` could not be reached by the follower and were dropped
        (``n_candidates = n + n_unreachable``); ``path_index`` (n,) says which
        path each row comes from (rows of a path are consecutive).
    """
    _check_chain(source, "source")
    _check_chain(target, "target")
    _check_same_outputs(source, target)
    check_int(n, "n", low=1)
    check_choice(method, "method", ("paths", "ik"))
    check_choice(driver, "driver", ("auto", "source", "target"))
    check_int(points_per_path, "points_per_path", low=1)
    check_real(path_length, "path_length", low=0.0)
    check_int(max_candidates, "max_candidates", low=1, allow_none=True)
    check_real(tol, "tol", low=0.0, low_inclusive=False)
    max_candidates = 50 * n if max_candidates is None else max_candidates
    rng = as_generator(random_state)
    priors = {}
    for name, chain, prior in (
        ("q_prior_source", source, q_prior_source),
        ("q_prior_target", target, q_prior_target),
    ):
        if prior is None:
            priors[name] = chain.limits.mean(axis=1)
        else:
            p = np.asarray(prior, dtype=np.float64)
            if p.shape != (chain.n_joints,) or not np.all(np.isfinite(p)):
                raise ValueError(
                    f"{name} must be a finite posture of shape ({chain.n_joints},); got {prior!r}."
                )
            priors[name] = np.clip(p, chain.limits[:, 0], chain.limits[:, 1])

    tables = {"source": _Reach(source, 2000, rng, tol), "target": _Reach(target, 2000, rng, tol)}
    if driver == "auto":
        driver = _pick_driver(tables, rng)
    drive, follow = (source, target) if driver == "source" else (target, source)
    prior = priors["q_prior_target" if driver == "source" else "q_prior_source"]
    table = tables["target" if driver == "source" else "source"]
    same_joints = drive.n_joints == follow.n_joints
    span = drive.limits[:, 1] - drive.limits[:, 0]
    T = points_per_path if method == "paths" else 1

    q_drive, q_follow, ok_all, path_ids = [], [], [], []
    n_ok = n_tried = n_paths = 0
    while n_ok < n and n_tried < max_candidates:
        P = int(min(np.ceil(1.5 * (n - n_ok) / T) + 1, np.ceil((max_candidates - n_tried) / T)))
        start = drive.sample(P, rng)
        if method == "paths":
            end = np.clip(
                start + path_length * span * rng.uniform(-1.0, 1.0, size=start.shape),
                drive.limits[:, 0],
                drive.limits[:, 1],
            )
            s = np.linspace(0.0, 1.0, T)[None, :, None]
            qd = start[:, None, :] + s * (end - start)[:, None, :]
        else:
            qd = start[:, None, :]
        xd = drive._fk(qd.reshape(-1, drive.n_joints)).reshape(P, T, -1)

        def fallback(t, xd=xd, qd=qd, P=P):
            # The posture prior, then the nearest sampled posture (and, with equal joint
            # counts, the driver's own posture first: similar arms, similar branch).
            _, nn = table.tree.query(xd[:, t])
            seeds = [table.q_table[nn]]
            if t == 0:
                seeds.insert(0, np.tile(prior, (P, 1)))
            if same_joints:
                seeds.insert(0, np.clip(qd[:, t], follow.limits[:, 0], follow.limits[:, 1]))
            return seeds

        first = fallback(0)
        if method == "paths":
            qf, ok = _track_many(follow, xd, first[0], tol, fallback)
        else:
            q1, err = _first_solutions(follow, xd[:, 0], first, tol, last_restarts=2)
            qf, ok = q1[:, None, :], (err <= tol)[:, None]
        q_drive.append(qd.reshape(-1, drive.n_joints))
        q_follow.append(qf.reshape(-1, follow.n_joints))
        ok_all.append(ok.ravel())
        path_ids.append(np.repeat(np.arange(n_paths, n_paths + P), T))
        n_paths += P
        n_ok += int(ok.sum())
        n_tried += ok.size

    qd = np.concatenate(q_drive)
    qf = np.concatenate(q_follow)
    ok = np.concatenate(ok_all)
    pid = np.concatenate(path_ids)
    # Count candidates only up to the n-th reachable one, so that n_candidates = n + n_unreachable.
    cum = np.cumsum(ok)
    stop = int(np.searchsorted(cum, n) + 1) if cum[-1] >= n else ok.size
    stop = min(stop, max_candidates)
    keep = np.flatnonzero(ok[:stop])
    n_candidates = stop
    n_unreachable = int(stop - keep.size)
    if keep.size < n:
        warnings.warn(
            f"workspace_pairs: only {keep.size} of {n} pairs found in {n_candidates} candidates "
            f"({n_unreachable} unreachable for the follower); the arms share little workspace.",
            RuntimeWarning,
            stacklevel=2,
        )
    qd, qf = qd[keep], qf[keep]
    Zd = np.hstack([qd, drive._fk(qd)])
    Zf = np.hstack([qf, follow._fk(qf)])
    Zs, Zt = (Zd, Zf) if driver == "source" else (Zf, Zd)
    return WorkspacePairs(Zs, Zt, n_candidates, n_unreachable, pid[keep])
