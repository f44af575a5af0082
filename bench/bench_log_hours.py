"""Vehicle logs of hours (issue 11): memory of the writer over a 4-hour session, and its log's opening.

    python bench/bench_log_hours.py [--hours 4] [--quick] [--realtime 90] [--rounds 3] [--dir DIR] [--keep]

A vehicle session (``rov-autopilot`` at 100 Hz, one ground station) is written through the real
threaded :class:`~autopilot.log.writer.RunLogger` with the vehicle's settings (chunk size 1 MiB,
flush interval 0.25 s, zstd), the message mix of a real session:

* ``/controller/tick`` at 100 Hz (``tick_record`` of ``ControlInputs``/``ControlOutputs``; the
  values are synthesized smooth signals at full float precision, not a controller run);
* ``/mavlink/out``: the vehicle's own telemetry (``autopilot.vehicle.telemetry`` builders, paced by
  the vehicle's ``TelemetryScheduler`` at ``DEFAULT_RATES``: ~107 frames/s), packed by the link's
  ``Encoder`` and logged with ``mavlink_record`` and the frame, as ``Link.send`` does;
* ``/mavlink/in``: the ground station's HEARTBEAT at 1 Hz, and the commands below;
* ``/link`` at 1 Hz; every 5 minutes a mode change (COMMAND_LONG in, COMMAND_ACK, HEARTBEAT and
  STATUSTEXT out, a ``/log`` event); every 20 minutes a PARAM_SET (PARAM_VALUE out, ``/params``).

Sections (each in a fresh process):

1. the accelerated session: log times advance as in real time (``log_time_ns=``), but messages are
   produced as fast as the writer takes them. The chunks are cut as in real time: the writer closes
   a chunk at 0.25 s of *wall* time, so here ``RunLogger.flush()`` is called after every 0.25 s of
   log time (the real session cuts at the first 20 ms poll after 0.25 s, i.e. slightly fewer
   chunks: section 2 measures its rate). ``flush()`` waits for the writer thread's next poll, so
   the bench sets the writer module's ``POLL_INTERVAL`` to 1 ms in its own process (that constant
   only sets how often the writer thread looks at its queue; nothing else of the writer changes).
   Resident memory (VmRSS), the writer's serialized Chunk Index bytes and the interpreter's
   allocated blocks are sampled every 15 minutes of log time; the growth per hour is a least-squares
   slope from the first sample on, split into the Chunk Index records (which the summary needs) and
   the rest;
2. a real-time session of ``--realtime`` seconds: the same messages paced by the clock, log times
   taken by the logger, the writer's own flush timer; its memory growth and chunks per second;
3. opening: the finished long log and a one-minute log written the same way, in fresh processes, in
   interleaved rounds: ``rovgcs replay``'s data path from nothing (imports included) to the first
   telemetry batch (``ReplayData.open`` + ``ReplaySource``, as bench_logs.py section 3), with
   ``read_index`` and ``ReplayData.open`` alone; then ``load_run(topics=["/params"])`` and a 30 s
   window in the middle (``start=``, ``end=``) of each;
4. reading the whole long log (fresh process): decompressing every chunk, ``load_run`` of the
   ticks (the small chunks decoded in groups, and one by one as before), and of everything.

``--quick``: half an hour, 30 s of real time, 2 rounds. The logs are written to a temporary
directory (or ``--dir``) and deleted at the end unless ``--keep``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

PY = sys.executable
ENV = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}

LINK = "udpout:127.0.0.1:14550"
RATE_HZ = 100
TICK_NS = 10_000_000
CUT_NS = 250_000_000  # the writer's flush interval (DEFAULT_FLUSH_INTERVAL), in log time
SAMPLE_S = 15 * 60  # memory sample period, log time
MODE_PERIOD_S = 5 * 60
PARAM_PERIOD_S = 20 * 60


def rss() -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS"):
                return int(line.split()[1]) * 1024
    return 0


def peak_rss() -> int:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


class Session:
    """The messages a vehicle session logs, tick by tick (see the module docstring)."""

    def __init__(self, logger: Any, start_ns: int) -> None:
        from autopilot.mavlink.telemetry import DEFAULT_RATES, TelemetryScheduler
        from autopilot.mavlink.wire import Encoder, mav
        from autopilot.vehicle import telemetry
        from autopilot.vocabulary.params import PARAMS

        self.mav, self.telemetry = mav, telemetry
        self.log = logger.log
        self.logger = logger
        self.start_ns = start_ns
        self.sched = TelemetryScheduler(DEFAULT_RATES, max_rate_hz=50.0)
        self.out = Encoder(1, mav.MAV_COMP_ID_AUTOPILOT1)
        self.gcs = Encoder(255, mav.MAV_COMP_ID_MISSIONPLANNER)
        self.snap = telemetry.Snapshot(sensor_healthy=True, prearm_ok=True, temperature=14.5)
        self.params = {name: float(spec.default) for name, spec in PARAMS.items()}
        self.params_version = 0
        self.mode = 19  # MANUAL
        self.armed = False
        self.packets_in = self.packets_out = self.bytes_in = self.bytes_out = 0
        from autopilot.log.payloads import mission_record, params_record

        self.log("/params", params_record(self.params, 0, None, "defaults"), start_ns)
        self.log("/mission", mission_record((), (), "none: no mission at start"), start_ns)
        logger.event("vehicle up: sysid 1, loop 100 Hz, params from defaults", log_time_ns=start_ns)

    def _send(self, msgs: list[Any], now_ns: int) -> None:
        from autopilot.log.payloads import mavlink_record

        unix = now_ns / 1e9
        for m in msgs:
            frame = self.out.pack(m, unix)
            self.packets_out += 1
            self.bytes_out += len(frame)
            self.log("/mavlink/out", mavlink_record(m, LINK, frame), now_ns)

    def _receive(self, m: Any, now_ns: int) -> None:
        from autopilot.log.payloads import mavlink_record

        frame = self.gcs.pack(m, now_ns / 1e9)  # as the ground station put it on the wire
        self.packets_in += 1
        self.bytes_in += len(frame)
        self.log("/mavlink/in", mavlink_record(m, LINK), now_ns)

    def tick(self, k: int, now_ns: int) -> None:
        from autopilot.core.controller import ControlInputs, ControlOutputs
        from autopilot.log.payloads import tick_record

        t = k / RATE_HZ
        # Smooth signals at full precision: the JSON of a float is as long as the controller's.
        z = 2.0 + 1.5 * math.sin(t / 60.0) + 0.003 * math.sin(7.1 * t)
        r = 2.0 + 1.5 * math.sin((t + 0.4) / 60.0)
        w = 0.025 * math.cos(t / 60.0)
        f = 3.0 * (r - z) + 0.2 * math.sin(1.3 * t)
        v = max(-12.0, min(12.0, f / 0.9))
        inp = ControlInputs(z + 0.001 * math.sin(91.0 * t), r, w, 0.01 * math.sin(0.7 * t),
                            0.02 * math.cos(0.5 * t), self.armed)
        out = ControlOutputs(v, v, f, f, 0, 0.1 * f, -0.05 * f, 0.9 * f, 0.31 + 0.01 * math.sin(t / 30.0),
                             -0.2 * f, z - 0.0004, w * 1.01, z + 0.0002, w)
        self.log("/controller/tick", tick_record(k, t, 0.01, inp, out, mode=self.mode, armed=self.armed,
                                                 params_version=self.params_version), now_ns)
        s = self.snap
        s.time_boot_ms = k * 10
        s.depth, s.depth_rate, s.depth_meas, s.ref = z, w, inp.depth, r
        s.pressure = 101325.0 + 1025.0 * 9.80665 * inp.depth
        s.volts1 = s.volts2 = v
        s.force, s.theta_hat, s.sigma_hat, s.u_a, s.u_m, s.u_pid = f, out.theta_hat, out.sigma_hat, \
            out.u_a, out.u_m, out.u_pid
        s.load = 0.12 + 0.01 * math.sin(t)
        mav = self.mav
        now = now_ns / 1e9
        msgs = []
        for msg_id in self.sched.due(now):
            msgs.extend(self.telemetry.build(msg_id, s))
        self._send(msgs, now_ns)
        if k % RATE_HZ == 0:  # once a second: the GCS heartbeat, the link statistics
            self._receive(mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0,
                                                        mav.MAV_STATE_ACTIVE, 3), now_ns)
            self.log("/link", {"link": LINK, "packets_in": self.packets_in, "packets_out": self.packets_out,
                               "bytes_in": self.bytes_in, "bytes_out": self.bytes_out, "malformed": 0,
                               "lost": 0, "faults": 0, "gcs_heartbeat_age": 0.01 * (k % 97)}, now_ns)
            sec = k // RATE_HZ
            if sec and sec % MODE_PERIOD_S == 0:
                self._mode_change(now_ns)
            if sec and sec % PARAM_PERIOD_S == 0:
                self._param_change(now_ns)

    def _mode_change(self, now_ns: int) -> None:
        from autopilot.vocabulary.modes import Mode

        mav = self.mav
        new = Mode.ALT_HOLD if self.mode == int(Mode.MANUAL) else Mode.MANUAL
        self._receive(mav.MAVLink_command_long_message(1, 1, mav.MAV_CMD_DO_SET_MODE, 0,
                                                       mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, int(new),
                                                       0, 0, 0, 0, 0), now_ns)
        previous, self.mode = Mode(self.mode), int(new)
        self.armed = True
        self.snap.mode, self.snap.armed = new, True
        self._send([mav.MAVLink_command_ack_message(mav.MAV_CMD_DO_SET_MODE, mav.MAV_RESULT_ACCEPTED, 0, 0, 255,
                                                    mav.MAV_COMP_ID_MISSIONPLANNER),
                    self.telemetry.heartbeat(self.snap),
                    mav.MAVLink_statustext_message(mav.MAV_SEVERITY_INFO, f"mode {new.name}".encode(), 0, 0)],
                   now_ns)
        self.logger.event(f"mode {previous.name} -> {new.name}", log_time_ns=now_ns)

    def _param_change(self, now_ns: int) -> None:
        from autopilot.log.payloads import params_record

        mav = self.mav
        name = "L1_WC"  # the filter bandwidth: a typical tuning change
        value = self.params[name] * (1.05 if self.params_version % 2 == 0 else 1 / 1.05)
        self._receive(mav.MAVLink_param_set_message(1, 1, name.encode(), value, mav.MAV_PARAM_TYPE_REAL32), now_ns)
        self.params[name] = value
        self.params_version += 1
        self._send([mav.MAVLink_param_value_message(name.encode(), value, mav.MAV_PARAM_TYPE_REAL32,
                                                    len(self.params), 0)], now_ns)
        self.log("/params", params_record(self.params, self.params_version, [name], "mavlink:255/190"), now_ns)


def writer_figures(logger: Any) -> dict[str, int]:
    m = logger._mcap  # the writer's own state: what it keeps for the summary
    return {"chunk_index_bytes": m.chunk_index_bytes, "chunks": m._chunk_count,
            "metadata_indexes": len(m._metadata_indexes)}


def accelerated(path: Path, seconds: float) -> dict[str, Any]:
    """Section 1 (in its own process): the session written as fast as the writer takes it."""
    from autopilot.log import writer

    writer.POLL_INTERVAL = 0.001  # flush() waits for the writer thread's next poll (see the docstring)
    logger = writer.RunLogger(path=path, scenario="sitl", threaded=True,
                              metadata={"process": "rov-autopilot", "rate_hz": RATE_HZ, "sysid": 1,
                                        "bench": "bench_log_hours (accelerated)"})
    assert logger._flush_interval == writer.DEFAULT_FLUSH_INTERVAL
    start_ns = logger.start_time_ns
    session = Session(logger, start_ns)
    ticks = round(seconds * RATE_HZ)
    per_sample = SAMPLE_S * RATE_HZ
    samples = []
    t0 = time.perf_counter()
    next_cut = start_ns + CUT_NS
    tick = session.tick
    for k in range(ticks):
        now_ns = start_ns + k * TICK_NS
        if now_ns >= next_cut:
            logger.flush()  # everything up to the cut is in a closed chunk, nothing after it
            next_cut += CUT_NS
        tick(k, now_ns)
        if (k + 1) % per_sample == 0 or k + 1 == ticks:
            logger.flush()
            samples.append({"log_s": (k + 1) / RATE_HZ, "wall_s": time.perf_counter() - t0, "rss": rss(),
                            "blocks": sys.getallocatedblocks(), "queued": logger.queued,
                            **writer_figures(logger)})
    before_close = rss()
    stats = logger.close()
    wall = time.perf_counter() - t0
    return {"samples": samples, "wall_s": wall, "written": stats.written, "dropped": stats.dropped,
            "errors": stats.errors, "flushes": stats.flushes, "rss_before_close": before_close,
            "rss_after_close": rss(), "peak_rss": peak_rss(), "size": path.stat().st_size}


def realtime(path: Path, seconds: float) -> dict[str, Any]:
    """Section 2 (in its own process): the same session paced by the clock, the writer as in a vehicle."""
    from autopilot.log.writer import RunLogger

    logger = RunLogger(path=path, scenario="sitl", threaded=True,
                       metadata={"process": "rov-autopilot", "rate_hz": RATE_HZ, "sysid": 1,
                                 "bench": "bench_log_hours (real time)"})
    session = Session(logger, time.time_ns())
    ticks = round(seconds * RATE_HZ)
    samples = []
    late = 0
    t0 = time.monotonic()
    for k in range(ticks):
        due = t0 + k / RATE_HZ
        lag = due - time.monotonic()
        if lag > 0:
            time.sleep(lag)
        elif lag < -0.01:
            late += 1
        session.tick(k, time.time_ns())
        if (k + 1) % (10 * RATE_HZ) == 0:
            samples.append({"log_s": (k + 1) / RATE_HZ, "rss": rss(), "blocks": sys.getallocatedblocks(),
                            "queued": logger.queued, **writer_figures(logger)})
    elapsed = time.monotonic() - t0
    chunks = logger._mcap._chunk_count
    stats = logger.close()
    return {"samples": samples, "elapsed_s": elapsed, "chunks": chunks, "written": stats.written,
            "dropped": stats.dropped, "late_ticks": late, "size": path.stat().st_size}


def slope_per_hour(xs_s: list[float], ys: list[float]) -> float:
    """Least-squares slope of ys over xs (seconds), per hour."""
    n = len(xs_s)
    if n < 2:
        return float("nan")
    mx, my = sum(xs_s) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs_s)
    return 3600.0 * sum((x - mx) * (y - my) for x, y in zip(xs_s, ys, strict=True)) / sxx if sxx else float("nan")


_OPEN_CHILD = r"""
import json, sys, time
t0 = time.perf_counter()
sys.path.insert(0, sys.argv[2])
from rovgcs.replay import ReplayData, ReplaySource
from autopilot.log.index import read_index
from bench.bench_logs import Collector
t_import = time.perf_counter() - t0
to = time.perf_counter()
data = ReplayData.open(sys.argv[1])
t_open = time.perf_counter() - to
source = ReplaySource(sys.argv[1], playing=False, data=data)
sink = Collector()
ts = time.perf_counter()
source.start(sink)
try:
    tb = sink.wait_batch(0, lambda b: True)
