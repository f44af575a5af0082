"""Loop timing of the vehicle process: period error p50/p99/max and CPU share, with a GCS attached.

    python bench/bench_loop.py [--duration 60] [--rate 100] [--telemetry-hz 50] [--spin 0.0012] [--no-log]

The vehicle is assembled exactly as ``rov-autopilot --sitl`` does it (same CLI code: SITL plant,
MCAP log, parameter file in a temporary directory) and runs in this process; a ground station runs
in a child process (so it does not share this interpreter): it sends heartbeats, sets every
telemetry message to ``--telemetry-hz`` with SET_MESSAGE_INTERVAL, arms in ALT_HOLD and counts what
it receives. The loop's own hook records the start of every tick.

Figures: period error = |start(k) − start(k−1) − T| (T = 1/rate); lateness = start(k) − deadline(k);
CPU share = CPU time of this process (all its threads: loop, log writer, parameter saver) / wall
time; busy share = time spent in tick work / wall time. Targets (issue 4): p99 ≤ 0.5 ms, max ≤ 2 ms.
"""

from __future__ import annotations

import argparse
import gc
import itertools
import json
import os
import socket
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

from autopilot.vehicle.cli import assemble, parse_args

GCS_SCRIPT = textwrap.dedent("""
    import json, sys, time
    from pymavlink import mavutil
    port, hz, duration = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3])
    m = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255, source_component=190)
    L = mavutil.mavlink
    m.wait_heartbeat(timeout=30)
    ids = [L.MAVLINK_MSG_ID_SYS_STATUS, L.MAVLINK_MSG_ID_ATTITUDE, L.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
           L.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, L.MAVLINK_MSG_ID_VFR_HUD, L.MAVLINK_MSG_ID_SCALED_PRESSURE2,
           L.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW, L.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED,
           L.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT, L.MAVLINK_MSG_ID_MISSION_CURRENT]
    for i in ids:
        m.mav.command_long_send(1, 1, L.MAV_CMD_SET_MESSAGE_INTERVAL, 0, i, 1e6 / hz, 0, 0, 0, 0, 0)
    m.mav.command_long_send(1, 1, L.MAV_CMD_DO_SET_MODE, 0, 1, 2, 0, 0, 0, 0, 0)
    counts, armed, t0, last_hb, last_arm = {}, False, time.time(), 0.0, 0.0
    while time.time() - t0 < duration:
        now = time.time()
        if now - last_hb > 1.0:
            m.mav.heartbeat_send(L.MAV_TYPE_GCS, L.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            last_hb = now
        if not armed and now - last_arm > 0.5:
            m.mav.command_long_send(1, 1, L.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
            last_arm = now
        msg = m.recv_match(blocking=True, timeout=0.1)
        if msg is None:
            continue
        counts[msg.get_type()] = counts.get(msg.get_type(), 0) + 1
        if msg.get_type() == "HEARTBEAT" and msg.base_mode & L.MAV_MODE_FLAG_SAFETY_ARMED:
            armed = True
    print(json.dumps({"counts": counts, "seconds": time.time() - t0, "armed": armed}))
""")


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def percentile(data: list[float], q: float) -> float:
    if not data:
        return float("nan")
    s = sorted(data)
    return s[min(len(s) - 1, max(0, round(q / 100.0 * len(s)) - 1))]


def bare_loop(seconds: float, period: float, spin: float | None) -> tuple[float, float, float]:
    """Lateness p50/p99/max of a loop that only waits (same wait, same scheduling): the platform's floor."""
    from autopilot.vehicle.pacing import DEFAULT_SPIN, HybridWait, realtime_priority, reduce_timer_slack

    reduce_timer_slack()
    rt = realtime_priority(50)
    wait = HybridWait(DEFAULT_SPIN if spin is None else spin)
    t0 = time.perf_counter()
    lates = []
    for k in range(1, round(seconds / period) + 1):
        deadline = t0 + k * period
        lates.append(wait.until(deadline) - deadline)
    if rt:
        from autopilot.vehicle.pacing import normal_priority

        normal_priority()
    return percentile(lates, 50), percentile(lates, 99), max(lates)


