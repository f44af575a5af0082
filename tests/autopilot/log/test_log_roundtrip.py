"""A run written with RunLogger reads back with every topic, count, schema, value and metadata."""

from __future__ import annotations

import base64
import math
import re
import subprocess
import time
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

import autopilot
from autopilot.log import NotMcapError, RunLogger, load_run
from autopilot.vocabulary import mission
from autopilot.vocabulary.params import defaults
from autopilot.vocabulary.topics import (
    CDR_MESSAGE_ENCODING,
    CDR_SCHEMA_ENCODING,
    MESSAGE_ENCODING,
    ROS2_TYPES,
    SCHEMA_ENCODING,
    TOPIC_ARDUSUB,
    TOPIC_LINK,
    TOPIC_LOG,
    TOPIC_MAVLINK_IN,
    TOPIC_MAVLINK_OUT,
    TOPIC_TICK,
    TOPIC_TRUTH,
    TOPICS,
    LogLevel,
)
from tests.mcap_reference import JSON_TOPICS, decoded_messages


def _is_commit_of_this_checkout(commit: str) -> bool:
    """True when ``commit`` is a commit of the checkout the package runs from ("" outside git)."""
    here = str(Path(autopilot.__file__).parent)
    try:
        subprocess.run(["git", "-C", here, "rev-parse", "HEAD"], capture_output=True, timeout=5, check=True)
    except (OSError, subprocess.SubprocessError):
        return commit == ""  # not a checkout: nothing to record
    if not re.fullmatch(r"[0-9a-f]{40}", commit):
        return False
    kind = subprocess.run(["git", "-C", here, "cat-file", "-t", commit], capture_output=True, text=True,
                          timeout=5)
    return kind.stdout.strip() == "commit"


@pytest.mark.parametrize(("threaded", "compression", "vocabulary"),
                         [(True, "zstd", "cdr"), (False, "zstd", "cdr"), (True, "lz4", "cdr"), (False, "none", "cdr"),
                          (True, "zstd", "json"), (False, "none", "json")])
