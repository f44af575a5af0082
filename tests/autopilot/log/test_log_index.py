"""Reading through the index: only the chunks asked for, in parallel, the same values as the mcap reader.

Short logs with small chunks exercise the chunk logic (many chunks, topics spread over some of them).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from autopilot.log import RunLogger, encoding, load_run
from autopilot.log import chunks as chunks_mod
from autopilot.log.index import read_index
from autopilot.log.reader import iter_batches
from autopilot.vocabulary.topics import TOPIC_LOG, TOPIC_PARAMS, TOPIC_TICK, TOPIC_TRUTH
from tests.mcap_reference import JSON_TOPICS, decoded_messages

T0 = 1_797_000_000_000_000_000
N = 2000


def _tick(k: int) -> dict[str, object]:
    return {"tick": k, "t_sim": k * 0.01, "dt": 0.01, "depth_meas": math.nan if k % 97 == 5 else 0.1 + k * 1e-4,
            "ref": 0.5, "ref_rate": 0.0, "roll": 0.0, "pitch": 0.0, "active": k % 300 != 0, "mode": 3 + k // 1000,
            "armed": True, "params_version": 1 + k // 1500, "z_obs": k / 7, "w_obs": -k / 3, "z_hat": 1 / (k + 1),
            "w_hat": 0.0, "theta_hat": math.pi * k, "sigma_hat": -0.0, "u_a": 1e-300 * k, "u_m": 1e300,
            "u_pid": 0.1 * k, "force_cmd": 0.3, "force": 0.3, "volts1": 1.0, "volts2": 1.0, "saturated": -1}


@pytest.fixture(scope="module")
def log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Ticks and truth every 10 ms, /params at the start and at tick 1500, events now and then; 4 kB chunks."""
    path = tmp_path_factory.mktemp("index") / "run.mcap"
    with RunLogger(path=path, threaded=False, chunk_size=4096, scenario="index-test") as logger:
        logger.log(TOPIC_PARAMS, {"version": 1, "values": {"PID_KP": 8.0}, "changed": ["PID_KP"],
                                  "source": "defaults"}, T0)
        for k in range(N):
            t = T0 + k * 10_000_000
            logger.log(TOPIC_TICK, _tick(k), t)
            logger.log(TOPIC_TRUTH, {"t_sim": k * 0.01, "z": k * 1e-3, "w": 0.1, "thrust1": 1.0, "thrust2": 1.0,
                                     "disturbance_force": 0.0, "buoyancy": -0.3, "current": 0.0}, t + 1)
            if k == 1500:
                logger.log(TOPIC_PARAMS, {"version": 2, "values": {"PID_KP": 9.0}, "changed": ["PID_KP"],
                                          "source": "cli"}, t + 2)
            if k % 400 == 0:
                logger.event(f"event {k}", log_time_ns=t + 3)
    return path


def _mcap_reference(path: Path) -> dict[str, list[tuple[int, dict]]]:
    """Every message as the mcap package's own reader decodes it: topic → (log time, payload)."""
    out: dict[str, list[tuple[int, dict]]] = {}
    for topic, log_time, payload in decoded_messages(path):
        out.setdefault(topic, []).append((log_time, payload))
    return out


def _same(a: object, b: object) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return (math.isnan(a) and math.isnan(b)) or (a == b and math.copysign(1, a) == math.copysign(1, b))
    return a == b


def test_every_value_equals_the_mcap_readers(log: Path) -> None:
    ref = _mcap_reference(log)
    assert len(read_index(log).chunks) > 40
    run = load_run(log)
    assert set(run.topics) == set(ref)
    for topic, msgs in ref.items():
        data = run.topic(topic)
        assert data.log_time_ns.tolist() == [t for t, _ in msgs], topic
        for field in data.fields if topic in (TOPIC_TICK, TOPIC_TRUTH) else ():
            want = [np.nan if p[field] is None else p[field] for _t, p in msgs]
            got = data[field].tolist()
            assert all(_same(float(g), float(w)) for g, w in zip(got, want, strict=True)), (topic, field)
        assert data.records == [p for _t, p in msgs], topic
    ticks = run.topic(TOPIC_TICK)
    assert ticks.tick.dtype == np.int64 and ticks.active.dtype == bool and ticks.mode.dtype == np.int64
    assert ticks.depth_meas.dtype == np.float64 and np.isnan(ticks.depth_meas).sum() == len(range(5, N, 97))
    assert np.signbit(ticks.sigma_hat).all()  # -0.0 stays -0.0
    assert [r.version for r in run.params.records] == [1, 2]