class GcTimes:
    """Durations of the garbage collector's passes during the measurement."""

    def __init__(self) -> None:
        self.longest = 0.0
        self.count = 0
        self._t = 0.0
        gc.callbacks.append(self._cb)

    def _cb(self, phase: str, info: dict[str, int]) -> None:
        if phase == "start":
            self._t = time.perf_counter()
        else:
            self.count += 1
            self.longest = max(self.longest, time.perf_counter() - self._t)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=60.0, help="measured seconds (default 60)")
    ap.add_argument("--rate", type=float, default=100.0, help="loop rate, Hz (default 100)")
    ap.add_argument("--telemetry-hz", type=float, default=50.0, help="rate of every telemetry message (default 50)")
    ap.add_argument("--spin", type=float, default=None, help="spin window before each deadline, s")
    ap.add_argument("--no-log", action="store_true", help="run without the MCAP log")
    ap.add_argument("--warmup", type=float, default=5.0, help="seconds before measuring (arming, imports)")
    ap.add_argument("--floor", type=float, default=10.0,
                    help="first time a bare sleep/spin loop for this many seconds: what the machine itself allows "
                         "(0 = skip)")
    opts = ap.parse_args()
    floor = bare_loop(opts.floor, 1.0 / opts.rate, opts.spin) if opts.floor > 0 else None

    port = free_port()
    with tempfile.TemporaryDirectory(prefix="bench-loop-") as tmp:
        argv = ["--sitl", "--link", f"udpout:127.0.0.1:{port}", "--rate", str(opts.rate),
                "--params", str(Path(tmp) / "params.parm"), "--duration", str(opts.warmup + opts.duration)]
        argv += ["--no-log"] if opts.no_log else ["--log-dir", str(Path(tmp) / "logs")]
        runner = assemble(parse_args(argv))
        if opts.spin is not None:
            runner.pacer._wait.spin = opts.spin
        gcs = subprocess.Popen([sys.executable, "-c", GCS_SCRIPT, str(port), str(opts.telemetry_hz),
                                str(opts.warmup + opts.duration + 2.0)], stdout=subprocess.PIPE, text=True)
        starts: list[float] = []
        lates: list[float] = []
        marks: dict[str, float] = {}
        t_begin = time.perf_counter() + opts.warmup

        def on_tick(start: float, deadline: float) -> None:
            if start < t_begin:
                return
            if not marks:
                marks["cpu"], marks["wall"] = time.process_time(), time.perf_counter()
                marks["work"] = runner.pacer.stats.work_total
                marks["over"] = runner.pacer.stats.overruns
                gc_times.count, gc_times.longest = 0, 0.0
            starts.append(start)
            lates.append(start - deadline)

        runner.on_tick = on_tick
        gc_times = GcTimes()  # counts from the first measured tick (reset there)
        try:
            runner.run(opts.warmup + opts.duration)
        finally:
            cpu, wall = time.process_time(), time.perf_counter()
            out, _ = gcs.communicate(timeout=30)
        st = runner.pacer.stats
    period = 1.0 / opts.rate
    errors = [abs(b - a - period) for a, b in itertools.pairwise(starts)]
    seconds = wall - marks["wall"]
    gcs_report = json.loads(out.strip().splitlines()[-1]) if out.strip() else {}
    received = sum(gcs_report.get("counts", {}).values())
    ms = 1e3
    print(f"loop {opts.rate:g} Hz for {seconds:.1f} s ({len(starts)} ticks), telemetry {opts.telemetry_hz:g} Hz "
          f"per message to one GCS, log {'off' if opts.no_log else 'on'}, spin {runner.pacer._wait.spin * ms:.2f} ms, "
          f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}, "
          f"SCHED_FIFO {'on' if runner.realtime else 'off (not permitted)'}")
    print(f"period error  p50 {percentile(errors, 50) * ms:.3f} ms  p99 {percentile(errors, 99) * ms:.3f} ms  "
          f"max {max(errors) * ms:.3f} ms   (target p99 <= 0.5 ms, max <= 2 ms)")
    print(f"lateness      p50 {percentile(lates, 50) * ms:.3f} ms  p99 {percentile(lates, 99) * ms:.3f} ms  "
          f"max {max(lates) * ms:.3f} ms")
    print(f"overruns {st.overruns - marks['over']}   CPU share {100 * (cpu - marks['cpu']) / seconds:.1f} % of one core"
          f"   busy share {100 * (st.work_total - marks['work']) / seconds:.1f} %")
    print(f"garbage collections {gc_times.count}, longest {gc_times.longest * ms:.3f} ms")
    if floor is not None:
        print(f"platform floor (bare wait loop, {opts.floor:g} s): lateness p50 {floor[0] * ms:.3f} ms  "
              f"p99 {floor[1] * ms:.3f} ms  max {floor[2] * ms:.3f} ms")
    print(f"GCS received {received} messages ({received / max(gcs_report.get('seconds', 1.0), 1e-9):.0f}/s), "
          f"armed: {gcs_report.get('armed')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
