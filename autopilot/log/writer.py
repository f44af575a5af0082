"""``RunLogger``: one MCAP file per run, written off the control loop.

The caller's side of :meth:`RunLogger.log` only checks the topic name, reads the clock and appends
to a bounded queue: it never blocks and never does I/O; when the queue is full the message is
counted as dropped. A writer thread encodes the payloads (JSON, or CDR for the flat numeric 100 Hz
topics: ``autopilot.log.cdr``), writes them in small compressed
chunks and closes a chunk at least every ``flush_interval`` seconds, so that a process killed with
SIGKILL leaves a file whose every message older than about ``flush_interval`` + a poll period is on
disk (the reader recovers them from a file without footer). ``close()`` drains the queue, writes
the ``rov-l1.run_end`` metadata and the MCAP summary and footer.

``threaded=False`` gives the same file with no thread: ``log`` encodes and writes in the caller's
thread. The fast-time simulator uses it, since there the writer thread would only compete for the
GIL (bench/bench_logging.py measures both).

One clock: the log time of every message is integer nanoseconds of wall (epoch) time, taken when
``log`` is called unless the caller passes ``log_time_ns``; simulated time travels in the payload.
"""

from __future__ import annotations

import atexit
import collections
import functools
import logging
import operator
import os
import platform
import subprocess
import sys
import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import IO, Any

from mcap.writer import __version__ as mcap_version

from autopilot import __version__
from autopilot.log import cdr, encoding
from autopilot.log.mcapfile import McapFile
from autopilot.log.payloads import log_record
from autopilot.vocabulary.topics import (
    CDR_MESSAGE_ENCODING,
    METADATA_RUN,
    METADATA_RUN_END,
    TOPIC_LOG,
    TOPICS,
    LogLevel,
    Topic,
)

_log = logging.getLogger(__name__)

#: Where runs are written unless told otherwise: ``./logs`` relative to the working directory.
DEFAULT_LOG_DIR = Path("logs")
#: A chunk is closed when its uncompressed size passes this (or at the flush interval), 1 MiB as
#: the mcap library's writer: a quarter the chunks of 256 kB, so the reader's per-chunk work costs
#: about 30 % less on an hour's SITL log (docs/logs.md); a real-time session's chunks are cut by
#: the flush interval long before.
DEFAULT_CHUNK_SIZE = 1024 * 1024
#: Longest time a written message stays in the open chunk (in memory) before it reaches the file.
DEFAULT_FLUSH_INTERVAL = 0.25
#: Messages the queue may hold before ``log`` starts dropping (about a minute of a 100 Hz run).
DEFAULT_QUEUE_SIZE = 20_000
#: How often the writer thread looks at the queue, seconds.
POLL_INTERVAL = 0.02
#: The writer thread yields the GIL after this many messages, so the control thread waits for it
#: at most one short batch instead of a whole interpreter switch interval (5 ms by default).
_YIELD_EVERY = 16

_COMPRESSION = ("zstd", "lz4", "none")
_TIME_LIMIT = 1 << 64  # MCAP times are unsigned 64-bit
#: Who wrote the file (MCAP header ``library``, metadata ``mcap_library``).
LIBRARY = f"rov-l1/{__version__} (autopilot.log.mcapfile; records of mcap-python/{mcap_version})"


@dataclass
class LoggerStats:
    """What a logger has done so far (``RunLogger.stats``) or in all (``close()``)."""

    written: int = 0  #: messages written to the file
    dropped: int = 0  #: messages refused: queue full, logger closed, or file broken
    errors: int = 0  #: payloads that could not be encoded (not written)
    invalid: int = 0  #: with ``validate=True``: payloads that break their topic's schema (written anyway)
    flushes: int = 0  #: chunks closed by the flush timer or by ``flush()``
    first_error: str | None = None  #: the first encoding, validation or I/O error, for the operator
    per_topic: dict[str, int] = field(default_factory=dict)  #: messages written per topic


def run_file_name(start_time_ns: int, prefix: str = "rov") -> str:
    """``PREFIX-YYYYMMDDTHHMMSSZ.mcap`` for a run starting at ``start_time_ns`` (UTC)."""
    t = datetime.fromtimestamp(start_time_ns / 1e9, tz=UTC)
    return f"{prefix}-{t:%Y%m%dT%H%M%SZ}.mcap"


def _create_file(log_dir: Path, start_time_ns: int, prefix: str) -> tuple[Path, IO[bytes]]:
    """Create the run's file exclusively; runs started in the same second get ``-1``, ``-2``…"""
    log_dir.mkdir(parents=True, exist_ok=True)
    base = run_file_name(start_time_ns, prefix)[: -len(".mcap")]
    for n in range(10_000):
        path = log_dir / (f"{base}.mcap" if n == 0 else f"{base}-{n}.mcap")
        try:
            return path, open(path, "xb")  # closed by RunLogger.close
        except FileExistsError:
            continue
    raise FileExistsError(f"{log_dir}: no free file name for {base}")