def test_full_run_reads_back_exactly(run_writer, threaded: bool, compression: str, vocabulary: str) -> None:
    """Also for logs of every topic JSON (as written before the 100 Hz topics became CDR)."""
    topics = JSON_TOPICS if vocabulary == "json" else TOPICS
    exp = run_writer(threaded=threaded, compression=compression, validate=True, topics=topics)
    total = sum(len(v) for v in exp.payloads.values())
    assert (exp.stats.written, exp.stats.dropped, exp.stats.errors, exp.stats.invalid) == (total, 0, 0, 0)

    run = load_run(exp.path)
    assert not run.truncated
    assert set(run.topics) == set(exp.payloads) == set(TOPICS)
    for name, payloads in exp.payloads.items():
        data = run.topic(name)
        assert len(data) == len(payloads), name
        assert data.log_time_ns.tolist() == exp.log_times[name], name
        name_, enc, sdata = run.schemas[name]
        t = topics[name]
        assert (name_, enc, sdata) == (t.schema_name, t.schema_encoding, t.schema_bytes)
        assert run.message_encodings[name] == t.message_encoding
    if vocabulary == "cdr":  # the 100 Hz topics are ROS 2 messages, the others Foxglove JSON
        assert {n for n, e in run.message_encodings.items() if e == CDR_MESSAGE_ENCODING} == {TOPIC_TICK, TOPIC_TRUTH}
        assert {run.schemas[n][1] for n in (TOPIC_TICK, TOPIC_TRUTH)} == {CDR_SCHEMA_ENCODING}
    assert {run.schemas[n][1] for n in run.topics if run.message_encodings[n] == MESSAGE_ENCODING} \
        == {SCHEMA_ENCODING}

    # Numeric signals come back bit for bit, NaN (sensor dropout) included.
    n_ticks = exp.n_ticks
    ticks = run.topic(TOPIC_TICK)
    assert len(ticks) == n_ticks
    for f in ("depth_meas", "ref", "z_obs", "theta_hat", "sigma_hat", "u_a", "force", "volts1"):
        logged = np.array([p[f] for p in exp.payloads[TOPIC_TICK]], dtype=float)
        np.testing.assert_array_equal(ticks[f], logged, err_msg=f)
    assert np.isnan(ticks.depth_meas).sum() == sum(1 for k in range(n_ticks) if k % 50 == 7)
    assert ticks["tick"].tolist() == list(range(n_ticks))
    assert ticks.armed.dtype == bool and ticks.mode.dtype == np.int64
    assert ticks.params_version.tolist() == [1] * 151 + [2] * (n_ticks - 151)
    np.testing.assert_array_equal(run.topic(TOPIC_TRUTH).z, [p["z"] for p in exp.payloads[TOPIC_TRUTH]])

    # Structured topics come back as logged.
    for name in (TOPIC_MAVLINK_IN, TOPIC_MAVLINK_OUT, TOPIC_LOG):
        assert run.topic(name).records == exp.payloads[name]

    md = run.metadata
    assert md["package_version"] == autopilot.__version__
    assert md["scenario"] == "paper-tracking"
    assert md["plant_params"] == exp.plant
    assert _is_commit_of_this_checkout(md["git_commit"])
    assert md["start_time_ns"] <= time.time_ns()
    assert run.end_metadata is not None and run.end_metadata["written"] == total

    assert run.params.initial == defaults()
    assert [c.changed for c in run.params.changes] == [{"PID_KP": 9.5}]
    assert run.params.version(2)["PID_KP"] == 9.5 and run.params.final["PID_KP"] == 9.5
    assert run.mission is not None
    assert run.mission.waypoints == mission.paper_trajectory()
    assert run.mission.items == mission.encode(mission.paper_trajectory())
    assert [(e.level, e.message) for e in run.events] == [(LogLevel.INFO, "PID_KP set to 9.5")]


def test_every_message_validates_against_the_schema_stored_in_the_file(run_writer) -> None:
    path = run_writer().path
    run = load_run(path)
    for name, data in run.topics.items():
        if run.message_encodings[name] == CDR_MESSAGE_ENCODING:
            continue  # below: decoded by the MCAP project's ROS 2 decoder from the file's own definition
        schema = run.topic(name).schema
        assert schema is not None
        cls = jsonschema.validators.validator_for(schema)
        cls.check_schema(schema)
        validator = cls(schema)
        for rec in data.records:
            validator.validate(rec)
    kinds = {"float64": float, "int64": int, "bool": bool}
    decoded = {TOPIC_TICK: 0, TOPIC_TRUTH: 0}
    vocabulary = {}  # the vocabulary's JSON schema of each topic, checked once (jsonschema.validate checks it per call)
    for topic in decoded:
        cls = jsonschema.validators.validator_for(TOPICS[topic].schema)
        cls.check_schema(TOPICS[topic].schema)
        vocabulary[topic] = cls(TOPICS[topic].schema)
    for topic, _t, payload in decoded_messages(path, decoded):
        declared = TOPICS[topic].fields
        assert list(payload) == [f.name for f in declared], topic
        for f in declared:
            v = payload[f.name]
            assert (v is None and f.type == "number") or type(v) is kinds[ROS2_TYPES[f.type]], (topic, f.name)
        # ... and the same payload validates against the vocabulary's JSON schema
        vocabulary[topic].validate(payload)
        decoded[topic] += 1
    assert decoded == {TOPIC_TICK: len(run.topic(TOPIC_TICK)), TOPIC_TRUTH: len(run.topic(TOPIC_TRUTH))}
    # A payload that breaks the schema is caught by the same validator (the check can fail).
    bad = dict(run.topic(TOPIC_TICK).records[0], mode="AUTO")
    with pytest.raises(jsonschema.ValidationError):
        vocabulary[TOPIC_TICK].validate(bad)


