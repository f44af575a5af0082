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

from autopilot.log import chunks as chunks_mod
from autopilot.log import load_run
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
