"""``rovgcs`` as a user runs it: in a terminal (a pty here), with ``--sitl``, quitting and being killed.

Every process started here is ended; the simulated vehicle must never outlive the GCS.
"""

from __future__ import annotations

import fcntl
import os
import pty
import select
import signal
import struct
import subprocess
import sys
import termios
import time
from pathlib import Path

import pytest

from rovgcs.cli import main

ROOT = Path(__file__).resolve().parents[2]


class Terminal:
    """``rovgcs …`` on a 140 × 40 pseudo-terminal; :meth:`read_until` scans what it draws."""

    def __init__(self, args: list[str], cwd: Path) -> None:
        self.master, slave = pty.openpty()
        fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 40, 140, 0, 0))
        self.tmp = cwd / "tmp"  # the GCS's temporary directory, to see what it leaves there
        self.tmp.mkdir(exist_ok=True)
        env = dict(os.environ, TERM="xterm-256color", TMPDIR=str(self.tmp))
        self.process = subprocess.Popen([sys.executable, "-m", "rovgcs.cli", *args], stdin=slave, stdout=slave,
                                        stderr=slave, cwd=cwd, env=env, start_new_session=True)
        os.close(slave)
        self.screen = bytearray()

    def read_until(self, text: bytes, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if text in self.screen:
                return True
            ready, _, _ = select.select([self.master], [], [], 0.05)
            if ready:
                try:
                    self.screen += os.read(self.master, 1 << 16)
                except OSError:
                    break
        return text in self.screen

    def children(self) -> list[int]:
        return children_of(self.process.pid)

    def descendants(self) -> list[int]:
        """Children, grandchildren… (the vehicle runs a worker process of its own)."""
        out, todo = [], self.children()
        while todo:
            pid = todo.pop()
            out.append(pid)
            todo += children_of(pid)
        return out

    def wait(self, timeout: float) -> int | None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and self.process.poll() is None:
            self.read_until(b"\x00never\x00", 0.05)  # keep draining so the app never blocks on output
        return self.process.poll()

    def close(self) -> None:
        if self.process.poll() is None:
            os.killpg(self.process.pid, signal.SIGKILL)
        self.process.wait()
        os.close(self.master)


def children_of(pid: int) -> list[int]:
    pids: list[int] = []
    try:
        for task in Path(f"/proc/{pid}/task").iterdir():
            pids += [int(p) for p in (task / "children").read_text().split()]
    except FileNotFoundError:
        pass
    return pids


def gone(pid: int, timeout: float) -> bool:
    """True once ``pid`` has exited (a zombie counts as gone: it no longer runs)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except FileNotFoundError:
            return True
        if state == "Z":
            return True
        time.sleep(0.05)
    return False


def sitl_args(tmp_path: Path) -> list[str]:
    return ["--sitl", f"--sitl-arg=--params={tmp_path / 'params.parm'}", f"--sitl-arg=--log-dir={tmp_path}"]


def test_sitl_shows_a_live_vehicle_and_quits_with_its_child(tmp_path: Path) -> None:
    term = Terminal(sitl_args(tmp_path), tmp_path)
    try:
        assert term.read_until(b"LINK OK", 30.0), "no live vehicle on the screen"
        assert len(term.children()) == 1
        assert term.read_until(b"submarine", 5.0)
        processes = term.descendants()
        os.write(term.master, b"\x11")  # ctrl+q
        assert term.wait(15.0) == 0
        assert all(gone(pid, 5.0) for pid in processes), "the simulated vehicle outlived the GCS"
        assert list(tmp_path.glob("*.mcap")), "the vehicle wrote its log"
        assert not list(term.tmp.iterdir()), "a clean run left the vehicle's output behind"
    finally:
        term.close()


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_the_vehicle_ends_when_the_gcs_is_killed(tmp_path: Path, sig: signal.Signals) -> None:
    term = Terminal(sitl_args(tmp_path), tmp_path)
    try:
        assert term.read_until(b"LINK OK", 30.0)
        assert len(term.children()) == 1
        processes = term.descendants()
        term.process.send_signal(sig)
        term.wait(25.0)  # the GCS gives its vehicle a 5 s grace; a loaded machine needs more
        assert term.process.poll() is not None, term.screen[-4000:].decode(errors="replace")
        assert all(gone(pid, 10.0) for pid in processes), f"the simulated vehicle survived {sig.name} of the GCS"
    finally:
        term.close()


def test_replay_of_a_file_that_is_not_a_log(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bogus = tmp_path / "notes.mcap"
    bogus.write_text("hello")
    assert main(["replay", str(bogus)]) == 2
    assert "not an MCAP file" in capsys.readouterr().err
    assert main(["replay", str(tmp_path / "missing.mcap")]) == 2


def test_a_vehicle_that_cannot_start_is_reported_on_screen(tmp_path: Path) -> None:
    term = Terminal(["--sitl", "--sitl-arg=--rate=5000"], tmp_path)  # outside 10-500 Hz: the vehicle refuses
    try:
        assert term.read_until(b"vehicle exited", 30.0), "the dead child was not announced"
        os.write(term.master, b"\x11")
        assert term.wait(15.0) == 0
        kept = list(term.tmp.glob("rovgcs-sitl-*.log"))  # what says why it failed is kept, and named
        assert len(kept) == 1 and "5000" in kept[0].read_text()
        assert term.read_until(kept[0].name.encode(), 5.0)
    finally:
        term.close()


@pytest.mark.parametrize("value", ["0", "256", "bridge"])
def test_a_component_that_is_not_one_is_refused(value: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["--connect", "udpout:127.0.0.1:9", "--component", value])
    assert exit_info.value.code == 2
    assert "is not a component id (1 … 255" in capsys.readouterr().err
