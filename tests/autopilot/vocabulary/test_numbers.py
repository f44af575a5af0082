"""The vocabulary's numbers are MAVLink's: checked against pymavlink's ardupilotmega enums.

The vocabulary declares them without importing pymavlink (it is pure); a typo there would make
ground stations misname modes, mis-handle parameters or refuse missions, so every number is
compared with the dialect that MAVProxy and our own endpoint use.
"""

from __future__ import annotations

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mav

from autopilot.vocabulary import mission, modes
from autopilot.vocabulary.modes import Mode
from autopilot.vocabulary.params import PARAMS, ParamType


@pytest.mark.parametrize("mode", list(Mode))
def test_modes_are_ardusubs(mode):
    assert getattr(mav, f"SUB_MODE_{mode.name}") == mode.value
    # MAVProxy names the mode of a MAV_TYPE_SUBMARINE heartbeat from this table
    assert mavutil.mode_mapping_bynumber(mav.MAV_TYPE_SUBMARINE)[mode.value] == mode.name


def test_vehicle_identity_and_mode_flags():
    assert modes.MAV_TYPE_SUBMARINE == mav.MAV_TYPE_SUBMARINE
    assert modes.MAV_AUTOPILOT_ARDUPILOTMEGA == mav.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert modes.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED == mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert modes.MAV_MODE_FLAG_SAFETY_ARMED == mav.MAV_MODE_FLAG_SAFETY_ARMED


@pytest.mark.parametrize("ptype", list(ParamType))
def test_param_types(ptype):
    assert getattr(mav, f"MAV_PARAM_TYPE_{ptype.name}") == ptype.value


def test_every_parameter_fits_mavlink():
    for p in PARAMS.values():
        assert len(p.name) <= 16 and p.name.isascii(), p.name
        # MAVSDK drops UINT8 parameters: only the signed integer types and REAL32 are used
        assert p.ptype in (ParamType.INT8, ParamType.INT16, ParamType.INT32, ParamType.REAL32)


@pytest.mark.parametrize(("ours", "theirs"), [
    ("MAV_CMD_NAV_WAYPOINT", "MAV_CMD_NAV_WAYPOINT"),
    ("MAV_CMD_DO_CHANGE_SPEED", "MAV_CMD_DO_CHANGE_SPEED"),
    ("MAV_FRAME_GLOBAL", "MAV_FRAME_GLOBAL"),
    ("MAV_FRAME_MISSION", "MAV_FRAME_MISSION"),
    ("MAV_FRAME_GLOBAL_RELATIVE_ALT", "MAV_FRAME_GLOBAL_RELATIVE_ALT"),
    ("MAV_FRAME_GLOBAL_RELATIVE_ALT_INT", "MAV_FRAME_GLOBAL_RELATIVE_ALT_INT"),
    ("SPEED_TYPE_CLIMB", "SPEED_TYPE_CLIMB_SPEED"),
    ("SPEED_TYPE_DESCENT", "SPEED_TYPE_DESCENT_SPEED"),
])
def test_mission_commands_frames_and_speed_types(ours, theirs):
    assert getattr(mission, ours) == getattr(mav, theirs)


@pytest.mark.parametrize("name", [
    "ACCEPTED", "ERROR", "UNSUPPORTED_FRAME", "UNSUPPORTED", "NO_SPACE", "INVALID", "INVALID_PARAM1",
    "INVALID_PARAM2", "INVALID_PARAM5_X", "INVALID_PARAM7", "INVALID_SEQUENCE", "DENIED",
    "OPERATION_CANCELLED",
])
def test_mission_results(name):
    assert getattr(mission, f"MISSION_{name}") == getattr(mav, f"MAV_MISSION_{name}")
