"""Log replay: a run's MCAP log as a telemetry source, with play/pause, speed, seek and step.

The log is read once with :func:`autopilot.log.load_run`; :class:`ReplayData` turns it into the
same values the live link produces (plot samples, vehicle state, messages, inspector rows,
parameters, the trajectory), indexed by time since the log's start, so the dashboard cannot tell a
replay from a vehicle. :class:`ReplaySource` runs the playback clock in a worker thread.

Where each value comes from (topics of :mod:`autopilot.vocabulary.topics`):

* ``/controller/tick``: depth (measured), reference, thrust (volts / THR_VMAX), θ̂, σ̂, u_a, u_m,
  u_pid, force, mode, armed: one plot sample per tick;
* ``/log``: the message log; ``/params``: the parameter table in force; ``/mission``: the trajectory;
* ``/mavlink/out`` (vehicle process logs): the inspector and the mission progress (MISSION_CURRENT).
"""

from __future__ import annotations

import bisect
import math
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from autopilot.core.trajectory import Trajectory
from autopilot.log import Run, load_run
from autopilot.vocabulary.modes import Mode
from autopilot.vocabulary.params import PARAMS
from autopilot.vocabulary.topics import TOPIC_MAVLINK_OUT, TOPIC_TICK, TOPIC_TRUTH, LogLevel
from rovgcs import messages as m
from rovgcs.decode import format_field
from rovgcs.source import Playback, TelemetrySource
from rovgcs.state import InspectorRow, LinkHealth, Sample, VehicleState

#: foxglove.LogLevel → MAV_SEVERITY, for the message log's colours.
SEVERITY_OF_LEVEL = {LogLevel.FATAL: 2, LogLevel.ERROR: 3, LogLevel.WARNING: 4, LogLevel.INFO: 6,
                     LogLevel.DEBUG: 7, LogLevel.UNKNOWN: 6}
#: Window over which the inspector's rates are measured in replay, s of log time.
RATE_WINDOW = 2.0
#: Most samples sent after a seek (the whole past, thinned by a stride).
SEEK_SAMPLES = 30_000
PLAYBACK_PERIOD = 0.05
STATUS_PERIOD = 0.25


def _col(run: Run, topic: str, name: str, n: int) -> np.ndarray:
    data = run.topic(topic)
    if name in data.fields:
        return np.asarray(data[name], dtype=float)
    return np.full(n, math.nan)


@dataclass(frozen=True)
class TextEvent:
    t: float
    severity: int
    text: str


