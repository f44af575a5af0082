"""Small chunks (a real-time session closes one every 0.25 s) are decoded in groups: same values, same losses.

A vehicle hour is 14 400 chunks of ~25 ticks; decoding them one by one cost more than decompressing
them (bench/bench_log_hours.py). Grouped, every value must still be what the file holds, and a damaged
chunk must still cost only its own messages.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from autopilot.log import NotMcapError, load_run
from autopilot.log import chunks as chunks_mod
from autopilot.log.index import read_index
from autopilot.replay import same_bits
from autopilot.vocabulary.topics import TOPIC_TICK, TOPIC_TRUTH
from tests.autopilot.log.test_log_index import N, log  # noqa: F401  (the module's 4 kB-chunk log)


def _ungrouped(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(chunks_mod, "GROUP_CHUNKS_BELOW", 0)


def test_grouped_and_one_by_one_give_the_same_columns(log: Path, monkeypatch: pytest.MonkeyPatch) -> None:  # noqa: F811
    index = read_index(log)
    assert len(index.chunks) > 20 and max(c.uncompressed_size for c in index.chunks) < 8192  # all grouped
    grouped = load_run(log, workers=1)
    _ungrouped(monkeypatch)
    alone = load_run(log, workers=1)
    for topic in (TOPIC_TICK, TOPIC_TRUTH):
        a, b = grouped.topic(topic), alone.topic(topic)
        assert len(a) == len(b) > 0 and (a.log_time_ns == b.log_time_ns).all()
        for f in a.fields:
            assert a[f].dtype == b[f].dtype and same_bits(a[f], b[f]).all(), (topic, f)
    assert grouped.topic("/params").records == alone.topic("/params").records


def test_a_damaged_message_index_in_a_group_costs_only_its_chunk(log: Path, tmp_path: Path,  # noqa: F811
                                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    index = read_index(log)
    tick_cid = next(c.id for c in index.channels.values() if c.topic == TOPIC_TICK)
    victim = index.chunks[7]
    in_victim = (victim.counts or {})[tick_cid]
    data = bytearray(log.read_bytes())
    # The tick channel's Message Index record of that chunk: opcode, length, channel id, array length,
    # then (log time, offset) pairs. Its second message now points at the chunk's first byte + 1.
    at = victim.index_offsets[tick_cid] + 1 + 8 + 2 + 4 + 16 + 8
    struct.pack_into("<Q", data, at, 1)
    bad = tmp_path / "bad-index.mcap"
    bad.write_bytes(bytes(data))
    for grouped in (True, False):
        if not grouped:
            _ungrouped(monkeypatch)
        run = load_run(bad, workers=1)
        ticks = run.topic(TOPIC_TICK)
        assert len(ticks) == N - in_victim, grouped  # the other chunks' ticks are all there
        assert f"chunk at byte {victim.offset}" in run.note and "1 damaged chunk(s)" in run.note
        assert np.isin(np.arange(N), ticks["tick"]).sum() == N - in_victim


def test_damaged_chunks_of_a_group_are_named_in_file_order(log: Path, tmp_path: Path,  # noqa: F811
                                                           monkeypatch: pytest.MonkeyPatch) -> None:
    """A chunk whose message index is wrong (found only when the group is decoded one by one) before
    a chunk whose records are damaged (found at once): the note names the first in the file, grouped or not."""
    index = read_index(log)
    tick_cid = next(c.id for c in index.channels.values() if c.topic == TOPIC_TICK)
    early, late = index.chunks[7], index.chunks[9]
    data = bytearray(log.read_bytes())
    struct.pack_into("<Q", data, early.index_offsets[tick_cid] + 1 + 8 + 2 + 4 + 16 + 8, 1)
    data[late.offset + late.length - 10] ^= 0xFF  # in its compressed records
    bad = tmp_path / "two-damaged.mcap"
    bad.write_bytes(bytes(data))
    notes = []
    for grouped in (True, False):
        if not grouped:
            _ungrouped(monkeypatch)
        notes.append(load_run(bad, workers=1).note)
    assert notes[0] == notes[1]
    assert f"2 damaged chunk(s) skipped (first: chunk at byte {early.offset}:" in notes[0]


@settings(max_examples=40, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(damage=st.lists(st.tuples(st.one_of(st.floats(0.0, 1.0), st.floats(0.9, 1.0)), st.integers(0, 255)),
                       min_size=1, max_size=6))
def test_any_damage_is_read_and_the_same_grouped_or_one_by_one(log: Path, tmp_path_factory: pytest.TempPathFactory,  # noqa: F811
                                                               damage: list[tuple[float, int]]) -> None:
    """Bytes changed anywhere in a small-chunk log (records, message indexes, summary, footer; half
    of them in the last tenth, where the summary is): the log still loads (a damaged summary is
    scanned, a damaged chunk skipped; only a changed magic is refused, as not MCAP), and the
    grouped reader keeps exactly what the one-by-one reader keeps."""
    data = bytearray(log.read_bytes())
    for where, value in damage:
        data[min(len(data) - 1, int(where * len(data)))] = value
    bad = tmp_path_factory.mktemp("damaged") / "run.mcap"
    bad.write_bytes(bytes(data))
    if bytes(data[:8]) != log.read_bytes()[:8]:  # the magic: not an MCAP file any more, and said so
        with pytest.raises(NotMcapError):
            load_run(bad, workers=1)
        return
    runs = []
    for below in (chunks_mod.GROUP_CHUNKS_BELOW, 0):
        old, chunks_mod.GROUP_CHUNKS_BELOW = chunks_mod.GROUP_CHUNKS_BELOW, below
        try:
            runs.append(load_run(bad, workers=1))
        finally:
            chunks_mod.GROUP_CHUNKS_BELOW = old
    grouped, alone = runs
    assert grouped.note == alone.note
    for topic in alone.topics:
        a, b = grouped.topic(topic), alone.topic(topic)
        assert len(a) == len(b) and (a.log_time_ns == b.log_time_ns).all(), topic
        for f in b.fields:
            if b[f].dtype.kind in "fiub":
                assert same_bits(a[f], b[f]).all(), (topic, f)
            else:
                assert a[f].tolist() == b[f].tolist(), (topic, f)


@pytest.mark.parametrize("value", [2**62, 0, 12345])
def test_a_summary_that_parses_but_points_elsewhere_is_scanned(log: Path, tmp_path: Path, value: int) -> None:  # noqa: F811
    """A changed message index offset in the summary's Chunk Index: the reader must not read,
    count or allocate by it (2**62 once asked for petabytes); the file is scanned, nothing is lost."""
    index = read_index(log)
    tick_cid = next(c.id for c in index.channels.values() if c.topic == TOPIC_TICK)
    victim = index.chunks[3]
    data = bytearray(log.read_bytes())
    entry = struct.pack("<H", tick_cid) + struct.pack("<Q", victim.index_offsets[tick_cid])
    at = data.rindex(entry)  # in the summary (the file's last copy of these bytes)
    struct.pack_into("<Q", data, at + 2, value)
    bad = tmp_path / "bad-summary.mcap"
    bad.write_bytes(bytes(data))
    damaged = read_index(bad)
    assert not damaged.from_summary  # scanned
    run, whole = load_run(bad, workers=1), load_run(log, workers=1)
    for topic in (TOPIC_TICK, TOPIC_TRUTH):
        a, b = run.topic(topic), whole.topic(topic)
        assert len(a) == len(b) == N
        assert all(same_bits(a[f], b[f]).all() for f in b.fields)
