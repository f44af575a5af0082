"""A lean MCAP writer: the same standard file the ``mcap`` package writes, at a fraction of the cost.

The ``mcap`` package's Python writer spends about 6 µs per message building record objects, index
entries and statistics; the fast-time simulator logs two messages per 10 ms tick at ~2000 ticks per
wall second, so that alone would cap it near 400× real time. Here a message costs one ``struct``
pack, two appends to the open chunk (a ``bytearray``) and two to its message index (an ``array``);
the rest is done once per chunk. (Building a whole chunk's records at once with numpy when it
closes measured the same.) Rarely written records (header, schemas, channels, metadata, the
summary) are serialized by the ``mcap`` package's own record classes, so their layout is the
library's.

Layout (MCAP format version 0, https://mcap.dev/spec), the same as ``mcap.writer.Writer`` with all
indexes: magic, Header, then for each chunk a Chunk record (its Schema and Channel records the first
time they are used, then Messages; CRC-32 of the uncompressed records) followed by one Message Index
per channel; Metadata records (outside chunks) as they are added; at the end Data End (with the
data-section CRC), the summary (Schemas, Channels, Statistics, Chunk Indexes, Metadata Indexes, each
group with its Summary Offset), the Footer (with the summary CRC) and the closing magic.

Compression stays in the caller's thread: a worker thread for it (zstandard releases the GIL) was
measured slower on a busy two-core machine, the GIL hand-overs costing more than they saved.
"""

from __future__ import annotations

import os
import struct
import sys
import zlib
from array import array
from collections.abc import Callable, Mapping
from typing import IO, Any

from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    ChunkIndex,
    DataEnd,
    Header,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

MAGIC = b"\x89MCAP0\r\n"

#: opcode, record length, channel id, sequence, log time, publish time (then the data).
_pack_message = struct.Struct("<BQHIQQ").pack
_MESSAGE_FIXED = 2 + 4 + 8 + 8
#: opcode, record length, channel id, byte length of the (log time, offset) pairs.
_MESSAGE_INDEX = struct.Struct("<BQHI")
#: opcode, record length, start, end, uncompressed size, uncompressed CRC (then compression, data).
_CHUNK = struct.Struct("<BQQQQI")
_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")
_FOOTER_HEAD = struct.Struct("<BQQQ")
_LITTLE = sys.byteorder == "little"
_NO_TIME = 1 << 64
#: Largest block of serialized Chunk Index records (about 2 500 chunks, ten minutes of a vehicle log).
_INDEX_BLOCK = 256 * 1024


def _compressor(name: str) -> tuple[str, Callable[[bytes | bytearray], bytes]]:
    """(MCAP compression name, compress function) for ``zstd``, ``lz4`` or ``none``."""
    if name == "zstd":
        import zstandard

        # Level 1: on log chunks (JSON numbers) it is both faster and tighter than the default 3
        # (bench/bench_logging.py: ~320 vs ~210 MB/s, ratio 4.8 vs 4.3).
        return "zstd", zstandard.ZstdCompressor(level=1).compress
    if name == "lz4":
        import lz4.frame

        return "lz4", lz4.frame.compress
    if name == "none":
        return "", bytes
    raise ValueError(f"compression {name!r} is not one of zstd, lz4, none")