finally:
    source.stop()
ti = time.perf_counter(); read_index(sys.argv[1]); t_index = time.perf_counter() - ti
print(json.dumps({"import_s": t_import, "index_s": t_index, "open_s": t_open, "batch_s": tb - ts,
                  "first_frame_s": tb - t0}))
"""

_READ_CHILD = r"""
import json, sys, time
sys.path.insert(0, sys.argv[2])
from autopilot.log import load_run
from autopilot.log.index import read_index
index = read_index(sys.argv[1])
mid = (index.start_time + index.end_time) // 2
out = {"params_s": [], "window_s": [], "params": 0, "window_ticks": 0}
for _ in range(3):
    t = time.perf_counter(); run = load_run(sys.argv[1], topics=["/params"])
    out["params_s"].append(time.perf_counter() - t)
    out["params"] = len(run.topic("/params"))
    t = time.perf_counter(); run = load_run(sys.argv[1], start=mid - 15 * 10**9, end=mid + 15 * 10**9)
    out["window_s"].append(time.perf_counter() - t)
    out["window_ticks"] = len(run.topic("/controller/tick"))
print(json.dumps(out))
"""


_WHOLE_CHILD = r"""
import json, os, sys, time
sys.path.insert(0, sys.argv[2])
from autopilot.log import chunks, load_run
from autopilot.log.index import read_index
index = read_index(sys.argv[1])
fd = os.open(sys.argv[1], os.O_RDONLY)
t = time.perf_counter()
for info in index.chunks:
    chunks.read_chunk(fd, info)
