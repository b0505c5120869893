"""The README's end-to-end example: two arms doing one task at other speeds and rates, as bags."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .writers import write_joint_states

__all__ = ["DEMO_JOINTS", "demo_trajectory", "write_demo_bags"]

DEMO_JOINTS = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
_HOME = np.array([0.0, -1.2, 1.4, -1.8, -1.57, 0.0])
_AMPLITUDE = np.array([0.9, 0.35, 0.45, 0.5, 0.4, 0.8])
_EPOCH = 1_767_225_600.0  # 2026-01-01T00:00:00Z, so stamps look like a real recording's


def demo_trajectory(phase: np.ndarray) -> np.ndarray:
    """Joint angles (N, 6) of the task at `phase` in [0, 1] (the same for both arms)."""
    s = np.asarray(phase, dtype=np.float64)[:, None]
    k = np.arange(1, 7)[None, :]
    return _HOME + _AMPLITUDE * np.sin(2 * np.pi * s * (1 + 0.25 * (k % 3)) + 0.5 * k)


def write_demo_bags(directory, *, overwrite: bool = False) -> dict[str, Path]:
    """Write ``ur5/`` (100 Hz, 10 s) and ``ur10/`` (125 Hz, 13 s): ROS 2 bag folders, MCAP storage.

    Both arms run the trajectory of :func:`demo_trajectory`, the UR10 slower and
    with a non-uniform timing (its phase is a warped function of time), so
    pairing them needs time alignment (``lpa pair --by time``). Joint names are
    the UR descriptions' (``shoulder_pan_joint`` ...), so ``--robot ur5`` /
    ``--robot ur10`` give their end effectors.

    Returns
    -------
    dict
        ``{"ur5": path, "ur10": path}``.
    """
    directory = Path(directory)
    out = {}
    for name, rate, duration, start in (("ur5", 100.0, 10.0, 0.0), ("ur10", 125.0, 13.0, 60.0)):
        n = round(rate * duration) + 1
        u = np.arange(n) / (n - 1)
        phase = u if name == "ur5" else u + 0.04 * np.sin(2 * np.pi * u)  # monotonic warp
        t = _EPOCH + start + np.arange(n) / rate
        q = demo_trajectory(phase)
        qd = np.gradient(q, t, axis=0)
        out[name] = write_joint_states(
            directory / name,
            t,
            DEMO_JOINTS,
            q,
            velocities=qd,
            format="mcap",
            overwrite=overwrite,
        )
    return out
