"""``load_run(path) -> Run``: a run's MCAP log as numpy arrays per signal, plus params, mission, events.

A complete file is read through its index (mcap's SeekingReader). A file without a valid footer
(a process killed mid-run, a copy cut short) is read linearly from the start instead, and every
message of every chunk that was complete before the cut is recovered; ``Run.truncated`` says so.
A chunk cut in the middle is lost whole: its compressed data cannot be decoded in part. The writer
keeps chunks to a fraction of a second (``RunLogger.flush_interval``), so that is all a cut costs.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from mcap.reader import SeekingReader
from mcap.records import Channel, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from autopilot.log import encoding
from autopilot.vocabulary.mission import MissionItem, Waypoint
from autopilot.vocabulary.topics import (
    METADATA_RUN,
    METADATA_RUN_END,
    TOPIC_LOG,
    TOPIC_MISSION,
    TOPIC_PARAMS,
    TOPICS,
    LogLevel,
)

_MAGIC = b"\x89MCAP0\r\n"


class NotMcapError(ValueError):
    """The file is not an MCAP log (or is empty)."""


@dataclass(frozen=True)
class LogEvent:
    """One ``/log`` record (foxglove.Log)."""

    log_time_ns: int
    time_ns: int  #: the record's own timestamp
    level: LogLevel
    message: str
    name: str = ""
    file: str = ""
    line: int = 0


@dataclass(frozen=True)
class ParamChange:
    """One ``/params`` record: the whole set in force from ``log_time_ns`` on."""

    log_time_ns: int
    version: int
    values: dict[str, float]
    changed: dict[str, float]  #: the names this version changed, with their new values
    source: str


@dataclass
class ParamHistory:
    """The parameter sets of a run: ``initial``, then each change."""

    records: list[ParamChange] = field(default_factory=list)

    @property
    def initial(self) -> dict[str, float]:
        return dict(self.records[0].values) if self.records else {}

    @property
    def final(self) -> dict[str, float]:
        return dict(self.records[-1].values) if self.records else {}

    @property
    def changes(self) -> list[ParamChange]:
        return self.records[1:]

    def at(self, log_time_ns: int) -> dict[str, float]:
        """The set in force at ``log_time_ns`` (the initial one before the first record)."""
        current = self.records[0] if self.records else None
        for rec in self.records:
            if rec.log_time_ns > log_time_ns:
                break
            current = rec
        return dict(current.values) if current else {}

    def version(self, version: int) -> dict[str, float]:
        """The set of a ``params_version`` (as carried by each controller tick)."""
        for rec in self.records:
            if rec.version == version:
                return dict(rec.values)
        raise KeyError(f"no parameter set with version {version} in the log "
                       f"(versions: {[r.version for r in self.records]})")


@dataclass(frozen=True)
class MissionRecord:
    """One ``/mission`` record: the trajectory in force from ``log_time_ns`` on."""

    log_time_ns: int
    waypoints: list[Waypoint]
    items: list[MissionItem]
    source: str


def _column(values: list[Any]) -> np.ndarray:
    """A numpy array for one field: bool, int64, float64 (null → NaN) or object."""
    n = len(values)
    none = type(None)
    kinds = set(map(type, values))
    if kinds <= {none}:
        return np.full(n, math.nan)
    if kinds == {bool}:
        return np.array(values, dtype=bool)
    if kinds == {int}:
        return np.array(values, dtype=np.int64)
    if kinds <= {int, float, none}:
        if none in kinds:
            return np.fromiter((math.nan if v is None else v for v in values), np.float64, n)
        return np.array(values, dtype=np.float64)
    out = np.empty(n, dtype=object)  # strings, dicts, lists, mixtures: keep the Python values
    out[:] = values
    return out


class TopicData:
    """The messages of one topic: ``data["depth_meas"]`` or ``data.depth_meas`` is a numpy array.

    ``log_time_ns`` (int64) gives each message's log time, ``records`` the decoded payloads.
    Numbers are float64 with NaN where the log had null; integers int64, booleans bool;
    strings and structures are object arrays.
    """

    def __init__(self, name: str, schema_name: str, schema: dict[str, Any] | None,
                 log_time_ns: list[int], records: list[dict[str, Any]]) -> None:
        self.name = name
        self.schema_name = schema_name
        self.schema = schema
        self.records = records
        self.log_time_ns = np.array(log_time_ns, dtype=np.int64)
        keys: dict[str, None] = {}
        for rec in records:
            if isinstance(rec, dict):
                for k in rec:
                    keys.setdefault(k, None)
        if not records and name in TOPICS:
            keys = dict.fromkeys(TOPICS[name].field_names)
        self.fields: tuple[str, ...] = tuple(keys)
        self._columns: dict[str, np.ndarray] = {}

    def __len__(self) -> int:
        return len(self.records)

    def __contains__(self, field_name: object) -> bool:
        return field_name in self.fields

    def __getitem__(self, field_name: str) -> np.ndarray:
        col = self._columns.get(field_name)
        if col is None:
            if field_name not in self.fields:
                raise KeyError(f"{self.name} has no field {field_name!r}; fields: {', '.join(self.fields)}")
            col = self._columns[field_name] = _column(
                [rec.get(field_name) if isinstance(rec, dict) else None for rec in self.records])
        return col

    def __getattr__(self, name: str) -> np.ndarray:
        if name.startswith("_") or name not in self.__dict__.get("fields", ()):
            raise AttributeError(name)
        return self[name]

    def columns(self) -> dict[str, np.ndarray]:
        """Every field as an array, in field order."""
        return {f: self[f] for f in self.fields}

    def __repr__(self) -> str:
        return f"TopicData({self.name!r}, {len(self)} messages, fields={list(self.fields)})"


@dataclass
class Run:
    """A run read back from its log."""

    path: Path
    metadata: dict[str, Any]  #: the ``rov-l1.run`` record (versions, scenario, plant params, extras)
    end_metadata: dict[str, Any] | None  #: ``rov-l1.run_end`` (absent when the run was killed)
    topics: dict[str, TopicData]  #: topics present in the log
    truncated: bool  #: no valid footer: read linearly, the data after the last complete chunk is lost
    note: str  #: how the file was read, for the operator
    other_metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    schemas: dict[str, tuple[str, str, bytes]] = field(default_factory=dict)  #: topic → (name, encoding, data)
    message_encodings: dict[str, str] = field(default_factory=dict)  #: topic → message encoding
    undecodable: int = 0  #: messages whose JSON could not be decoded (skipped)
    params: ParamHistory = field(default_factory=ParamHistory)
    missions: list[MissionRecord] = field(default_factory=list)
    events: list[LogEvent] = field(default_factory=list)

    def topic(self, name: str) -> TopicData:
        """The messages of ``name``; a declared topic absent from the log gives an empty one."""
        data = self.topics.get(name)
        if data is not None:
            return data
        if name in TOPICS:
            t = TOPICS[name]
            return TopicData(name, t.schema_name, t.schema, [], [])
        raise KeyError(f"{self.path}: no topic {name!r}; topics in the log: {', '.join(self.topics) or 'none'}")

    __getitem__ = topic

    def __contains__(self, name: object) -> bool:
        return name in self.topics

    @property
    def mission(self) -> MissionRecord | None:
        """The last trajectory of the run, if any."""
        return self.missions[-1] if self.missions else None

    @property
    def message_count(self) -> int:
        return sum(len(t) for t in self.topics.values())

    @property
    def start_time_ns(self) -> int:
        """The run's start (metadata), or its first message's log time."""
        if "start_time_ns" in self.metadata:
            return int(self.metadata["start_time_ns"])
        firsts = [int(t.log_time_ns[0]) for t in self.topics.values() if len(t)]
        return min(firsts) if firsts else 0

    def messages(self, name: str) -> Iterator[tuple[int, dict[str, Any]]]:
        """(log_time_ns, payload) of every message of ``name``, in file order."""
        data = self.topic(name)
        yield from zip(data.log_time_ns.tolist(), data.records, strict=True)


def _decode_metadata(values: Mapping[str, str]) -> dict[str, Any]:
    json_keys = {k for k in values.get("json_keys", "").split(",") if k}
    out: dict[str, Any] = {}
    for k, v in values.items():
        if k == "json_keys":
            continue
        out[k] = encoding.decode(v.encode()) if k in json_keys else v
    return out


@dataclass
class _Raw:
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    messages: list[Message] = field(default_factory=list)
    metadata: list[Metadata] = field(default_factory=list)


def _read_indexed(fh: Any) -> _Raw:
    """A complete file, through its summary (raises on any damage: the caller falls back)."""
    reader = SeekingReader(fh, validate_crcs=True)
    summary = reader.get_summary()
    if summary is None:
        raise ValueError("no summary section")
    raw = _Raw(dict(summary.schemas), dict(summary.channels))
    raw.messages = [msg for _schema, _channel, msg in reader.iter_messages(log_time_order=False)]
    raw.metadata = list(reader.iter_metadata())
    return raw


def _read_linear(fh: Any, size: int) -> tuple[_Raw, bool, str]:
    """Every record up to the first one that is cut or damaged; (records, footer seen, why it stopped)."""
    raw = _Raw()
    complete = False
    stop = ""
    fh.seek(0)
    try:
        for rec in StreamReader(fh, validate_crcs=True, record_size_limit=max(size, 1)).records:
            if isinstance(rec, Message):
                raw.messages.append(rec)
            elif isinstance(rec, Channel):
                raw.channels[rec.id] = rec
            elif isinstance(rec, Schema):
                raw.schemas[rec.id] = rec
            elif isinstance(rec, Metadata):
                raw.metadata.append(rec)
            elif isinstance(rec, Footer):
                complete = True
    except Exception as exc:  # whatever breaks at the cut ends the recovery there
        stop = f"{type(exc).__name__}: {exc}".rstrip(": ")
    return raw, complete, stop


def load_run(path: str | os.PathLike[str]) -> Run:
    """Read a run's log; a truncated file yields every message before the cut (``Run.truncated``)."""
    p = Path(path)
    size = p.stat().st_size
    with open(p, "rb") as fh:
        head = fh.read(len(_MAGIC))
        if not head:
            raise NotMcapError(f"{p}: empty file, not an MCAP log")
        if not _MAGIC.startswith(head):
            raise NotMcapError(f"{p}: not an MCAP file (it starts with {head[:8]!r}, "
                               f"an MCAP file with {_MAGIC!r})")
        raw: _Raw | None = None
        truncated, note = False, "complete file, read through its index"
        fh.seek(-min(size, len(_MAGIC)), os.SEEK_END)
        if size > 2 * len(_MAGIC) and fh.read(len(_MAGIC)) == _MAGIC:
            fh.seek(0)
            try:
                raw = _read_indexed(fh)
            except Exception:  # a damaged index: the linear read decides what is left
                raw = None
        if raw is None:
            raw, complete, stop = _read_linear(fh, size)
            truncated = not complete
            note = (f"no valid footer: read linearly, recovered {len(raw.messages)} messages "
                    f"from {size} bytes" + (f" (stopped at: {stop})" if stop else "")
                    if truncated else "index unreadable: read linearly to the footer")
    return _assemble(p, raw, truncated, note)


