"""The rovgcs Textual app: four screens over one telemetry source.

The app is the only receiver of the source's messages. It folds each into the
:class:`~rovgcs.model.GcsModel` and republishes it on :attr:`GcsApp.events`, a Textual signal the
screens subscribe to; the high-rate telemetry is not republished: the dashboard redraws from the
model on a timer (``redraw_hz``), so the cost of drawing does not grow with the telemetry rate.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Iterable
from typing import Any, ClassVar

import numpy as np
from textual.app import App, SystemCommand
from textual.binding import Binding, BindingType
from textual.message import Message
from textual.screen import Screen
from textual.signal import Signal

from rovgcs import messages as m
from rovgcs.gcs_loss import BridgeFailsafe, behind_bridge, vehicle_alone
from rovgcs.model import GcsModel, LogLine
from rovgcs.prearm import add_prearm, is_prearm, stamp
from rovgcs.screens.dashboard import DashboardScreen
from rovgcs.screens.inspector import InspectorScreen
from rovgcs.screens.mission import MissionScreen
from rovgcs.screens.parameters import ParametersScreen
from rovgcs.sitl import SitlVehicle
from rovgcs.source import Playback, TelemetrySource, VehicleCommands
from rovgcs.state import VehicleState
from rovgcs.style import CSS as APP_CSS
from rovgcs.widgets.dialogs import ConfirmScreen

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
    #: Screen titles for the command palette, by mode.
    MODE_TITLES: ClassVar[dict[str, str]] = {"dashboard": "Dashboard", "mission": "Mission",
                                              "parameters": "Parameters", "inspector": "Inspector"}
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("f1", "switch_mode('dashboard')", "Dashboard"),
        Binding("f2", "switch_mode('mission')", "Mission"),
        Binding("f3", "switch_mode('parameters')", "Params"),
        Binding("f4", "switch_mode('inspector')", "Inspector"),
        Binding("question_mark,f12", "keys", "Keys", show=False),
        Binding("ctrl+q", "quit", "Quit", priority=True),
    ]
    # Layout classes on the screens: "-narrow" below 120 columns, "-short" below 34 rows.
    HORIZONTAL_BREAKPOINTS = [(0, "-narrow"), (120, "-wide")]  # noqa: RUF012 (Textual's own declaration)
    VERTICAL_BREAKPOINTS = [(0, "-short"), (34, "-tall")]  # noqa: RUF012

    def __init__(self, source: TelemetrySource, *, redraw_hz: float = 10.0, child: SitlVehicle | None = None) -> None:
        super().__init__()
        self.source = source
        #: The simulated vehicle process of ``rovgcs --sitl`` (watched, announced if it dies).
        self.child = child
        self.model = GcsModel()
        self.redraw_hz = redraw_hz
        self.events: Signal[Message] = Signal(self, "events")
        self.sub_title = source.description
        self._quit_asked = False
        #: The flight controller's GCS failsafe parameters behind a depth bridge (its table is not fetched).
        self.fc_params: dict[str, float] = {}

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

    # --- quitting ----------------------------------------------------------------------------

    def quit_consequence(self) -> str | None:
        """What quitting now does to the vehicle, or None when it does nothing worth asking about."""
        s = self.model.state
        if self.commands is None or not s.armed:
            return None
        where = f"armed in {s.mode_name}" + ("" if math.isnan(s.depth) else f" at {s.depth:.2f} m")
        if self.child is not None:
            return (f"The simulated vehicle is {where}. rovgcs --sitl ends its process with the GCS: "
                    "the vehicle is stopped mid-dive. Disarm (a) or surface (s) first to end the run cleanly.")
        model = self.model
        if model.bridge is not None:  # behind a depth bridge: its failsafe, then the flight controller's
            driving = model.driving_bridge  # else the table this GCS holds is another component's
            bridge = BridgeFailsafe(bool(model.bridge.armed), model.bridge.mode_name,
                                    int(model.param_value("FS_GCS_ENABLE")) if driving else None,
                                    model.param_value("FS_GCS_TIMEOUT") if driving else None,
                                    "FS_GCS_ENABLE" in model.params)
            fc_action = self.fc_params.get("FS_GCS_ENABLE")
            return behind_bridge(where, bridge, None if fc_action is None else int(fc_action),
                                 self.fc_params.get("FS_GCS_TIMEOUT"))
        return vehicle_alone(where, int(model.param_value("FS_GCS_ENABLE")), model.param_value("FS_GCS_TIMEOUT"),
                             "FS_GCS_ENABLE" in model.params)

    async def action_quit(self) -> None:
        consequence = self.quit_consequence()
        if consequence is None:
            self.exit()
            return
        if self._quit_asked:
            return  # the question is on screen already

        def done(answer: bool | None) -> None:
            self._quit_asked = False
            if answer:
                self.exit()

        self._quit_asked = True
        self.push_screen(ConfirmScreen("Quit while the vehicle is armed?", consequence), done)

    def action_keys(self) -> None:
        """Every key of the screen, in Textual's key panel (toggled)."""
        if self.screen.query("HelpPanel"):
            self.action_hide_help_panel()
        else:
            self.action_show_help_panel()

    # --- the command palette -----------------------------------------------------------------

    def _key_of(self, binding: Binding) -> str:
        first = binding.key.split(",")[0].strip()
        return self.get_key_display(dataclasses.replace(binding, key=first))

    def get_system_commands(self, screen: Screen[Any]) -> Iterable[SystemCommand]:
        """Textual's own commands, then every action of every screen with its key (ctrl+p)."""
        yield from super().get_system_commands(screen)
        for binding in self._bindings_of(self.BINDINGS):
            if binding.action in ("quit", "keys"):
                continue  # Textual lists "Quit" and "Keys" itself
            yield SystemCommand(f"Go to {binding.description}", f"key {self._key_of(binding)}",
                                self._palette_callback(None, binding.action))
        for mode, screen_cls in self.MODES.items():
            if not isinstance(screen_cls, type):
                continue
            title = self.MODE_TITLES.get(mode, mode)
            for binding in self._bindings_of(getattr(screen_cls, "BINDINGS", [])):
                if not action_allowed(self, screen_cls, binding.action):
                    continue
                fkey = f"f{list(self.MODES).index(mode) + 1}"
                yield SystemCommand(f"{title}: {binding.description}",
                                    f"key {self._key_of(binding)} on the {title} screen ({fkey})",
                                    self._palette_callback(mode, binding.action))

    @staticmethod
    def _bindings_of(bindings: Iterable[BindingType]) -> list[Binding]:
        return [b for b in bindings if isinstance(b, Binding) and b.description]

    def _palette_callback(self, mode: str | None, action: str) -> Callable[[], Any]:
        async def run() -> None:
            if mode is not None and self.current_mode != mode:
                await self.switch_mode(mode)
            await self.run_action(action, self.screen if mode is not None else self)

        return run

    def announce(self, text: str, severity: int = SEVERITY_INFO, vehicle_time: float | None = None) -> None:
        """Put a line of the GCS's own into the message log (and tell the screens).

        Stamped with the vehicle's clock as last seen (``vehicle_time`` when the source knows better),
        never earlier than the line before it: the log reads in the order things happened.
        """
        t = self.model.state.time if vehicle_time is None else vehicle_time
        if self.model.log:
            last = self.model.log[-1].time
            if not math.isnan(last) and (math.isnan(t) or t < last):
                t = last
        self._record(m.VehicleText(t, severity, text, local=True))

    def _record(self, message: m.VehicleText) -> None:
        self.model.log.append(LogLine(message.vehicle_time, message.severity, message.text, message.local))
        if not message.local:
            self._note_vehicle_text(message)
        self.events.publish(message)

    def _note_vehicle_text(self, message: m.VehicleText) -> None:
        """Keep what the health panel shows of the vehicle's own words: pre-arm failures, failsafes."""
        text = message.text
        model = self.model
        if is_prearm(text):
            at = stamp(message.vehicle_time, time.monotonic())
            model.prearm, model.prearm_time = add_prearm(model.prearm, model.prearm_time, text, at)
        elif text.lower().startswith("failsafe:"):
            model.failsafe_text = text.split(":", 1)[1].strip()
        elif text.lower().startswith("failsafe") and "cleared" in text:
            model.failsafe_text = ""

    # --- messages from the source ------------------------------------------------------------

    def on_telemetry_batch(self, message: m.TelemetryBatch) -> None:
        before = self.model.state
        new = message.state
        if new.armed and not before.armed:
            self.model.prearm, self.model.prearm_time = [], None  # it passed its checks
        # The mission is the driven component's: the bridge's when the link drives one.
        bridged = self.model.link.bridge and message.bridge is not None and self.model.bridge is not None
        seq_before = self.model.driven.mission_seq
        seq_new = message.bridge.mission_seq if bridged and message.bridge is not None else new.mission_seq
        if message.reset:
            self.model.leg_since = None  # a replay jumped: the change, if any, is in the samples
        elif seq_new is not None and seq_new != seq_before and seq_before is not None:
            first = message.samples[0].t if message.samples else new.time
            self.model.leg_since = (seq_new, first)
        if message.state.in_failsafe != before.in_failsafe and before.system_status is not None:
            if message.state.in_failsafe:
                self.announce(f"FAILSAFE: the vehicle reports {message.state.status_name}", 2)
                self.notify("vehicle in FAILSAFE", severity="error")
            else:
                self.announce("failsafe cleared")
                self.model.failsafe_text = ""
        if message.state.depth_sensor_ok is False and before.depth_sensor_ok is not False:
            self.announce("the vehicle reports its depth sensor unhealthy", 2)
        self.model.state = message.state
        self._follow_bridge(message.bridge)
        if message.reset:
            self.model.history.clear()
        self.model.history.extend(message.samples)
        self._follow_mission(message)
        self.model.dirty = True

    def _follow_bridge(self, bridge: VehicleState | None) -> None:
        """Announce each change of the bridge's engagement (its HEARTBEAT: SAFETY_ARMED = engaged)."""
        before = self.model.bridge
        self.model.bridge = bridge
        if bridge is None or before is None or bridge.custom_mode == before.custom_mode:
            return
        if bridge.armed:
            self.announce(f"bridge engaged: {bridge.mode_name}")
        else:
            self.announce(f"bridge {bridge.mode_name}: not engaged (the pilot's z passes through)")

    def _follow_mission(self, message: m.TelemetryBatch) -> None:
        model = self.model
        seq = model.driven.mission_seq
        if model.vehicle_mission is None or seq is None:
            return
        t = np.fromiter((x.t for x in message.samples), float, len(message.samples))
        ref = np.fromiter((x.reference for x in message.samples), float, len(message.samples))
        since = model.leg_since[1] if model.leg_since is not None and model.leg_since[0] == seq else None
        model.hold.feed(model.vehicle_mission, seq, t, ref, reset=message.reset, leg_since=since)

    def on_link_changed(self, message: m.LinkChanged) -> None:
        self.model.link = message.health
        if message.announcement:
            self.announce(message.announcement, SEVERITY_WARNING if not message.health.connected else SEVERITY_INFO,
                          None if math.isnan(message.vehicle_time) else message.vehicle_time)
            self.notify(message.announcement, severity="warning" if not message.health.connected else "information")
        self.events.publish(message)

    def on_vehicle_text(self, message: m.VehicleText) -> None:
        self._record(message)

    def on_inspector_snapshot(self, message: m.InspectorSnapshot) -> None:
        self.model.inspector = message.rows
        self.events.publish(message)

    def on_params_received(self, message: m.ParamsReceived) -> None:
        if message.reset:
            self.model.params.clear()
        self.model.params.update(message.values)
        self.model.params_total = message.total
        self.model.params_complete = message.complete
        self.events.publish(message)

    def on_fc_params(self, message: m.FcParams) -> None:
        self.fc_params.update(message.values)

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


def action_allowed(app: GcsApp, screen_cls: type, action: str) -> bool:
    """Whether ``action`` of a screen class makes sense with this source (live vehicle or replay)."""
    name = action.split("(", 1)[0]
    if name in getattr(screen_cls, "LIVE_ONLY", ()):
        return app.commands is not None
    if name in getattr(screen_cls, "REPLAY_ONLY", ()):
        return app.playback is not None
    return True
