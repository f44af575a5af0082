"""What the GCS knows, kept by the app on the UI thread and read by the screens.

The app folds every message from the telemetry source into this one object; screens read it when
they draw and react to the messages the app republishes. It holds no thread and no socket.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field

from autopilot.vocabulary.bridge import BRIDGE_TABLE
from autopilot.vocabulary.mission import Waypoint, paper_trajectory
from autopilot.vocabulary.params import PARAMS, ParamSpec
from rovgcs.history import History
from rovgcs.progress import HoldTracker
from rovgcs.state import InspectorRow, LinkHealth, VehicleState

#: Plot windows offered by the ``w`` key, in seconds (0 = everything kept).
WINDOWS = (30.0, 60.0, 120.0, 300.0, 0.0)


@dataclass(frozen=True)
class LogLine:
    time: float
    severity: int
    text: str
    local: bool


@dataclass
class GcsModel:
    """The store: vehicle state, plot history, link, parameters, mission, messages."""

    link: LinkHealth = field(default_factory=lambda: LinkHealth("no link"))
    state: VehicleState = field(default_factory=VehicleState)
    #: The depth bridge's state (its engaged mode, estimates, force), None without a bridge on the link.
    bridge: VehicleState | None = None
    history: History = field(default_factory=History)
    #: Parameter values as the vehicle last reported them (echoes included).
    params: dict[str, float] = field(default_factory=dict)
    params_total: int = 0
    params_complete: bool = False
    #: The trajectory being edited on the Mission screen (starts as the paper's preset).
    mission: list[Waypoint] = field(default_factory=paper_trajectory)
    #: The trajectory last downloaded from (or accepted by) the vehicle.
    vehicle_mission: tuple[Waypoint, ...] | None = None
    log: deque[LogLine] = field(default_factory=lambda: deque(maxlen=500))
    inspector: tuple[InspectorRow, ...] = ()
    #: The vehicle's last pre-arm failures ("PreArm: …" STATUSTEXTs, as ArduPilot sends them) and
    #: the vehicle time they came; cleared when it arms.
    prearm: list[str] = field(default_factory=list)
    prearm_time: tuple[str, float] | None = None  #: (clock, s) of the group: rovgcs.prearm.stamp
    #: The vehicle's last failsafe announcement ("Failsafe: …"), "" when none is active.
    failsafe_text: str = ""
    #: (mission seq, vehicle time it became current) when the change was seen, for the hold countdown.
    leg_since: tuple[int, float] | None = None
    #: When the reference reached the current waypoint's depth (the hold countdown's start).
    hold: HoldTracker = field(default_factory=HoldTracker)
    window_index: int = 1
    #: Samples arrived since the dashboard last drew.
    dirty: bool = False

    @property
    def window(self) -> float:
        return WINDOWS[self.window_index]

    @property
    def driving_bridge(self) -> bool:
        """Modes, missions and parameters go to a depth bridge (arming still to the flight controller)."""
        return self.link.bridge and self.bridge is not None

    @property
    def driven(self) -> VehicleState:
        """The state of the component the mode keys drive: the bridge's, or the vehicle's."""
        return self.bridge if self.driving_bridge and self.bridge is not None else self.state

    @property
    def table(self) -> Mapping[str, ParamSpec]:
        """The parameter declarations of the driven component (the bridge adds its BRG_* to the vehicle's)."""
        return BRIDGE_TABLE if self.driving_bridge else PARAMS

    def param_value(self, name: str) -> float:
        """The vehicle's value if known, else the vocabulary's default."""
        if name in self.params:
            return self.params[name]
        return float(self.table[name].default)

    def effective_params(self) -> dict[str, float]:
        """A full table: the vehicle's values over the defaults (for previews and limits)."""
        table = self.table
        values = {name: float(spec.default) for name, spec in table.items()}
        values.update({k: v for k, v in self.params.items() if k in table})
        return values
