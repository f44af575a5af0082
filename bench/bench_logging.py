"""Cost of MCAP logging: caller-side cost of RunLogger.log, writer throughput, effect on the loops.

    python bench/bench_logging.py [--quick]

Prints, for a /controller/tick payload produced by the real controller:
  1. payload size and JSON encoding cost (the encoder in use, and the standard library's);
  2. threaded mode: cost of one log() call on the caller's side (p50/p99/max), writer throughput;
  3. synchronous mode: cost of one log() call (encode + write in the caller), throughput;
  4. fast-time loop (controller step + tick + truth logged per tick): ticks/s and × real time at
     100 Hz, without logging, synchronous and threaded;
  5. real-time 100 Hz loop: wake-up lateness (p50/p99/max) without logging, threaded, synchronous;
  6. file size per tick and cost of a flush with and without fsync;
  7. load_run of a paper-tracking-sized log (tick + truth per tick), indexed and linear (no footer);
  8. a fast-time `rov-sim run paper-tracking` (sim.runner with its trace, as the CLI runs it) without
     logging and with the synchronous RunLogger the CLI opens, interleaved in the same process
     (same machine load): × real time, best and median of the runs, and the ratio.
"""

from __future__ import annotations

import argparse
import gc
import math
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from autopilot.core.controller import ControlInputs, DepthController
from autopilot.core.trajectory import Trajectory
from autopilot.log import RunLogger, encoding, load_run, tick_record
from autopilot.vocabulary.mission import paper_trajectory
from autopilot.vocabulary.topics import TOPIC_MAVLINK_OUT, TOPIC_TICK, TOPIC_TRUTH


def pct(values: list[float], q: float) -> float:
    s = sorted(values)
    return s[min(len(s) - 1, int(q / 100.0 * len(s)))]


def tick_payloads(n: int) -> list[dict[str, Any]]:
    """n controller ticks of the paper trajectory, as logged (the real payload, full-precision floats)."""
    ctl = DepthController()
    traj = Trajectory(paper_trajectory())
    out, z = [], 0.0
    for k in range(n):
        r, rd = traj.sample(k * 0.01)
        inp = ControlInputs(depth=z, ref=r, ref_rate=rd)
        o = ctl.step(inp, 0.01)
        z += 0.001 * o.force
        out.append(tick_record(k, k * 0.01, 0.01, inp, o, mode=3, armed=True, params_version=1))
    return out


def truth(k: int, z: float) -> dict[str, float]:
    return {"t_sim": k * 0.01, "z": z, "w": 0.01 * z, "thrust1": 0.3 * z, "thrust2": 0.3 * z,
            "disturbance_force": 0.0, "buoyancy": -0.3, "current": 0.0}


def bench_encoding(payloads: list[dict[str, Any]]) -> None:
    from autopilot.log import cdr
    from autopilot.vocabulary.topics import TOPIC_TICK, TOPICS

    layout = cdr.layout(TOPICS[TOPIC_TICK].ros2_definition)
    assert layout is not None
    size = len(encoding.encode(payloads[0]))
    print(f"1. /controller/tick payload: {layout.size} B of CDR (what is written), {size} B of JSON "
          f"(older logs), JSON encoder: {encoding.ENCODER}")
    for name, fn in [("CDR", layout.pack), (encoding.ENCODER, encoding.encode),
                     ("json (stdlib)", encoding._encode_stdlib)]:
        best = math.inf
        for _ in range(3):
            t = time.perf_counter()
            for p in payloads:
                fn(p)
            best = min(best, (time.perf_counter() - t) / len(payloads))
        print(f"   encode with {name:14s}: {best * 1e6:6.2f} µs/message")


def bench_caller_cost(payloads: list[dict[str, Any]], threaded: bool, d: Path) -> None:
    per_call: list[float] = []
    logger = RunLogger(d, threaded=threaded, queue_size=len(payloads) + 1)
    pc = time.perf_counter_ns
    t0 = time.perf_counter()
    for p in payloads:
        t = pc()
        logger.log(TOPIC_TICK, p)
        per_call.append(pc() - t)
    t_calls = time.perf_counter() - t0
    stats = logger.close()
    t_all = time.perf_counter() - t0
    us = [v / 1e3 for v in per_call]
    label = "threaded" if threaded else "synchronous"
    print(f"   {label:11s}: log() p50 {pct(us, 50):6.2f} µs, p99 {pct(us, 99):6.2f} µs, max {max(us):8.1f} µs;"
          f" {len(payloads) / t_calls:9.0f} calls/s, {stats.written / t_all:8.0f} messages/s written"
          f" (drops {stats.dropped})")


