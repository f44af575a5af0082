"""Where everything is in an MCAP file: channels, schemas, metadata and one :class:`ChunkInfo` per chunk.

A complete file is indexed from its summary alone (footer → summary section: a few kB even for
hours of log), so opening it costs the same whatever its length. A file without a valid footer (a
killed process, a copy cut short) is indexed by a linear scan of its top-level records: each record
header says how long it is, so the scan seeks from chunk to chunk without decompressing anything,
and stops at the first record that is cut or damaged. Either way the result is the same list of
chunks, and the reader decodes them the same way (``autopilot.log.chunks``).

Message counts per chunk and channel come from the chunk index's message-index offsets: a Message
Index record holds 16 bytes per message after a 15-byte head, and our writer (like mcap's) writes a
chunk's message indexes back to back, so each count is the gap to the next offset. The Chunk Index
records, the one part of the summary that grows with the length (a 4-hour vehicle log at 4 chunks per
second has 57 600 of them), are parsed with numpy into the columns of a :class:`ChunkTable`, whose
:class:`ChunkInfo` objects are made only for the chunks a read selects (:meth:`LogIndex.select`): one
Python object per chunk took 16 µs, which made opening a 4-hour log cost a second more than a
minute's (bench/bench_log_hours.py). The few Schema, Channel, Statistics and Metadata records are
read with the ``mcap`` package's own record classes.
"""

from __future__ import annotations

import io
import os
import struct
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import IO, Any, overload

import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.records import Channel, Metadata, Schema, Statistics

MAGIC = b"\x89MCAP0\r\n"

OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
OP_MESSAGE_INDEX, OP_CHUNK_INDEX, OP_STATISTICS, OP_METADATA, OP_METADATA_INDEX, OP_DATA_END = \
    0x07, 0x08, 0x0B, 0x0C, 0x0D, 0x0F

_RECORD_HEAD = struct.Struct("<BQ")
_U16 = struct.Struct("<H")
_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")
_CHUNK_INDEX_HEAD = struct.Struct("<QQQQI")  # start, end, chunk offset, chunk length, offsets-map bytes
_CHUNK_HEAD = struct.Struct("<QQQI")  # start, end, uncompressed size, uncompressed crc
_MESSAGE_INDEX_HEAD = 1 + 8 + 2 + 4  # opcode, length, channel id, array bytes
_FOOTER_LENGTH = 1 + 8 + 8 + 8 + 4


class IndexError_(ValueError):
    """The summary cannot be used (the caller falls back to a linear scan)."""


@dataclass
class ChunkInfo:
    """One chunk: where its compressed records are and which messages it holds (per channel)."""

    start_time: int  #: log time of its first message, ns
    end_time: int  #: log time of its last message, ns
    offset: int  #: file offset of the Chunk record
    length: int  #: length of the Chunk record
    compression: str
    compressed_size: int
    uncompressed_size: int
    #: channel id → file offset of its Message Index record (empty when the indexes are missing or cut)
    index_offsets: dict[int, int] = field(default_factory=dict)
    index_length: int = 0
    #: channel id → messages of that channel in the chunk (from the message indexes; None if unknown)
    counts: dict[int, int] | None = None

    @property
    def data_offset(self) -> int:
        """File offset of the compressed records (after the Chunk record's fixed fields)."""
        return self.offset + 1 + 8 + _CHUNK_HEAD.size + 4 + len(self.compression.encode()) + 8


