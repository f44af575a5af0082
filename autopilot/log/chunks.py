"""Decoding chunks: compressed MCAP chunk → per channel, log times and payloads (numeric columns or JSON).

:func:`decode_batch` is the unit of work of the reader: it opens the file itself (so a worker process
receives only offsets, never data), reads each chunk record with one ``pread``, checks its CRC,
decompresses it, and finds each wanted channel's messages through the chunk's Message Index
records (one ``pread`` of the index block, parsed with numpy: no Python step per message). Only
when a chunk has no usable message index (a file cut just after it, or a writer that writes none)
are its records walked one by one.

The CDR topics (the 100 Hz controller tick and SITL truth, :mod:`autopilot.log.cdr`) are not
parsed at all: their fixed-size records are gathered with one strided numpy copy per channel and
chunk and viewed through the layout of their ``.msg`` definition (:func:`_cdr_part`).

In logs written before that (every topic JSON), the messages of the topics whose schema declares
only numbers, integers and booleans are parsed together, one msgspec decode per chunk: the chunk is
made one JSON array by overwriting the record headers between the payloads with a comma and
spaces (:func:`_as_array`), decoded into structs holding the union of those topics' fields, and
turned into one float64 block (messages × fields) per topic by ``numpy.fromiter`` over
``operator.attrgetter`` (both in C); JSON ``null`` becomes NaN. The other topics' payloads are
parsed with one ``orjson.loads`` of ``[msg,msg,…]`` per channel and chunk. A chunk whose numeric
messages do not fit (a field missing, a string where a number should be, a payload that is not
one JSON value) is parsed that way too, for the channel at fault only, and kept as decoded records:
nothing is lost, only the fast path (docs/logs.md measures both).
"""

from __future__ import annotations

import functools
import itertools
import operator
import os
import struct
import zlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import msgspec
import numpy as np

from autopilot.log import cdr, encoding
from autopilot.log.index import _CHUNK_HEAD, OP_CHANNEL, OP_CHUNK, OP_MESSAGE, OP_SCHEMA, ChunkInfo

_MESSAGE_DATA = 1 + 8 + 2 + 4 + 8 + 8  # opcode, length, channel, sequence, log time, publish time
_U64 = np.dtype("<u8")
_BYTE_OFFSETS = np.arange(8)
_HEAD = struct.Struct("<BQH")  # opcode, record length, channel id
#: Up to this many messages of a channel in a chunk, their headers are read in Python, not numpy.
_SMALL = 48
#: Chunks up to this size (uncompressed) are decoded in groups of about GROUP_BYTES (_decode_group).
GROUP_CHUNKS_BELOW = 128 * 1024
GROUP_BYTES = 1024 * 1024


class ChunkError(ValueError):
    """A chunk that cannot be decoded (damaged, cut, unknown compression)."""


@dataclass
class Part:
    """The messages of one channel in one chunk (or batch of chunks), in file order."""

    times: np.ndarray  #: int64 log times, ns
    #: numeric fast path: float64 messages × fields (JSON), or the CDR records (a structured array)
    values: np.ndarray | None = None
    records: list[Any] | None = None  #: decoded payloads (other topics, or the fast path's fallback)


@dataclass
class BatchResult:
    """What :func:`decode_batch` found: parts per channel id, and records met while walking chunks."""

    parts: dict[int, list[Part]] = field(default_factory=dict)
    schemas: list[tuple[int, str, str, bytes]] = field(default_factory=list)  #: id, name, encoding, data
    channels: list[tuple[int, int, str, str]] = field(default_factory=list)  #: id, schema id, topic, encoding
    undecodable: int = 0
    errors: list[str] = field(default_factory=list)  #: damaged chunks, skipped
    uncompressed: int = 0  #: bytes decompressed
    done_chunks: int = 0


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    if compression == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == "lz4":
        import lz4.frame

        return bytes(lz4.frame.decompress(data))
    if compression == "":
        return data
    raise ChunkError(f"unknown chunk compression {compression!r}")


