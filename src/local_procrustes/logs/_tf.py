"""The pose between two frames of a TF tree (``/tf`` and ``/tf_static``), over time."""

from __future__ import annotations

import numpy as np

from ._rotation import interp_linear, quat_conj, quat_mul, quat_rotate, slerp

__all__ = ["TFTree"]


class TFTree:
    """Collects transforms (parent -> child) and composes them along the tree.

    Dynamic edges are interpolated (translation linearly, rotation by slerp) and
    never extrapolated: outside an edge's recorded span the pose is NaN. Static
    edges hold for all times. Times are integer nanoseconds: interpolation runs on
    seconds from the first sample, where float64 keeps them to well below a
    nanosecond (float seconds since the epoch would hold them to 0.24 us only).
    """

    def __init__(self) -> None:
        self._edges: dict[str, tuple[str, bool, list]] = {}  # child -> (parent, static, samples)
        self._topics: dict[str, list[int]] = {}  # log times of the TF messages, by topic

    def seen(self, topic: str, log_ns: int) -> None:
        """Record one TF message's log time (for the summary's counts and rates)."""
        self._topics.setdefault(topic, []).append(int(log_ns))

    def times_by_topic(self) -> dict[str, list[int]]:
        """Log times of the TF messages seen, by topic."""
        return self._topics

    def add(self, parent: str, child: str, t: int, xyz, quat, *, static: bool) -> None:
        parent, child = parent.lstrip("/"), child.lstrip("/")
        entry = self._edges.get(child)
        if entry is not None and entry[0] != parent:
            raise ValueError(
                f"TF frame {child!r} has two parents, {entry[0]!r} and {parent!r}: "
                "a TF tree gives each frame one parent"
            )
        if entry is None:
            entry = self._edges[child] = (parent, static, [])
        entry[2].append((int(t), *xyz, *quat))

    @property
    def frames(self) -> list[str]:
        """Every frame named by a transform, sorted."""
        names = set(self._edges)
        names.update(p for p, _, _ in self._edges.values())
        return sorted(names)

    def _chain(self, frame: str) -> list[str]:
        chain = [frame]
        while chain[-1] in self._edges:
            chain.append(self._edges[chain[-1]][0])
            if len(chain) > len(self._edges) + 1:
                raise ValueError(f"TF tree has a cycle through frame {frame!r}")
        return chain

    def _edge(self, child: str, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        _, static, samples = self._edges[child]
        ns = np.array([s[0] for s in samples], dtype=np.int64)
        arr = np.array([s[1:] for s in samples], dtype=np.float64)
        if static:
            last = arr[-1]
            return np.tile(last[0:3], (len(t), 1)), np.tile(last[3:7], (len(t), 1))
        order = np.argsort(ns, kind="stable")
        ns, arr = ns[order], arr[order]
        # Repeated stamps: the last one published wins.
        keep = np.ones(len(ns), dtype=bool)
        keep[:-1] = ns[1:] != ns[:-1]
        ns, arr = ns[keep], arr[keep]
        ref = ns[0]
        tk = (ns - ref).astype(np.float64) * 1e-9
        tq = (t - ref).astype(np.float64) * 1e-9
        q = arr[:, 3:7] / np.linalg.norm(arr[:, 3:7], axis=1, keepdims=True)
        return interp_linear(tk, arr[:, 0:3], tq), slerp(tk, q, tq)

    def _from_root(self, chain: list[str], t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pose of chain[0] in the frame of chain[-1] (the root side)."""
        p = np.zeros((len(t), 3))
        q = np.tile([0.0, 0.0, 0.0, 1.0], (len(t), 1))
        for child in chain[:-1]:  # compose from the leaf upwards: T = T_parent_child * T
            pe, qe = self._edge(child, t)
            p = pe + quat_rotate(qe, p)
            q = quat_mul(qe, q)
        return p, q

    def lookup(self, base: str, tip: str, t: np.ndarray) -> np.ndarray:
        """Pose of `tip` in `base` at times `t` (ns): (N, 7) ``x, y, z, qx, qy, qz, qw``.

        Raises
        ------
        ValueError
            If a frame is unknown (the message lists the frames) or the two are
            not connected.
        """
        base, tip = base.lstrip("/"), tip.lstrip("/")
        frames = self.frames
        for name in (base, tip):
            if name not in frames:
                raise ValueError(
                    f"TF frame {name!r} is not in the log; its frames are: "
                    + (", ".join(frames) if frames else "none (no /tf or /tf_static)")
                )
        up_tip, up_base = self._chain(tip), self._chain(base)
        common = next((f for f in up_tip if f in up_base), None)
        if common is None:
            raise ValueError(f"TF frames {base!r} and {tip!r} are not connected by transforms")
        t = np.asarray(t, dtype=np.int64)
        p_t, q_t = self._from_root(up_tip[: up_tip.index(common) + 1], t)
        p_b, q_b = self._from_root(up_base[: up_base.index(common) + 1], t)
        qi = quat_conj(q_b)
        p = quat_rotate(qi, p_t - p_b)
        q = quat_mul(qi, q_t)
        q[q[:, 3] < 0] *= -1.0
        return np.hstack([p, q])