def test_raw_mavlink_frames_parse_back_to_the_logged_message(run_writer) -> None:
    run = load_run(run_writer().path)
    parser = mav.MAVLink(None)
    for rec in run.topic(TOPIC_MAVLINK_IN).records + run.topic(TOPIC_MAVLINK_OUT).records:
        msg = parser.decode(bytearray(base64.b64decode(rec["raw"])))
        assert msg.get_type() == rec["msg_type"]
        assert (msg.get_srcSystem(), msg.get_srcComponent()) == (rec["sysid"], rec["compid"])
        fields = msg.to_dict()
        fields.pop("mavpackettype")
        assert fields == rec["fields"]


def test_validate_counts_payloads_that_break_their_schema(tmp_path: Path) -> None:
    with RunLogger(tmp_path, validate=True, threaded=False) as logger:
        logger.log(TOPIC_LINK, {"link": "udp", "packets_in": "many"})
    assert logger.stats.invalid == 1 and "/link" in (logger.stats.first_error or "")
    assert logger.stats.written == 1  # still recorded: a JSON log keeps what happened


def test_a_value_a_cdr_topic_cannot_hold_is_an_error_that_names_the_field(tmp_path: Path) -> None:
    truth = {"t_sim": 0.0, "z": 1.0, "w": 0.0, "thrust1": 0.0, "thrust2": 0.0, "disturbance_force": 0.0,
             "buoyancy": -0.3, "current": 0.0}
    with RunLogger(tmp_path, threaded=False) as logger:
        logger.log(TOPIC_TRUTH, dict(truth, z="deep"))
        logger.log(TOPIC_TICK, {"t_sim": 0.0})  # the tick counter (int64) missing
        logger.log(TOPIC_TRUTH, {"t_sim": 1.0, "z": 2.0})  # floats absent: written as NaN ("no value")
        logger.log(TOPIC_TRUTH, dict(truth, t_sim=2.0))
    assert logger.stats.errors == 2 and logger.stats.written == 2
    assert "/sitl/truth" in (logger.stats.first_error or "") and "field z" in (logger.stats.first_error or "")
    got = load_run(logger.path).topic(TOPIC_TRUTH)
    assert got.t_sim.tolist() == [1.0, 2.0] and got.z.tolist() == [2.0, 1.0]
    assert np.isnan(got.w[0]) and got.w[1] == 0.0


def test_unencodable_payload_is_counted_and_the_run_goes_on(tmp_path: Path) -> None:
    with RunLogger(tmp_path) as logger:
        logger.event("before")
        logger.log(TOPIC_TRUTH, {"t_sim": object()})
        logger.event("after")
    assert logger.stats.errors == 1 and "/sitl/truth" in (logger.stats.first_error or "")
    assert [e.message for e in load_run(logger.path).events] == ["before", "after"]


def test_a_bad_log_time_is_counted_and_the_file_stays_readable(tmp_path: Path) -> None:
    with RunLogger(tmp_path) as logger:
        logger.log(TOPIC_TRUTH, {"t_sim": 0.0}, log_time_ns=-5)
        logger.log(TOPIC_TRUTH, {"t_sim": 1.0}, log_time_ns=1.5)  # type: ignore[arg-type]
        logger.log(TOPIC_TRUTH, {"t_sim": 2.0}, log_time_ns=np.int64(1_797_000_000_000_000_000))
    assert logger.stats.errors == 2 and logger.stats.written == 1
    assert load_run(logger.path).topic(TOPIC_TRUTH).t_sim.tolist() == [2.0]


def test_unknown_topic_is_refused_at_the_call(tmp_path: Path) -> None:
    with RunLogger(tmp_path) as logger, pytest.raises(KeyError, match="/controller/tick"):
        logger.log("/controller/tik", {})


