"""The real ``rov-autopilot --sitl`` process, driven over UDP loopback by a pymavlink ground station."""

from __future__ import annotations

import bisect
import itertools
import math
import random
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pymavlink import mavutil
from vehicle_process import VehicleProcess

from autopilot.log import load_run
from autopilot.vocabulary.mission import encode, paper_trajectory
from autopilot.vocabulary.modes import Mode
from autopilot.vocabulary.params import PARAMS
from autopilot.vocabulary.topics import TOPIC_MAVLINK_IN, TOPIC_MAVLINK_OUT, TOPIC_TICK, TOPIC_TRUTH

M = mavutil.mavlink
Start = Callable[..., VehicleProcess]


def test_params_read_all_set_persist_across_restart_and_refuse_bad_values(start_vehicle: Start) -> None:
    v = start_vehicle()
    gcs = v.gcs
    assert gcs is not None
    gcs.mav.param_request_list_send(1, 1)
    seen: dict[str, Any] = {}
    deadline = time.monotonic() + 10.0
    while len(seen) < len(PARAMS) and time.monotonic() < deadline:
        msg = gcs.recv("PARAM_VALUE", 5.0)
        seen[msg.param_id] = msg
    assert set(seen) == set(PARAMS)
    assert all(m.param_count == len(PARAMS) for m in seen.values())
    assert seen["CTL_TYPE"].param_type == M.MAV_PARAM_TYPE_INT8  # each parameter keeps its own type

    assert gcs.param_set("PID_KP", 9.5).param_value == 9.5
    # Refused: the PARAM_VALUE carries the unchanged value, a STATUSTEXT says why.
    assert gcs.param_set("PID_KP", math.nan).param_value == 9.5
    gcs.wait_text("PID_KP refused: NaN")
    assert gcs.param_set("PID_KP", 1e6).param_value == 9.5
    gcs.wait_text("PID_KP refused: 1e+06 out of range")
    gcs.pump(0.3)  # the save happens off the loop
    assert v.stop(sig=signal.SIGINT) == 0  # Ctrl-C: the same orderly stop as SIGTERM
    assert "PID_KP           9.5" in v.params.read_text()
    history = load_run(v.log_file()).params
    assert history.initial["PID_KP"] == 8.0 and history.final["PID_KP"] == 9.5
    assert [c.source for c in history.changes][-1] == "mavlink:255/190"

    again = start_vehicle(params=v.params)
    assert again.gcs is not None
    assert again.gcs.param_read("PID_KP") == 9.5