class ReplayData:
    """A run's log as time-indexed GCS values (``t`` = seconds since the log's start)."""

    def __init__(self, run: Run) -> None:
        self.run = run
        self.path = run.path
        start = run.start_time_ns
        tick = run.topic(TOPIC_TICK)
        n = len(tick)
        self.t = (tick.log_time_ns - start) / 1e9 if n else np.zeros(0)
        params = run.params.initial or {k: float(s.default) for k, s in PARAMS.items()}
        vmax = float(params.get("THR_VMAX", PARAMS["THR_VMAX"].default))
        self.columns = {
            "depth": _col(run, TOPIC_TICK, "depth_meas", n),
            "reference": _col(run, TOPIC_TICK, "ref", n),
            "reference_rate": _col(run, TOPIC_TICK, "ref_rate", n),
            "thrust1": _col(run, TOPIC_TICK, "volts1", n) / vmax,
            "thrust2": _col(run, TOPIC_TICK, "volts2", n) / vmax,
            "theta_hat": _col(run, TOPIC_TICK, "theta_hat", n),
            "sigma_hat": _col(run, TOPIC_TICK, "sigma_hat", n),
            "u_a": _col(run, TOPIC_TICK, "u_a", n),
            "u_m": _col(run, TOPIC_TICK, "u_m", n),
            "u_pid": _col(run, TOPIC_TICK, "u_pid", n),
            "force": _col(run, TOPIC_TICK, "force", n),
            "mode": _col(run, TOPIC_TICK, "mode", n),
            "armed": _col(run, TOPIC_TICK, "armed", n),
            "roll": _col(run, TOPIC_TICK, "roll", n),
            "pitch": _col(run, TOPIC_TICK, "pitch", n),
        }
        self.events = [TextEvent((e.log_time_ns - start) / 1e9, SEVERITY_OF_LEVEL.get(e.level, 6), e.message)
                       for e in run.events]
        self._event_times = [e.t for e in self.events]
        ends = [float(self.t[-1])] if n else []
        ends += [(int(t.log_time_ns[-1]) - start) / 1e9 for t in run.topics.values() if len(t)]
        self.duration = max([0.0, *ends])
        self._start = start
        self._index_mavlink(run)
        self.waypoints = tuple(run.mission.waypoints) if run.mission is not None else ()
        self.mission_source = run.mission.source if run.mission is not None else ""

    # --- MAVLink traffic of a vehicle process log: the inspector and MISSION_CURRENT ----------

    def _index_mavlink(self, run: Run) -> None:
        out = run.topic(TOPIC_MAVLINK_OUT)
        self._msg_times: dict[str, np.ndarray] = {}
        self._msg_records: dict[str, list[dict[str, Any]]] = {}
        self._mission_t = np.zeros(0)
        self._mission_seq: list[int] = []
        self._mission_total: list[int] = []
        if not len(out):
            return
        times: dict[str, list[float]] = {}
        for t_ns, rec in zip(out.log_time_ns.tolist(), out.records, strict=True):
            name = str(rec.get("msg_type", "?"))
            if name in ("NAMED_VALUE_FLOAT", "NAMED_VALUE_INT"):  # one row per name, as live
                name = f"{name} {(rec.get('fields') or {}).get('name', '')}".rstrip()
            times.setdefault(name, []).append((t_ns - self._start) / 1e9)
            self._msg_records.setdefault(name, []).append(rec.get("fields") or {})
        self._msg_times = {k: np.asarray(v) for k, v in times.items()}
        if "MISSION_CURRENT" in times:
            self._mission_t = self._msg_times["MISSION_CURRENT"]
            recs = self._msg_records["MISSION_CURRENT"]
            self._mission_seq = [int(r.get("seq", 0)) for r in recs]
            self._mission_total = [int(r.get("total", 0) or 0) for r in recs]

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
            recent = count - int(np.searchsorted(times, t - RATE_WINDOW, side="right"))
            fields = tuple((k, format_field(v)) for k, v in self._msg_records[name][count - 1].items())
            rows.append(InspectorRow(name, count, recent / RATE_WINDOW, fields))
        return tuple(rows)

    # --- ticks --------------------------------------------------------------------------------

    def index_at(self, t: float) -> int:
        """Number of ticks at or before ``t``."""
        return int(np.searchsorted(self.t, t, side="right"))

    def samples(self, i0: int, i1: int, stride: int = 1) -> tuple[Sample, ...]:
        c = self.columns
        out = []
        for i in range(i0, i1, max(1, stride)):
            out.append(Sample(float(self.t[i]), float(c["depth"][i]), float(c["reference"][i]),
                              (float(c["thrust1"][i]), float(c["thrust2"][i])), float(c["theta_hat"][i]),
                              float(c["sigma_hat"][i]), float(c["force"][i])))
        return tuple(out)

    def state_at(self, t: float) -> VehicleState:
        s = VehicleState()
        i = self.index_at(t) - 1
        if i < 0:
            return s
        c = self.columns
        s.time = float(self.t[i])
        s.depth = float(c["depth"][i])
        s.reference = float(c["reference"][i])
        if i > 0 and self.t[i] > self.t[i - 1]:
            s.depth_rate = float((c["depth"][i] - c["depth"][i - 1]) / (self.t[i] - self.t[i - 1]))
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
        return s

    def events_between(self, t0: float, t1: float) -> list[TextEvent]:
        """Events with t0 < t ≤ t1."""
        a = bisect.bisect_right(self._event_times, t0)
        b = bisect.bisect_right(self._event_times, t1)
        return self.events[a:b]

    def params_at(self, t: float) -> dict[str, float]:
        return self.run.params.at(self._start + int(t * 1e9))

    # --- the run's metrics ------------------------------------------------------------------

    def metrics(self) -> tuple[tuple[str, str], ...]:
        """What the run achieved, for the dashboard (tracking metrics of the AUTO segment)."""
        rows: list[tuple[str, str]] = [("duration", f"{self.duration:.1f} s"), ("ticks", str(len(self.t)))]
        scenario = self.run.metadata.get("scenario")
        if scenario:
            rows.insert(0, ("scenario", str(scenario)))
        if self.run.truncated:
            rows.append(("file", "truncated (process killed?)"))
        tracking = self.tracking_metrics()
        labels = (("rms_error_m", "rms error", "m"), ("max_error_m", "max |error|", "m"),
                  ("rms_error_ramps_m", "rms error ramps", "m"), ("lag_s", "lag", "s"),
                  ("settling_time_s", "settling time", "s"), ("overshoot_m", "overshoot", "m"),
                  ("holding_thrust_n", "holding thrust", "N"))
        for key, label, unit in labels:
            if key in tracking and math.isfinite(tracking[key]):
                rows.append((label, f"{tracking[key]:.3g} {unit}"))
        return tuple(rows)

    def tracking_metrics(self) -> dict[str, float]:
        """The simulator's metrics (:func:`sim.metrics.compute`) over the ticks flown in AUTO.

        The true depth and thruster forces of ``/sitl/truth`` are used when the log has them, else the
        measured depth and the controller's delivered force. Time is counted from the first AUTO
        tick, when the trajectory starts.
        """
        if not self.waypoints or len(self.t) < 10:
            return {}
        from sim import metrics  # lazy: the metrics are the simulator's, computed the same way

        c = self.columns
        auto = c["mode"] == Mode.AUTO
        if not auto.any():
            return {}
        first = int(np.argmax(auto))
        sel = np.arange(first, len(self.t))[auto[first:]]
        t = self.t[sel] - self.t[first]
        z = c["depth"][sel]
        thrust = c["force"][sel]
        truth = self.run.topic(TOPIC_TRUTH)
        if len(truth) and {"z", "thrust1", "thrust2"} <= set(truth.fields):
            # A simulated run: the true depth and thruster forces, as the simulator measures them.
            tt = (truth.log_time_ns - self._start) / 1e9
            z = np.interp(self.t[sel], tt, np.asarray(truth["z"], dtype=float))
            total = np.asarray(truth["thrust1"], dtype=float) + np.asarray(truth["thrust2"], dtype=float)
            thrust = np.interp(self.t[sel], tt, total)
        ok = np.isfinite(z) & np.isfinite(c["reference"][sel])
        if ok.sum() < 10:
            return {}
        result = metrics.compute(t[ok], c["reference"][sel][ok], c["reference_rate"][sel][ok], z[ok], thrust[ok],
                                 Trajectory(self.waypoints))
        return {k: float(v) for k, v in result.items() if isinstance(v, (int, float))}