@functools.cache
def git_commit() -> tuple[str | None, bool | None]:
    """(commit, dirty) of the source tree this package runs from, or (None, None) if not a checkout."""
    here = Path(__file__).resolve().parent
    try:
        head = subprocess.run(["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True,
                              text=True, timeout=5, check=True).stdout.strip()
        status = subprocess.run(["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no"],
                                capture_output=True, text=True, timeout=5, check=True).stdout
    except (OSError, subprocess.SubprocessError):
        return None, None
    return head or None, bool(status.strip())


def _metadata_strings(values: Mapping[str, Any]) -> dict[str, str]:
    """MCAP metadata holds strings: strings stay, other values are JSON, listed under ``json_keys``."""
    out: dict[str, str] = {}
    json_keys = []
    for key, value in values.items():
        if isinstance(value, str):
            out[key] = value
        else:
            out[key] = encoding.encode(value).decode()
            json_keys.append(key)
    out["json_keys"] = ",".join(json_keys)
    return out


def run_metadata(start_time_ns: int, scenario: str | None = None,
                 plant_params: Mapping[str, Any] | None = None,
                 extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The ``rov-l1.run`` metadata: versions, start, host, scenario, plant parameters, extras."""
    commit, dirty = git_commit()
    md: dict[str, Any] = {
        "package": "rov-l1",
        "package_version": __version__,
        "git_commit": commit or "",
        "git_dirty": dirty if dirty is not None else "",
        "start_time": datetime.fromtimestamp(start_time_ns / 1e9, tz=UTC).isoformat(),
        "start_time_ns": int(start_time_ns),
        "log_time": "integer ns since the Unix epoch (wall clock); sim time is t_sim in the payloads",
        "python": platform.python_version(),
        "platform": platform.platform(),
        "host": platform.node(),
        "pid": os.getpid(),
        "argv": list(sys.argv),
        "mcap_library": LIBRARY,
        "json_encoder": encoding.ENCODER,
        "scenario": scenario or "",
        "plant_params": dict(plant_params) if plant_params is not None else {},
    }
    md.update(extra or {})
    return md


def _encoder(t: Topic) -> Any:
    """``encode(payload) -> bytes`` for a topic: its CDR layout's packer, or JSON."""
    if t.message_encoding == CDR_MESSAGE_ENCODING:
        layout = cdr.layout(t.ros2_definition)
        assert layout is not None, f"{t.name}: the vocabulary's definition is not a flat message"
        return layout.pack
    return encoding.encode


class RunLogger:
    """The MCAP recorder of one run. Use as a context manager, or call :meth:`close`.

    ``log_dir``: directory of the run files (created; default ``./logs``), the name carries the
    start time (``rov-20261214T041500Z.mcap``). ``path`` instead names the file exactly (it must
    not exist). ``scenario``, ``plant_params`` and ``metadata`` go to the ``rov-l1.run`` metadata
    record with the package version and git commit.

    ``threaded`` (default) writes from a thread; ``False`` writes in the caller's thread.
    ``compression``: ``"zstd"`` (default), ``"lz4"`` or ``"none"``. ``fsync=True`` also asks the OS to
    put each flushed chunk on the device (protects against power loss, not needed for SIGKILL).
    ``validate=True`` checks every payload against its topic's schema in the writer (tests).
    """

    def __init__(self, log_dir: str | os.PathLike[str] = DEFAULT_LOG_DIR, *,
                 path: str | os.PathLike[str] | None = None, prefix: str = "rov",
                 scenario: str | None = None, plant_params: Mapping[str, Any] | None = None,
                 metadata: Mapping[str, Any] | None = None, threaded: bool = True,
                 compression: str = "zstd", chunk_size: int = DEFAULT_CHUNK_SIZE,
                 flush_interval: float = DEFAULT_FLUSH_INTERVAL, fsync: bool = False,
                 queue_size: int = DEFAULT_QUEUE_SIZE, validate: bool = False,
                 topics: Mapping[str, Topic] = TOPICS) -> None:
        if compression not in _COMPRESSION:
            raise ValueError(f"compression {compression!r} is not one of {', '.join(_COMPRESSION)}")
        if flush_interval <= 0:
            raise ValueError("flush_interval must be > 0 s")
        self._topics = dict(topics)
        self._encoders = {name: _encoder(t) for name, t in self._topics.items()}
        self.start_time_ns = time.time_ns()
        self._fh: IO[bytes]
        if path is not None:
            p = Path(path)
            p.parent.mkdir(parents=True, exist_ok=True)
            self.path, self._fh = p, open(p, "xb")  # noqa: SIM115 - closed by close()
        else:
            self.path, self._fh = _create_file(Path(log_dir), self.start_time_ns, prefix)
        self._fsync = fsync
        self._flush_interval = float(flush_interval)
        self._queue_size = int(queue_size)
        self._threaded = threaded
        self._stats = LoggerStats()
        self._broken = False
        self._closed = False
        self._pending = False
        self._drop_lock = threading.Lock()
        self._write_lock = threading.Lock()  # sync mode: keeps the MCAP writer single-entry
        self._channels: dict[str, int] = {}
        self._schemas: dict[tuple[str, bytes], int] = {}
        self._validators: dict[str, Any] | None = {} if validate else None

        self._mcap = McapFile(self._fh, chunk_size=chunk_size, compression=compression)
        self._mcap.start(profile="", library=LIBRARY)
        md = run_metadata(self.start_time_ns, scenario, plant_params, metadata)
        self._mcap.add_metadata(METADATA_RUN, _metadata_strings(md))
        self._mcap.flush()  # header and metadata reach the file before the first message
        self._last_flush = time.monotonic()

        self._queue: collections.deque[tuple[str, Any, int]] = collections.deque()
        self._stopping = threading.Event()
        self._thread: threading.Thread | None = None
        if threaded:
            # Daemon, so that interpreter exit is never held up by it; the atexit hook drains it.
            self._thread = threading.Thread(target=self._run, name=f"mcap-writer {self.path.name}",
                                            daemon=True)
            self._thread.start()
        atexit.register(self.close)

    # --- the caller's side ------------------------------------------------------------------------
    def log(self, topic: str, payload: Any, log_time_ns: int | None = None) -> bool:
        """Record ``payload`` on ``topic``; False when it was dropped. Never blocks (threaded mode).

        The payload is handed over: do not change it afterwards (it is encoded later, in the
        writer thread). An unknown topic is a programming error and raises KeyError at once.
        """
        if topic not in self._topics:
            raise KeyError(f"unknown log topic {topic!r}; known topics: {', '.join(self._topics)}")
        if log_time_ns is None:
            log_time_ns = time.time_ns()
        if self._threaded:
            if self._closed or len(self._queue) >= self._queue_size:
                self._drop()
                return False
            self._queue.append((topic, payload, log_time_ns))
            return True
        with self._write_lock:
            if self._closed or self._broken:
                self._drop()
                return False
            self._write(topic, payload, log_time_ns)
            now = time.monotonic()
            if now - self._last_flush >= self._flush_interval:
                self._flush(now)
        return True

    def event(self, message: str, level: LogLevel | int = LogLevel.INFO, name: str = "autopilot",
              log_time_ns: int | None = None) -> bool:
        """Record an event on ``/log`` (foxglove.Log), stamped with its log time."""
        t = time.time_ns() if log_time_ns is None else log_time_ns
        return self.log(TOPIC_LOG, log_record(message, level, name, time_ns=t), t)

    @property
    def stats(self) -> LoggerStats:
        """A snapshot of the counters."""
        s = self._stats
        # Messages per topic are the file's own per-channel counts (one count per message, not two).
        per_topic = {topic: self._mcap.count(cid) for topic, cid in list(self._channels.items())}
        return LoggerStats(sum(per_topic.values()), s.dropped, s.errors, s.invalid, s.flushes, s.first_error,
                           {t: n for t, n in per_topic.items() if n})

    @property
    def queued(self) -> int:
        """Messages waiting for the writer thread."""
        return len(self._queue)

    def _drop(self) -> None:
        with self._drop_lock:  # rare path; the lock makes counts from several threads exact
            self._stats.dropped += 1

    # --- the writer's side ------------------------------------------------------------------------
    def _run(self) -> None:
        queue, popleft = self._queue, self._queue.popleft
        while True:
            n = 0
            while queue:
                try:
                    self._write(*popleft())
                except Exception as exc:  # a bug must not silently stop the recorder thread
                    self._broken = True
                    self._error(f"writer failed, logging stops: {exc!r}")
                n += 1
                if n % _YIELD_EVERY == 0:
                    time.sleep(0)  # release the GIL: a control tick waiting for it runs now
            now = time.monotonic()
            if now - self._last_flush >= self._flush_interval:
                self._flush(now)
            if self._stopping.is_set() and not queue:
                return
            self._stopping.wait(POLL_INTERVAL)

    def _error(self, text: str) -> None:
        self._stats.errors += 1
        if self._stats.first_error is None:
            self._stats.first_error = text
            _log.warning("%s: %s", self.path, text)

    def _write(self, topic: str, payload: Any, log_time_ns: int) -> None:
        # The hot path of every message: encode, check the stamp, append to the open chunk.
        if self._broken:
            self._drop()
            return
        try:
            data = self._encoders[topic](payload)
        except (TypeError, ValueError, OverflowError) as exc:
            self._error(f"{topic}: payload not encodable: {exc}")
            return
        # Checked here, not by the caller: a bad stamp must not corrupt the chunk mid-record.
        if type(log_time_ns) is not int or not 0 <= log_time_ns < _TIME_LIMIT:
            try:
                log_time_ns = operator.index(log_time_ns)
            except TypeError:
                log_time_ns = -1
            if not 0 <= log_time_ns < _TIME_LIMIT:
                self._error(f"{topic}: log time must be an integer of ns in [0, 2**64)")
                return
        if self._validators is not None:
            self._check(topic, payload)
        try:
            self._mcap.add_message(self._channels.get(topic) or self._register(topic), log_time_ns, data)
        except OSError as exc:
            self._io_failed(exc)
            return
        self._pending = True

    def _register(self, topic: str) -> int:
        t = self._topics[topic]
        key = (t.schema_name, t.schema_bytes)
        schema_id = self._schemas.get(key)
        if schema_id is None:
            schema_id = self._schemas[key] = self._mcap.register_schema(
                t.schema_name, t.schema_encoding, t.schema_bytes)
        channel = self._mcap.register_channel(topic, t.message_encoding, schema_id)
        self._channels = {**self._channels, topic: channel}  # replaced, not mutated: stats() reads it
        return channel

    def _check(self, topic: str, payload: Any) -> None:
        import jsonschema  # only with validate=True

        assert self._validators is not None
        validator = self._validators.get(topic)
        if validator is None:
            schema = self._topics[topic].schema
            validator = self._validators[topic] = jsonschema.validators.validator_for(schema)(schema)
        # The payload as JSON would carry it (numpy values made Python ones, NaN null), whatever the encoding.
        error = jsonschema.exceptions.best_match(validator.iter_errors(encoding.decode(encoding.encode(payload))))
        if error is not None:
            self._stats.invalid += 1
            if self._stats.first_error is None:
                self._stats.first_error = f"{topic}: {error.message}"
                _log.warning("%s: invalid %s message: %s", self.path, topic, error.message)

    def _flush(self, now: float) -> None:
        self._last_flush = now
        if not self._pending or self._broken:
            return
        try:
            self._mcap.flush(fsync=self._fsync)  # closes the chunk and hands it to the OS: it survives SIGKILL
        except OSError as exc:
            self._io_failed(exc)
            return
        self._pending = False
        self._stats.flushes += 1

    def _io_failed(self, exc: OSError) -> None:
        self._broken = True
        self._error(f"writing {self.path} failed, logging stops: {exc}")

    # --- end of the run --------------------------------------------------------------------------
    def flush(self) -> None:
        """Write everything logged so far to the file now (sync mode, or after the queue drains)."""
        if self._threaded:
            deadline = time.monotonic() + 5.0
            while self._queue and time.monotonic() < deadline and not self._closed:
                time.sleep(POLL_INTERVAL / 4)
            self._last_flush = 0.0  # the writer thread flushes at its next look
            while self._pending and time.monotonic() < deadline and not self._closed:
                time.sleep(POLL_INTERVAL / 4)
            return
        with self._write_lock:
            if not self._closed:
                self._flush(time.monotonic())

    def close(self) -> LoggerStats:
        """Drain the queue, write the run-end metadata, summary and footer; return the stats."""
        with self._write_lock:
            if self._closed:
                return self.stats
            self._closed = True
        atexit.unregister(self.close)
        if self._thread is not None:
            self._stopping.set()
            self._thread.join()
            while self._queue:  # appended by a racing log() after the thread's last look
                self._queue.popleft()
                self._drop()
        s = self.stats
        try:
            if not self._broken:
                end_ns = time.time_ns()
                self._mcap.add_metadata(METADATA_RUN_END, _metadata_strings({
                    "end_time_ns": end_ns,
                    "duration_s": (end_ns - self.start_time_ns) / 1e9,
                    "written": s.written, "dropped": s.dropped, "errors": s.errors,
                    "per_topic": dict(s.per_topic),
                }))
                self._mcap.finish(fsync=self._fsync)
        except OSError as exc:
            self._io_failed(exc)
        finally:
            self._fh.close()
        return self.stats

    def __enter__(self) -> RunLogger:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
