"""Failsafes: GCS heartbeat loss, depth sensor invalid, maximum depth exceeded — clock-free.

:meth:`Failsafes.check` is called once per tick with what the vehicle knows and returns the
*edges*: a failsafe that starts (with the action to take) or clears. The vehicle carries out the
action (mode change or disarm), announces it by STATUSTEXT and logs it; a failsafe that stays
active does not fire again until it has cleared.

* GCS (FS_GCS_ENABLE, FS_GCS_TIMEOUT): armed, a ground station has been heard, and its last
  heartbeat is older than the timeout → HOLD (ALT_HOLD), SURFACE or DISARM. Time is the link's
  (wall clock): the ground station lives in real time even when the simulation runs faster.
* Sensor: armed and :class:`~autopilot.vehicle.sensor_health.DepthSensorHealth` gives a reason →
  SURFACE (without a depth the closed loop cannot hold anything; see the vehicle for how SURFACE
  flies blind).
* Depth (FS_DEPTH_ENABLE, DEPTH_MAX): armed and the estimated depth exceeds DEPTH_MAX → SURFACE;
  clears once back above DEPTH_MAX − ``DEPTH_HYSTERESIS``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from enum import Enum

#: The depth failsafe clears this far (m) above DEPTH_MAX, so noise at the limit does not chatter.
DEPTH_HYSTERESIS = 0.05


class Action(Enum):
    NONE = "none"
    HOLD = "hold depth"
    SURFACE = "surface"
    DISARM = "disarm"


_GCS_ACTIONS = {0: Action.NONE, 1: Action.HOLD, 2: Action.SURFACE, 3: Action.DISARM}


@dataclass(frozen=True)
class FailsafeEvent:
    """``kind`` ∈ {"gcs", "sensor", "depth"}; ``cleared`` False = it starts, True = it ended."""

    kind: str
    action: Action
    text: str
    cleared: bool = False


class Failsafes:
    """The state of the three failsafes; feed it every tick."""

    KINDS = ("gcs", "sensor", "depth")

    def __init__(self, params: Mapping[str, float]) -> None:
        self.active: dict[str, bool] = dict.fromkeys(self.KINDS, False)
        self.configure(params)

    def configure(self, params: Mapping[str, float]) -> None:
        self.gcs_action = _GCS_ACTIONS.get(int(params["FS_GCS_ENABLE"]), Action.NONE)
        self.gcs_timeout = float(params["FS_GCS_TIMEOUT"])
        self.depth_enabled = bool(int(params["FS_DEPTH_ENABLE"]))
        self.depth_max = float(params["DEPTH_MAX"])

    @property
    def any_active(self) -> bool:
        return any(self.active.values())

    def check(self, *, armed: bool, gcs_age: float | None, sensor_reason: str,
              depth: float | None) -> list[FailsafeEvent]:
        events: list[FailsafeEvent] = []
        # GCS heartbeat.
        lost = gcs_age is not None and gcs_age > self.gcs_timeout
        if lost and armed and not self.active["gcs"] and self.gcs_action is not Action.NONE:
            self.active["gcs"] = True
            events.append(FailsafeEvent("gcs", self.gcs_action,
                                        f"GCS heartbeat lost for {gcs_age:.1f} s: {self.gcs_action.value}"))
        elif self.active["gcs"] and not lost:
            self.active["gcs"] = False
            events.append(FailsafeEvent("gcs", Action.NONE, "GCS heartbeat regained", cleared=True))
        # Depth sensor.
        if sensor_reason and armed and not self.active["sensor"]:
            self.active["sensor"] = True
            events.append(FailsafeEvent("sensor", Action.SURFACE, f"{sensor_reason}: surface"))
        elif self.active["sensor"] and not sensor_reason:
            self.active["sensor"] = False
            events.append(FailsafeEvent("sensor", Action.NONE, "depth sensor valid again", cleared=True))
        # Maximum depth.
        if depth is not None and self.depth_enabled:
            if depth > self.depth_max and armed and not self.active["depth"]:
                self.active["depth"] = True
                events.append(FailsafeEvent("depth", Action.SURFACE,
                                            f"depth {depth:.3f} m beyond DEPTH_MAX {self.depth_max:g} m: surface"))
            elif self.active["depth"] and depth < self.depth_max - DEPTH_HYSTERESIS:
                self.active["depth"] = False
                events.append(FailsafeEvent("depth", Action.NONE, "back above DEPTH_MAX", cleared=True))
        elif self.active["depth"]:
            self.active["depth"] = False
        return events
