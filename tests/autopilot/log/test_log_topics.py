"""The log vocabulary: JSON schemas and ROS 2 definitions that Foxglove reads, documented in docs/logs.md."""

from __future__ import annotations

import json
import re
from pathlib import Path
from types import SimpleNamespace

import jsonschema
import pytest
from mcap.reader import make_reader
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory as Ros2DecoderFactory

from autopilot.log import RunLogger, cdr, log_record, tick_record
from autopilot.vocabulary.topics import (
    CDR_MESSAGE_ENCODING,
    MESSAGE_ENCODING,
    ROS2_TYPES,
    TOPIC_LINK,
    TOPIC_LOG,
    TOPIC_MAVLINK_IN,
    TOPIC_TICK,
    TOPICS,
    Field,
    LogLevel,
    log_level_from_mav_severity,
    markdown_tables,
)

DOCS = Path(__file__).resolve().parents[3] / "docs" / "logs.md"


@pytest.mark.parametrize("name", list(TOPICS))
def test_every_schema_is_a_valid_object_schema_titled_with_its_name(name: str) -> None:
    t = TOPICS[name]
    jsonschema.Draft202012Validator.check_schema(t.schema)
    assert t.schema["type"] == "object"  # Foxglove requires an object schema
    assert t.schema["title"] == t.schema_name
    if t.message_encoding == MESSAGE_ENCODING:
        assert json.loads(t.schema_bytes) == t.schema
    assert set(t.schema["properties"]) == set(t.field_names)


@pytest.mark.parametrize("name", [n for n, t in TOPICS.items() if t.message_encoding == CDR_MESSAGE_ENCODING])
def test_a_cdr_topics_definition_is_a_ros2_message_of_its_fields(name: str) -> None:
    t = TOPICS[name]
    assert re.fullmatch(r"rov_l1/msg/[A-Z][A-Za-z0-9]*", t.schema_name)  # ROS 2's package/msg/Type
    layout = cdr.layout(t.schema_bytes.decode())
    assert layout is not None and layout.names == t.field_names
    assert layout.types == tuple(ROS2_TYPES[f.type] for f in t.fields)
    # The MCAP project's own ROS 2 decoder (what Foxglove does) reads a record of that definition.
    schema = Schema(id=1, name=t.schema_name, encoding=t.schema_encoding, data=t.schema_bytes)
    decode = Ros2DecoderFactory().decoder_for(t.message_encoding, schema)
    assert decode is not None
    values = {f.name: (k if f.type == "integer" else k % 2 == 1 if f.type == "boolean" else k / 7)
              for k, f in enumerate(t.fields)}
    msg = decode(layout.pack(values))
    assert {n: getattr(msg, n) for n in t.field_names} == values


def test_the_log_topic_uses_foxgloves_log_schema() -> None:
    t = TOPICS[TOPIC_LOG]
    assert t.schema_name == "foxglove.Log"  # the name Foxglove recognises
    props = t.schema["properties"]
    assert set(props) == {"timestamp", "level", "message", "name", "file", "line"}
    assert set(props["timestamp"]["properties"]) == {"sec", "nsec"}
    assert [c["const"] for c in props["level"]["oneOf"]] == [0, 1, 2, 3, 4, 5]
    assert [c["title"] for c in props["level"]["oneOf"]] == ["UNKNOWN", "DEBUG", "INFO", "WARNING", "ERROR",
                                                             "FATAL"]
    rec = log_record("Depth failsafe", LogLevel.WARNING, time_ns=1_797_000_000_123_456_789)
    jsonschema.validate(rec, t.schema)
    assert rec["timestamp"] == {"sec": 1_797_000_000, "nsec": 123_456_789}
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(dict(rec, level=7), t.schema)


def test_binary_data_is_base64_as_foxglove_expects() -> None:
    raw = TOPICS[TOPIC_MAVLINK_IN].schema["properties"]["raw"]
    assert raw["type"] == "string" and raw["contentEncoding"] == "base64"


def test_channels_in_a_file_carry_encodings_foxglove_reads(tmp_path: Path) -> None:
    with RunLogger(tmp_path) as logger:
        logger.event("hello")
        logger.log(TOPIC_TICK, {f: 0 for f in TOPICS[TOPIC_TICK].field_names})
        logger.log(TOPIC_LINK, {"link": "udp"})
    with open(logger.path, "rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary is not None
    found = {}
    for channel in summary.channels.values():
        schema = summary.schemas[channel.schema_id]
        found[channel.topic] = (channel.message_encoding, schema.encoding, schema.name)
    assert found == {TOPIC_LOG: ("json", "jsonschema", "foxglove.Log"),
                     TOPIC_TICK: ("cdr", "ros2msg", "rov_l1/msg/ControllerTick"),
                     TOPIC_LINK: ("json", "jsonschema", "rov_l1.LinkStats")}


def test_mav_severity_maps_to_foxglove_levels() -> None:
    assert [log_level_from_mav_severity(s) for s in range(8)] == [
        LogLevel.FATAL, LogLevel.FATAL, LogLevel.FATAL, LogLevel.ERROR, LogLevel.WARNING, LogLevel.INFO,
        LogLevel.INFO, LogLevel.DEBUG]


def test_tick_record_fills_exactly_the_declared_tick_fields() -> None:
    inputs = SimpleNamespace(depth=0.5, ref=0.6, ref_rate=0.02, roll=0.0, pitch=0.0, active=True)
    outputs = SimpleNamespace(**{n: 0.0 for n in TOPICS[TOPIC_TICK].group("internals")},
                              **{n: 0.0 for n in TOPICS[TOPIC_TICK].group("outputs")},
                              **{n: 0.0 for n in TOPICS[TOPIC_TICK].group("state")})
    rec = tick_record(3, 0.03, 0.01, inputs, outputs, mode=3, armed=True, params_version=1)
    assert tuple(rec) == TOPICS[TOPIC_TICK].field_names
    jsonschema.validate(rec, TOPICS[TOPIC_TICK].schema)
    assert rec["depth_meas"] == 0.5


def test_a_field_type_outside_json_is_refused() -> None:
    with pytest.raises(ValueError, match="float"):
        Field("x", "float")


def test_docs_list_every_topic_and_field_as_declared() -> None:
    text = DOCS.read_text(encoding="utf-8")
    assert markdown_tables() in text, "docs/logs.md is stale: run python -m autopilot.vocabulary.topics"