def test_topics_not_asked_for_are_never_decompressed(log: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    index = read_index(log)
    with_params = [c for c in index.chunks if any(index.channels[cid].topic == TOPIC_PARAMS
                                                  for cid in (c.counts or {}))]
    assert 1 < len(with_params) < len(index.chunks) / 10
    read: list[int] = []
    real = chunks_mod.read_chunk

    def counting(fd: int, info: chunks_mod.ChunkInfo) -> bytes:
        read.append(info.offset)
        return real(fd, info)

    monkeypatch.setattr(chunks_mod, "read_chunk", counting)
    run = load_run(log, topics=[TOPIC_PARAMS], workers=1)
    assert sorted(read) == sorted(c.offset for c in with_params)
    assert set(run.topics) == {TOPIC_PARAMS} and [r.version for r in run.params.records] == [1, 2]
    assert len(run.topic(TOPIC_TICK)) == 0  # declared, not asked for: empty


def test_a_time_span_reads_only_its_chunks_and_messages(log: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    start, end = T0 + 500 * 10_000_000, T0 + 700 * 10_000_000
    read: list[int] = []
    real = chunks_mod.read_chunk
    monkeypatch.setattr(chunks_mod, "read_chunk", lambda fd, info: (read.append(1), real(fd, info))[1])
    run = load_run(log, topics=[TOPIC_TICK], start=start, end=end, workers=1)
    ticks = run.topic(TOPIC_TICK)
    assert ticks.tick.tolist() == list(range(500, 700))
    assert len(read) < len(read_index(log).chunks) / 5


@pytest.mark.parametrize("executor", ["processes", "threads"])
def test_parallel_decoding_gives_the_same_run(log: Path, executor: str) -> None:
    one = load_run(log, workers=1)
    two = load_run(log, workers=2, executor=executor)
    for topic in (TOPIC_TICK, TOPIC_TRUTH):
        for field in one.topic(topic).fields:
            np.testing.assert_array_equal(one.topic(topic)[field], two.topic(topic)[field], err_msg=field)
        assert one.topic(topic).log_time_ns.tolist() == two.topic(topic).log_time_ns.tolist()
    assert [e.message for e in one.events] == [e.message for e in two.events]


def test_iter_batches_covers_the_run_in_order(log: Path) -> None:
    fractions: list[float] = []
    pieces = list(iter_batches(log, [TOPIC_TICK], workers=2, progress=fractions.append))
    assert len(pieces) > 1
    ticks = np.concatenate([p[TOPIC_TICK].tick for p in pieces if TOPIC_TICK in p])
    assert ticks.tolist() == list(range(N))
    assert fractions[0] == 0.0 and fractions[-1] == 1.0 and fractions == sorted(fractions)


def test_a_truncated_file_gives_the_same_values_up_to_the_cut(log: Path, tmp_path: Path) -> None:
    whole = load_run(log)
    data = log.read_bytes()
    index = read_index(log)
    chunk = index.chunks[len(index.chunks) // 2]
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[:chunk.offset + chunk.length + 5])  # inside that chunk's message indexes
    part = load_run(cut)
    assert part.truncated and "recovered" in part.note
    n = len(part.topic(TOPIC_TICK))
    assert 0 < n < N
    expected = sum(c.counts.get(cid, 0) for c in index.chunks[:len(index.chunks) // 2 + 1]
                   for cid, ch in index.channels.items() if ch.topic == TOPIC_TICK and c.counts)
    assert n == expected  # the chunk before the cut is whole, its message indexes are not needed
    for field in whole.topic(TOPIC_TICK).fields:
        np.testing.assert_array_equal(part.topic(TOPIC_TICK)[field], whole.topic(TOPIC_TICK)[field][:n])
    assert part.metadata["scenario"] == "index-test"


def test_a_damaged_chunk_is_skipped_and_named(log: Path, tmp_path: Path) -> None:
    data = bytearray(log.read_bytes())
    chunk = read_index(log).chunks[10]
    data[chunk.data_offset + 20] ^= 0xFF  # inside its compressed records
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    run = load_run(bad)
    assert "damaged chunk" in run.note and f"byte {chunk.offset}" in run.note
    assert 0 < N - len(run.topic(TOPIC_TICK)) < N / 10
    assert run.topic(TOPIC_TICK).tick.tolist() == sorted(run.topic(TOPIC_TICK).tick.tolist())


def test_a_record_off_the_schema_keeps_its_values(tmp_path: Path) -> None:
    """A tick with a string where a number belongs leaves the fast path for its chunk: nothing is lost."""
    path = tmp_path / "odd.mcap"
    # (a JSON tick, as logs before the CDR topics had it: a CDR log cannot hold a string there at all)
    with RunLogger(path=path, threaded=False, chunk_size=2048, topics=JSON_TOPICS) as logger:
        for k in range(300):
            rec = _tick(k)
            if k == 150:
                rec["ref"] = "deep"
            logger.log(TOPIC_TICK, rec, T0 + k)
    ticks = load_run(path).topic(TOPIC_TICK)
    assert ticks.ref[150] == "deep" and ticks.ref[149] == 0.5 and ticks.tick.tolist() == list(range(300))
    assert ticks.records[150]["ref"] == "deep"


def test_the_events_of_a_run_read_alone(log: Path) -> None:
    run = load_run(log, topics=[TOPIC_LOG])
    assert [e.message for e in run.events] == [f"event {k}" for k in range(0, N, 400)]


def _foreign_log(path: Path, payloads: list[tuple[str, bytes]]) -> None:
    """A log written by the mcap package's own writer, with our schemas and the payloads given (raw)."""
    from mcap.writer import CompressionType, IndexType, Writer

    from autopilot.vocabulary.topics import TOPICS

    with open(path, "wb") as fh:
        w = Writer(fh, chunk_size=1 << 20, compression=CompressionType.ZSTD, index_types=IndexType.ALL)
        w.start()
        cids = {}
        for topic in (TOPIC_TICK, TOPIC_TRUTH):
            t = TOPICS[topic]
            sid = w.register_schema(t.schema_name, "jsonschema", encoding.encode(t.schema))
            cids[topic] = w.register_channel(topic, "json", sid)
        for k, (topic, data) in enumerate(payloads):
            w.add_message(cids[topic], T0 + k, data, T0 + k, k)
        w.finish()


def _truth(k: int) -> dict[str, object]:
    return {"t_sim": k * 0.01, "z": k * 1e-3, "w": None if k == 7 else 0.1, "thrust1": 1.0, "thrust2": True,
            "disturbance_force": 0, "buoyancy": -0.3, "current": 1e-320}


def test_odd_messages_in_a_chunk_leave_only_their_channel_off_the_fast_path(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """One chunk, ticks and truth interleaved: a tick lacking a field, a payload that is not JSON and one
    holding two objects. The truth messages keep the bulk path; every tick still reads as the mcap
    reader decodes it, the bad payloads are counted and skipped, and the tick without `ref` reads NaN."""
    payloads: list[tuple[str, bytes]] = []
    for k in range(60):
        rec = _tick(k)
        if k == 20:
            del rec["ref"]
        data = encoding.encode(rec)
        if k == 30:
            data = b'{"tick": 30, "t_sim": '  # cut
        if k == 40:
            data = data + b"," + data  # two values in one message
        payloads.append((TOPIC_TICK, data))
        payloads.append((TOPIC_TRUTH, encoding.encode(_truth(k))))
    path = tmp_path / "foreign.mcap"
    _foreign_log(path, payloads)
    assert len(read_index(path).chunks) == 1
    slow_path: list[int] = []
    parse = chunks_mod._parse
    monkeypatch.setattr(chunks_mod, "_parse",
                        lambda payloads, *a: slow_path.append(len(payloads)) or parse(payloads, *a))
    run = load_run(path, workers=1)
    assert slow_path == [60]  # the ticks only
    assert run.undecodable == 2
    ticks = run.topic(TOPIC_TICK)
    assert ticks.tick.tolist() == [k for k in range(60) if k not in (30, 40)]
    assert math.isnan(ticks.ref[20]) and "ref" not in ticks.records[20] and ticks.ref[21] == 0.5
    for i, k in enumerate(ticks.tick.tolist()):
        want = _tick(k)
        for f in ticks.fields:
            if k == 20 and f == "ref":
                continue
            assert _same(float(ticks[f][i]), float(want[f]) if want[f] is not None else math.nan), (k, f)
    truth = run.topic(TOPIC_TRUTH)
    assert len(truth) == 60 and truth.w[6] == 0.1 and math.isnan(truth.w[7])
    assert truth.thrust2.tolist() == [1.0] * 60 and truth.current[3] == 1e-320
    assert truth.disturbance_force.dtype == np.float64 and truth.t_sim.tolist() == [k * 0.01 for k in range(60)]


def test_bulk_and_per_message_parsing_agree_bit_for_bit(log: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The whole-chunk parse (msgspec) gives the very doubles of the per-channel orjson parse."""
    bulk = load_run(log, workers=1)
    sliced = load_run(log, topics=[TOPIC_TICK], workers=1)  # truth between the ticks: payloads joined
    monkeypatch.setattr(chunks_mod, "_as_array", lambda *a: None)  # every chunk by the fallback
    slow = load_run(log, workers=1)
    for name in (TOPIC_TICK, TOPIC_TRUTH):
        for f in bulk.topic(name).fields:
            a, b = bulk.topic(name)[f], slow.topic(name)[f]
            assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), (name, f)
            if name == TOPIC_TICK:
                assert sliced.topic(name)[f].tobytes() == a.tobytes()
