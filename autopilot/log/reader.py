"""``load_run(path, topics=…, start=…, end=…) -> Run``: a run's MCAP log as numpy arrays per signal.

The file is read through its index (:mod:`autopilot.log.index`): the summary says where every chunk
is and which channels it holds, so chunks holding none of the topics asked for are never read, and
chunks outside ``[start, end)`` neither. The chunks that are needed are decoded in batches
(:mod:`autopilot.log.chunks`), in worker processes on the available cores when there is enough to
decode (parsing JSON holds the GIL, so threads do not help: bench/bench_logs.py measures both), and
each numeric topic is assembled into preallocated numpy columns, one block per chunk. The 100 Hz
topics are CDR (:mod:`autopilot.log.cdr`): their blocks are numpy views of the records, no parsing;
older logs, whose every topic is JSON, are read as well.

A file without a valid footer (a process killed mid-run, a copy cut short) is indexed by a linear
scan of its records instead, and decoded the same way: every message of every chunk complete
before the cut is recovered, with the same values; ``Run.truncated`` says so. A chunk cut in the
middle is lost whole (its compressed data cannot be decoded in part); the writer keeps chunks to a
fraction of a second (``RunLogger.flush_interval``), so that is all a cut costs.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from mcap.records import Channel, Schema

from autopilot.cores import available_cores
from autopilot.log import cdr, encoding
from autopilot.log.chunks import BatchResult, Part, decode_batch, discover_channels
from autopilot.log.index import MAGIC, ChunkInfo, LogIndex, read_index
from autopilot.vocabulary.mission import MissionItem, Waypoint
from autopilot.vocabulary.topics import (
    CDR_MESSAGE_ENCODING,
    CDR_SCHEMA_ENCODING,
    MESSAGE_ENCODING,
    METADATA_RUN,
    METADATA_RUN_END,
    TOPIC_LOG,
    TOPIC_MISSION,
    TOPIC_PARAMS,
    TOPICS,
    LogLevel,
)

_MAGIC = MAGIC
#: Below this many compressed bytes to decode, one process does it all (starting workers costs more).
PARALLEL_MIN_BYTES = 4 << 20
#: Uncompressed bytes per task given to a worker (a few chunks: large enough to amortise the hand-over).
BATCH_BYTES = 2 << 20
#: Progress callback: fraction of the compressed bytes decoded so far, 0 … 1.
from autopilot.log.progress import Progress  # noqa: E402  (re-exported)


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

    Built either from decoded ``records`` (structured topics) or from ``columns`` (numeric topics,
    assembled by the reader without a Python object per message); ``records`` of a columnar topic
    are made on first use, with None where the column holds NaN (as the JSON had null).
    """

    def __init__(self, name: str, schema_name: str, schema: dict[str, Any] | None,
                 log_time_ns: Sequence[int] | np.ndarray, records: list[dict[str, Any]] | None = None, *,
                 columns: dict[str, np.ndarray] | None = None) -> None:
        self.name = name
        self.schema_name = schema_name
        self.schema = schema
        self.log_time_ns = np.asarray(log_time_ns, dtype=np.int64)
        self._records = records
        self._columns: dict[str, np.ndarray] = dict(columns or {})
        if columns is not None:
            self.fields: tuple[str, ...] = tuple(columns)
            return
        keys: dict[str, None] = {}
        for rec in records or ():
            if isinstance(rec, dict):
                for k in rec:
                    keys.setdefault(k, None)
        if not records and name in TOPICS:
            keys = dict.fromkeys(TOPICS[name].field_names)
        self.fields = tuple(keys)

    @property
    def records(self) -> list[dict[str, Any]]:
        if self._records is None:
            lists = []
            for f in self.fields:
                col = self._columns[f]
                values = col.tolist()
                if col.dtype.kind == "f" and np.isnan(col).any():
                    values = [None if v != v else v for v in values]  # NaN came from JSON null
                lists.append(values)
            fields = self.fields
            self._records = [dict(zip(fields, row, strict=True)) for row in zip(*lists, strict=True)] \
                if lists else [{} for _ in range(len(self.log_time_ns))]
        return self._records

    def __len__(self) -> int:
        return len(self.log_time_ns)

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

    @property
    def nbytes(self) -> int:
        """Bytes held by the numeric columns and the log times (the decoded arrays)."""
        return int(self.log_time_ns.nbytes + sum(c.nbytes for c in self._columns.values() if c.dtype != object))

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
        try:
            out[k] = encoding.decode(v.encode()) if k in json_keys else v
        except ValueError:  # a damaged value: kept as the text it is, the others decoded
            out[k] = v
    return out