def read_chunk(fd: int, info: ChunkInfo) -> bytes:
    """The chunk's uncompressed records, CRC checked (raises ChunkError)."""
    rec = os.pread(fd, info.length, info.offset)
    if len(rec) != info.length or rec[0] != OP_CHUNK:
        raise ChunkError(f"chunk at byte {info.offset}: not a complete chunk record")
    try:
        _start, _end, usize, crc = _CHUNK_HEAD.unpack_from(rec, 9)
        p = 9 + _CHUNK_HEAD.size
        name_len = struct.unpack_from("<I", rec, p)[0]
        p += 4 + name_len
        csize = struct.unpack_from("<Q", rec, p)[0]
    except struct.error:
        raise ChunkError(f"chunk at byte {info.offset}: record too short for its header") from None
    p += 8
    if p + csize > len(rec):
        raise ChunkError(f"chunk at byte {info.offset}: compressed data overruns the record")
    try:
        data = _decompress(info.compression, rec[p:p + csize], usize)
    except ChunkError:
        raise
    except Exception as exc:  # zstd/lz4 errors have no common base class
        raise ChunkError(f"chunk at byte {info.offset}: cannot decompress: {exc}") from None
    if len(data) != usize:
        raise ChunkError(f"chunk at byte {info.offset}: {len(data)} bytes uncompressed, {usize} announced")
    if crc and zlib.crc32(data) != crc:
        raise ChunkError(f"chunk at byte {info.offset}: CRC mismatch")
    return data


def _indexed(fd: int, info: ChunkInfo, wanted: Sequence[int]) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """(log times, offsets in the chunk) per wanted channel, from the chunk's Message Index records."""
    base = info.offset + info.length
    block = os.pread(fd, info.index_length, base)
    out = {}
    counts = info.counts or {}
    for cid in wanted:
        n = counts.get(cid, 0)
        off = info.index_offsets.get(cid)
        if not n or off is None:
            continue
        at = off - base + 15
        if at + 16 * n > len(block):
            raise ChunkError(f"chunk at byte {info.offset}: message index of channel {cid} is cut")
        pairs = np.frombuffer(block, _U64, count=2 * n, offset=at).reshape(n, 2)
        out[cid] = (pairs[:, 0].astype(np.int64), pairs[:, 1].astype(np.int64))
    return out


def _walk(data: bytes, wanted: set[int] | None, result: BatchResult
          ) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """Every record of a chunk, one by one: messages of wanted channels, and Schema/Channel records."""
    from mcap.data_stream import ReadDataStream
    from mcap.records import Channel, Schema

    found: dict[int, tuple[list[int], list[int]]] = {}
    pos, n = 0, len(data)
    unpack = struct.Struct("<BQ").unpack_from
    while pos + 9 <= n:
        op, length = unpack(data, pos)
        end = pos + 9 + length
        if end > n:
            raise ChunkError("a record inside the chunk overruns it")
        if op == OP_MESSAGE:
            cid = int.from_bytes(data[pos + 9:pos + 11], "little")
            if wanted is None or cid in wanted:
                times, offs = found.setdefault(cid, ([], []))
                times.append(int.from_bytes(data[pos + 15:pos + 23], "little"))
                offs.append(pos)
        elif op in (OP_SCHEMA, OP_CHANNEL):
            import io

            stream = ReadDataStream(io.BytesIO(data[pos + 9:end]))
            if op == OP_SCHEMA:
                s = Schema.read(stream)
                result.schemas.append((s.id, s.name, s.encoding, bytes(s.data)))
            else:
                c = Channel.read(stream)
                result.channels.append((c.id, c.schema_id, c.topic, c.message_encoding))
        pos = end
    return {cid: (np.array(t, dtype=np.int64), np.array(o, dtype=np.int64)) for cid, (t, o) in found.items()}