def test_a_full_queue_drops_and_counts_instead_of_blocking(tmp_path: Path) -> None:
    total = 20_000
    with RunLogger(tmp_path, queue_size=50) as logger:
        accepted = [logger.log(TOPIC_TRUTH, {"t_sim": float(i)}) for i in range(total)]
    stats = logger.stats
    assert stats.dropped == accepted.count(False) > 0
    assert stats.written == accepted.count(True) == total - stats.dropped
    kept = load_run(logger.path).topic(TOPIC_TRUTH).t_sim.tolist()
    assert kept == [float(i) for i, ok in enumerate(accepted) if ok]


def test_messages_reach_the_file_within_the_flush_interval_while_running(tmp_path: Path) -> None:
    # What makes a SIGKILLed run readable: without close(), the file already holds recent messages.
    with RunLogger(tmp_path, flush_interval=0.1) as logger:
        for i in range(5):
            logger.log(TOPIC_TRUTH, {"t_sim": float(i)})
        time.sleep(0.4)
        live = load_run(logger.path)
        assert live.truncated and live.end_metadata is None
        assert live.topic(TOPIC_TRUTH).t_sim.tolist() == [0.0, 1.0, 2.0, 3.0, 4.0]
        assert live.metadata["package_version"] == autopilot.__version__


def test_runs_started_in_the_same_second_get_their_own_files(tmp_path: Path) -> None:
    with RunLogger(tmp_path) as a, RunLogger(tmp_path) as b:
        a.event("a")
        b.event("b")
    assert a.path != b.path
    for p in (a.path, b.path):
        assert re.fullmatch(r"rov-\d{8}T\d{6}Z(-\d+)?\.mcap", p.name)
    assert [e.message for e in load_run(a.path).events] == ["a"]
    assert [e.message for e in load_run(b.path).events] == ["b"]


def test_logging_after_close_is_refused(tmp_path: Path) -> None:
    logger = RunLogger(tmp_path)
    logger.close()
    assert logger.log(TOPIC_TRUTH, {"t_sim": 0.0}) is False
    assert logger.close().dropped == 1  # close is idempotent


def test_non_finite_numbers_are_null_in_json_nan_and_inf_in_cdr(tmp_path: Path) -> None:
    with RunLogger(tmp_path, threaded=False) as logger:
        logger.log(TOPIC_TRUTH, {"t_sim": 0.0, "z": math.inf, "w": math.nan, "current": np.float32(0.5)})
        logger.log(TOPIC_ARDUSUB, {"t_sim": 0.0, "u": math.inf, "volts": math.nan, "pwm5": np.float32(0.5)})
    run = load_run(logger.path)
    truth = run.topic(TOPIC_TRUTH)  # CDR: the doubles as they were
    assert truth.z[0] == math.inf and np.isnan(truth.w[0]) and truth.current[0] == 0.5
    assert truth.records[0]["w"] is None  # records say "no value" as JSON did
    state = run.topic(TOPIC_ARDUSUB)  # JSON has no NaN or infinity: null, read back as NaN
    assert state.records[0]["u"] is None and state.records[0]["volts"] is None
    assert np.isnan(state.u[0]) and np.isnan(state.volts[0]) and state.pwm5[0] == 0.5


def test_a_file_that_is_not_mcap_gets_a_clear_error(tmp_path: Path) -> None:
    text = tmp_path / "notes.mcap"
    text.write_text("QGC WPL 110\n")
    with pytest.raises(NotMcapError, match="not an MCAP file"):
        load_run(text)
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    with pytest.raises(NotMcapError, match="empty"):
        load_run(empty)


def test_declared_topic_absent_from_the_log_reads_as_empty(tmp_path: Path) -> None:
    with RunLogger(tmp_path) as logger:
        logger.event("only an event")
    run = load_run(logger.path)
    truth = run.topic(TOPIC_TRUTH)
    assert len(truth) == 0 and truth.z.shape == (0,)
    assert TOPIC_TRUTH not in run
    with pytest.raises(KeyError, match="no topic"):
        run.topic("/nope")