_NUMERIC = {"number", "integer", "boolean"}


def _schema_dict(schema: Schema | None) -> dict[str, Any] | None:
    if schema is None or not schema.data:
        return None
    try:
        out = encoding.decode(bytes(schema.data))
    except ValueError:
        return None
    return out if isinstance(out, dict) else None


def numeric_fields(schema: Mapping[str, Any] | None) -> dict[str, str] | None:
    """field → JSON type for a flat schema of numbers, integers and booleans (maybe nullable), else None."""
    if not schema or schema.get("type") != "object":
        return None
    props = schema.get("properties")
    if not isinstance(props, Mapping) or not props:
        return None
    out = {}
    for name, prop in props.items():
        kinds = prop.get("type") if isinstance(prop, Mapping) else None
        kinds = [kinds] if isinstance(kinds, str) else list(kinds or [])
        base = [k for k in kinds if k != "null"]
        if len(base) != 1 or base[0] not in _NUMERIC:
            return None
        out[str(name)] = base[0]
    return out


def _typed(col: np.ndarray, kind: str) -> np.ndarray:
    """A float64 column as its schema's type when every value fits it (else it stays float64)."""
    if kind == "integer":
        if col.size == 0 or (np.isfinite(col).all() and (col == np.trunc(col)).all()
                             and float(np.abs(col).max()) <= 2.0 ** 53):
            return col.astype(np.int64)
    elif kind == "boolean" and ((col == 0.0) | (col == 1.0)).all():
        return col.astype(bool)
    return col


@dataclass
class _Plan:
    """What load_run decodes: the chunks, the channels and their numeric layouts."""

    chunks: list[ChunkInfo]
    specs: dict[int, tuple[str, ...] | None]
    kinds: dict[int, dict[str, str]]
    cdr: dict[int, str] = field(default_factory=dict)  #: CDR channels: their ``.msg`` definition


def _plan(index: LogIndex, topics: set[str] | None, start: int | None, end: int | None) -> _Plan:
    wanted = index.channel_ids(topics)
    specs: dict[int, tuple[str, ...] | None] = {}
    kinds: dict[int, dict[str, str]] = {}
    definitions: dict[int, str] = {}
    for cid in wanted:
        ch = index.channels[cid]
        schema = index.schemas.get(ch.schema_id)
        numeric = None
        if ch.message_encoding == MESSAGE_ENCODING:
            numeric = numeric_fields(_schema_dict(schema))
        elif ch.message_encoding == CDR_MESSAGE_ENCODING and schema is not None \
                and schema.encoding == CDR_SCHEMA_ENCODING:
            text = bytes(schema.data).decode("utf-8", "replace")
            layout = cdr.layout(text)
            if layout is not None:
                numeric = {n: layout.kind(n) for n in layout.names}
                definitions[cid] = text
        specs[cid] = tuple(numeric) if numeric else None
        if numeric:
            kinds[cid] = numeric
    chunks = index.select(wanted, start, end)
    return _Plan(chunks, specs, kinds, definitions)


def _default_workers(plan: _Plan) -> int:
    """Worker processes for a plan: the available cores when there is enough JSON to parse.

    Parsing JSON is what parallel workers speed up. CDR channels cost a copy, and on two cores
    one process read an hour of CDR log faster than two workers (0.71 s against 1.12 s,
    bench/bench_logs.py: the results' transfer between processes costs what the copy saves), so
    their bytes do not count. The share of JSON is estimated from the index's message counts.
    """
    json_msgs = total = 0
    for c in plan.chunks:
        for cid, n in (c.counts or {}).items():
            if cid in plan.specs:
                total += n
                if cid not in plan.cdr:
                    json_msgs += n
    compressed = sum(c.compressed_size for c in plan.chunks)
    share = json_msgs / total if total else 1.0  # (no counts: a scanned file, assume JSON)
    return available_cores() if compressed * share >= PARALLEL_MIN_BYTES else 1