def _payload_bounds(arr: np.ndarray, offs: np.ndarray, cid: int, chunk_at: int,
                    limits: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Start and end of each message's data, read from the record headers with numpy (validated).

    ``limits``: where each message's chunk ends in ``arr`` (chunks decoded together), else its end."""
    if offs.size == 0:
        return offs, offs
    if offs.size <= _SMALL and limits is None:
        return _payload_bounds_small(arr, offs, cid, chunk_at)
    if int(offs.max()) + _MESSAGE_DATA > arr.size or int(offs.min()) < 0:
        raise ChunkError(f"chunk at byte {chunk_at}: message index points outside the chunk")
    stride = np.diff(offs)
    if stride.size and int(stride.min()) == int(stride.max()) > 0:
        # At a constant stride (a channel between the same others, as in our files): the header
        # fields are strided views of the chunk, no gather.
        step, first, n = int(stride[0]), int(offs[0]), offs.size

        def field(dtype: str, at: int) -> np.ndarray:
            return np.ndarray((n,), np.dtype(dtype), buffer=arr, offset=first + at, strides=(step,))

        ops, lengths, chans = field("u1", 0), field("<u8", 1).astype(np.int64), field("<u2", 9)
    else:
        ops = arr[offs]
        lengths = arr[(offs + 1)[:, None] + _BYTE_OFFSETS].copy().view(_U64).ravel().astype(np.int64)
        chans = arr[offs + 9].astype(np.int64) | (arr[offs + 10].astype(np.int64) << 8)
    if not (ops == OP_MESSAGE).all():
        raise ChunkError(f"chunk at byte {chunk_at}: message index does not point at messages")
    if not (chans == cid).all():
        raise ChunkError(f"chunk at byte {chunk_at}: message index of channel {cid} points at another channel")
    ends = offs + 9 + lengths
    if int(ends.max()) > arr.size or int(lengths.min()) < _MESSAGE_DATA - 9 or \
            (limits is not None and bool((ends > limits).any())):
        raise ChunkError(f"chunk at byte {chunk_at}: a message overruns the chunk")
    return offs + _MESSAGE_DATA, ends


def _payload_bounds_small(arr: np.ndarray, offs: np.ndarray, cid: int, chunk_at: int
                          ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_payload_bounds` for a few messages (vehicle logs: a 0.25 s chunk holds ~25 ticks),
    where a Python loop costs less than a dozen numpy calls."""
    data = arr.data.cast("B") if isinstance(arr, np.ndarray) else arr
    n = len(data)
    starts, ends = [], []
    unpack = _HEAD.unpack_from
    for off in offs.tolist():
        if off < 0 or off + _MESSAGE_DATA > n:
            raise ChunkError(f"chunk at byte {chunk_at}: message index points outside the chunk")
        op, length, channel = unpack(data, off)
        if op != OP_MESSAGE or channel != cid:
            raise ChunkError(f"chunk at byte {chunk_at}: message index of channel {cid} does not point at "
                             "its messages")
        end = off + 9 + length
        if end > n or length < _MESSAGE_DATA - 9:
            raise ChunkError(f"chunk at byte {chunk_at}: a message overruns the chunk")
        starts.append(off + _MESSAGE_DATA)
        ends.append(end)
    return np.array(starts, dtype=np.int64), np.array(ends, dtype=np.int64)


def _decode_records(payloads: list[bytes], result: BatchResult) -> tuple[list[Any], list[int]]:
    """Payloads decoded one by one (the slow path): the good ones and their positions."""
    good, keep = [], []
    for i, p in enumerate(payloads):
        try:
            good.append(encoding.decode(p))
        except ValueError:
            result.undecodable += 1
            continue
        keep.append(i)
    return good, keep


def _parse(payloads: list[bytes], fields: tuple[str, ...] | None, times: np.ndarray,
           result: BatchResult) -> Part:
    blob = b"[" + b",".join(payloads) + b"]"
    try:
        decoded = encoding.decode(blob)
    except ValueError:  # at least one message is not JSON: find which, keep the others
        decoded = None
    if decoded is None or len(decoded) != len(payloads):  # (or one held several values: "{…},{…}")
        decoded, keep = _decode_records(payloads, result)
        times = times[keep]
    if fields is not None and decoded:
        try:
            rows = list(map(operator.itemgetter(*fields), decoded)) if len(fields) > 1 else \
                [(d[fields[0]],) for d in decoded]
            values = np.array(rows, dtype=np.float64)
            if values.shape == (len(decoded), len(fields)):
                return Part(times, values=values)
        except (KeyError, TypeError, ValueError, IndexError):
            pass  # not the declared flat numeric shape: keep the records
    return Part(times, records=decoded)


def decode_chunk(fd: int, info: ChunkInfo, specs: dict[int, tuple[str, ...] | None], start: int | None,
                 end: int | None, result: BatchResult, cdr_defs: Mapping[int, str] | None = None) -> None:
    """Decode the wanted channels (``specs``: channel id → numeric field order, or None) of one chunk;
    ``cdr_defs``: the channels that are CDR, with their ``.msg`` definitions."""
    data = read_chunk(fd, info)
    result.uncompressed += len(data)
    wanted = list(specs)
    # (without a complete message index, the records are walked)
    located = _indexed(fd, info, wanted) if _has_index(info) else _walk(data, set(wanted), BatchResult())
    _decode_located(data, located, specs, start, end, result, cdr_defs or {}, info.offset)


def _has_index(info: ChunkInfo) -> bool:
    return info.counts is not None and bool(info.index_offsets or not info.counts)


def _decode_group(fd: int, infos: Sequence[ChunkInfo], specs: dict[int, tuple[str, ...] | None],
                  start: int | None, end: int | None, result: BatchResult, cdr_defs: Mapping[int, str]) -> None:
    """Small chunks (a real-time session closes one every 0.25 s: ~25 ticks) decoded as one.

    Each chunk is read and CRC-checked alone and its Message Index offsets checked against its own
    size; then the records of all are joined and their messages decoded together, with every
    message held to the end of its own chunk. Per chunk, that was most of the work: an hour of
    vehicle log is 14 400 chunks. If anything in the joined records does not check out, each chunk
    is decoded alone, so that only a damaged one is lost.
    """
    wanted = list(specs)
    datas: list[bytes] = []
    good: list[ChunkInfo] = []
    found: dict[int, list[tuple[np.ndarray, np.ndarray, np.ndarray]]] = {}
    damaged: dict[int, str] = {}  # chunk offset → what is wrong: named in file order, as one by one does
    base = 0
    for info in infos:
        try:
            data = read_chunk(fd, info)
            located = _indexed(fd, info, wanted)
            for _cid, (_times, offs) in located.items():
                if offs.size and (int(offs.min()) < 0 or int(offs.max()) + _MESSAGE_DATA > len(data)):
                    raise ChunkError(f"chunk at byte {info.offset}: message index points outside the chunk")
        except ChunkError as exc:
            damaged[info.offset] = str(exc)
            continue
        finally:
            result.done_chunks += 1
        result.uncompressed += len(data)
        datas.append(data)
        good.append(info)
        for cid, (times, offs) in located.items():
            found.setdefault(cid, []).append((times, offs + base, np.full(offs.size, base + len(data), np.int64)))
        base += len(data)
    joined = b"".join(datas)
    merged = {cid: tuple(np.concatenate(x) for x in zip(*parts, strict=True)) for cid, parts in found.items()}
    try:
        _decode_located(joined, {cid: (t, o) for cid, (t, o, _l) in merged.items()}, specs, start, end, result,
                        cdr_defs, infos[0].offset, {cid: lim for cid, (_t, _o, lim) in merged.items()})
    except ChunkError:  # (nothing of the group is in result yet)
        result.uncompressed -= len(joined)  # (counted again by decode_chunk)
        for info in good:  # one by one: the damaged chunk is named and skipped, the others kept
            try:
                decode_chunk(fd, info, specs, start, end, result, cdr_defs)
            except ChunkError as exc:
                damaged[info.offset] = str(exc)
    result.errors.extend(damaged[at] for at in sorted(damaged))


def _decode_located(data: bytes, located: Mapping[int, tuple[np.ndarray, np.ndarray]],
                    specs: dict[int, tuple[str, ...] | None], start: int | None, end: int | None,
                    result: BatchResult, cdr_defs: Mapping[int, str], chunk_at: int,
                    limits: Mapping[int, np.ndarray] | None = None) -> None:
    """The wanted messages of ``data`` (one chunk's records, or several joined), at ``located``
    (log times, record offsets per channel). Every message is checked before any is decoded, so a
    ChunkError leaves ``result`` as it was."""
    arr = np.frombuffer(data, np.uint8)
    bounds: list[tuple[int, np.ndarray, np.ndarray, np.ndarray]] = []
    for cid in specs:
        if cid not in located:
            continue
        times, offs = located[cid]
        lim = limits.get(cid) if limits is not None else None
        if start is not None or end is not None:
            keep = np.ones(times.size, dtype=bool)
            if start is not None:
                keep &= times >= start
            if end is not None:
                keep &= times < end
            times, offs = times[keep], offs[keep]
            lim = lim[keep] if lim is not None else None
        if times.size == 0:
            continue
        if times.size > 1 and not (np.diff(offs) > 0).all():  # file order, as the writer wrote them
            order = np.argsort(offs, kind="stable")
            times, offs = times[order], offs[order]
            lim = lim[order] if lim is not None else None
        a, b = _payload_bounds(arr, offs, cid, chunk_at, lim)
        bounds.append((cid, times, a, b))
    numeric: list[tuple[int, np.ndarray, np.ndarray, np.ndarray]] = []
    for cid, times, a, b in bounds:
        if cid in cdr_defs:
            layout = cdr.layout(cdr_defs[cid])
            if layout is not None:
                result.parts.setdefault(cid, []).append(_cdr_part(data, arr, a, b, times, layout, result))
                continue
        if specs[cid] is not None:
            numeric.append((cid, times, a, b))
            continue
        result.parts.setdefault(cid, []).append(_parse(_slices(data, a, b), None, times, result))
    if numeric:
        _parse_numeric(data, numeric, specs, result)


def _cdr_part(data: bytes, arr: np.ndarray, a: np.ndarray, b: np.ndarray, times: np.ndarray,
              layout: cdr.CdrLayout, result: BatchResult) -> Part:
    """A CDR channel's messages in one chunk as a float64 block: their records gathered back to back
    (a strided view when they lie at a constant stride, as in our files; else one join) and viewed
    through the layout. A message too short for the layout or with an unknown header is skipped and
    counted (``undecodable``); the others are read."""
    size = layout.size
    ok = (b - a) >= size  # longer is allowed: another writer may pad the end to an alignment
    last = arr.size - 1  # (clamped: a message too short to hold a header is already refused)
    ok &= (arr[np.minimum(a, last)] == 0) & (arr[np.minimum(a + 1, last)] <= 1)  # CDR, either byte order
    if not ok.all():
        result.undecodable += int(ok.size - np.count_nonzero(ok))
        a, times = a[ok], times[ok]
    n = a.size
    if n == 0:
        return Part(times, values=np.empty(0, layout.dtype))
    stride = np.diff(a)  # (sorted: decode_chunk keeps file order)
    if n > 1 and int(stride.min()) == int(stride.max()) >= size:
        raw = np.ascontiguousarray(np.lib.stride_tricks.as_strided(
            arr[int(a[0]):], shape=(n, size), strides=(int(stride[0]), 1), writeable=False)).ravel()
    elif n == 1:
        raw = arr[int(a[0]):int(a[0]) + size].copy()  # (a copy: a view would keep the chunk alive)
    else:
        raw = np.frombuffer(b"".join([data[i:i + size] for i in a.tolist()]), np.uint8)
    return Part(times, values=layout.records(raw))


def _slices(data: bytes, a: np.ndarray, b: np.ndarray) -> list[bytes]:
    return [data[i:j] for i, j in zip(a.tolist(), b.tolist(), strict=True)]


#: A numeric field's JSON values: numbers (integers too), booleans, or null (NaN).
_NUM = float | bool | None


@functools.lru_cache(maxsize=64)
def _rows_decoder(fields: tuple[str, ...]) -> Any:
    """msgspec decoder of a JSON array of objects into structs with these fields (UNSET when absent).

    The attributes are ``f0``, ``f1``, … (renamed to the JSON keys), so that any key is allowed;
    keys not listed are skipped, a value of another JSON type is a validation error.
    """
    row = msgspec.defstruct("Row", [(f"f{i}", _NUM, msgspec.UNSET) for i in range(len(fields))],
                            rename={f"f{i}": f for i, f in enumerate(fields)}, gc=False)
    return msgspec.json.Decoder(list[row])  # type: ignore[valid-type]


def _as_array(data: bytes, starts: np.ndarray, ends: np.ndarray) -> bytes | bytearray | None:
    """One JSON array of the payloads ``data[starts[i]:ends[i]]`` (sorted, disjoint).

    When every payload follows a record header of the same size (a chunk whose messages are all
    wanted: the usual whole-run read), the headers are overwritten in a copy of the chunk by a comma
    and spaces, which JSON ignores: one copy and one numpy scatter instead of a slice per message.
    Otherwise (other messages in between) the payloads are sliced and joined. None if two payloads
    touch or overlap (only a damaged index can say so).
    """
    n = len(data)
    prev = np.empty_like(ends)
    prev[0] = 0
    prev[1:] = ends[:-1]
    gaps = starts - prev
    if int(gaps.min()) < 1:
        return None
    g = int(gaps[0])
    if not (g <= 64 and (gaps == g).all()):
        return b"[" + b",".join(_slices(data, starts, ends)) + b"]"
    buf = bytearray(n + 1)
    buf[:n] = data
    pad = np.full(g, 0x20, np.uint8)
    pad[0] = 0x2C  # ","
    np.frombuffer(buf, np.uint8)[prev[:, None] + np.arange(g)] = pad
    buf[0] = 0x5B  # "["
    last = int(ends[-1])
    buf[last:n] = b" " * (n - last)
    buf[n] = 0x5D  # "]"
    return buf


def _block(rows: Sequence[Any], get: Callable[[Any], Any], width: int) -> np.ndarray | None:
    """rows × width float64 from the decoded structs; None if a field is absent from a message (UNSET)."""
    m = len(rows)
    try:
        if width == 1:
            return np.fromiter(map(get, rows), np.float64, m).reshape(m, 1)
        return np.fromiter(itertools.chain.from_iterable(map(get, rows)), np.float64, m * width).reshape(m, width)
    except TypeError:  # a null (None) somewhere: numpy's array makes it NaN (fromiter cannot)
        pass
    try:
        return np.array(list(map(get, rows)), dtype=np.float64).reshape(m, width)
    except (TypeError, ValueError):
        return None


def _parse_numeric(data: bytes, numeric: list[tuple[int, np.ndarray, np.ndarray, np.ndarray]],
                   specs: dict[int, tuple[str, ...] | None], result: BatchResult) -> None:
    """The numeric channels of one chunk: one msgspec parse of all their messages, then a float64
    block per channel (:func:`_block`; null → NaN).

    A chunk that does not fit (a value of another type, a field missing, not JSON) is parsed by
    :func:`_parse` channel by channel instead: the same values, or the records when the shape breaks.
    """
    names: dict[str, int] = {}
    for cid, *_rest in numeric:
        for f in specs[cid] or ():
            names.setdefault(f, len(names))
    starts = np.concatenate([a for _c, _t, a, _b in numeric])
    ends = np.concatenate([b for _c, _t, _a, b in numeric])
    which = np.concatenate([np.full(a.size, k) for k, (_c, _t, a, _b) in enumerate(numeric)])
    if len(numeric) > 1:
        order = np.argsort(starts, kind="stable")
        starts, ends, which = starts[order], ends[order], which[order]
    rows: list[Any] | None = None
    buf = _as_array(data, starts, ends)
    if buf is not None:
        try:
            rows = _rows_decoder(tuple(names)).decode(buf)
        except (msgspec.DecodeError, msgspec.ValidationError):
            rows = None
        if rows is not None and len(rows) != starts.size:
            rows = None  # a payload held more than one JSON value
    if rows is None and len(numeric) > 1:  # find the channel at fault: the others keep this path
        for one in numeric:
            _parse_numeric(data, [one], specs, result)
        return
    for k, (cid, times, a, b) in enumerate(numeric):
        fields = specs[cid] or ()
        values = None
        if rows is not None:
            if len(numeric) == 1:
                mine = rows
            else:
                sel = np.flatnonzero(which == k).tolist()
                mine = operator.itemgetter(*sel)(rows) if len(sel) > 1 else [rows[sel[0]]]
            values = _block(mine, operator.attrgetter(*(f"f{names[f]}" for f in fields)), len(fields))
        if values is not None:
            result.parts.setdefault(cid, []).append(Part(times, values=values))
        else:
            result.parts.setdefault(cid, []).append(_parse(_slices(data, a, b), fields, times, result))


def discover_channels(path: str, chunks: Sequence[ChunkInfo], known: set[int]) -> BatchResult:
    """Schema and Channel records inside the chunks that mention channels not yet known (linear scans).

    Our writer puts a channel's records in the chunk of its first message, so this walks only the
    first chunks of a file (and chunks without message indexes, whose channels are not listed).
    """
    result = BatchResult()
    fd = os.open(path, os.O_RDONLY)
    try:
        for info in chunks:
            if info.counts is not None and set(info.counts) <= known:
                continue
            try:
                _walk(read_chunk(fd, info), set(), result)
            except ChunkError as exc:
                result.errors.append(str(exc))
            known |= {cid for cid, *_rest in result.channels}
    finally:
        os.close(fd)
    return result


def decode_batch(path: str, chunks: Sequence[ChunkInfo], specs: dict[int, tuple[str, ...] | None],
                 start: int | None = None, end: int | None = None,
                 cdr_defs: Mapping[int, str] | None = None) -> BatchResult:
    """Decode ``chunks`` of the file at ``path`` (a worker's task; chunks in file order).

    A damaged chunk is skipped and named in ``errors``; the others are decoded.
    """
    result = BatchResult()
    cdr_defs = cdr_defs or {}
    fd = os.open(path, os.O_RDONLY)
    group: list[ChunkInfo] = []
    size = 0

    def flush() -> None:
        nonlocal size
        if len(group) > 1:
            _decode_group(fd, group, specs, start, end, result, cdr_defs)
        elif group:
            one(group[0])
        group.clear()
        size = 0

    def one(info: ChunkInfo) -> None:
        try:
            decode_chunk(fd, info, specs, start, end, result, cdr_defs)
        except ChunkError as exc:
            result.errors.append(str(exc))
        result.done_chunks += 1

    try:
        for info in chunks:
            if info.uncompressed_size <= GROUP_CHUNKS_BELOW and _has_index(info):
                group.append(info)
                size += info.uncompressed_size
                if size >= GROUP_BYTES:
                    flush()
                continue
            flush()
            one(info)
        flush()
    finally:
        os.close(fd)
    return result
