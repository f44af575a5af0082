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
    """A worker that feeds the app; ``start`` returns at once, ``stop`` joins the worker."""

    #: One line for the link bar: the connection string or the log file.
    description: str = ""

    @abstractmethod
    def start(self, target: MessageTarget) -> None: ...

    @abstractmethod
    def stop(self, timeout: float = 2.0) -> None: ...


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
