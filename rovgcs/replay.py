"""Log replay: a run's MCAP log as a telemetry source, with play/pause, speed, seek and step.

:class:`ReplayData` turns a log into the same values the live link produces (plot samples, vehicle
state, messages, inspector rows, parameters, the trajectory), indexed by time since the log's
start, so the dashboard cannot tell a replay from a vehicle. :class:`ReplaySource` runs the
playback clock in a worker thread.

Opening does not depend on the log's length: :meth:`ReplayData.open` reads the file's summary and
the few small topics (``/params``, ``/mission``, ``/log``), and the ticks are decoded only around
the time shown (a window of chunks, :meth:`ReplayData.window`). The whole run (for whole-run
plots, the inspector's counts and the metrics) is read in the background
(:meth:`ReplayData.load_all`, in worker processes), with its progress in the metrics panel;
until it is in, seeks decode the chunks around the new position.

Where each value comes from (topics of :mod:`autopilot.vocabulary.topics`), the same signals the
vehicle sends live:

* ``/controller/tick``: depth = the observer's depth ẑ (``z_obs``, what LOCAL_POSITION_NED.z
  carries live; the measured depth where the observer has none), rate = the observer's rate
  ŵ (``w_obs``, LOCAL_POSITION_NED.vz), reference, thrust (volts / THR_VMAX), θ̂, σ̂, u_a, u_m,
  u_pid, force, mode, armed: one plot sample per tick;
* ``/log``: the message log; ``/params``: the parameter table in force; ``/mission``: the trajectory;
* ``/mavlink/out`` (vehicle process logs): the inspector and the mission progress (MISSION_CURRENT).
"""

from __future__ import annotations

import bisect
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from autopilot.core.trajectory import Trajectory
from autopilot.log import Run, load_run
from autopilot.log.index import LogIndex, read_index
from autopilot.log.reader import TopicData, check_file, load_indexed
from autopilot.vocabulary.modes import Mode
from autopilot.vocabulary.params import PARAMS
from autopilot.vocabulary.topics import (
    TOPIC_LOG,
    TOPIC_MAVLINK_OUT,
    TOPIC_MISSION,
    TOPIC_PARAMS,
    TOPIC_TICK,
    TOPIC_TRUTH,
    LogLevel,
)
from rovgcs import messages as m
from rovgcs import progress
from rovgcs.decode import apply_sys_status, describe_record, window_rate
from rovgcs.source import Playback, TelemetrySource
from rovgcs.state import InspectorRow, LinkHealth, Sample, VehicleState

#: foxglove.LogLevel → MAV_SEVERITY, for the message log's colours.
SEVERITY_OF_LEVEL = {LogLevel.FATAL: 2, LogLevel.ERROR: 3, LogLevel.WARNING: 4, LogLevel.INFO: 6,
                     LogLevel.DEBUG: 7, LogLevel.UNKNOWN: 6}
#: Window over which the inspector's rates are measured in replay, s of log time.
RATE_WINDOW = 2.0
#: Most samples sent after a seek: the last SEEK_SPAN seconds at full rate, the past before them
#: thinned by a stride (making the samples is most of a seek's cost).
SEEK_SAMPLES = 12_000
#: Seconds of log before the position sent at full rate after a seek.
SEEK_SPAN = 60.0
#: Seconds before the position sent after a seek while the whole run is not read yet (the
#: dashboard's shortest plot window): the chunks of those seconds are decoded for it.
LAZY_SPAN = 30.0
#: Seconds of log decoded ahead of the position while playing (more at high speed).
AHEAD = 10.0
PLAYBACK_PERIOD = 0.05
STATUS_PERIOD = 0.25
#: Seconds at the log's start decoded to find where AUTO began before the whole run is read.
ORIGIN_SPAN = 2.0
#: The small topics read when a log is opened (everything else is read by time window).
HEAD_TOPICS = (TOPIC_PARAMS, TOPIC_MISSION, TOPIC_LOG)
#: What the whole-run load reads.
BODY_TOPICS = (TOPIC_TICK, TOPIC_TRUTH, TOPIC_MAVLINK_OUT)

