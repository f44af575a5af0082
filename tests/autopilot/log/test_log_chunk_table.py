"""The summary's Chunk Index records parsed with numpy (ChunkTable) give what the record-by-record parse gave.

A vehicle log of hours has tens of thousands of chunks; the table keeps opening it independent of its
length (bench/bench_log_hours.py), so it must agree exactly with the per-record parse and the linear
scan, and select the same chunks as the reader's filter did.
"""

from __future__ import annotations

import struct
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from autopilot.log import RunLogger, load_run
from autopilot.log.index import (
    _MESSAGE_INDEX_HEAD,
    ChunkTable,
    IndexError_,
    LogIndex,
    _parse_chunk_index,
    chunk_table,
    read_index,
    scan,
)
from autopilot.vocabulary.topics import TOPIC_LINK, TOPIC_LOG, TOPIC_PARAMS, TOPIC_TICK, TOPICS

T0 = 1_797_000_000_000_000_000
TICK = 10_000_000
#: A whole /controller/tick payload (a CDR record holds every field), zeros where the test does not care.
_TICK0 = {f.name: 0 if f.type in ("integer", "boolean") else 0.0 for f in TOPICS[TOPIC_TICK].fields}


@pytest.fixture(scope="module")
def log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A vehicle-like log cut into many chunks: ticks in all, /link, /log and /params in some."""
    path = tmp_path_factory.mktemp("table") / "run.mcap"
    with RunLogger(path=path, threaded=False, chunk_size=2048) as logger:
        logger.log(TOPIC_PARAMS, {"version": 0, "values": {"PID_KP": 8.0}, "changed": [], "source": "defaults"}, T0)
        for k in range(3000):
            t = T0 + k * TICK
            logger.log(TOPIC_TICK, {**_TICK0, "tick": k, "t_sim": k * 0.01, "dt": 0.01, "depth_meas": 1.0 + k * 1e-4},
                       t)
            if k % 100 == 0:
                logger.log(TOPIC_LINK, {"link": "udpout:127.0.0.1:14550", "packets_in": k, "packets_out": 2 * k,
                                        "bytes_in": 9 * k, "bytes_out": 30 * k, "malformed": 0, "lost": 0,
                                        "faults": 0, "gcs_heartbeat_age": 0.5}, t + 1)
            if k % 700 == 0:
                logger.event(f"event {k}", log_time_ns=t + 2)
            if k == 2100:
                logger.log(TOPIC_PARAMS, {"version": 1, "values": {"PID_KP": 9.0}, "changed": ["PID_KP"],
                                          "source": "mavlink:255/190"}, t + 3)
    return path


def _summary_records(path: Path) -> tuple[bytes, list[int], list[int]]:
    """The summary section and the (body start, end) of each of its Chunk Index records."""
    data = path.read_bytes()
    summary_start = struct.unpack_from("<Q", data, len(data) - 8 - 29 + 9)[0]
    summary = data[summary_start:len(data) - 8 - 29]
    bodies, ends, pos = [], [], 0
    while pos < len(summary):
        op, length = struct.unpack_from("<BQ", summary, pos)
        if op == 0x08:
            bodies.append(pos + 9)
            ends.append(pos + 9 + length)
        pos += 9 + length
    return summary, bodies, ends


def test_the_table_equals_the_record_by_record_parse_and_the_scan(log: Path) -> None:
    index = read_index(log)
    assert isinstance(index.chunks, ChunkTable) and index.from_summary
    summary, bodies, ends = _summary_records(log)
    one_by_one = sorted((_parse_chunk_index(summary, b, e) for b, e in zip(bodies, ends, strict=True)),
                        key=lambda c: c.offset)
    with open(log, "rb") as fh:
        scanned = scan(fh, index.size)
    assert len(index.chunks) == len(one_by_one) > 40
    assert list(index.chunks) == one_by_one == scanned.chunks
    assert (index.start_time, index.end_time) == (scanned.start_time, scanned.end_time) == (T0, T0 + 2999 * TICK)
    # The same chunk is the same object, whichever way it is reached.
    assert index.chunks[5] is index.chunks[-len(index.chunks) + 5] is index.chunks[3:8][2]
    with pytest.raises(IndexError):
        index.chunks[len(index.chunks)]


@pytest.mark.parametrize("topics", [[TOPIC_TICK], [TOPIC_LOG], [TOPIC_PARAMS, TOPIC_LOG], [TOPIC_LINK], []])
def test_select_picks_what_the_filter_over_every_chunk_picked(log: Path, topics: list[str]) -> None:
    index = read_index(log)
    chunks = list(index.chunks)
    ids = index.channel_ids(set(topics))
    mid = chunks[len(chunks) // 2]
    spans = [(None, None), (mid.start_time, None), (None, mid.start_time), (mid.end_time, mid.end_time + 1),
             (-5, 0), (0, 1), (1 << 64, None), (None, 1 << 65), (T0 + 1000 * TICK, T0 + 1030 * TICK)]
    as_list = LogIndex(index.size, chunks=chunks)  # the linear scan's kind of index: a plain list
    for start, end in spans:
        expected = [c for c in chunks if (c.counts is None or any(c.counts.get(cid) for cid in ids))
                    and (start is None or c.end_time >= start) and (end is None or c.start_time < end)]
        assert index.select(ids, start, end) == expected == as_list.select(ids, start, end), (start, end)
    if topics == [TOPIC_LOG]:
        assert 1 <= len(index.select(ids)) <= 5  # the events' chunks only


def test_a_damaged_chunk_index_falls_back_to_the_scan_with_the_same_messages(log: Path, tmp_path: Path) -> None:
    data = bytearray(log.read_bytes())
    summary_start = struct.unpack_from("<Q", data, len(data) - 8 - 29 + 9)[0]
    _summary, bodies, _ends = _summary_records(log)
    struct.pack_into("<I", data, summary_start + bodies[3] + 32, 7)  # offsets map of 7 bytes: not 10-byte entries
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    index = read_index(bad)
    assert not index.from_summary and index.complete
    assert index.chunks == list(read_index(log).chunks)
    good, damaged = load_run(log, workers=1), load_run(bad, workers=1)
    assert damaged.message_count == good.message_count > 3000
    assert list(damaged.topic(TOPIC_TICK).log_time_ns) == list(good.topic(TOPIC_TICK).log_time_ns)


def _body(start: int, end: int, offset: int, length: int, entries: list[tuple[int, int]], index_length: int,
          name: bytes, compressed: int, uncompressed: int) -> bytes:
    mapping = b"".join(struct.pack("<HQ", cid, off) for cid, off in entries)
    return (struct.pack("<QQQQI", start, end, offset, length, len(mapping)) + mapping
            + struct.pack("<QI", index_length, len(name)) + name + struct.pack("<QQ", compressed, uncompressed))


_names = st.sampled_from([b"zstd", b"lz4", b"", b"a-long-compression"])


@st.composite
def _records(draw: st.DrawFn) -> list[bytes]:
    out = []
    offset = 100
    for _ in range(draw(st.integers(0, 12))):
        length = draw(st.integers(30, 5000))
        cids = draw(st.lists(st.integers(1, 65535), max_size=6, unique=True))
        counts = draw(st.lists(st.integers(0, 50), min_size=len(cids), max_size=len(cids)))
        at = offset + length
        entries = []
        for cid, n in zip(cids, counts, strict=True):
            entries.append((cid, at))
            at += _MESSAGE_INDEX_HEAD + 16 * n + draw(st.sampled_from([0, 0, 0, 5]))  # sometimes not back to back
        start = draw(st.integers(0, (1 << 64) - 1))
        out.append(_body(start, draw(st.integers(start, (1 << 64) - 1)), offset, length, entries,
                         at - offset - length, draw(_names), draw(st.integers(0, 1 << 40)),
                         draw(st.integers(0, 1 << 40))))
        offset = at + draw(st.integers(0, 100))
    return out


@settings(max_examples=150, deadline=None)
@given(_records(), st.booleans())
def test_any_valid_records_parse_as_one_by_one(records: list[bytes], shuffled: bool) -> None:
    if shuffled:
        records = records[::-1]  # out of file order: sorted by offset, as before
    data = b"pad" + b"".join(records)
    bodies, ends, pos = [], [], 3
    for r in records:
        bodies.append(pos)
        ends.append(pos + len(r))
        pos += len(r)
    table = chunk_table(data, bodies, ends)
    one_by_one = sorted((_parse_chunk_index(data, b, e) for b, e in zip(bodies, ends, strict=True)),
                        key=lambda c: c.offset)
    assert list(table) == one_by_one
    if one_by_one:
        assert table.start_time == min(c.start_time for c in one_by_one)
        assert table.end_time == max(c.end_time for c in one_by_one)


def test_cut_or_odd_records_are_refused_for_the_scan() -> None:
    good = _body(1, 2, 100, 50, [(1, 150), (2, 181)], 78, b"zstd", 40, 90)
    assert chunk_table(good, [0], [len(good)])[0].counts == {1: 1, 2: 2}
    with pytest.raises(IndexError_, match="overruns"):
        chunk_table(good, [0], [len(good) - 1])
    with pytest.raises(IndexError_, match="overruns"):
        chunk_table(good[:20], [0], [20])
    twice = _body(1, 2, 100, 50, [(1, 150), (1, 181)], 78, b"zstd", 40, 90)
    with pytest.raises(IndexError_, match="twice"):
        chunk_table(twice, [0], [len(twice)])


def test_chunk_index_records_kept_in_blocks_make_one_valid_summary(tmp_path: Path,
                                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    """The writer keeps the records in blocks (no ever-growing buffer); the summary joins them seamlessly."""
    from mcap.reader import make_reader

    from autopilot.log import mcapfile

    monkeypatch.setattr(mcapfile, "_INDEX_BLOCK", 1000)  # ~10 records a block: many block boundaries
    path = tmp_path / "blocks.mcap"
    with RunLogger(path=path, threaded=False) as logger:
        for k in range(400):
            logger.log(TOPIC_TICK, {**_TICK0, "tick": k, "t_sim": k * 0.01}, T0 + k * TICK)
            if k % 7 == 0:
                logger.event(f"event {k}", log_time_ns=T0 + k * TICK + 1)
            logger.flush()  # one chunk per tick
        blocks = logger._mcap._chunk_index_blocks
        assert len(blocks) > 30 and logger._mcap.chunk_index_bytes == sum(len(b) for b in blocks)
    with open(path, "rb") as fh:
        reader = make_reader(fh, validate_crcs=True)
        summary = reader.get_summary()
        assert summary is not None and len(summary.chunk_indexes) == 400
        assert sum(1 for _ in reader.iter_messages()) == 400 + 58
    index = read_index(path)
    with open(path, "rb") as fh:
        assert index.from_summary and list(index.chunks) == scan(fh, index.size).chunks
    assert len(index.select(index.channel_ids({TOPIC_LOG}))) == 58