def bench_fast_time(payload_count: int, d: Path) -> None:
    """A lockstep loop as the simulator runs it: controller step, then tick and truth logged."""
    traj = Trajectory(paper_trajectory())
    refs = [traj.sample(k * 0.01) for k in range(payload_count)]
    results = {}
    for mode in ("no logging", "synchronous", "threaded"):
        ctl = DepthController()
        logger = None if mode == "no logging" else RunLogger(d, threaded=(mode == "threaded"),
                                                             queue_size=4 * payload_count)
        z = 0.0
        t0 = time.perf_counter()
        for k, (r, rd) in enumerate(refs):
            inp = ControlInputs(depth=z, ref=r, ref_rate=rd)
            o = ctl.step(inp, 0.01)
            z += 0.001 * o.force
            if logger is not None:
                logger.log(TOPIC_TICK, tick_record(k, k * 0.01, 0.01, inp, o, mode=3, armed=True,
                                                   params_version=1))
                logger.log(TOPIC_TRUTH, truth(k, z))
        if logger is not None:
            logger.close()
        dt = time.perf_counter() - t0
        results[mode] = payload_count / dt
        print(f"   {mode:11s}: {payload_count / dt:8.0f} ticks/s = {payload_count / dt / 100:6.0f}× real time"
              f" at 100 Hz ({dt / payload_count * 1e6:5.1f} µs/tick, close() included)")


def bench_real_time(seconds: float, d: Path) -> None:
    """A 100 Hz loop with absolute deadlines; lateness of each wake-up (what the period error is made of)."""
    traj = Trajectory(paper_trajectory())
    frame = {"msg_type": "HEARTBEAT", "msg_id": 0, "sysid": 1, "compid": 1, "seq": 0, "link": "udp",
             "fields": {"type": 12, "autopilot": 3, "base_mode": 209, "custom_mode": 3, "system_status": 4,
                        "mavlink_version": 3}, "raw": "/QkAAAABAQAAAAMAAAAMA9EEA3Fy"}
    for mode in ("no logging", "threaded", "synchronous"):
        ctl = DepthController()
        logger = None if mode == "no logging" else RunLogger(d, threaded=(mode == "threaded"))
        late: list[float] = []
        n = int(seconds * 100)
        start = time.perf_counter()
        z = 0.0
        for k in range(n):
            deadline = start + k * 0.01
            time.sleep(max(0.0, deadline - time.perf_counter()))
            late.append((time.perf_counter() - deadline) * 1e6)
            r, rd = traj.sample(k * 0.01)
            inp = ControlInputs(depth=z, ref=r, ref_rate=rd)
            o = ctl.step(inp, 0.01)
            z += 0.001 * o.force
            if logger is not None:
                logger.log(TOPIC_TICK, tick_record(k, k * 0.01, 0.01, inp, o, mode=3, armed=True,
                                                   params_version=1))
                logger.log(TOPIC_TRUTH, truth(k, z))
                for _ in range(3):  # a few telemetry frames per tick (the MAVLink stream rates)
                    logger.log(TOPIC_MAVLINK_OUT, dict(frame))
        if logger is not None:
            logger.close()
        print(f"   {mode:11s}: lateness p50 {pct(late, 50):7.0f} µs, p99 {pct(late, 99):7.0f} µs,"
              f" max {max(late):7.0f} µs over {n} ticks")


def bench_file(payloads: list[dict[str, Any]], d: Path) -> None:
    for comp in ("zstd", "lz4"):
        with RunLogger(d, threaded=False, compression=comp) as logger:
            for i, p in enumerate(payloads):
                logger.log(TOPIC_TICK, p)
                if i % 25 == 24:  # 0.25 s of a 100 Hz run per chunk, as the flush timer makes them
                    logger.flush()
        size = logger.path.stat().st_size
        print(f"   {comp}: {size / len(payloads):6.1f} B per tick with 25-tick chunks"
              f" ({size / len(payloads) * 100 * 3600 / 1e6:5.1f} MB per hour of ticks)")
    for fsync in (False, True):
        with RunLogger(d, threaded=False, fsync=fsync) as logger:
            times = []
            for i, p in enumerate(payloads[:2500]):
                logger.log(TOPIC_TICK, p)
                if i % 25 == 24:
                    t = time.perf_counter()
                    logger.flush()
                    times.append((time.perf_counter() - t) * 1e6)
        print(f"   flush of a 25-tick chunk, fsync={fsync!s:5}: median {statistics.median(times):7.0f} µs,"
              f" max {max(times):7.0f} µs")
    run = load_run(logger.path)
    assert len(run.topic(TOPIC_TICK)) == 2500


