"""The one result type of every log reader: :class:`JointLog`."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

__all__ = ["JointLog", "as_names", "assemble"]

POSE_COLUMNS = ("x", "y", "z", "qx", "qy", "qz", "qw")


def as_names(joints) -> list[str] | None:
    """``"a,b"`` or a sequence -> a list of names; None stays None."""
    if joints is None:
        return None
    if isinstance(joints, str):
        joints = joints.split(",")
    names = [str(j).strip() for j in joints]
    if not names or not all(names):
        raise ValueError(f"joints {joints!r}: expected names, e.g. 'shoulder,elbow'")
    return names


@dataclass(frozen=True)
class JointLog:
    """A robot's joint recording on one clock.

    Attributes
    ----------
    times : ndarray of shape (N,)
        Seconds (float64), strictly increasing within each segment. ROS stamps are
        seconds since the epoch, where float64 resolves 2**-22 s (0.24 us); the
        readers compare and order the stamps as integer nanoseconds first, and
        interpolate TF on nanoseconds, so only the values stored here are rounded.
    joint_names : tuple of str
        One name a column of the three joint arrays.
    positions, velocities, efforts : ndarray of shape (N, J)
        NaN where the log has no value.
    segments : ndarray of shape (N,)
        Segment (or episode) id of each row; rows of one segment are contiguous.
    pose : ndarray of shape (N, 7) or None
        End-effector pose ``x, y, z, qx, qy, qz, qw`` (quaternion scalar last).
    source : dict
        Where it came from: ``file``, ``format``, ``topic`` / ``key``, ``time``
        (the time source) and, for LeRobot, ``units``.
    stats : dict
        Counts of what the reader repaired: duplicated and out-of-order stamps,
        zero stamps, rows dropped before every joint had a value, ...
    """

    times: np.ndarray
    joint_names: tuple[str, ...]
    positions: np.ndarray
    velocities: np.ndarray
    efforts: np.ndarray
    segments: np.ndarray
    pose: np.ndarray | None = None
    source: dict = field(default_factory=dict)
    stats: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.times.shape[0])

    @property
    def n_segments(self) -> int:
        """Number of distinct segments."""
        return len(np.unique(self.segments)) if len(self) else 0

    def select(self, joints) -> JointLog:
        """The log restricted to `joints`, in the order given.

        Raises
        ------
        ValueError
            If a name is not in the log (the message lists the names found).
        """
        joints = as_names(joints)
        missing = [j for j in joints if j not in self.joint_names]
        if missing:
            raise ValueError(
                f"unknown joint name(s) {', '.join(missing)}; the log has: "
                f"{', '.join(self.joint_names)}"
            )
        if len(set(joints)) != len(joints):
            raise ValueError(f"joint names repeated in the selection: {', '.join(joints)}")
        cols = [self.joint_names.index(j) for j in joints]
        return replace(
            self,
            joint_names=tuple(joints),
            positions=self.positions[:, cols],
            velocities=self.velocities[:, cols],
            efforts=self.efforts[:, cols],
        )

    def take(self, rows) -> JointLog:
        """The log restricted to `rows` (a boolean mask or indices, kept in order)."""
        return replace(
            self,
            times=self.times[rows],
            positions=self.positions[rows],
            velocities=self.velocities[rows],
            efforts=self.efforts[rows],
            segments=self.segments[rows],
            pose=None if self.pose is None else self.pose[rows],
        )

    def table(
        self, *, orientation: bool = False, segment: bool | None = None
    ) -> tuple[list[str], np.ndarray]:
        """The log as columns ``time, <joints>, [x, y, z, [qx, qy, qz, qw]], [segment]``.

        Parameters
        ----------
        orientation : bool, default=False
            Add the end effector's quaternion (needs a pose).
        segment : bool, optional
            Add a ``segment`` column; by default only when there is more than one.

        Returns
        -------
        names : list of str
        values : ndarray of shape (N, len(names))
        """
        names = ["time", *self.joint_names]
        cols = [self.times[:, None], self.positions]
        if self.pose is not None:
            k = 7 if orientation else 3
            names += list(POSE_COLUMNS[:k])
            cols.append(self.pose[:, :k])
        elif orientation:
            raise ValueError("orientation asked for, but the log has no end-effector pose")
        if segment is None:
            segment = self.n_segments > 1
        if segment:
            names.append("segment")
            cols.append(self.segments[:, None].astype(np.float64))
        return names, np.hstack(cols) if len(self) else np.empty((0, len(names)))


def assemble(
    times: np.ndarray,
    names: tuple[str, ...],
    present: np.ndarray,
    positions: np.ndarray,
    velocities: np.ndarray,
    efforts: np.ndarray,
    *,
    source: dict,
    stats: dict | None = None,
    to_seconds=None,
    return_times: bool = False,
):
    """Merge messages that each carry a subset of the joints into one table.

    Rows are sorted by time (stable: ties keep the log's order); each joint's
    value is carried from the last message that named it (its own last stamp);
    messages sharing one stamp become one row; rows before every joint has
    been seen are dropped. Everything repaired is counted in ``stats``.

    Parameters
    ----------
    times : ndarray of shape (M,)
        One time a message, in the log's order (integer nanoseconds compare exactly).
    names : tuple of str
    present : bool ndarray of shape (M, J)
        Whether message m named joint j.
    positions, velocities, efforts : ndarray of shape (M, J)
        Values where present (anything elsewhere).
    to_seconds : callable, optional
        Turns the kept `times` into float seconds (default: as they are).
    return_times : bool, default=False
        Also return the kept `times` as given (before `to_seconds`).

    Returns
    -------
    JointLog, or (JointLog, ndarray) with `return_times`
    """
    stats = dict(stats or {})
    stats["messages"] = len(times)
    # Messages naming none of the joints kept (another publisher's) make no row.
    relevant = present.any(axis=1)
    stats["messages_without_these_joints"] = int(len(times) - np.count_nonzero(relevant))
    if not relevant.all():
        times, present = times[relevant], present[relevant]
        positions, velocities, efforts = (
            positions[relevant],
            velocities[relevant],
            efforts[relevant],
        )
    m = len(times)
    back = np.diff(times) < 0 if m > 1 else np.zeros(0, dtype=bool)
    stats["out_of_order"] = int(np.count_nonzero(back))
    if back.any():
        order = np.argsort(times, kind="stable")
        t, present = times[order], present[order]
        positions, velocities, efforts = positions[order], velocities[order], efforts[order]
    else:  # the usual case: no copy
        t = times
    if present.all():  # every message names every joint: nothing to carry
        seen = np.ones(m, dtype=bool)
        pos, vel, eff = positions, velocities, efforts
    else:
        # For every row and joint, the index of the last row at or before it naming the joint.
        idx = np.where(present, np.arange(m)[:, None], -1)
        np.maximum.accumulate(idx, axis=0, out=idx)
        seen = (idx >= 0).all(axis=1)
        src = np.maximum(idx, 0)
        cols = np.arange(len(names))[None, :]
        pos, vel, eff = (v[src, cols] for v in (positions, velocities, efforts))
    # One row a stamp: the last of each run of equal stamps (it has carried all of them).
    last = np.ones(m, dtype=bool)
    if m > 1:
        last[:-1] = t[1:] != t[:-1]
    # Equal stamps naming the same joint with different values: counted, the last one kept.
    conflicts = 0
    if m > 1 and not last.all():
        same = ~last[:-1]
        both = present[:-1] & present[1:] & same[:, None]
        p_prev = positions[:-1]
        p_next = positions[1:]
        conflicts = int(np.count_nonzero((both & (p_prev != p_next)).any(axis=1)))
    stats["duplicate_stamps"] = int(m - np.count_nonzero(last))
    stats["conflicting_duplicates"] = conflicts
    keep = last & seen
    stats["dropped_before_all_joints"] = int(np.count_nonzero(last & ~seen))
    if keep.all():  # no copy
        kept = t
        return_rows = slice(None)
    else:
        kept = t[keep]
        return_rows = keep
    t = kept if to_seconds is None else to_seconds(kept)
    log = JointLog(
        times=t,
        joint_names=tuple(names),
        positions=pos[return_rows],
        velocities=vel[return_rows],
        efforts=eff[return_rows],
        segments=np.zeros(len(t), dtype=np.int64),
        source=source,
        stats=stats,
    )
    return (log, kept) if return_times else log