def _assemble(path: Path, raw: _Raw, truncated: bool, note: str) -> Run:
    by_topic: dict[str, tuple[list[int], list[Any]]] = {}
    undecodable = 0
    for msg in raw.messages:
        channel = raw.channels.get(msg.channel_id)
        if channel is None:
            undecodable += 1
            continue
        try:
            payload = encoding.decode(msg.data)
        except ValueError:
            undecodable += 1
            continue
        times, records = by_topic.setdefault(channel.topic, ([], []))
        times.append(msg.log_time)
        records.append(payload)

    schemas: dict[str, tuple[str, str, bytes]] = {}
    encodings: dict[str, str] = {}
    topics: dict[str, TopicData] = {}
    for channel in raw.channels.values():
        schema = raw.schemas.get(channel.schema_id)
        if schema is not None:
            schemas[channel.topic] = (schema.name, schema.encoding, bytes(schema.data))
        encodings[channel.topic] = channel.message_encoding
    for name, (times, records) in by_topic.items():
        sname, _enc, sdata = schemas.get(name, ("", "", b""))
        try:
            sdict = encoding.decode(sdata) if sdata else None
        except ValueError:
            sdict = None
        topics[name] = TopicData(name, sname, sdict, times, records)

    metadata: dict[str, Any] = {}
    end: dict[str, Any] | None = None
    other: dict[str, dict[str, str]] = {}
    for md in raw.metadata:
        if md.name == METADATA_RUN:
            metadata = _decode_metadata(md.metadata)
        elif md.name == METADATA_RUN_END:
            end = _decode_metadata(md.metadata)
        else:
            other[md.name] = dict(md.metadata)

    run = Run(path, metadata, end, topics, truncated, note, other, schemas, encodings, undecodable)
    for t, rec in run.messages(TOPIC_PARAMS) if TOPIC_PARAMS in topics else ():
        values = {k: float(v) for k, v in rec["values"].items()}
        changed = {k: values[k] for k in rec.get("changed", []) if k in values}
        run.params.records.append(ParamChange(t, int(rec["version"]), values, changed, rec.get("source", "")))
    for t, rec in run.messages(TOPIC_MISSION) if TOPIC_MISSION in topics else ():
        run.missions.append(MissionRecord(t, [Waypoint(**w) for w in rec.get("waypoints", [])],
                                          [MissionItem(**it) for it in rec.get("items", [])],
                                          rec.get("source", "")))
    for t, rec in run.messages(TOPIC_LOG) if TOPIC_LOG in topics else ():
        ts = rec.get("timestamp") or {}
        time_ns = int(ts.get("sec", 0)) * 1_000_000_000 + int(ts.get("nsec", 0))
        try:
            level = LogLevel(int(rec.get("level", 0)))
        except ValueError:
            level = LogLevel.UNKNOWN
        run.events.append(LogEvent(t, time_ns, level, rec.get("message", ""), rec.get("name", ""),
                                   rec.get("file", ""), int(rec.get("line", 0))))
    return run
