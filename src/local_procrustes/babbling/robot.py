"""The robot goal babbling drives: any callable ``forward(q) -> x`` with joint limits.

:class:`Robot` wraps a user's function (a simulator, a real arm's driver, a URDF model),
clips every command onto the joint limits before it is sent, and counts the calls: the
samples of goal babbling are calls of ``forward``. :meth:`Robot.from_chain` adapts the
project's :class:`~local_procrustes.robots.KinematicChain` and
:meth:`Robot.from_description` the real arms of
:func:`~local_procrustes.robots.load_description`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..robots import KinematicChain, load_description
from . import _kernels

__all__ = ["Robot", "as_robot"]


class Robot:
    """A robot as a forward function with joint limits.

    Parameters
    ----------
    forward : callable
        ``forward(q) -> x`` for one configuration ``q`` of shape (n_joints,), returning the
        end-effector position (shape (n_outputs,)). A function that also accepts a batch
        (n, n_joints) -> (n, n_outputs) can be given as `batch` too.
    limits : array-like of shape (n_joints, 2)
        ``(low, high)`` per joint: commands are clipped onto them.
    name : str, optional
    batch : callable, optional
        ``batch(Q) -> X`` for many configurations at once (used by :meth:`forward_batch`,
        for evaluation); default: `forward` row by row.

    Attributes
    ----------
    n_calls : int
        Calls of :meth:`__call__` so far (samples).
    """

    def __init__(
        self, forward: Callable, limits, name: str = "robot", batch: Callable | None = None
    ) -> None:
        if not callable(forward):
            raise TypeError(f"forward must be callable q -> x; got {type(forward).__name__}.")
        lim = np.asarray(limits, dtype=np.float64)
        if lim.ndim != 2 or lim.shape[1] != 2 or not np.all(np.isfinite(lim)):
            raise ValueError(
                f"limits must be finite (low, high) pairs, shape (n_joints, 2); got {lim.shape}."
            )
        if np.any(lim[:, 0] > lim[:, 1]):
            raise ValueError("limits: every low must be at most its high.")
        self.forward = forward
        self.limits = lim
        self._low = np.ascontiguousarray(lim[:, 0])
        self._high = np.ascontiguousarray(lim[:, 1])
        self.name = name
        self.n_calls = 0
        if batch is not None and not callable(batch):
            raise TypeError(f"batch must be callable Q -> X; got {type(batch).__name__}.")
        self._batch = batch

    @property
    def n_joints(self) -> int:
        return self.limits.shape[0]

    def clip(self, q: np.ndarray) -> np.ndarray:
        """`q` clipped onto the joint limits."""
        q = np.ascontiguousarray(q, dtype=np.float64)
        if q.shape[-1] != self.n_joints:
            raise ValueError(f"q must have {self.n_joints} joint values; got shape {q.shape}.")
        return _kernels.clip(q, self._low, self._high)

    def __call__(self, q) -> np.ndarray:
        """The position reached by one command, clipped onto the limits (counted as a sample)."""
        return self._execute(self.clip(q))

    def _execute(self, q: np.ndarray) -> np.ndarray:
        """:meth:`__call__` for a command already clipped onto the limits (babbling's path)."""
        self.n_calls += 1
        x = np.asarray(self.forward(q), dtype=np.float64)
        if x.ndim != 1 or not np.isfinite(x.sum()):
            raise ValueError(f"forward(q) must return a finite 1-D position; got {x!r}.")
        return x

    def forward_batch(self, Q) -> np.ndarray:
        """Positions of many commands (not counted: evaluation, not babbling)."""
        Q = self.clip(np.atleast_2d(np.asarray(Q, dtype=np.float64)))
        if self._batch is not None:
            return np.asarray(self._batch(Q), dtype=np.float64)
        return np.stack([np.asarray(self.forward(q), dtype=np.float64) for q in Q])

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """`n` configurations uniform within the limits."""
        return rng.uniform(self.limits[:, 0], self.limits[:, 1], size=(n, self.n_joints))

    @classmethod
    def from_chain(cls, chain: KinematicChain, name: str = "chain") -> Robot:
        """A :class:`~local_procrustes.robots.KinematicChain` (its ``fk``, its limits)."""
        if not isinstance(chain, KinematicChain):
            raise TypeError(f"chain must be a KinematicChain; got {type(chain).__name__}.")
        F = np.ascontiguousarray(chain.transforms, dtype=np.float64)
        revolute = np.ascontiguousarray(chain.revolute)
        n_out = chain.n_outputs

        # One configuration a call, compiled: chain.fk's checks cost more than the babbling
        # step itself (the commands are clipped onto the limits already).
        def forward(q):
            return _kernels.chain_position(F, revolute, np.ascontiguousarray(q, float), n_out)

        return cls(forward, chain.limits, name=name, batch=chain.fk)

    @classmethod
    def from_description(cls, name: str, **kwargs) -> Robot:
        """A real arm of :func:`~local_procrustes.robots.load_description` (same arguments)."""
        return cls.from_chain(load_description(name, **kwargs), name=name)

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, n_joints={self.n_joints}, n_calls={self.n_calls})"


def as_robot(robot, limits=None) -> Robot:
    """A :class:`Robot` from a Robot, a KinematicChain, or a callable with `limits`."""
    if isinstance(robot, Robot):
        return robot
    if isinstance(robot, KinematicChain):
        return Robot.from_chain(robot)
    if callable(robot):
        if limits is None:
            raise ValueError("a forward function needs its joint limits: pass limits=(n, 2).")
        return Robot(robot, limits)
    raise TypeError(
        f"robot must be a Robot, a KinematicChain or a callable q -> x; got {type(robot).__name__}."
    )
