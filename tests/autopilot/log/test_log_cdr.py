"""The CDR records of the 100 Hz topics: the bytes ROS 2 / Foxglove expect, read back bit for bit, any
layout, any byte order; a hostile record is refused or counted, never misread."""

from __future__ import annotations

import math
import struct
import types
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap_ros2._dynamic import generate_dynamic, serialize_dynamic

from autopilot.log import cdr, load_run
from autopilot.vocabulary.topics import TOPIC_LOG, TOPIC_TICK, TOPIC_TRUTH, TOPICS

_RANGES = {"int8": 8, "int16": 16, "int32": 32, "int64": 64}
_URANGES = {"uint8": 8, "uint16": 16, "uint32": 32, "uint64": 64}
TYPES = ["float64", "float32", "bool", *_RANGES, *_URANGES]


def _value(typ: str) -> st.SearchStrategy[object]:
    if typ == "float64":
        return st.floats(allow_nan=False)  # NaN is checked by bits below (NaN != NaN)
    if typ == "float32":
        return st.floats(width=32, allow_nan=False)
    if typ == "bool":
        return st.booleans()
    if typ in _RANGES:
        n = _RANGES[typ]
        return st.integers(-(1 << (n - 1)), (1 << (n - 1)) - 1)
    return st.integers(0, (1 << _URANGES[typ]) - 1)


def block(layout: cdr.CdrLayout, raw: bytes) -> np.ndarray:
    """The records in ``raw`` as float64, messages × fields (as the reader's columns hold them)."""
    rows = layout.records(np.frombuffer(raw, np.uint8))
    return np.column_stack([rows[n].astype(np.float64) for n in layout.names])


@st.composite
def messages(draw: st.DrawFn) -> tuple[str, dict[str, object]]:
    types_ = draw(st.lists(st.sampled_from(TYPES), min_size=1, max_size=12))
    names = [f"f{i}" for i in range(len(types_))]
    text = "# drawn\n" + "".join(f"{t} {n}  # a field\n" for t, n in zip(types_, names, strict=True))
    return text, {n: draw(_value(t)) for n, t in zip(names, types_, strict=True)}


#: Derandomised (the same examples in CI every run), as the project's other property tests.
PROPERTY = settings(deadline=None, derandomize=True, database=None)


@settings(PROPERTY, max_examples=150)
@given(messages())
def test_records_are_byte_for_byte_those_of_the_mcap_projects_ros2_encoder(msg) -> None:
    text, values = msg
    layout = cdr.layout(text)
    assert layout is not None
    theirs = serialize_dynamic("t/msg/T", text)["t/msg/T"](types.SimpleNamespace(**values))
    assert layout.pack(values) == theirs
    decoded = generate_dynamic("t/msg/T", text)["t/msg/T"](theirs)
    assert layout.unpack(theirs) == {n: getattr(decoded, n) for n in layout.names}
    got = block(layout, theirs * 3)
    assert got.shape == (3, len(layout.names))
    for j, n in enumerate(layout.names):
        assert all(v == float(values[n]) for v in got[:, j]), n


def test_doubles_come_back_bit_for_bit_nan_and_signed_zero_included() -> None:
    layout = cdr.layout(TOPICS[TOPIC_TRUTH].ros2_definition)
    assert layout is not None
    specials = [math.nan, -0.0, math.inf, -math.inf, 5e-324, 1.7976931348623157e308, 0.1 + 0.2]
    raw = b"".join(layout.pack(dict.fromkeys(layout.names, v)) for v in specials)
    got = block(layout, raw)
    assert got[:, 1].view(np.uint64).tolist() == np.array(specials).view(np.uint64).tolist()


def test_big_endian_records_of_another_writer_are_read_in_their_order() -> None:
    layout = cdr.layout("float64 a\nint32 b\nbool c\n")
    assert layout is not None
    little = layout.pack({"a": 1.25, "b": -7, "c": True})
    big = b"\x00\x00\x00\x00" + struct.pack(">dib", 2.5, 9, 0) + b"\x00" * (layout.size - 17)
    got = block(layout, little + big)
    assert got.tolist() == [[1.25, -7.0, 1.0], [2.5, 9.0, 0.0]]


def test_what_cannot_be_written_is_refused_with_the_field_named() -> None:
    layout = cdr.layout(TOPICS[TOPIC_TICK].ros2_definition)
    assert layout is not None
    full = dict.fromkeys(layout.names, 0)
    for payload, words in [({**full, "ref": "deep"}, "field ref (float64)"),
                           ({**full, "tick": 1.5}, "field tick (int64)"),
                           ({**full, "tick": 1 << 64}, "field tick (int64)"),
                           ({k: v for k, v in full.items() if k != "mode"}, "field mode (int64) missing"),
                           ([1, 2, 3], "mapping")]:
        with pytest.raises(cdr.CdrError, match=words.replace("(", r"\(").replace(")", r"\)")):
            layout.pack(payload)  # type: ignore[arg-type]
    # what JSON logs accepted and CDR can say: an integral float for an integer, None for "no value"
    ok = layout.unpack(layout.pack({**full, "tick": 4.0, "depth_meas": None}))
    assert ok["tick"] == 4 and math.isnan(ok["depth_meas"])


