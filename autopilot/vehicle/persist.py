"""Saving accepted parameter changes off the loop: the latest set, atomically, on a worker thread.

An atomic save (:func:`autopilot.paramstore.save_param_file`: temp file, fsync, rename, fsync of the
directory) takes milliseconds to tens of milliseconds on a real disk — several ticks. The loop only
hands over the new set (:meth:`ParamSaver.submit`, never blocks); the worker writes the newest set
it has, so a burst of changes costs one or two writes. Failures are kept for the loop to announce
(:meth:`ParamSaver.drain_errors`). :meth:`ParamSaver.close` writes what is pending before returning.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Mapping
from pathlib import Path

from autopilot.paramstore import save_param_file

Save = Callable[[Path, Mapping[str, float]], None]


def default_params_path() -> Path:
    """``~/.rov-l1/params.parm`` (``ROV_L1_HOME`` replaces ``~/.rov-l1``)."""
    home = os.environ.get("ROV_L1_HOME")
    return (Path(home) if home else Path.home() / ".rov-l1") / "params.parm"


class ParamSaver:
    def __init__(self, path: Path, save: Save = save_param_file) -> None:
        self.path = path
        self._save = save
        self._lock = threading.Lock()
        self._pending: dict[str, float] | None = None
        self._errors: list[str] = []
        self._wake = threading.Event()
        self._stop = False
        self.saves = 0
        self._thread = threading.Thread(target=self._run, name="param-saver", daemon=True)
        self._thread.start()

    def submit(self, values: Mapping[str, float]) -> None:
        with self._lock:
            self._pending = dict(values)
        self._wake.set()

    def drain_errors(self) -> list[str]:
        with self._lock:
            out, self._errors = self._errors, []
        return out

    def _run(self) -> None:
        while True:
            self._wake.wait()
            self._wake.clear()
            self._write_pending()
            if self._stop:
                return

    def _write_pending(self) -> None:
        with self._lock:
            values, self._pending = self._pending, None
        if values is None:
            return
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._save(self.path, values)
            self.saves += 1
        except (OSError, ValueError) as exc:
            with self._lock:
                self._errors.append(f"parameters not saved to {self.path}: {exc}")

    def close(self, timeout: float = 5.0) -> None:
        self._stop = True
        self._wake.set()
        self._thread.join(timeout)
        self._write_pending()  # if the thread was already gone
