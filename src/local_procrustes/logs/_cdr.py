"""A vectorised decoder of serialised ``sensor_msgs/JointState`` messages.

``rosbags``' ``deserialize`` builds one Python object a message (about 45 k
messages/s); a log of a million messages spends most of its time there. Yet
the messages of one topic nearly always share one layout: the same joint names
in the same order, the same frame id, the same array lengths, so the same byte
size. This module parses the layout of one message in Python (a *template*),
then checks every other message of the same size against the template's
non-numeric bytes at once with NumPy and reads their stamps and float64 arrays
as strided views. Messages that do not match become templates of their own; a
message that is not little-endian CDR (or ROS 1) is left to the caller, which
hands it to ``rosbags``.

Both wire formats are handled: ROS 2 CDR (a 4-byte encapsulation header,
alignment relative to its end, strings counted with their NUL) and ROS 1
(no alignment, strings without NUL, a ``seq`` before the stamp).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

__all__ = ["CorruptMessage", "DecodedGroup", "decode_batch", "decode_block"]

_U32 = struct.Struct("<I")
_CDR_LE = b"\x00\x01"  # encapsulation kind CDR_LE (the only one ROS 2 writers emit in practice)
_MAX_TEMPLATES_PER_SIZE = 16  # beyond this, messages of one size are parsed one by one


class CorruptMessage(ValueError):
    """A message whose bytes do not hold a JointState (truncated or corrupt)."""


@dataclass(frozen=True)
class _Layout:
    names: tuple[str, ...]
    frame_id: str
    stamp: int  # offset of (sec, nanosec)
    arrays: tuple[tuple[int, int], tuple[int, int], tuple[int, int]]  # (offset, count) p, v, e
    size: int
    fixed: np.ndarray | None = None  # byte offsets that must equal the template's


@dataclass
class DecodedGroup:
    """Messages of one layout: ``index`` into the batch, stamps and the three arrays.

    ``velocity`` / ``effort`` are ``None`` when the messages carry none.
    """

    index: np.ndarray
    names: tuple[str, ...]
    sec: np.ndarray
    nanosec: np.ndarray
    position: np.ndarray
    velocity: np.ndarray | None
    effort: np.ndarray | None


def _parse(buf: bytes, ros1: bool) -> _Layout:
    """Layout of one serialised JointState (raises :class:`CorruptMessage` if it is none)."""
    n = len(buf)
    base = 0 if ros1 else 4

    def align(off: int, a: int) -> int:
        return off if ros1 else off + (-(off - base)) % a

    def u32(off: int) -> int:
        if off + 4 > n:
            raise CorruptMessage(f"message ends at byte {n}, a count was expected at {off}")
        return _U32.unpack_from(buf, off)[0]

    def string(off: int) -> tuple[str, int]:
        off = align(off, 4)
        length = u32(off)
        off += 4
        if off + length > n:
            raise CorruptMessage(f"string of {length} bytes at {off} runs past the end ({n})")
        raw = buf[off : off + length]
        if not ros1:
            if not length or raw[-1] != 0:
                raise CorruptMessage(f"CDR string at {off} is not NUL-terminated")
            raw = raw[:-1]
        try:
            return raw.decode("utf-8"), off + length
        except UnicodeDecodeError:
            raise CorruptMessage(f"string at {off} is not UTF-8") from None

    if not ros1 and (n < 4 or buf[:2] != _CDR_LE):
        raise CorruptMessage("not little-endian CDR")
    off = base + (4 if ros1 else 0)  # ROS 1 headers start with a uint32 seq
    stamp = off
    if off + 8 > n:
        raise CorruptMessage(f"message of {n} bytes is too short for a header")
    frame_id, off = string(off + 8)
    off = align(off, 4)
    count = u32(off)
    off += 4
    if count > n:
        raise CorruptMessage(f"{count} names in a message of {n} bytes")
    names = []
    for _ in range(count):
        name, off = string(off)
        names.append(name)
    arrays = []
    for _ in range(3):
        off = align(off, 4)
        k = u32(off)
        off += 4
        if k:
            off = align(off, 8)
        if off + 8 * k > n:
            raise CorruptMessage(f"array of {k} float64 at {off} runs past the end ({n})")
        arrays.append((off, k))
        off += 8 * k
    if off != n and not (not ros1 and n - off < 4):  # CDR may pad the tail to 4 bytes
        raise CorruptMessage(f"{n - off} unexpected bytes after the message's fields")
    return _Layout(tuple(names), frame_id, stamp, tuple(arrays), n)


def _with_fixed(layout: _Layout, ros1: bool) -> _Layout:
    """The layout with the offsets of every byte that is neither stamp, seq nor float data."""
    keep = np.ones(layout.size, dtype=bool)
    keep[layout.stamp : layout.stamp + 8] = False
    if ros1:
        keep[0:4] = False  # seq
    for off, k in layout.arrays:
        keep[off : off + 8 * k] = False
    return _Layout(
        layout.names,
        layout.frame_id,
        layout.stamp,
        layout.arrays,
        layout.size,
        np.flatnonzero(keep),
    )


def _floats(block: np.ndarray, off: int, k: int) -> np.ndarray:
    return np.ascontiguousarray(block[:, off : off + 8 * k]).view("<f8").astype(np.float64)


def _group(layout: _Layout, index: np.ndarray, block: np.ndarray, ros1: bool) -> DecodedGroup:
    s = layout.stamp
    sec = np.ascontiguousarray(block[:, s : s + 4]).view("<u4" if ros1 else "<i4")[:, 0]
    nsec = np.ascontiguousarray(block[:, s + 4 : s + 8]).view("<u4")[:, 0]
    (po, pk), (vo, vk), (eo, ek) = layout.arrays
    k = len(layout.names)
    for what, count in (("position", pk), ("velocity", vk), ("effort", ek)):
        if count not in (0, k) or (what == "position" and count != k):
            raise CorruptMessage(
                f"JointState with {k} names has {count} {what} values "
                "(expected one a name" + ("" if what == "position" else ", or none") + ")"
            )
    return DecodedGroup(
        index=index,
        names=layout.names,
        sec=sec.astype(np.int64),
        nanosec=nsec.astype(np.int64),
        position=_floats(block, po, pk),
        velocity=_floats(block, vo, vk) if vk else None,
        effort=_floats(block, eo, ek) if ek else None,
    )


def decode_batch(raws: list, *, ros1: bool = False) -> tuple[list[DecodedGroup], list[int]]:
    """Decode serialised JointState messages, grouped by layout.

    Parameters
    ----------
    raws : list of bytes-like
        The messages, in any order.
    ros1 : bool, default=False
        ROS 1 serialisation instead of ROS 2 CDR.

    Returns
    -------
    groups : list of DecodedGroup
        Every decoded message appears in exactly one group (``index`` into `raws`).
    left : list of int
        Messages this decoder does not handle (not little-endian CDR, or not
        parseable): the caller decodes them with ``rosbags``.
    """
    groups: list[DecodedGroup] = []
    left: list[int] = []
    if not raws:
        return groups, left
    sizes = np.fromiter(map(len, raws), dtype=np.int64, count=len(raws))
    order = np.argsort(sizes, kind="stable")
    bounds = np.flatnonzero(np.diff(sizes[order])) + 1
    for idx in np.split(order, bounds):
        size = int(sizes[idx[0]])
        if size == 0:
            left.extend(idx.tolist())
            continue
        block = np.frombuffer(b"".join([raws[i] for i in idx]), dtype=np.uint8).reshape(-1, size)
        sub_groups, sub_left = decode_block(block, ros1=ros1)
        for g in sub_groups:
            g.index = idx[g.index]
            groups.append(g)
        left.extend(idx[sub_left].tolist())
    return groups, left


def decode_block(block: np.ndarray, *, ros1: bool = False) -> tuple[list[DecodedGroup], np.ndarray]:
    """Decode messages of one byte size, the rows of `block` (n, size) uint8 (any strides).

    Returns the groups (``index`` into the rows) and the rows left to ``rosbags``.
    """
    groups: list[DecodedGroup] = []
    left: list[int] = []
    pending = np.arange(len(block))
    for _ in range(_MAX_TEMPLATES_PER_SIZE):
        if not len(pending):
            break
        first = bytes(block[pending[0]])
        try:
            layout = _with_fixed(_parse(first, ros1), ros1)
        except CorruptMessage:
            left.append(int(pending[0]))
            pending = pending[1:]
            continue
        sub = block[pending] if len(pending) < len(block) else block
        ok = (sub[:, layout.fixed] == block[pending[0], layout.fixed]).all(axis=1)
        if ok.all():
            groups.append(_group(layout, pending, sub, ros1))
            pending = pending[:0]
            break
        groups.append(_group(layout, pending[ok], sub[ok], ros1))
        pending = pending[~ok]
    return groups, np.concatenate([np.asarray(left, dtype=np.intp), pending]).astype(np.intp)