class ReplaySource(TelemetrySource, Playback):
    """Plays a :class:`ReplayData` in a worker thread; the UI controls it through :class:`Playback`."""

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

    def step(self, seconds: float) -> None:
        with self._lock:
            self._playing = False
            self._position = min(max(0.0, self._position + seconds), self.duration)
            self._jumped = True

    # --- the worker thread ---------------------------------------------------------------------

    def _run(self) -> None:
        if self._data is None:
            try:
                self._data = ReplayData(load_run(self.path))
            except (OSError, ValueError) as exc:
                self._post(m.VehicleText(math.nan, 3, f"cannot replay {self.path}: {exc}", local=True))
                return
        data = self._data
        self._post(m.LinkChanged(LinkHealth(f"replay {self.path.name}", connected=True)))
        self._post(m.VehicleText(0.0, 6, f"replaying {self.path.name}: {data.run.note}", local=True))
        if data.waypoints:
            self._post(m.MissionResult("log", True, f"trajectory from the log ({data.mission_source})",
                                       data.waypoints))
        metrics = data.metrics()
        shown_to = 0  # ticks already sent
        last_pos = 0.0
        params_version: dict[str, float] | None = None
        next_status = 0.0
        wall = time.monotonic()
        while not self._stop.is_set():
            self._stop.wait(PLAYBACK_PERIOD)
            now = time.monotonic()
            with self._lock:
                if self._playing:
                    self._position = min(self.duration, self._position + self._speed * (now - wall))
                    if self._position >= self.duration:
                        self._playing = False
                pos, jumped, self._jumped = self._position, self._jumped, False
            wall = now
            i = data.index_at(pos)
            if jumped:
                stride = max(1, i // SEEK_SAMPLES)
                self._post(m.TelemetryBatch(data.samples(0, i, stride), data.state_at(pos), reset=True))
                shown_to = i
            elif i > shown_to:
                self._post(m.TelemetryBatch(data.samples(shown_to, i), data.state_at(pos)))
                shown_to = i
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
                self._post(m.PlaybackChanged(pos, data.duration, self._playing, self._speed, metrics))
                if data.has_inspector:
                    self._post(m.InspectorSnapshot(data.inspector_at(pos)))

