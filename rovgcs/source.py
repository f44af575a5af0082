"""Where the dashboard's telemetry comes from: a live vehicle link or a log replay.

Like harlequin's adapter, the I/O back end sits behind a small abstract class: the app starts a
:class:`TelemetrySource`, which runs its blocking I/O in its own thread and posts the typed messages
of :mod:`rovgcs.messages` to the app. What else a source can do is a separate interface:
:class:`VehicleCommands` (a live vehicle: arm, modes, missions, parameters) or :class:`Playback`
(a log: play, pause, speed, seek, step). Screens check which one they were given and offer only
the keys that make sense.

Every method returns at once; outcomes arrive later as messages.
"""

from __future__ import annotations

import threading
from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import Protocol

from textual.message import Message

from autopilot.vocabulary.mission import Waypoint
from autopilot.vocabulary.modes import Mode


class MessageTarget(Protocol):
    """What a source posts to (a Textual App; ``post_message`` is thread-safe)."""

    def post_message(self, message: Message) -> bool: ...


class TelemetrySource(ABC):
    """A worker thread that feeds the app; ``start`` returns at once, ``stop`` joins the worker.

    Subclasses implement :meth:`_run` (the blocking I/O loop, which returns once ``_stop`` is set)
    and post what they read with :meth:`_post`.
    """

    #: One line for the link bar: the connection string or the log file.
    description: str = ""

    def __init__(self) -> None:
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._target: MessageTarget | None = None

    def start(self, target: MessageTarget) -> None:
        self._target = target
        self._thread = threading.Thread(target=self._run, name=f"{type(self).__name__} {self.description}",
                                        daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 2.0) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def _post(self, message: Message) -> None:
        if self._target is not None:
            self._target.post_message(message)

    @abstractmethod
    def _run(self) -> None: ...


class VehicleCommands(ABC):
    """Operator commands to a live vehicle (queued to the link's worker thread)."""

    @abstractmethod
    def arm(self, arm: bool) -> None: ...

    @abstractmethod
    def set_mode(self, mode: Mode) -> None: ...

    @abstractmethod
    def set_depth(self, depth: float) -> None:
        """A GUIDED depth set-point (m, positive down); the vehicle answers with its new target."""

    @abstractmethod
    def upload_mission(self, waypoints: Sequence[Waypoint]) -> None: ...

    @abstractmethod
    def download_mission(self) -> None: ...

    @abstractmethod
    def fetch_params(self) -> None: ...

    @abstractmethod
    def set_param(self, name: str, value: float) -> None: ...


#: Replay speeds offered by the ``-`` and ``+`` keys.
SPEEDS = (0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0)


class Playback(ABC):
    """Control of a replayed log; the properties are the state last set (read from the UI thread)."""

    @property
    @abstractmethod
    def position(self) -> float:
        """Seconds since the log's start."""

    @property
    @abstractmethod
    def duration(self) -> float: ...

    @property
    @abstractmethod
    def speed(self) -> float: ...

    @property
    @abstractmethod
    def playing(self) -> bool: ...

    @abstractmethod
    def set_playing(self, playing: bool) -> None: ...

    @abstractmethod
    def set_speed(self, speed: float) -> None: ...

    @abstractmethod
    def seek(self, t: float) -> None:
        """Jump to ``t`` seconds after the log's start (clamped to the log)."""

    @abstractmethod
    def step(self, seconds: float) -> None:
        """Pause and move by ``seconds`` (negative: back)."""
