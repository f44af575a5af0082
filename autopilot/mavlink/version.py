"""AUTOPILOT_VERSION: what this vehicle tells ground stations about itself.

API::

    msg = autopilot_version(version="0.1.0", uid=1, git_hash="3218b98")
    CAPABILITIES                          # MAV_PROTOCOL_CAPABILITY bits we implement

Ground stations ask for it with MAV_CMD_REQUEST_MESSAGE (param1 = 148) or the legacy
MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES (520): both are served by
:class:`autopilot.mavlink.message_requests.MessageRequests` with this builder as its provider.

Capabilities: MAVLink 2 (frames and signing: MAVLink has no separate signing bit), MISSION_INT and
MISSION_FLOAT items, PARAM_FLOAT, PARAM_ENCODE_C_CAST (integer parameters as floats of their value:
MAVSDK and QGroundControl read this bit), COMMAND_INT and SET_POSITION_TARGET_LOCAL_NED (GUIDED).
"""

from __future__ import annotations

from autopilot import __version__
from autopilot.mavlink.wire import Message, mav

CAPABILITIES = (
    mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | mav.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
    | mav.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    | mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST
    | mav.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
)


def encode_version(version: str, release_type: int = mav.FIRMWARE_VERSION_TYPE_OFFICIAL) -> int:
    """'1.2.3' → 0x01020300 | type, the layout ArduPilot and MAVProxy use for flight_sw_version."""
    parts = [int(p) for p in version.split(".")[:3]]
    parts += [0] * (3 - len(parts))
    major, minor, patch = (min(255, max(0, p)) for p in parts)
    return (major << 24) | (minor << 16) | (patch << 8) | release_type


def autopilot_version(version: str = __version__, uid: int = 0, git_hash: str = "") -> Message:
    # ArduPilot puts the first 8 characters of its git hash here, as text.
    custom = git_hash[:8].encode("ascii").ljust(8, b"\0")
    return mav.MAVLink_autopilot_version_message(
        CAPABILITIES, encode_version(version), 0, 0, 0, custom, bytes(8), bytes(8), 0, 0, uid, bytes(18))

