"""Process-level test helpers: a real ``rov-autopilot --sitl`` process and a pymavlink ground station.

Everything on 127.0.0.1 with ports the kernel picked as free; every wait is bounded; every process
started is ended (SIGTERM, then SIGKILL if it does not go) by the fixture's teardown.
"""

from __future__ import annotations

import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import pytest
from pymavlink import mavutil

from autopilot.mavlink.statustext import StatusTextJoiner
from autopilot.vocabulary.mission import MissionItem

VEHICLE = (1, 1)


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def free_tcp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Gcs:
    """A pymavlink ground station listening where the vehicle sends (udpin), heartbeating at 2 Hz."""

    def __init__(self, port: int) -> None:
        self.port = port
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255, source_component=190)
        self.keepalive = True
        self._last_hb = 0.0
        self.texts: list[str] = []
        self._joiner = StatusTextJoiner()
        self.seen: list[Any] = []

    @property
    def mav(self) -> Any:
        return self.conn.mav

    def _pump_once(self, timeout: float) -> Any:
        now = time.monotonic()
        if self.keepalive and now - self._last_hb > 0.5:
            self.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            self._last_hb = now
        msg = self.conn.recv_match(blocking=True, timeout=timeout)
        if msg is not None and msg.get_type() == "STATUSTEXT":
            text = self._joiner.feed(msg)
            if text is not None:
                self.texts.append(text)
        return msg

    def recv(self, types: str | Sequence[str], timeout: float = 5.0,
             cond: Callable[[Any], bool] | None = None) -> Any:
        """The next message of one of ``types`` (for which ``cond`` holds); fails the test on timeout."""
        wanted = {types} if isinstance(types, str) else set(types)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            msg = self._pump_once(min(0.1, max(0.0, deadline - time.monotonic())))
            if msg is not None and msg.get_type() in wanted and (cond is None or cond(msg)):
                return msg
        pytest.fail(f"no {'/'.join(sorted(wanted))} within {timeout:g} s")

    def pump(self, seconds: float, on_msg: Callable[[Any], None] | None = None) -> None:
        """Receive (and heartbeat) for ``seconds``, handing every message to ``on_msg``."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            msg = self._pump_once(min(0.05, max(0.0, deadline - time.monotonic())))
            if msg is not None and on_msg is not None:
                on_msg(msg)

    def wait_text(self, fragment: str, timeout: float = 5.0) -> str:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for text in self.texts:
                if fragment in text:
                    return text
            self._pump_once(0.05)
        pytest.fail(f"no STATUSTEXT containing {fragment!r} within {timeout:g} s; got {self.texts}")

    # --- requests ---------------------------------------------------------------------------------

    def command(self, command: int, *params: float, timeout: float = 5.0) -> int:
        p = [float(x) for x in params] + [0.0] * (7 - len(params))
        self.mav.command_long_send(*VEHICLE, command, 0, *p)
        ack = self.recv("COMMAND_ACK", timeout, lambda m: m.command == command)
        return int(ack.result)

    def set_mode(self, mode: int) -> int:
        return self.command(mavutil.mavlink.MAV_CMD_DO_SET_MODE, mavutil.mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                            mode)

    def arm(self, timeout: float = 10.0) -> None:
        """Arm, retrying while the pre-arm stability check is still running at start."""
        deadline = time.monotonic() + timeout
        while True:
            result = self.command(mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
            if result == mavutil.mavlink.MAV_RESULT_ACCEPTED:
                return
            if time.monotonic() > deadline:
                pytest.fail(f"arming refused: {self.texts[-5:]}")
            self.pump(0.3)

    def set_interval(self, msg_id: int, hz: float) -> None:
        result = self.command(mavutil.mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1e6 / hz)
        assert result == mavutil.mavlink.MAV_RESULT_ACCEPTED

    def param_set(self, name: str, value: float) -> Any:
        self.mav.param_set_send(*VEHICLE, name.encode(), value, mavutil.mavlink.MAV_PARAM_TYPE_REAL32)
        return self.recv("PARAM_VALUE", 5.0, lambda m: m.param_id == name)

    def param_read(self, name: str) -> float:
        self.mav.param_request_read_send(*VEHICLE, name.encode(), -1)
        return float(self.recv("PARAM_VALUE", 5.0, lambda m: m.param_id == name).param_value)

    def upload(self, items: Sequence[MissionItem], timeout: float = 10.0) -> int:
        """Mission upload as a ground station does it; returns the MISSION_ACK type."""
        self.mav.mission_count_send(*VEHICLE, len(items), 0)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            msg = self.recv(["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], deadline - time.monotonic())
            if msg.get_type() == "MISSION_ACK":
                return int(msg.type)
            it = items[msg.seq]
            self.mav.mission_item_int_send(*VEHICLE, it.seq, it.frame, it.command, it.current, it.autocontinue,
                                           it.param1, it.param2, it.param3, it.param4, int(it.x), int(it.y), it.z, 0)
        pytest.fail("mission upload did not finish")

    def close(self) -> None:
        self.conn.close()


class VehicleProcess:
    """``python -m autopilot.cli --sitl`` sending to a fresh UDP port; its files under ``tmp``."""

    def __init__(self, tmp: Path, *args: str, params: Path | None = None, log: bool = True,
                 gcs: bool = True, links: int = 1) -> None:
        self.tmp = tmp
        self.ports = [free_udp_port() for _ in range(links)]
        self.port = self.ports[0]
        self.params = params or tmp / "params.parm"
        self.log_dir = tmp / "logs"
        self.gcs = Gcs(self.port) if gcs else None
        link_args = [a for p in self.ports for a in ("--link", f"udpout:127.0.0.1:{p}")]
        cmd = [sys.executable, "-m", "autopilot.cli", "--sitl", *link_args,
               "--params", str(self.params), *(["--log-dir", str(self.log_dir)] if log else ["--no-log"]), *args]
        self.stderr_path = tmp / f"stderr-{self.port}.txt"
        self._stderr = open(self.stderr_path, "wb")  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen(cmd, stdout=self._stderr, stderr=subprocess.STDOUT)

    def stop(self, timeout: float = 10.0, sig: int = signal.SIGTERM) -> int:
        """Signal (SIGTERM) and wait; SIGKILL if it does not exit in ``timeout``. Returns the exit status."""
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5.0)
        self._stderr.close()
        return int(self.proc.returncode)

    def output(self) -> str:
        return self.stderr_path.read_text(errors="replace")

    def log_file(self) -> Path:
        (path,) = sorted(self.log_dir.glob("*.mcap"))
        return path
