"""Interoperability: MAVProxy (from PyPI, its default modules) flies the real vehicle process.

MAVProxy's shell reads commands from stdin; the test writes them there and reads its output. It
checks the ground station's own view: parameters fetched (MAVProxy first tries MAVFTP, the vehicle
NAKs it so the fallback is immediate) and set, a ``.waypoints`` file loaded and listed back, a mode
changed by name, armed and disarmed.
"""

from __future__ import annotations

import shutil
import subprocess
import threading
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from vehicle_process import VehicleProcess

from autopilot.vocabulary.mission import encode, paper_trajectory, to_wpl
from autopilot.vocabulary.params import PARAMS

MAVPROXY = shutil.which("mavproxy.py") or str(Path(__import__("sys").executable).with_name("mavproxy.py"))


class MavProxy:
    """A MAVProxy process with its shell on a pipe."""

    def __init__(self, master: str, state_dir: Path) -> None:
        self.proc = subprocess.Popen(
            [MAVPROXY, f"--master={master}", f"--state-basedir={state_dir}"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, bufsize=1)
        self.lines: list[str] = []
        self._mark = 0
        self._lock = threading.Lock()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            with self._lock:
                self.lines.append(line.rstrip("\n"))

    def send(self, command: str) -> None:
        """Run a shell command; later :meth:`expect` calls only look at output from here on."""
        with self._lock:
            self._mark = len(self.lines)
        assert self.proc.stdin is not None
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()

    def _find(self, fragment: str, timeout: float) -> str | None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self._lock:
                for line in self.lines[self._mark:]:
                    if fragment in line:
                        return line
            time.sleep(0.05)
        return None

    def until(self, command: str, fragment: str, timeout: float = 10.0) -> str:
        """Repeat ``command`` until its output shows ``fragment`` (state MAVProxy learns asynchronously)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.send(command)
            line = self._find(fragment, 1.0)
            if line is not None:
                return line
        return self.expect(fragment, 0.0)

    def expect(self, fragment: str, timeout: float = 10.0) -> str:
        line = self._find(fragment, timeout)
        if line is not None:
            return line
        pytest.fail(f"MAVProxy printed no {fragment!r} within {timeout:g} s; last lines:\n"
                    + "\n".join(self.lines[-25:]))

    def close(self) -> None:
        # MAVProxy's shell has no quit that works on a pipe; it holds no state we need.
        self.proc.kill()
        self.proc.wait(10.0)


@pytest.mark.skipif(not Path(MAVPROXY).exists(), reason="MAVProxy is not installed")
def test_mavproxy_fetches_and_sets_params_loads_and_lists_a_mission_changes_mode_and_arms(
        start_vehicle: Callable[..., VehicleProcess], tmp_path: Path) -> None:
    v = start_vehicle(gcs=False)
    waypoints = tmp_path / "paper.waypoints"
    items = encode(paper_trajectory())
    waypoints.write_text(to_wpl(items))
    mp = MavProxy(f"udpin:127.0.0.1:{v.port}", tmp_path / "mavproxy")
    try:
        mp.expect("Detected vehicle 1:1", 20.0)
        mp.expect(f"Received {len(PARAMS)} parameters", 20.0)  # fetched on connect, MAVFTP refused at once
        mp.send("param set PID_KP 7.5")
        mp.until("param show PID_KP", "PID_KP           7.5")
        mp.send(f"wp load {waypoints}")
        mp.expect(f"Loaded {len(items)} waypoints")
        mp.expect("ACCEPTED")
        mp.send("wp list")
        mp.expect(f"Saved {len(items)} waypoints")
        mp.send("mode ALT_HOLD")
        mp.expect("ALT_HOLD> Mode ALT_HOLD")
        # Arming waits for the pre-arm stability check, computed in the background after start.
        mp.until("arm throttle", "ARMED", 30.0)
        mp.send("mode AUTO")
        mp.expect("Mode AUTO")
        mp.send("disarm")
        mp.expect("DISARMED")
    finally:
        mp.close()
    assert v.stop() == 0
    assert "PID_KP           7.5" in v.params.read_text()