@dataclass
class LogIndex:
    """What is in the file and where, from its summary or a linear scan."""

    size: int
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    #: in file order: a :class:`ChunkTable` when read from the summary, a list after a linear scan
    chunks: Sequence[ChunkInfo] = field(default_factory=list)
    metadata: list[Metadata] = field(default_factory=list)
    statistics: Statistics | None = None
    from_summary: bool = False  #: True: read from the summary; False: linear scan
    complete: bool = False  #: a valid footer was seen
    stop: str = ""  #: why a linear scan stopped before the end ("" = it did not)
    loose_messages: int = 0  #: Message records outside chunks (not produced by our writer; counted)

    @property
    def start_time(self) -> int | None:
        if isinstance(self.chunks, ChunkTable):
            return self.chunks.start_time
        return min((c.start_time for c in self.chunks), default=None)

    @property
    def end_time(self) -> int | None:
        if isinstance(self.chunks, ChunkTable):
            return self.chunks.end_time
        return max((c.end_time for c in self.chunks), default=None)

    def select(self, channel_ids: set[int], start: int | None = None, end: int | None = None) -> list[ChunkInfo]:
        """The chunks that may hold a message of ``channel_ids`` with ``start <= log time < end``.

        A chunk whose counts are unknown is always selected (its records say what it holds).
        """
        if isinstance(self.chunks, ChunkTable):
            return self.chunks.select(channel_ids, start, end)
        return [c for c in self.chunks
                if (c.counts is None or any(c.counts.get(cid) for cid in channel_ids))
                and (start is None or c.end_time >= start) and (end is None or c.start_time < end)]

    def channel_ids(self, topics: set[str] | None) -> set[int]:
        """Ids of the channels on ``topics`` (every channel for None)."""
        return {cid for cid, ch in self.channels.items() if topics is None or ch.topic in topics}


def _counts(offsets: dict[int, int], end: int) -> dict[int, int] | None:
    """Messages per channel from back-to-back Message Index records ending at ``end``."""
    order = sorted(offsets.items(), key=lambda kv: kv[1])
    out: dict[int, int] = {}
    for i, (cid, off) in enumerate(order):
        nxt = order[i + 1][1] if i + 1 < len(order) else end
        body = nxt - off - _MESSAGE_INDEX_HEAD
        if body < 0 or body % 16:
            return None  # not laid out back to back: the counts come from decoding
        out[cid] = body // 16
    return out


def _parse_chunk_index(data: bytes | memoryview, pos: int, end: int) -> ChunkInfo:
    start, stop, offset, length, map_len = _CHUNK_INDEX_HEAD.unpack_from(data, pos)
    p = pos + _CHUNK_INDEX_HEAD.size
    offsets = {}
    for q in range(p, p + map_len, 10):
        offsets[_U16.unpack_from(data, q)[0]] = _U64.unpack_from(data, q + 2)[0]
    p += map_len
    index_length = _U64.unpack_from(data, p)[0]
    p += 8
    name_len = _U32.unpack_from(data, p)[0]
    compression = bytes(data[p + 4:p + 4 + name_len]).decode()
    p += 4 + name_len
    compressed, uncompressed = struct.unpack_from("<QQ", data, p)
    if p + 16 > end:
        raise IndexError_("chunk index record overruns its length")
    info = ChunkInfo(start, stop, offset, length, compression, compressed, uncompressed, offsets, index_length)
    info.counts = _counts(offsets, offset + length + index_length) if offsets else {}
    return info


_MAX_TIME = (1 << 64) - 1