_TICK_FIELDS = {  # GCS column ← /controller/tick field
    "depth_meas": "depth_meas", "reference": "ref", "reference_rate": "ref_rate", "depth_rate": "w_obs",
    "theta_hat": "theta_hat", "sigma_hat": "sigma_hat", "u_a": "u_a", "u_m": "u_m", "u_pid": "u_pid",
    "force": "force", "mode": "mode", "armed": "armed", "active": "active", "roll": "roll", "pitch": "pitch",
}


class _Cancelled(Exception):
    """The background read was asked to stop."""


def _col(data: TopicData, name: str, n: int) -> np.ndarray:
    if name in data.fields:
        return np.asarray(data[name], dtype=float)
    return np.full(n, math.nan)


@dataclass(frozen=True)
class TextEvent:
    t: float
    severity: int
    text: str


@dataclass
class TickWindow:
    """The ticks of a span of the log: times (s since the start) and the GCS's columns."""

    t0: float  #: span covered (every tick with t0 ≤ t < t1 is here)
    t1: float
    t: np.ndarray
    columns: dict[str, np.ndarray]

    def covers(self, a: float, b: float) -> bool:
        return self.t0 <= a and b <= self.t1


def _columns(tick: TopicData, vmax: float) -> dict[str, np.ndarray]:
    n = len(tick)
    cols = {name: _col(tick, field, n) for name, field in _TICK_FIELDS.items()}
    z_obs = _col(tick, "z_obs", n)
    # Depth as the vehicle reports it live (observer ẑ); the measured depth where ẑ is missing.
    cols["depth"] = np.where(np.isfinite(z_obs), z_obs, cols["depth_meas"])
    cols["thrust1"] = _col(tick, "volts1", n) / vmax
    cols["thrust2"] = _col(tick, "volts2", n) / vmax
    return cols