@pytest.mark.parametrize("text", ["string name\n", "float64[] values\n", "geometry_msgs/Point p\n",
                                  "float64[3] v\n", "", "# only a comment\n", "float64\n"])
def test_definitions_that_are_not_a_flat_row_of_primitives_have_no_layout(text: str) -> None:
    assert cdr.layout(text) is None


def test_constants_and_defaults_are_not_fields() -> None:
    layout = cdr.layout("int32 MODE_AUTO=3\nfloat64 depth 1.5\nint32 mode\n")
    assert layout is not None and layout.names == ("depth", "mode")


def test_hostile_records_in_a_log_are_counted_and_the_others_read(tmp_path: Path) -> None:
    """A foreign writer's CDR channel with short records and unknown headers among good ones."""
    from mcap.writer import CompressionType, Writer

    t = TOPICS[TOPIC_TRUTH]
    layout = cdr.layout(t.ros2_definition)
    assert layout is not None
    path = tmp_path / "foreign.mcap"
    good = [layout.pack(dict.fromkeys(layout.names, float(k))) for k in range(40)]
    bad = {5: good[5][:-1], 9: b"", 13: b"\x00\x07" + good[13][2:], 21: b"\x01\x01" + good[21][2:]}
    with open(path, "wb") as fh:
        w = Writer(fh, compression=CompressionType.ZSTD)
        w.start()
        sid = w.register_schema(t.schema_name, "ros2msg", t.schema_bytes)
        cid = w.register_channel(TOPIC_TRUTH, "cdr", sid)
        lid = w.register_channel(TOPIC_LOG, "json", w.register_schema("foxglove.Log", "jsonschema", b"{}"))
        for k in range(40):
            w.add_message(cid, log_time=1000 + k, data=bad.get(k, good[k]), publish_time=1000 + k)
            if k % 3 == 0:  # other messages between: the records are not at a constant stride
                w.add_message(lid, log_time=1000 + k, data=b'{"message": "x"}', publish_time=1000 + k)
        w.finish()
    run = load_run(path)
    truth = run.topic(TOPIC_TRUTH)
    kept = [k for k in range(40) if k not in bad]
    assert truth.z.tolist() == [float(k) for k in kept]
    assert truth.log_time_ns.tolist() == [1000 + k for k in kept]
    assert run.undecodable == len(bad)


@settings(PROPERTY, max_examples=200)
@given(st.text(alphabet=st.sampled_from(list("float64 int32 bool uint8 name=#[]/\n_x1MSG:=====")), max_size=200)
       | st.text(max_size=200))
def test_any_definition_text_gives_a_layout_or_none_never_an_error(text: str) -> None:
    """A foreign file's schema is hostile input too: whatever its text, the reader gets a layout
    (then one whose fields are all primitives) or None (the channel is not read as columns)."""
    layout = cdr.layout(text)
    if layout is not None:
        assert layout.names and all(n.isidentifier() for n in layout.names)
        assert layout.dtype.itemsize == layout.size >= 4


@settings(PROPERTY, max_examples=30)
@given(st.lists(st.one_of(st.integers(0, 1000), st.binary(max_size=90)), min_size=1, max_size=30))
def test_a_cdr_channel_of_hostile_records_never_stops_the_reader(tmp_path_factory: pytest.TempPathFactory,
                                                                  messages: list[int | bytes]) -> None:
    """Good records (an integer k: z = k) among arbitrary bytes of any length: the file reads, every
    message is either a row or counted undecodable, and every good record is among the rows."""
    from mcap.writer import CompressionType, Writer

    t = TOPICS[TOPIC_TRUTH]
    layout = cdr.layout(t.ros2_definition)
    assert layout is not None
    path = tmp_path_factory.mktemp("hostile") / "foreign.mcap"
    with open(path, "wb") as fh:
        w = Writer(fh, compression=CompressionType.ZSTD)
        w.start()
        cid = w.register_channel(TOPIC_TRUTH, "cdr", w.register_schema(t.schema_name, "ros2msg", t.schema_bytes))
        for i, m in enumerate(messages):
            data = layout.pack(dict.fromkeys(layout.names, float(m))) if isinstance(m, int) else m
            w.add_message(cid, log_time=1000 + i, data=data, publish_time=1000 + i)
        w.finish()
    run = load_run(path)
    z = run.topic(TOPIC_TRUTH).z.tolist()
    assert len(z) + run.undecodable == len(messages)
    good = iter(z)
    assert all(any(v == float(m) for v in good) for m in messages if isinstance(m, int)), "a good record lost"
