"""The rovgcs Textual app: four screens over one telemetry source.

The app is the only receiver of the source's messages. It folds each into the
:class:`~rovgcs.model.GcsModel` and republishes it on :attr:`GcsApp.events`, a Textual signal the
screens subscribe to; the high-rate telemetry is not republished: the dashboard redraws from the
model on a timer (``redraw_hz``), so the cost of drawing does not grow with the telemetry rate.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

from textual.app import App
from textual.binding import Binding, BindingType
from textual.message import Message
from textual.screen import Screen
from textual.signal import Signal

from rovgcs import messages as m
from rovgcs.model import GcsModel, LogLine
from rovgcs.screens.dashboard import DashboardScreen
from rovgcs.screens.inspector import InspectorScreen
from rovgcs.screens.mission import MissionScreen
from rovgcs.screens.parameters import ParametersScreen
from rovgcs.sitl import SitlVehicle
from rovgcs.source import Playback, TelemetrySource, VehicleCommands
from rovgcs.style import CSS as APP_CSS

# MAV_SEVERITY values used for the GCS's own announcements.
SEVERITY_WARNING = 4
SEVERITY_INFO = 6


class GcsApp(App[int]):
    """Terminal ground station for the rov-l1 vehicle."""

    TITLE = "rovgcs"
    CSS = APP_CSS
    MODES: ClassVar[dict[str, str | Callable[[], Screen[Any]]]] = {
        "dashboard": DashboardScreen,
        "mission": MissionScreen,
        "parameters": ParametersScreen,
        "inspector": InspectorScreen,
    }
    DEFAULT_MODE = "dashboard"
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("f1", "switch_mode('dashboard')", "Dashboard"),
        Binding("f2", "switch_mode('mission')", "Mission"),
        Binding("f3", "switch_mode('parameters')", "Params"),
        Binding("f4", "switch_mode('inspector')", "Inspector"),
        Binding("ctrl+q", "quit", "Quit", priority=True),
    ]

    def __init__(self, source: TelemetrySource, *, redraw_hz: float = 10.0, child: SitlVehicle | None = None) -> None:
        super().__init__()
        self.source = source
        #: The simulated vehicle process of ``rovgcs --sitl`` (watched, announced if it dies).
        self.child = child
        self.model = GcsModel()
        self.redraw_hz = redraw_hz
        self.events: Signal[Message] = Signal(self, "events")
        self.sub_title = source.description

    @property
    def commands(self) -> VehicleCommands | None:
        """The live vehicle's commands, or None in replay."""
        return self.source if isinstance(self.source, VehicleCommands) else None

    @property
    def playback(self) -> Playback | None:
        return self.source if isinstance(self.source, Playback) else None

    def on_mount(self) -> None:
        self.source.start(self)
        if self.child is not None:
            self.announce(f"started the simulated vehicle: {' '.join(self.child.command[1:])}")
            self.set_interval(1.0, self._watch_child)

    def _watch_child(self) -> None:
        child = self.child
        if child is None or child.process is None or child.alive():
            return
        self.child = None
        tail = child.output_tail(5).replace("\n", " | ")
        self.announce(f"the simulated vehicle exited with code {child.process.returncode}: {tail}", 3)
        self.notify("the simulated vehicle exited", severity="error")

    def on_unmount(self) -> None:
        self.source.stop()

    def announce(self, text: str, severity: int = SEVERITY_INFO) -> None:
        """Put a line of the GCS's own into the message log (and tell the screens)."""
        self._record(m.VehicleText(self.model.state.time, severity, text, local=True))

    def _record(self, message: m.VehicleText) -> None:
        self.model.log.append(LogLine(message.vehicle_time, message.severity, message.text, message.local))
        self.events.publish(message)

    # --- messages from the source ------------------------------------------------------------

    def on_telemetry_batch(self, message: m.TelemetryBatch) -> None:
        before = self.model.state
        if message.state.in_failsafe != before.in_failsafe and before.system_status is not None:
            if message.state.in_failsafe:
                self.announce(f"FAILSAFE: the vehicle reports {message.state.status_name}", 2)
                self.notify("vehicle in FAILSAFE", severity="error")
            else:
                self.announce("failsafe cleared")
        if message.state.depth_sensor_ok is False and before.depth_sensor_ok is not False:
            self.announce("the vehicle reports its depth sensor unhealthy", 2)
        self.model.state = message.state
        if message.reset:
            self.model.history.clear()
        self.model.history.extend(message.samples)
        self.model.dirty = True

    def on_link_changed(self, message: m.LinkChanged) -> None:
        self.model.link = message.health
        if message.announcement:
            self.announce(message.announcement, SEVERITY_WARNING if not message.health.connected else SEVERITY_INFO)
            self.notify(message.announcement, severity="warning" if not message.health.connected else "information")
        self.events.publish(message)

    def on_vehicle_text(self, message: m.VehicleText) -> None:
        self._record(message)

    def on_inspector_snapshot(self, message: m.InspectorSnapshot) -> None:
        self.model.inspector = message.rows
        self.events.publish(message)

    def on_params_received(self, message: m.ParamsReceived) -> None:
        self.model.params.update(message.values)
        self.model.params_total = message.total
        self.model.params_complete = message.complete
        self.events.publish(message)

    def on_param_set_result(self, message: m.ParamSetResult) -> None:
        if message.value is not None:
            self.model.params[message.name] = message.value
        if message.ok:
            self.announce(f"{message.name} set to {message.value:g}")
        else:
            self.announce(f"{message.name} not set: {message.reason}", SEVERITY_WARNING)
        self.events.publish(message)

    def on_mission_progress(self, message: m.MissionProgress) -> None:
        self.events.publish(message)

    def on_mission_result(self, message: m.MissionResult) -> None:
        if message.ok:  # what the vehicle now holds: the accepted upload or the download
            self.model.vehicle_mission = message.waypoints
        if message.ok and message.direction == "log":
            self.model.mission = list(message.waypoints)  # the table starts from what the run flew
        self.announce(f"mission {message.direction}: {message.text}",
                      SEVERITY_INFO if message.ok else SEVERITY_WARNING)
        self.events.publish(message)

    def on_command_result(self, message: m.CommandResult) -> None:
        self.announce(f"{message.command}: {message.text}", SEVERITY_INFO if message.ok else SEVERITY_WARNING)
        self.events.publish(message)

    def on_playback_changed(self, message: m.PlaybackChanged) -> None:
        self.events.publish(message)