class McapFile:
    """Writes one MCAP file to an open binary stream. Calls come from one thread at a time.

    ``start()`` writes the magic and header; ``register_schema``/``register_channel`` return ids;
    ``add_message`` appends to the open chunk, which is closed (compressed and written, with its
    message indexes) when its records pass ``chunk_size`` bytes or on :meth:`flush`;
    ``add_metadata`` writes a metadata record between chunks; :meth:`finish` writes the summary and
    footer. Sequence numbers are assigned per channel, counting from 1. A failed write raises OSError.
    """

    def __init__(self, stream: IO[bytes], *, chunk_size: int = 1024 * 1024, compression: str = "zstd") -> None:
        self._out = stream
        self._chunk_size = int(chunk_size)
        self.compression, self._compress = _compressor(compression)
        self._schemas: dict[int, Schema] = {}
        self._channels: dict[int, Channel] = {}
        # The open chunk's records. Schema and Channel records go in at registration (the chunk of
        # their first message, or a later one: a chunk is only written once it holds a message).
        self._chunk = bytearray()
        self._index: list[array] = [array("Q")]  # per channel id: log time, offset, log time, offset, …
        self._counts: list[int] = [0]  # per channel id: messages written (the sequence number)
        self._data_crc = 0
        self._pos = 0  # bytes written to the stream so far
        # The summary's Chunk Index records, serialized as each chunk is written: an hours-long session
        # at four chunks a second keeps ~100 bytes per chunk here instead of a record object (~1 kB).
        # In blocks of at most _INDEX_BLOCK bytes: one ever-growing buffer is reallocated (copied) as it
        # grows, and the allocator kept the old copies resident (+3.8 MB at 3.7 MB of records in a
        # 4-hour session, bench/bench_log_hours.py).
        self._chunk_index_blocks: list[bytearray] = [bytearray()]
        self._chunk_count = 0
        self._metadata_indexes: list[MetadataIndex] = []
        self._start = _NO_TIME
        self._end = 0

    def _emit(self, data: bytes | bytearray | memoryview) -> None:
        self._out.write(data)
        self._data_crc = zlib.crc32(data, self._data_crc)
        self._pos += len(data)

    # --- records outside the hot path ----------------------------------------------------------
    def start(self, profile: str = "", library: str = "") -> None:
        b = RecordBuilder()
        Header(profile=profile, library=library).write(b)
        self._emit(MAGIC + b.end())

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        schema_id = len(self._schemas) + 1
        schema = self._schemas[schema_id] = Schema(id=schema_id, data=data, encoding=encoding, name=name)
        b = RecordBuilder()
        schema.write(b)
        self._chunk += b.end()
        return schema_id

    def register_channel(self, topic: str, message_encoding: str, schema_id: int,
                         metadata: Mapping[str, str] | None = None) -> int:
        channel_id = len(self._channels) + 1
        if channel_id > 0xFFFF:
            raise ValueError("MCAP channel ids are 16 bits: too many channels")
        channel = self._channels[channel_id] = Channel(
            id=channel_id, schema_id=schema_id, topic=topic, message_encoding=message_encoding,
            metadata=dict(metadata or {}))
        b = RecordBuilder()
        channel.write(b)
        self._chunk += b.end()
        self._index.append(array("Q"))
        self._counts.append(0)
        return channel_id

    def add_metadata(self, name: str, values: Mapping[str, str]) -> None:
        """A Metadata record (closes the open chunk first, so the record sits between chunks)."""
        self.close_chunk()
        b = RecordBuilder()
        Metadata(name=name, metadata=dict(values)).write(b)
        self._write_metadata(name, b.end())

    def _write_metadata(self, name: str, data: bytes) -> None:
        self._metadata_indexes.append(MetadataIndex(offset=self._pos, length=len(data), name=name))
        self._emit(data)

    # --- the hot path -------------------------------------------------------------------------
    def add_message(self, channel_id: int, log_time: int, data: bytes) -> None:
        """Append one message (log time = publish time, integer ns in [0, 2**64))."""
        # Per message only this; the chunk's time range and message count come from its index.
        chunk = self._chunk
        offset = len(chunk)
        counts = self._counts
        seq = counts[channel_id] + 1
        counts[channel_id] = seq
        chunk += _pack_message(5, _MESSAGE_FIXED + len(data), channel_id, seq & 0xFFFFFFFF, log_time, log_time)
        chunk += data
        ix = self._index[channel_id]
        ix.append(log_time)
        ix.append(offset)
        if offset >= self._chunk_size:
            self.close_chunk()

    @property
    def open_messages(self) -> int:
        """Messages in the open chunk (not handed to the file yet)."""
        return sum(len(ix) for ix in self._index) // 2

    def count(self, channel_id: int) -> int:
        """Messages written on one channel (closed and open chunks)."""
        return self._counts[channel_id]

    def channel_counts(self) -> dict[int, int]:
        """Messages written per channel id (closed and open chunks)."""
        return {cid: self._counts[cid] for cid in self._channels}

    # --- chunks -------------------------------------------------------------------------------
    def close_chunk(self) -> None:
        """Close the open chunk: compressed and written with its message indexes (no-op if empty)."""
        indexes = [(cid, ix) for cid, ix in enumerate(self._index) if ix]
        if not indexes:
            return  # no message (maybe Schema or Channel records: they wait for the next chunk)
        c_start = min(min(ix[0::2]) for _cid, ix in indexes)
        c_end = max(max(ix[0::2]) for _cid, ix in indexes)
        records = self._chunk
        self._index = [array("Q") for _ in self._index]
        self._chunk = bytearray()
        if not _LITTLE:  # MCAP is little-endian
            for _cid, ix in indexes:
                ix.byteswap()
        self._write_chunk(records, c_start, c_end, [(cid, ix.tobytes()) for cid, ix in indexes])

    def _write_chunk(self, records: bytearray, c_start: int, c_end: int, indexes: list[tuple[int, bytes]]) -> None:
        compressed = self._compress(records)
        name = self.compression.encode()
        head = _CHUNK.pack(6, 8 + 8 + 8 + 4 + 4 + len(name) + 8 + len(compressed),
                           c_start, c_end, len(records), zlib.crc32(records))
        chunk_start = self._pos
        self._emit(b"".join((head, _U32.pack(len(name)), name, _U64.pack(len(compressed)), compressed)))
        chunk_length = self._pos - chunk_start
        offsets: dict[int, int] = {}
        parts = []
        at = self._pos
        for cid, body in indexes:
            offsets[cid] = at
            part = _MESSAGE_INDEX.pack(7, 2 + 4 + len(body), cid, len(body)) + body
            parts.append(part)
            at += len(part)
        index_data = b"".join(parts)
        self._emit(index_data)
        b = RecordBuilder()
        ChunkIndex(
            message_start_time=c_start, message_end_time=c_end, chunk_start_offset=chunk_start,
            chunk_length=chunk_length, message_index_offsets=offsets, message_index_length=len(index_data),
            compression=self.compression, compressed_size=len(compressed), uncompressed_size=len(records)).write(b)
        block = self._chunk_index_blocks[-1]
        if len(block) >= _INDEX_BLOCK:
            block = bytearray()
            self._chunk_index_blocks.append(block)
        block += b.end()
        self._chunk_count += 1
        self._start = min(self._start, c_start)
        self._end = max(self._end, c_end)

    @property
    def chunk_index_bytes(self) -> int:
        """Bytes of Chunk Index records kept for the summary (the one part of the writer that grows)."""
        return sum(len(b) for b in self._chunk_index_blocks)

    def flush(self, *, fsync: bool = False) -> None:
        """Close the open chunk and hand everything to the OS (a SIGKILL then loses none of it).

        ``fsync`` also asks the OS to put it on the device (only matters for power loss).
        """
        self.close_chunk()
        self._out.flush()
        if fsync:
            os.fsync(self._out.fileno())

    # --- the end ------------------------------------------------------------------------------
    def finish(self, *, fsync: bool = False) -> None:
        """Write the last chunk, Data End, the summary and the footer (the stream stays open)."""
        self.close_chunk()
        self._write_summary()
        self.flush(fsync=fsync)

    def _write_summary(self) -> None:
        b = RecordBuilder()
        DataEnd(data_section_crc=self._data_crc).write(b)
        self._emit(b.end())

        summary_start = self._pos
        s = RecordBuilder()
        offsets: list[SummaryOffset] = []

        def group(opcode: int, records: list[Any]) -> None:
            if not records:
                return
            start = s.count
            for rec in records:
                rec.write(s)
            offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + start,
                                         group_length=s.count - start))

        def serialized(opcode: int, blocks: list[bytearray]) -> list[bytearray]:
            length = sum(len(b) for b in blocks)
            if length:
                offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + len(head),
                                             group_length=length))
            return blocks  # not joined: hours of Chunk Index records are megabytes

        counts = {cid: n for cid, n in self.channel_counts().items() if n}
        total = sum(counts.values())
        group(Opcode.SCHEMA, list(self._schemas.values()))
        group(Opcode.CHANNEL, list(self._channels.values()))
        group(Opcode.STATISTICS, [Statistics(
            attachment_count=0, channel_count=len(self._channels), channel_message_counts=counts,
            chunk_count=self._chunk_count, message_count=total,
            message_end_time=self._end if total else 0, message_start_time=self._start if total else 0,
            metadata_count=len(self._metadata_indexes), schema_count=len(self._schemas))])
        head = s.end()
        chunk_indexes = serialized(Opcode.CHUNK_INDEX, self._chunk_index_blocks)
        s = RecordBuilder()
        start = len(head) + sum(len(b) for b in chunk_indexes)
        for rec in self._metadata_indexes:
            rec.write(s)
        if self._metadata_indexes:
            offsets.append(SummaryOffset(group_opcode=Opcode.METADATA_INDEX, group_start=summary_start + start,
                                         group_length=s.count))
        tail = s.end()
        summary_offset_start = summary_start + start + len(tail)
        s = RecordBuilder()
        for off in offsets:
            off.write(s)
        # Written part by part, the CRC chained over them: joining them would copy the Chunk Index
        # records twice more at close (+4x their size in memory for a 4-hour session: bench_log_hours).
        parts = (head, *chunk_indexes, tail, s.end())
        footer_head = _FOOTER_HEAD.pack(Opcode.FOOTER, 8 + 8 + 4, summary_start, summary_offset_start)
        crc = 0
        for part in (*parts, footer_head):
            crc = zlib.crc32(part, crc)
        for part in parts:
            self._out.write(part)
        self._out.write(footer_head + _U32.pack(crc) + MAGIC)
