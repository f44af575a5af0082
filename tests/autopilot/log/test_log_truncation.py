"""A log cut at any byte still yields every message of every chunk completed before the cut."""

from __future__ import annotations

import random
from pathlib import Path

import pytest
from mcap.reader import make_reader

from autopilot.log import RunLogger, load_run
from autopilot.vocabulary.topics import TOPIC_TRUTH

N_MESSAGES = 1500


T0 = 1_797_000_000_000_000_000


@pytest.fixture(scope="module")
def complete_log(tmp_path_factory: pytest.TempPathFactory) -> tuple[bytes, list[tuple[int, int]]]:
    """A log of many small chunks, and (end offset, messages up to it) of each chunk in file order."""
    d = tmp_path_factory.mktemp("cut")
    with RunLogger(d, threaded=False, chunk_size=4096, scenario="cut-test") as logger:
        for i in range(N_MESSAGES):
            logger.log(TOPIC_TRUTH, {"t_sim": i * 0.01, "z": i * 1e-3, "w": 0.1, "thrust1": 1.0, "thrust2": 1.0,
                                     "disturbance_force": 0.0, "buoyancy": -0.3, "current": 0.0},
                       log_time_ns=T0 + i)
    data = logger.path.read_bytes()
    with open(logger.path, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        times = [m.log_time for _s, _c, m in reader.iter_messages(log_time_order=False)]
    assert summary is not None and times == [T0 + i for i in range(N_MESSAGES)]
    chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    assert len(chunks) > 20  # the test is only meaningful with many chunks
    ends, count = [], 0
    for c in chunks:
        count += sum(1 for t in times if c.message_start_time <= t <= c.message_end_time)
        ends.append((c.chunk_start_offset + c.chunk_length, count))
    assert count == N_MESSAGES
    return data, ends


def _expected(ends: list[tuple[int, int]], cut: int) -> int:
    done = [n for end, n in ends if end <= cut]
    return done[-1] if done else 0


def _check_cut(tmp_path: Path, data: bytes, ends: list[tuple[int, int]], cut: int) -> None:
    path = tmp_path / f"cut-{cut}.mcap"
    path.write_bytes(data[:cut])
    run = load_run(path)
    got = run.topic(TOPIC_TRUTH).t_sim.tolist()
    want = _expected(ends, cut)
    assert got == [i * 0.01 for i in range(want)], f"cut at {cut} of {len(data)} bytes"
    if cut >= ends[-1][0] + 1:  # past the data: everything, footer or not
        assert len(got) == N_MESSAGES
    if cut < len(data) - 8:
        assert run.truncated and "recovered" in run.note
    if want:
        assert run.metadata["scenario"] == "cut-test"  # metadata sits before the first chunk
    path.unlink()


def test_random_cuts_recover_every_complete_chunk(tmp_path: Path, complete_log) -> None:
    data, ends = complete_log
    rng = random.Random(20261214)
    cuts = sorted({rng.randrange(1, len(data)) for _ in range(150)})
    for cut in cuts:
        _check_cut(tmp_path, data, ends, cut)


def test_cuts_at_and_around_chunk_boundaries(tmp_path: Path, complete_log) -> None:
    data, ends = complete_log
    for end, _n in ends[:: max(1, len(ends) // 8)]:
        for cut in (end - 1, end, end + 1):
            _check_cut(tmp_path, data, ends, cut)


def test_a_tiny_prefix_is_an_empty_truncated_run(tmp_path: Path, complete_log) -> None:
    data, _ends = complete_log
    for cut in (1, 7, 8, 20):
        path = tmp_path / f"tiny-{cut}.mcap"
        path.write_bytes(data[:cut])
        run = load_run(path)
        assert run.truncated and run.message_count == 0


def test_the_complete_file_reads_through_its_index(tmp_path: Path, complete_log) -> None:
    data, _ends = complete_log
    path = tmp_path / "whole.mcap"
    path.write_bytes(data)
    run = load_run(path)
    assert not run.truncated and "index" in run.note
    assert len(run.topic(TOPIC_TRUTH)) == N_MESSAGES
