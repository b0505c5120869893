"""Message records of an indexed MCAP file, read as NumPy blocks instead of one by one.

``rosbags``' MCAP reader yields one ``(connection, time, bytes)`` a message through a
heap merge of Python generators (about 270 k messages/s on an idle core, the floor of
any loop over it). In an MCAP chunk, the records of one channel that share a layout
also share a byte size, and one publisher's records follow one another: such a run is
a strided 2-D array of the chunk's bytes. This module finds the runs with a few NumPy
comparisons a chunk (records are ``opcode u8, length u64, content``; a message's
content is ``channel u16, sequence u32, log_time u64, publish_time u64, data``, MCAP
specification) and hands the data of each run to the decoder whole. The chunk index
and channels come from the ``mcap`` package's summary reader; a file without a
summary or chunk index, or with an unknown compression, raises :class:`Unsupported`
and the caller reads it with ``rosbags`` instead.
"""

from __future__ import annotations

import zlib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.lib.stride_tricks import as_strided

__all__ = ["Run", "Unsupported", "channels_by_topic", "scan"]

_MESSAGE, _CHUNK = 0x05, 0x06
_MIN_RUN = 8  # shorter runs are gathered as single records (one Python step each)


class Unsupported(Exception):
    """The file is not one this scanner reads (the caller falls back to rosbags)."""


@dataclass
class Run:
    """Records of one chunk: ``channel``, ``log_ns`` and ``data`` (rows of one size) or ``raws``."""

    channel: np.ndarray
    log_ns: np.ndarray
    data: np.ndarray | None = None
    raws: list | None = None


def _summary(handle):
    try:
        from mcap.reader import make_reader
    except ImportError as err:  # pragma: no cover - mcap comes with mcap-ros2-support
        raise Unsupported("the mcap package is missing") from err
    try:
        summary = make_reader(handle).get_summary()
    except Exception as err:  # a damaged file: rosbags then gives the one clear error
        raise Unsupported(str(err)) from None
    if summary is None or not summary.chunk_indexes:
        raise Unsupported("no summary or chunk index")
    return summary


def channels_by_topic(path) -> dict[str, list[tuple[int, str]]]:
    """``{topic: [(channel id, schema name), ...]}`` of an MCAP file."""
    with open(path, "rb") as handle:
        summary = _summary(handle)
    out: dict[str, list[tuple[int, str]]] = {}
    for ch in summary.channels.values():
        schema = summary.schemas.get(ch.schema_id)
        if ch.message_encoding != "cdr":
            continue
        out.setdefault(ch.topic, []).append((ch.id, schema.name if schema else ""))
    return out


def _decompress(kind: str, payload, size: int):
    if kind == "":
        return payload
    if kind == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompress(bytes(payload), max_output_size=size)
    if kind == "lz4":
        import lz4.frame

        return lz4.frame.decompress(bytes(payload))
    raise Unsupported(f"compression {kind!r}")


def _u64(buf: np.ndarray, off: int) -> int:
    return int.from_bytes(buf[off : off + 8].tobytes(), "little")


def _records(buf: np.ndarray, wanted: np.ndarray, wanted_set: set) -> Iterator[Run]:
    """Runs of message records of the `wanted` channels in one chunk's records."""
    n = len(buf)
    off = 0
    singles_ch, singles_t, singles = [], [], []
    while off + 9 <= n:
        op = int(buf[off])
        length = _u64(buf, off + 1)
        stride = 9 + length
        if op != _MESSAGE or length < 22:
            off += stride
            continue
        rows = (n - off) // stride
        k = 1
        if rows >= _MIN_RUN:
            head = as_strided(buf[off:], shape=(rows, 9), strides=(stride, 1))
            same = (head == head[0]).all(axis=1)
            k = rows if same.all() else int(np.argmin(same))
        if k >= _MIN_RUN:
            block = as_strided(buf[off:], shape=(k, stride), strides=(stride, 1))
            channel = np.ascontiguousarray(block[:, 9:11]).view("<u2")[:, 0]
            keep = np.isin(channel, wanted)
            if keep.any():
                block = block if keep.all() else block[keep]
                log_ns = np.ascontiguousarray(block[:, 15:23]).view("<i8")[:, 0]
                yield Run(channel=channel[keep], log_ns=log_ns, data=block[:, 31:])
            off += k * stride
            continue
        channel = int(buf[off + 9]) | (int(buf[off + 10]) << 8)
        if channel in wanted_set:
            singles_ch.append(channel)
            singles_t.append(_u64(buf, off + 15))
            singles.append(buf[off + 31 : off + stride].tobytes())
        off += stride
    if singles:
        yield Run(
            channel=np.array(singles_ch, np.uint16),
            log_ns=np.array(singles_t, np.int64),
            raws=singles,
        )


def scan(path, channel_ids) -> Iterator[Run]:
    """Runs of the messages of `channel_ids`, chunk by chunk in file order.

    Raises
    ------
    Unsupported
        If the file has no chunk index, or a compression other than none, zstd, lz4.
    ValueError
        If a chunk does not decompress or fails its CRC (when the writer recorded one).
    """
    wanted = np.array(sorted(channel_ids), dtype=np.uint16)
    wanted_set = set(channel_ids)
    with open(Path(path), "rb") as handle:
        summary = _summary(handle)
        size = handle.seek(0, 2)
        # One chunk in memory at a time (a memory map would count the whole file as resident).
        for ci in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
            if ci.message_index_offsets and not any(
                int(c) in wanted_set for c in ci.message_index_offsets
            ):
                continue  # the chunk holds none of the wanted channels
            if ci.chunk_start_offset + ci.chunk_length > size:
                raise Unsupported("chunk runs past the end of the file")
            handle.seek(ci.chunk_start_offset)
            record = np.frombuffer(handle.read(ci.chunk_length), dtype=np.uint8)
            if len(record) < 41 or record[0] != _CHUNK:
                raise Unsupported("chunk index points at no chunk")
            body = 9
            clen = int.from_bytes(record[body + 28 : body + 32].tobytes(), "little")
            kind = record[body + 32 : body + 32 + clen].tobytes().decode()
            rec_len_at = body + 32 + clen
            rec_len = _u64(record, rec_len_at)
            start = rec_len_at + 8
            if start + rec_len > len(record):
                raise Unsupported("chunk records run past the chunk")
            payload = record[start : start + rec_len]
            try:
                data = _decompress(kind, payload, _u64(record, body + 16))
            except Unsupported:
                raise
            except Exception as err:  # zstd / lz4 errors: the bytes are damaged
                raise ValueError(
                    f"{path}: the chunk at byte {ci.chunk_start_offset} does not decompress "
                    f"({type(err).__name__}: {err}): the file is corrupt"
                ) from None
            buf = data if isinstance(data, np.ndarray) else np.frombuffer(data, np.uint8)
            crc = int.from_bytes(record[body + 24 : body + 28].tobytes(), "little")
            if crc and zlib.crc32(buf) != crc:  # 0: the writer recorded no CRC (rosbags)
                raise ValueError(
                    f"{path}: the chunk at byte {ci.chunk_start_offset} fails its CRC check: "
                    "the file is corrupt"
                )
            yield from _records(buf, wanted, wanted_set)
