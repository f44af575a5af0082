"""The lean MCAP writer (autopilot.log.mcapfile) writes standard MCAP: every record, index and CRC checked.

The ``mcap`` package reads the file (indexed and streaming, CRCs validated) and sees exactly what its
own writer would have written for the same messages; the indexes Foxglove seeks with (chunk indexes,
message indexes, summary offsets, statistics) point where they say.
"""

from __future__ import annotations

import io
import struct
import zlib
from pathlib import Path

import lz4.frame
import pytest
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.reader import make_reader
from mcap.records import Chunk, DataEnd, Footer, Message
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import CompressionType, IndexType, Writer

from autopilot.log.mcapfile import MAGIC, McapFile
from autopilot.vocabulary.topics import TOPIC_TICK, TOPICS


@pytest.fixture(params=["zstd", "lz4", "none"])
def small_chunk_log(request, run_writer):
    """A full run (every topic) in many small chunks, written synchronously."""
    return run_writer(threaded=False, compression=request.param, chunk_size=8192)


def test_the_mcap_reader_reads_every_message_with_crcs_validated(small_chunk_log) -> None:
    exp = small_chunk_log
    with open(exp.path, "rb") as fh:
        reader = make_reader(fh, validate_crcs=True)
        got: dict[str, list[tuple[int, int, bytes]]] = {}
        for _schema, channel, msg in reader.iter_messages(log_time_order=False):
            got.setdefault(channel.topic, []).append((msg.log_time, msg.sequence, msg.data))
    assert set(got) == set(exp.payloads)
    for topic, msgs in got.items():
        assert [t for t, _s, _d in msgs] == exp.log_times[topic]
        assert [s for _t, s, _d in msgs] == list(range(1, len(msgs) + 1))  # per-channel sequence from 1


