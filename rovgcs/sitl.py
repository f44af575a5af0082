"""``rovgcs --sitl``: run the simulated vehicle as a child process and make sure it ends with us.

The child is ``rov-autopilot --sitl --link udpout:127.0.0.1:PORT`` on a free port, started with the
same Python as the GCS (``python -m autopilot.cli``, so it works without an activated venv). It
is stopped when the GCS exits, whichever way:

* normal exit and exceptions: :meth:`SitlVehicle.stop` in a ``finally`` (SIGINT first, so the
  vehicle closes its MCAP log cleanly, then SIGTERM, then SIGKILL);
* SIGTERM / SIGHUP to the GCS (a closed tmux pane): turned into an exception that reaches that
  ``finally``;
* the GCS killed outright (SIGKILL): Linux's parent-death signal makes the kernel send SIGTERM
  to the child (which stops its thrusters, closes its log and ends its own margin child). A GCS
  that died between the fork and the ``prctl`` is caught by the child checking its parent id.
  The signal fires when the *thread* that started the child ends: start it from the main thread
  (``rovgcs.cli`` does).

The child's output goes to a file (the TUI owns the terminal); its last lines are shown when it
fails to start or dies early.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

PR_SET_PDEATHSIG = 1


def free_udp_port(host: str = "127.0.0.1") -> int:
    """A UDP port nobody listens on right now (the OS picks it)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


def _die_with_parent(parent_pid: int) -> None:  # pragma: no cover - runs in the child between fork and exec
    with contextlib.suppress(OSError, AttributeError):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
    if os.getppid() != parent_pid:
        os._exit(1)  # the GCS died before the prctl took effect


class SitlVehicle:
    """The ``rov-autopilot --sitl`` child process sending MAVLink to ``udpin:127.0.0.1:port``."""

    def __init__(self, port: int | None = None, extra_args: Sequence[str] = (), *,
                 log_path: Path | None = None, cwd: Path | None = None) -> None:
        self.port = port if port is not None else free_udp_port()
        self.extra_args = list(extra_args)
        self.cwd = cwd
        self.log_path = log_path or Path(tempfile.gettempdir()) / f"rovgcs-sitl-{os.getpid()}-{self.port}.log"
        self._own_log = log_path is None
        self.process: subprocess.Popen[bytes] | None = None

    @property
    def command(self) -> list[str]:
        return [sys.executable, "-m", "autopilot.cli", "--sitl", "--link", f"udpout:127.0.0.1:{self.port}",
                *self.extra_args]

    @property
    def connection(self) -> str:
        """Where the GCS listens for this vehicle."""
        return f"udpin:127.0.0.1:{self.port}"

    def start(self) -> None:
        log = open(self.log_path, "wb")  # noqa: SIM115 - handed to the child, closed below
        try:
            self.process = subprocess.Popen(self.command, stdin=subprocess.DEVNULL, stdout=log,
                                            stderr=subprocess.STDOUT, cwd=self.cwd,
                                            preexec_fn=functools.partial(_die_with_parent, os.getpid())
                                            if sys.platform == "linux" else None)
        finally:
            log.close()

    def alive(self) -> bool:
        return self.process is not None and self.process.poll() is None

    def output_tail(self, lines: int = 15) -> str:
        try:
            text = self.log_path.read_text(encoding="utf-8", errors="replace")
        except OSError:
            return ""
        return "\n".join(text.splitlines()[-lines:])

    def discard_output(self) -> None:
        """Remove the child's output file if this object chose it (a clean run leaves nothing in /tmp)."""
        if self._own_log:
            with contextlib.suppress(OSError):
                self.log_path.unlink()

    def stop(self, grace: float = 5.0) -> int | None:
        """End the child (SIGINT, then SIGTERM, then SIGKILL); its exit code."""
        p = self.process
        if p is None:
            return None
        for sig, wait in ((signal.SIGINT, grace), (signal.SIGTERM, 2.0), (signal.SIGKILL, 2.0)):
            if p.poll() is not None:
                break
            with contextlib.suppress(ProcessLookupError):
                p.send_signal(sig)
            with contextlib.suppress(subprocess.TimeoutExpired):
                p.wait(wait)
        return p.poll()

    def __enter__(self) -> SitlVehicle:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


class Terminated(SystemExit):
    """SIGTERM or SIGHUP reached the GCS.

    A SystemExit, not an Exception: the handler may fire while an asyncio task of the UI is running,
    and asyncio keeps an ordinary exception in that task (the GCS would go on running) but lets
    SystemExit and KeyboardInterrupt through to the caller of the loop.
    """


def thread_stacks() -> str:
    """Every thread's name and stack, innermost call last."""
    names = {t.ident: t.name for t in threading.enumerate()}
    return "\n".join(f"thread {names.get(ident, ident)}:\n" + "".join(traceback.format_stack(frame))
                     for ident, frame in sys._current_frames().items())


#: Seconds a terminated GCS has to end by its ``finally`` blocks before the watchdog ends it: the UI's
#: shutdown plus the vehicle's stop (5 s SIGINT grace, 2 s SIGTERM, 2 s SIGKILL) take at most ~10 s.
TERMINATION_DEADLINE = 15.0


@contextlib.contextmanager
def exit_on_termination(last_resort: Callable[[], object] | None = None,
                        deadline: float = TERMINATION_DEADLINE) -> Iterator[None]:
    """Turn SIGTERM and SIGHUP into :class:`Terminated` so that ``finally`` blocks run.

    The exception lands wherever the main thread is, and some of those places swallow it (a
    ``__del__``, a callback whose errors are only printed) or wait for a thread that is never told to
    stop (Textual's input thread, when its driver is not shut down). So the first signal also arms
    a watchdog: if the process still runs ``deadline`` s later, it dumps every thread's stack to
    stderr (what wedged, for the bug report), runs ``last_resort`` (stop the vehicle) and exits
    with 128 + the signal. A second signal does the same at once, also after the ``with`` was left.
    """
    fired: list[int] = []

    def force_exit(signum: int) -> None:
        print(f"rovgcs: still running {deadline:.0f} s after {signal.Signals(signum).name}; forcing the exit",
              file=sys.stderr, flush=True)
        with contextlib.suppress(Exception):
            print(thread_stacks(), file=sys.stderr, flush=True)
        if last_resort is not None:
            with contextlib.suppress(Exception):
                last_resort()
        os._exit(128 + signum)

    def watchdog(signum: int) -> None:
        time.sleep(deadline)
        force_exit(signum)

    def handler(signum: int, frame: object) -> None:
        if fired:
            force_exit(signum)
        fired.append(signum)
        threading.Thread(target=watchdog, args=(signum,), name="termination-watchdog", daemon=True).start()
        raise Terminated(signal.Signals(signum).name)

    previous = {s: signal.signal(s, handler) for s in (signal.SIGTERM, signal.SIGHUP)}
    try:
        yield
    finally:
        if not fired:  # once terminated, the handler stays: a second signal while we wind down forces the exit
            for s, h in previous.items():
                signal.signal(s, h)


def wait_for_exit(process: subprocess.Popen[bytes], timeout: float) -> int | None:
    """The exit code if the process ends within ``timeout`` seconds, else None."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        code = process.poll()
        if code is not None:
            return code
        time.sleep(0.05)
    return None