class ReplayData:
    """A run's log as time-indexed GCS values (``t`` = seconds since the log's start).

    ``ReplayData(run)`` takes a fully read :class:`~autopilot.log.Run`; :meth:`open` reads only the
    file's index and small topics, and the ticks by window (see the module's docstring).
    """

    def __init__(self, run: Run, *, index: LogIndex | None = None) -> None:
        self.run = run
        self.path = run.path
        self._index = index
        self._start = start = run.start_time_ns
        params = run.params.initial or {k: float(s.default) for k, s in PARAMS.items()}
        self._vmax = float(params.get("THR_VMAX", PARAMS["THR_VMAX"].default))
        self.events = [TextEvent((e.log_time_ns - start) / 1e9, SEVERITY_OF_LEVEL.get(e.level, 6), e.message)
                       for e in run.events]
        self._event_times = [e.t for e in self.events]
        self.waypoints = tuple(run.mission.waypoints) if run.mission is not None else ()
        self.mission_source = run.mission.source if run.mission is not None else ""
        self._lock = threading.Lock()
        self._all: TickWindow | None = None
        self._win: TickWindow | None = None
        self._truth: TopicData | None = None
        self._msg_times: dict[str, np.ndarray] = {}
        self._msg_records: dict[str, list[dict[str, Any]]] = {}
        self._mission_t = np.zeros(0)
        self._mission_seq: list[int] = []
        self._mission_total: list[int] = []
        self._mission_state: list[int] = []
        self._status_t = np.zeros(0)
        self._status: list[dict[str, Any]] = []
        #: (first AUTO tick's time, reference then) of a log without MISSION_CURRENT, once known.
        self._auto_origin: tuple[float, float] | None = None
        self._auto_origin_known = False
        self._origin_head_read = False
        self.load_fraction = 0.0  #: share of the whole-run load done (1.0: complete)
        self.load_error = ""  #: why the whole-run load failed, if it did
        self._metrics: tuple[tuple[str, str], ...] | None = None
        #: The loader thread is computing the whole-run metrics: others show that instead of waiting.
        self._metrics_pending = False
        self._loader_thread: threading.Thread | None = None
        if index is None:  # a complete Run: everything is here
            self._set_body(run)
            self.duration = self._duration_of(run)
        else:
            end = index.end_time
            ends = [(end - start) / 1e9] if end is not None else []
            ends += [(int(t.log_time_ns[-1]) - start) / 1e9 for t in run.topics.values() if len(t)]
            self.duration = max([0.0, *ends])

    @classmethod
    def open(cls, path: str | Path) -> ReplayData:
        """The log at ``path``, read through its index: its small topics now, ticks by window."""
        p = Path(path)
        check_file(p)
        index = read_index(p)
        head = load_indexed(p, index, HEAD_TOPICS, workers=1)
        return cls(head, index=index)

    def _duration_of(self, run: Run) -> float:
        ends = [float(self.t[-1])] if len(self.t) else []
        ends += [(int(t.log_time_ns[-1]) - self._start) / 1e9 for t in run.topics.values() if len(t)]
        return max([0.0, *ends])

    # --- the ticks ---------------------------------------------------------------------------

    @property
    def complete(self) -> bool:
        """The whole run is in memory (whole-run plots, metrics and the inspector's counts)."""
        return self._all is not None

    def _set_body(self, run: Run) -> None:
        tick = run.topic(TOPIC_TICK)
        t = (tick.log_time_ns - self._start) / 1e9 if len(tick) else np.zeros(0)
        truth = run.topic(TOPIC_TRUTH)
        self._index_mavlink(run)
        self._truth = truth
        self._all = TickWindow(-math.inf, math.inf, t, _columns(tick, self._vmax))

    def load_all(self, progress: Callable[[float], None] | None = None,
                 cancel: threading.Event | None = None) -> bool:
        """Read the whole run (ticks, truth, MAVLink traffic): whole-run plots and metrics (blocking).

        Returns False when ``cancel`` was set before the end (the replay is closing): nothing changes.
        """
        if self._all is not None or self._index is None:
            self.load_fraction = 1.0
            return True

        def report(fraction: float) -> None:
            if cancel is not None and cancel.is_set():
                raise _Cancelled
            self.load_fraction = min(fraction, 0.999)
            if progress is not None:
                progress(fraction)

        try:
            body = load_indexed(self.path, self._index, BODY_TOPICS, progress=report)
        except _Cancelled:
            return False
        with self._lock:
            self._loader_thread = threading.current_thread()
            self._metrics_pending = True
            self._set_body(body)
            self._win = None
        try:
            # Here, in the loader's thread: an hour's metrics take a third of a second, which the
            # playback thread (seeks, the dashboard's frames) must not wait for.
            self.metrics()
        finally:
            self._metrics_pending = False
        self.load_fraction = 1.0
        if progress is not None:
            progress(1.0)
        return True

    @property
    def t(self) -> np.ndarray:
        """Tick times of the whole run once read (else of the window last decoded)."""
        store = self._all or self._win
        return store.t if store is not None else np.zeros(0)

    @property
    def columns(self) -> dict[str, np.ndarray]:
        store = self._all or self._win
        return store.columns if store is not None else {}

    def window(self, a: float, b: float) -> TickWindow:
        """Ticks covering ``[a, b]`` seconds: the whole run when read, else the chunks around it."""
        with self._lock:
            store = self._all
            if store is not None:
                return store
            win = self._win
            if win is not None and win.covers(a, b):
                return win
            assert self._index is not None
            lo, hi = max(0.0, a), max(a, b)
            start_ns = self._start + int(lo * 1e9)
            end_ns = self._start + int(hi * 1e9) + 1
            run = load_indexed(self.path, self._index, (TOPIC_TICK,), start_ns, end_ns, workers=1)
            tick = run.topic(TOPIC_TICK)
            t = (tick.log_time_ns - self._start) / 1e9 if len(tick) else np.zeros(0)
            self._win = TickWindow(lo if lo > 0.0 else -math.inf, hi, t, _columns(tick, self._vmax))
            return self._win

    def index_at(self, t: float) -> int:
        """Number of ticks at or before ``t`` (of the whole run, or of the window last decoded)."""
        return int(np.searchsorted(self.t, t, side="right"))

    def samples(self, i0: int, i1: int, stride: int = 1) -> tuple[Sample, ...]:
        """Plot samples of ticks ``i0 … i1`` (indices into :attr:`t`)."""
        store = self._all or self._win
        if store is None:
            return ()
        return self._samples(store, i0, i1, stride)

    @staticmethod
    def _samples(store: TickWindow, i0: int, i1: int, stride: int = 1) -> tuple[Sample, ...]:
        c = store.columns
        sl = slice(i0, i1, max(1, stride))
        cols = [store.t[sl].tolist()] + [c[k][sl].tolist() for k in
                                         ("depth", "reference", "thrust1", "thrust2", "theta_hat", "sigma_hat",
                                          "force")]
        return tuple(Sample(t, z, r, (t1, t2), th, sg, f) for t, z, r, t1, t2, th, sg, f in zip(*cols, strict=True))

    def samples_between(self, a: float, b: float, max_samples: int = SEEK_SAMPLES) -> tuple[Sample, ...]:
        """Plot samples of the ticks with ``a < t ≤ b``, thinned by a stride to at most ``max_samples``."""
        store = self.window(a, b)
        i0 = int(np.searchsorted(store.t, a, side="right"))
        i1 = int(np.searchsorted(store.t, b, side="right"))
        stride = max(1, -(-(i1 - i0) // max_samples))
        return self._samples(store, i0, i1, stride)

    def seek_samples(self, t: float) -> tuple[Sample, ...]:
        """The history sent after a jump to ``t``: the last SEEK_SPAN seconds at full rate, and once
        the whole run is read, the rest of the past before them thinned to SEEK_SAMPLES in all."""
        if not self.complete:  # decode as little as the first plot window needs
            return self.samples_between(t - LAZY_SPAN, t)
        recent = self.samples_between(t - SEEK_SPAN, t)
        older = self.samples_between(-math.inf, t - SEEK_SPAN, max(1, SEEK_SAMPLES - len(recent)))
        return older + recent

    def state_at(self, t: float) -> VehicleState:
        """What the dashboard shows at ``t``: the logged values of the last tick at or before it."""
        s = VehicleState()
        store = self.window(max(0.0, t - 1.0), t)
        i = int(np.searchsorted(store.t, t, side="right")) - 1
        if i < 0:
            return s
        c = store.columns
        s.time = float(store.t[i])
        s.depth = float(c["depth"][i])
        s.reference = float(c["reference"][i])
        s.depth_rate = float(c["depth_rate"][i])  # the observer's rate estimate ŵ, as the vehicle sends it
        s.thrust = (float(c["thrust1"][i]), float(c["thrust2"][i]))
        for name in ("theta_hat", "sigma_hat", "u_a", "u_m", "u_pid", "force", "roll", "pitch"):
            setattr(s, name, float(c[name][i]))
        if math.isfinite(c["mode"][i]):
            s.custom_mode = int(c["mode"][i])
        if math.isfinite(c["armed"][i]):
            s.armed = bool(c["armed"][i])
        k = int(np.searchsorted(self._mission_t, t, side="right")) - 1
        if k >= 0:
            s.mission_seq = self._mission_seq[k]
            s.mission_total = self._mission_total[k] or None
            s.mission_state = self._mission_state[k] or None
        elif not self._logs_mavlink and self.waypoints:
            self._derived_progress(s)
        k = int(np.searchsorted(self._status_t, t, side="right")) - 1
        if k >= 0:
            apply_sys_status(s, self._status[k])
        return s

    @property
    def _logs_mavlink(self) -> bool:
        """The log has the vehicle's MAVLink traffic (a vehicle process), known before it is read."""
        if self._index is not None:
            return any(ch.topic == TOPIC_MAVLINK_OUT for ch in self._index.channels.values())
        return len(self.run.topic(TOPIC_MAVLINK_OUT)) > 0

    def _derived_progress(self, s: VehicleState) -> None:
        """A simulator run has no MISSION_CURRENT: the seq the vehicle would report, from the time in
        AUTO (:func:`rovgcs.progress.seq_at`, the same trajectory the vehicle's reference follows)."""
        origin = self.auto_origin()
        if origin is None or not math.isfinite(s.time) or s.time < origin[0]:
            return
        t0, start_depth = origin
        s.mission_seq = progress.seq_at(self.waypoints, s.time - t0, start_depth=start_depth)

    def auto_origin(self) -> tuple[float, float] | None:
        """(time, reference) of the first AUTO tick, where the mission starts; None when there is none
        or (before the whole run is read) it is not in the first chunks of ticks."""
        if self._auto_origin_known:
            return self._auto_origin
        store = self._all
        if store is None:  # decode the log's first seconds once: a simulator run is AUTO from its start
            if self._origin_head_read:
                return None  # not in them: known once the whole run is read
            self._origin_head_read = True
            assert self._index is not None
            with self._lock:
                run = load_indexed(self.path, self._index, (TOPIC_TICK,), self._start,
                                   self._start + int(ORIGIN_SPAN * 1e9), workers=1)
            tick = run.topic(TOPIC_TICK)
            t = (tick.log_time_ns - self._start) / 1e9 if len(tick) else np.zeros(0)
            store = TickWindow(-math.inf, ORIGIN_SPAN, t, _columns(tick, self._vmax))
        auto = np.flatnonzero(store.columns.get("mode", np.zeros(0)) == Mode.AUTO)
        if len(auto):
            i = int(auto[0])
            self._auto_origin = (float(store.t[i]), float(store.columns["reference"][i]))
            self._auto_origin_known = True
        elif self._all is not None:
            self._auto_origin_known = True  # the whole run: never in AUTO
        return self._auto_origin

    # --- MAVLink traffic of a vehicle process log: the inspector and MISSION_CURRENT ----------

    def _index_mavlink(self, run: Run) -> None:
        out = run.topic(TOPIC_MAVLINK_OUT)
        msg_times: dict[str, np.ndarray] = {}
        msg_records: dict[str, list[dict[str, Any]]] = {}
        if len(out):
            times: dict[str, list[float]] = {}
            for t_ns, rec in zip(out.log_time_ns.tolist(), out.records, strict=True):
                name = str(rec.get("msg_type", "?"))
                if name in ("NAMED_VALUE_FLOAT", "NAMED_VALUE_INT"):  # one row per name, as live
                    name = f"{name} {(rec.get('fields') or {}).get('name', '')}".rstrip()
                times.setdefault(name, []).append((t_ns - self._start) / 1e9)
                msg_records.setdefault(name, []).append(rec.get("fields") or {})
            msg_times = {k: np.asarray(v) for k, v in times.items()}
        if "MISSION_CURRENT" in msg_times:
            self._mission_t = msg_times["MISSION_CURRENT"]
            recs = msg_records["MISSION_CURRENT"]
            self._mission_seq = [int(r.get("seq", 0)) for r in recs]
            self._mission_total = [int(r.get("total", 0) or 0) for r in recs]
            self._mission_state = [int(r.get("mission_state", 0) or 0) for r in recs]
        if "SYS_STATUS" in msg_times:
            self._status_t = msg_times["SYS_STATUS"]
            self._status = msg_records["SYS_STATUS"]
        self._msg_records = msg_records
        self._msg_times = msg_times

    @property
    def has_inspector(self) -> bool:
        return bool(self._msg_times)

    def inspector_at(self, t: float) -> tuple[InspectorRow, ...]:
        rows = []
        for name in sorted(self._msg_times):
            times = self._msg_times[name]
            count = int(np.searchsorted(times, t, side="right"))
            if count == 0:
                continue
            first = int(np.searchsorted(times, t - RATE_WINDOW, side="right"))
            # The live inspector's measure (intervals over the window), so both show the same rate.
            rate = window_rate(times[first:count].tolist(), t, RATE_WINDOW)
            fields = describe_record(name, self._msg_records[name][count - 1])
            rows.append(InspectorRow(name, count, rate, fields))
        return tuple(rows)

    def events_between(self, t0: float, t1: float) -> list[TextEvent]:
        """Events with t0 < t ≤ t1."""
        a = bisect.bisect_right(self._event_times, t0)
        b = bisect.bisect_right(self._event_times, t1)
        return self.events[a:b]

    def params_at(self, t: float) -> dict[str, float]:
        return self.run.params.at(self._start + int(t * 1e9))

    # --- the run's metrics ------------------------------------------------------------------

    def metrics(self) -> tuple[tuple[str, str], ...]:
        """What the run achieved, for the dashboard: each figure says over which span and modes.

        Until the whole run is read: its size and the progress of the background load.
        """
        rows: list[tuple[str, str]] = [("duration", f"{self.duration:.1f} s")]
        scenario = self.run.metadata.get("scenario")
        if scenario:
            rows.insert(0, ("scenario", str(scenario)))
        if self.run.truncated:
            rows.append(("file", "truncated (process killed?)"))
        if not self.complete:
            rows.append(("whole-run metrics", f"not available: {self.load_error}" if self.load_error else
                         f"reading the log … {100 * self.load_fraction:3.0f} %"))
            return tuple(rows)
        if self._metrics is not None:
            return self._metrics
        if self._metrics_pending and threading.current_thread() is not self._loader_thread:
            rows.append(("whole-run metrics", "computing …"))
            return tuple(rows)
        rows.append(("ticks", str(len(self.t))))
        errors = self.error_metrics()
        if errors:
            rows.append(("error ẑ − r", "armed, by mode (as flown)"))
            for mode, e in errors.items():
                rows.append((f" {mode}", f"{e['t0']:.1f}–{e['t1']:.1f} s ({e['seconds']:.0f} s)"))
                rows.append(("   max |error|", f"{e['max_abs']:.3g} m at {e['at']:.1f} s"))
                rows.append(("   rms error", f"{e['rms']:.3g} m"))
        tracking = self.tracking_metrics()
        if tracking:
            source = "true depth (SITL)" if self._has_truth() else "ẑ"
            rows.append(("mission (AUTO)", f"{tracking['t0']:.1f}–{tracking['t1']:.1f} s, {source}"))
            labels = (("rms_error_m", "rms error", "m"), ("max_error_m", "max |error|", "m"),
                      ("rms_error_ramps_m", "rms error ramps", "m"), ("lag_s", "lag", "s"),
                      ("settling_time_s", "settling time", "s"), ("overshoot_m", "overshoot", "m"),
                      ("holding_thrust_n", "holding thrust", "N"))
            for key, label, unit in labels:
                if key in tracking and math.isfinite(tracking[key]):
                    rows.append((f"  {label}", f"{tracking[key]:.3g} {unit}"))
        self._metrics = tuple(rows)
        return self._metrics

    def error_metrics(self) -> dict[str, dict[str, float]]:
        """Per flight mode, over the ticks flown armed and active in it: max |ẑ − r| (and when), rms.

        ẑ − r is the error the dashboard shows live (the vehicle's depth report minus its target),
        so these figures are those the operator saw; ``t0``/``t1`` are the first and last tick of the
        mode, ``seconds`` the time flown in it. Empty until the whole run is read.
        """
        store = self._all
        if store is None or len(store.t) == 0:
            return {}
        c = store.columns
        flying = (c["armed"] == 1.0) & (c["active"] != 0.0)
        e = c["depth"] - c["reference"]
        dt = np.diff(store.t, append=store.t[-1])
        out: dict[str, dict[str, float]] = {}
        modes = c["mode"]
        for value in sorted(set(modes[flying & np.isfinite(modes)].tolist())):
            sel = flying & (modes == value) & np.isfinite(e)
            if not sel.any():
                continue
            try:
                name = Mode(int(value)).name
            except ValueError:
                name = f"MODE {int(value)}"
            idx = np.flatnonzero(sel)
            k = idx[int(np.argmax(np.abs(e[idx])))]
            out[name] = {"t0": float(store.t[idx[0]]), "t1": float(store.t[idx[-1]]),
                         "seconds": float(dt[idx].sum()), "max_abs": float(abs(e[k])), "at": float(store.t[k]),
                         "signed": float(e[k]), "rms": float(np.sqrt(np.mean(e[idx] ** 2)))}
        return out

    def _has_truth(self) -> bool:
        truth = self._truth
        return truth is not None and len(truth) > 0 and {"z", "thrust1", "thrust2"} <= set(truth.fields)

    def tracking_metrics(self) -> dict[str, float]:
        """The simulator's metrics (:func:`sim.metrics.compute`) over the ticks flown in AUTO.

        The true depth and thruster forces of ``/sitl/truth`` are used when the log has them, else the
        vehicle's depth ẑ and the controller's delivered force. Time is counted from the first AUTO
        tick, when the trajectory starts; ``t0``/``t1`` give the span (s since the log's start).
        Empty until the whole run is read.
        """
        store = self._all
        if store is None or not self.waypoints or len(store.t) < 10:
            return {}
        from sim import metrics  # lazy: the metrics are the simulator's, computed the same way

        c = store.columns
        auto = c["mode"] == Mode.AUTO
        if not auto.any():
            return {}
        first = int(np.argmax(auto))
        sel = np.arange(first, len(store.t))[auto[first:]]
        t = store.t[sel] - store.t[first]
        z = c["depth"][sel]
        thrust = c["force"][sel]
        if self._has_truth():
            truth = self._truth
            assert truth is not None
            # A simulated run: the true depth and thruster forces, as the simulator measures them.
            tt = (truth.log_time_ns - self._start) / 1e9
            z = np.interp(store.t[sel], tt, np.asarray(truth["z"], dtype=float))
            total = np.asarray(truth["thrust1"], dtype=float) + np.asarray(truth["thrust2"], dtype=float)
            thrust = np.interp(store.t[sel], tt, total)
        ok = np.isfinite(z) & np.isfinite(c["reference"][sel])
        if ok.sum() < 10:
            return {}
        result = metrics.compute(t[ok], c["reference"][sel][ok], c["reference_rate"][sel][ok], z[ok], thrust[ok],
                                 Trajectory(self.waypoints))
        out = {k: float(v) for k, v in result.items() if isinstance(v, (int, float))}
        out["t0"], out["t1"] = float(store.t[sel][0]), float(store.t[sel][-1])
        return out


class ReplaySource(TelemetrySource, Playback):
    """Plays a :class:`ReplayData` in a worker thread; the UI controls it through :class:`Playback`.

    A second thread reads the whole run in the background (:meth:`ReplayData.load_all`); playback
    does not wait for it.
    """

    def __init__(self, path: str | Path, *, speed: float = 1.0, playing: bool = True,
                 data: ReplayData | None = None) -> None:
        super().__init__()
        self.path = Path(path)
        self.description = self.path.name
        self._data = data
        self._lock = threading.Lock()
        self._position = 0.0
        self._speed = speed
        self._playing = playing
        self._jumped = True  # the first batch replaces the history
        self._loader: threading.Thread | None = None
        self._loaded = threading.Event()
        self._load_error = ""
        self._woken = threading.Event()  # a jump: the playback thread answers it now, not at its next period

    # --- Playback (UI thread) ----------------------------------------------------------------

    @property
    def position(self) -> float:
        return self._position

    @property
    def duration(self) -> float:
        return self._data.duration if self._data is not None else 0.0

    @property
    def speed(self) -> float:
        return self._speed

    @property
    def playing(self) -> bool:
        return self._playing

    def set_playing(self, playing: bool) -> None:
        with self._lock:
            if playing and self._position >= self.duration:
                self._position, self._jumped = 0.0, True  # play again from the start
            self._playing = playing

    def set_speed(self, speed: float) -> None:
        with self._lock:
            self._speed = max(0.01, float(speed))

    def seek(self, t: float) -> None:
        with self._lock:
            self._position = min(max(0.0, float(t)), self.duration)
            self._jumped = True
        self._woken.set()

    def step(self, seconds: float) -> None:
        with self._lock:
            self._playing = False
            self._position = min(max(0.0, self._position + seconds), self.duration)
            self._jumped = True
        self._woken.set()

    @property
    def loaded(self) -> bool:
        """The whole run has been read (whole-run plots and metrics are shown)."""
        return self._loaded.is_set()

    def stop(self, timeout: float = 2.0) -> None:
        super().stop(timeout)
        if self._loader is not None:
            self._loader.join(timeout)

    # --- the worker threads ---------------------------------------------------------------------

    def _load_body(self, data: ReplayData) -> None:
        def progress(fraction: float) -> None:
            self._post(m.ReplayLoadProgress(fraction, False))

        try:
            if not data.load_all(progress, cancel=self._stop):
                return  # the replay is closing
        except (OSError, ValueError) as exc:
            self._load_error = data.load_error = f"reading the whole log failed: {exc}"
            self._post(m.VehicleText(math.nan, 4, f"{self.path.name}: {self._load_error}", local=True))
        self._loaded.set()
        self._post(m.ReplayLoadProgress(1.0, True, self._load_error))

    def _run(self) -> None:
        if self._data is None:
            try:
                self._data = ReplayData.open(self.path)
            except (OSError, ValueError) as exc:
                self._post(m.VehicleText(math.nan, 3, f"cannot replay {self.path}: {exc}", local=True))
                return
        data = self._data
        self._post(m.LinkChanged(LinkHealth(f"replay {self.path.name}", connected=True)))
        self._post(m.VehicleText(0.0, 6, f"replaying {self.path.name}: {data.run.note}", local=True))
        if data.waypoints:
            self._post(m.MissionResult("log", True, f"trajectory from the log ({data.mission_source})",
                                       data.waypoints))
        if data.complete:
            self._loaded.set()
        else:
            self._loader = threading.Thread(target=self._load_body, args=(data,), daemon=True,
                                            name=f"replay loader {self.path.name}")
            self._loader.start()
        shown_to = 0.0  # log time up to which samples were sent
        last_pos = -math.inf  # events at the log's very first instant (t = 0) are shown too
        params_version: dict[str, float] | None = None
        next_status = 0.0
        was_complete = data.complete
        wall = time.monotonic()
        while not self._stop.is_set():
            self._woken.wait(PLAYBACK_PERIOD)
            self._woken.clear()
            now = time.monotonic()
            with self._lock:
                if self._playing:
                    self._position = min(self.duration, self._position + self._speed * (now - wall))
                    if self._position >= self.duration:
                        self._playing = False
                pos, jumped, self._jumped = self._position, self._jumped, False
                speed = self._speed
            wall = now
            if data.complete and not was_complete:
                was_complete, jumped = True, True  # the whole past is in: the plots get all of it
            try:
                if jumped:
                    self._post(m.TelemetryBatch(data.seek_samples(pos), data.state_at(pos), reset=True))
                    shown_to = pos
                elif pos > shown_to:
                    if not data.complete:
                        data.window(shown_to, pos + AHEAD * max(1.0, speed))  # decode ahead once
                    self._post(m.TelemetryBatch(data.samples_between(shown_to, pos), data.state_at(pos)))
                    shown_to = pos
            except (OSError, ValueError) as exc:
                self._post(m.VehicleText(math.nan, 3, f"cannot read {self.path.name} at {pos:.1f} s: {exc}",
                                         local=True))
                return
            if pos > last_pos:
                for e in data.events_between(last_pos, pos):
                    self._post(m.VehicleText(e.t, e.severity, e.text))
            last_pos = pos
            params = data.params_at(pos)
            if params and params != params_version:
                params_version = params
                self._post(m.ParamsReceived(dict(params), len(params), len(params), True))
            if now >= next_status or jumped:
                next_status = now + STATUS_PERIOD
                self._post(m.PlaybackChanged(pos, data.duration, self._playing, self._speed, data.metrics()))
                if data.has_inspector:
                    self._post(m.InspectorSnapshot(data.inspector_at(pos)))


__all__ = ["ReplayData", "ReplaySource", "TextEvent", "TickWindow", "load_run"]
