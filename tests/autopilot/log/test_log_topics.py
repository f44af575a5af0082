"""The log vocabulary: valid JSON schemas that follow Foxglove's conventions, documented in docs/logs.md."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import jsonschema
import pytest
from mcap.reader import make_reader

from autopilot.log import RunLogger, log_record, tick_record
from autopilot.vocabulary.topics import (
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
    assert json.loads(t.schema_bytes) == t.schema
    assert set(t.schema["properties"]) == set(t.field_names)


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


def test_channels_in_a_file_carry_foxgloves_json_encodings(tmp_path: Path) -> None:
    with RunLogger(tmp_path) as logger:
        logger.event("hello")
        logger.log(TOPIC_TICK, {})
    with open(logger.path, "rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary is not None
    for channel in summary.channels.values():
        schema = summary.schemas[channel.schema_id]
        assert channel.message_encoding == "json"
        assert schema.encoding == "jsonschema"
        assert schema.name == TOPICS[channel.topic].schema_name
    assert {s.name for s in summary.schemas.values()} == {"foxglove.Log", "rov_l1.ControllerTick"}


def test_mav_severity_maps_to_foxglove_levels() -> None:
    assert [log_level_from_mav_severity(s) for s in range(8)] == [
        LogLevel.FATAL, LogLevel.FATAL, LogLevel.FATAL, LogLevel.ERROR, LogLevel.WARNING, LogLevel.INFO,
        LogLevel.INFO, LogLevel.DEBUG]


def test_tick_record_fills_exactly_the_declared_tick_fields() -> None:
    inputs = SimpleNamespace(depth=0.5, ref=0.6, ref_rate=0.02, roll=0.0, pitch=0.0, active=True)
    outputs = SimpleNamespace(**{n: 0.0 for n in TOPICS[TOPIC_TICK].group("internals")},
                              **{n: 0.0 for n in TOPICS[TOPIC_TICK].group("outputs")})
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