out = {"decompress_s": time.perf_counter() - t, "chunks": len(index.chunks)}
t = time.perf_counter(); load_run(sys.argv[1], topics=["/controller/tick"]); out["ticks_s"] = time.perf_counter() - t
grouped_below, chunks.GROUP_CHUNKS_BELOW = chunks.GROUP_CHUNKS_BELOW, 0
t = time.perf_counter(); load_run(sys.argv[1], topics=["/controller/tick"])
out["ticks_alone_s"] = time.perf_counter() - t
chunks.GROUP_CHUNKS_BELOW = grouped_below
t = time.perf_counter(); load_run(sys.argv[1]); out["whole_s"] = time.perf_counter() - t
print(json.dumps(out))
"""


def child(code: str, path: Path) -> dict[str, Any]:
    out = subprocess.run([PY, "-c", code, str(path), str(ROOT)], env=ENV, check=True, capture_output=True,
                         text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def own(section: str, path: Path, seconds: float) -> dict[str, Any]:
    """Run a writing section in a fresh process (its memory is then the section's alone)."""
    out = subprocess.run([PY, __file__, "--child", section, "--path", str(path), "--seconds", str(seconds)],
                         env=ENV, check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def mb(n: float) -> str:
    return f"{n / 1e6:.2f} MB"


def report_accelerated(name: str, r: dict[str, Any]) -> None:
    s = r["samples"]
    last = s[-1]
    print(f"   {name}: {last['log_s'] / 3600:.2f} h of log in {r['wall_s']:.0f} s wall "
          f"({last['log_s'] / r['wall_s']:.0f}x real time), {r['written']} messages "
          f"({r['written'] / last['log_s']:.0f}/s of log time), {last['chunks']} chunks "
          f"({last['chunks'] / last['log_s']:.2f}/s), {r['size'] / 1e6:.1f} MB; dropped {r['dropped']}, "
          f"errors {r['errors']}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--hours", type=float, default=4.0, help="length of the long session (log time)")
    ap.add_argument("--quick", action="store_true", help="half an hour, 30 s of real time, 2 rounds")
    ap.add_argument("--realtime", type=float, default=90.0, help="seconds of the real-time session")
    ap.add_argument("--rounds", type=int, default=3, help="interleaved rounds of the opening figures")
    ap.add_argument("--dir", type=Path, default=None, help="where the logs go (default: a temporary directory)")
    ap.add_argument("--keep", action="store_true", help="keep the logs")
    ap.add_argument("--child", choices=("accelerated", "realtime"), help=argparse.SUPPRESS)
    ap.add_argument("--path", type=Path, help=argparse.SUPPRESS)
    ap.add_argument("--seconds", type=float, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        fn = accelerated if args.child == "accelerated" else realtime
        print(json.dumps(fn(args.path, args.seconds)))
        return 0
    if args.quick:
        args.hours, args.realtime, args.rounds = 0.5, 30.0, 2
    out = args.dir if args.dir is not None else Path(tempfile.mkdtemp(prefix="rov-l1-bench-hours-"))
    out.mkdir(parents=True, exist_ok=True)
    long_log, minute_log, rt_log = out / "hours.mcap", out / "minute.mcap", out / "realtime.mcap"
    for p in (long_log, minute_log, rt_log):
        p.unlink(missing_ok=True)
    try:
        run(args, long_log, minute_log, rt_log)
    finally:
        if not args.keep:
            for p in (long_log, minute_log, rt_log):
                p.unlink(missing_ok=True)
            if args.dir is None:
                shutil.rmtree(out, ignore_errors=True)
        else:
            print(f"\nlogs kept in {out}")
    return 0


def run(args: Any, long_log: Path, minute_log: Path, rt_log: Path) -> None:
    seconds = args.hours * 3600.0
    print(f"1. a {args.hours:g} h vehicle session written through the threaded RunLogger (vehicle defaults: "
          "1 MiB chunks, 0.25 s flush, zstd). Log times advance as in real time; the messages are produced as "
          "fast as the writer takes them (not in real time). Chunks are cut as in real time by "
          "RunLogger.flush() after every 0.25 s of log time (writer POLL_INTERVAL set to 1 ms in that process "
          "so that flush() need not wait 20 ms for the writer thread's poll).", flush=True)
    acc = own("accelerated", long_log, seconds)
    report_accelerated("long", acc)
    s = acc["samples"]
    print("   memory every 15 min of log time (fresh process; VmRSS, the writer's serialized Chunk Index "
          "records, Python allocated blocks):")
    print("     log time   wall    VmRSS      Chunk Index   chunks   blocks")
    for x in s:
        print(f"     {x['log_s'] / 60:6.0f} min {x['wall_s']:5.0f} s {mb(x['rss']):>10} "
              f"{mb(x['chunk_index_bytes']):>12} {x['chunks']:8d} {x['blocks']:8d}")
    xs = [x["log_s"] for x in s]
    g_rss = slope_per_hour(xs, [x["rss"] for x in s])
    g_ci = slope_per_hour(xs, [x["chunk_index_bytes"] for x in s])
    g_blocks = slope_per_hour(xs, [x["blocks"] for x in s])
    per_chunk = s[-1]["chunk_index_bytes"] / s[-1]["chunks"]
    print(f"   growth per hour (least squares over the samples): VmRSS {mb(g_rss)}/h = Chunk Index records "
          f"{mb(g_ci)}/h ({per_chunk:.0f} B per chunk, needed for the summary) + the rest {mb(g_rss - g_ci)}/h; "
          f"Python allocated blocks {g_blocks:+.0f}/h")
    print(f"   VmRSS at the first sample {mb(s[0]['rss'])}, at the end {mb(acc['rss_before_close'])}; peak "
          f"(close writes the summary) {mb(acc['peak_rss'])}")
    minute = own("accelerated", minute_log, 60.0)
    report_accelerated("one minute, written the same way", minute)

    if args.realtime > 0:
        section_realtime(args, rt_log, s, g_rss, g_ci)
    section_opening(args, long_log, minute_log)


def section_realtime(args: argparse.Namespace, rt_log: Path, s: list[dict[str, Any]], g_rss: float,
                     g_ci: float) -> None:
    print(f"\n2. a real-time session of {args.realtime:g} s (paced by the clock, log times from the logger, "
          "the writer's own 0.25 s flush timer), fresh process", flush=True)
    rt = own("realtime", rt_log, args.realtime)
    rs = rt["samples"]
    xs = [x["log_s"] for x in rs[1:]]  # from 20 s on: the first 10 s hold the start-up allocations
    g_rss_rt = slope_per_hour(xs, [x["rss"] for x in rs[1:]])
    g_ci_rt = slope_per_hour(xs, [x["chunk_index_bytes"] for x in rs[1:]])
    print(f"   {rt['elapsed_s']:.1f} s, {rt['written']} messages, {rt['chunks']} chunks = "
          f"{rt['chunks'] / rt['elapsed_s']:.2f}/s (accelerated: {s[-1]['chunks'] / s[-1]['log_s']:.2f}/s); "
          f"dropped {rt['dropped']}, ticks late by > 10 ms {rt['late_ticks']}")
    print("   VmRSS every 10 s: " + ", ".join(f"{x['rss'] / 1e6:.1f}" for x in rs) + " MB")
    a, b = rs[0], rs[-1]
    print(f"   from {a['log_s']:.0f} s to {b['log_s']:.0f} s: VmRSS {(b['rss'] - a['rss']) / 1e6:+.2f} MB, Chunk Index "
          f"{(b['chunk_index_bytes'] - a['chunk_index_bytes']) / 1e6:+.3f} MB, Python allocated blocks "
          f"{b['blocks'] - a['blocks']:+d}")
    print(f"   extrapolated per hour (slope from 20 s on; VmRSS moves by 4 kB pages, so over {args.realtime:g} s this "
          f"is within the allocator's noise): VmRSS {mb(g_rss_rt)}/h, of which Chunk Index {mb(g_ci_rt)}/h "
          f"(accelerated, over {args.hours:g} h: {mb(g_rss)}/h, {mb(g_ci)}/h)")



def section_opening(args: argparse.Namespace, long_log: Path, minute_log: Path) -> None:
    print(f"\n3. opening, fresh processes, {args.rounds} interleaved rounds (best of each printed)", flush=True)
    opens: dict[str, list[dict[str, Any]]] = {"long": [], "minute": []}
    reads: dict[str, list[dict[str, Any]]] = {"long": [], "minute": []}
    for _ in range(args.rounds):
        for key, path in (("long", long_log), ("minute", minute_log)):
            opens[key].append(child(_OPEN_CHILD, path))
    for _ in range(max(1, args.rounds - 1)):
        for key, path in (("long", long_log), ("minute", minute_log)):
            reads[key].append(child(_READ_CHILD, path))

    def best(key: str, field: str, table: dict[str, list[dict[str, Any]]]) -> float:
        vals = [v for r in table[key] for v in (r[field] if isinstance(r[field], list) else [r[field]])]
        return min(vals)

    ff_l, ff_m = best("long", "first_frame_s", opens), best("minute", "first_frame_s", opens)
    print(f"   rovgcs replay data path, nothing -> first frame (imports included): {args.hours:g} h "
          f"{ff_l * 1e3:.0f} ms, 1 min {ff_m * 1e3:.0f} ms: ratio {ff_l / ff_m:.2f} (goal <= 1.5)")
    for key in ("long", "minute"):
        print(f"     {key:6}: imports {best(key, 'import_s', opens) * 1e3:.0f} ms, read_index "
              f"{best(key, 'index_s', opens) * 1e3:.1f} ms, ReplayData.open {best(key, 'open_s', opens) * 1e3:.0f} ms, "
              f"first batch {best(key, 'batch_s', opens) * 1e3:.0f} ms")
    for key in ("long", "minute"):
        r = reads[key][-1]
        print(f"   {key:6}: load_run(topics=['/params']) {best(key, 'params_s', reads) * 1e3:.0f} ms "
              f"({r['params']} messages); 30 s window in the middle (start=, end=) "
              f"{best(key, 'window_s', reads) * 1e3:.0f} ms ({r['window_ticks']} ticks)")
    params_ratio = best("long", "params_s", reads) / best("minute", "params_s", reads)
    window_ratio = best("long", "window_s", reads) / best("minute", "window_s", reads)
    print(f"   ratios {args.hours:g} h / 1 min: /params {params_ratio:.2f}, 30 s window {window_ratio:.2f}")

    print(f"\n4. reading the whole {args.hours:g} h log, fresh process", flush=True)
    w = child(_WHOLE_CHILD, long_log)
    d = w["decompress_s"]
    print(f"   decompress every chunk (zstd + CRC, one thread): {d:.2f} s ({w['chunks']} chunks)")
    print(f"   load_run(topics=['/controller/tick']): {w['ticks_s']:.2f} s = {w['ticks_s'] / d:.1f}x; the small chunks "
          f"decoded one by one instead of in groups: {w['ticks_alone_s']:.2f} s = {w['ticks_alone_s'] / d:.1f}x")
    print(f"   load_run of everything (the MAVLink traffic is JSON): {w['whole_s']:.2f} s = {w['whole_s'] / d:.1f}x")


if __name__ == "__main__":
    sys.exit(main())
