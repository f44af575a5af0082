"""The MCAP log vocabulary: topic names, their fields (units, meaning) and JSON schemas, declared once.

The recorder (``autopilot.log``), the reader, replay, reports and the ground station all take topic
names and field names from here. Channels are JSON with a JSON Schema, following Foxglove's
conventions (message encoding ``json``, schema encoding ``jsonschema``, schema name = the schema's
``title``, binary data as base64 strings with ``"contentEncoding": "base64"``), except the flat
numeric 100 Hz topics, which are ROS 2 messages (message encoding ``cdr``, schema encoding
``ros2msg``, the ``.msg`` text generated from the fields: :attr:`Topic.ros2_definition`) so that
they are read without parsing; Foxglove opens both as they are. Every topic also keeps its JSON
schema (:attr:`Topic.schema`): the shape of the payload a caller logs, whatever the encoding.
Events use Foxglove's own ``foxglove.Log`` schema so that its Log panel shows them.

To add a topic: declare a :class:`Topic` with its :class:`Field` rows in ``_TOPICS`` below (and a
``TOPIC_*`` constant for its name), then regenerate the tables of ``docs/logs.md`` with
``python -m autopilot.vocabulary.topics`` (a test checks that the document matches this module).

Numbers that are not finite (NaN, ±inf) cannot travel in JSON: the recorder writes them as ``null``
and the reader turns ``null`` back into NaN (CDR keeps them as they are). Fields that may
legitimately be NaN are ``nullable``.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import IntEnum
from functools import cached_property
from typing import Any

#: MCAP encodings of the JSON channels (Foxglove's JSON conventions).
MESSAGE_ENCODING = "json"
SCHEMA_ENCODING = "jsonschema"
#: MCAP encodings of the binary channels: ROS 2's CDR with a ``.msg`` definition (Foxglove reads both).
CDR_MESSAGE_ENCODING = "cdr"
CDR_SCHEMA_ENCODING = "ros2msg"
#: ROS 2 type of each JSON type a CDR topic may hold.
ROS2_TYPES = {"number": "float64", "integer": "int64", "boolean": "bool"}

#: Names of the MCAP metadata records the recorder writes.
METADATA_RUN = "rov-l1.run"  #: at the start: versions, scenario, plant parameters, caller's extras
METADATA_RUN_END = "rov-l1.run_end"  #: at a clean close: end time, counts, drops (absent if killed)

TOPIC_TICK = "/controller/tick"
TOPIC_TRUTH = "/sitl/truth"
TOPIC_ARDUSUB = "/ardusub/state"
TOPIC_PARAMS = "/params"
TOPIC_MISSION = "/mission"
TOPIC_MAVLINK_IN = "/mavlink/in"
TOPIC_MAVLINK_OUT = "/mavlink/out"
TOPIC_LOG = "/log"
TOPIC_LINK = "/link"

#: JSON-schema types a :class:`Field` may have; "bytes" is a base64 string (Foxglove convention).
FIELD_TYPES = ("number", "integer", "boolean", "string", "object", "array", "bytes")


class LogLevel(IntEnum):
    """``foxglove.LogLevel``: the level of a ``/log`` record."""

    UNKNOWN = 0
    DEBUG = 1
    INFO = 2
    WARNING = 3
    ERROR = 4
    FATAL = 5


def log_level_from_mav_severity(severity: int) -> LogLevel:
    """MAV_SEVERITY (STATUSTEXT.severity, 0 = EMERGENCY … 7 = DEBUG) → the Foxglove log level."""
    if severity <= 2:  # EMERGENCY, ALERT, CRITICAL
        return LogLevel.FATAL
    return {3: LogLevel.ERROR, 4: LogLevel.WARNING, 5: LogLevel.INFO, 6: LogLevel.INFO}.get(
        severity, LogLevel.DEBUG)


@dataclass(frozen=True)
class Field:
    """One field of a topic's payload: its JSON type, unit and meaning.

    ``group`` sorts the fields of ``/controller/tick`` into ``inputs`` (what replay feeds back to
    the controller), ``internals`` and ``outputs`` (what replay compares) and ``state`` (the rest of
    the controller's state, compared too when the log has it). ``schema`` overrides the
    generated JSON-schema fragment for structured fields.
    """

    name: str
    type: str
    unit: str = ""
    doc: str = ""
    group: str = ""
    nullable: bool = False
    schema: Mapping[str, Any] | None = None

    def __post_init__(self) -> None:
        if self.type not in FIELD_TYPES:
            raise ValueError(f"field {self.name}: type {self.type!r} is not one of {FIELD_TYPES}")

    def json_schema(self) -> dict[str, Any]:
        if self.schema is not None:
            out = dict(self.schema)
        elif self.type == "bytes":
            out = {"type": "string", "contentEncoding": "base64"}
        else:
            out = {"type": [self.type, "null"] if self.nullable else self.type}
        description = self.doc + (f" [{self.unit}]" if self.unit else "")
        if description and "description" not in out:
            out["description"] = description
        return out


@dataclass(frozen=True)
class Topic:
    """A log channel: topic name, schema name (Foxglove shows it), rate and fields."""

    name: str
    schema_name: str
    doc: str
    rate: str
    fields: tuple[Field, ...]
    #: The complete JSON schema when it is someone else's (foxglove.Log); else generated from fields.
    fixed_schema: Mapping[str, Any] | None = field(default=None, compare=False)
    #: ``json`` (default) or ``cdr``: the flat numeric 100 Hz topics are CDR, read with no parsing.
    message_encoding: str = MESSAGE_ENCODING

    def __post_init__(self) -> None:
        if self.message_encoding not in (MESSAGE_ENCODING, CDR_MESSAGE_ENCODING):
            raise ValueError(f"topic {self.name}: unknown message encoding {self.message_encoding!r}")
        if self.message_encoding == CDR_MESSAGE_ENCODING:
            odd = [f.name for f in self.fields if f.type not in ROS2_TYPES]
            if odd:
                raise ValueError(f"topic {self.name}: a CDR topic holds only numbers, integers and booleans, "
                                 f"not {', '.join(odd)}")

    @cached_property
    def schema(self) -> dict[str, Any]:
        """The JSON schema of the payload (an object with every declared field required)."""
        if self.fixed_schema is not None:
            return json.loads(json.dumps(self.fixed_schema))
        return {
            "title": self.schema_name,
            "description": self.doc,
            "type": "object",
            "properties": {f.name: f.json_schema() for f in self.fields},
            "required": [f.name for f in self.fields],
        }

    @property
    def schema_encoding(self) -> str:
        """The MCAP schema encoding: ``jsonschema`` for JSON channels, ``ros2msg`` for CDR ones."""
        return CDR_SCHEMA_ENCODING if self.message_encoding == CDR_MESSAGE_ENCODING else SCHEMA_ENCODING

    @cached_property
    def schema_bytes(self) -> bytes:
        """The schema as stored in the MCAP Schema record (JSON schema, or ROS 2 ``.msg`` text)."""
        if self.message_encoding == CDR_MESSAGE_ENCODING:
            return self.ros2_definition.encode()
        return json.dumps(self.schema, separators=(",", ":")).encode()

    @cached_property
    def ros2_definition(self) -> str:
        """The payload as a ROS 2 message definition (``.msg``): one ``type name`` line per field,
        in declaration order (the CDR layout follows it), units and meaning as comments."""
        lines = [f"# {self.doc}"]
        for f in self.fields:
            note = (f"[{f.unit}] " if f.unit else "") + f.doc
            lines.append(f"{ROS2_TYPES.get(f.type, f.type)} {f.name}" + (f"  # {note}" if note else ""))
        return "\n".join(lines) + "\n"

    @property
    def field_names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.fields)

    def group(self, group: str) -> tuple[str, ...]:
        """Names of the fields of one group (``inputs``, ``internals``, ``outputs``, ``state``)."""
        return tuple(f.name for f in self.fields if f.group == group)


# --- reusable fragments ------------------------------------------------------------------------

_WAYPOINT = {
    "type": "object",
    "properties": {
        "depth": {"type": "number", "description": "Target depth [m], positive down"},
        "rate": {"type": "number", "description": "Vertical rate of the leg [m/s]"},
        "hold": {"type": "number", "description": "Hold time at the target [s]"},
    },
    "required": ["depth", "rate", "hold"],
}

_MISSION_ITEM = {
    "type": "object",
    "description": "MISSION_ITEM_INT fields (x, y as floats; z = altitude = -depth)",
    "properties": {
        **{k: {"type": "integer"} for k in ("seq", "frame", "command", "autocontinue", "current")},
        **{k: {"type": "number"} for k in ("param1", "param2", "param3", "param4", "x", "y", "z")},
    },
    "required": ["seq", "frame", "command", "param1", "param2", "param3", "param4", "x", "y", "z",
                 "autocontinue", "current"],
}

# Foxglove's foxglove.Log JSON schema (schemas/jsonschema/Log.json of the Foxglove SDK): the six
# classic fields, without the SDK's newer optional ones. Foxglove recognises the channel by the MCAP
# schema *name* "foxglove.Log"; the title says the same.
_FOXGLOVE_LOG_SCHEMA: dict[str, Any] = {
    "title": "foxglove.Log",
    "description": "A log message",
    "type": "object",
    "properties": {
        "timestamp": {
            "type": "object",
            "title": "time",
            "properties": {
                "sec": {"type": "integer", "minimum": 0},
                "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999},
            },
            "description": "Timestamp of log message",
        },
        "level": {
            "title": "foxglove.LogLevel",
            "description": "Log level",
            "oneOf": [{"title": lv.name, "const": int(lv)} for lv in LogLevel],
        },
        "message": {"type": "string", "description": "Log message"},
        "name": {"type": "string", "description": "Process or node name"},
        "file": {"type": "string", "description": "Filename"},
        "line": {"type": "integer", "minimum": 0, "description": "Line number in the file"},
    },
    "required": ["timestamp", "level", "message", "name", "file", "line"],
}


def _mavlink_fields() -> tuple[Field, ...]:
    return (
        Field("msg_type", "string", doc="MAVLink message name, e.g. HEARTBEAT"),
        Field("msg_id", "integer", doc="MAVLink message id"),
        Field("sysid", "integer", doc="Sender's system id"),
        Field("compid", "integer", doc="Sender's component id"),
        Field("seq", "integer", doc="Packet sequence number (0-255)"),
        Field("link", "string", doc="Link the frame travelled on, e.g. udpout:127.0.0.1:14550"),
        Field("fields", "object", doc="Decoded message fields (pymavlink names and values)"),
        Field("raw", "bytes", doc="The raw frame as it was on the wire, base64"),
    )


_I, _N, _O, _S = "inputs", "internals", "outputs", "state"

_TOPICS: tuple[Topic, ...] = (
    Topic(
        TOPIC_TICK, "rov_l1/msg/ControllerTick",
        "One control tick: the inputs given to DepthController.step, its internals and outputs",
        "every tick (LOOP_RATE_HZ, 100 Hz)",
        (
            Field("tick", "integer", doc="Tick counter since the start of the run", group=_I),
            Field("t_sim", "number", "s", "Time of the tick on the controller clock (simulated time in SITL, "
                  "loop time since start in real time)", _I),
            Field("dt", "number", "s", "Step h passed to DepthController.step", _I),
            Field("depth_meas", "number", "m", "Measured depth y_k, positive down; null (NaN) = no valid reading",
                  _I, nullable=True),
            Field("ref", "number", "m", "Reference depth r_k", _I),
            Field("ref_rate", "number", "m/s", "Reference rate ṙ_k", _I),
            Field("roll", "number", "rad", "Roll φ used by the allocation J = cos φ cos ϑ", _I),
            Field("pitch", "number", "rad", "Pitch ϑ used by the allocation", _I),
            Field("active", "boolean", doc="ControlInputs.active: false = thrusters at zero, estimators track",
                  group=_I),
            Field("mode", "integer", doc="Flight mode (ArduSub custom mode number, vocabulary.modes.Mode)",
                  group=_I),
            Field("armed", "boolean", doc="Vehicle armed", group=_I),
            Field("params_version", "integer", doc="Version of the parameter set in force (see /params)",
                  group=_I),
            Field("z_obs", "number", "m", "Observer depth ẑ_k (section IV.A)", _N, nullable=True),
            Field("w_obs", "number", "m/s", "Observer depth rate ŵ_k", _N, nullable=True),
            Field("z_hat", "number", "m", "Predictor state η̂ depth", _N, nullable=True),
            Field("w_hat", "number", "m/s", "Predictor state η̂ rate", _N, nullable=True),
            Field("theta_hat", "number", "N per unit of ‖η‖∞", "Adaptive estimate θ̂ (eq. 11)", _N,
                  nullable=True),
            Field("sigma_hat", "number", "N", "Adaptive estimate σ̂ (eq. 11)", _N, nullable=True),
            Field("u_a", "number", "N", "Adaptive control u_a = -C(s)(η_l - k_g r) (eq. 13)", _N, nullable=True),
            Field("u_m", "number", "N", "Nominal state feedback u_m = -k_mᵀη", _N, nullable=True),
            Field("u_pid", "number", "N", "PID extension term", _N, nullable=True),
            Field("force_cmd", "number", "N", "Heave force τ asked for, positive down", _O),
            Field("force", "number", "N", "Heave force τ the thrusters deliver after voltage saturation", _O),
            Field("volts1", "number", "V", "Thruster 1 voltage command", _O),
            Field("volts2", "number", "V", "Thruster 2 voltage command", _O),
            Field("saturated", "integer", doc="Saturation: -1 / 0 / +1, direction in which the thrusters "
                  "saturate", group=_O),
            # With these the tick holds the controller's whole state (DepthController.restore): any tick
            # can be re-run alone, and replay checks a log as one batch. Logs before them lack them.
            Field("pid_integral", "number", "m·s", "PID integral ∫e dt after this tick (anti-windup clamped)", _S,
                  nullable=True),
            Field("pid_d_filt", "number", "m/s", "PID derivative filter state (filtered ė)", _S, nullable=True),
            Field("xfer_bump", "number", "N", "Bumpless-transfer term still to fade out after a parameter or "
                  "controller-type change", _S, nullable=True),
        ),
        message_encoding=CDR_MESSAGE_ENCODING,
    ),
    Topic(
        TOPIC_TRUTH, "rov_l1/msg/SitlTruth", "The simulated plant's true state and forces (SITL runs only)",
        "every plant step (100 Hz)",
        (
            Field("t_sim", "number", "s", "Simulated time"),
            Field("z", "number", "m", "True depth, positive down"),
            Field("w", "number", "m/s", "True depth rate"),
            Field("thrust1", "number", "N", "Force of thruster 1 (after its dynamics)"),
            Field("thrust2", "number", "N", "Force of thruster 2"),
            Field("disturbance_force", "number", "N", "External heave force w_dz (impacts), positive down"),
            Field("buoyancy", "number", "N", "Weight minus buoyancy W − B on heave (with buoyancy steps), "
                  "positive down: negative for a positively buoyant vehicle"),
            Field("current", "number", "m/s", "Vertical water current velocity, positive down"),
        ),
        message_encoding=CDR_MESSAGE_ENCODING,
    ),
    Topic(
        TOPIC_ARDUSUB, "rov_l1.ArduSubState", "The ArduSub emulator's flight-controller state (rov-sim ardusub only)",
        "every emulator step (100 Hz)",
        (
            Field("t_sim", "number", "s", "Emulated time"),
            Field("mode", "integer", doc="ArduSub custom mode number"),
            Field("mode_name", "string", doc="ArduSub mode name"),
            Field("armed", "boolean", doc="Motors armed"),
            Field("ch3", "number", "µs", "Throttle channel after MANUAL_CONTROL / RC override"),
            Field("u", "number", doc="Normalised throttle (ch3 − 1500) / 400"),
            Field("pwm5", "number", "µs", "PWM of vertical motor 5"),
            Field("pwm6", "number", "µs", "PWM of vertical motor 6"),
            Field("volts", "number", "V", "Battery voltage"),
            Field("depth_ardusub", "number", "m", "Depth as ArduSub computes it from pressure", nullable=True),
            Field("depth_ekf", "number", "m", "The emulator's filtered depth estimate (stands in for the EKF)",
                  nullable=True),
            Field("target_depth", "number", "m", "Depth-hold target in the modes that hold depth", nullable=True),
        ),
    ),
    Topic(
        TOPIC_PARAMS, "rov_l1.Params", "The full parameter set: at the start and after each accepted change",
        "at start and on change",
        (
            Field("version", "integer", doc="Parameter-set version, +1 per accepted change"),
            Field("values", "object", doc="Every parameter: name → value (units in vocabulary.params)",
                  schema={"type": "object", "additionalProperties": {"type": "number"}}),
            Field("changed", "array", doc="Names changed by this version (all names at start)",
                  schema={"type": "array", "items": {"type": "string"}}),
            Field("source", "string", doc="Who changed them: defaults, file:PATH, mavlink:SYS/COMP, cli, …"),
        ),
    ),
    Topic(
        TOPIC_MISSION, "rov_l1.Mission", "The trajectory in force: decoded waypoints and the raw mission items",
        "at start and on upload",
        (
            Field("waypoints", "array", doc="Decoded legs (depth m, rate m/s, hold s)",
                  schema={"type": "array", "items": _WAYPOINT}),
            Field("items", "array", doc="Mission items as uploaded (MISSION_ITEM_INT fields)",
                  schema={"type": "array", "items": _MISSION_ITEM}),
            Field("source", "string", doc="Where it came from: mavlink:SYS/COMP, file:PATH, scenario, …"),
        ),
    ),
    Topic(TOPIC_MAVLINK_IN, "rov_l1.MavlinkFrame", "Every MAVLink message received", "as received",
          _mavlink_fields()),
    Topic(TOPIC_MAVLINK_OUT, "rov_l1.MavlinkFrame", "Every MAVLink message sent", "as sent",
          _mavlink_fields()),
    Topic(
        TOPIC_LOG, "foxglove.Log", "Events and STATUSTEXT (Foxglove's Log schema, shown in its Log panel)",
        "on event",
        (
            Field("timestamp", "object", "s, ns", "Time of the event {sec, nsec} (epoch)"),
            Field("level", "integer", doc="foxglove.LogLevel: 0 UNKNOWN, 1 DEBUG, 2 INFO, 3 WARNING, 4 ERROR, "
                  "5 FATAL"),
            Field("message", "string", doc="The text"),
            Field("name", "string", doc="Origin: autopilot, failsafe, mavlink, sim, …"),
            Field("file", "string", doc="Source file, or empty"),
            Field("line", "integer", doc="Source line, or 0"),
        ),
        fixed_schema=_FOXGLOVE_LOG_SCHEMA,
    ),
    Topic(
        TOPIC_LINK, "rov_l1.LinkStats", "MAVLink link statistics (cumulative counters)", "1 Hz",
        (
            Field("link", "string", doc="Link name, e.g. udpout:127.0.0.1:14550"),
            Field("packets_in", "integer", doc="Frames received"),
            Field("packets_out", "integer", doc="Frames sent"),
            Field("bytes_in", "integer", "B", "Bytes received"),
            Field("bytes_out", "integer", "B", "Bytes sent"),
            Field("malformed", "integer", doc="Frames dropped as malformed (bad CRC, unknown id, bad length)"),
            Field("lost", "integer", doc="Frames missing from the peers' sequence numbers"),
            Field("faults", "integer",
                  doc="Frames whose handling raised, and messages that could not be encoded (dropped, counted)"),
            Field("gcs_heartbeat_age", "number", "s", "Age of the last GCS heartbeat; null = none heard yet",
                  nullable=True),
        ),
    ),
)

TOPICS: Mapping[str, Topic] = {t.name: t for t in _TOPICS}


def all_json(topics: Mapping[str, Topic] = TOPICS) -> dict[str, Topic]:
    """The vocabulary as logs written before the CDR topics had it: every topic JSON (schema names in
    the dotted form). ``RunLogger(topics=all_json())`` writes such a log; the tests and benchmarks use
    it to check that older logs still read, and what the CDR topics gained."""
    return {name: dataclasses.replace(t, schema_name=t.schema_name.replace("/msg/", "."),
                                      message_encoding=MESSAGE_ENCODING) for name, t in topics.items()}


def topic(name: str) -> Topic:
    """The declaration of topic ``name``; KeyError names the known topics."""
    try:
        return TOPICS[name]
    except KeyError:
        raise KeyError(f"unknown log topic {name!r}; known topics: {', '.join(TOPICS)}") from None


# --- documentation ------------------------------------------------------------------------------


def markdown_tables() -> str:
    """The topic tables of docs/logs.md (the document embeds this text verbatim)."""
    lines = ["| topic | schema | encoding | rate | fields [unit] |", "| --- | --- | --- | --- | --- |"]
    for t in _TOPICS:
        fields = ", ".join(f"`{f.name}`" + (f" [{f.unit}]" if f.unit else "") for f in t.fields)
        lines.append(f"| `{t.name}` | `{t.schema_name}` | {t.message_encoding} | {t.rate} | {fields} |")
    for t in _TOPICS:
        lines += ["", f"### `{t.name}` — `{t.schema_name}`", "", f"{t.doc}. Rate: {t.rate}.", ""]
        grouped = any(f.group for f in t.fields)
        if t.message_encoding == CDR_MESSAGE_ENCODING:
            lines += ["CDR (ROS 2 `.msg` types: number float64, integer int64, boolean bool; NaN where null).", ""]
        head = "| field | type | unit | " + ("group | " if grouped else "") + "meaning |"
        lines += [head, "| --- | --- | --- | " + ("--- | " if grouped else "") + "--- |"]
        for f in t.fields:
            kind = f.type + (" or null" if f.nullable else "")
            group = f"{f.group} | " if grouped else ""
            lines.append(f"| `{f.name}` | {kind} | {f.unit} | {group}{f.doc} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(markdown_tables(), end="")
