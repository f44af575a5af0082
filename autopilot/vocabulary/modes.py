"""Flight modes (ArduSub's custom-mode numbers) and controller types.

The numbers are ArduSub's so that MAVProxy, QGroundControl, MAVSDK and Cockpit name the modes of
this vehicle unchanged; a test checks them against pymavlink's ``SUB_MODE_*`` enum.
"""

from __future__ import annotations

from enum import IntEnum


class Mode(IntEnum):
    """Custom modes, as carried in HEARTBEAT.custom_mode."""

    ALT_HOLD = 2  #: hold the depth at entry
    AUTO = 3  #: fly the uploaded trajectory (mission)
    GUIDED = 4  #: follow SET_POSITION_TARGET_LOCAL_NED depth set-points
    SURFACE = 9  #: ascend at SURF_RATE to the surface
    MANUAL = 19  #: MANUAL_CONTROL.z commands the vertical rate of the reference

    @classmethod
    def from_name(cls, name: str) -> Mode:
        try:
            return cls[name.strip().upper()]
        except KeyError:
            known = ", ".join(m.name for m in cls)
            raise ValueError(f"unknown mode {name!r}; known modes: {known}") from None


class ControllerType(IntEnum):
    """Values of the CTL_TYPE parameter."""

    PID = 0
    L1 = 1
    EXTENDED = 2


#: HEARTBEAT identity of the vehicle: ground stations key behaviour on this pair.
MAV_TYPE_SUBMARINE = 12
MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MAV_MODE_FLAG_SAFETY_ARMED = 128