def test_paper_trajectory_flown_in_auto_follows_the_reference(start_vehicle: Start) -> None:
    v = start_vehicle("--speedup", "100")
    gcs = v.gcs
    assert gcs is not None
    items = encode(paper_trajectory())
    assert gcs.upload(items) == M.MAV_MISSION_ACCEPTED
    for msg_id in (M.MAVLINK_MSG_ID_LOCAL_POSITION_NED, M.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED):
        gcs.set_interval(msg_id, 20.0)
    assert gcs.set_mode(Mode.AUTO) == M.MAV_RESULT_ACCEPTED
    gcs.arm()
    depth: dict[int, float] = {}
    ref: dict[int, float] = {}
    reached: list[int] = []

    def watch(msg: Any) -> None:
        kind = msg.get_type()
        if kind == "LOCAL_POSITION_NED":
            depth[msg.time_boot_ms] = msg.z
        elif kind == "POSITION_TARGET_LOCAL_NED":
            ref[msg.time_boot_ms] = msg.z
        elif kind == "MISSION_ITEM_REACHED":
            reached.append(msg.seq)

    deadline = time.monotonic() + 40.0
    while not any("mission complete" in t for t in gcs.texts) and time.monotonic() < deadline:
        gcs.pump(0.5, watch)
    assert any("mission complete" in t for t in gcs.texts), gcs.texts
    legs = [it.seq for it in items if it.command == M.MAV_CMD_NAV_WAYPOINT and it.seq > 0]
    assert reached == legs
    # Telemetry: each depth beside the reference interpolated at the same vehicle time (the reference is
    # piecewise linear, so interpolating between its samples is exact away from the corners).
    ref_times = sorted(ref)
    pairs = []
    for t, z in depth.items():
        i = bisect.bisect_left(ref_times, t)
        if 0 < i < len(ref_times) and ref_times[i] - ref_times[i - 1] <= 100:
            t0, t1 = ref_times[i - 1], ref_times[i]
            r_t = ref[t0] + (ref[t1] - ref[t0]) * (t - t0) / (t1 - t0) if t1 > t0 else ref[t0]
            pairs.append((z, r_t))
        elif t in ref:
            pairs.append((z, ref[t]))
    assert len(pairs) > 20  # the test process shares two CPUs with a vehicle running flat out
    assert max(r for _, r in pairs) > 0.75  # the 0.8 m leg was flown
    assert max(abs(z - r) for z, r in pairs) < 0.05
    assert v.stop() == 0
    # The log: every tick, with the plant's true depth beside the reference.
    run = load_run(v.log_file())
    ticks, truth = run.topic(TOPIC_TICK), run.topic(TOPIC_TRUTH)
    assert len(ticks) > 41_000 and len(truth) == len(ticks)
    t_sim, r, armed = ticks["t_sim"], ticks["ref"], ticks["armed"].astype(bool)
    flying = armed & (t_sim > t_sim[armed][0] + 20.0)  # after the first 20 s of the dive
    err = abs(truth["z"][flying] - r[flying])
    assert err.max() < 0.02 and err.mean() < 0.003
    assert run.mission is not None and len(run.mission.waypoints) == 3
    sent = set(run.topic(TOPIC_MAVLINK_OUT)["msg_type"].tolist())
    assert {"HEARTBEAT", "MISSION_ITEM_REACHED", "NAMED_VALUE_FLOAT", "MISSION_ACK"} <= sent
    assert "MISSION_ITEM_INT" in set(run.topic(TOPIC_MAVLINK_IN)["msg_type"].tolist())


def test_gcs_heartbeat_loss_triggers_the_failsafe(start_vehicle: Start) -> None:
    v = start_vehicle()
    gcs = v.gcs
    assert gcs is not None
    gcs.param_set("FS_GCS_TIMEOUT", 1.0)
    gcs.param_set("FS_GCS_ENABLE", 2)  # surface
    gcs.arm()
    gcs.keepalive = False
    t_lost = time.monotonic()
    hb = gcs.recv("HEARTBEAT", 5.0, lambda m: m.custom_mode == Mode.SURFACE)
    assert time.monotonic() - t_lost < 3.0
    assert hb.system_status == M.MAV_STATE_CRITICAL
    gcs.wait_text("Failsafe: GCS heartbeat lost")
    gcs.keepalive = True
    gcs.wait_text("GCS heartbeat regained")
    assert v.stop() == 0
    events = [e.message for e in load_run(v.log_file()).events]
    assert any("Failsafe: GCS heartbeat lost" in e for e in events)


def _garbage(rng: random.Random, valid: bytes) -> bytes:
    kind = rng.randrange(5)
    if kind == 0:
        return rng.randbytes(rng.randrange(1, 300))  # noise
    if kind == 1:
        return valid[: rng.randrange(1, len(valid))]  # truncated
    if kind == 2:
        bad = bytearray(valid)
        bad[-1] ^= 0xFF  # bad CRC
        return bytes(bad)
    if kind == 3:
        frame = bytearray(valid)
        frame[7] = 0xEE  # an id nobody knows (the CRC no longer matches either)
        return bytes(frame)
    return bytes([0xFD, 255]) + rng.randbytes(20)  # a header claiming 255 bytes