def bench_reader(n: int, d: Path) -> None:
    payloads = tick_payloads(n)
    with RunLogger(d, threaded=False) as logger:
        for k, p in enumerate(payloads):
            logger.log(TOPIC_TICK, p)
            logger.log(TOPIC_TRUTH, truth(k, p["z_obs"]))
    cut = d / "cut.mcap"
    data = logger.path.read_bytes()
    cut.write_bytes(data[: len(data) - 200])  # the footer and summary gone
    for label, path in (("complete (index)", logger.path), ("no footer (linear)", cut)):
        t = time.perf_counter()
        run = load_run(path)
        t_load = time.perf_counter() - t
        t = time.perf_counter()
        cols = run.topic(TOPIC_TICK).columns()
        t_cols = time.perf_counter() - t
        print(f"   {label:18s}: load_run {t_load:5.2f} s for {run.message_count} messages"
              f" ({len(data) / 1e6:.1f} MB), all {len(cols)} tick columns {t_cols:5.2f} s")


def bench_sim_run(repeats: int, d: Path) -> None:
    """`rov-sim run paper-tracking` in fast time, with and without its log, interleaved (same load)."""
    from sim import runner
    from sim import scenario as scenario_mod

    sc = scenario_mod.load("paper-tracking")
    walls: dict[str, list[float]] = {"no logging": [], "logging": []}
    for _ in range(repeats):
        for mode in walls:
            logger = RunLogger(d, threaded=False, scenario=sc.name) if mode == "logging" else None
            w0 = time.perf_counter()
            res = runner.run(sc, logger=logger)
            if logger is not None:
                logger.close()
            walls[mode].append(time.perf_counter() - w0)
    sim_s = float(res.metrics["sim_s"])
    for mode in walls:
        w = sorted(walls[mode])
        print(f"   {mode:10s}: {sim_s / w[0]:6.0f}× real time (best of {repeats}), "
              f"median {sim_s / w[len(w) // 2]:6.0f}×  (run + close() included)")
    best_no, best_log = min(walls["no logging"]), min(walls["logging"])
    print(f"   with logging {best_no / best_log:.2f} of the speed without (best runs): "
          f"{(best_log - best_no) / (sim_s * 100) * 1e6:.1f} µs more per tick")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer messages, shorter real-time loops")
    ap.add_argument("--sim-only", action="store_true", help="only 8. (the rov-sim run with and without logging)")
    ap.add_argument("--repeats", type=int, default=5, help="runs of each kind in 8. (default 5)")
    args = ap.parse_args()
    n = 5_000 if args.quick else 41_000  # 41 000 ticks = the paper-tracking run (410 s at 100 Hz)
    rt_seconds = 2.0 if args.quick else 5.0
    print(f"python {sys.version.split()[0]}, {os.cpu_count()} CPUs, switch interval "
          f"{sys.getswitchinterval() * 1e3:.1f} ms")
    if args.sim_only:
        with tempfile.TemporaryDirectory() as tmp:
            print("8. rov-sim run paper-tracking (410 s at 100 Hz), fast time:")
            bench_sim_run(args.repeats, Path(tmp))
        return
    payloads = tick_payloads(n)
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        bench_encoding(payloads)
        print(f"2./3. log() of {n} /controller/tick messages in a burst (caller side; close() drains):")
        bench_caller_cost(payloads, True, d)
        bench_caller_cost(payloads, False, d)
        print(f"4. fast-time loop, {n} ticks (controller step + tick + truth logged each tick):")
        bench_fast_time(n, d)
        print(f"5. real-time 100 Hz loop for {rt_seconds:g} s (tick + truth + 3 MAVLink frames per tick):")
        bench_real_time(rt_seconds, d)
        print("6. file:")
        bench_file(payloads[:10_000], d)
        print(f"7. reading a log of {n} ticks:")
        bench_reader(n, d)
        del payloads  # a real run does not carry 41 000 live dicts: they would slow its garbage collector
        gc.collect()
        print("8. rov-sim run paper-tracking (410 s at 100 Hz), fast time:")
        bench_sim_run(2 if args.quick else args.repeats, d)


if __name__ == "__main__":
    main()