def test_statistics_and_summary_match_the_messages(small_chunk_log) -> None:
    exp = small_chunk_log
    with open(exp.path, "rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary is not None
    st = summary.statistics
    all_times = [t for times in exp.log_times.values() for t in times]
    assert st.message_count == len(all_times)
    assert (st.message_start_time, st.message_end_time) == (min(all_times), max(all_times))
    assert st.chunk_count == len(summary.chunk_indexes) > 10
    assert st.metadata_count == 2  # rov-l1.run and rov-l1.run_end
    assert st.schema_count == len(summary.schemas) and st.channel_count == len(summary.channels)
    per_topic = {summary.channels[cid].topic: n for cid, n in st.channel_message_counts.items()}
    assert per_topic == {topic: len(times) for topic, times in exp.log_times.items()}
    for channel in summary.channels.values():
        schema = summary.schemas[channel.schema_id]
        t = TOPICS[channel.topic]
        assert (channel.message_encoding, schema.encoding) == (t.message_encoding, t.schema_encoding)
        assert schema.data == t.schema_bytes
    assert {m.name for m in summary.metadata_indexes} == {"rov-l1.run", "rov-l1.run_end"}


def _decompress(chunk: Chunk) -> bytes:
    if chunk.compression == "zstd":
        return zstandard.decompress(chunk.data, max_output_size=chunk.uncompressed_size)
    if chunk.compression == "lz4":
        return lz4.frame.decompress(chunk.data)
    assert chunk.compression == ""
    return chunk.data


def _record_at(data: bytes, offset: int) -> tuple[int, bytes]:
    op, length = struct.unpack_from("<BQ", data, offset)
    return op, data[offset + 9: offset + 9 + length]


def test_message_and_chunk_indexes_point_at_their_records(small_chunk_log) -> None:
    data = small_chunk_log.path.read_bytes()
    with open(small_chunk_log.path, "rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary is not None
    for ci in summary.chunk_indexes:
        op, body = _record_at(data, ci.chunk_start_offset)
        assert op == 0x06 and 9 + len(body) == ci.chunk_length
        chunk = Chunk.read(ReadDataStream(io.BytesIO(body)))
        assert (chunk.message_start_time, chunk.message_end_time) == (ci.message_start_time, ci.message_end_time)
        assert len(chunk.data) == ci.compressed_size and chunk.uncompressed_size == ci.uncompressed_size
        records = breakup_chunk(chunk, validate_crc=True)
        messages = {i: r for i, r in enumerate(records) if isinstance(r, Message)}
        assert min(m.log_time for m in messages.values()) == ci.message_start_time
        assert max(m.log_time for m in messages.values()) == ci.message_end_time
        raw = _decompress(chunk)  # by hand, to check the index offsets byte-exactly
        assert zlib.crc32(raw) == chunk.uncompressed_crc
        seen = 0
        assert ci.message_index_offsets
        end = ci.chunk_start_offset + ci.chunk_length
        assert min(ci.message_index_offsets.values()) == end
        for channel_id, offset in ci.message_index_offsets.items():
            op, body = _record_at(data, offset)
            assert op == 0x07
            (cid, n_bytes) = struct.unpack_from("<HI", body)
            assert cid == channel_id
            pairs = struct.unpack_from(f"<{n_bytes // 8}Q", body, 6)
            for log_time, msg_offset in zip(pairs[0::2], pairs[1::2], strict=True):
                mop, mbody = _record_at(raw, msg_offset)
                assert mop == 0x05
                mcid, _seq, mlog = struct.unpack_from("<HIQ", mbody)
                assert (mcid, mlog) == (channel_id, log_time)
                seen += 1
        assert seen == len(messages)
        assert sum(len(_record_at(data, o)[1]) + 9 for o in ci.message_index_offsets.values()) \
            == ci.message_index_length


def test_summary_offsets_footer_crc_and_data_section_crc(small_chunk_log) -> None:
    data = small_chunk_log.path.read_bytes()
    assert data.startswith(MAGIC) and data.endswith(MAGIC)
    records = list(StreamReader(io.BytesIO(data), validate_crcs=True, emit_chunks=True).records)
    (data_end,) = [r for r in records if isinstance(r, DataEnd)]
    (footer,) = [r for r in records if isinstance(r, Footer)]
    assert data_end.data_section_crc != 0  # computed (and validated by the stream reader above)
    footer_at = len(data) - len(MAGIC) - (9 + 20)
    assert data[footer_at] == 0x02
    summary = data[footer.summary_start: footer_at]
    assert zlib.crc32(data[footer_at: footer_at + 9 + 16], zlib.crc32(summary)) == footer.summary_crc
    # Summary offsets: each group holds only records of its opcode.
    offset = footer.summary_offset_start
    groups = []
    while offset < footer_at:
        op, body = _record_at(data, offset)
        assert op == 0x0E
        groups.append(struct.unpack_from("<BQQ", body))
        offset += 9 + len(body)
    assert {g[0] for g in groups} == {0x03, 0x04, 0x0B, 0x08, 0x0D}
    for group_op, start, length in groups:
        at = start
        while at < start + length:
            op, body = _record_at(data, at)
            assert op == group_op
            at += 9 + len(body)
        assert at == start + length


def test_same_messages_read_back_as_from_the_mcap_packages_own_writer(tmp_path: Path) -> None:
    """Write one stream through both writers; the mcap reader sees the same schemas, channels, messages."""
    msgs = [(1 + (k % 3), 1_700_000_000_000_000_000 + 1000 * k, f'{{"k":{k}}}'.encode() * (1 + k % 7))
            for k in range(3000)]
    ours, theirs = tmp_path / "ours.mcap", tmp_path / "theirs.mcap"
    with open(ours, "wb") as fh:
        f = McapFile(fh, chunk_size=4096)
        f.start(library="test")
        sid = f.register_schema("s", "jsonschema", b"{}")
        for topic in ("/a", "/b", "/c"):
            f.register_channel(topic, "json", sid)
        f.add_metadata("m", {"x": "1"})
        for cid, t, d in msgs:
            f.add_message(cid, t, d)
        f.finish()
    with open(theirs, "wb") as fh:
        w = Writer(fh, chunk_size=4096, compression=CompressionType.ZSTD, index_types=IndexType.ALL)
        w.start(library="test")
        sid = w.register_schema("s", "jsonschema", b"{}")
        for topic in ("/a", "/b", "/c"):
            w.register_channel(topic, "json", sid)
        w.add_metadata("m", {"x": "1"})
        seq = {1: 0, 2: 0, 3: 0}
        for cid, t, d in msgs:
            seq[cid] += 1
            w.add_message(cid, t, d, t, seq[cid])
        w.finish()

    def read(path: Path):
        with open(path, "rb") as fh:
            r = make_reader(fh, validate_crcs=True)
            s = r.get_summary()
            out = [(c.topic, m.sequence, m.log_time, m.publish_time, m.data)
                   for _s, c, m in r.iter_messages(log_time_order=True)]
            meta = [(m.name, m.metadata) for m in r.iter_metadata()]
            return (out, meta, {k: (v.name, v.encoding, v.data) for k, v in s.schemas.items()},
                    {k: (v.topic, v.schema_id, v.message_encoding) for k, v in s.channels.items()},
                    s.statistics.message_count, dict(s.statistics.channel_message_counts))

    assert read(ours) == read(theirs)


def test_run_logger_files_declare_the_writer(run_writer) -> None:
    exp = run_writer(threaded=False)
    with open(exp.path, "rb") as fh:
        header = make_reader(fh).get_header()
    assert header.library.startswith("rov-l1/")
    assert TOPIC_TICK in exp.payloads