class ChunkTable(Sequence[ChunkInfo]):
    """The Chunk Index records of a summary as numpy columns, in file order.

    A :class:`ChunkInfo` is made when a chunk is looked at (indexing, iteration, :meth:`select`)
    and kept, so the same chunk is always the same object.
    """

    def __init__(self, cols: dict[str, np.ndarray], names: list[str], entries: dict[str, np.ndarray]) -> None:
        self._c = cols  # start, end (uint64), offset, length, index_length, compressed, uncompressed, code
        self._names = names  # compression names, by code
        # The message-index offsets of every chunk, as one sorted table of entries: row, channel, offset,
        # count (-1: unknown); ``first[i]:first[i + 1]`` are chunk i's.
        self._e = entries
        self._first = np.searchsorted(entries["row"], np.arange(len(self) + 1))
        self._unknown = cols["unknown"]
        self._made: list[ChunkInfo | None] = [None] * len(self)

    def __len__(self) -> int:
        return len(self._c["offset"])

    @overload
    def __getitem__(self, i: int) -> ChunkInfo: ...
    @overload
    def __getitem__(self, i: slice) -> list[ChunkInfo]: ...

    def __getitem__(self, i: int | slice) -> ChunkInfo | list[ChunkInfo]:
        if isinstance(i, slice):
            return self._make(range(len(self))[i])
        n = len(self)
        if not -n <= i < n:
            raise IndexError("chunk index out of range")
        return self._make([i % n])[0]

    def __iter__(self) -> Iterator[ChunkInfo]:
        return iter(self._make(range(len(self))))

    @property
    def start_time(self) -> int | None:
        return int(self._c["start"].min()) if len(self) else None

    @property
    def end_time(self) -> int | None:
        return int(self._c["end"].max()) if len(self) else None

    def select(self, channel_ids: set[int], start: int | None, end: int | None) -> list[ChunkInfo]:
        """:meth:`LogIndex.select`, with numpy over the columns."""
        e = self._e
        hit = np.isin(e["cid"], np.fromiter(channel_ids, dtype=np.int64, count=len(channel_ids))) & (e["count"] != 0)
        keep = self._unknown.copy()
        keep[e["row"][hit]] = True
        if start is not None and start > 0:
            keep &= self._c["end"] >= min(start, _MAX_TIME)  # ≥ 2**64: no chunk ends that late
            if start > _MAX_TIME:
                keep[:] = False
        if end is not None:
            if end <= 0:
                keep[:] = False
            elif end <= _MAX_TIME:
                keep &= self._c["start"] < end
        return self._make(np.flatnonzero(keep).tolist())

    def _make(self, rows: Sequence[int]) -> list[ChunkInfo]:
        made = self._made
        todo = [i for i in rows if made[i] is None]
        if todo:
            c, e = self._c, self._e
            at = np.asarray(todo, dtype=np.int64)
            cols = [c[k][at].tolist() for k in ("start", "end", "offset", "length", "code", "compressed",
                                                 "uncompressed", "index_length", "unknown")]
            lo = self._first[at]
            k = self._first[at + 1] - lo
            bounds = np.concatenate(([0], np.cumsum(k)))
            entries = np.repeat(lo - bounds[:-1], k) + np.arange(int(bounds[-1]))  # only these chunks' entries
            cids, offs, counts = (e[name][entries].tolist() for name in ("cid", "off", "count"))
            names = self._names
            b = bounds.tolist()
            for j, (i, start, stop, off, length, code, comp, uncomp, ix_len, unknown) in enumerate(
                    zip(todo, *cols, strict=True)):
                p, q = b[j], b[j + 1]
                ids = cids[p:q]
                offsets = dict(zip(ids, offs[p:q], strict=True))
                made[i] = ChunkInfo(start, stop, off, length, names[code], comp, uncomp, offsets, ix_len,
                                    None if unknown else dict(zip(ids, counts[p:q], strict=True)))
        return [made[i] for i in rows]  # type: ignore[misc]


def _gather(buf: np.ndarray, at: np.ndarray, width: int) -> np.ndarray:
    """Little-endian unsigned integers of ``width`` bytes at the byte offsets ``at`` of ``buf``."""
    rows = np.lib.stride_tricks.sliding_window_view(buf, width)[at]  # one row copy per value
    return rows.view(f"<u{width}").ravel()


