"""Several links with their own telemetry rates; MAVLink 2 signing of state-changing messages."""

from __future__ import annotations

import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pymavlink import mavutil
from vehicle_process import Gcs, VehicleProcess, free_tcp_port

from autopilot.mavlink.signing import key_from_passphrase

M = mavutil.mavlink
Start = Callable[..., VehicleProcess]


def _rate(gcs: Gcs, msg_type: str, seconds: float) -> float:
    count = 0

    def on(msg: Any) -> None:
        nonlocal count
        count += msg.get_type() == msg_type

    gcs.pump(seconds, on)
    return count / seconds


def test_each_link_keeps_its_own_telemetry_rates(start_vehicle: Start) -> None:
    v = start_vehicle(links=2)
    first = v.gcs
    assert first is not None
    second = Gcs(v.ports[1])
    try:
        second.recv("HEARTBEAT", 10.0)
        first.set_interval(M.MAVLINK_MSG_ID_ATTITUDE, 50.0)
        second.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, -1)  # off on this link
        first.pump(0.3)
        second.pump(0.3)
        assert _rate(first, "ATTITUDE", 1.0) > 35.0
        assert _rate(second, "ATTITUDE", 1.0) == 0.0
        assert _rate(second, "LOCAL_POSITION_NED", 1.0) > 5.0  # the other defaults are untouched
    finally:
        second.close()
    assert v.stop() == 0


def test_with_a_signing_key_only_signed_state_changes_are_accepted(start_vehicle: Start) -> None:
    key = key_from_passphrase("rov-l1 test")
    v = start_vehicle("--signing-key", key.hex())
    gcs = v.gcs
    assert gcs is not None
    # Unsigned: reads still work, the change is dropped at intake (no answer, value kept).
    gcs.mav.param_set_send(1, 1, b"PID_KP", 3.0, M.MAV_PARAM_TYPE_REAL32)
    gcs.pump(0.5)
    assert gcs.param_read("PID_KP") == 8.0
    status = gcs.recv("SYS_STATUS", 3.0, lambda m: m.errors_comm > 0)
    assert status.errors_comm >= 1
    # Signed with the right key and a fresh timestamp: accepted.
    gcs.conn.setup_signing(key, sign_outgoing=True)
    time.sleep(0.05)
    assert gcs.param_set("PID_KP", 3.0).param_value == 3.0
    assert v.stop() == 0


def test_a_tcpin_link_serves_one_ground_station_after_another(tmp_path: Path) -> None:
    port = free_tcp_port()
    proc = subprocess.Popen([sys.executable, "-m", "autopilot.cli", "--sitl", "--no-log", "--params",
                             str(tmp_path / "p.parm"), "--link", f"tcpin:127.0.0.1:{port}"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        for _ in range(2):  # the second connection is accepted once the first has closed
            deadline = time.monotonic() + 20.0
            while True:
                try:
                    conn = mavutil.mavlink_connection(f"tcp:127.0.0.1:{port}", source_system=255,
                                                      source_component=190, retries=0)
                    break
                except OSError:
                    assert time.monotonic() < deadline, "the vehicle never listened"
                    time.sleep(0.2)
            try:
                assert conn.recv_match(type="HEARTBEAT", blocking=True, timeout=10.0) is not None
                conn.mav.param_request_read_send(1, 1, b"PID_KP", -1)
                value = conn.recv_match(type="PARAM_VALUE", blocking=True, timeout=5.0)
                assert value is not None and value.param_value == 8.0
            finally:
                conn.close()
            time.sleep(0.3)
    finally:
        proc.terminate()
        assert proc.wait(10.0) == 0