def _default_reading(plan: _Plan) -> tuple[int, str]:
    """(workers, executor) for :func:`load_indexed` when the caller chose neither.

    JSON: worker processes (:func:`_default_workers`). Mostly CDR: threads, one a core, when there
    is enough to decode. zstd and the numpy copies release the GIL, so threads share the work
    without the transfer that processes pay: for the hour of CDR log, two threads read it in
    0.49 s (median of 4) against 0.67 s in one, and 0.62 s against 0.83 s beside another busy
    process (this 2-core machine, the same rounds).
    """
    workers = _default_workers(plan)
    if workers > 1:
        return workers, "processes"
    compressed = sum(c.compressed_size for c in plan.chunks)
    cores = available_cores()
    return (cores, "threads") if cores > 1 and compressed >= PARALLEL_MIN_BYTES else (1, "processes")


def _batches(chunks: list[ChunkInfo], workers: int) -> list[list[ChunkInfo]]:
    total = sum(c.uncompressed_size for c in chunks)
    # Tasks of at most BATCH_BYTES, and at least 4 per worker so that the load evens out.
    size = max(1, min(BATCH_BYTES, total // max(1, 4 * workers)))
    out: list[list[ChunkInfo]] = []
    cur: list[ChunkInfo] = []
    acc = 0
    for c in chunks:
        cur.append(c)
        acc += c.uncompressed_size
        if acc >= size:
            out.append(cur)
            cur, acc = [], 0
    if cur:
        out.append(cur)
    return out


def _pool(kind: str, workers: int) -> Any:
    import concurrent.futures as cf

    if kind == "threads":
        return cf.ThreadPoolExecutor(workers, thread_name_prefix="mcap-decode")
    import multiprocessing as mp
    import threading

    ctx: Any
    if threading.active_count() == 1:
        # A single-threaded caller (the command-line tools): fork, which starts a worker in
        # milliseconds with everything already imported.
        ctx = mp.get_context("fork")
    else:
        # Not fork: the caller has threads (the GCS, a logger) whose locks a forked child would
        # inherit. The fork server imports the decoder once and forks the workers from itself
        # (it re-imports the caller's __main__ once, which our entry points guard).
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(["autopilot.log.chunks"])
    return cf.ProcessPoolExecutor(workers, mp_context=ctx)


def _run_batches(path: Path, plan: _Plan, start: int | None, end: int | None, workers: int, executor: str,
                 progress: Progress | None) -> Iterator[BatchResult]:
    """Decode the plan's chunks; yields the batches' results in file order."""
    total = sum(c.compressed_size for c in plan.chunks) or 1
    done = 0
    if progress is not None:
        progress(0.0)
    batches = _batches(plan.chunks, workers)
    if workers <= 1 or len(batches) <= 1:
        for batch in batches:
            yield decode_batch(str(path), batch, plan.specs, start, end, plan.cdr)
            done += sum(c.compressed_size for c in batch)
            if progress is not None:
                progress(done / total)
        return
    import collections

    with _pool(executor, workers) as pool:
        # A bounded window of tasks in flight: results wait for the consumer in order, and a slow
        # consumer (replay stepping the controller) never has the whole run decoded ahead of it.
        window: collections.deque[tuple[list[ChunkInfo], Any]] = collections.deque()
        pending = iter(batches)
        try:
            for batch in pending:
                window.append((batch, pool.submit(decode_batch, str(path), batch, plan.specs, start, end,
                                                  plan.cdr)))
                if len(window) < 3 * workers:
                    continue
                head, fut = window.popleft()
                yield fut.result()
                done += sum(c.compressed_size for c in head)
                if progress is not None:
                    progress(done / total)
            while window:
                head, fut = window.popleft()
                yield fut.result()
                done += sum(c.compressed_size for c in head)
                if progress is not None:
                    progress(done / total)
        finally:
            for _batch, fut in window:
                fut.cancel()


def _field_of(values: np.ndarray, j: int, name: str) -> np.ndarray:
    """Column ``j`` (field ``name``) of a part's values: a float64 block, or CDR records (structured)."""
    return values[name] if values.dtype.names else values[:, j]


class _Assembler:
    """Collects the parts of each channel, in file order, into columns or records."""

    def __init__(self, plan: _Plan, start: int | None, end: int | None) -> None:
        self.plan = plan
        self.times: dict[int, list[np.ndarray]] = {}
        self.records: dict[int, list[Any]] = {}
        self.cols: dict[int, list[np.ndarray]] = {}
        self.fill: dict[int, int] = {}
        self.fallback: set[int] = set()
        # CDR channels: their records, copied whole into one array per channel; the columns are views.
        self.rows: dict[int, np.ndarray] = {}
        self.row_blocks: dict[int, list[np.ndarray]] = {}
        # Numeric channels with known counts get their storage allocated once (no concatenation copy).
        exact = bool(plan.chunks) and start is None and end is None and all(c.counts is not None for c in plan.chunks)
        for cid, fields in plan.specs.items():
            if fields is None:
                continue
            n = sum((c.counts or {}).get(cid, 0) for c in plan.chunks) if exact else None
            if n is not None:
                layout = cdr.layout(plan.cdr[cid]) if cid in plan.cdr else None
                if layout is not None:
                    self.rows[cid] = np.empty(n, layout.dtype)
                else:
                    self.cols[cid] = [np.empty(n) for _ in fields]
                self.fill[cid] = 0
        self.blocks: dict[int, list[np.ndarray]] = {}

    def _add_rows(self, cid: int, rows: np.ndarray) -> None:
        """CDR records of a part: one copy into the channel's array (or kept as a block when the
        index did not give the count)."""
        store = self.rows.get(cid)
        m = rows.size
        if store is not None and self.fill[cid] + m <= store.size and rows.dtype == store.dtype:
            a = self.fill[cid]
            raw = np.dtype((np.void, store.dtype.itemsize))  # as raw bytes: one memcpy, not field by field
            store[a:a + m].view(raw)[...] = rows.view(raw)
            self.fill[cid] = a + m
            return
        if store is not None:  # more than the index announced: collect blocks instead
            self.row_blocks[cid] = [store[:self.fill[cid]]]
            del self.rows[cid]
        self.row_blocks.setdefault(cid, []).append(rows)

    def add(self, cid: int, part: Part) -> None:
        self.times.setdefault(cid, []).append(part.times)
        if part.values is not None and part.values.dtype.names and cid not in self.fallback:
            self._add_rows(cid, part.values)
            return
        if part.values is not None and cid not in self.fallback:
            cols = self.cols.get(cid)
            m = part.values.shape[0]
            if cols is not None and self.fill[cid] + m <= cols[0].size:
                a = self.fill[cid]
                fields = self.plan.specs[cid] or ()
                for j, col in enumerate(cols):
                    col[a:a + m] = _field_of(part.values, j, fields[j])
                self.fill[cid] = a + m
            else:
                if cols is not None:  # more than the index announced: collect blocks instead
                    self.blocks[cid] = [np.column_stack([c[:self.fill[cid]] for c in cols])]
                    del self.cols[cid]
                self.blocks.setdefault(cid, []).append(part.values)
            return
        if cid not in self.fallback:  # this channel leaves the fast path: what was collected becomes records
            self.fallback.add(cid)
            self.records[cid] = self._as_records(cid)
        if part.values is not None:
            self.records[cid].extend(self._block_records(cid, part.values))
        else:
            self.records[cid].extend(part.records or [])

    def _as_records(self, cid: int) -> list[Any]:
        columns = self._columns(cid)
        if not columns:
            return []
        data = TopicData("", "", None, np.zeros(len(next(iter(columns.values()))), np.int64), columns=columns)
        return list(data.records)

    def _block_records(self, cid: int, values: np.ndarray) -> list[Any]:
        fields = self.plan.specs.get(cid) or ()
        kinds = self.plan.kinds.get(cid, {})
        columns = {f: _typed(np.ascontiguousarray(_field_of(values, j, f)), kinds.get(f, "number"))
                   for j, f in enumerate(fields)}
        return TopicData("", "", None, np.zeros(values.shape[0], np.int64), columns=columns).records

    def _columns(self, cid: int) -> dict[str, np.ndarray]:
        fields = self.plan.specs.get(cid) or ()
        if cid in self.rows or cid in self.row_blocks:
            # CDR: each column is a view of the records (strided), already of its type: no copy.
            if cid in self.rows:
                rows = self.rows[cid][:self.fill[cid]]
            else:
                blocks = self.row_blocks[cid]
                rows = np.concatenate(blocks) if len(blocks) > 1 else blocks[0]
                self.row_blocks[cid] = [rows]
            return {f: rows[f] for f in fields}
        if cid in self.cols:
            n = self.fill[cid]
            arrays = [c if c.size == n else c[:n] for c in self.cols[cid]]
        elif cid in self.blocks:
            blocks = self.blocks.pop(cid)
            arrays = [np.concatenate([_field_of(b, j, f) for b in blocks]).astype(np.float64, copy=False)
                      for j, f in enumerate(fields)]
            del blocks
        else:
            arrays = [np.zeros(0) for _ in fields]
        kinds = self.plan.kinds.get(cid, {})
        return {f: _typed(a, kinds.get(f, "number")) for f, a in zip(fields, arrays, strict=True)}

    def topic(self, cid: int, channel: Channel, schema: Schema | None) -> TopicData | None:
        times = self.times.get(cid)
        if not times:
            return None
        t = np.concatenate(times) if len(times) > 1 else times[0]
        sdict = _schema_dict(schema)
        sname = schema.name if schema is not None else ""
        if self.plan.specs.get(cid) is not None and cid not in self.fallback:
            return TopicData(channel.topic, sname, sdict, t, columns=self._columns(cid))
        records = self.records.get(cid, [])
        return TopicData(channel.topic, sname, sdict, t, records)


def _select(topics: Iterable[str] | str | None) -> set[str] | None:
    if topics is None:
        return None
    if isinstance(topics, str):
        return {topics}
    return set(topics)


def check_file(path: str | os.PathLike[str]) -> None:
    """Raise OSError if the file cannot be read, NotMcapError if it is not an MCAP file."""
    p = Path(path)
    with open(p, "rb") as fh:
        head = fh.read(len(_MAGIC))
    if not head:
        raise NotMcapError(f"{p}: empty file, not an MCAP log")
    if not _MAGIC.startswith(head):
        raise NotMcapError(f"{p}: not an MCAP file (it starts with {head[:8]!r}, an MCAP file with {_MAGIC!r})")


def load_run(path: str | os.PathLike[str], topics: Iterable[str] | None = None, start: int | None = None,
             end: int | None = None, *, workers: int | None = None, executor: str | None = None,
             progress: Progress | None = None) -> Run:
    """Read a run's log; a truncated file yields every message before the cut (``Run.truncated``).

    ``topics``: the topics to decode (default: all); ``run.params``, ``run.missions`` and
    ``run.events`` are filled when ``/params``, ``/mission`` and ``/log`` are among them. ``start``,
    ``end``: only messages with ``start <= log_time_ns < end``. ``workers``, ``executor``: how many
    decode in parallel, and whether ``"processes"`` or ``"threads"`` (default, both unset: the
    available cores when there is more than ``PARALLEL_MIN_BYTES`` to decode, else 1; processes for
    JSON, whose parsing holds the GIL, threads for CDR; ``workers`` alone: processes).
    ``progress(fraction)`` is called from the calling thread as batches complete.
    """
    p = Path(path)
    check_file(p)
    index = read_index(p)
    return load_indexed(p, index, topics, start, end, workers=workers, executor=executor, progress=progress)


def _discover(path: Path, index: LogIndex) -> list[str]:
    """Channels and schemas of a scanned file (they sit inside its chunks); the damaged chunks met."""
    found = discover_channels(str(path), index.chunks, set(index.channels))
    for sid, name, enc, data in found.schemas:
        index.schemas.setdefault(sid, Schema(id=sid, name=name, encoding=enc, data=data))
    for cid, sid, topic, enc in found.channels:
        index.channels.setdefault(cid, Channel(id=cid, schema_id=sid, topic=topic, message_encoding=enc,
                                               metadata={}))
    return found.errors


def load_indexed(path: Path, index: LogIndex, topics: Iterable[str] | None = None, start: int | None = None,
                 end: int | None = None, *, workers: int | None = None, executor: str | None = None,
                 progress: Progress | None = None) -> Run:
    """:func:`load_run` on a file whose index is already read (the GCS keeps it open)."""
    errors: list[str] = []
    if not index.from_summary and not getattr(index, "_discovered", False):
        errors += _discover(path, index)
        index._discovered = True  # type: ignore[attr-defined]
    selected = _select(topics)
    plan = _plan(index, selected, start, end)
    if workers is None and executor is None:
        workers, executor = _default_reading(plan)
    elif workers is None:
        workers = _default_workers(plan)
    executor = executor or "processes"
    asm = _Assembler(plan, start, end)
    undecodable = 0
    for result in _run_batches(path, plan, start, end, workers, executor, progress):
        for cid, parts in result.parts.items():
            for part in parts:
                asm.add(cid, part)
        undecodable += result.undecodable
        errors += result.errors
    topics_out: dict[str, TopicData] = {}
    schemas: dict[str, tuple[str, str, bytes]] = {}
    encodings: dict[str, str] = {}
    for cid, channel in sorted(index.channels.items()):
        schema = index.schemas.get(channel.schema_id)
        if schema is not None:
            schemas[channel.topic] = (schema.name, schema.encoding, bytes(schema.data))
        encodings[channel.topic] = channel.message_encoding
        if cid in plan.specs:
            data = asm.topic(cid, channel, schema)
            if data is not None:
                topics_out[channel.topic] = data
    truncated = not index.complete
    if index.from_summary:
        note = "complete file, read through its index"
    elif truncated:
        n = sum(len(t) for t in topics_out.values())
        note = (f"no valid footer: read linearly, recovered {n} messages from {index.size} bytes"
                + (f" (stopped at: {index.stop})" if index.stop else ""))
    else:
        note = "index unreadable: read linearly to the footer"
    if errors:
        note += f"; {len(errors)} damaged chunk(s) skipped (first: {errors[0]})"
    return _run(path, index, topics_out, schemas, encodings, truncated, note, undecodable + index.loose_messages)


def _run(path: Path, index: LogIndex, topics: dict[str, TopicData], schemas: dict[str, tuple[str, str, bytes]],
         encodings: dict[str, str], truncated: bool, note: str, undecodable: int) -> Run:
    metadata: dict[str, Any] = {}
    end: dict[str, Any] | None = None
    other: dict[str, dict[str, str]] = {}
    for md in index.metadata:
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


def iter_batches(path: str | os.PathLike[str], topics: Iterable[str] | None = None, start: int | None = None,
                 end: int | None = None, *, index: LogIndex | None = None, workers: int | None = None,
                 executor: str = "processes", progress: Progress | None = None) -> Iterator[dict[str, TopicData]]:
    """The log in consecutive pieces (a few chunks each, in file order): topic → its messages in the piece.

    For consumers that go through a run once (replay), so that they work while the next pieces
    are decoded, and never hold the whole run. Same arguments as :func:`load_run`.
    """
    p = Path(path)
    if index is None:
        index = read_index(p)
    if not index.from_summary and not getattr(index, "_discovered", False):
        _discover(p, index)
        index._discovered = True  # type: ignore[attr-defined]
    plan = _plan(index, _select(topics), start, end)
    if workers is None:
        workers = _default_workers(plan)
    for result in _run_batches(p, plan, start, end, workers, executor, progress):
        asm = _Assembler(_Plan([], plan.specs, plan.kinds, plan.cdr), start, end)
        for cid, parts in result.parts.items():
            for part in parts:
                asm.add(cid, part)
        out = {}
        for cid in result.parts:
            channel = index.channels.get(cid)
            if channel is None:
                continue
            data = asm.topic(cid, channel, index.schemas.get(channel.schema_id))
            if data is not None:
                out[channel.topic] = data
        yield out