def chunk_table(data: bytes, bodies: Sequence[int] | np.ndarray, ends: Sequence[int] | np.ndarray) -> ChunkTable:
    """The Chunk Index records whose bodies span ``bodies[i]:ends[i]`` of ``data``, parsed with numpy.

    Raises IndexError_ when a record is cut or inconsistent (the caller then scans the file), or
    when a chunk lists a channel twice (parsed one by one instead, as before: last one wins).
    """
    buf = np.frombuffer(data, dtype=np.uint8)
    if len(bodies) == 0:
        buf = np.zeros(8, dtype=np.uint8)  # nothing to read; the gathers below need a window's length
    pos = np.asarray(bodies, dtype=np.int64)
    rec_end = np.asarray(ends, dtype=np.int64)
    n = len(pos)
    try:
        if n and int((rec_end - pos).min()) < _CHUNK_INDEX_HEAD.size:
            raise IndexError_("chunk index record overruns its length")
        start, stop = _gather(buf, pos, 8), _gather(buf, pos + 8, 8)
        offset, length = _gather(buf, pos + 16, 8).astype(np.int64), _gather(buf, pos + 24, 8).astype(np.int64)
        map_len = _gather(buf, pos + 32, 4).astype(np.int64)
        if n and (map_len % 10).any():
            raise IndexError_("chunk index: message index offsets are not 10-byte entries")
        p = pos + _CHUNK_INDEX_HEAD.size + map_len
        if n and (p + 12 > rec_end).any():
            raise IndexError_("chunk index record overruns its length")
        index_length = _gather(buf, p, 8).astype(np.int64)
        name_len = _gather(buf, p + 8, 4).astype(np.int64)
        q = p + 12 + name_len
        if n and (q + 16 > rec_end).any():
            raise IndexError_("chunk index record overruns its length")
        compressed, uncompressed = _gather(buf, q, 8).astype(np.int64), _gather(buf, q + 8, 8).astype(np.int64)
        names: list[str] = []
        code = np.zeros(n, dtype=np.int64)
        widths = [int(name_len[0])] if n and (name_len == name_len[0]).all() else np.unique(name_len).tolist()
        for width in widths:  # one name in all chunks (ours): one pass
            rows = np.flatnonzero(name_len == width)
            if width > 8:  # no such compression in MCAP today: one by one
                keys = [bytes(data[a:a + width]) for a in (p[rows] + 12).tolist()]
                uniq = sorted(set(keys))
                code[rows] = [len(names) + uniq.index(key) for key in keys]
                names += [key.decode() for key in uniq]
                continue
            packed = np.zeros(len(rows), np.uint64)
            for i in range(width):
                packed |= buf[p[rows] + 12 + i].astype(np.uint64) << np.uint64(8 * i)
            if (packed == packed[0]).all():
                values, inverse = packed[:1], np.zeros(len(rows), dtype=np.int64)
            else:
                values, inverse = np.unique(packed, return_inverse=True)
            code[rows] = len(names) + inverse.ravel()
            names += [int(v).to_bytes(8, "little")[:width].decode() for v in values.tolist()]
        k = map_len // 10
        row = np.repeat(np.arange(n, dtype=np.int64), k)
        at = np.repeat(pos + _CHUNK_INDEX_HEAD.size, k) + 10 * (np.arange(len(row)) - np.repeat(np.cumsum(k) - k, k))
        cid = _gather(buf, at, 2).astype(np.int64)
        off = _gather(buf, at + 2, 8).astype(np.int64)
    except (OverflowError, TypeError, ValueError) as exc:
        raise IndexError_(f"chunk index records unreadable: {exc}") from None
    except IndexError as exc:  # numpy: an offset out of the summary
        raise IndexError_(f"chunk index record overruns the summary: {exc}") from None
    pairs = np.sort(row * 65536 + cid)
    if len(pairs) > 1 and bool((pairs[1:] == pairs[:-1]).any()):
        raise IndexError_("a chunk index lists a channel twice")
    # Counts: each Message Index record runs to the next one (by offset) or to the end of the chunk's.
    order = np.lexsort((off, row))
    row, cid, off = row[order], cid[order], off[order]
    nxt = np.empty_like(off)
    if len(off):
        nxt[:-1] = off[1:]
        last = np.ones(len(row), dtype=bool)
        last[:-1] = row[1:] != row[:-1]
        nxt[last] = (offset + length + index_length)[row[last]]
    body = nxt - off - _MESSAGE_INDEX_HEAD
    bad = (body < 0) | (body % 16 != 0)
    unknown = np.zeros(n, dtype=bool)
    unknown[row[bad]] = True  # not laid out back to back: the counts come from decoding
    count = np.where(unknown[row], -1, body // 16)
    # The summary lists chunks in file order; sorted anyway (stable), as the record-by-record parse did.
    if n and (np.diff(offset) < 0).any():
        perm = np.argsort(offset, kind="stable")
        inv = np.empty(n, dtype=np.int64)
        inv[perm] = np.arange(n)
        start, stop, offset, length = start[perm], stop[perm], offset[perm], length[perm]
        index_length, compressed, uncompressed = index_length[perm], compressed[perm], uncompressed[perm]
        code, unknown = code[perm], unknown[perm]
        row = inv[row]
        order = np.lexsort((off, row))
        row, cid, off, count = row[order], cid[order], off[order], count[order]
    cols = {"start": start, "end": stop, "offset": offset, "length": length, "index_length": index_length,
            "compressed": compressed, "uncompressed": uncompressed, "code": code, "unknown": unknown}
    return ChunkTable(cols, names, {"row": row, "cid": cid, "off": off, "count": count})


def _record(cls: Any, body: bytes) -> Any:
    """One record of the ``mcap`` package (its classes read themselves from a stream)."""
    return cls.read(ReadDataStream(io.BytesIO(body)))


def read_summary(fh: IO[bytes], size: int) -> LogIndex:
    """The index of a complete file, from its footer and summary; raises IndexError_ if unusable."""
    if size < 2 * len(MAGIC) + _FOOTER_LENGTH:
        raise IndexError_("too short for a footer")
    fh.seek(size - len(MAGIC) - _FOOTER_LENGTH)
    tail = fh.read(len(MAGIC) + _FOOTER_LENGTH)
    if tail[-len(MAGIC):] != MAGIC or tail[0] != OP_FOOTER:
        raise IndexError_("no footer")
    summary_start, _offsets_start, _crc = struct.unpack_from("<QQI", tail, 9)
    footer_at = size - len(MAGIC) - _FOOTER_LENGTH
    if summary_start == 0:
        raise IndexError_("the file has no summary section")
    if not len(MAGIC) <= summary_start <= footer_at:
        raise IndexError_("summary offset out of the file")
    fh.seek(summary_start)
    data = fh.read(footer_at - summary_start)
    index = LogIndex(size, from_summary=True, complete=True)
    records: list[int] = []  # where each Chunk Index record starts
    metadata_at: list[tuple[int, int]] = []
    head_of, add = _RECORD_HEAD.unpack_from, records.append
    pos, n = 0, len(data)
    while pos < n:  # one pass over the summary; Chunk Index records (nearly all of it) only located here
        if pos + 9 > n:
            raise IndexError_("summary record cut")
        op, length = head_of(data, pos)
        if op == OP_CHUNK_INDEX:
            add(pos)
            pos += 9 + length
            continue
        body_at, end = pos + 9, pos + 9 + length
        if end > n:
            raise IndexError_("summary record overruns the summary")
        if op == OP_SCHEMA:
            s = _record(Schema, data[body_at:end])
            index.schemas[s.id] = s
        elif op == OP_CHANNEL:
            c = _record(Channel, data[body_at:end])
            index.channels[c.id] = c
        elif op == OP_STATISTICS:
            index.statistics = _record(Statistics, data[body_at:end])
        elif op == OP_METADATA_INDEX:  # offset u64, length u64, name
            off, rec_len = struct.unpack_from("<QQ", data, body_at)
            metadata_at.append((off, rec_len - 9))
        pos = end
    if pos > n:
        raise IndexError_("summary record overruns the summary")
    at = np.asarray(records, dtype=np.int64)
    bodies = at + 9
    ends = bodies + _gather(np.frombuffer(data, dtype=np.uint8), at + 1, 8).astype(np.int64) if records else bodies
    try:
        index.chunks = chunk_table(data, bodies, ends)
    except IndexError_ as exc:
        if "twice" not in str(exc):
            raise
        chunks = [_parse_chunk_index(data, b, e) for b, e in zip(bodies.tolist(), ends.tolist(), strict=True)]
        index.chunks = sorted(chunks, key=lambda c: c.offset)
    if not index.chunks and index.statistics is not None and index.statistics.message_count:
        raise IndexError_("the summary has no chunk index")  # unindexed file: the scan finds the messages
    _check_chunks(index.chunks, summary_start)
    # Metadata records sit in the data section; the summary's Metadata Index says where.
    for off, length in metadata_at:
        if off + 9 + length > size:
            raise IndexError_("metadata index points out of the file")
        fh.seek(off)
        head = fh.read(9 + length)
        if head[0] != OP_METADATA:
            raise IndexError_("metadata index does not point at a metadata record")
        index.metadata.append(_record(Metadata, head[9:]))
    return index


def _check_chunks(chunks: Sequence[ChunkInfo], data_end: int) -> None:
    """Every chunk and Message Index the summary lists lies in the data section, where it says.

    The reader reads, allocates and counts by these numbers; a summary that is damaged but still
    parses (a changed byte in an offset) raises IndexError_, and the file is then scanned.
    """
    if isinstance(chunks, ChunkTable):
        c, e = chunks._c, chunks._e
        offset, length, index_length = c["offset"], c["length"], c["index_length"]
        end = offset + length
        if len(offset) and not (bool((offset >= len(MAGIC)).all()) and bool((length > 0).all())
                                and bool((index_length >= 0).all()) and bool((end + index_length <= data_end).all())):
            raise IndexError_("a chunk index points out of the data section")
        row, off = e["row"], e["off"]
        if len(off) and not (bool((off >= end[row]).all()) and bool((off < (end + index_length)[row]).all())):
            raise IndexError_("a message index offset points out of its chunk's message indexes")
        return
    for ch in chunks:  # (the record-by-record parse: a channel listed twice)
        end = ch.offset + ch.length
        if not (ch.offset >= len(MAGIC) and ch.length > 0 and ch.index_length >= 0
                and end + ch.index_length <= data_end) or \
                any(not end <= o < end + ch.index_length for o in ch.index_offsets.values()):
            raise IndexError_("a chunk index points out of the data section")


def scan(fh: IO[bytes], size: int) -> LogIndex:
    """The index of any file, by walking its top-level records up to the first cut or damaged one.

    Chunk records are not decompressed here, only located (the Schema and Channel records inside
    them are found by the decoder). Message Index records right after a chunk give its counts.
    """
    found: list[ChunkInfo] = []
    index = LogIndex(size, chunks=found)
    fh.seek(0)
    if fh.read(len(MAGIC)) != MAGIC:
        index.stop = "no MCAP magic"
        return index
    pos = len(MAGIC)
    last: ChunkInfo | None = None
    while True:
        fh.seek(pos)
        head = fh.read(9)
        if len(head) < 9:
            index.stop = "" if not head else f"record header cut at byte {pos}"
            break
        op, length = _RECORD_HEAD.unpack(head)
        end = pos + 9 + length
        if end > size:
            index.stop = f"record (opcode 0x{op:02x}) at byte {pos} is cut: {length} bytes announced, " \
                         f"{size - pos - 9} present"
            break
        try:
            if op == OP_CHUNK:
                fixed = fh.read(_CHUNK_HEAD.size + 4)
                start, stop_t, usize, _crc = _CHUNK_HEAD.unpack_from(fixed)
                name_len = _U32.unpack_from(fixed, _CHUNK_HEAD.size)[0]
                name = fh.read(name_len).decode(errors="replace")
                csize = _U64.unpack(fh.read(8))[0]
                last = ChunkInfo(start, stop_t, pos, 9 + length, name, csize, usize, {}, 0, None)
                if last.data_offset + csize > end:
                    index.stop = f"chunk at byte {pos}: its data overruns the record"
                    break
                found.append(last)
            elif op == OP_MESSAGE_INDEX and last is not None:
                cid = _U16.unpack(fh.read(2))[0]
                last.index_offsets[cid] = pos
                last.index_length = end - (last.offset + last.length)
                n_bytes = _U32.unpack(fh.read(4))[0]
                if n_bytes > length - 6 or n_bytes % 16:  # not its own record's entries: damaged
                    last.index_offsets, last.counts = {}, None  # the chunk's records are walked instead
                    last = None  # (and its further message indexes ignored)
                else:
                    if last.counts is None:
                        last.counts = {}
                    last.counts[cid] = n_bytes // 16
            elif op in (OP_SCHEMA, OP_CHANNEL, OP_METADATA, OP_STATISTICS):
                body = fh.read(length)
                if op == OP_SCHEMA:
                    s = _record(Schema, body)
                    index.schemas[s.id] = s
                elif op == OP_CHANNEL:
                    c = _record(Channel, body)
                    index.channels[c.id] = c
                elif op == OP_METADATA:
                    index.metadata.append(_record(Metadata, body))
            elif op == OP_MESSAGE:
                index.loose_messages += 1
            elif op == OP_FOOTER:
                index.complete = True
                break
        except (struct.error, ValueError, UnicodeDecodeError, McapError) as exc:  # a damaged record
            index.stop = f"record (opcode 0x{op:02x}) at byte {pos} is damaged: {exc}"
            break
        if op not in (OP_CHUNK, OP_MESSAGE_INDEX):
            last = None  # the chunk's group of message indexes is over: its counts are complete
        pos = end
    if last is not None and not index.complete:
        # The scan stopped inside (or right after) the last chunk's message indexes: some may be
        # missing, so its messages are found by walking its records instead.
        last.index_offsets, last.counts = {}, None
    return index


def read_index(path: str | os.PathLike[str]) -> LogIndex:
    """The index of the file at ``path``: from its summary when it has a valid one, else a scan."""
    size = os.path.getsize(path)
    with open(path, "rb") as fh:
        try:
            return read_summary(fh, size)
        except (IndexError_, struct.error, ValueError, UnicodeDecodeError, OSError, McapError):
            return scan(fh, size)