def test_a_burst_of_garbage_frames_leaves_the_heartbeat_unbroken(start_vehicle: Start) -> None:
    v = start_vehicle()
    gcs = v.gcs
    assert gcs is not None
    assert gcs.set_mode(Mode.ALT_HOLD) == M.MAV_RESULT_ACCEPTED
    (vehicle_addr,) = gcs.conn.clients  # where the vehicle sends from
    mav = M.MAVLink(None, srcSystem=255, srcComponent=190)
    valid = bytes(M.MAVLink_param_set_message(1, 1, b"PID_KP", 3.0, M.MAV_PARAM_TYPE_REAL32).pack(mav))
    rng = random.Random(7)
    beats: list[float] = []
    sent = 0
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as raw:
        end = time.monotonic() + 2.5
        while time.monotonic() < end:
            for _ in range(250):
                raw.sendto(_garbage(rng, valid), vehicle_addr)
                sent += 1

            def beat(msg: Any) -> None:
                if msg.get_type() == "HEARTBEAT":
                    beats.append(time.monotonic())
            gcs.pump(0.02, beat)
    gcs.pump(1.5, lambda m: beats.append(time.monotonic()) if m.get_type() == "HEARTBEAT" else None)
    assert sent > 5000
    gaps = [b - a for a, b in itertools.pairwise(beats)]
    assert len(beats) >= 4 and max(gaps) < 1.5
    status = gcs.recv("SYS_STATUS", 3.0)
    assert status.errors_comm > 1000  # counted and dropped
    # Nothing changed state: still in ALT_HOLD, PID_KP untouched (the valid-looking frames were bad).
    hb = gcs.recv("HEARTBEAT", 3.0)
    assert hb.custom_mode == Mode.ALT_HOLD
    assert gcs.param_read("PID_KP") == 8.0
    assert v.stop() == 0


def test_sigterm_stops_with_thrusters_zero_and_a_complete_log(start_vehicle: Start) -> None:
    v = start_vehicle("--speedup", "10")
    gcs = v.gcs
    assert gcs is not None
    gcs.set_mode(Mode.GUIDED)
    gcs.arm()
    gcs.mav.set_position_target_local_ned_send(0, 1, 1, M.MAV_FRAME_LOCAL_NED, 0b110111111011, 0, 0, 0.5,
                                               0, 0, 0, 0, 0, 0, 0, 0)
    gcs.recv("SERVO_OUTPUT_RAW", 10.0, lambda m: m.servo1_raw != 1500)  # thrusters working
    v.proc.send_signal(15)
    final = gcs.recv("SERVO_OUTPUT_RAW", 5.0, lambda m: m.servo1_raw == 1500 and m.servo2_raw == 1500)
    assert final is not None
    gcs.wait_text("thrusters zero")
    assert v.proc.wait(10.0) == 0
    run = load_run(v.log_file())
    assert not run.truncated and run.end_metadata is not None
    assert "autopilot stopping (SIGTERM): thrusters zero" in [e.message for e in run.events]


def _run_cli(tmp: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "autopilot.cli", *args], capture_output=True, text=True,
                          timeout=30, cwd=tmp)


def test_operator_mistakes_are_one_line_and_a_nonzero_exit(tmp_path: Path) -> None:
    bad = tmp_path / "bad.parm"
    bad.write_text("PID_KP 8\nPID_KI banana\n")
    cases = [
        (["--sitl", "--rate", "1000", "--no-log"], "--rate: 1000 out of range"),
        (["--sitl", "--link", "carrier-pigeon:1", "--no-log", "--params", str(tmp_path / "p.parm")],
         "carrier-pigeon"),
        (["--sitl", "--params", str(bad), "--no-log"], "bad.parm:2: PID_KI"),
        (["--sitl", "--signing-key", "abc", "--no-log"], "--signing-key"),
        (["--bogus"], "unrecognized arguments: --bogus"),
        (["--no-log"], "--sitl"),
    ]
    for args, fragment in cases:
        result = _run_cli(tmp_path, *args)
        lines = result.stderr.strip().splitlines()
        assert result.returncode == 2, (args, result.stderr)
        assert len(lines) == 1 and fragment in lines[0], (args, result.stderr)
        assert "Traceback" not in result.stderr
